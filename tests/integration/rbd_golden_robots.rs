//! Unitree G1 (29 dof), Talos reduced (32) and Bolt (6) from example-robot-data against
//! Pinocchio: each test runs harness/tools/gen_golden.py on the robot description
//! (models/<robot>.toml) into a temporary file (20 seeded random states, about 1 s), loads the
//! description's model the way the tools do (`package://` URDF, extra frames, checks) and compares
//! every rigid-body quantity as for HOAP-2 (tests/integration/golden/mod.rs). No fixture is committed.
//! Needs the project's Python venv (pinocchio, example-robot-data: harness/requirements.txt):
//! each test is `#[ignore = "venv: …"]` (tests/integration/venv/mod.rs: `harness/check` runs them; by hand
//! `cargo test --test integration rbd_golden_robots:: -- --ignored`) and fails, saying why, without the venv.
use crate::golden;
use crate::venv;
use dcmwalk::robot::RobotDescription;
use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

/// Random states per robot (the issue asks for at least 20).
const CASES: usize = 20;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Pinocchio's golden values for `models/<robot>.toml` (generated now, in a temporary file).
fn generate(py: &PathBuf, robot: &str) -> Value {
    let out = std::env::temp_dir().join(format!(
        "dcmwalk_golden_{robot}_{}.json",
        std::process::id()
    ));
    let run = Command::new(py)
        .arg(root().join("harness/tools/gen_golden.py"))
        .arg("--robot")
        .arg(root().join(format!("models/{robot}.toml")))
        .arg("--out")
        .arg(&out)
        .arg("--n")
        .arg(CASES.to_string())
        .output()
        .expect("run harness/tools/gen_golden.py");
    assert!(
        run.status.success(),
        "gen_golden.py --robot {robot}: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = std::fs::read_to_string(&out).expect("generated fixture");
    let _ = std::fs::remove_file(&out);
    serde_json::from_str(&text).expect("json")
}

fn check<const NJ: usize, const NV: usize>(robot: &str) {
    let py = venv::python();
    let g = generate(&py, robot);
    let path = root().join(format!("models/{robot}.toml"));
    let desc = RobotDescription::load(&path).expect("description");
    let package_dirs: Vec<PathBuf> = g["package_dirs"]
        .as_array()
        .expect("package_dirs")
        .iter()
        .map(|d| PathBuf::from(d.as_str().expect("dir")))
        .collect();
    let urdf = desc
        .resolve_urdf(&root().join("models"), &package_dirs)
        .expect("URDF in example-robot-data");
    assert_eq!(urdf.to_str(), g["urdf"].as_str(), "the same URDF file");
    let model = desc
        .load_model::<NJ>(&root().join("models"), &package_dirs)
        .expect("model of the description");
    let names = |k: &str| -> Vec<String> {
        g[k].as_array()
            .expect(k)
            .iter()
            .map(|n| n.as_str().expect("name").to_string())
            .collect()
    };
    let (frames, wrench_frames) = (names("frames"), names("wrench_frames"));
    let ee = &desc.end_effectors;
    assert_eq!(
        frames,
        ee.feet.iter().chain(&ee.hands).cloned().collect::<Vec<_>>()
    );
    golden::check_fixture::<NJ, NV>(
        robot,
        &model,
        &g,
        &as_str(&frames),
        &as_str(&wrench_frames),
        CASES,
    );
}

fn as_str(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

#[test]
#[ignore = "venv: runs Pinocchio and example-robot-data (Python, tests/integration/venv/mod.rs)"]
fn golden_g1_against_pinocchio() {
    check::<29, 35>("g1");
}

#[test]
#[ignore = "venv: runs Pinocchio and example-robot-data (Python, tests/integration/venv/mod.rs)"]
fn golden_talos_against_pinocchio() {
    check::<32, 38>("talos");
}

#[test]
#[ignore = "venv: runs Pinocchio and example-robot-data (Python, tests/integration/venv/mod.rs)"]
fn golden_bolt_against_pinocchio() {
    check::<6, 12>("bolt");
}
