//! Joint torques (method.md §8; paper (22)): the split of the full inverse dynamics into the
//! joint torques and the base-row self-check. The RNEA itself is [`crate::rbd::rnea`] and the
//! map of `q̈^ref` back to the usual coordinates is [`crate::rbd::quasi`] (both wired by the
//! controller).
use nalgebra::{SMatrix, SVector, Vector6};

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

/// `τ_j ← τ_j + a_j q̈_j` for each joint with armature `a_j` > 0 (the rotor inertia the RNEA's
/// rigid bodies do not hold: a joint-space diagonal inertia, as MuJoCo's and Pinocchio's
/// armature); `qdd_joints` = the joint rows of `q̈^ref`. A joint without armature is untouched
/// (no `+ 0.0`).
pub fn add_armature_torques<const NJ: usize>(
    tau: &mut SVector<f64, NJ>,
    armature: &[f64; NJ],
    qdd_joints: &[f64; NJ],
) {
    for ((t, &a), &qdd) in tau.iter_mut().zip(armature).zip(qdd_joints) {
        if a > 0.0 {
            *t += a * qdd;
        }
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
/// usual coordinates, computed by the caller at `q̈^ref` = `rbd::qdd_usual_from_quasi`):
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
