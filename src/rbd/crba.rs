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

/// Momentum `(h, L about r_B)` of subtree `k` moving with unit rate of joint `k`.
#[inline]
pub(crate) fn joint_momentum(c: &Composite, b: &BodyState, r_base_w: DVec3) -> (DVec3, DVec3) {
    let s = b.axis_w;
    let p = b.r_w - r_base_w;
    let v0 = -s.cross(p); // velocity of the point r_B under rotation s about r_k
    let h = v0 * c.mass + s.cross(c.m_d);
    let l0 = c.j_o * s + c.m_d.cross(v0);
    (h, l0)
}

/// Mass matrix `M(q)` (usual coordinates) into `data.mass_matrix`. Column of joint `k`:
/// momentum of subtree `k` under unit `θ̇_k` — `[h; L_B]` on the base rows and
/// `s_i · (L_B − (r_i − r_B) × h)` on each ancestor joint `i`. After [`super::kinematics`].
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
    m.fill(0.0);
    let cb = *composite_base;
    for i in 0..3 {
        m[(i, i)] = cb.mass;
    }
    // M_vω = −[m d]×, M_ωv = [m d]×, M_ωω = J.
    let md = cb.m_d;
    let x = [[0.0, -md.z, md.y], [md.z, 0.0, -md.x], [-md.y, md.x, 0.0]];
    for r in 0..3 {
        for c in 0..3 {
            m[(r, 3 + c)] = -x[r][c];
            m[(3 + r, c)] = x[r][c];
            // Upper triangle of J mirrored (exact symmetry).
            m[(3 + r, 3 + c)] = cb.j_o.col(c.max(r))[c.min(r)];
        }
    }
    let rb = base.r_w;
    for k in 0..NJ {
        let (h, l0) = joint_momentum(&composite[k], &bodies[k], rb);
        let col = 6 + k;
        for r in 0..3 {
            m[(r, col)] = h[r];
            m[(col, r)] = h[r];
            m[(3 + r, col)] = l0[r];
            m[(col, 3 + r)] = l0[r];
        }
        let mut anc = Some(k);
        while let Some(i) = anc {
            let b = &bodies[i];
            let v = b.axis_w.dot(l0 - (b.r_w - rb).cross(h));
            m[(6 + i, col)] = v;
            m[(col, 6 + i)] = v;
            anc = model.bodies[i].parent;
        }
    }
}
