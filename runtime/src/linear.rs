//! The linear solver behind the Newton iteration: a dense LU with partial pivoting on faer,
//! factorised in place into storage allocated once, and solved in straight loops for the small
//! systems the runtime mostly sees (faer's blocked solve above [`SMALL_N`]).
//!
//! [`LinearSolver`] has three variants: the dense LU (the default), a sparse LU on faer's
//! sparse module for models that expose a [`crate::Sparsity`] pattern, and the Woodbury solve
//! of a split G = S + U Wᵀ over the sparse LU of S (`woodbury`, for models that expose a
//! [`crate::LowRank`] structure). Because the model trait
//! writes the iteration matrix densely, the sparse variant keeps a dense n × n buffer and
//! gathers the pattern's entries from it before each numeric factorisation; the symbolic
//! analysis (fill-reducing column ordering) is done once. Neither variant allocates after
//! construction: the dense one works in the matrix it was given, the sparse one sizes faer's
//! factor storage for the worst possible fill when it is built (see [`SparseLu`]). This module
//! knows matrices and right-hand sides, never models or time.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::perm::PermRef;
use faer::sparse::linalg::lu::{
    LuRef, LuSymbolicParams, NumericLu, SymbolicLu, factorize_symbolic_lu,
};
use faer::sparse::linalg::{LuError, SupernodalThreshold};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, Mat, MatMut, Par};

use crate::model::{LowRank, LowRankParts, Sparsity};

mod woodbury;

use woodbury::LowRankLu;

/// A factorisation failed: the pivot of column `column` is zero (or not finite), and
/// `pivot_row` is the original row that ended at that position.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ZeroPivot {
    /// The column (and position) of the zero pivot.
    pub column: usize,
    /// The original row that ended at that position.
    pub pivot_row: usize,
}

/// The linear solver of the iteration matrix.
pub(crate) enum LinearSolver {
    /// Dense LU with partial pivoting.
    Dense(DenseLu),
    /// Sparse LU (faer's simplicial or supernodal LU with partial pivoting) on a fixed pattern.
    Sparse(Box<SparseLu>),
    /// Sherman–Morrison–Woodbury on a split G = S + U Wᵀ, S factorised by the sparse LU.
    LowRank(Box<LowRankLu>),
}

impl LinearSolver {
    /// A dense solver for n × n systems.
    pub(crate) fn dense(n: usize) -> Self {
        Self::Dense(DenseLu::new(n))
    }

    /// A sparse solver for the given pattern (the diagonal is added), or `None` when the
    /// pattern is unusable (wrong size, out-of-range entries) or faer's analysis fails.
    pub(crate) fn sparse(n: usize, sparsity: &Sparsity) -> Option<Self> {
        SparseLu::new(n, sparsity, None).map(|lu| Self::Sparse(Box::new(lu)))
    }

    /// A sparse solver as [`LinearSolver::sparse`], but only when the factors are bound to
    /// stay sparse: `None` also when [`SparseLu::fill_bound`] exceeds [`SPARSE_MAX_FILL`].
    pub(crate) fn sparse_if_it_pays(n: usize, sparsity: &Sparsity) -> Option<Self> {
        SparseLu::new(n, sparsity, Some(SPARSE_MAX_FILL)).map(|lu| Self::Sparse(Box::new(lu)))
    }

    /// A low-rank solver for `structure`'s split of n × n matrices, or `None` when its pattern
    /// is unusable or faer's analysis fails.
    pub(crate) fn low_rank(n: usize, structure: &LowRank) -> Option<Self> {
        LowRankLu::new(n, structure).map(|lu| Self::LowRank(Box::new(lu)))
    }

    /// Whether this is the sparse variant.
    pub(crate) fn is_sparse(&self) -> bool {
        matches!(self, Self::Sparse(_))
    }

    /// Whether this is the low-rank variant.
    pub(crate) fn is_low_rank(&self) -> bool {
        matches!(self, Self::LowRank(_))
    }

    /// How many factorisations of the low-rank variant fell back to the dense LU because S
    /// or the capacitance matrix was singular (0 for the other variants).
    pub(crate) fn dense_fallbacks(&self) -> usize {
        match self {
            Self::LowRank(lu) => lu.dense_fallbacks(),
            Self::Dense(_) | Self::Sparse(_) => 0,
        }
    }

    /// The matrix to be filled before [`LinearSolver::factor`] (for the low-rank variant, G
    /// whole, which is then factorised densely).
    pub(crate) fn matrix_mut(&mut self) -> MatMut<'_, f64> {
        match self {
            Self::Dense(lu) => lu.matrix.as_mut(),
            Self::Sparse(lu) => lu.dense.as_mut(),
            Self::LowRank(lu) => lu.matrix_mut(),
        }
    }

    /// The storage of the split G = S + U Wᵀ, to be filled before [`LinearSolver::factor`]
    /// instead of [`LinearSolver::matrix_mut`]; `None` unless this is the low-rank variant.
    pub(crate) fn split_mut(&mut self) -> Option<LowRankParts<'_>> {
        match self {
            Self::LowRank(lu) => {
                let (s, u, w) = lu.split_mut();
                Some(LowRankParts { s, u, w })
            }
            Self::Dense(_) | Self::Sparse(_) => None,
        }
    }

    /// Column `col` of the matrix, as a slice (the dense matrix is column major).
    pub(crate) fn column_mut(&mut self, col: usize) -> &mut [f64] {
        match self {
            Self::Dense(lu) => lu.matrix.col_as_slice_mut(col),
            Self::Sparse(lu) => lu.dense.col_as_slice_mut(col),
            Self::LowRank(lu) => lu.column_mut(col),
        }
    }

    /// Factorises the matrix (in place for the dense variant).
    pub(crate) fn factor(&mut self) -> Result<(), ZeroPivot> {
        match self {
            Self::Dense(lu) => lu.factor(),
            Self::Sparse(lu) => lu.factor(),
            Self::LowRank(lu) => lu.factor(),
        }
    }

    /// Overwrites `rhs` with the solution x of A x = rhs, for the last factorisation.
    pub(crate) fn solve_in_place(&mut self, rhs: &mut [f64]) {
        match self {
            Self::Dense(lu) => lu.solve_in_place(rhs),
            Self::Sparse(lu) => lu.solve_in_place(rhs),
            Self::LowRank(lu) => lu.solve_in_place(rhs),
        }
    }
}

/// Sparse LU on a fixed pattern, fed from a dense buffer.
///
/// faer's simplicial LU (a left-looking Gilbert–Peierls LU with partial pivoting, Gilbert &
/// Peierls, "Sparse partial pivoting in time proportional to arithmetic operations", SIAM J.
/// Sci. Stat. Comput. 9(5), 1988) is always chosen, never the supernodal one, because only the
/// simplicial factor storage can be sized in advance through faer's interface: its L and U
/// arrays only ever grow, so factorising one *dense* n × n matrix over the same symbolic
/// analysis while setting up leaves them with room for the worst fill any matrix can produce
/// (column j of L holds at most n − j entries and column j of U at most j + 1, which the dense
/// matrix reaches in every column). The supernodal storage depends on the pattern's supernodes
/// and is grown by pivoting in ways that no single warm-up covers. The price is memory: about
/// n² values and n² row indices (16 n² bytes, up to twice that with `Vec`'s growth), the same
/// order as the dense n × n buffer this variant keeps anyway. faer's automatic choice picked
/// the simplicial variant for every frms pattern (n = 10 … 134) in any case. Before this,
/// the factor storage grew twice between steps 20 and 46 of the frms runs with N = 8 … 32,
/// when a later factorisation pivoted into more fill than the first.
pub(crate) struct SparseLu {
    n: usize,
    dense: Mat<f64>,
    pattern: SymbolicSparseColMat<usize>,
    values: Vec<f64>,
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, f64>,
    scratch: MemBuffer,
}

/// The largest [`SparseLu::fill_bound`] at which the automatic choice takes the sparse LU.
///
/// The ignored test `tests::measure_dense_against_sparse` times both LUs on banded and random
/// patterns for n = 64 … 512 and compares the cost of a step (one factorisation per 20 steps,
/// 1.2 solves per step; `cargo test --release -p runtime --lib measure_dense_against_sparse --
/// --ignored --nocapture`, 2026-12-15). The bound orders the cases: up to 0.33 the sparse LU
/// costs 0.07–0.70× the dense one per step, from 0.55 on 1.14–19×; random patterns of 2–5 %
/// density fill to 0.5–0.99 and lose, bands of any width keep their bound near their density
/// and win. The threshold sits between the two groups.
pub(crate) const SPARSE_MAX_FILL: f64 = 0.4;

/// Above this n the fill bound (O(n³/64) at worst) is not computed and the sparse LU is taken:
/// a dense LU of that size costs seconds per factorisation.
const FILL_BOUND_MAX_N: usize = 3000;

impl SparseLu {
    /// The sparse LU of `sparsity`'s pattern; with `max_fill`, `None` when the factors may
    /// fill more than that fraction of the triangle ([`SparseLu::fill_bound`]).
    fn new(n: usize, sparsity: &Sparsity, max_fill: Option<f64>) -> Option<Self> {
        if sparsity.n != n || sparsity.entries.iter().any(|&(r, c)| r >= n || c >= n) {
            return None;
        }
        // Column-major order without duplicates; the diagonal is always present so that the
        // c_j ∂F/∂y′ term has room even if a pattern forgot it.
        let mut entries: Vec<(usize, usize)> = sparsity
            .entries
            .iter()
            .map(|&(r, c)| (c, r))
            .chain((0..n).map(|i| (i, i)))
            .collect();
        entries.sort_unstable();
        entries.dedup();
        let mut col_ptr = vec![0_usize; n + 1];
        for &(c, _) in &entries {
            col_ptr[c + 1] += 1;
        }
        for c in 0..n {
            col_ptr[c + 1] += col_ptr[c];
        }
        let row_idx: Vec<usize> = entries.iter().map(|&(_, r)| r).collect();
        let nnz = row_idx.len();
        let pattern = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        let params = LuSymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
            ..Default::default()
        };
        let symbolic = factorize_symbolic_lu(pattern.as_ref(), params).ok()?;
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        let mut lu = Self {
            n,
            dense: Mat::zeros(n, n),
            pattern,
            values: vec![0.0; nnz],
            symbolic,
            numeric: NumericLu::new(),
            scratch: MemBuffer::new(req),
        };
        if let Some(max_fill) = max_fill
            && n <= FILL_BOUND_MAX_N
            && lu.fill_bound() > max_fill
        {
            return None;
        }
        lu.reserve_worst_fill().ok()?;
        Some(lu)
    }

    /// Factorises a dense, strictly column diagonally dominant n × n matrix (n on the diagonal,
    /// 1 elsewhere: nonsingular, and partial pivoting keeps its rows in place) so that faer's
    /// simplicial factor storage reaches its largest possible size; see [`SparseLu`]. The
    /// factors it leaves behind are overwritten by the first real factorisation.
    fn reserve_worst_fill(&mut self) -> Result<(), LuError> {
        let n = self.n;
        let col_ptr: Vec<usize> = (0..=n).map(|col| col * n).collect();
        let row_idx: Vec<usize> = (0..n * n).map(|k| k % n).collect();
        let values: Vec<f64> = (0..n * n)
            .map(|k| if k % n == k / n { n as f64 } else { 1.0 })
            .collect();
        let full = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        let stack = MemStack::new(&mut self.scratch);
        self.symbolic
            .factorize_numeric_lu(
                &mut self.numeric,
                SparseColMatRef::new(full.as_ref(), &values),
                Par::Seq,
                stack,
                Default::default(),
            )
            .map(|_| ())
    }

    /// An upper bound on the fraction of the triangle that the LU factors fill: nnz(R) /
    /// (n(n + 1)/2) for R the symbolic Cholesky factor of (AQ)ᵀ(AQ), Q faer's column
    /// ordering. Whatever rows partial pivoting picks, the structures of L and U lie within
    /// those of Rᵀ and R (George & Ng, "Symbolic factorization for sparse Gaussian elimination
    /// with partial pivoting", SIAM J. Sci. Stat. Comput. 8(6), 1987), so a bound near 1 means
    /// the sparse LU does dense work through sparse data structures. Computed on bit sets,
    /// O(n³/64) word operations at worst.
    fn fill_bound(&self) -> f64 {
        let n = self.n;
        let words = n.div_ceil(64);
        let position = self.symbolic.col_perm().arrays().1;
        let pattern = self.pattern.as_ref();
        // The columns (as elimination positions) of every row of A.
        let mut row_cols: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (col, &pos) in position.iter().enumerate() {
            for &row in pattern.row_idx_of_col_raw(col) {
                row_cols[row].push(pos);
            }
        }
        // B = pattern of (AQ)ᵀ(AQ): positions a and b are linked when a row holds both.
        let mut b = vec![0_u64; n * words];
        let mut row_bits = vec![0_u64; words];
        for cols in &row_cols {
            row_bits.fill(0);
            for &c in cols {
                row_bits[c / 64] |= 1 << (c % 64);
            }
            for &c in cols {
                for (dst, src) in b[c * words..(c + 1) * words].iter_mut().zip(&row_bits) {
                    *dst |= src;
                }
            }
        }
        // Symbolic Cholesky: eliminating k links all of its later neighbours.
        let mut nnz = 0_usize;
        let mut below = vec![0_u64; words];
        for k in 0..n {
            below.copy_from_slice(&b[k * words..(k + 1) * words]);
            // Keep only positions after k.
            for (w, word) in below.iter_mut().enumerate() {
                let first = w * 64;
                if first + 64 <= k + 1 {
                    *word = 0;
                } else if first <= k {
                    *word &= !0_u64 << (k + 1 - first);
                }
            }
            nnz += 1;
            for w in 0..words {
                let mut word = below[w];
                while word != 0 {
                    let i = w * 64 + word.trailing_zeros() as usize;
                    word &= word - 1;
                    nnz += 1;
                    for (dst, src) in b[i * words..(i + 1) * words].iter_mut().zip(&below) {
                        *dst |= src;
                    }
                }
            }
        }
        nnz as f64 / (n * (n + 1) / 2) as f64
    }

    fn factor(&mut self) -> Result<(), ZeroPivot> {
        let pattern = self.pattern.as_ref();
        let (col_ptr, row_idx) = (pattern.col_ptr(), pattern.row_idx());
        for col in 0..self.n {
            let dense_col = self.dense.col_as_slice(col);
            for k in col_ptr[col]..col_ptr[col + 1] {
                self.values[k] = dense_col[row_idx[k]];
            }
        }
        if let Some(k) = self.values.iter().position(|v| !v.is_finite()) {
            let col = col_ptr.partition_point(|&p| p <= k) - 1;
            return Err(ZeroPivot {
                column: col,
                pivot_row: row_idx[k],
            });
        }
        let a = SparseColMatRef::new(pattern, &self.values);
        let stack = MemStack::new(&mut self.scratch);
        match self.symbolic.factorize_numeric_lu(
            &mut self.numeric,
            a,
            Par::Seq,
            stack,
            Default::default(),
        ) {
            Ok(_) => Ok(()),
            Err(error) => {
                // faer reports the elimination step; map it back through the column ordering.
                let step = match error {
                    LuError::SymbolicSingular { index } => index,
                    LuError::Generic(_) => 0,
                };
                let column = self.symbolic.col_perm().arrays().0[step.min(self.n - 1)];
                Err(ZeroPivot {
                    column,
                    pivot_row: column,
                })
            }
        }
    }

    fn solve_in_place(&mut self, rhs: &mut [f64]) {
        let stack = MemStack::new(&mut self.scratch);
        LuRef::new_unchecked(&self.symbolic, &self.numeric).solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(rhs, self.n, 1),
            Par::Seq,
            stack,
        );
    }
}

/// The largest n for which [`DenseLu::solve_in_place`] substitutes in straight loops instead of
/// calling faer's solve.
///
/// faer's `partial_pivoting::solve::solve_in_place` is written for large systems: it permutes
/// through a scratch matrix, splits the triangles into blocks and dispatches every block to a
/// SIMD kernel chosen at run time. For the 10-state frms system that machinery was about 40 % of
/// a whole run (the workspace BENCHMARKS.md, "Reading" item 2). The ignored test
/// `tests::measure_small_solve` times one solve of a random, well-conditioned, pivoted system by
/// each path (`cargo test --release -p runtime --lib measure_small_solve -- --ignored
/// --nocapture`; median of 21 batches then, of 15 now; 2 shared cores, three runs on 2026-12-14):
///
/// | n | 2 | 10 | 22 | 38 | 70 | 134 | 200 | 300 | 500 |
/// |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|
/// | loops | 11 ns | 110–120 ns | 256–272 ns | 485–596 ns | 1.16–1.28 µs | 4.1–4.6 µs | 9.0–13 µs | 20 µs | 68 µs |
/// | faer / loops | 3.6 | 1.8–2.3 | 1.9–2.4 | 1.9–2.1 | 1.8 | 1.3–1.5 | 1.07–1.29 | 0.96 | 0.85 |
///
/// The loops win by about 2× up to n ≈ 70 and the two cross between n = 200 and 300, where the
/// factors (n² doubles, 0.3–0.7 MB) leave the cache and faer's blocking starts to pay. The
/// threshold sits below the crossing, where the loops were at least 1.1× faster in every run,
/// and covers every frms model up to 64 beam modes (n = 2N + 6 = 134).
pub(crate) const SMALL_N: usize = 160;

/// Dense LU with partial pivoting, P A = L U, stored over A.
///
/// faer factorises (`partial_pivoting::factor::lu_in_place`, blocked right-looking LU with
/// partial pivoting); the factors stay where faer wrote them, L unit lower triangular below the
/// diagonal and U on and above it, with `perm[i]` the original row at position i. Up to
/// n = 160 the solve reads those columns directly (no copy is needed: each column of the
/// faer matrix is a contiguous slice); above it faer solves.
///
/// Public so that the solver's own factorisation can be measured and reused outside it (the
/// benchmark report times it): storage allocated once by [`DenseLu::new`], filled through
/// [`DenseLu::matrix_mut`], factorised in place, solved without allocating.
pub struct DenseLu {
    n: usize,
    matrix: Mat<f64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    /// 1/u_kk for every k, formed once per factorisation: the back substitution is a chain of
    /// dependent operations, and a multiplication is several times shorter on it than a
    /// division.
    inv_diag: Vec<f64>,
    /// A copy of the right-hand side, for applying the row permutation.
    rhs_copy: Vec<f64>,
    scratch: MemBuffer,
}

impl DenseLu {
    /// Storage for n × n systems (the matrix starts at zero).
    pub fn new(n: usize) -> Self {
        let req = StackReq::any_of(&[
            factor::lu_in_place_scratch::<usize, f64>(n, n, Par::Seq, Default::default()),
            solve::solve_in_place_scratch::<usize, f64>(n, 1, Par::Seq),
        ]);
        Self {
            n,
            matrix: Mat::zeros(n, n),
            perm: (0..n).collect(),
            perm_inv: (0..n).collect(),
            inv_diag: vec![0.0; n],
            rhs_copy: vec![0.0; n],
            scratch: MemBuffer::new(req),
        }
    }

    /// The matrix to be filled before [`DenseLu::factor`] (after it, the factors).
    pub fn matrix_mut(&mut self) -> MatMut<'_, f64> {
        self.matrix.as_mut()
    }

    /// Factorises the matrix in place, P A = L U.
    ///
    /// # Errors
    /// A zero or non-finite pivot, with its column.
    pub fn factor(&mut self) -> Result<(), ZeroPivot> {
        let stack = MemStack::new(&mut self.scratch);
        // Sequential: the systems are small and faer's parallel paths would cost more than
        // they save (and would allocate thread-pool work).
        let _ = factor::lu_in_place(
            self.matrix.as_mut(),
            &mut self.perm,
            &mut self.perm_inv,
            Par::Seq,
            stack,
            Default::default(),
        );
        // As LAPACK's dgetrf (and IDA's dense solver), only an exactly zero pivot counts as
        // singular; a non-finite one is treated the same way because the solve would be NaN.
        for col in 0..self.n {
            let pivot = self.matrix.col_as_slice(col)[col];
            if pivot == 0.0 || !pivot.is_finite() {
                return Err(ZeroPivot {
                    column: col,
                    pivot_row: self.perm[col],
                });
            }
            self.inv_diag[col] = pivot.recip();
        }
        Ok(())
    }

    /// Overwrites `rhs` (of length n) with the solution x of A x = rhs for the last
    /// factorisation.
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        if self.n <= SMALL_N {
            self.solve_small(rhs);
        } else {
            self.solve_faer(rhs);
        }
    }

    /// x = U⁻¹ L⁻¹ P rhs by column-oriented forward and back substitution (Golub & Van Loan,
    /// *Matrix Computations*, 4th ed., §3.1.3, Alg. 3.1.3 and 3.1.4). The column-oriented
    /// ("saxpy") form is chosen over the row-oriented (dot product) form because the faer
    /// matrix is column major, so each update runs down one contiguous column, and because an
    /// axpy has no reduction for the compiler to keep in order, so it vectorises.
    fn solve_small(&mut self, rhs: &mut [f64]) {
        let n = self.n;
        debug_assert_eq!(rhs.len(), n, "right-hand side of the wrong length");
        // P: row i of P b is b[perm[i]].
        self.rhs_copy.copy_from_slice(rhs);
        for (x, &row) in rhs.iter_mut().zip(&self.perm) {
            *x = self.rhs_copy[row];
        }
        // L y = P b, L unit lower triangular: once y_k is final, remove it from the rows below.
        for k in 0..n {
            let col = self.matrix.col_as_slice(k);
            let (done, below) = rhs.split_at_mut(k + 1);
            let y_k = done[k];
            for (x, &l) in below.iter_mut().zip(&col[k + 1..]) {
                *x -= l * y_k;
            }
        }
        // U x = y: x_k = y_k / u_kk (as y_k · (1/u_kk)), then remove x_k from the rows above.
        for k in (0..n).rev() {
            let col = self.matrix.col_as_slice(k);
            let (above, rest) = rhs.split_at_mut(k);
            let x_k = rest[0] * self.inv_diag[k];
            rest[0] = x_k;
            for (x, &u) in above.iter_mut().zip(&col[..k]) {
                *x -= u * x_k;
            }
        }
    }

    /// faer's blocked triangular solves, for n above [`SMALL_N`].
    fn solve_faer(&mut self, rhs: &mut [f64]) {
        let stack = MemStack::new(&mut self.scratch);
        let perm = PermRef::new_checked(&self.perm, &self.perm_inv, self.n);
        let lu = self.matrix.as_ref();
        solve::solve_in_place(
            lu,
            lu,
            perm,
            MatMut::from_column_major_slice_mut(rhs, self.n, 1),
            Par::Seq,
            stack,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dense_lu_solves_a_pivoting_system() {
        // [[0, 2], [3, 1]] x = [4, 5] needs a row swap; x = (1, 2).
        let mut lin = LinearSolver::dense(2);
        {
            let mut a = lin.matrix_mut();
            a[(0, 0)] = 0.0;
            a[(0, 1)] = 2.0;
            a[(1, 0)] = 3.0;
            a[(1, 1)] = 1.0;
        }
        lin.factor().expect("nonsingular");
        let mut rhs = [4.0, 5.0];
        lin.solve_in_place(&mut rhs);
        assert!((rhs[0] - 1.0).abs() < 1e-15 && (rhs[1] - 2.0).abs() < 1e-15);
    }

    /// A deterministic generator of uniform numbers in [−1, 1) (SplitMix64, Steele, Lea & Flood,
    /// "Fast splittable pseudorandom number generators", OOPSLA 2014), so that the tests need
    /// no dependency and see the same matrices on every run.
    pub(super) struct Uniform(pub(super) u64);

    impl Uniform {
        pub(super) fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^= z >> 31;
            (z >> 11) as f64 / (1_u64 << 52) as f64 - 1.0
        }
    }

    /// A random n × n matrix plus n on the diagonal (`pivoting` false: diagonally dominant, so
    /// partial pivoting keeps the rows in place), or plus n on the cyclically shifted diagonal
    /// a(i, i + 1 mod n) with a zero diagonal (`pivoting` true: every column's largest entry is
    /// off the diagonal, so partial pivoting must move rows). Both are well conditioned: they
    /// are row permutations of diagonally dominant matrices.
    fn test_matrix(n: usize, pivoting: bool, rng: &mut Uniform) -> Mat<f64> {
        let mut a = Mat::from_fn(n, n, |_, _| rng.next());
        for i in 0..n {
            if pivoting {
                a[(i, i)] = 0.0;
                a[(i, (i + 1) % n)] += n as f64;
            } else {
                a[(i, i)] += n as f64;
            }
        }
        a
    }

    /// ‖A x − b‖∞ / (‖A‖∞ ‖x‖∞ + ‖b‖∞), the normwise backward error of x.
    fn backward_error(a: &Mat<f64>, x: &[f64], b: &[f64]) -> f64 {
        let n = b.len();
        let mut residual: f64 = 0.0;
        let mut a_norm: f64 = 0.0;
        for i in 0..n {
            let row: f64 = (0..n).map(|j| a[(i, j)] * x[j]).sum();
            residual = residual.max((row - b[i]).abs());
            a_norm = a_norm.max((0..n).map(|j| a[(i, j)].abs()).sum());
        }
        let norm = |v: &[f64]| v.iter().fold(0.0_f64, |m, e| m.max(e.abs()));
        residual / (a_norm * norm(x) + norm(b))
    }

    /// A dense LU of `a`, factorised.
    fn factored(a: &Mat<f64>) -> DenseLu {
        let mut lu = DenseLu::new(a.nrows());
        lu.matrix.copy_from(a);
        lu.factor().expect("nonsingular");
        lu
    }

    #[test]
    fn small_solve_matches_faer_and_has_a_small_residual() {
        let mut rng = Uniform(20_261_214);
        for n in [1, 2, 5, 10, 31, 33, SMALL_N, SMALL_N + 1] {
            for pivoting in [false, true] {
                let a = test_matrix(n, pivoting, &mut rng);
                let b: Vec<f64> = (0..n).map(|_| rng.next()).collect();
                let mut lu = factored(&a);
                let moved = lu.perm.iter().enumerate().any(|(i, &p)| p != i);
                assert_eq!(moved, pivoting && n > 1, "n = {n}: rows moved");
                let mut x_small = b.clone();
                lu.solve_small(&mut x_small);
                let mut x_faer = b.clone();
                lu.solve_faer(&mut x_faer);
                let mut x_dispatched = b.clone();
                lu.solve_in_place(&mut x_dispatched);
                let scale = x_faer.iter().fold(0.0_f64, |m, e| m.max(e.abs()));
                for i in 0..n {
                    assert!(
                        (x_small[i] - x_faer[i]).abs() <= 1e-14 * n as f64 * scale,
                        "n = {n}, pivoting {pivoting}: x[{i}] = {} against faer's {}",
                        x_small[i],
                        x_faer[i]
                    );
                }
                assert_eq!(&x_dispatched, if n <= SMALL_N { &x_small } else { &x_faer });
                let error = backward_error(&a, &x_small, &b);
                assert!(error < 1e-15, "n = {n}, pivoting {pivoting}: {error:e}");
            }
        }
    }

    #[test]
    fn sparse_lu_matches_the_dense_solve_after_pivoting_into_more_fill() {
        // A pattern of an arrow matrix plus a band (its fill depends on the pivot order): first
        // a diagonally dominant matrix (no row moves), then one whose diagonal is tiny so that
        // partial pivoting moves rows and fills more; both must solve as the dense LU does.
        let n: usize = 12;
        let mut entries = vec![];
        for i in 0..n {
            for j in 0..n {
                if i == 0 || j == 0 || i.abs_diff(j) <= 1 {
                    entries.push((i, j));
                }
            }
        }
        let sparsity = Sparsity { n, entries };
        let mut sparse = LinearSolver::sparse(n, &sparsity).expect("a valid pattern");
        let mut dense = LinearSolver::dense(n);
        let mut rng = Uniform(11);
        for diagonal in [4.0 * n as f64, 1e-3] {
            let mut a = Mat::<f64>::zeros(n, n);
            for &(i, j) in &sparsity.entries {
                a[(i, j)] = if i == j { diagonal } else { rng.next() };
            }
            let b: Vec<f64> = (0..n).map(|_| rng.next()).collect();
            let mut x = [b.clone(), b.clone()];
            for (lin, x) in [&mut sparse, &mut dense].into_iter().zip(&mut x) {
                lin.matrix_mut().copy_from(&a);
                lin.factor().expect("nonsingular");
                lin.solve_in_place(x);
            }
            let LinearSolver::Dense(lu) = &dense else {
                unreachable!("built dense")
            };
            let moved = lu.perm.iter().enumerate().any(|(i, &p)| p != i);
            assert_eq!(moved, diagonal < 1.0, "diagonal {diagonal}: rows moved");
            let [x_sparse, x_dense] = x;
            for i in 0..n {
                assert!(
                    (x_sparse[i] - x_dense[i]).abs() <= 1e-12 * (1.0 + x_dense[i].abs()),
                    "diagonal {diagonal}: x[{i}] = {} against {}",
                    x_sparse[i],
                    x_dense[i]
                );
            }
            assert!(backward_error(&a, &x_sparse, &b) < 1e-14);
        }
    }

    /// The median over 15 samples of the time of one call of `f`, each sample timing `batch`
    /// calls in a row (for the ignored measurements below).
    fn median_seconds(mut f: impl FnMut(), batch: usize) -> f64 {
        let mut samples: Vec<f64> = (0..15)
            .map(|_| {
                let start = std::time::Instant::now();
                for _ in 0..batch {
                    f();
                }
                start.elapsed().as_secs_f64() / batch as f64
            })
            .collect();
        samples.sort_by(f64::total_cmp);
        samples[samples.len() / 2]
    }

    /// A measurement, not a check of speed: prints the time of one solve by each path for a
    /// range of n (the numbers behind [`SMALL_N`]); it asserts only that the paths agree.
    #[test]
    #[ignore = "a timing measurement; run it in release with --ignored --nocapture"]
    fn measure_small_solve() {
        use std::hint::black_box;
        let mut rng = Uniform(7);
        println!("| n | straight loops | faer | faer / loops |");
        println!("|---:|---:|---:|---:|");
        for n in [
            2, 4, 6, 8, 10, 14, 16, 22, 24, 32, 38, 48, 64, 70, 96, 134, 200, 300, 500, 800,
        ] {
            let a = test_matrix(n, true, &mut rng);
            let b: Vec<f64> = (0..n).map(|_| rng.next()).collect();
            let mut lu = factored(&a);
            let mut time = |small: bool| {
                let batch = (200_000 / (n * n)).max(10);
                let mut x = b.clone();
                median_seconds(
                    || {
                        x.copy_from_slice(&b);
                        if small {
                            lu.solve_small(black_box(&mut x));
                        } else {
                            lu.solve_faer(black_box(&mut x));
                        }
                    },
                    batch,
                )
            };
            let (small, faer) = (time(true), time(false));
            println!(
                "| {n} | {:.0} ns | {:.0} ns | {:.2} |",
                small * 1e9,
                faer * 1e9,
                faer / small
            );
            let (mut x_small, mut x_faer) = (b.clone(), b.clone());
            lu.solve_small(&mut x_small);
            lu.solve_faer(&mut x_faer);
            for i in 0..n {
                assert!((x_small[i] - x_faer[i]).abs() <= 1e-12 * (1.0 + x_faer[i].abs()));
            }
        }
    }

    /// The George–Ng bound on patterns whose fill does not depend on the column ordering: a
    /// diagonal stays diagonal (n of the n(n + 1)/2 entries of a triangle), a full pattern
    /// fills it; a tridiagonal one lies in between, well below half.
    #[test]
    fn fill_bound_of_diagonal_tridiagonal_and_full_patterns() {
        let n = 50;
        let bound = |entries: Vec<(usize, usize)>| {
            let sparse = LinearSolver::sparse(n, &Sparsity { n, entries }).expect("usable");
            let LinearSolver::Sparse(lu) = sparse else {
                unreachable!("built sparse")
            };
            lu.fill_bound()
        };
        let triangle = (n * (n + 1) / 2) as f64;
        let diagonal = bound((0..n).map(|i| (i, i)).collect());
        assert!((diagonal - n as f64 / triangle).abs() < 1e-12, "{diagonal}");
        let full = bound((0..n).flat_map(|i| (0..n).map(move |j| (i, j))).collect());
        assert!((full - 1.0).abs() < 1e-12, "{full}");
        let tridiagonal = bound(
            (0..n)
                .flat_map(|i| (i.saturating_sub(1)..(i + 2).min(n)).map(move |j| (i, j)))
                .collect(),
        );
        assert!(
            tridiagonal > diagonal && tridiagonal < 0.5,
            "tridiagonal {tridiagonal}"
        );
    }

    /// A measurement, not a check of speed: the dense and the sparse LU on patterns of growing
    /// density (the numbers behind the automatic choice in `solver.rs`). Prints factor and
    /// solve times and the cost of one step at one factorisation per 20 steps and 1.2 solves
    /// per step (frms and the Test Set sit near these rates); asserts only that the two agree.
    #[test]
    #[ignore = "a timing measurement; run it in release with --ignored --nocapture"]
    fn measure_dense_against_sparse() {
        use std::hint::black_box;
        println!(
            "| n | pattern | density | fill bound | dense LU | sparse LU | dense solve | \
             sparse solve | sparse/dense per step |"
        );
        println!("|---:|---|---:|---:|---:|---:|---:|---:|---:|");
        let mut rng = Uniform(11);
        for n in [64_usize, 134, 256, 512] {
            let mut kinds: Vec<(String, Vec<(usize, usize)>)> = Vec::new();
            let band = |w: usize| {
                (0..n)
                    .flat_map(|i| (i.saturating_sub(w)..(i + w + 1).min(n)).map(move |j| (i, j)))
                    .collect::<Vec<_>>()
            };
            kinds.push(("tridiagonal".into(), band(1)));
            kinds.push(("band 5".into(), band(5)));
            for density in [0.02, 0.05, 0.1, 0.2, 0.4] {
                let mut entries: Vec<(usize, usize)> = (0..n).map(|i| (i, i)).collect();
                for i in 0..n {
                    for j in 0..n {
                        if i != j && 0.5 * (rng.next() + 1.0) < density {
                            entries.push((i, j));
                        }
                    }
                }
                kinds.push((format!("random {density}"), entries));
            }
            for (name, entries) in kinds {
                let sparsity = Sparsity {
                    n,
                    entries: entries.clone(),
                };
                let mut values = Mat::<f64>::zeros(n, n);
                for &(i, j) in &entries {
                    values[(i, j)] = rng.next() + if i == j { n as f64 } else { 0.0 };
                }
                let b: Vec<f64> = (0..n).map(|_| rng.next()).collect();
                let mut dense = LinearSolver::dense(n);
                let mut sparse = LinearSolver::sparse(n, &sparsity).expect("a usable pattern");
                let batch = (2_000_000 / (n * n * n / 64 + 1)).clamp(3, 2000);
                let mut times = Vec::new();
                for lin in [&mut dense, &mut sparse] {
                    let factor_time = median_seconds(
                        || {
                            lin.matrix_mut().copy_from(&values);
                            black_box(lin.factor()).expect("regular");
                        },
                        batch,
                    );
                    let mut x = b.clone();
                    let solve_time = median_seconds(
                        || {
                            x.copy_from_slice(&b);
                            lin.solve_in_place(black_box(&mut x));
                        },
                        batch * 10,
                    );
                    times.push((factor_time, solve_time));
                }
                let (mut x_dense, mut x_sparse) = (b.clone(), b.clone());
                dense.solve_in_place(&mut x_dense);
                sparse.solve_in_place(&mut x_sparse);
                for i in 0..n {
                    assert!((x_dense[i] - x_sparse[i]).abs() <= 1e-10 * (1.0 + x_dense[i].abs()));
                }
                let step = |(f, s): (f64, f64)| f / 20.0 + 1.2 * s;
                let LinearSolver::Sparse(sparse_lu) = &sparse else {
                    unreachable!("built sparse")
                };
                println!(
                    "| {n} | {name} | {:.3} | {:.3} | {:.1} µs | {:.1} µs | {:.2} µs | {:.2} µs | {:.2} |",
                    entries.len() as f64 / (n * n) as f64,
                    sparse_lu.fill_bound(),
                    times[0].0 * 1e6,
                    times[1].0 * 1e6,
                    times[0].1 * 1e6,
                    times[1].1 * 1e6,
                    step(times[1]) / step(times[0])
                );
            }
        }
    }

    #[test]
    fn dense_lu_reports_the_zero_pivot_column() {
        // [[1, 0], [2, 0]]: partial pivoting moves row 1 up for column 0, so the zero pivot of
        // column 1 sits in original row 0.
        let mut lin = LinearSolver::dense(2);
        {
            let mut a = lin.matrix_mut();
            a[(0, 0)] = 1.0;
            a[(1, 0)] = 2.0;
        }
        assert_eq!(
            lin.factor(),
            Err(ZeroPivot {
                column: 1,
                pivot_row: 0
            })
        );
    }
}
