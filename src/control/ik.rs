//! Prioritized acceleration-level inverse kinematics (method.md §7; paper (9), (17)–(21)) in
//! the centroidal quasi-velocity coordinates `qd_m = [v_com_w; omega_base_w; θ̇]`.
//!
//! Task 1 (balance + contacts) `A₁ = [A_M; Ĵ_c]`, task 2 (swing foot) `Ĵ_m`, task 3 (joint
//! damping). Row counts are const generics: single support `R1 = 12` (+ a 6-row swing task),
//! double support `R1 = 18` (no swing task): [`IkSingleSupport`], [`IkDoubleSupport`].
//! The quasi-velocity Jacobians and biases (`Ĵ = J T⁻¹`, `J̇̂ qd_m`) are formed by the caller
//! with [`crate::rbd::quasi`].
use super::angular::rotation_error;
use super::{Gains, Stage, StageError};
use crate::linalg::DampedPinv;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3, Vector6};

/// `L̇_C^ref = [ṗ^ref; l̇_C^ref]` (the centroidal rows of task 1, (18)).
pub fn momentum_rate_ref(p_dot_ref_w: &Vector3<f64>, l_dot_ref_w: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(
        p_dot_ref_w.x,
        p_dot_ref_w.y,
        p_dot_ref_w.z,
        l_dot_ref_w.x,
        l_dot_ref_w.y,
        l_dot_ref_w.z,
    )
}

/// Desired motion of an end link (21): pose, twist, acceleration (world, at the frame origin).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EndLinkDesired {
    pub r_w: Vector3<f64>,
    pub rot_w: Matrix3<f64>,
    pub v_w: Vector3<f64>,
    pub omega_w: Vector3<f64>,
    pub a_w: Vector3<f64>,
    pub alpha_w: Vector3<f64>,
}

/// (21) end-link reference acceleration `[v̇^ref; ẇ^ref]`:
/// `v̇^ref = v̇^des + K_v v^err + K_r r^err`, `ẇ^ref = ẇ^des + K_w ω^err + K_O e_O`,
/// `e_O` = rotation vector of `R_des Rᵀ`.
pub fn end_link_accel_ref(
    des: &EndLinkDesired,
    r_w: &Vector3<f64>,
    rot_w: &Matrix3<f64>,
    v_w: &Vector3<f64>,
    omega_w: &Vector3<f64>,
    gains: &Gains,
) -> Vector6<f64> {
    let lin = des.a_w + gains.k_v * (des.v_w - v_w) + gains.k_r * (des.r_w - r_w);
    let e_o = rotation_error(&des.rot_w, rot_w);
    let ang = des.alpha_w + gains.k_w * (des.omega_w - omega_w) + gains.k_o * e_o;
    Vector6::new(lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)
}

/// (20) `q̈_DH = [0; m ⊙ (−D_js θ̇ + K_θ (θ₀ − θ))]`, `m` = mask of the damped joints (the arms
/// by default: joints with no task of their own); `K_θ = 0` in the paper.
pub fn joint_damping_accel<const NJ: usize, const NV: usize>(
    theta_dot: &SVector<f64, NJ>,
    theta: &SVector<f64, NJ>,
    theta_0: &SVector<f64, NJ>,
    mask: &[bool; NJ],
    d_js: f64,
    k_theta: f64,
) -> SVector<f64, NV> {
    const { assert!(NV == NJ + 6, "NV must be NJ + 6") };
    let mut out = SVector::<f64, NV>::zeros();
    for (j, &on) in mask.iter().enumerate() {
        if on {
            out[6 + j] = -d_js * theta_dot[j] + k_theta * (theta_0[j] - theta[j]);
        }
    }
    out
}

/// Mask of joints `start..end` (a robot's damped joints are its spec's, `RobotSpec::damped`).
pub fn joint_mask<const NJ: usize>(joints: core::ops::Range<usize>) -> [bool; NJ] {
    let mut m = [false; NJ];
    for (j, x) in m.iter_mut().enumerate() {
        *x = joints.contains(&j);
    }
    m
}

/// Task 1 inputs: centroidal rows and the contacts (NC = 1 or 2; `R1 = 6 + 6 NC`).
#[derive(Clone, Copy, Debug)]
pub struct Task1<'a, const NC: usize, const NV: usize> {
    /// `A_M` (6×NV) = `[[M E, 0, 0], [0, I_C, H_C]]`.
    pub a_m: &'a SMatrix<f64, 6, NV>,
    /// `c_m = İ_C ω_B + Ḣ_C θ̇` (so `Ȧ_M qd_m = [0; c_m]`).
    pub c_m: &'a Vector3<f64>,
    /// `L̇_C^ref = [ṗ^ref; l̇_C^ref]`.
    pub l_dot_ref: &'a Vector6<f64>,
    /// Contact Jacobians `Ĵ_c,k` (quasi-velocity coordinates).
    pub j_contact_hat: [&'a SMatrix<f64, 6, NV>; NC],
    /// Contact biases `J̇̂_c,k qd_m`.
    pub jdot_qd_contact_hat: &'a [Vector6<f64>; NC],
    /// Per contact, where the nonzeros of its angular rows end: they touch `ω_B` and the
    /// joints of its chain only (columns `3..end`, `end = 7 +` the chain's largest joint index
    /// for a chain from the base; the caller guarantees zeros beyond). `NV` = dense.
    pub contact_angular_end: &'a [usize; NC],
}

/// Task 2 inputs: one free end link (the swing foot).
#[derive(Clone, Copy, Debug)]
pub struct Task2<'a, const NV: usize> {
    /// `Ĵ_m` (6×NV, quasi-velocity coordinates).
    pub j_hat: &'a SMatrix<f64, 6, NV>,
    /// `J̇̂_m qd_m`.
    pub jdot_qd_hat: &'a Vector6<f64>,
    /// `V̇_m^ref` from (21).
    pub v_dot_ref: &'a Vector6<f64>,
    /// Where the nonzeros of `Ĵ_m`'s angular rows end (as [`Task1::contact_angular_end`]; one
    /// outside `4..=NV` is refused by the solve).
    pub angular_end: usize,
}

impl<const NV: usize> Task2<'_, NV> {
    /// [`Self::angular_end`], refused outside `4..=NV` (the angular rows touch `ω_B` at least,
    /// columns `3..6`): a bad task is the status `Factorization(IkTask2)`, not a slice panic.
    fn checked_angular_end(&self) -> Result<usize, StageError> {
        let e = self.angular_end;
        if e > 3 && e <= NV {
            Ok(e)
        } else {
            Err(StageError::Factorization(Stage::IkTask2))
        }
    }
}

/// Workspace of the prioritized IK with `R1` task-1 rows and `RS = R1 + 3` rows of the
/// stacked system ([`Self::solve`]: task 1's `R1 − 3` rows `C` and the swing task's 6). No
/// allocation.
#[derive(Clone, Debug)]
pub struct PrioritizedIk<const R1: usize, const RS: usize, const NV: usize> {
    /// The tick's one factorization ([`Self::solve`]): `S = [C; Ĵ_m,3]` by priority.
    stacked: DampedPinv<RS, NV>,
    /// Pseudo-inverse of `A₁` without its linear-momentum rows and `v_C` columns (the block
    /// `C` of [`Self::solve_task1`]: `R1 − 3` rows, columns `3..NV`; the textbook order).
    pub task1: DampedPinv<R1, NV>,
    /// Pseudo-inverse of `J̄_m = Ĵ_m N(A₁)` formed explicitly ([`Self::solve_explicit`] only).
    pub task2: DampedPinv<6, NV>,
    /// `q̈_1` (task 1) of the last [`Self::solve_task1`].
    pub qdd_1: SVector<f64, NV>,
    /// `q̈_DH` of task 3 is zero outside these columns ([`Self::set_damped_columns`]).
    damped_cols: (usize, usize),
}

/// Single support: task 1 has 12 rows (+ the swing task).
pub type IkSingleSupport<const NV: usize> = PrioritizedIk<12, 15, NV>;
/// Double support: task 1 has 18 rows (no swing task).
pub type IkDoubleSupport<const NV: usize> = PrioritizedIk<18, 21, NV>;

impl<const R1: usize, const RS: usize, const NV: usize> Default for PrioritizedIk<R1, RS, NV> {
    fn default() -> Self {
        Self::new()
    }
}

/// Task 1's rows `C` into the columns `0..R1 − 3` of `at` (`Aᵀ`, all `NV` rows: the `v_C`
/// entries `0..3` are `B`), their right-hand side `b_C` into `b` and their ends into `ends`,
/// ordered by their nonzeros: the contacts' angular rows (ω_B and their chains only), the
/// angular-momentum rows, the contacts' linear rows (a permutation of the rows of C: the same
/// pseudo-inverse). Returns `v̇_C = ṗ^ref / M`; errors if `M` is not positive and finite.
fn load_task1<const NC: usize, const R: usize, const NV: usize>(
    t1: &Task1<'_, NC, NV>,
    at: &mut SMatrix<f64, NV, R>,
    b: &mut SVector<f64, R>,
    ends: &mut [usize; R],
) -> Result<Vector3<f64>, StageError> {
    let mass = t1.a_m[(0, 0)];
    if !(mass.is_finite() && mass > 0.0) {
        return Err(StageError::Factorization(Stage::IkTask1));
    }
    debug_assert!(
        t1.a_m
            .fixed_rows::<3>(0)
            .iter()
            .filter(|x| **x != 0.0)
            .count()
            <= 3,
        "A_M's linear rows must be [M E, 0, 0]"
    );
    for (k, (jc, bk)) in t1
        .j_contact_hat
        .iter()
        .zip(t1.jdot_qd_contact_hat)
        .enumerate()
    {
        rows_to_columns(jc, 3, at, 3 * k);
        rows_to_columns(jc, 0, at, 3 * NC + 3 + 3 * k);
        for r in 0..3 {
            b[3 * k + r] = -bk[3 + r];
            b[3 * NC + 3 + 3 * k + r] = -bk[r];
            ends[3 * k + r] = t1.contact_angular_end[k];
            ends[3 * NC + 3 + 3 * k + r] = NV;
        }
    }
    rows_to_columns(t1.a_m, 3, at, 3 * NC);
    for r in 0..3 {
        b[3 * NC + r] = t1.l_dot_ref[3 + r] - t1.c_m[r];
        ends[3 * NC + r] = NV;
    }
    Ok(t1.l_dot_ref.fixed_rows::<3>(0) / mass)
}

/// Rows `r0..r0 + 3` of the 6×NV `j` into the columns `c0..c0 + 3` of `at` (NV×R): a
/// transposed copy that reads `j` column by column (contiguous) instead of through strided views.
#[inline(always)]
fn rows_to_columns<const NV: usize, const R: usize>(
    j: &SMatrix<f64, 6, NV>,
    r0: usize,
    at: &mut SMatrix<f64, NV, R>,
    c0: usize,
) {
    // The callers' layouts put c0 + 3 ≤ R (const-asserted row counts): the `else` is
    // unreachable, kept as a checked no-op rather than a slice panic in the tick.
    let (Some(dst), js) = (
        at.as_mut_slice().get_mut(c0 * NV..(c0 + 3) * NV),
        j.as_slice(),
    ) else {
        debug_assert!(
            false,
            "rows_to_columns: columns {c0}..{} outside Aᵀ",
            c0 + 3
        );
        return;
    };
    let (d0, rest) = dst.split_at_mut(NV);
    let (d1, d2) = rest.split_at_mut(NV);
    for (c, col) in js.chunks_exact(6).enumerate() {
        let x = &col[r0..r0 + 3];
        d0[c] = x[0];
        d1[c] = x[1];
        d2[c] = x[2];
    }
}

/// `b_i −= B_i v̇_C` for the rows `0..rows` of `Aᵀ` (`B` = their `v_C` entries): the right-hand
/// side of the rows without their `v_C` columns.
fn remove_v_c<const R: usize, const NV: usize>(
    at: &SMatrix<f64, NV, R>,
    b: &mut SVector<f64, R>,
    rows: usize,
    v_c: &Vector3<f64>,
) {
    for i in 0..rows {
        let a = at.fixed_view::<3, 1>(0, i);
        b[i] -= a[0] * v_c[0] + a[1] * v_c[1] + a[2] * v_c[2];
    }
}

impl<const R1: usize, const RS: usize, const NV: usize> PrioritizedIk<R1, RS, NV> {
    /// Zeroed workspace.
    pub fn new() -> Self {
        const {
            assert!(
                RS == R1 + 3,
                "RS must be R1 + 3 (task 1's rows C and a swing task)"
            )
        };
        Self {
            stacked: DampedPinv::new(),
            task1: DampedPinv::new(),
            task2: DampedPinv::new(),
            qdd_1: SVector::zeros(),
            damped_cols: (0, NV),
        }
    }

    /// Declares `q̈_DH` (task 3) zero outside columns `lo..hi` (setup: the hull of the damped
    /// joints `6 + j`); its products with the task rows skip the rest. Default: all columns.
    pub fn set_damped_columns(&mut self, lo: usize, hi: usize) {
        self.damped_cols = (lo.min(NV), hi.min(NV));
    }

    /// (17) `q̈_M^ref = q̈_1 + q̈_2 + q̈_3` for one tick with one factorization: tasks 1 and 2
    /// (if `swing` is given: single support) stacked by priority, `S = [C; Ĵ_m,3]` (`C` = task
    /// 1 without its linear-momentum rows and `v_C` columns, as in [`Self::solve_task1`];
    /// `Ĵ_m,3` = the swing rows' columns `3..`), and
    /// `q̈ = [v̇_C; q̈_DH + S⁺ (b_S − S q̈_DH)]` (`b_S` = both tasks' right-hand sides less their
    /// `v̇_C` columns).
    ///
    /// Why this is the prioritized solution of [`Self::solve_explicit`] with the same damping:
    /// the Cholesky factor of `S Sᵀ + λ² E` is `[[L, 0], [Wᵀ, L₂]]` with `L Lᵀ = C Cᵀ + λ² E`
    /// (task 1's factor), `W = L⁻¹ C Ĵ₃ᵀ = Z Ĵ₃ᵀ` and `L₂ L₂ᵀ = Ĵ₃ Ĵ₃ᵀ − Wᵀ W + λ² E`, which is
    /// `J̄_m J̄_mᵀ + λ² E` (`J̄_m = Ĵ_m N(A₁)`, `N = E − ZᵀZ`, up to the damping's `N² ≈ N`).
    /// Solving through it gives `Sᵀ (S Sᵀ + λ² E)⁻¹ b = C⁺ b_C + N Ĵ₃ᵀ (L₂ L₂ᵀ)⁻¹ (b₂ − Ĵ₃ C⁺
    /// b_C)`, that is `q̈_1 + q̈_2`, and the offset by `q̈_DH` adds `N(A₁) N(J̄_m) q̈_DH = q̈_3`.
    /// The task-1 rows come first, so a failing pivot names its task. Errors if a
    /// factorization fails or the result is not finite.
    pub fn solve<const NC: usize>(
        &mut self,
        t1: &Task1<'_, NC, NV>,
        swing: Option<&Task2<'_, NV>>,
        qdd_dh: &SVector<f64, NV>,
        lambda: f64,
    ) -> Result<SVector<f64, NV>, StageError> {
        const { assert!(R1 == 6 + 6 * NC, "R1 must be 6 + 6 NC") };
        let n1 = R1 - 3;
        let mut b = SVector::<f64, RS>::zeros();
        let mut ends = [NV; RS];
        let at = self.stacked.a_transpose_mut();
        let v_c = load_task1(t1, at, &mut b, &mut ends)?;
        let rows = match swing {
            Some(t2) => {
                let e = t2.checked_angular_end()?;
                rows_to_columns(t2.j_hat, 3, at, n1);
                rows_to_columns(t2.j_hat, 0, at, n1 + 3);
                for r in 0..3 {
                    b[n1 + r] = t2.v_dot_ref[3 + r] - t2.jdot_qd_hat[3 + r];
                    b[n1 + 3 + r] = t2.v_dot_ref[r] - t2.jdot_qd_hat[r];
                    ends[n1 + r] = e;
                }
                n1 + 6
            }
            None => n1,
        };
        remove_v_c(at, &mut b, rows, &v_c);
        match self
            .stacked
            .factor_gram_sparse(lambda, rows, 3, &ends[..rows])
        {
            Ok(()) => {}
            Err(_) if self.stacked.failed_row().is_some_and(|r| r >= n1) => {
                return Err(StageError::Factorization(Stage::IkTask2))
            }
            Err(_) => return Err(StageError::Factorization(Stage::IkTask1)),
        }
        let (lo, hi) = self.damped_cols;
        b -= self.stacked.a_mul_sparse(qdd_dh, lo, hi);
        let mut qdd = *qdd_dh;
        self.stacked.solve_add_into(&b, &mut qdd);
        qdd.fixed_rows_mut::<3>(0).copy_from(&v_c);
        finite(qdd)
    }

    /// (18) task 1 alone: `q̈_1 = A₁⁺ b₁`, `A₁ = [A_M; Ĵ_c]`, `b₁ = [L̇_ref − [0; c_m]; −J̇̂_c qd_m]`
    /// into `self.qdd_1`, leaving `A₁⁺` factored in `self.task1` for the projections of
    /// [`Self::solve_explicit`].
    ///
    /// By the block structure of `A_M` (method.md (8)): its linear rows are `[M E, 0, 0]`, so
    /// `v̇_C = ṗ^ref / M` exactly and the remaining rows `C` (angular momentum and contacts,
    /// columns `ω_B, θ`) are solved for the rest: `q̈_1 = [ṗ^ref / M; C⁺ (b_C − B v̇_C)]`
    /// (`B` = their `v_C` columns), the same minimum-norm solution as the dense `A₁⁺ b₁` for
    /// full row rank (the damping then acts on `C` only: a relative `O(λ²/σ²)` difference).
    /// Likewise `N(A₁) = diag(0, N(C))`. Errors if `M` is not positive and finite.
    pub fn solve_task1<const NC: usize>(
        &mut self,
        t1: &Task1<'_, NC, NV>,
        lambda: f64,
    ) -> Result<(), StageError> {
        const { assert!(R1 == 6 + 6 * NC, "R1 must be 6 + 6 NC") };
        let mut b_c = SVector::<f64, R1>::zeros();
        let mut ends = [NV; R1];
        let at = self.task1.a_transpose_mut();
        let v_c = load_task1(t1, at, &mut b_c, &mut ends)?;
        remove_v_c(at, &mut b_c, R1 - 3, &v_c);
        self.task1
            .factor_loaded_sparse(lambda, R1 - 3, 3, &ends[..3 * NC])
            .map_err(|_| StageError::Factorization(Stage::IkTask1))?;
        self.task1.solve_into(&b_c, &mut self.qdd_1);
        self.qdd_1.fixed_rows_mut::<3>(0).copy_from(&v_c);
        Ok(())
    }

    /// (17)–(20) in the textbook order, the reference of [`Self::solve`] (tests, benchmark):
    /// `q̈_1` by [`Self::solve_task1`], `J̄_mᵀ = N(A₁) Ĵ_mᵀ` formed column by column and
    /// factored, `q̈_2 = J̄_m⁺ b₂`, `q̈_3 = N(A₁) N(J̄_m) q̈_DH`. Returns `[q̈_1, q̈_2, q̈_3]`
    /// (`q̈_2 = 0` without a swing task).
    pub fn solve_explicit<const NC: usize>(
        &mut self,
        t1: &Task1<'_, NC, NV>,
        swing: Option<&Task2<'_, NV>>,
        qdd_dh: &SVector<f64, NV>,
        lambda: f64,
    ) -> Result<[SVector<f64, NV>; 3], StageError> {
        self.solve_task1(t1, lambda)?;
        let (mut q2, mut q3) = (SVector::<f64, NV>::zeros(), *qdd_dh);
        if let Some(t2) = swing {
            let e = t2.checked_angular_end()?;
            let jbar_t = self.task2.a_transpose_mut();
            jbar_t.tr_copy_from(t2.j_hat);
            self.task1
                .project_columns_sparse_mut(jbar_t, &[NV, NV, NV, e, e, e]);
            jbar_t.fixed_rows_mut::<3>(0).fill(0.0);
            self.task2
                .factor_loaded_block(lambda, 6, 3)
                .map_err(|_| StageError::Factorization(Stage::IkTask2))?;
            let b2 = t2.v_dot_ref - t2.jdot_qd_hat - t2.j_hat * self.qdd_1;
            self.task2.solve_into(&b2, &mut q2);
            self.task2.project_mut(&mut q3);
        }
        self.task1.project_mut(&mut q3);
        q3.fixed_rows_mut::<3>(0).fill(0.0);
        finite(self.qdd_1 + q2 + q3)?;
        Ok([self.qdd_1, q2, q3])
    }
}

/// `x` if every entry is finite.
fn finite<const NV: usize>(x: SVector<f64, NV>) -> Result<SVector<f64, NV>, StageError> {
    if x.iter().all(|v| v.is_finite()) {
        Ok(x)
    } else {
        Err(StageError::NonFinite(Stage::IkTask1))
    }
}
