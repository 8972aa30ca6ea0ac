//! Any robot from its URDF (issue 15): the joint-count dispatch and its error, frames added by a
//! description, point masses on fixed joints, `package://` resolution, the extra-frame checks,
//! and the three descriptions of models/ (g1, talos, bolt) parsed and valid on their own. Their
//! models against Pinocchio: tests/integration/rbd_golden_robots.rs; the CLI on the real URDFs:
//! harness/tests/test_robots.py (both need example-robot-data, the venv).
#[allow(unused_imports)] // the shared helpers' re-exports this test does not use
use crate::common;

use crate::common::urdf::{joint, robot};
use dcmwalk::dispatch_joint_count;
use dcmwalk::model::{urdf_joint_count, Model, ModelError, SUPPORTED_JOINT_COUNTS};
use dcmwalk::rbd::{self, Data, RobotState};
use dcmwalk::robot::{RobotDescription, RobotError, HOAP2_TOML};
use glam::{DMat3, DQuat, DVec3};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

const GOOD_LINK: &str = r#"<inertial><origin xyz="0.01 0 0.05" rpy="0 0 0"/><mass value="1.5"/>
<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial>"#;

fn link(name: &str) -> String {
    common::urdf::link(name, GOOD_LINK)
}

/// A chain of `n` revolute joints (links `l0` … `ln`).
fn chain(n: usize) -> String {
    let mut p: Vec<String> = (0..=n).map(|i| link(&format!("l{i}"))).collect();
    for i in 0..n {
        p.push(joint(
            &format!("j{i}"),
            "revolute",
            &format!("l{i}"),
            &format!("l{}", i + 1),
        ));
    }
    robot(&p)
}

/// `(NJ, NV)` of the instantiation the dispatch picks.
fn sizes<const NJ: usize, const NV: usize>() -> (usize, usize) {
    (NJ, NV)
}

#[test]
fn every_supported_count_dispatches_to_its_instantiation() {
    assert_eq!(SUPPORTED_JOINT_COUNTS, [6, 20, 25, 29, 32]);
    for n in SUPPORTED_JOINT_COUNTS {
        let (nj, nv) = dispatch_joint_count!(n, sizes()).expect("supported");
        assert_eq!((nj, nv), (n, n + 6));
    }
}

#[test]
fn an_unsupported_count_is_refused_listing_the_supported_ones() {
    let found = urdf_joint_count(&chain(3)).unwrap();
    assert_eq!(found, 3);
    let e = dispatch_joint_count!(found, sizes()).unwrap_err();
    assert!(
        matches!(&e, ModelError::UnsupportedJointCount { found: 3, supported } if supported == &SUPPORTED_JOINT_COUNTS),
        "{e}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("3 revolute joints") && msg.contains("[6, 20, 25, 29, 32]"),
        "{msg}"
    );
    // A subset (code that compiles only for some sizes) names its own sizes.
    assert_eq!(
        dispatch_joint_count!(in [20 26] [29 35]; 29, sizes()).unwrap(),
        (29, 35)
    );
    let e = dispatch_joint_count!(in [20 26] [29 35]; 6, sizes()).unwrap_err();
    assert!(e.to_string().contains("[20, 29]"), "{e}");
    // The joint count of a malformed file is the loader's error, not a count.
    assert!(matches!(
        urdf_joint_count("<robot"),
        Err(ModelError::Parse(_))
    ));
}

#[test]
fn an_added_frame_moves_with_its_parent() {
    let mut m = Model::<2>::from_urdf_str(&chain(2)).unwrap();
    let parent = m.frame_id("l2").unwrap();
    let rot = DMat3::from_rotation_z(0.3);
    let off = DVec3::new(0.01, -0.02, -0.035);
    let f = m.add_frame("sole", parent, off, rot).unwrap();
    assert_eq!(m.frame_id("sole").unwrap(), f);
    let mut d = Data::<2, 8>::new(&m);
    let st = RobotState::<2> {
        r_base_w: DVec3::new(0.1, 0.2, 0.3),
        quat_base_w: DQuat::from_rotation_x(0.4),
        theta: nalgebra::SVector::from([0.5, -0.7]),
        ..RobotState::default()
    };
    rbd::kinematics(&m, &mut d, &st);
    let (p_parent, r_parent) = rbd::frame_placement(&m, &d, parent);
    let (p, r) = rbd::frame_placement(&m, &d, f);
    assert!((p - (p_parent + r_parent * off)).length() < 1e-15, "{p}");
    let dr = (r - r_parent * rot).to_cols_array();
    assert!(dr.iter().all(|x| x.abs() < 1e-15), "{dr:?}");
    let e = m
        .add_frame("l1", parent, DVec3::ZERO, DMat3::IDENTITY)
        .unwrap_err();
    assert!(
        matches!(&e, ModelError::DuplicateFrame { name } if name == "l1"),
        "{e}"
    );
}

#[test]
fn a_point_mass_is_allowed_on_a_fixed_joint_only() {
    let point = r#"<inertial><mass value="0.01"/>
<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>"#;
    let base = chain(2).replace("</robot>", "");
    let fixed = format!(
        "{base}{}{}</robot>",
        common::urdf::link("cam", point),
        joint("cam_joint", "fixed", "l2", "cam")
    );
    let m = Model::<2>::from_urdf_str(&fixed).expect("point mass on a fixed joint");
    assert!((m.total_mass() - (3.0 * 1.5 + 0.01)).abs() < 1e-12);
    assert!((m.bodies[1].inertia.mass - 1.51).abs() < 1e-12);
    let moving = format!(
        "{base}{}{}</robot>",
        common::urdf::link("cam", point),
        joint("cam_joint", "revolute", "l2", "cam")
    );
    let e = Model::<3>::from_urdf_str(&moving).unwrap_err();
    assert!(
        matches!(&e, ModelError::InertiaNotPositiveDefinite { link } if link == "cam"),
        "{e}"
    );
}

/// HOAP-2's description with `old` replaced by `new` (`old` must occur once).
fn edited(old: &str, new: &str) -> String {
    assert_eq!(HOAP2_TOML.matches(old).count(), 1, "`{old}` not unique");
    HOAP2_TOML.replacen(old, new, 1)
}

/// A temporary directory unique to this test run.
fn tmp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dcmwalk_robots_{tag}_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn package_urls_resolve_in_the_package_directories() {
    let models = root().join("models");
    // A package `pkgA/urdf/x.urdf` in the second of two directories.
    let (d1, d2) = (tmp_dir("pkg1"), tmp_dir("pkg2"));
    std::fs::create_dir_all(d2.join("pkgA/urdf")).unwrap();
    std::fs::copy(models.join("hoap2.urdf"), d2.join("pkgA/urdf/x.urdf")).unwrap();
    let r = RobotDescription::from_toml_str(&edited(
        "urdf = \"hoap2.urdf\"",
        "urdf = \"package://pkgA/urdf/x.urdf\"",
    ))
    .unwrap();
    let dirs = [d1.clone(), d2.clone()];
    assert_eq!(
        r.resolve_urdf(Path::new("/nowhere"), &dirs).unwrap(),
        d2.join("pkgA/urdf/x.urdf")
    );
    let m = r.load_model::<20>(Path::new("/nowhere"), &dirs).unwrap();
    assert_eq!(m.joint_names[0], "r_hip_yaw");
    // Not found: the error names the field, the URL and the searched directories.
    let e = r
        .resolve_urdf(Path::new("/nowhere"), &dirs[..1])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`urdf`")
            && e.contains("package://pkgA/urdf/x.urdf")
            && e.contains(&d1.display().to_string())
            && e.contains("--package-path"),
        "{e}"
    );
    for bad in [
        "package://",
        "package:///x.urdf",
        "package://pkgA/../x.urdf",
    ] {
        let r = RobotDescription::from_toml_str(&edited(
            "urdf = \"hoap2.urdf\"",
            &format!("urdf = \"{bad}\""),
        ))
        .unwrap();
        let e = r.resolve_urdf(&models, &dirs).unwrap_err().to_string();
        assert!(e.contains("want package://<package>/<path>"), "{bad}: {e}");
    }
    // A relative path stays relative to the description's directory.
    let hoap2 = RobotDescription::hoap2().unwrap();
    assert_eq!(
        hoap2.resolve_urdf(&models, &[]).unwrap(),
        models.join("hoap2.urdf")
    );
    let _ = std::fs::remove_dir_all(d1);
    let _ = std::fs::remove_dir_all(d2);
}

/// HOAP-2's description with an `[[extra_frames]]` table appended.
fn with_extra(frames: &str) -> String {
    format!("{HOAP2_TOML}\n{frames}")
}

#[test]
fn extra_frames_are_added_and_checked() {
    let models = root().join("models");
    let t = with_extra(
        "[[extra_frames]]\nname = \"r_toe\"\nparent = \"r_sole\"\nxyz_m = [0.058, 0.0, 0.0]\n\
         rpy_deg = [0.0, 0.0, 90.0]\n",
    );
    let r = RobotDescription::from_toml_str(&t).unwrap();
    let m = r.load_model::<20>(&models, &[]).unwrap();
    let (toe, sole) = (m.frame_id("r_toe").unwrap(), m.frame_id("r_sole").unwrap());
    let mut d = Data::<20, 26>::new(&m);
    rbd::kinematics(&m, &mut d, &RobotState::default());
    let (p_toe, r_toe) = rbd::frame_placement(&m, &d, toe);
    let (p_sole, _) = rbd::frame_placement(&m, &d, sole);
    assert!((p_toe - p_sole - DVec3::new(0.058, 0.0, 0.0)).length() < 1e-15);
    assert!((r_toe * DVec3::X - DVec3::Y).length() < 1e-15);
    // Each bad entry names its field.
    let cases = [
        ("name = \"\"\nparent = \"r_sole\"\nxyz_m = [0.0, 0.0, 0.0]\nrpy_deg = [0.0, 0.0, 0.0]", "extra_frames[0].name", "empty"),
        ("name = \"x\"\nparent = \"\"\nxyz_m = [0.0, 0.0, 0.0]\nrpy_deg = [0.0, 0.0, 0.0]", "extra_frames[0].parent", "empty"),
        ("name = \"x\"\nparent = \"r_sole\"\nxyz_m = [0.0, 0.0, 11.0]\nrpy_deg = [0.0, 0.0, 0.0]", "extra_frames[0].xyz_m", "|v| <= 10 m"),
        ("name = \"x\"\nparent = \"r_sole\"\nxyz_m = [0.0, 0.0, 0.0]\nrpy_deg = [0.0, 400.0, 0.0]", "extra_frames[0].rpy_deg", "|v| <= 360 deg"),
        ("name = \"x\"\nparent = \"r_sole\"\nxyz_m = [0.0, 0.0]\nrpy_deg = [0.0, 0.0, 0.0]", "xyz_m", "length 2"),
        ("name = \"x\"\nparent = \"r_sole\"\nxyz_m = [0.0, 0.0, 0.0]", "rpy_deg", "missing field"),
    ];
    for (body, field, why) in cases {
        let e = match RobotDescription::from_toml_str(&with_extra(&format!(
            "[[extra_frames]]\n{body}\n"
        ))) {
            Ok(_) => panic!("accepted: {body}"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains(field) && e.contains(why), "{body}: {e}");
    }
    let twice = "[[extra_frames]]\nname = \"x\"\nparent = \"r_sole\"\nxyz_m = [0.0, 0.0, 0.0]\nrpy_deg = [0.0, 0.0, 0.0]\n";
    let e = RobotDescription::from_toml_str(&with_extra(&format!("{twice}{twice}")))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("extra_frames[1].name") && e.contains("listed twice"),
        "{e}"
    );
    // Against the model: an unknown parent, a name the URDF already has.
    for (body, field, why) in [
        (
            "name = \"x\"\nparent = \"r_heel\"",
            "extra_frames[0].parent",
            "`r_heel` is not in the URDF",
        ),
        (
            "name = \"l_sole\"\nparent = \"r_sole\"",
            "extra_frames[0].name",
            "'l_sole' already exists",
        ),
    ] {
        let r = RobotDescription::from_toml_str(&with_extra(&format!(
            "[[extra_frames]]\n{body}\nxyz_m = [0.0, 0.0, 0.0]\nrpy_deg = [0.0, 0.0, 0.0]\n"
        )))
        .unwrap();
        let e = r.load_model::<20>(&models, &[]).unwrap_err();
        assert!(matches!(e, RobotError::Invalid { .. }), "{e}");
        let e = e.to_string();
        assert!(e.contains(field) && e.contains(why), "{body}: {e}");
    }
}

#[test]
fn the_other_robots_descriptions_are_valid() {
    for (name, nj, urdf) in [
        (
            "g1",
            29,
            "package://example-robot-data/robots/g1_description/urdf/g1_29dof_rev_1_0.urdf",
        ),
        (
            "talos",
            32,
            "package://example-robot-data/robots/talos_data/robots/talos_reduced.urdf",
        ),
        (
            "bolt",
            6,
            "package://example-robot-data/robots/bolt_description/robots/bolt.urdf",
        ),
    ] {
        let r = RobotDescription::load(root().join(format!("models/{name}.toml")))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(
            (r.name.as_str(), r.joint_count, r.urdf.as_str()),
            (name, nj, urdf)
        );
        assert!(SUPPORTED_JOINT_COUNTS.contains(&r.joint_count));
        assert_eq!(r.end_effectors.feet.len(), 2, "{name}: a biped");
    }
}

#[test]
fn armature_is_set_by_joint_name_and_checked() {
    let models = root().join("models");
    let t = format!("{HOAP2_TOML}\n[armature]\nr_knee = 0.002\nl_hip_yaw = 0.0005\n");
    let m = RobotDescription::from_toml_str(&t)
        .unwrap()
        .load_model::<20>(&models, &[])
        .unwrap();
    let k = m.joint_index("r_knee").unwrap();
    let h = m.joint_index("l_hip_yaw").unwrap();
    assert_eq!((m.armature[k], m.armature[h]), (0.002, 0.0005));
    let listed = m.armature.iter().filter(|a| **a != 0.0).count();
    assert_eq!(listed, 2, "a joint not listed has none: {:?}", m.armature);
    // HOAP-2's own description has none.
    let plain = RobotDescription::hoap2()
        .unwrap()
        .load_model::<20>(&models, &[])
        .unwrap();
    assert!(plain.armature.iter().all(|a| *a == 0.0));
    for (entry, why) in [
        ("r_kneee = 0.002", "joint `r_kneee` is not in the URDF"),
        ("r_knee = -0.002", "must be finite and >= 0"),
        ("r_knee = nan", "must be finite and >= 0"),
    ] {
        let t = format!("{HOAP2_TOML}\n[armature]\n{entry}\n");
        let e = RobotDescription::from_toml_str(&t)
            .unwrap()
            .load_model::<20>(&models, &[])
            .unwrap_err()
            .to_string();
        let name = entry.split(' ').next().unwrap();
        assert!(
            e.contains(&format!("armature.{name}")) && e.contains(why),
            "{entry}: {e}"
        );
    }
}

#[test]
fn the_armature_torque_is_the_armature_times_the_joint_acceleration() {
    use dcmwalk::control::torque::add_armature_torques;
    use nalgebra::SVector;
    let mut tau = SVector::<f64, 3>::new(1.0, 1.0, -2.0);
    add_armature_torques(&mut tau, &[0.0, 0.5, 0.25], &[7.0, 2.0, -4.0]);
    assert_eq!(tau, SVector::<f64, 3>::new(1.0, 2.0, -3.0));
    // A joint without armature keeps its torque bit for bit (-0.0 stays -0.0).
    let mut z = SVector::<f64, 1>::new(-0.0);
    add_armature_torques(&mut z, &[0.0], &[5.0]);
    assert!(z[0] == 0.0 && z[0].is_sign_negative());
}
