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
    /// Per row `j` of `A`: zero at and beyond column `aend[j]` (the declared ends; N = dense).
    aend: [usize; R],
    /// Whether `Zᵀ` belongs to the last factorization ([`Self::factor_gram_sparse`] does not
    /// form it: solves and projections then go through `Aᵀ` and the factor).
    zt_valid: bool,
    /// The row whose pivot failed in the last factorization (R after a success).
    failed_row: usize,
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
            aend: [N; R],
            zt_valid: true,
            failed_row: R,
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
        self.cholesky(lambda, rows, col0, ends)?;
        self.form_zt();
        Ok(())
    }

    /// [`Self::factor_loaded_sparse`] without forming `Zᵀ` (for a caller that solves once:
    /// [`Self::solve_into`] and the projections then take `Aᵀ (A Aᵀ + λ² E)⁻¹` through the
    /// factor, the same result up to round-off). On failure [`Self::failed_row`] names the row.
    pub fn factor_gram_sparse(
        &mut self,
        lambda: f64,
        rows: usize,
        col0: usize,
        ends: &[usize],
    ) -> Result<(), PinvError> {
        self.cholesky(lambda, rows, col0, ends)?;
        self.zt_valid = false;
        Ok(())
    }

    /// The row of `A` whose Cholesky pivot failed in the last factorization (`None` after a
    /// success or a refused block): with rows stacked by priority, the task that failed.
    pub fn failed_row(&self) -> Option<usize> {
        (self.failed_row < R).then_some(self.failed_row)
    }

    /// Checks the block, records the row ends and factors `A Aᵀ + λ² E` into `Lᵀ`.
    fn cholesky(
        &mut self,
        lambda: f64,
        rows: usize,
        col0: usize,
        ends: &[usize],
    ) -> Result<(), PinvError> {
        self.failed_row = R;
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
        for (j, e) in self.aend.iter_mut().enumerate() {
            *e = ends.get(j).copied().unwrap_or(N);
        }
        let at = self.at.as_slice();
        let end = self.aend;
        debug_assert!(
            (0..rows).all(|j| at[j * N + end[j]..(j + 1) * N].iter().all(|x| *x == 0.0)),
            "a row of A is nonzero beyond its declared end"
        );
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
                let hi = end[i].min(end[j]);
                let (li, lj) = (lt.column(i), lt.column(j));
                let g = dot(col(i, hi), col(j, hi)) - dot(&li.as_slice()[..i], &lj.as_slice()[..i]);
                if i < j {
                    lt[(i, j)] = g * inv[i];
                } else {
                    let d = g + lambda * lambda;
                    if !(d.is_finite() && d > 0.0) {
                        self.clear();
                        self.failed_row = j;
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
        self.pivot_min = pmin;
        self.pivot_max = pmax;
        Ok(())
    }

    /// `Zᵀ Lᵀ = Aᵀ` after [`Self::cholesky`], column by column: `zt_j = (at_j − Σ_{k<j} L_jk
    /// zt_k) / L_jj` (axpy form, each `zt_k` over its nonzeros; `Zᵀ`'s column `j` is zero
    /// beyond the largest end of rows `0..=j`).
    fn form_zt(&mut self) {
        let (rows, col0) = (self.rows, self.col0);
        let mut zmax = col0;
        for j in 0..R {
            zmax = zmax.max(if j < rows { self.aend[j] } else { N });
            self.zend[j] = zmax;
        }
        let at = self.at.as_slice();
        let lt = &self.lt;
        let (zend, aend) = (self.zend, self.aend);
        let zs = self.zt.as_mut_slice();
        zs.fill(0.0);
        for j in 0..rows {
            let (done, rest) = zs.split_at_mut(j * N);
            let col_j = &mut rest[col0..zend[j]];
            // += onto the zeros (a copy loop would become a memcpy call).
            for (x, a) in col_j.iter_mut().zip(&at[j * N + col0..j * N + aend[j]]) {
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
        self.zt_valid = true;
    }

    /// Forward substitution `y ← L⁻¹ y` on the active rows, `y_j = (y_j − L[j, ..j] · y[..j]) /
    /// L_jj` (0 after a failure).
    fn forward_solve(&self, y: &mut [f64]) {
        for j in 0..self.rows.min(R) {
            let r = dot(&self.lt.column(j).as_slice()[..j], &y[..j]);
            let inv = self.inv_diag[j];
            y[j] = if inv > 0.0 { (y[j] - r) * inv } else { 0.0 };
        }
    }

    /// `u ← (L Lᵀ)⁻¹ u` on the active rows (forward then backward substitution; 0 after a
    /// failure).
    fn gram_solve(&self, u: &mut [f64]) {
        self.forward_solve(u);
        for i in (0..self.rows.min(R)).rev() {
            // Lᵀ u = y by columns of L's rows: u_i, then y_k −= L_ik u_i for k < i.
            u[i] *= self.inv_diag[i];
            let ui = u[i];
            axpy_neg(&mut u[..i], ui, &self.lt.column(i).as_slice()[..i]);
        }
    }

    /// `x −= Aᵀ u` on the active block (each row over its nonzeros).
    fn sub_at_mul(&self, u: &[f64], x: &mut [f64]) {
        let (at, c0) = (self.at.as_slice(), self.col0);
        for (j, aj) in at.chunks_exact(N).take(self.rows.min(R)).enumerate() {
            let hi = self.aend[j];
            axpy_neg(&mut x[c0..hi], u[j], &aj[c0..hi]);
        }
    }

    fn clear(&mut self) {
        self.zend = [N; R];
        self.aend = [N; R];
        self.zt_valid = true;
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

    /// `x = A⁺ b = Zᵀ (L⁻¹ b)` (or `Aᵀ (L Lᵀ)⁻¹ b` after [`Self::factor_gram_sparse`]).
    pub fn solve(&self, b: &SVector<f64, R>) -> SVector<f64, N> {
        let mut x = SVector::<f64, N>::zeros();
        self.solve_into(b, &mut x);
        x
    }

    /// [`Self::solve`] into `x` (overwritten; no copy of the result).
    pub fn solve_into(&self, b: &SVector<f64, R>, x: &mut SVector<f64, N>) {
        x.as_mut_slice().fill(0.0);
        self.solve_add_into(b, x);
    }

    /// `x += A⁺ b` (e.g. a minimum-norm correction of a particular solution `x`).
    pub fn solve_add_into(&self, b: &SVector<f64, R>, x: &mut SVector<f64, N>) {
        let rows = self.rows.min(R);
        let mut y = [0.0; R];
        y.copy_from_slice(b.as_slice());
        let xs = x.as_mut_slice();
        if self.zt_valid {
            self.forward_solve(&mut y);
            let (zs, c0) = (self.zt.as_slice(), self.col0);
            for (j, zj) in zs.chunks_exact(N).take(rows).enumerate() {
                let hi = self.zend[j];
                axpy_neg(&mut xs[c0..hi], -y[j], &zj[c0..hi]);
            }
        } else {
            self.gram_solve(&mut y);
            for u in &mut y {
                *u = -*u;
            }
            self.sub_at_mul(&y, xs);
        }
    }

    /// `A v` for a `v` known to be zero outside `lo..hi` (rows `≥ rows` and the columns
    /// before `col0` are not read: 0).
    pub fn a_mul_sparse(&self, v: &SVector<f64, N>, lo: usize, hi: usize) -> SVector<f64, R> {
        let mut c = SVector::<f64, R>::zeros();
        self.a_mul_slice(v.as_slice(), lo, hi.min(N), c.as_mut_slice());
        c
    }

    fn a_mul_slice(&self, v: &[f64], lo: usize, hi: usize, c: &mut [f64]) {
        let lo = lo.max(self.col0);
        let at = self.at.as_slice();
        for (j, (cj, aj)) in c
            .iter_mut()
            .zip(at.chunks_exact(N))
            .take(self.rows.min(R))
            .enumerate()
        {
            let h = hi.min(self.aend[j]);
            if lo < h {
                *cj = dot(&aj[lo..h], &v[lo..h]);
            }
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
        if !self.zt_valid {
            // v − Aᵀ (L Lᵀ)⁻¹ A v.
            let mut c = [0.0f64; R];
            self.a_mul_slice(v, lo, hi, &mut c);
            self.gram_solve(&mut c);
            self.sub_at_mul(&c, v);
            return;
        }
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
    fn gram_only_factor_solves_and_projects_as_the_z_form() {
        // Row 0 zero beyond column 3 (declared), rows 1–2 dense; block col0 = 1.
        let a = SMatrix::<f64, 3, 6>::from_row_slice(&[
            0.5, 2.0, -1.0, 0.0, 0.0, 0.0, //
            1.0, 0.3, 4.0, -2.0, 1.5, 0.7, //
            -3.0, 1.0, 0.2, 0.9, -0.4, 2.5,
        ]);
        let (mut z, mut g) = (DampedPinv::<3, 6>::new(), DampedPinv::<3, 6>::new());
        for p in [&mut z, &mut g] {
            a.transpose_to(p.a_transpose_mut());
        }
        z.factor_loaded_sparse(1e-3, 3, 1, &[3]).unwrap();
        g.factor_gram_sparse(1e-3, 3, 1, &[3]).unwrap();
        let b = SVector::<f64, 3>::new(1.0, -2.0, 0.5);
        assert!((z.solve(&b) - g.solve(&b)).norm() < 1e-14);
        let v = SVector::<f64, 6>::new(3.0, 1.0, -1.0, 2.0, 0.5, 4.0);
        assert!((z.project(&v) - g.project(&v)).norm() < 1e-14);
        // A v restricted to v's support, and x += A⁺ b.
        let w = SVector::<f64, 6>::new(0.0, 0.0, 0.0, 2.0, 0.5, 0.0);
        let aw = g.a_mul_sparse(&w, 3, 5);
        assert!((aw - a * w).norm() < 1e-14);
        let mut x = v;
        g.solve_add_into(&b, &mut x);
        assert!((x - v - z.solve(&b)).norm() < 1e-14);
        // A failing pivot names its row.
        let mut bad = a;
        bad[(2, 4)] = f64::NAN;
        bad.transpose_to(g.a_transpose_mut());
        assert_eq!(
            g.factor_gram_sparse(1e-3, 3, 1, &[3]),
            Err(PinvError::NotPositiveDefinite)
        );
        assert_eq!(g.failed_row(), Some(2));
        assert_eq!(g.solve(&b), SVector::<f64, 6>::zeros());
        a.transpose_to(g.a_transpose_mut());
        g.factor_gram_sparse(1e-3, 3, 1, &[3]).unwrap();
        assert_eq!(g.failed_row(), None);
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
