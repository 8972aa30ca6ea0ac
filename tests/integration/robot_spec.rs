//! The robot spec (`dcmwalk::robot::RobotSpec`): a description resolved once against its URDF
//! into the facts the controller, the planner, the estimator and the plants read — the feet in
//! their order (checked geometrically), the damped joints of `[tasks]` (the controller's mask),
//! the crouch postures, the joint limits (the URDF's, tightened by `[limits]`), gravity — and
//! `dcmwalk robot --json` carrying them (the feet's order that the Python plants read).
#[allow(unused_imports)]
use crate::common;
use crate::common::*;
use dcmwalk::controller::{Controller, ControllerConfig, Scenario};
use dcmwalk::model::Model;
use dcmwalk::robot::{RobotDescription, RobotSpec, HOAP2_TOML};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// HOAP-2's spec from its description text `text` (its URDF).
fn spec_of(text: &str) -> Result<RobotSpec<NJ>, String> {
    let d = RobotDescription::from_toml_str(text).map_err(|e| e.to_string())?;
    RobotSpec::from_model(d, hoap2()).map_err(|e| e.to_string())
}

fn refused(text: &str) -> String {
    spec_of(text).expect_err("refused")
}

#[test]
fn hoap2s_spec_holds_its_description_and_urdf() {
    let s = hoap2_spec();
    let m = s.model();
    assert_eq!(s.name(), "hoap2");
    assert_eq!(s.feet().names, ["r_sole", "l_sole"]);
    assert_eq!(
        s.feet().frames,
        [m.frame_id("r_sole").unwrap(), m.frame_id("l_sole").unwrap()]
    );
    assert_eq!(s.feet().contact.sole, hoap2_sole());
    // Task 3 damps the [tasks] damped groups: HOAP-2's arms.
    for (k, n) in m.joint_names.iter().enumerate() {
        let arm = n.contains("shoulder") || n.contains("elbow");
        assert_eq!(s.damped()[k], arm, "{n}");
    }
    // No [limits]: the URDF's (5 rad/s, 9 N·m).
    assert_eq!(s.limits().lower, m.lower);
    assert_eq!(s.limits().upper, m.upper);
    assert!(s.limits().velocity.iter().all(|v| *v == 5.0));
    assert!(s.limits().effort.iter().all(|v| *v == 9.0));
    assert_eq!(m.gravity.to_array(), [0.0, 0.0, -9.81]);
    assert_eq!(m.g(), 9.81);
    // The postures are the description's, by name.
    let d = s.description();
    for (name, theta) in s.crouch_postures() {
        let want = dcmwalk::rbd::posture::crouch(m, d, name).unwrap();
        assert_eq!(*theta, want, "{name}");
    }
    assert_eq!(s.default_crouch(), s.crouch("flat").unwrap());
    assert!(s
        .crouch("run")
        .unwrap_err()
        .to_string()
        .contains("flat, stairs"));
}

/// The feet are listed right first: the order is checked on the model (the right sole is to
/// the right of the other in the default crouch), not assumed from the names.
#[test]
fn the_feet_in_the_wrong_order_are_refused() {
    let swapped = HOAP2_TOML.replace(
        "feet = [\"r_sole\", \"l_sole\"]",
        "feet = [\"l_sole\", \"r_sole\"]",
    );
    let e = refused(&swapped);
    assert!(
        e.contains("end_effectors.feet")
            && e.contains("not to the right of")
            && e.contains("right foot first"),
        "{e}"
    );
}

/// `[tasks] damped` is the controller's task-3 mask (it was validated and ignored before): the
/// 25-joint HOAP-2 with its waist moved to the end-link task leaves the waist undamped.
#[test]
fn the_controller_damps_the_joints_of_tasks_damped() {
    let path = root().join("models/hoap2_25.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let model = || Model::<25>::from_urdf_file(root().join("models/hoap2_25.urdf")).unwrap();
    let build = |text: &str| {
        let d = RobotDescription::from_toml_str(text).unwrap();
        RobotSpec::<25>::from_model(d, model()).unwrap()
    };
    let spec = build(&text);
    let moved = build(&text.replace(
        "end_links = [\"legs\"]\ndamped = [\"arms\", \"waist\", \"head\"]",
        "end_links = [\"legs\", \"waist\"]\ndamped = [\"arms\", \"head\"]",
    ));
    let waist = spec.model().joint_index("waist_pitch").unwrap();
    for (s, damped) in [(&spec, true), (&moved, false)] {
        let s0 = s.standing::<31>(s.default_crouch());
        let cfg = ControllerConfig {
            scenario: Scenario::Stand,
            ..Default::default()
        };
        let c = Controller::<25, 31>::new(s, cfg, &s0).expect("setup");
        assert_eq!(c.damped_joints(), s.damped());
        assert_eq!(c.damped_joints()[waist], damped);
        assert_eq!(
            c.damped_joints().iter().filter(|d| **d).count(),
            13 - !damped as usize
        );
    }
}

/// `[limits]`: a margin, scales and per-joint bounds tighten the URDF's limits; each bad value
/// is refused naming its field.
#[test]
fn limits_are_the_urdfs_tightened() {
    let text = HOAP2_TOML.to_string()
        + "\n[limits]\nposition_margin_deg = 0.5\nvelocity_scale = 0.8\neffort_scale = 0.5\n\
           [limits.joints.r_knee]\nupper_deg = 120.0\nvelocity = 3.0\n";
    let s = spec_of(&text).unwrap();
    let m = s.model();
    let knee = m.joint_index("r_knee").unwrap();
    let hip = m.joint_index("r_hip_yaw").unwrap();
    let margin = 0.5f64.to_radians();
    assert_eq!(s.limits().lower[hip], m.lower[hip] + margin);
    assert_eq!(s.limits().upper[hip], m.upper[hip] - margin);
    assert_eq!(s.limits().lower[knee], m.lower[knee] + margin);
    assert_eq!(s.limits().upper[knee], 120f64.to_radians());
    assert_eq!(s.limits().velocity[hip], 4.0);
    assert_eq!(s.limits().velocity[knee], 3.0);
    assert!(s.limits().effort.iter().all(|e| *e == 4.5));
    for (section, field, why) in [
        (
            "position_margin_deg = -1.0",
            "limits.position_margin_deg",
            "[0, 90)",
        ),
        (
            "velocity_scale = 1.5",
            "limits.velocity_scale",
            "never widened",
        ),
        ("effort_scale = 0.0", "limits.effort_scale", "(0, 1]"),
        (
            "[limits.joints.r_knee]\nvelocity = 6.0",
            "limits.joints.r_knee.velocity",
            "never widen",
        ),
        (
            "[limits.joints.r_knee]\nupper_deg = 170.0",
            "limits.joints.r_knee.upper_deg",
            "never widen",
        ),
        (
            "[limits.joints.r_knee]\nlower_deg = 50.0\nupper_deg = 40.0",
            "limits.joints.r_knee.lower_deg",
            "below upper_deg",
        ),
        (
            "[limits.joints.tail]\nvelocity = 1.0",
            "limits.joints.tail",
            "not a joint",
        ),
        (
            "position_margin_deg = 80.0",
            "limits.joints.",
            "no position range left",
        ),
        // The crouch (knee 60°) outside a tightened knee range.
        (
            "[limits.joints.r_knee]\nupper_deg = 50.0",
            "crouch.postures.flat.r_knee",
            "outside the limits",
        ),
    ] {
        let text = format!("{HOAP2_TOML}\n[limits]\n{section}\n");
        let e = refused(&text);
        assert!(e.contains(field) && e.contains(why), "{section}: {e}");
    }
}

/// `dcmwalk robot ARGS --json` from the package root.
fn robot_json(robot: &Path) -> serde_json::Value {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_dcmwalk"))
        .args(["robot", "--robot"])
        .arg(robot)
        .arg("--json")
        .current_dir(root())
        .output()
        .expect("run dcmwalk");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON")
}

/// The JSON the plants read carries the spec: the feet in order (right, left) as the
/// description lists them and as the controller takes them, their sole and μ, gravity, the
/// damped joints, the limits per joint in joint order.
#[test]
fn dcmwalk_robot_json_carries_the_spec() {
    for (file, nj) in [("models/hoap2.toml", 20), ("models/hoap2_25.toml", 25)] {
        let v = robot_json(&root().join(file));
        let d = &v["derived"];
        let listed = &v["robot"]["end_effectors"]["feet"];
        let feet = d["feet"].as_array().unwrap();
        assert_eq!(feet.len(), 2, "{file}");
        for (i, side) in ["right", "left"].iter().enumerate() {
            assert_eq!(feet[i]["frame"], listed[i], "{file}");
            assert_eq!(feet[i]["side"], *side);
            assert_eq!(feet[i]["friction_mu"], 1.0);
            assert_eq!(feet[i]["sole"]["x_max"], 0.058);
        }
        assert_eq!(d["gravity_w"], serde_json::json!([0.0, 0.0, -9.81]));
        let limits = d["limits"].as_array().unwrap();
        assert_eq!(limits.len(), nj);
        assert_eq!(limits[3]["joint"], "r_knee");
        assert_eq!(limits[3]["velocity_rad_s"], 5.0);
        assert_eq!(d["joint_order"].as_array().unwrap().len(), nj);
    }
    // The feet the controller uses are these, by name (HOAP-2's spec).
    let v = robot_json(&root().join("models/hoap2.toml"));
    let s = hoap2_spec();
    for (i, f) in v["derived"]["feet"].as_array().unwrap().iter().enumerate() {
        assert_eq!(f["frame"], s.feet().names[i]);
    }
    let damped: Vec<&str> = v["derived"]["damped_joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap())
        .collect();
    let want: Vec<&str> = s
        .model()
        .joint_names
        .iter()
        .zip(s.damped())
        .filter(|(_, d)| **d)
        .map(|(n, _)| n.as_str())
        .collect();
    assert_eq!(damped, want);
}

/// The 25-joint description's stated base height is its kinematics' (as HOAP-2's).
#[test]
fn the_25_joint_description_states_its_base_height() {
    let v = robot_json(&root().join("models/hoap2_25.toml"));
    let flat = &v["derived"]["crouch"]["flat"];
    let h = flat["base_height_above_soles_m"].as_f64().unwrap();
    let stated = v["robot"]["crouch"]["base_height_flat_m"].as_f64().unwrap();
    assert!((h - stated).abs() < 5e-5, "{h} vs {stated}");
}

/// A bare URDF has no feet, soles or postures: `dcmwalkd --urdf X.urdf` takes the description
/// beside it (`X.toml`), and without one it is refused at setup naming the file it looked for
/// (it took HOAP-2's sole silently before).
#[test]
fn dcmwalkd_refuses_a_bare_urdf_without_its_description() {
    let dir = std::env::temp_dir().join(format!("bare-urdf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("other.urdf");
    std::fs::copy(root().join("models/hoap2.urdf"), &urdf).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_dcmwalkd"))
        .arg("--urdf")
        .arg(&urdf)
        .args([
            "--no-rt",
            "--instance",
            &format!("bare-urdf-{}", std::process::id()),
        ])
        .current_dir(root())
        .output()
        .expect("run dcmwalkd");
    let err = String::from_utf8_lossy(&out.stderr);
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(out.status.code(), Some(5), "{err}");
    assert!(
        err.contains("other.toml") && err.contains("no robot description beside it"),
        "{err}"
    );
}
