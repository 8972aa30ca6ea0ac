//! Frame Jacobians and bias accelerations `J̇ qd`.
use super::kinematics::frame_point;
use super::Data;
use crate::model::{FrameId, Model};
use glam::DVec3;
use nalgebra::{SMatrix, SVector};

/// Frame Jacobian `[linear; angular]` (6×NV, usual coordinates, world-aligned, at the frame
/// origin): twist = `J qd`. Base columns `[[E, −[p − r_B]×], [0, E]]`; joint `k` on the chain
/// `[s_k × (p − r_k); s_k]`, other columns zero. After [`super::kinematics`].
pub fn frame_jacobian<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &Data<NJ, NV>,
    frame: FrameId,
    j: &mut SMatrix<f64, 6, NV>,
) {
    let (_, body, p, _) = frame_point(model, data, frame);
    *j = SMatrix::zeros();
    let d = p - data.base.r_w;
    let s = j.as_mut_slice(); // column-major: column c = s[6c..6c + 6]
                              // [E; 0] and [−[d]×; E].
    s[0] = 1.0;
    s[7] = 1.0;
    s[14] = 1.0;
    s[18..36].copy_from_slice(&[
        0.0, -d.z, d.y, 1.0, 0.0, 0.0, //
        d.z, 0.0, -d.x, 0.0, 1.0, 0.0, //
        -d.y, d.x, 0.0, 0.0, 0.0, 1.0,
    ]);
    chain_columns(model, data, body, p, s, |_| DVec3::ZERO);
}

/// The joint columns `[s_k × (p − r_k) − c_k; s_k]` of the chain from `body` to the root into
/// the column-major 6×NV slice `s` (joint columns `6 + k`); `c_k = off_chain(k)` is subtracted
/// from the linear rows of the chain's columns (the other columns are left as they are).
#[inline(always)]
pub(crate) fn chain_columns<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &Data<NJ, NV>,
    mut body: Option<usize>,
    p: DVec3,
    s: &mut [f64],
    off_chain: impl Fn(usize) -> DVec3,
) {
    while let Some(k) = body {
        let (Some(b), Some(m)) = (data.bodies.get(k), model.bodies.get(k)) else {
            break;
        };
        let Some(col) = s.get_mut(6 * (6 + k)..6 * (7 + k)) else {
            break;
        };
        let lin = b.axis_w.cross(p - b.r_w) - off_chain(k);
        let a = b.axis_w;
        col.copy_from_slice(&[lin.x, lin.y, lin.z, a.x, a.y, a.z]);
        body = m.parent;
    }
}

/// `J̇ qd` of a frame = its classical acceleration `[a_point; α]` at `qdd = 0`:
/// `a = a_b + α_b × r + ω_b × (ω_b × r)`, `r` = frame origin − body origin. After
/// [`super::kinematics`].
pub fn frame_bias_acceleration<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &Data<NJ, NV>,
    frame: FrameId,
) -> SVector<f64, 6> {
    let (b, _, p, _) = frame_point(model, data, frame);
    let r = p - b.r_w;
    let a = b.a_bias_w + b.alpha_bias_w.cross(r) + b.omega_w.cross(b.omega_w.cross(r));
    let al = b.alpha_bias_w;
    SVector::<f64, 6>::new(a.x, a.y, a.z, al.x, al.y, al.z)
}
