//! Setup-time posture helpers (may allocate / fail): joint vectors of crouch postures of a robot
//! description (`models/<robot>.toml`), CoM heights above the feet (`z̄`), the robot standing
//! on its feet. The feet are a robot spec's (`crate::robot::Feet::frames`, right first).
use super::{com, frame_placement, kinematics, Data, RobotState};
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

/// The two feet's heights (base at the origin, upright) after kinematics at `theta`.
fn feet_heights<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &mut Data<NJ, NV>,
    theta: &SVector<f64, NJ>,
    feet: &[FrameId; 2],
) -> [f64; 2] {
    let state = RobotState {
        theta: *theta,
        ..RobotState::default()
    };
    kinematics(model, data, &state);
    feet.map(|f| frame_placement(model, data, f).0.z)
}

/// `z̄` of method.md (3) at joint angles `theta` (base upright, zero velocity): the CoM height
/// above the mean height of the feet `feet` (`crate::geom::z_bar`) [m].
pub fn com_height_above_feet<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &mut Data<NJ, NV>,
    theta: &SVector<f64, NJ>,
    feet: &[FrameId; 2],
) -> f64 {
    let z = feet_heights(model, data, theta, feet);
    com(model, data);
    crate::geom::z_bar(data.r_com_w.z, z)
}

/// The robot standing on its feet `feet` at joint angles `theta`: base upright, zero velocity,
/// base height such that the mean sole height is 0 (setup helper: tests, benchmarks, examples).
pub fn standing_on_feet<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &mut Data<NJ, NV>,
    theta: &SVector<f64, NJ>,
    feet: &[FrameId; 2],
) -> RobotState<NJ> {
    let z = feet_heights(model, data, theta, feet);
    RobotState {
        theta: *theta,
        r_base_w: glam::DVec3::new(0.0, 0.0, -0.5 * (z[0] + z[1])),
        ..RobotState::default()
    }
}
