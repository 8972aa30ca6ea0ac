//! Setup-time posture helpers (may allocate / fail): crouch postures of a robot description
//! (`models/<robot>.toml`), CoM heights, the robot standing on its soles.
use super::{com, frame_placement, kinematics, Data, RobotState};
use crate::contact::sole_frame_ids;
use crate::model::{FrameId, Model, ModelError};
use crate::robot::{RobotDescription, RobotError};
use nalgebra::SVector;

/// Joint vector from `(name, degrees)` pairs; joints not named are 0. Fails on an unknown name.
pub fn posture_from_deg<const NJ: usize>(
    model: &Model<NJ>,
    joints_deg: &[(&str, f64)],
) -> Result<SVector<f64, NJ>, ModelError> {
    let mut theta = SVector::<f64, NJ>::zeros();
    for (name, deg) in joints_deg {
        theta[model.joint_index(name)?] = deg.to_radians();
    }
    Ok(theta)
}

/// Joint vector of crouch posture `posture` of `robot` (its `[crouch]` section). Fails on an
/// unknown posture or a joint the model does not have.
pub fn crouch<const NJ: usize>(
    model: &Model<NJ>,
    robot: &RobotDescription,
    posture: &str,
) -> Result<SVector<f64, NJ>, RobotError> {
    Ok(posture_from_deg(model, &robot.crouch_deg(posture)?)?)
}

/// The paper's initial posture: posture `flat` of `models/hoap2.toml` (hip/knee/ankle pitch
/// −30/+60/−30°, shoulder pitch +100°, elbow −30°, others 0; method.md §3).
pub fn paper_crouch<const NJ: usize>(model: &Model<NJ>) -> Result<SVector<f64, NJ>, RobotError> {
    crouch(model, &RobotDescription::hoap2()?, "flat")
}

/// CoM height above the mean height of the two sole frames ([`crate::contact::SOLE_FRAMES`]), base upright,
/// zero velocity, at joint angles `theta` (m). This is `z̄` of method.md (3) for the crouch.
pub fn com_height_above_soles<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &mut Data<NJ, NV>,
    theta: &SVector<f64, NJ>,
) -> Result<f64, ModelError> {
    let feet = sole_frame_ids(model)?;
    com_height_above_feet(model, data, theta, &feet)
}

/// Mean height of frames `feet` (base at the origin, upright) after kinematics at `theta`.
fn mean_foot_height<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &mut Data<NJ, NV>,
    theta: &SVector<f64, NJ>,
    feet: &[FrameId],
) -> f64 {
    let state = RobotState {
        theta: *theta,
        ..RobotState::default()
    };
    kinematics(model, data, &state);
    let sum: f64 = feet
        .iter()
        .map(|&f| frame_placement(model, data, f).0.z)
        .sum();
    sum / feet.len().max(1) as f64
}

/// [`com_height_above_soles`] for any robot: the CoM height above the mean height of the frames
/// `feet` (a robot description's `end_effectors.feet`).
pub fn com_height_above_feet<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &mut Data<NJ, NV>,
    theta: &SVector<f64, NJ>,
    feet: &[FrameId],
) -> Result<f64, ModelError> {
    let z_sole = mean_foot_height(model, data, theta, feet);
    com(model, data);
    Ok(data.r_com_w.z - z_sole)
}

/// The robot standing on its soles at joint angles `theta`: base upright, zero velocity, base
/// height such that the mean sole height is 0 (setup helper: tests, benchmarks, examples).
pub fn standing_on_soles<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &mut Data<NJ, NV>,
    theta: &SVector<f64, NJ>,
) -> Result<RobotState<NJ>, ModelError> {
    let feet = sole_frame_ids(model)?;
    Ok(standing_on_feet(model, data, theta, &feet))
}

/// [`standing_on_soles`] for any robot: the mean height of the frames `feet` is 0.
pub fn standing_on_feet<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &mut Data<NJ, NV>,
    theta: &SVector<f64, NJ>,
    feet: &[FrameId],
) -> RobotState<NJ> {
    let z_sole = mean_foot_height(model, data, theta, feet);
    RobotState {
        theta: *theta,
        r_base_w: glam::DVec3::new(0.0, 0.0, -z_sole),
        ..RobotState::default()
    }
}
