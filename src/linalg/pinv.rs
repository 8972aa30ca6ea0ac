//! Damped pseudo-inverse of a wide matrix `A` (R×N, R ≤ N) with a fixed flop count.
//!
//! `A⁺ = Aᵀ (A Aᵀ + λ² E)⁻¹`. With `A Aᵀ + λ² E = L Lᵀ` (Cholesky) and `Zᵀ = Aᵀ L⁻ᵀ`
//! (one right-hand triangular solve, column by column), `A⁺ b = Zᵀ (L⁻¹ b)` and
//! `A⁺ A = Zᵀ Z`, so the null-space projector `N(A) = E − Zᵀ Z` is applied to a vector as
//! `v − Zᵀ (Z v)` and never formed (facts.md "nalgebra": this order is ~3× faster than
//! solving with the N columns of `A` as right-hand sides).
//!
//! A block form skips structure the caller knows: [`DampedPinv::factor_loaded_block`] factors
//! only the leading `rows` rows of `A` and only its columns `col0..N` (the caller guarantees
//! or removes the rest, e.g. the prioritized IK eliminates the CoM-velocity columns first);
//! `solve` then returns 0 in the entries `< col0` and the projector leaves them unchanged.
//! [`DampedPinv::factor_loaded_sparse`] also takes, for the leading rows, where each row's
//! nonzeros end (`A[i, end_i..] = 0`, e.g. a contact's angular rows touch only `ω_B` and its
//! leg chain): the Gram entries, `Zᵀ` and every product with `Zᵀ` then skip the known zeros
//! (`Zᵀ`'s column `j` is zero beyond the largest end of rows `0..=j`). The same result up to
//! round-off, a fixed flop count for fixed ends.
//!
//! Accuracy: for full row rank `A` the result differs from the exact `A⁺` by a relative
//! `O(λ² / σ_min²)` (σ_min the smallest singular value of `A`): with the default
//! `λ = 1e-8` that is below round-off unless `σ_min < 1e-4`. Near singularity the damping
//! bounds the solution: each singular direction is scaled by `σ / (σ² + λ²) ≤ 1 / (2λ)`,
//! so `‖A⁺ b‖ ≤ ‖b‖ / (2λ)`. A factorization that fails (a non-positive or non-finite pivot,
//! e.g. NaN in `A`, or a rank-deficient `A` with `λ` below round-off) returns
//! [`PinvError::NotPositiveDefinite`], never panics, and leaves the workspace zeroed, so
//! `solve` then returns 0 and `project` returns its argument unchanged.
use nalgebra::{SMatrix, SVector};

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
    /// The block of [`DampedPinv::factor_loaded_block`] was empty or outside `A`.
    #[error("block outside A: need 0 < rows <= R and col0 < N")]
    BadBlock,
}

/// `a · b` of two equal-length slices, four partial sums (a fixed order, vectorizable).
#[inline(always)]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut s = [0.0f64; 4];
    let (a4, b4) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ar, br) = (a4.remainder(), b4.remainder());
    for (x, y) in a4.zip(b4) {
        for i in 0..4 {
            s[i] += x[i] * y[i];
        }
    }
    for (i, (x, y)) in ar.iter().zip(br).enumerate() {
        s[i] += x * y;
    }
    (s[0] + s[1]) + (s[2] + s[3])
}

/// `x ← x − c y` on equal-length slices.
#[inline(always)]
pub(crate) fn axpy_neg(x: &mut [f64], c: f64, y: &[f64]) {
    for (a, b) in x.iter_mut().zip(y) {
        *a -= c * b;
    }
}

/// Workspace of the damped pseudo-inverse of an R×N matrix (R ≤ N). No allocation.
#[derive(Clone, Debug)]
pub struct DampedPinv<const R: usize, const N: usize> {
    /// `Aᵀ` (N×R), loaded by [`Self::factor`] or through [`Self::a_transpose_mut`].
    at: SMatrix<f64, N, R>,
    /// `Lᵀ`, `L` the lower Cholesky factor of `A Aᵀ + λ² E` (the active `rows × rows` block;
    /// stored transposed so that a row of `L` is a contiguous column; zero below the diagonal).
    lt: SMatrix<f64, R, R>,
    /// `Zᵀ = Aᵀ L⁻ᵀ` (N×R), zero outside the active block.
    zt: SMatrix<f64, N, R>,
    /// Active block of the last factorization: rows `0..rows`, columns `col0..N`.
    rows: usize,
    col0: usize,
    /// Per row `j`: `Zᵀ`'s column `j` is zero at and beyond `zend[j]` (N = dense).
    zend: [usize; R],
    /// `1 / L_jj` of the active block (0 after a failure).
    inv_diag: [f64; R],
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
            lt: SMatrix::zeros(),
            zt: SMatrix::zeros(),
            rows: R,
            col0: 0,
            zend: [N; R],
            inv_diag: [0.0; R],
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
        self.factor_loaded_block(lambda, R, 0)
    }

    /// [`Self::factor_loaded`] of the block `A[0..rows, col0..N]` only: the pseudo-inverse of
    /// that block, embedded (entries `< col0` of a solution are 0, of a projection unchanged;
    /// right-hand-side entries `≥ rows` are not read).
    pub fn factor_loaded_block(
        &mut self,
        lambda: f64,
        rows: usize,
        col0: usize,
    ) -> Result<(), PinvError> {
        self.factor_loaded_sparse(lambda, rows, col0, &[])
    }

    /// [`Self::factor_loaded_block`] for an `A` whose leading rows `i < ends.len()` are zero at
    /// and beyond column `ends[i]` (the caller guarantees it; checked in debug builds); the
    /// other rows are dense. Errors with [`PinvError::BadBlock`] for an end outside
    /// `col0 + 1..=N` or more ends than rows.
    pub fn factor_loaded_sparse(
        &mut self,
        lambda: f64,
        rows: usize,
        col0: usize,
        ends: &[usize],
    ) -> Result<(), PinvError> {
        if !(lambda.is_finite() && lambda >= 0.0) {
            self.clear();
            return Err(PinvError::BadDamping);
        }
        if rows == 0
            || rows > R
            || col0 >= N
            || ends.len() > rows
            || ends.iter().any(|&e| e <= col0 || e > N)
        {
            self.clear();
            return Err(PinvError::BadBlock);
        }
        self.rows = rows;
        self.col0 = col0;
        let at = self.at.as_slice();
        let end = |j: usize| ends.get(j).copied().unwrap_or(N);
        debug_assert!(
            (0..rows).all(|j| at[j * N + end(j)..(j + 1) * N].iter().all(|x| *x == 0.0)),
            "a row of A is nonzero beyond its declared end"
        );
        // Zᵀ's column j is zero beyond the largest end of rows 0..=j.
        let mut zmax = col0;
        for j in 0..R {
            zmax = zmax.max(if j < rows { end(j) } else { N });
            self.zend[j] = zmax;
        }
        let col = |j: usize, hi: usize| &at[j * N + col0..j * N + hi];
        // Gram matrix (lower triangle: dots of the active parts of columns of Aᵀ over their
        // common nonzeros) and its Cholesky factor, left-looking, row by row of L (= column of
        // Lᵀ), fused (a separate Gram pass measured slower), multiplying by the reciprocal
        // pivots.
        let lt = &mut self.lt;
        lt.as_mut_slice().fill(0.0);
        let inv = &mut self.inv_diag;
        let mut pmin = f64::INFINITY;
        let mut pmax = 0.0_f64;
        for j in 0..rows {
            for i in 0..=j {
                // L_ji = (G_ji − Σ_{k<i} L_jk L_ik) / L_ii, G_jj with λ².
                let hi = end(i).min(end(j));
                let (li, lj) = (lt.column(i), lt.column(j));
                let g = dot(col(i, hi), col(j, hi)) - dot(&li.as_slice()[..i], &lj.as_slice()[..i]);
                if i < j {
                    lt[(i, j)] = g * inv[i];
                } else {
                    let d = g + lambda * lambda;
                    if !(d.is_finite() && d > 0.0) {
                        self.clear();
                        return Err(PinvError::NotPositiveDefinite);
                    }
                    let ljj = d.sqrt();
                    lt[(j, j)] = ljj;
                    inv[j] = 1.0 / ljj;
                    pmin = pmin.min(ljj);
                    pmax = pmax.max(ljj);
                }
            }
        }
        // Zᵀ Lᵀ = Aᵀ, column by column: zt_j = (at_j − Σ_{k<j} L_jk zt_k) / L_jj (axpy form,
        // each zt_k over its nonzeros).
        let lt = &self.lt;
        let zend = self.zend;
        let zs = self.zt.as_mut_slice();
        zs.fill(0.0);
        for j in 0..rows {
            let (done, rest) = zs.split_at_mut(j * N);
            let col_j = &mut rest[col0..zend[j]];
            // += onto the zeros (a copy loop would become a memcpy call).
            for (x, a) in col_j.iter_mut().zip(col(j, end(j))) {
                *x += *a;
            }
            for (k, col_k) in done.chunks_exact(N).enumerate() {
                let hi = zend[k] - col0;
                axpy_neg(&mut col_j[..hi], lt[(k, j)], &col_k[col0..zend[k]]);
            }
            let inv = self.inv_diag[j];
            for x in col_j.iter_mut() {
                *x *= inv;
            }
        }
        self.pivot_min = pmin;
        self.pivot_max = pmax;
        Ok(())
    }

    fn clear(&mut self) {
        self.zend = [N; R];
        self.inv_diag = [0.0; R];
        self.lt.fill(0.0);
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

    /// `Zᵀ = Aᵀ L⁻ᵀ` (N×R) of the last factorization (zero outside the active block);
    /// `A⁺ A = Zᵀ Z`.
    pub fn zt(&self) -> &SMatrix<f64, N, R> {
        &self.zt
    }

    /// `x = A⁺ b = Zᵀ (L⁻¹ b)`.
    pub fn solve(&self, b: &SVector<f64, R>) -> SVector<f64, N> {
        let mut x = SVector::<f64, N>::zeros();
        self.solve_into(b, &mut x);
        x
    }

    /// [`Self::solve`] into `x` (overwritten; no copy of the result).
    pub fn solve_into(&self, b: &SVector<f64, R>, x: &mut SVector<f64, N>) {
        let rows = self.rows.min(R);
        // Forward substitution y = L⁻¹ b, y_j = (b_j − L[j, ..j] · y[..j]) / L_jj.
        let mut y = *b;
        for j in 0..rows {
            let r = dot(&self.lt.column(j).as_slice()[..j], &y.as_slice()[..j]);
            let inv = self.inv_diag[j];
            y[j] = if inv > 0.0 { (y[j] - r) * inv } else { 0.0 };
        }
        x.as_mut_slice().fill(0.0);
        let (zs, c0) = (self.zt.as_slice(), self.col0);
        let xs = x.as_mut_slice();
        for (j, zj) in zs.chunks_exact(N).take(rows).enumerate() {
            let hi = self.zend[j];
            axpy_neg(&mut xs[c0..hi], -y[j], &zj[c0..hi]);
        }
    }

    /// `N(A) v = v − Zᵀ (Z v)` (the damped null-space projector applied to a vector).
    pub fn project(&self, v: &SVector<f64, N>) -> SVector<f64, N> {
        let mut out = *v;
        self.project_mut(&mut out);
        out
    }

    /// In-place `v ← N(A) v`.
    pub fn project_mut(&self, v: &mut SVector<f64, N>) {
        self.project_slice(v.as_mut_slice());
    }

    /// `v ← N(A) v` on a slice of length N.
    #[inline]
    fn project_slice(&self, v: &mut [f64]) {
        self.project_slice_sparse(v, 0, N);
    }

    /// `v ← N(A) v` for a `v` known to be zero outside `lo..hi` (its products with `Z` then
    /// skip those entries; the result is in general dense).
    #[inline]
    fn project_slice_sparse(&self, v: &mut [f64], lo: usize, hi: usize) {
        let (rows, c0) = (self.rows.min(R), self.col0);
        let lo = lo.max(c0);
        let zs = self.zt.as_slice();
        let mut c = [0.0f64; R];
        for (j, (cj, zj)) in c.iter_mut().zip(zs.chunks_exact(N)).take(rows).enumerate() {
            let h = hi.min(self.zend[j]);
            if lo < h {
                *cj = dot(&zj[lo..h], &v[lo..h]);
            }
        }
        for (j, (cj, zj)) in c.iter().zip(zs.chunks_exact(N)).take(rows).enumerate() {
            let h = self.zend[j];
            axpy_neg(&mut v[c0..h], *cj, &zj[c0..h]);
        }
    }

    /// In-place `v ← N(A) v` for a `v` that is zero outside `lo..hi` (not checked).
    pub fn project_sparse_mut(&self, v: &mut SVector<f64, N>, lo: usize, hi: usize) {
        self.project_slice_sparse(v.as_mut_slice(), lo, hi.min(N));
    }

    /// `W = Z M` for an `M` (N×C) whose column `c` is zero at and beyond `ends[c]` (not
    /// checked): `W[j, c] = Zᵀ_j · M_c` over their common nonzeros in the active block, rows
    /// `≥ rows` zero. With it `M ᵀ N(A) M = Mᵀ M − Wᵀ W` (for `M`'s rows in the block).
    pub fn z_mul_columns<const C: usize>(
        &self,
        m: &SMatrix<f64, N, C>,
        ends: &[usize; C],
        w: &mut SMatrix<f64, R, C>,
    ) {
        let (rows, c0) = (self.rows.min(R), self.col0);
        let zs = self.zt.as_slice();
        w.as_mut_slice().fill(0.0);
        for (c, mc) in m.as_slice().chunks_exact(N).enumerate() {
            for (j, zj) in zs.chunks_exact(N).take(rows).enumerate() {
                let h = ends[c].min(self.zend[j]);
                if c0 < h {
                    w[(j, c)] = dot(&zj[c0..h], &mc[c0..h]);
                }
            }
        }
    }

    /// In-place `M ← N(A) M` column by column (e.g. `J̄ᵀ = N(A) Jᵀ`).
    pub fn project_columns_mut<const C: usize>(&self, m: &mut SMatrix<f64, N, C>) {
        self.project_columns_sparse_mut(m, &[N; C]);
    }

    /// [`Self::project_columns_mut`] for an `M` whose column `c` is zero at and beyond
    /// `ends[c]` (not checked).
    pub fn project_columns_sparse_mut<const C: usize>(
        &self,
        m: &mut SMatrix<f64, N, C>,
        ends: &[usize; C],
    ) {
        for (col, &e) in m.as_mut_slice().chunks_exact_mut(N).zip(ends) {
            self.project_slice_sparse(col, 0, e.min(N));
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
    fn block_factor_is_the_pinv_of_the_block_embedded() {
        // A 3×5 with its last row and first two columns outside the block [0..2, 2..5].
        let a = SMatrix::<f64, 3, 5>::from_row_slice(&[
            9.0, -4.0, 1.0, 2.0, 0.5, //
            7.0, 3.0, -1.0, 0.25, 3.0, //
            5.0, 5.0, 5.0, 5.0, 5.0,
        ]);
        let sub = SMatrix::<f64, 2, 3>::from_row_slice(&[1.0, 2.0, 0.5, -1.0, 0.25, 3.0]);
        let (mut p, mut q) = (DampedPinv::<3, 5>::new(), DampedPinv::<2, 3>::new());
        a.transpose_to(p.a_transpose_mut());
        p.factor_loaded_block(DEFAULT_DAMPING, 2, 2).unwrap();
        q.factor(&sub, DEFAULT_DAMPING).unwrap();
        let x = p.solve(&SVector::<f64, 3>::new(1.0, -2.0, 100.0));
        let y = q.solve(&SVector::<f64, 2>::new(1.0, -2.0));
        assert_eq!((x[0], x[1]), (0.0, 0.0));
        assert!((x.fixed_rows::<3>(2) - y).norm() < 1e-14);
        // The block's rows are met; the projector leaves the entries before col0 alone.
        assert!((sub * x.fixed_rows::<3>(2) - SVector::<f64, 2>::new(1.0, -2.0)).norm() < 1e-12);
        let v = SVector::<f64, 5>::new(3.0, 4.0, 1.0, 1.0, 1.0);
        let n = p.project(&v);
        assert_eq!((n[0], n[1]), (3.0, 4.0));
        assert!((n.fixed_rows::<3>(2) - q.project(&SVector::<f64, 3>::repeat(1.0))).norm() < 1e-14);
        assert_eq!(p.factor_loaded_block(1e-8, 0, 0), Err(PinvError::BadBlock));
        assert_eq!(p.factor_loaded_block(1e-8, 4, 0), Err(PinvError::BadBlock));
        assert_eq!(p.factor_loaded_block(1e-8, 2, 5), Err(PinvError::BadBlock));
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
