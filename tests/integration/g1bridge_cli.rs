//! `dcmwalk-g1bridge` at its edge: `--check` prints the joint → motor map by name and the rate;
//! a configuration value out of range, an unknown key, a joint without a motor index, a name
//! that is not a joint, a robot of another joint count → the exit code and the cause named;
//! without the `dds` feature a run is refused (exit 2) naming the feature. The G1 URDF comes
//! from example-robot-data in the project's venv (`harness/requirements.txt`).
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_dcmwalk-g1bridge");
const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// example-robot-data's `share` directory in the venv (`$DCMWALK_VENV` or `.venv`).
fn package_dir() -> PathBuf {
    let venv = std::env::var("DCMWALK_VENV").unwrap_or_else(|_| format!("{ROOT}/.venv"));
    let lib = Path::new(&venv).join("lib");
    let share = std::fs::read_dir(&lib)
        .ok()
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path().join("site-packages/cmeel.prefix/share"))
        .find(|p| p.join("example-robot-data").is_dir());
    share.unwrap_or_else(|| {
        panic!(
            "example-robot-data not found under {lib:?}: run harness/check (it installs the venv)"
        )
    })
}

fn run(config: &Path, extra: &[&str]) -> Output {
    Command::new(BIN)
        .arg("--config")
        .arg(config)
        .arg("--package-path")
        .arg(package_dir())
        .args(extra)
        .env_remove("DCMWALK_PACKAGE_PATH")
        .output()
        .expect("runs")
}

/// The shipped file with `edit` applied, `robot` absolute, in a fresh directory.
fn config(name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("g1bridge-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(format!("{ROOT}/models/g1_dds.toml")).unwrap();
    let text = text.replace(
        "robot = \"g1.toml\"",
        &format!("robot = \"{ROOT}/models/g1.toml\""),
    );
    let p = dir.join("g1_dds.toml");
    std::fs::write(&p, edit(text)).unwrap();
    p
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn check_prints_the_map_by_name_and_the_rate() {
    let o = run(&config("check", |t| t), &["--check"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("joint  0 left_hip_pitch_joint"), "{out}");
    assert!(
        out.contains("right_wrist_yaw_joint        motor 28"),
        "{out}"
    );
    assert!(out.contains("loop.period_us = 2000"), "{out}");
    // A swapped table is followed by name.
    let swapped = config("swap", |t| {
        t.replace("left_hip_pitch_joint = 0", "left_hip_pitch_joint = 6")
            .replace("right_hip_pitch_joint = 6", "right_hip_pitch_joint = 0")
    });
    let out = String::from_utf8_lossy(&run(&swapped, &["--check"]).stdout).into_owned();
    assert!(
        out.contains("left_hip_pitch_joint         motor  6"),
        "{out}"
    );
    assert!(
        out.contains("right_hip_pitch_joint        motor  0"),
        "{out}"
    );
}

#[test]
fn bad_configurations_name_the_field_with_exit_2() {
    let o = run(
        &config("kd", |t| t.replace("damping_kd = 0.5", "damping_kd = -1.0")),
        &["--check"],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("`safety.damping_kd` = -1"),
        "{}",
        stderr(&o)
    );
    let o = run(
        &config("key", |t| {
            t.replace("mode_pr = 0", "mode_pr = 0\nmode_rp = 1")
        }),
        &["--check"],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("mode_rp"), "{}", stderr(&o));
    let o = run(&config("missing", |t| t), &["--check", "--domain", "x"]);
    assert_eq!(o.status.code(), Some(2), "a bad flag");
}

#[test]
fn bad_motor_tables_and_robots_are_setup_errors() {
    let o = run(
        &config("nomotor", |t| t.replace("left_knee_joint = 3\n", "")),
        &["--check"],
    );
    assert_eq!(o.status.code(), Some(5));
    assert!(
        stderr(&o).contains("joint `left_knee_joint` of the robot has no motor index"),
        "{}",
        stderr(&o)
    );
    let o = run(
        &config("unknown", |t| t + "left_toe_joint = 30\n"),
        &["--check"],
    );
    assert_eq!(o.status.code(), Some(5));
    assert!(
        stderr(&o).contains("`left_toe_joint`, which is not a joint"),
        "{}",
        stderr(&o)
    );
    let o = run(
        &config("dup", |t| {
            t.replace("left_knee_joint = 3", "left_knee_joint = 2")
        }),
        &["--check"],
    );
    assert_eq!(o.status.code(), Some(5));
    assert!(
        stderr(&o).contains("both have motor index 2"),
        "{}",
        stderr(&o)
    );
    let o = run(
        &config("hoap", |t| {
            t.replace(
                &format!("{ROOT}/models/g1.toml"),
                &format!("{ROOT}/models/hoap2.toml"),
            )
        }),
        &["--check"],
    );
    assert_eq!(o.status.code(), Some(5));
    assert!(
        stderr(&o).contains("20 joints; this bridge is for the 29-dof G1"),
        "{}",
        stderr(&o)
    );
}

#[cfg(not(feature = "dds"))]
#[test]
fn without_dds_a_run_is_refused() {
    let o = run(&config("nodds", |t| t), &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("built without the `dds` feature"),
        "{}",
        stderr(&o)
    );
}
