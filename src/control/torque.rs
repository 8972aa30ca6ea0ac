//! Joint torques (method.md §8; paper (22)) and the maps between usual and quasi-velocity
//! coordinates by the block structure of `T` (method.md §1, docs/conventions.md):
//! `T = [[E, −[r_CB]×, J_Cθ], [0, E, 0], [0, 0, E]]`, `T⁻¹` flips the two off-diagonal blocks,
//! `qdd_m = T qdd + [a_C0; 0; 0]`.
pub use crate::rbd::{quasi_from_usual, usual_from_quasi};
use nalgebra::{SMatrix, SVector, Vector3, Vector6};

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

/// `τ_full ← τ_full − Σ_k J_kᵀ F_k` (usual coordinates), for a caller whose RNEA does not
/// take the contact wrenches as external forces.
pub fn subtract_contact_forces<const NC: usize, const NV: usize>(
    tau_full: &mut SVector<f64, NV>,
    j_contact_w: &[SMatrix<f64, 6, NV>; NC],
    f_contact_w: &[Vector6<f64>; NC],
) {
    for (j, f) in j_contact_w.iter().zip(f_contact_w) {
        tau_full.gemv_tr(-1.0, j, f, 1.0);
    }
}

/// Joint torques and the base residual of one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueSplit<const NJ: usize> {
    /// (22) joint torques τ [N·m].
    pub tau: SVector<f64, NJ>,
    /// The six base rows of `M q̈ + c + g − Σ J_kᵀ F_k` (should be ≈ 0 because task 1 enforces
    /// the centroidal rows): the per-tick self-check of method.md §8 [N, N·m].
    pub base_residual: Vector6<f64>,
}

/// (22) from the full inverse dynamics `τ_full = M q̈^ref + c + g − Σ_k J_kᵀ F_k^ref` (NV,
/// usual coordinates, computed by the caller at `q̈^ref` = [`qdd_usual_from_quasi`]):
/// joint rows = τ, base rows = the residual.
pub fn split_torques<const NJ: usize, const NV: usize>(
    tau_full: &SVector<f64, NV>,
) -> TorqueSplit<NJ> {
    const { assert!(NV == NJ + 6, "NV must be NJ + 6") };
    TorqueSplit {
        tau: tau_full.fixed_rows::<NJ>(6).into_owned(),
        base_residual: tau_full.fixed_rows::<6>(0).into_owned(),
    }
}
