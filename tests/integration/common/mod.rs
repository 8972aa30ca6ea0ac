//! Shared test helpers: the HOAP-2 model, sole and crouch state; the model plant of `dcmwalk::sim`.
#![allow(dead_code)]

use dcmwalk::contact::SoleRect;
use dcmwalk::geom::to_na;
use dcmwalk::model::{Model, HOAP2_NJ, HOAP2_NV};
use dcmwalk::rbd::{frame_placement, kinematics, posture, Data, RobotState};
use dcmwalk::robot::{RobotDescription, RobotSpec};
use glam::DVec3;
use nalgebra::Vector3;

pub mod rbd_inputs;
pub mod urdf;

pub const NJ: usize = HOAP2_NJ;
pub const NV: usize = HOAP2_NV;

/// Repository root (tests run with the package root as working directory).
pub fn urdf_path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/hoap2.urdf")
}

pub fn hoap2() -> Model<NJ> {
    Model::from_urdf_file(urdf_path()).expect("models/hoap2.urdf loads")
}

/// The `[walk]` table of a TOML text.
pub fn walk(toml_text: &str) -> dcmwalk::plan::WalkConfig {
    #[derive(serde::Deserialize)]
    struct F {
        walk: dcmwalk::plan::WalkConfig,
    }
    toml::from_str::<F>(toml_text).expect("valid TOML").walk
}

/// HOAP-2's sole rectangle, from its robot description (`models/hoap2.toml`; parsed once).
pub fn hoap2_sole() -> SoleRect {
    static SOLE: std::sync::OnceLock<SoleRect> = std::sync::OnceLock::new();
    *SOLE.get_or_init(|| {
        RobotDescription::hoap2()
            .and_then(|r| r.foot_contact())
            .expect("models/hoap2.toml gives the feet's contact")
            .sole
    })
}

/// HOAP-2's robot spec (`models/hoap2.toml` with `models/hoap2.urdf`; resolved once).
pub fn hoap2_spec() -> &'static RobotSpec<NJ> {
    static SPEC: std::sync::OnceLock<RobotSpec<NJ>> = std::sync::OnceLock::new();
    SPEC.get_or_init(|| {
        RobotSpec::from_model(
            RobotDescription::hoap2().expect("models/hoap2.toml"),
            hoap2(),
        )
        .expect("HOAP-2's spec")
    })
}

/// HOAP-2's feet frame names (right, left), its description's `end_effectors.feet`.
pub const HOAP2_FEET: [&str; 2] = ["r_sole", "l_sole"];

/// HOAP-2's initial stance of the paper: sole frames at (0, ±0.039, 0) (method.md §3).
pub fn hoap2_initial_feet() -> dcmwalk::plan::InitialFeet {
    dcmwalk::plan::InitialFeet::new(
        Vector3::new(0.0, 0.039, 0.0),
        Vector3::new(0.0, -0.039, 0.0),
    )
}

/// Standard gravity along −z (m/s²), the models' (`Model::gravity`).
pub const G: f64 = 9.81;

/// The paper's crouch (method.md §3) with joint angles `legs_deg` = (hip, knee, ankle) pitch,
/// base upright, soles on z = 0, zero velocity.
pub fn crouch_state(model: &Model<NJ>, legs_deg: (f64, f64, f64)) -> RobotState<NJ> {
    let (h, k, a) = legs_deg;
    let joints = [
        ("r_hip_pitch", h),
        ("r_knee", k),
        ("r_ankle_pitch", a),
        ("l_hip_pitch", h),
        ("l_knee", k),
        ("l_ankle_pitch", a),
        ("r_shoulder_pitch", 100.0),
        ("r_elbow_pitch", -30.0),
        ("l_shoulder_pitch", 100.0),
        ("l_elbow_pitch", -30.0),
    ];
    let theta = posture::posture_from_deg(model, &joints).expect("joint names");
    let mut s = RobotState::<NJ> {
        theta,
        ..Default::default()
    };
    let mut d = Data::<NJ, NV>::new(model);
    kinematics(model, &mut d, &s);
    let z = frame_placement(model, &d, model.frame_id("r_sole").unwrap())
        .0
        .z;
    s.r_base_w = DVec3::new(0.0, 0.0, -z);
    s
}

pub type ModelPlant = dcmwalk::sim::ModelPlant<NJ, NV>;
pub use dcmwalk::sim::integrate;

/// nalgebra vector of a glam one (re-export for tests).
pub fn na(v: DVec3) -> Vector3<f64> {
    to_na(v)
}

/// HOAP-2 in the paper's walking crouch (legs −30 / +60 / −30°).
pub fn flat_crouch() -> RobotState<NJ> {
    crouch_state(&hoap2(), (-30.0, 60.0, -30.0))
}

/// The controller on HOAP-2 from [`flat_crouch`] for `scenario` with `control`: no walk file,
/// its own timing fit.
pub fn hoap2_controller(
    scenario: dcmwalk::controller::Scenario,
    control: dcmwalk::control::ControlConfig,
) -> Result<dcmwalk::controller::Controller<NJ, NV>, dcmwalk::controller::SetupError> {
    let cfg = dcmwalk::controller::ControllerConfig {
        scenario,
        control,
        walk: None,
        fitted_timing: None,
    };
    dcmwalk::controller::Controller::new(hoap2_spec(), cfg, &flat_crouch())
}
