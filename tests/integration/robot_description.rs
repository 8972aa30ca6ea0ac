//! The robot description (`models/hoap2.toml`, `dcmwalk::robot`): HOAP-2's file loads and agrees
//! with its URDF (postures, frames, the stated base height against the kinematics); every bad
//! input is refused with an error naming the field.
#[allow(unused_imports)]
use crate::common;
use crate::common::*;
use dcmwalk::control::Gains;
use dcmwalk::rbd::{posture, Data};
use dcmwalk::robot::{Group, RobotDescription, RobotError, HOAP2_TOML};

/// HOAP-2's file with `old` replaced by `new` (`old` must occur exactly once).
fn edited(old: &str, new: &str) -> String {
    assert_eq!(HOAP2_TOML.matches(old).count(), 1, "`{old}` not unique");
    HOAP2_TOML.replacen(old, new, 1)
}

/// The error of a description that must be refused, as text.
fn refused(text: &str) -> String {
    match RobotDescription::from_toml_str(text) {
        Ok(_) => panic!("accepted a bad description"),
        Err(e) => e.to_string(),
    }
}

/// Refused, and the message names `field` and contains `why`.
fn assert_refused(text: &str, field: &str, why: &str) {
    let e = refused(text);
    assert!(e.contains(field), "`{field}` not named in: {e}");
    assert!(e.contains(why), "`{why}` not in: {e}");
}

/// Each `(old, new, field, why)`: HOAP-2's file with `old` replaced by `new` is refused, the
/// message naming `field` and containing `why`.
fn assert_edits_refused(cases: &[(&str, &str, &str, &str)]) {
    for &(old, new, field, why) in cases {
        let e = match RobotDescription::from_toml_str(&edited(old, new)) {
            Ok(_) => panic!("accepted `{old}` -> `{new}`"),
            Err(e) => e.to_string(),
        };
        assert!(
            e.contains(field),
            "`{old}` -> `{new}`: `{field}` not named in: {e}"
        );
        assert!(e.contains(why), "`{old}` -> `{new}`: `{why}` not in: {e}");
    }
}

#[test]
fn hoap2_file_loads_and_matches_its_urdf() {
    let r = RobotDescription::hoap2().expect("models/hoap2.toml");
    let file = RobotDescription::load(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/hoap2.toml"),
    )
    .expect("load");
    assert_eq!(r, file);
    let model = hoap2();
    r.check_model(&model)
        .expect("consistent with models/hoap2.urdf");
    assert_eq!(r.joint_count, NJ);
    assert_eq!(r.posture_names(), ["flat", "stairs"]);
    let c = r.contact("l_sole").expect("l_sole");
    assert_eq!(
        (c.x_min_m, c.x_max_m, c.y_min_m, c.y_max_m),
        (-0.040, 0.058, -0.0315, 0.0315)
    );
    // Task 3 damps the arms: the 8 arm joints, nothing on a leg.
    let mask = r.damped_mask(&model).unwrap();
    for (k, name) in model.joint_names.iter().enumerate() {
        assert_eq!(mask[k], r.group(Group::Arms).contains(name), "{name}");
    }
    // The copies of the defaults still in code agree with the file (one value each).
    // HOAP-2's default gains are the daemon's default preset (`robust`, not Table 1).
    assert_eq!(r.default_gains(), Gains::robust());
    assert_eq!(r.safety_config(), r.safety);
}

#[test]
fn crouch_postures_and_the_stated_base_height() {
    let r = RobotDescription::hoap2().unwrap();
    let model = hoap2();
    let mut d = Data::<NJ, NV>::new(&model);
    let flat = posture::crouch(&model, &r, "flat").unwrap();
    let stairs = posture::crouch(&model, &r, "stairs").unwrap();
    let deg =
        |th: &nalgebra::SVector<f64, NJ>, j: &str| th[model.joint_index(j).unwrap()].to_degrees();
    for (th, (h, k, a)) in [
        (&flat, (-30.0, 60.0, -30.0)),
        (&stairs, (-35.0, 70.0, -35.0)),
    ] {
        for side in ["r", "l"] {
            assert!((deg(th, &format!("{side}_hip_pitch")) - h).abs() < 1e-12);
            assert!((deg(th, &format!("{side}_knee")) - k).abs() < 1e-12);
            assert!((deg(th, &format!("{side}_ankle_pitch")) - a).abs() < 1e-12);
            assert!((deg(th, &format!("{side}_shoulder_pitch")) - 100.0).abs() < 1e-12);
            assert!((deg(th, &format!("{side}_elbow_pitch")) + 30.0).abs() < 1e-12);
        }
    }
    let named = 10;
    assert_eq!(flat.iter().filter(|x| **x != 0.0).count(), named);
    // The file's base height is the kinematics' (soles on z = 0, base upright).
    let feet = [
        model.frame_id("r_sole").unwrap(),
        model.frame_id("l_sole").unwrap(),
    ];
    let s = posture::standing_on_feet(&model, &mut d, &flat, &feet);
    assert!(
        (s.r_base_w.z - r.crouch.base_height_flat_m).abs() < 5e-5,
        "base {} m vs the file's {} m",
        s.r_base_w.z,
        r.crouch.base_height_flat_m
    );
    // The test helper's crouch is the file's (tests/integration/common/mod.rs builds it by hand).
    assert_eq!(crouch_state(&model, (-30.0, 60.0, -30.0)).theta, flat);
    match posture::crouch(&model, &r, "run") {
        Err(RobotError::Invalid { field, why }) => {
            assert_eq!(field, "crouch.postures");
            assert!(
                why.contains("no posture `run`") && why.contains("flat, stairs"),
                "{why}"
            );
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn syntax_types_unknown_and_missing_keys_are_refused() {
    assert_refused("name = ", "TOML", "");
    assert_edits_refused(&[
        (
            "joint_count = 20",
            "joint_count = \"20\"",
            "joint_count",
            "",
        ),
        (
            "default_gait = \"flat\"",
            "default_gait = \"flat\"\ncolour = 1",
            "colour",
            "unknown field",
        ),
        (
            "friction_mu = 1.0\n\n[[contacts]]",
            "mu = 1.0\n\n[[contacts]]",
            "mu",
            "unknown field",
        ),
        ("k_w = 200.0\n", "", "`gains.k_w`", "missing"),
        (
            "safe_damping_ms = 500\n",
            "",
            "safe_damping_ms",
            "missing field",
        ),
        (
            "damped = [\"arms\", \"waist\", \"head\"]",
            "damped = [\"arms\", \"tail\"]",
            "tail",
            "unknown variant",
        ),
    ]);
}

#[test]
fn top_level_values_are_checked() {
    assert_edits_refused(&[
        ("name = \"hoap2\"", "name = \" \"", "`name`", "empty"),
        ("urdf = \"hoap2.urdf\"", "urdf = \"\"", "`urdf`", "empty"),
        (
            "joint_count = 20",
            "joint_count = 0",
            "`joint_count`",
            "> 0",
        ),
        (
            "joint_count = 20",
            "joint_count = 21",
            "`joint_groups`",
            "20 joints in the groups, joint_count is 21",
        ),
        (
            "default_gait = \"flat\"",
            "default_gait = \"run\"",
            "`default_gait`",
            "not a crouch posture",
        ),
    ]);
}

#[test]
fn contacts_and_end_effectors_are_checked() {
    let first = "frame = \"r_sole\"\nx_min_m = -0.040\nx_max_m = 0.058";
    assert_edits_refused(&[
        (
            first,
            "frame = \"r_sole\"\nx_min_m = 0.010\nx_max_m = 0.058",
            "`contacts[0].x_min_m`",
            "sole frame origin",
        ),
        (
            first,
            "frame = \"r_sole\"\nx_min_m = -0.040\nx_max_m = nan",
            "`contacts[0].x_max_m`",
            "finite",
        ),
        (
            first,
            "frame = \"r_sole\"\nx_min_m = -0.040\nx_max_m = 2.0",
            "`contacts[0].x_max_m`",
            "|v| <= 1 m",
        ),
        (
            "frame = \"l_sole\"\nx_min_m = -0.040\nx_max_m = 0.058\ny_min_m = -0.0315",
            "frame = \"l_sole\"\nx_min_m = -0.040\nx_max_m = 0.058\ny_min_m = 0.0315",
            "`contacts[1].y_min_m`",
            "sole frame origin",
        ),
        (
            "frame = \"l_sole\"",
            "frame = \"r_sole\"",
            "`contacts[1].frame`",
            "listed twice",
        ),
        (
            "frame = \"l_sole\"",
            "frame = \"\"",
            "`contacts[1].frame`",
            "empty",
        ),
        (
            "friction_mu = 1.0\n\n# End",
            "friction_mu = 0.0\n\n# End",
            "`contacts[1].friction_mu`",
            "> 0",
        ),
    ]);
    let no_contacts = {
        let start = HOAP2_TOML.find("[[contacts]]").unwrap();
        let end = HOAP2_TOML.find("# End-effector").unwrap();
        format!("{}{}", &HOAP2_TOML[..start], &HOAP2_TOML[end..]).replacen(
            "name = \"hoap2\"",
            "name = \"hoap2\"\ncontacts = []",
            1,
        )
    };
    assert_refused(&no_contacts, "`contacts`", "at least one");
    assert_edits_refused(&[
        (
            "feet = [\"r_sole\", \"l_sole\"]",
            "feet = [\"r_sole\", \"l_hand_ee\"]",
            "`end_effectors.feet[1]`",
            "not a frame of [[contacts]]",
        ),
        (
            "feet = [\"r_sole\", \"l_sole\"]",
            "feet = []",
            "`end_effectors.feet`",
            "two feet, right first",
        ),
        (
            "feet = [\"r_sole\", \"l_sole\"]",
            "feet = [\"r_sole\", \"r_sole\"]",
            "`end_effectors.feet[1]`",
            "the same frame",
        ),
        (
            "hands = [\"r_hand_ee\", \"l_hand_ee\"]",
            "hands = [\"\"]",
            "`end_effectors.hands[0]`",
            "empty",
        ),
    ]);
}

#[test]
fn joint_groups_and_tasks_are_checked() {
    assert_edits_refused(&[
        (
            "waist = []",
            "waist = [\"r_knee\"]",
            "`joint_groups.waist[0]`",
            "already in group legs",
        ),
        (
            "  \"l_shoulder_pitch\", \"l_shoulder_roll\"",
            "  \"l_shoulder_roll\", \"l_shoulder_roll\"",
            "`joint_groups.arms[5]`",
            "already in group arms",
        ),
        (
            "end_links = [\"legs\"]",
            "end_links = [\"legs\", \"arms\"]",
            "`tasks.damped[0]`",
            "also in tasks.end_links",
        ),
        (
            "damped = [\"arms\", \"waist\", \"head\"]",
            "damped = [\"waist\", \"head\"]",
            "`tasks`",
            "group arms has joints but no task",
        ),
        (
            "damped = [\"arms\", \"waist\", \"head\"]",
            "damped = [\"arms\", \"waist\", \"waist\"]",
            "`tasks`",
            "group waist listed more than once",
        ),
    ]);
    let legs_damped = edited("end_links = [\"legs\"]", "end_links = []").replacen(
        "damped = [\"arms\", \"waist\", \"head\"]",
        "damped = [\"legs\", \"arms\", \"waist\", \"head\"]",
        1,
    );
    assert_refused(&legs_damped, "`tasks.end_links`", "must contain legs");
}

#[test]
fn crouch_values_are_checked() {
    assert_edits_refused(&[
        (
            "base_height_flat_m = 0.2102",
            "base_height_flat_m = -0.2",
            "`crouch.base_height_flat_m`",
            "> 0",
        ),
        (
            "[crouch.postures.flat]",
            "[crouch.postures.level]",
            "`crouch.postures`",
            "posture `flat` is needed",
        ),
        (
            "r_elbow_pitch = -30.0",
            "r_elbow_pitch = -300.0",
            "`crouch.common_deg.r_elbow_pitch`",
            "|deg| <= 180",
        ),
        (
            "r_elbow_pitch = -30.0",
            "r_elbow = -30.0",
            "`crouch.common_deg.r_elbow`",
            "not a joint of joint_groups",
        ),
        (
            "r_knee = 70.0",
            "r_knee = inf",
            "`crouch.postures.stairs.r_knee`",
            "finite",
        ),
        (
            "r_knee = 70.0",
            "r_knee = 70.0\nr_shoulder_pitch = 90.0",
            "`crouch.postures.stairs.r_shoulder_pitch`",
            "already set in crouch.common_deg",
        ),
    ]);
}

#[test]
fn safety_and_gains_are_checked() {
    assert_edits_refused(&[
        (
            "max_tilt_deg = 30.0",
            "max_tilt_deg = 95.0",
            "`safety.max_tilt_deg`",
            "(0, 90]",
        ),
        (
            "max_com_drop_m = 0.08",
            "max_com_drop_m = 0.0",
            "`safety.max_com_drop_m`",
            "(0, 1]",
        ),
        (
            "joint_limit_margin_rad = 0.05",
            "joint_limit_margin_rad = nan",
            "`safety.joint_limit_margin_rad`",
            "",
        ),
        (
            "max_joint_speed = 50.0",
            "max_joint_speed = -1.0",
            "`safety.max_joint_speed`",
            "",
        ),
        (
            "safe_damping = 0.05",
            "safe_damping = 2.0",
            "`safety.safe_damping`",
            "[0, 1]",
        ),
        (
            "safe_damping_ms = 500",
            "safe_damping_ms = 0",
            "`safety.safe_damping_ms`",
            "> 0",
        ),
        ("k_x = 30.0", "k_x = -0.1", "`gains.k_x`", ">= 0"),
        (
            "k_theta = 50.0",
            "k_theta = -1.0",
            "`gains.k_theta`",
            ">= 0",
        ),
        ("k_w = 200.0", "k_w = inf", "`gains.k_w`", "finite"),
    ]);
    // k_theta = 0 is allowed (the paper has no posture term), the others must be > 0.
    RobotDescription::from_toml_str(&edited("k_theta = 50.0", "k_theta = 5.0")).unwrap();
}

#[test]
fn the_model_check_names_what_the_urdf_lacks() {
    let model = hoap2();
    let check = |text: &str| -> String {
        let r = RobotDescription::from_toml_str(text).expect("valid on its own");
        match r.check_model(&model) {
            Err(e) => e.to_string(),
            Ok(()) => panic!("accepted by the model check:\n{text}"),
        }
    };
    let cases = [
        (
            "\"r_hip_yaw\", \"r_hip_roll\"",
            "\"r_hip_twist\", \"r_hip_roll\"",
            "`joint_groups.legs[0]`",
            "r_hip_twist",
        ),
        (
            "hands = [\"r_hand_ee\", \"l_hand_ee\"]",
            "hands = [\"r_hand_ee\", \"l_palm\"]",
            "`end_effectors.hands`",
            "l_palm",
        ),
        // hoap2.urdf: knee limits [0, 130] deg.
        (
            "r_knee = 70.0",
            "r_knee = -10.0",
            "`crouch.postures.stairs.r_knee`",
            "outside the URDF limits",
        ),
    ];
    for (old, new, field, why) in cases {
        let e = check(&edited(old, new));
        assert!(
            e.contains(field) && e.contains(why),
            "`{old}` -> `{new}`: {e}"
        );
    }
    let e = check(
        &edited("frame = \"l_sole\"", "frame = \"l_toe_tip\"").replacen(
            "\"r_sole\", \"l_sole\"]",
            "\"r_sole\", \"l_toe_tip\"]",
            1,
        ),
    );
    assert!(e.contains("`contacts`") && e.contains("l_toe_tip"), "{e}");
    // A 25-joint model against the 20-joint description.
    let m25 = dcmwalk::model::Model::<25>::from_urdf_file(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/hoap2_25.urdf"),
    )
    .unwrap();
    let e = RobotDescription::hoap2()
        .unwrap()
        .check_model(&m25)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`joint_count`") && e.contains("the model has 25 joints"),
        "{e}"
    );
}

#[test]
fn a_missing_file_names_its_path() {
    let e = RobotDescription::load("models/no_such_robot.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("cannot read robot description models/no_such_robot.toml"),
        "{e}"
    );
}
