//! Centre of mass: position, velocity, acceleration at `qdd = 0`, Jacobian.
use super::Data;
use crate::model::Model;
use glam::DVec3;
use nalgebra::SMatrix;

/// `data.r_com_w`, `data.v_com_w`, `data.a_com_bias_w` (CoM acceleration at `qdd = 0`),
/// `data.mass`, and the subtree masses / first moments for [`com_jacobian`]. After
/// [`super::kinematics`].
pub fn com<const NJ: usize, const NV: usize>(model: &Model<NJ>, data: &mut Data<NJ, NV>) {
    let rb = data.base.r_w;
    let mut m_tot = model.base.mass;
    let mut m_r = (data.base.c_w - rb) * model.base.mass;
    let rc0 = data.base.c_w - rb;
    let mut m_v = (data.base.v_w + data.base.omega_w.cross(rc0)) * model.base.mass;
    let mut m_a = data.base.omega_w.cross(data.base.omega_w.cross(rc0)) * model.base.mass;
    for k in 0..NJ {
        let b = &data.bodies[k];
        let m = model.bodies[k].inertia.mass;
        let rc = b.c_w - b.r_w;
        m_tot += m;
        data.sub_mass[k] = m;
        data.sub_m_d[k] = (b.c_w - rb) * m;
        m_r += data.sub_m_d[k];
        m_v += (b.v_w + b.omega_w.cross(rc)) * m;
        m_a += (b.a_bias_w + b.alpha_bias_w.cross(rc) + b.omega_w.cross(b.omega_w.cross(rc))) * m;
    }
    for &k in model.topo.iter().rev() {
        if let Some(p) = model.bodies[k].parent {
            let (m, md) = (data.sub_mass[k], data.sub_m_d[k]);
            data.sub_mass[p] += m;
            data.sub_m_d[p] += md;
        }
    }
    data.mass = m_tot;
    data.r_com_w = rb + m_r / m_tot;
    data.v_com_w = m_v / m_tot;
    data.a_com_bias_w = m_a / m_tot;
}

/// Column `k` of `J_Cθ`: `s_k × (c_k − r_k) m_k / M` for subtree `k` (CoM `c_k`, mass `m_k`).
#[inline]
pub(crate) fn j_com_col<const NJ: usize, const NV: usize>(data: &Data<NJ, NV>, k: usize) -> DVec3 {
    let b = &data.bodies[k];
    let m = data.sub_mass[k];
    b.axis_w
        .cross(data.sub_m_d[k] - (b.r_w - data.base.r_w) * m)
        / data.mass
}

/// CoM Jacobian (3×NV, usual coordinates): `[E, −[r_C − r_B]×, J_Cθ]`. After [`com`].
pub fn com_jacobian<const NJ: usize, const NV: usize>(
    _model: &Model<NJ>,
    data: &Data<NJ, NV>,
    j: &mut SMatrix<f64, 3, NV>,
) {
    let d = data.r_com_w - data.base.r_w;
    j.as_mut_slice().fill(0.0);
    for i in 0..3 {
        j[(i, i)] = 1.0;
    }
    j[(0, 4)] = d.z;
    j[(0, 5)] = -d.y;
    j[(1, 3)] = -d.z;
    j[(1, 5)] = d.x;
    j[(2, 3)] = d.y;
    j[(2, 4)] = -d.x;
    for k in 0..NJ {
        let c = j_com_col(data, k);
        for i in 0..3 {
            j[(i, 6 + k)] = c[i];
        }
    }
}
