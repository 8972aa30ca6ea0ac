//! Centroidal quantities (method.md §1–2); the `T` maps that use them are in [`super::quasi`].
use super::crba::{composite_inertias, joint_momentum};
use super::Data;
use crate::geom::{mat_to_na, to_na};
use crate::model::{point_inertia, Model};
use glam::{DMat3, DVec3};
use nalgebra::{Matrix3, SMatrix, Vector3};

/// Centroidal quantities at the current state (world axes, about the CoM), from [`centroidal`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Centroidal<const NJ: usize, const NV: usize> {
    /// Total mass `M` (kg).
    pub mass: f64,
    /// Locked-joint (composite) inertia about the CoM, `I_C` (kg·m²).
    pub i_c: Matrix3<f64>,
    /// Coupling inertia `H_C` (3×NJ): `l_C = I_C ω_B + H_C θ̇`.
    pub h_c: SMatrix<f64, 3, NJ>,
    /// Centroidal momentum matrix in quasi-velocities, `A_M = [[M E, 0, 0], [0, I_C, H_C]]` (method.md (8)).
    pub a_m: SMatrix<f64, 6, NV>,
    /// `c_m = İ_C ω_B + Ḣ_C θ̇` (method.md (6)): `l̇_C = I_C ω̇_B + H_C θ̈ + c_m`; `Ȧ_M q̇_M = [0; c_m]`.
    pub c_m: Vector3<f64>,
    /// `İ_C` (method.md §10 formula).
    pub i_c_dot: Matrix3<f64>,
    /// `r_CB = r_C − r_B` (m).
    pub r_cb_w: Vector3<f64>,
    /// CoM Jacobian w.r.t. the joints, `J_Cθ` (3×NJ).
    pub j_com_theta: SMatrix<f64, 3, NJ>,
    /// Angular momentum about the CoM, `l_C` (kg·m²/s).
    pub l_c: Vector3<f64>,
}

impl<const NJ: usize, const NV: usize> Default for Centroidal<NJ, NV> {
    fn default() -> Self {
        Centroidal {
            mass: 0.0,
            i_c: Matrix3::zeros(),
            h_c: SMatrix::zeros(),
            a_m: SMatrix::zeros(),
            c_m: Vector3::zeros(),
            i_c_dot: Matrix3::zeros(),
            r_cb_w: Vector3::zeros(),
            j_com_theta: SMatrix::zeros(),
            l_c: Vector3::zeros(),
        }
    }
}

/// `[ω]× I` (3 cross products); the rate of a world inertia spinning at ω is `X + Xᵀ`
/// (`[ω]× I − I [ω]×` with `I` symmetric).
#[inline]
fn spin_half(omega: DVec3, i_w: DMat3) -> DMat3 {
    DMat3::from_cols(
        omega.cross(i_w.x_axis),
        omega.cross(i_w.y_axis),
        omega.cross(i_w.z_axis),
    )
}

/// `a bᵀ`.
#[inline]
fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// The sums over the bodies of [`centroidal`]'s one pass (start at [`BodySums::ZERO`]; glam's
/// `DMat3::default()` is the identity).
struct BodySums {
    m_tot: f64,
    m_r: DVec3,
    m_v: DVec3,
    m_a: DVec3,
    p_cv: DMat3,
    x_spin: DMat3,
    n_lin: DVec3,
    n_rot: DVec3,
}

impl BodySums {
    const ZERO: Self = Self {
        m_tot: 0.0,
        m_r: DVec3::ZERO,
        m_v: DVec3::ZERO,
        m_a: DVec3::ZERO,
        p_cv: DMat3::ZERO,
        x_spin: DMat3::ZERO,
        n_lin: DVec3::ZERO,
        n_rot: DVec3::ZERO,
    };

    /// Adds body `b` (mass `m`); returns its wrench at qdd = 0 without gravity, moment about
    /// `rb` (kept for `rnea_after_centroidal`).
    #[inline(always)]
    fn add(&mut self, m: f64, b: &super::BodyState, rb: DVec3) -> (DVec3, DVec3) {
        let rc = b.c_w - b.r_w;
        let c_rel = b.c_w - rb;
        let v_c = b.v_w + b.omega_w.cross(rc);
        let a_c = b.a_bias_w + b.alpha_bias_w.cross(rc) + b.omega_w.cross(b.omega_w.cross(rc));
        let f = a_c * m;
        let n_f = c_rel.cross(f);
        let n_i = b.inertia_w * b.alpha_bias_w + b.omega_w.cross(b.inertia_w * b.omega_w);
        self.m_tot += m;
        self.m_r += c_rel * m;
        self.m_v += v_c * m;
        self.m_a += f;
        self.p_cv += outer(c_rel * m, v_c);
        self.x_spin += spin_half(b.omega_w, b.inertia_w);
        self.n_lin += n_f;
        self.n_rot += n_i;
        (f, n_i + n_f)
    }
}

/// Centroidal quantities of method.md §1–2 into `data.centroidal`, and the CoM of [`super::com()`]
/// (`data.r_com_w`, `v_com_w`, `a_com_bias_w`, subtree sums), in one pass over the bodies with the
/// subtree inertias (those of [`super::crba`] when it ran after the last [`super::kinematics`]):
/// `I_C = J_B − M [r_CB]×ᵀ[r_CB]×` (the whole-robot composite about `r_B` moved to the CoM),
/// `H_C` (l_C = I_C ω_B + H_C θ̇), `A_M` (8), `c_m` (6) of method.md = `l̇_C` at `qdd_M = 0`
/// = `Σ_i (c_i − r_C) × m_i a_ci + I_i α_i + ω_i × I_i ω_i` with the bias accelerations,
/// `İ_C` (method.md §10) = `Σ_i [ω_i]× I_i − I_i [ω_i]× + m_i (2 dᵀḋ E − ḋ dᵀ − d ḋᵀ)`
/// (`d = c_i − r_C`, sums taken about `r_B` and shifted), `r_CB`, `J_Cθ`. After
/// [`super::kinematics`].
pub fn centroidal<const NJ: usize, const NV: usize>(model: &Model<NJ>, data: &mut Data<NJ, NV>) {
    if !data.composite_valid {
        composite_inertias(model, data); // else reuse those of `crba` at this state
    }
    let rb = data.base.r_w;
    // One pass: Σ m c̃, Σ m v_c, Σ m a_c, Σ m c̃ v_cᵀ, Σ m c̃ × a_c, Σ [ω]× I, Σ I α + ω × I ω
    // (c̃ = c − r_B; v_c, a_c the body CoM velocity and acceleration at qdd = 0).
    let mut sums = BodySums::ZERO;
    data.wrench_bias_base = sums.add(model.base.mass, &data.base, rb);
    for k in 0..NJ {
        data.wrench_bias[k] = sums.add(model.bodies[k].inertia.mass, &data.bodies[k], rb);
    }
    data.bias_valid = true;
    let BodySums {
        m_tot,
        m_r,
        m_v,
        m_a,
        p_cv,
        x_spin,
        n_lin,
        n_rot,
    } = sums;
    // The CoM (as `com`): subtree sums are the composites' mass and first moment.
    data.mass = m_tot;
    data.r_com_w = rb + m_r / m_tot;
    data.v_com_w = m_v / m_tot;
    data.a_com_bias_w = m_a / m_tot;
    for k in 0..NJ {
        data.sub_mass[k] = data.composite[k].mass;
        data.sub_m_d[k] = data.composite[k].m_d;
    }
    let d = data.r_com_w - rb;
    let v_c = data.v_com_w;
    let i_c = data.composite_base.j_o - point_inertia(m_tot, d);
    // Σ m (c − r_C)(v − v_C)ᵀ = Σ m c̃ vᵀ − M r_CB v_Cᵀ.
    let dm = p_cv - outer(d * m_tot, v_c);
    let tr = dm.x_axis.x + dm.y_axis.y + dm.z_axis.z;
    let i_c_dot = x_spin + x_spin.transpose() + DMat3::from_diagonal(DVec3::splat(2.0 * tr))
        - dm
        - dm.transpose();
    // Σ (c − r_C) × m a_c = Σ c̃ × m a_c − r_CB × Σ m a_c.
    let c_m = n_lin - d.cross(m_a) + n_rot;

    let cen = &mut data.centroidal;
    cen.mass = m_tot;
    cen.i_c = mat_to_na(i_c);
    cen.i_c_dot = mat_to_na(i_c_dot);
    cen.c_m = to_na(c_m);
    cen.r_cb_w = to_na(d);
    // Column k of J_Cθ is the subtree's linear momentum under unit θ̇_k over M (the same
    // `h` as H_C's, not recomputed).
    let inv_m = 1.0 / m_tot;
    for k in 0..NJ {
        let (h, l0) = joint_momentum(&data.composite[k], &data.bodies[k], rb);
        let l_c = l0 - d.cross(h);
        let jc = h * inv_m;
        let cen = &mut data.centroidal;
        cen.h_c.as_mut_slice()[3 * k..3 * k + 3].copy_from_slice(&l_c.to_array());
        cen.j_com_theta.as_mut_slice()[3 * k..3 * k + 3].copy_from_slice(&jc.to_array());
    }
    let cen = &mut data.centroidal;
    cen.a_m.as_mut_slice().fill(0.0); // a slice fill: a memset (a matrix `fill` iterates element by element)
    for i in 0..3 {
        cen.a_m[(i, i)] = m_tot;
    }
    cen.a_m.fixed_view_mut::<3, 3>(3, 3).copy_from(&cen.i_c);
    cen.a_m.fixed_view_mut::<3, NJ>(3, 6).copy_from(&cen.h_c);
    let omega = to_na(data.base.omega_w);
    let theta_dot = data.qd.fixed_rows::<NJ>(6);
    let cen = &mut data.centroidal;
    cen.l_c = cen.i_c * omega + cen.h_c * theta_dot;
}
