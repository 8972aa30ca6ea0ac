//! `dcmwalkd` with another robot's URDF: the daemon runs the 20 joints of its IPC blocks, and a
//! URDF with another joint count is refused at setup (exit 5) naming the counts, the reason and
//! where other robots are described (docs/robots.md). No plant needed: the model loads first.
use std::process::Command;

#[test]
fn a_urdf_with_another_joint_count_is_refused_naming_why() {
    let instance = format!("daemon-robots-{}", std::process::id());
    let out = Command::new(env!("CARGO_BIN_EXE_dcmwalkd"))
        .args([
            "--urdf",
            "models/hoap2_25.urdf",
            "--instance",
            &instance,
            "--no-rt",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run dcmwalkd");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(5), "{err}");
    for needle in [
        "models/hoap2_25.urdf",
        "found 25, expected 20",
        "ipc/src/blocks.rs",
        "docs/robots.md",
    ] {
        assert!(err.contains(needle), "stderr lacks {needle:?}: {err}");
    }
}
