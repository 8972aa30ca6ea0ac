//! Composite-rigid-body algorithm: the mass matrix `M` in the usual coordinates.
use super::{BodyState, Composite, Data};
use crate::model::{point_inertia, Model};
use glam::DVec3;

/// Spatial inertia of one body about the base origin (world axes).
#[inline]
fn body_composite(mass: f64, c_rel: DVec3, inertia_w: glam::DMat3) -> Composite {
    Composite {
        mass,
        m_d: c_rel * mass,
        j_o: inertia_w + point_inertia(mass, c_rel),
    }
}

/// Subtree spatial inertias about the base origin into `data.composite` / `data.composite_base`.
pub(crate) fn composite_inertias<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &mut Data<NJ, NV>,
) {
    data.composite_valid = true;
    let o = data.base.r_w;
    data.composite_base = body_composite(model.base.mass, data.base.c_w - o, data.base.inertia_w);
    for k in 0..NJ {
        let b = &data.bodies[k];
        data.composite[k] = body_composite(model.bodies[k].inertia.mass, b.c_w - o, b.inertia_w);
    }
    for &k in model.topo.iter().rev() {
        let c = data.composite[k];
        let dst = match model.bodies[k].parent {
            None => &mut data.composite_base,
            Some(p) => &mut data.composite[p],
        };
        dst.mass += c.mass;
        dst.m_d += c.m_d;
        dst.j_o += c.j_o;
    }
}

/// Unit twist `(v_0, s)` of joint `k` at `r_B`: `v_0 = −s × (r_k − r_B)` is the velocity of the
/// point `r_B` under unit rotation about the joint axis.
#[inline]
fn unit_twist(b: &BodyState, r_base_w: DVec3) -> (DVec3, DVec3) {
    (-b.axis_w.cross(b.r_w - r_base_w), b.axis_w)
}

/// Momentum `(h, L about r_B)` of a subtree `c` moving with the twist `(v0, s)` at `r_B`.
#[inline]
fn twist_momentum(c: &Composite, (v0, s): (DVec3, DVec3)) -> (DVec3, DVec3) {
    let h = v0 * c.mass + s.cross(c.m_d);
    let l0 = c.j_o * s + c.m_d.cross(v0);
    (h, l0)
}

/// Momentum `(h, L about r_B)` of subtree `k` moving with unit rate of joint `k`.
#[inline]
pub(crate) fn joint_momentum(c: &Composite, b: &BodyState, r_base_w: DVec3) -> (DVec3, DVec3) {
    twist_momentum(c, unit_twist(b, r_base_w))
}

/// Mass matrix `M(q)` (usual coordinates) into `data.mass_matrix`. Column of joint `k`:
/// momentum `(h_k, L_B,k)` of subtree `k` under unit `θ̇_k` on the base rows, and on each ancestor
/// joint `i` (the only nonzero joint rows: the tree's sparsity) the power of that momentum in
/// the unit twist of joint `i` at `r_B`, `v_i · h_k + s_i · L_B,k` (`v_i = −s_i × (r_i − r_B)`),
/// which is `s_i · (L_B,k − (r_i − r_B) × h_k)`. Full symmetric `M`. After
/// [`super::kinematics`].
pub fn crba<const NJ: usize, const NV: usize>(model: &Model<NJ>, data: &mut Data<NJ, NV>) {
    composite_inertias(model, data);
    let Data {
        mass_matrix: m,
        composite,
        composite_base,
        bodies,
        base,
        ..
    } = data;
    *m = nalgebra::SMatrix::zeros();
    let cb = *composite_base;
    // M_vω = −[m d]×, M_ωv = [m d]×, M_ωω = J (upper triangle of J mirrored: exact symmetry).
    let md = cb.m_d;
    let j = cb.j_o;
    let s = m.as_mut_slice(); // column-major: entry (r, c) at s[r + NV c]
    let base_cols: [[f64; 6]; 6] = [
        [cb.mass, 0.0, 0.0, 0.0, md.z, -md.y],
        [0.0, cb.mass, 0.0, -md.z, 0.0, md.x],
        [0.0, 0.0, cb.mass, md.y, -md.x, 0.0],
        [0.0, -md.z, md.y, j.x_axis.x, j.y_axis.x, j.z_axis.x],
        [md.z, 0.0, -md.x, j.y_axis.x, j.y_axis.y, j.z_axis.y],
        [-md.y, md.x, 0.0, j.z_axis.x, j.z_axis.y, j.z_axis.z],
    ];
    for (c, col) in base_cols.iter().enumerate() {
        s[NV * c..NV * c + 6].copy_from_slice(col);
    }
    let rb = base.r_w;
    // Unit twists (v_i, s_i) at r_B of every joint.
    let mut twist = [(DVec3::ZERO, DVec3::ZERO); NJ];
    for (t, b) in twist.iter_mut().zip(bodies.iter()) {
        *t = unit_twist(b, rb);
    }
    for k in 0..NJ {
        let (h, l0) = twist_momentum(&composite[k], twist[k]);
        let col = 6 + k;
        let base_rows = [h.x, h.y, h.z, l0.x, l0.y, l0.z];
        s[NV * col..NV * col + 6].copy_from_slice(&base_rows);
        for (r, x) in base_rows.iter().enumerate() {
            s[r * NV + col] = *x;
        }
        let mut anc = Some(k);
        while let Some(i) = anc {
            let (v_i, s_i) = twist[i];
            let x = v_i.dot(h) + s_i.dot(l0);
            s[NV * col + 6 + i] = x;
            s[NV * (6 + i) + col] = x;
            anc = model.bodies[i].parent;
        }
    }
}
