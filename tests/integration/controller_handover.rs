//! Setup from a hand-over state whose soles are not level (a restart mid-walk, docs/daemon.md
//! "Restart"): standing takes each sole as measured up to `STAND_MAX_SOLE_DZ_M`, a walk needs
//! them level within `WALK_MAX_SOLE_DZ_M`; beyond, setup refuses naming both heights.
#[allow(unused_imports)] // the shared helpers' re-exports this test does not use
use crate::common;

use crate::common::*;
use dcmwalk::controller::{
    Controller, ControllerConfig, Scenario, SetupError, STAND_MAX_SOLE_DZ_M, WALK_MAX_SOLE_DZ_M,
};
use dcmwalk::rbd::{frame_placement, kinematics, posture, Data, RobotState};
use glam::DVec3;

/// The crouch with the left leg shortened by bending its knee `x` deg more (hip and ankle
/// `x/2` each: the sole stays level), base upright, the right sole on z = 0. Returns the
/// state and the left sole's height above the right one (m).
fn left_foot_raised(x: f64) -> (RobotState<NJ>, f64) {
    let model = hoap2();
    let joints = [
        ("r_hip_pitch", -30.0),
        ("r_knee", 60.0),
        ("r_ankle_pitch", -30.0),
        ("l_hip_pitch", -30.0 - 0.5 * x),
        ("l_knee", 60.0 + x),
        ("l_ankle_pitch", -30.0 - 0.5 * x),
        ("r_shoulder_pitch", 100.0),
        ("r_elbow_pitch", -30.0),
        ("l_shoulder_pitch", 100.0),
        ("l_elbow_pitch", -30.0),
    ];
    let theta = posture::posture_from_deg(&model, &joints).expect("joint names");
    let mut s = RobotState::<NJ> {
        theta,
        ..Default::default()
    };
    let mut d = Data::<NJ, NV>::new(&model);
    kinematics(&model, &mut d, &s);
    let z = |d: &Data<NJ, NV>, f| frame_placement(&model, d, model.frame_id(f).unwrap()).0.z;
    s.r_base_w = DVec3::new(0.0, 0.0, -z(&d, "r_sole"));
    kinematics(&model, &mut d, &s);
    let dz = z(&d, "l_sole") - z(&d, "r_sole");
    (s, dz)
}

fn setup(scenario: Scenario, s0: &RobotState<NJ>) -> Result<Controller<NJ, NV>, SetupError> {
    let cfg = ControllerConfig {
        scenario,
        ..Default::default()
    };
    Controller::new(common::hoap2_spec(), cfg, s0)
}

#[test]
fn standing_takes_soles_a_few_mm_apart_as_measured_a_walk_refuses_them() {
    let (s0, dz) = left_foot_raised(2.0);
    assert!(
        WALK_MAX_SOLE_DZ_M < dz && dz < STAND_MAX_SOLE_DZ_M,
        "dz = {dz}"
    );
    let mut c = setup(Scenario::Stand, &s0).expect("standing on soles a few mm apart");
    c.tick(0.0, &s0).expect("tick");
    let r = *c.report();
    // the tick runs on the soles as given and the two wrenches carry the weight
    assert!((r.r_sole_left_w.z - r.r_sole_right_w.z - dz).abs() < 1e-12);
    assert!(r.f_right_w[2] + r.f_left_w[2] > 50.0, "{r:?}");
    match setup(Scenario::Flat, &s0) {
        Err(SetupError::SolesApart {
            dz_mm,
            limit_mm,
            what: "walk",
            ..
        }) => {
            assert!((dz_mm - dz * 1e3).abs() < 1e-9 && limit_mm == WALK_MAX_SOLE_DZ_M * 1e3)
        }
        other => panic!("walk from soles {dz} m apart: {:?}", other.err()),
    }
}

#[test]
fn standing_refuses_a_foot_off_the_ground_naming_both_heights() {
    let (s0, dz) = left_foot_raised(8.0);
    assert!(dz > STAND_MAX_SOLE_DZ_M, "dz = {dz}");
    let e = setup(Scenario::Stand, &s0).err().expect("refused");
    let msg = e.to_string();
    assert!(
        matches!(
            e,
            SetupError::SolesApart {
                what: "standing",
                ..
            }
        ),
        "{msg}"
    );
    assert!(
        msg.contains("single support") && msg.contains(&format!("{:.2} mm", dz * 1e3)),
        "{msg}"
    );
}
