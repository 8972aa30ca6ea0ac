//! The maps between the usual coordinates `qd = [v_base_w; omega_base_w; θ̇]` and the
//! centroidal quasi-velocities `qd_m = T qd = [v_com_w; omega_base_w; θ̇]` (method.md §1,
//! docs/conventions.md), all by the block structure of
//! `T = [[E, −[r_CB]×, J_Cθ], [0, E, 0], [0, 0, E]]` (`T⁻¹` flips the signs of the two
//! off-diagonal blocks; no dense product with `T` or `T⁻¹` anywhere):
//!
//! - vectors: [`quasi_from_usual`] (`T x`), [`usual_from_quasi`] (`T⁻¹ x`), and the Data forms
//!   [`t_mul`], [`t_inv_mul`];
//! - accelerations: [`qdd_quasi_from_usual`], [`qdd_usual_from_quasi`]
//!   (`qdd_m = T qdd + [a_C0; 0; 0]`, `a_C0` = CoM acceleration at `qdd = 0`);
//! - Jacobians and their biases: [`jacobian_to_quasi`] (`Ĵ = J T⁻¹`), [`bias_to_quasi`]
//!   (`J̇̂ qd_m`), the Data form [`jacobian_centroidal`];
//! - the mass matrix: [`mass_matrix_centroidal`] (`M_M = T⁻ᵀ M T⁻¹`).
//!
//! The blocks `r_CB`, `J_Cθ` and `a_C0` come from [`super::centroidal()`] at the same state.
use super::Data;
use nalgebra::{SMatrix, SVector, Vector3};

/// `x_m = T x` (e.g. `qd_m = T qd`): `v_C = v_B − r_CB × ω_B + J_Cθ θ̇`, other rows copied.
pub fn quasi_from_usual<const NJ: usize, const NV: usize>(
    x: &SVector<f64, NV>,
    r_cb_w: &Vector3<f64>,
    j_com_theta: &SMatrix<f64, 3, NJ>,
) -> SVector<f64, NV> {
    const { assert!(NV == NJ + 6, "NV must be NJ + 6") };
    let omega = x.fixed_rows::<3>(3).into_owned();
    let lin = x.fixed_rows::<3>(0) - r_cb_w.cross(&omega) + j_com_theta * x.fixed_rows::<NJ>(6);
    let mut out = *x;
    out.fixed_rows_mut::<3>(0).copy_from(&lin);
    out
}

/// `x = T⁻¹ x_m`: `v_B = v_C + r_CB × ω_B − J_Cθ θ̇`, other rows copied.
pub fn usual_from_quasi<const NJ: usize, const NV: usize>(
    x_m: &SVector<f64, NV>,
    r_cb_w: &Vector3<f64>,
    j_com_theta: &SMatrix<f64, 3, NJ>,
) -> SVector<f64, NV> {
    const { assert!(NV == NJ + 6, "NV must be NJ + 6") };
    let omega = x_m.fixed_rows::<3>(3).into_owned();
    let lin = x_m.fixed_rows::<3>(0) + r_cb_w.cross(&omega) - j_com_theta * x_m.fixed_rows::<NJ>(6);
    let mut out = *x_m;
    out.fixed_rows_mut::<3>(0).copy_from(&lin);
    out
}

/// Usual-coordinate Jacobian `J = [J_v | J_ω | J_θ]` (R×NV, columns `v_base_w`,
/// `omega_base_w`, θ̇) → quasi-velocity Jacobian by the block structure of `T⁻¹`
/// (method.md §1): `Ĵ = J T⁻¹ = [J_v, J_v [r_CB]× + J_ω, J_θ − J_v J_Cθ]`
/// (`r_CB = r_C − r_B`, `J_Cθ` = CoM Jacobian w.r.t. the joints). No dense product with `T⁻¹`.
pub fn jacobian_to_quasi<const R: usize, const NJ: usize, const NV: usize>(
    j_w: &SMatrix<f64, R, NV>,
    r_cb_w: &Vector3<f64>,
    j_com_theta: &SMatrix<f64, 3, NJ>,
) -> SMatrix<f64, R, NV> {
    const { assert!(NV == NJ + 6, "NV must be NJ + 6") };
    let j_v = j_w.fixed_view::<R, 3>(0, 0).into_owned();
    let mut out = *j_w;
    let w_block = j_v * crate::geom::skew(r_cb_w) + j_w.fixed_view::<R, 3>(0, 3);
    out.fixed_view_mut::<R, 3>(0, 3).copy_from(&w_block);
    for j in 0..NJ {
        let mut col = out.column_mut(6 + j);
        for i in 0..3 {
            col.axpy(-j_com_theta[(i, j)], &j_v.column(i), 1.0);
        }
    }
    out
}

/// `qd_M = T qd` with the blocks of the last [`super::centroidal()`] call.
pub fn t_mul<const NJ: usize, const NV: usize>(
    data: &Data<NJ, NV>,
    qd: &SVector<f64, NV>,
) -> SVector<f64, NV> {
    quasi_from_usual(qd, &data.centroidal.r_cb_w, &data.centroidal.j_com_theta)
}

/// `qd = T⁻¹ qd_M` with the blocks of the last [`super::centroidal()`] call.
pub fn t_inv_mul<const NJ: usize, const NV: usize>(
    data: &Data<NJ, NV>,
    qd_m: &SVector<f64, NV>,
) -> SVector<f64, NV> {
    usual_from_quasi(qd_m, &data.centroidal.r_cb_w, &data.centroidal.j_com_theta)
}

/// `M_M = T⁻ᵀ M T⁻¹` (method.md (1)) by the block structure of `T⁻¹ = [[E, X, −J], [0, E, 0],
/// [0, 0, E]]`, `X = [r_CB]×`, `J = J_Cθ`: columns `B = M T⁻¹`, then rows `T⁻ᵀ B`.
/// After [`super::crba`] and [`super::centroidal()`].
pub fn mass_matrix_centroidal<const NJ: usize, const NV: usize>(
    data: &Data<NJ, NV>,
    out: &mut SMatrix<f64, NV, NV>,
) {
    let cen = &data.centroidal;
    let x = crate::geom::skew(&cen.r_cb_w);
    let j = &cen.j_com_theta;
    out.copy_from(&data.mass_matrix);
    // Columns: B[:, 3..6] += M[:, 0..3] X; B[:, 6..] −= M[:, 0..3] J.
    let m0 = data.mass_matrix.fixed_columns::<3>(0);
    let mut c1 = out.fixed_columns_mut::<3>(3);
    c1.gemm(1.0, &m0, &x, 1.0);
    let mut c2 = out.fixed_columns_mut::<NJ>(6);
    c2.gemm(-1.0, &m0, j, 1.0);
    // Rows: R[3..6, :] += Xᵀ B[0..3, :]; R[6.., :] −= Jᵀ B[0..3, :].
    let b0: SMatrix<f64, 3, NV> = out.fixed_rows::<3>(0).into_owned();
    let mut r1 = out.fixed_rows_mut::<3>(3);
    r1.gemm_tr(1.0, &x, &b0, 1.0);
    let mut r2 = out.fixed_rows_mut::<NJ>(6);
    r2.gemm_tr(-1.0, j, &b0, 1.0);
}

/// Any usual-coordinate Jacobian mapped to quasi-velocities, `Ĵ = J T⁻¹`, with the blocks of
/// the last [`super::centroidal()`] call ([`jacobian_to_quasi`]). The matching bias is
/// `J̇̂ q̇_M = J̇ qd − J[:, 0..3] a_com_bias_w`.
pub fn jacobian_centroidal<const R: usize, const NJ: usize, const NV: usize>(
    data: &Data<NJ, NV>,
    j: &SMatrix<f64, R, NV>,
    out: &mut SMatrix<f64, R, NV>,
) {
    *out = jacobian_to_quasi(j, &data.centroidal.r_cb_w, &data.centroidal.j_com_theta);
}

/// Frame Jacobian in quasi-velocities, `Ĵ = J T⁻¹`, written directly from the kinematics (no
/// usual-coordinate `J` formed): `[[E, −[p − r_C]×, J_θ,lin − J_Cθ], [0, E, J_θ,ang]]` with `p`
/// the frame origin and `J_θ` nonzero only on the frame's chain — the same matrix as
/// [`super::frame_jacobian`] then [`jacobian_centroidal`]. After [`super::centroidal()`].
pub fn frame_jacobian_centroidal<const NJ: usize, const NV: usize>(
    model: &crate::model::Model<NJ>,
    data: &Data<NJ, NV>,
    frame: crate::model::FrameId,
    out: &mut SMatrix<f64, 6, NV>,
) {
    let (_, body, p, _) = super::kinematics::frame_point(model, data, frame);
    jacobian_centroidal_at(model, data, body, p, out);
}

/// [`frame_jacobian_centroidal`] of a point `p` on `body` (its chain from the root).
fn jacobian_centroidal_at<const NJ: usize, const NV: usize>(
    model: &crate::model::Model<NJ>,
    data: &Data<NJ, NV>,
    body: Option<usize>,
    p: glam::DVec3,
    out: &mut SMatrix<f64, 6, NV>,
) {
    const { assert!(NV == NJ + 6, "NV must be NJ + 6") };
    let cen = &data.centroidal;
    let jc = &cen.j_com_theta;
    let r_cb = crate::geom::to_glam(&cen.r_cb_w);
    // −[p − r_C]× = [r_CB]× − [p − r_B]×, formed as in `jacobian_to_quasi`.
    let d = p - data.base.r_w;
    let s = out.as_mut_slice();
    // Columns v_C = [E; 0] and ω_B = [−[p − r_C]×; E], element by element (no copy).
    s[..36].fill(0.0);
    for i in 0..3 {
        s[7 * i] = 1.0; // (i, i)
        s[18 + 7 * i + 3] = 1.0; // (3 + i, 3 + i)
    }
    (s[19], s[20]) = (r_cb.z - d.z, d.y - r_cb.y);
    (s[24], s[26]) = (d.z - r_cb.z, r_cb.x - d.x);
    (s[30], s[31]) = (r_cb.y - d.y, d.x - r_cb.x);
    let jcs = jc.as_slice();
    for (col, c) in s[36..].chunks_exact_mut(6).zip(jcs.chunks_exact(3)) {
        col.copy_from_slice(&[-c[0], -c[1], -c[2], 0.0, 0.0, 0.0]);
    }
    super::jacobian::chain_columns(model, data, body, p, s, |k| {
        glam::DVec3::new(jc[(0, k)], jc[(1, k)], jc[(2, k)])
    });
}

/// Everything the controller needs of one frame, from one placement of it (after
/// [`super::centroidal()`]): its pose, twist and quasi-velocity bias, and its quasi-velocity
/// Jacobian written to `j_hat` — the results of [`super::frame_placement`],
/// [`super::frame_velocity`], [`frame_bias_centroidal`] of [`super::frame_bias_acceleration`]
/// and [`frame_jacobian_centroidal`] without placing the frame four times.
pub fn frame_centroidal<const NJ: usize, const NV: usize>(
    model: &crate::model::Model<NJ>,
    data: &Data<NJ, NV>,
    frame: crate::model::FrameId,
    j_hat: &mut SMatrix<f64, 6, NV>,
) -> FrameCentroidal {
    let (b, body, p, rot) = super::kinematics::frame_point(model, data, frame);
    let r = p - b.r_w;
    let v = b.v_w + b.omega_w.cross(r);
    let a = b.a_bias_w + b.alpha_bias_w.cross(r) + b.omega_w.cross(b.omega_w.cross(r))
        - data.a_com_bias_w;
    let al = b.alpha_bias_w;
    jacobian_centroidal_at(model, data, body, p, j_hat);
    FrameCentroidal {
        r_w: p,
        rot_w: rot,
        v_w: v,
        omega_w: b.omega_w,
        jdot_qd_hat: SVector::<f64, 6>::new(a.x, a.y, a.z, al.x, al.y, al.z),
    }
}

/// Output of [`frame_centroidal`] (world-aligned, at the frame origin).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameCentroidal {
    pub r_w: glam::DVec3,
    /// Rotation frame → world.
    pub rot_w: glam::DMat3,
    pub v_w: glam::DVec3,
    pub omega_w: glam::DVec3,
    /// `J̇̂ qd_m = [a − a_C0; α]` (classical frame acceleration at `qdd = 0`, CoM's removed).
    pub jdot_qd_hat: SVector<f64, 6>,
}

/// Frame bias in quasi-velocity coordinates, `J̇̂ qd_m = [a − a_C0; α]` from the frame's
/// classical acceleration `[a; α]` at `qdd = 0` ([`super::frame_bias_acceleration`]): the form
/// of [`bias_to_quasi`] for a frame Jacobian, whose first three columns are `[E; 0]`.
pub fn frame_bias_centroidal<const NJ: usize, const NV: usize>(
    data: &Data<NJ, NV>,
    jdot_qd_w: &SVector<f64, 6>,
) -> SVector<f64, 6> {
    let a = data.a_com_bias_w;
    let mut out = *jdot_qd_w;
    out[0] -= a.x;
    out[1] -= a.y;
    out[2] -= a.z;
    out
}

/// Frame bias in quasi-velocity coordinates: `J̇̂ qd_m = J̇ qd − Ĵ [a_C0; 0; 0] = J̇ qd − J_v a_C0`
/// (`a_C0` = `a_com_bias_w`, the CoM acceleration at `qdd = 0`; `J_v` = first three columns of
/// `J`, equal to those of `Ĵ`).
pub fn bias_to_quasi<const R: usize, const NV: usize>(
    jdot_qd_w: &SVector<f64, R>,
    j_w: &SMatrix<f64, R, NV>,
    a_com_bias_w: &Vector3<f64>,
) -> SVector<f64, R> {
    jdot_qd_w - j_w.fixed_view::<R, 3>(0, 0) * a_com_bias_w
}

/// `qdd_m = T qdd + [a_C0; 0; 0]` (`a_C0` = `a_com_bias_w`, CoM acceleration at `qdd = 0`).
pub fn qdd_quasi_from_usual<const NJ: usize, const NV: usize>(
    qdd: &SVector<f64, NV>,
    r_cb_w: &Vector3<f64>,
    j_com_theta: &SMatrix<f64, 3, NJ>,
    a_com_bias_w: &Vector3<f64>,
) -> SVector<f64, NV> {
    let mut out = quasi_from_usual(qdd, r_cb_w, j_com_theta);
    let lin = out.fixed_rows::<3>(0) + a_com_bias_w;
    out.fixed_rows_mut::<3>(0).copy_from(&lin);
    out
}

/// `qdd = T⁻¹ (qdd_m − [a_C0; 0; 0])`: `v̇_B = (r̈_C − a_C0) + r_CB × ω̇_B − J_Cθ θ̈`, the
/// base angular and joint accelerations copied. The input of the RNEA for (22).
pub fn qdd_usual_from_quasi<const NJ: usize, const NV: usize>(
    qdd_m: &SVector<f64, NV>,
    r_cb_w: &Vector3<f64>,
    j_com_theta: &SMatrix<f64, 3, NJ>,
    a_com_bias_w: &Vector3<f64>,
) -> SVector<f64, NV> {
    let mut shifted = *qdd_m;
    let lin = shifted.fixed_rows::<3>(0) - a_com_bias_w;
    shifted.fixed_rows_mut::<3>(0).copy_from(&lin);
    usual_from_quasi(&shifted, r_cb_w, j_com_theta)
}
