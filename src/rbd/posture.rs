//! Setup-time posture helpers (may allocate / fail): the paper's initial posture and CoM heights.
use super::{com, frame_placement, kinematics, Data, RobotState};
use crate::model::{Model, ModelError};
use nalgebra::SVector;

/// Joint angles (deg) of the paper's walking crouch (method.md §3): hip/knee/ankle pitch
/// −30/+60/−30°, shoulder pitch +100°, elbow −30°; all other joints 0.
pub const PAPER_CROUCH_DEG: [(&str, f64); 10] = [
    ("r_hip_pitch", -30.0),
    ("r_knee", 60.0),
    ("r_ankle_pitch", -30.0),
    ("l_hip_pitch", -30.0),
    ("l_knee", 60.0),
    ("l_ankle_pitch", -30.0),
    ("r_shoulder_pitch", 100.0),
    ("r_elbow_pitch", -30.0),
    ("l_shoulder_pitch", 100.0),
    ("l_elbow_pitch", -30.0),
];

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

/// The paper's initial posture ([`PAPER_CROUCH_DEG`]).
pub fn paper_crouch<const NJ: usize>(model: &Model<NJ>) -> Result<SVector<f64, NJ>, ModelError> {
    posture_from_deg(model, PAPER_CROUCH_DEG.as_slice())
}

/// CoM height above the mean height of the two sole frames (`r_sole`, `l_sole`), base upright,
/// zero velocity, at joint angles `theta` (m). This is `z̄` of method.md (3) for the crouch.
pub fn com_height_above_soles<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &mut Data<NJ, NV>,
    theta: &SVector<f64, NJ>,
) -> Result<f64, ModelError> {
    let (r, l) = (model.frame_id("r_sole")?, model.frame_id("l_sole")?);
    let state = RobotState {
        theta: *theta,
        ..RobotState::default()
    };
    kinematics(model, data, &state);
    com(model, data);
    let z_sole = 0.5 * (frame_placement(model, data, r).0.z + frame_placement(model, data, l).0.z);
    Ok(data.r_com_w.z - z_sole)
}

/// The robot standing on its soles at joint angles `theta`: base upright, zero velocity, base
/// height such that the mean sole height is 0 (setup helper: tests, benchmarks, examples).
pub fn standing_on_soles<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &mut Data<NJ, NV>,
    theta: &SVector<f64, NJ>,
) -> Result<RobotState<NJ>, ModelError> {
    let (r, l) = (model.frame_id("r_sole")?, model.frame_id("l_sole")?);
    let mut state = RobotState {
        theta: *theta,
        ..RobotState::default()
    };
    kinematics(model, data, &state);
    let z_sole = 0.5 * (frame_placement(model, data, r).0.z + frame_placement(model, data, l).0.z);
    state.r_base_w.z = -z_sole;
    Ok(state)
}
