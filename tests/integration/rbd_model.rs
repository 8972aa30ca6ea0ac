//! Model loading: HOAP-2 figures (models/README.md), genericity, every ModelError.
#[allow(unused_imports)] // the shared helpers' re-exports this test does not use
use crate::common;

use crate::common::hoap2;
use crate::common::urdf::{joint, robot};
use dcmwalk::model::{Model, ModelError, HOAP2_NJ, HOAP2_NV};
use dcmwalk::rbd::{self, posture, Data, Hoap2Data};

fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn hoap2_figures_match_check_py() {
    let model = hoap2();
    let mut data = Hoap2Data::new(&model);
    // models/README.md: 6.2432 kg; the URDF's four frame links add 4e-6 kg.
    assert!(
        (model.total_mass() - 6.2432).abs() < 5e-5,
        "mass {}",
        model.total_mass()
    );
    let feet = [
        model.frame_id("r_sole").unwrap(),
        model.frame_id("l_sole").unwrap(),
    ];
    let z0 = posture::com_height_above_feet(&model, &mut data, &nalgebra::SVector::zeros(), &feet);
    assert!((z0 - 0.27110).abs() < 5e-5, "q = 0: {z0}");
    let desc = dcmwalk::robot::RobotDescription::hoap2().unwrap();
    let crouch = posture::crouch(&model, &desc, "flat").unwrap();
    let z_bar = posture::com_height_above_feet(&model, &mut data, &crouch, &feet);
    assert!((z_bar - 0.24006).abs() < 5e-5, "crouch: {z_bar}");
    // CoM at q = 0 in the base frame (models/README.md): (4.50, −0.01, 34.10) mm.
    rbd::kinematics(&model, &mut data, &rbd::RobotState::default());
    rbd::com(&model, &mut data);
    let c = data.r_com_w * 1e3;
    assert!(
        (c.x - 4.50).abs() < 0.01 && (c.y + 0.01).abs() < 0.01 && (c.z - 34.10).abs() < 0.01,
        "{c}"
    );
}

#[test]
fn hoap2_structure() {
    let model = hoap2();
    assert_eq!(HOAP2_NV, HOAP2_NJ + 6);
    assert_eq!(model.joint_names[0], "r_hip_yaw");
    assert_eq!(model.joint_names[19], "l_elbow_pitch");
    assert_eq!(model.joint_index("r_knee").unwrap(), 3);
    assert!(matches!(
        model.joint_index("nope"),
        Err(ModelError::UnknownJoint { .. })
    ));
    assert_eq!(model.base_link, "base_link");
    assert!((model.upper[3] - 2.251475).abs() < 1e-12 && model.lower[3] == 0.0);
    assert_eq!(model.velocity[0], 5.0);
    assert_eq!(model.effort[0], 9.0);
    // Fixed frame: r_sole on the r_foot body (joint 5), 37 mm below it.
    let f = model.frame(model.frame_id("r_sole").unwrap()).unwrap();
    assert_eq!(f.body, Some(5));
    assert!((f.translation - glam::DVec3::new(0.0, 0.0, -0.037)).length() < 1e-15);
    // Its 1e-6 kg were merged into r_foot (0.136753 kg).
    assert!((model.bodies[5].inertia.mass - 0.136754).abs() < 1e-12);
    let err = model.frame_id("nonexistent_frame").unwrap_err();
    assert!(err.to_string().contains("nonexistent_frame"), "{err}");
}

#[test]
fn hoap2_25_loads_generically() {
    let model =
        Model::<25>::from_urdf_file(root().join("models/hoap2_25.urdf")).expect("25-joint model");
    let mut data = Data::<25, 31>::new(&model);
    assert!(
        (model.total_mass() - 6.3376).abs() < 5e-5,
        "{}",
        model.total_mass()
    );
    // Shoulders hang from the torso (waist_pitch body), and the topological order puts it first.
    let waist = model.joint_index("waist_pitch").unwrap();
    let sh = model.joint_index("r_shoulder_pitch").unwrap();
    assert_eq!(model.bodies[sh].parent, Some(waist));
    let desc = dcmwalk::robot::RobotDescription::load(root().join("models/hoap2_25.toml")).unwrap();
    let crouch = posture::crouch(&model, &desc, "flat").unwrap();
    let feet = [
        model.frame_id("r_sole").unwrap(),
        model.frame_id("l_sole").unwrap(),
    ];
    let z = posture::com_height_above_feet(&model, &mut data, &crouch, &feet);
    assert!((z - 0.2389).abs() < 1e-4, "25-joint crouch CoM height {z}");
    // The 20-joint file is refused as a 25-joint model.
    let e = Model::<25>::from_urdf_file(root().join("models/hoap2.urdf")).unwrap_err();
    assert!(
        matches!(
            e,
            ModelError::JointCount {
                found: 20,
                expected: 25
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("found 20") && e.to_string().contains("expected 25"));
}

// ---- error cases on small URDF strings ----

const GOOD_LINK: &str = r#"<inertial><origin xyz="0 0 0.1"/><mass value="1"/>
<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#;

fn link(name: &str) -> String {
    common::urdf::link(name, GOOD_LINK)
}

fn two_joint() -> Vec<String> {
    vec![
        link("a"),
        link("b"),
        link("c"),
        joint("j1", "revolute", "a", "b"),
        joint("j2", "revolute", "b", "c"),
    ]
}

fn err2(parts: &[String]) -> ModelError {
    Model::<2>::from_urdf_str(&robot(parts)).expect_err("must fail")
}

#[test]
fn small_urdf_loads() {
    let m = Model::<2>::from_urdf_str(&robot(&two_joint())).unwrap();
    assert_eq!(m.joint_names, ["j1".to_string(), "j2".to_string()]);
    assert!((m.total_mass() - 3.0).abs() < 1e-15);
    // Continuous joints count as revolute with infinite limits.
    let mut p = two_joint();
    p[4] = joint("j2", "continuous", "b", "c");
    let m = Model::<2>::from_urdf_str(&robot(&p)).unwrap();
    assert!(m.upper[1].is_infinite() && m.lower[1].is_infinite());
}

#[test]
fn error_wrong_joint_count() {
    let e = Model::<3>::from_urdf_str(&robot(&two_joint())).unwrap_err();
    assert!(matches!(
        e,
        ModelError::JointCount {
            found: 2,
            expected: 3
        }
    ));
    assert!(e.to_string().contains("found 2, expected 3"), "{e}");
}

#[test]
fn error_unsupported_joint_type() {
    for kind in ["prismatic", "floating", "planar"] {
        let mut p = two_joint();
        p[4] = joint("slider", kind, "b", "c");
        let e = err2(&p);
        assert!(
            matches!(&e, ModelError::UnsupportedJointType { joint, .. } if joint == "slider"),
            "{e}"
        );
        assert!(
            e.to_string().contains("slider") && e.to_string().contains(kind),
            "{e}"
        );
    }
}

#[test]
fn error_missing_link() {
    let mut p = two_joint();
    p[4] = joint("j2", "revolute", "b", "ghost");
    let e = err2(&p);
    assert!(
        matches!(&e, ModelError::MissingLink { joint, link } if joint == "j2" && link == "ghost"),
        "{e}"
    );
    assert!(e.to_string().contains("ghost") && e.to_string().contains("j2"));
}

#[test]
fn error_duplicate_link() {
    let mut p = two_joint();
    p.push(link("b"));
    let e = err2(&p);
    assert!(
        matches!(&e, ModelError::DuplicateLink { link } if link == "b"),
        "{e}"
    );
    assert!(e.to_string().contains("'b'"));
}

#[test]
fn error_duplicate_joint() {
    let mut p = two_joint();
    p[4] = joint("j1", "revolute", "b", "c");
    assert!(matches!(err2(&p), ModelError::DuplicateJoint { joint } if joint == "j1"));
}

#[test]
fn error_non_positive_mass() {
    for mass in ["0", "-1"] {
        let mut p = two_joint();
        p[2] = common::urdf::link(
            "c",
            &format!(
                r#"<inertial><mass value="{mass}"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#
            ),
        );
        let e = err2(&p);
        assert!(
            matches!(&e, ModelError::NonPositiveMass { link, .. } if link == "c"),
            "{e}"
        );
        assert!(e.to_string().contains("'c'"));
    }
    // A massless link on a fixed joint is a pure frame: allowed.
    let mut p = two_joint();
    p.push(common::urdf::link("tip", ""));
    p.push(joint("tip_joint", "fixed", "c", "tip"));
    let m = Model::<2>::from_urdf_str(&robot(&p)).unwrap();
    assert!(m.frame_id("tip").is_ok());
}

#[test]
fn error_inertia_not_positive_definite() {
    let mut p = two_joint();
    p[1] = common::urdf::link(
        "b",
        r#"<inertial><mass value="1"/><inertia ixx="0.01" ixy="0.02" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#,
    );
    let e = err2(&p);
    assert!(
        matches!(&e, ModelError::InertiaNotPositiveDefinite { link } if link == "b"),
        "{e}"
    );
}

#[test]
fn error_no_single_root() {
    let mut p = two_joint();
    p.push(link("orphan"));
    let e = err2(&p);
    assert!(
        matches!(&e, ModelError::NoSingleRoot { roots } if roots.len() == 2),
        "{e}"
    );
    assert!(e.to_string().contains("orphan"));
    // A link with two parents.
    let mut p = two_joint();
    p.push(link("d"));
    p.push(joint("j3", "fixed", "a", "c"));
    assert!(matches!(err2(&p), ModelError::MultipleParents { link } if link == "c"));
}

#[test]
fn error_frame_does_not_exist() {
    let m = Model::<2>::from_urdf_str(&robot(&two_joint())).unwrap();
    let e = m.frame_id("r_sole").unwrap_err();
    assert!(matches!(&e, ModelError::UnknownFrame { name } if name == "r_sole"));
    assert_eq!(e.to_string(), "frame 'r_sole' does not exist in the model");
}

#[test]
fn error_parse_and_io() {
    assert!(matches!(
        Model::<2>::from_urdf_str("<robot"),
        Err(ModelError::Parse(_))
    ));
    let e = Model::<2>::from_urdf_file("no/such/file.urdf").unwrap_err();
    assert!(matches!(e, ModelError::Io { .. }) && e.to_string().contains("no/such/file.urdf"));
}

#[test]
fn fixed_joint_merge_matches_single_body() {
    // Body c split into c + a fixed child cc must give the same merged inertia as one link.
    let mut p = two_joint();
    p[2] = common::urdf::link(
        "c",
        r#"<inertial><origin xyz="0 0 0.1"/><mass value="0.5"/><inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/></inertial>"#,
    );
    p.push(common::urdf::link(
        "cc",
        r#"<inertial><origin xyz="0 0 -0.1" rpy="0 0 1.5707963267948966"/><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/></inertial>"#,
    ));
    p.push(joint("cc_joint", "fixed", "c", "cc")); // origin z = 0.2: cc CoM at z = 0.1 in c
    let m = Model::<2>::from_urdf_str(&robot(&p)).unwrap();
    let b = &m.bodies[1].inertia;
    assert!((b.mass - 1.0).abs() < 1e-15);
    assert!((b.com_b - glam::DVec3::new(0.0, 0.0, 0.1)).length() < 1e-15);
    // cc rotated 90° about z: its ixx/iyy swap → (0.004, 0.001, 0.004); both at the merged CoM.
    let want = glam::DMat3::from_diagonal(glam::DVec3::new(0.008, 0.005, 0.008));
    assert!(
        b.inertia_com_b.abs_diff_eq(want, 1e-15),
        "{:?}",
        b.inertia_com_b
    );
    // Frame of cc: on body 1, 0.2 above its origin.
    let f = m.frame(m.frame_id("cc").unwrap()).unwrap();
    assert_eq!(f.body, Some(1));
    assert!((f.translation.z - 0.2).abs() < 1e-15);
    let _ = HOAP2_NJ;
}

#[test]
fn error_kinematic_loop_and_axis() {
    let mut p = two_joint();
    p.push(link("x"));
    p.push(link("y"));
    p.push(joint("jx", "fixed", "x", "y"));
    p.push(joint("jy", "fixed", "y", "x"));
    let e = err2(&p);
    assert!(
        matches!(&e, ModelError::KinematicLoop { link } if link == "x" || link == "y"),
        "{e}"
    );
    let mut p = two_joint();
    p[4] = p[4].replace(r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="0 0 0"/>"#);
    assert!(matches!(err2(&p), ModelError::InvalidAxis { joint } if joint == "j2"));
}
