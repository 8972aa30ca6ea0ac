//! Damped pseudo-inverse of a wide matrix `A` (R×N, R ≤ N) with a fixed flop count.
//!
//! `A⁺ = Aᵀ (A Aᵀ + λ² E)⁻¹`. With `A Aᵀ + λ² E = L Lᵀ` (Cholesky) and `Zᵀ = Aᵀ L⁻ᵀ`
//! (one right-hand triangular solve, column by column), `A⁺ b = Zᵀ (L⁻¹ b)` and
//! `A⁺ A = Zᵀ Z`, so the null-space projector `N(A) = E − Zᵀ Z` is applied to a vector as
//! `v − Zᵀ (Z v)` and never formed (facts.md "nalgebra": this order is ~3× faster than
//! solving with the N columns of `A` as right-hand sides).
//!
//! Accuracy: for full row rank `A` the result differs from the exact `A⁺` by a relative
//! `O(λ² / σ_min²)` (σ_min the smallest singular value of `A`): with the default
//! `λ = 1e-8` that is below round-off unless `σ_min < 1e-4`. Near singularity the damping
//! bounds the solution: each singular direction is scaled by `σ / (σ² + λ²) ≤ 1 / (2λ)`,
//! so `‖A⁺ b‖ ≤ ‖b‖ / (2λ)`. A factorization that fails (a non-positive or non-finite pivot,
//! e.g. NaN in `A`, or a rank-deficient `A` with `λ` below round-off) returns
//! [`PinvError::NotPositiveDefinite`], never panics, and leaves the workspace zeroed, so
//! `solve` then returns 0 and `project` returns its argument unchanged.
use nalgebra::{Cholesky, SMatrix, SVector};

/// Default damping λ (method.md §10: λ = 1e-8 walked, ≤ 1e-4 walked, 1e-2 fell; the rows
/// are not scaled, so λ is in the units of the rows of `A`).
pub const DEFAULT_DAMPING: f64 = 1e-8;

/// Why a factorization failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PinvError {
    /// `A Aᵀ + λ² E` had a non-positive or non-finite Cholesky pivot.
    #[error("A Aᵀ + λ²E is not positive definite (rank-deficient A with too little damping, or non-finite entries)")]
    NotPositiveDefinite,
    /// λ was negative or not finite.
    #[error("damping λ must be finite and ≥ 0")]
    BadDamping,
}

/// Workspace of the damped pseudo-inverse of an R×N matrix (R ≤ N). No allocation.
#[derive(Clone, Debug)]
pub struct DampedPinv<const R: usize, const N: usize> {
    /// `Aᵀ` (N×R), loaded by [`Self::factor`] or through [`Self::a_transpose_mut`].
    at: SMatrix<f64, N, R>,
    /// Lower Cholesky factor of `A Aᵀ + λ² E` (strict upper part is garbage).
    l: SMatrix<f64, R, R>,
    /// `Zᵀ = Aᵀ L⁻ᵀ` (N×R).
    zt: SMatrix<f64, N, R>,
    /// Smallest and largest Cholesky pivot of the last successful factorization.
    pivot_min: f64,
    pivot_max: f64,
}

impl<const R: usize, const N: usize> Default for DampedPinv<R, N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const R: usize, const N: usize> DampedPinv<R, N> {
    /// Zeroed workspace.
    pub fn new() -> Self {
        const {
            assert!(
                R <= N && R > 0,
                "DampedPinv needs 0 < R <= N (a wide matrix)"
            )
        };
        Self {
            at: SMatrix::zeros(),
            l: SMatrix::zeros(),
            zt: SMatrix::zeros(),
            pivot_min: 0.0,
            pivot_max: 0.0,
        }
    }

    /// Loads `A` (as `Aᵀ`) and factors `A Aᵀ + λ² E`.
    pub fn factor(&mut self, a: &SMatrix<f64, R, N>, lambda: f64) -> Result<(), PinvError> {
        a.transpose_to(&mut self.at);
        self.factor_loaded(lambda)
    }

    /// `Aᵀ` (N×R) to fill in place before [`Self::factor_loaded`] (saves a transpose when the
    /// caller builds `A` row block by row block).
    pub fn a_transpose_mut(&mut self) -> &mut SMatrix<f64, N, R> {
        &mut self.at
    }

    /// `Aᵀ` as last loaded.
    pub fn a_transpose(&self) -> &SMatrix<f64, N, R> {
        &self.at
    }

    /// Factors `A Aᵀ + λ² E` for the `Aᵀ` already in the workspace and forms `Zᵀ = Aᵀ L⁻ᵀ`.
    pub fn factor_loaded(&mut self, lambda: f64) -> Result<(), PinvError> {
        if !(lambda.is_finite() && lambda >= 0.0) {
            self.clear();
            return Err(PinvError::BadDamping);
        }
        // Gram matrix, lower triangle only (Cholesky reads only that): dots of columns of Aᵀ.
        let mut gram = SMatrix::<f64, R, R>::zeros();
        for j in 0..R {
            let col_j = self.at.column(j);
            for i in j..R {
                gram[(i, j)] = self.at.column(i).dot(&col_j);
            }
            gram[(j, j)] += lambda * lambda;
        }
        let Some(chol) = Cholesky::new(gram) else {
            self.clear();
            return Err(PinvError::NotPositiveDefinite);
        };
        self.l = chol.unpack_dirty();
        let mut pmin = f64::INFINITY;
        let mut pmax = 0.0_f64;
        for j in 0..R {
            let p = self.l[(j, j)];
            if !(p.is_finite() && p > 0.0) {
                self.clear();
                return Err(PinvError::NotPositiveDefinite);
            }
            pmin = pmin.min(p);
            pmax = pmax.max(p);
        }
        // Zᵀ Lᵀ = Aᵀ, column by column: zt_j = (at_j − Σ_{k<j} L_jk zt_k) / L_jj (axpy form).
        let l = &self.l;
        let at = self.at.as_slice();
        let zs = self.zt.as_mut_slice();
        for j in 0..R {
            let (done, rest) = zs.split_at_mut(j * N);
            let col_j = &mut rest[..N];
            col_j.copy_from_slice(&at[j * N..(j + 1) * N]);
            for (k, col_k) in done.chunks_exact(N).enumerate() {
                let ljk = l[(j, k)];
                for (x, y) in col_j.iter_mut().zip(col_k) {
                    *x -= ljk * y;
                }
            }
            let inv = 1.0 / l[(j, j)];
            for x in col_j.iter_mut() {
                *x *= inv;
            }
        }
        self.pivot_min = pmin;
        self.pivot_max = pmax;
        Ok(())
    }

    fn clear(&mut self) {
        self.l.fill(0.0);
        self.zt.fill(0.0);
        self.pivot_min = 0.0;
        self.pivot_max = 0.0;
    }

    /// `(min / max Cholesky pivot)²` of the last factorization: an estimate of the reciprocal
    /// condition number of `A Aᵀ + λ² E` (0 after a failure). Diagnostic only.
    pub fn pivot_ratio(&self) -> f64 {
        if self.pivot_max > 0.0 {
            let r = self.pivot_min / self.pivot_max;
            r * r
        } else {
            0.0
        }
    }

    /// `Zᵀ = Aᵀ L⁻ᵀ` (N×R) of the last factorization; `A⁺ A = Zᵀ Z`.
    pub fn zt(&self) -> &SMatrix<f64, N, R> {
        &self.zt
    }

    /// `x = A⁺ b = Zᵀ (L⁻¹ b)`.
    pub fn solve(&self, b: &SVector<f64, R>) -> SVector<f64, N> {
        // Forward substitution y = L⁻¹ b.
        let mut y = *b;
        for j in 0..R {
            let ljj = self.l[(j, j)];
            let yj = if ljj > 0.0 { y[j] / ljj } else { 0.0 };
            y[j] = yj;
            for i in (j + 1)..R {
                y[i] -= self.l[(i, j)] * yj;
            }
        }
        let mut x = SVector::<f64, N>::zeros();
        for j in 0..R {
            x.axpy(y[j], &self.zt.column(j), 1.0);
        }
        x
    }

    /// `N(A) v = v − Zᵀ (Z v)` (the damped null-space projector applied to a vector).
    pub fn project(&self, v: &SVector<f64, N>) -> SVector<f64, N> {
        let mut out = *v;
        self.project_mut(&mut out);
        out
    }

    /// In-place `v ← N(A) v`.
    pub fn project_mut(&self, v: &mut SVector<f64, N>) {
        let mut c = SVector::<f64, R>::zeros();
        for j in 0..R {
            c[j] = self.zt.column(j).dot(v);
        }
        for j in 0..R {
            v.axpy(-c[j], &self.zt.column(j), 1.0);
        }
    }

    /// In-place `M ← N(A) M` column by column (e.g. `J̄ᵀ = N(A) Jᵀ`).
    pub fn project_columns_mut<const C: usize>(&self, m: &mut SMatrix<f64, N, C>) {
        for mut col in m.column_iter_mut() {
            let mut c = SVector::<f64, R>::zeros();
            for j in 0..R {
                c[j] = self.zt.column(j).dot(&col);
            }
            for j in 0..R {
                col.axpy(-c[j], &self.zt.column(j), 1.0);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_exact_case() {
        // A = [1 0 0; 0 2 0]: A⁺ b = [b0, b1/2, 0], N(A) = diag(0, 0, 1).
        let a = SMatrix::<f64, 2, 3>::new(1.0, 0.0, 0.0, 0.0, 2.0, 0.0);
        let mut p = DampedPinv::<2, 3>::new();
        p.factor(&a, DEFAULT_DAMPING).unwrap();
        let x = p.solve(&SVector::<f64, 2>::new(3.0, 4.0));
        assert!((x - SVector::<f64, 3>::new(3.0, 2.0, 0.0)).norm() < 1e-14);
        let n = p.project(&SVector::<f64, 3>::new(1.0, 1.0, 1.0));
        assert!((n - SVector::<f64, 3>::new(0.0, 0.0, 1.0)).norm() < 1e-14);
    }

    #[test]
    fn nan_input_is_a_status_not_a_panic() {
        let mut a = SMatrix::<f64, 2, 3>::identity();
        a[(1, 2)] = f64::NAN;
        let mut p = DampedPinv::<2, 3>::new();
        assert_eq!(p.factor(&a, 1e-8), Err(PinvError::NotPositiveDefinite));
        assert_eq!(
            p.solve(&SVector::<f64, 2>::new(1.0, 1.0)),
            SVector::<f64, 3>::zeros()
        );
        let v = SVector::<f64, 3>::new(1.0, 2.0, 3.0);
        assert_eq!(p.project(&v), v);
        assert_eq!(
            p.factor(&SMatrix::identity(), -1.0),
            Err(PinvError::BadDamping)
        );
        // A zero matrix without damping fails; with damping it gives 0.
        assert_eq!(
            p.factor(&SMatrix::zeros(), 0.0),
            Err(PinvError::NotPositiveDefinite)
        );
        p.factor(&SMatrix::zeros(), 1e-3).unwrap();
        assert_eq!(p.solve(&SVector::<f64, 2>::new(1.0, 1.0)).norm(), 0.0);
    }
}
