//! Leg-only forward kinematics in the base frame: sole position and the sole's linear and
//! angular velocity relative to the base, from the joints of one base → sole chain only (the
//! estimator's per-tick FK; cheaper than the whole-body [`crate::rbd::kinematics`]).

use crate::model::{FrameId, Model};
use glam::{DMat3, DVec3};
use nalgebra::SVector;

/// Longest base → sole chain the estimator accepts (HOAP-2 legs: 6 joints).
pub const MAX_CHAIN: usize = 8;

/// Why a sole frame cannot be used by the estimator (setup).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LegError {
    #[error("frame `{0}` does not exist in the model")]
    UnknownFrame(String),
    #[error("frame `{0}` is on the base: no leg chain")]
    OnBase(String),
    #[error("frame `{frame}` is {len} joints from the base (at most {MAX_CHAIN})")]
    TooLong { frame: String, len: usize },
}

/// Joint axis classes of the fast path: a principal axis (±x, ±y, ±z) or any other.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Axis {
    X,
    Y,
    Z,
    General,
}

/// The joints from the base to one sole frame, base first (built at setup).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegChain {
    joints: [usize; MAX_CHAIN],
    len: usize,
    /// Per chain joint: axis class, its sign (principal axes), identity origin rotation.
    axis: [Axis; MAX_CHAIN],
    sign: [f64; MAX_CHAIN],
    origin_identity: [bool; MAX_CHAIN],
    /// Sole frame placement in its body.
    sole_translation: DVec3,
    sole_rotation: DMat3,
}

/// The sole of one leg in base coordinates (output of [`LegChain::forward`]).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SoleKin {
    /// Sole origin in the base frame (m).
    pub p_sole_b: DVec3,
    /// Rotation sole → base.
    pub rot_sole_b: DMat3,
    /// Velocity of the sole origin relative to the base, base axes (m/s): `J_v θ̇`.
    pub v_sole_rel_b: DVec3,
    /// Angular velocity of the sole relative to the base, base axes (rad/s): `J_ω θ̇`.
    pub omega_sole_rel_b: DVec3,
}

impl LegChain {
    /// The chain of frame `name` (setup; may fail with the cause named).
    pub fn new<const NJ: usize>(model: &Model<NJ>, name: &str) -> Result<Self, LegError> {
        let id: FrameId = model
            .frame_id(name)
            .map_err(|_| LegError::UnknownFrame(name.into()))?;
        let f = model
            .frame(id)
            .ok_or_else(|| LegError::UnknownFrame(name.into()))?;
        let mut rev = [0usize; MAX_CHAIN];
        let mut len = 0;
        let mut body = f.body;
        if body.is_none() {
            return Err(LegError::OnBase(name.into()));
        }
        while let Some(k) = body {
            if len == MAX_CHAIN {
                let mut n = len;
                let mut b = body;
                while let Some(k) = b {
                    n += 1;
                    b = model.bodies[k].parent;
                }
                return Err(LegError::TooLong {
                    frame: name.into(),
                    len: n,
                });
            }
            rev[len] = k;
            len += 1;
            body = model.bodies[k].parent;
        }
        let mut joints = [0usize; MAX_CHAIN];
        let mut axis = [Axis::General; MAX_CHAIN];
        let mut sign = [1.0; MAX_CHAIN];
        let mut origin_identity = [false; MAX_CHAIN];
        for i in 0..len {
            let k = rev[len - 1 - i];
            joints[i] = k;
            let b = &model.bodies[k];
            let a = b.axis;
            let principal =
                |v: f64, o1: f64, o2: f64| (v.abs() - 1.0).abs() < 1e-15 && o1 == 0.0 && o2 == 0.0;
            (axis[i], sign[i]) = if principal(a.x, a.y, a.z) {
                (Axis::X, a.x.signum())
            } else if principal(a.y, a.x, a.z) {
                (Axis::Y, a.y.signum())
            } else if principal(a.z, a.x, a.y) {
                (Axis::Z, a.z.signum())
            } else {
                (Axis::General, 1.0)
            };
            origin_identity[i] = b.origin_rotation == DMat3::IDENTITY;
        }
        Ok(Self {
            joints,
            len,
            axis,
            sign,
            origin_identity,
            sole_translation: f.translation,
            sole_rotation: f.rotation,
        })
    }

    /// The chain's joint indices, base first.
    pub fn joints(&self) -> &[usize] {
        &self.joints[..self.len]
    }

    /// Sole placement and relative velocity in the base frame for joints `theta`, `theta_dot`
    /// (only the chain's entries are read). Same recursion as [`crate::rbd::kinematics`] with the
    /// base at the identity; velocity column of joint `i`: `[a_i × (p_sole − p_i); a_i]`.
    pub fn forward<const NJ: usize>(
        &self,
        model: &Model<NJ>,
        theta: &SVector<f64, NJ>,
        theta_dot: &SVector<f64, NJ>,
    ) -> SoleKin {
        let mut rot = DMat3::IDENTITY;
        let mut pos = DVec3::ZERO;
        let mut p_j = [DVec3::ZERO; MAX_CHAIN];
        let mut s_dot = [DVec3::ZERO; MAX_CHAIN];
        for (i, &k) in self.joints().iter().enumerate() {
            let b = &model.bodies[k];
            pos += rot * b.origin_translation;
            p_j[i] = pos;
            let rot_j = if self.origin_identity[i] {
                rot
            } else {
                rot * b.origin_rotation
            };
            // rot_j · Rot(axis, θ), by columns for a principal axis (θ signed by the axis).
            let (sn, cs) = libm::sincos(theta[k] * self.sign[i]);
            let (c0, c1, c2) = (rot_j.x_axis, rot_j.y_axis, rot_j.z_axis);
            let a = match self.axis[i] {
                Axis::X => {
                    rot = DMat3::from_cols(c0, c1 * cs + c2 * sn, c2 * cs - c1 * sn);
                    c0 * self.sign[i]
                }
                Axis::Y => {
                    rot = DMat3::from_cols(c0 * cs - c2 * sn, c1, c0 * sn + c2 * cs);
                    c1 * self.sign[i]
                }
                Axis::Z => {
                    rot = DMat3::from_cols(c0 * cs + c1 * sn, c1 * cs - c0 * sn, c2);
                    c2 * self.sign[i]
                }
                Axis::General => {
                    rot = rot_j * DMat3::from_axis_angle(b.axis, theta[k]);
                    rot_j * b.axis
                }
            };
            s_dot[i] = a * theta_dot[k];
        }
        let p_sole_b = pos + rot * self.sole_translation;
        let mut v = DVec3::ZERO;
        let mut w = DVec3::ZERO;
        for i in 0..self.len {
            v += s_dot[i].cross(p_sole_b - p_j[i]);
            w += s_dot[i];
        }
        SoleKin {
            p_sole_b,
            rot_sole_b: rot * self.sole_rotation,
            v_sole_rel_b: v,
            omega_sole_rel_b: w,
        }
    }
}
