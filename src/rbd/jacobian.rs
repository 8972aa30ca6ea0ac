//! Frame Jacobians and bias accelerations `J̇ qd`.
use super::kinematics::frame_point;
use super::Data;
use crate::model::{FrameId, Model};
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
    let (_, mut body, p, _) = frame_point(model, data, frame);
    j.fill(0.0);
    let d = p - data.base.r_w;
    for i in 0..3 {
        j[(i, i)] = 1.0;
        j[(3 + i, 3 + i)] = 1.0;
    }
    // −[d]× in rows 0..3, columns 3..6.
    j[(0, 4)] = d.z;
    j[(0, 5)] = -d.y;
    j[(1, 3)] = -d.z;
    j[(1, 5)] = d.x;
    j[(2, 3)] = d.y;
    j[(2, 4)] = -d.x;
    while let Some(k) = body {
        let Some(b) = data.bodies.get(k) else { break };
        let lin = b.axis_w.cross(p - b.r_w);
        let col = 6 + k;
        for i in 0..3 {
            j[(i, col)] = lin[i];
            j[(3 + i, col)] = b.axis_w[i];
        }
        body = model.bodies.get(k).and_then(|m| m.parent);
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
