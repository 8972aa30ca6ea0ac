//! The `dcmwalk model` command: the fact tables' figures (models/README.md), auto-detection of the
//! 25-joint file, errors.
use std::process::Command;

fn run(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_dcmwalk"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run dcmwalk");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

#[test]
fn model_command_prints_figures() {
    let (ok, out, _) = run(&["model", "models/hoap2.urdf"]);
    assert!(ok);
    assert!(out.contains("total mass: 6.2431"), "{out}");
    assert!(
        out.contains("q = 0 (legs straight, arms forward): 0.27110 m"),
        "{out}"
    );
    assert!(
        out.contains("z_bar = 0.24006 m, omega_X = sqrt(g / z_bar) = 6.39"),
        "{out}"
    );
    assert!(out.contains(" 19  l_elbow_pitch"), "{out}");
    let (ok, out, _) = run(&["model", "models/hoap2_25.urdf"]);
    assert!(ok && out.contains("(25 joints"), "{out}");
}

#[test]
fn model_command_errors_exit_non_zero() {
    let (ok, _, err) = run(&["model", "models/hoap2.urdf", "--joints", "25"]);
    assert!(!ok && err.contains("found 20, expected 25"), "{err}");
    let (ok, _, err) = run(&["model", "does/not/exist.urdf"]);
    assert!(!ok && err.contains("does/not/exist.urdf"), "{err}");
}
