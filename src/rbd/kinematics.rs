//! Forward kinematics: poses, velocities and bias accelerations of every body and frame.
use super::{BodyState, Data, RobotState};
use crate::model::{FrameId, Model};
use glam::{DMat3, DVec3};
use nalgebra::SVector;

/// Poses, velocities and accelerations at `qdd = 0` of all bodies (world-aligned).
///
/// Revolute joint `k` at the body origin: `R_k = R_p E_k Rot(a_k, θ_k)`, `ω_k = ω_p + s_k θ̇_k`,
/// `v_k = v_p + ω_p × d`, `α_k = α_p + ω_p × s_k θ̇_k`, `a_k = a_p + α_p × d + ω_p × (ω_p × d)`
/// (`d = r_k − r_p`, `s_k` the world axis; classical accelerations of the body origins).
pub fn kinematics<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &mut Data<NJ, NV>,
    state: &RobotState<NJ>,
) {
    forward::<true, NJ, NV>(model, data, state);
}

/// [`kinematics`] at zero velocity, from the positions of `state` only (its velocities are not
/// read): poses, axes, CoM positions and world inertias; velocities, bias accelerations and
/// `data.qd` zero. What a position-only algorithm needs (e.g. [`super::crba`],
/// [`super::frame_jacobian`]), the work of a placement pass such as Pinocchio's
/// `forwardKinematics(q)`.
pub fn placements<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &mut Data<NJ, NV>,
    state: &RobotState<NJ>,
) {
    forward::<false, NJ, NV>(model, data, state);
}

/// The forward pass; `VEL = false` skips the velocity and acceleration terms (all zero).
#[inline(always)]
fn forward<const VEL: bool, const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &mut Data<NJ, NV>,
    state: &RobotState<NJ>,
) {
    let rot_b = DMat3::from_quat(state.quat_base_w.normalize());
    let (v_b, omega_b) = if VEL {
        (state.v_base_w, state.omega_base_w)
    } else {
        (DVec3::ZERO, DVec3::ZERO)
    };
    data.base = BodyState {
        r_w: state.r_base_w,
        rot_w: rot_b,
        axis_w: DVec3::ZERO,
        c_w: state.r_base_w + rot_b * model.base.com_b,
        inertia_w: rot_b * model.base.inertia_com_b * rot_b.transpose(),
        v_w: v_b,
        omega_w: omega_b,
        a_bias_w: DVec3::ZERO,
        alpha_bias_w: DVec3::ZERO,
    };
    data.qd = if VEL {
        state.qd::<NV>()
    } else {
        SVector::zeros()
    };
    data.composite_valid = false;
    data.bias_valid = false;
    for &k in &model.topo {
        let body = &model.bodies[k];
        // The parent's fields this body needs (not the whole state: no 300-byte copy).
        let p = data.body(body.parent);
        let (p_rot, p_r) = (p.rot_w, p.r_w);
        let (p_v, p_omega, p_a, p_alpha) = (p.v_w, p.omega_w, p.a_bias_w, p.alpha_bias_w);
        let theta = state.theta[k];
        let rot_j = if body.origin_rotation == DMat3::IDENTITY {
            p_rot
        } else {
            p_rot * body.origin_rotation
        };
        let (rot_w, axis_w) = joint_rotation(rot_j, body.axis, theta);
        let r_w = p_r + p_rot * body.origin_translation;
        let (v_w, omega_w, a_bias_w, alpha_bias_w) = if VEL {
            let d = r_w - p_r;
            let s_dot = axis_w * state.theta_dot[k];
            (
                p_v + p_omega.cross(d),
                p_omega + s_dot,
                p_a + p_alpha.cross(d) + p_omega.cross(p_omega.cross(d)),
                p_alpha + p_omega.cross(s_dot),
            )
        } else {
            (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, DVec3::ZERO)
        };
        data.bodies[k] = BodyState {
            r_w,
            rot_w,
            axis_w,
            c_w: r_w + rot_w * body.inertia.com_b,
            inertia_w: rot_w * body.inertia.inertia_com_b * rot_w.transpose(),
            v_w,
            omega_w,
            a_bias_w,
            alpha_bias_w,
        };
    }
}

/// `(R_j Rot(a, θ), R_j a)`: a coordinate axis (`x`, `y` or `z`, as every HOAP-2 joint) mixes
/// two columns of `R_j` by `(cos θ, sin θ)`; any other axis takes the general rotation.
#[inline(always)]
fn joint_rotation(rot_j: DMat3, axis: DVec3, theta: f64) -> (DMat3, DVec3) {
    let (x, y, z) = (rot_j.x_axis, rot_j.y_axis, rot_j.z_axis);
    if axis == DVec3::X {
        let (s, c) = libm::sincos(theta);
        (DMat3::from_cols(x, y * c + z * s, z * c - y * s), x)
    } else if axis == DVec3::Y {
        let (s, c) = libm::sincos(theta);
        (DMat3::from_cols(x * c - z * s, y, z * c + x * s), y)
    } else if axis == DVec3::Z {
        let (s, c) = libm::sincos(theta);
        (DMat3::from_cols(x * c + y * s, y * c - x * s, z), z)
    } else {
        (rot_j * DMat3::from_axis_angle(axis, theta), rot_j * axis)
    }
}

/// Frame body state and frame origin in world (the root if `frame` is from another model).
#[inline]
pub(crate) fn frame_point<'a, const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &'a Data<NJ, NV>,
    frame: FrameId,
) -> (&'a BodyState, Option<usize>, DVec3, DMat3) {
    match model.frame(frame) {
        Some(f) => {
            let b = data.body(f.body);
            (
                b,
                f.body,
                b.r_w + b.rot_w * f.translation,
                b.rot_w * f.rotation,
            )
        }
        None => (&data.base, None, data.base.r_w, data.base.rot_w),
    }
}

/// Frame origin in world and rotation frame → world (after [`kinematics`]).
pub fn frame_placement<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &Data<NJ, NV>,
    frame: FrameId,
) -> (DVec3, DMat3) {
    let (_, _, p, r) = frame_point(model, data, frame);
    (p, r)
}

/// Frame twist `[v_origin; ω]`, world-aligned (after [`kinematics`]).
pub fn frame_velocity<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &Data<NJ, NV>,
    frame: FrameId,
) -> SVector<f64, 6> {
    let (b, _, p, _) = frame_point(model, data, frame);
    let v = b.v_w + b.omega_w.cross(p - b.r_w);
    SVector::<f64, 6>::new(v.x, v.y, v.z, b.omega_w.x, b.omega_w.y, b.omega_w.z)
}
