//! The linear solver behind the Newton iteration: an LU of the iteration matrix G, fed with G's
//! values in the order of a fixed input [`Pattern`] (the model's, or every entry for a model
//! without one).
//!
//! [`LinearSolver`] has three variants: the dense LU with partial pivoting on faer, factorised
//! in place and solved in straight loops for the small systems the runtime mostly sees; a
//! sparse LU on faer's sparse module, on the input pattern with the diagonal added; and the
//! Woodbury solve of a split G = S + U Wᵀ over the sparse LU of S (`woodbury`, for models that
//! describe a [`crate::LowRank`] split). The sparse variant's storage is O(nnz of its factors'
//! bound), never O(n²): the values go from the input order to faer's through a map, the
//! symbolic analysis (fill-reducing column ordering) is done once, and the factor storage is
//! sized once for the worst fill that partial pivoting can produce on the pattern (see
//! [`SparseLu`]). No variant allocates after construction. This module knows matrices and
//! right-hand sides, never models or time.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::perm::PermRef;
use faer::sparse::linalg::lu::{
    LuRef, LuSymbolicParams, NumericLu, SymbolicLu, factorize_symbolic_lu,
};
use faer::sparse::linalg::{LuError, SupernodalThreshold};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, Mat, MatMut, Par};

use crate::model::{LowRank, LowRankParts};
use crate::pattern::Pattern;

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
    /// An LU of G whole (dense or sparse).
    Whole(MatrixLu),
    /// Sherman–Morrison–Woodbury on a split G = S + U Wᵀ, S factorised by the sparse LU.
    LowRank(Box<LowRankLu>),
}

impl LinearSolver {
    /// A dense solver for matrices written in `input`'s order.
    pub(crate) fn dense(input: &Pattern) -> Self {
        Self::Whole(MatrixLu::dense(input))
    }

    /// A sparse solver for matrices written in `input`'s order (the diagonal is added), or
    /// `None` when faer's analysis fails.
    pub(crate) fn sparse(input: &Pattern) -> Option<Self> {
        MatrixLu::sparse(input, None).map(Self::Whole)
    }

    /// A sparse solver as [`LinearSolver::sparse`], but only when the factors are bound to
    /// stay sparse: `None` also when the George–Ng fill bound exceeds [`SPARSE_MAX_FILL`].
    pub(crate) fn sparse_if_it_pays(input: &Pattern) -> Option<Self> {
        MatrixLu::sparse(input, Some(SPARSE_MAX_FILL)).map(Self::Whole)
    }

    /// A low-rank solver for `structure`'s split, with G whole written in `input`'s order
    /// (for the initial-value iteration and the fallback), or `None` when S's pattern does not
    /// fit `input` or faer's analysis fails.
    pub(crate) fn low_rank(input: &Pattern, structure: &LowRank) -> Option<Self> {
        LowRankLu::new(input, structure).map(|lu| Self::LowRank(Box::new(lu)))
    }

    /// Whether this is the sparse variant.
    pub(crate) fn is_sparse(&self) -> bool {
        matches!(self, Self::Whole(lu) if matches!(lu.factor, Factor::Sparse(_)))
    }

    /// Whether this is the low-rank variant.
    pub(crate) fn is_low_rank(&self) -> bool {
        matches!(self, Self::LowRank(_))
    }

    /// How many factorisations of the low-rank variant fell back to an LU of S + U Wᵀ because
    /// S or the capacitance matrix was singular (0 for the other variants).
    pub(crate) fn dense_fallbacks(&self) -> usize {
        match self {
            Self::LowRank(lu) => lu.dense_fallbacks(),
            Self::Whole(_) => 0,
        }
    }

    /// The values of G in the input pattern's order, to be written before
    /// [`LinearSolver::factor`] (for the low-rank variant: G whole, factorised as such).
    pub(crate) fn values_mut(&mut self) -> &mut [f64] {
        match self {
            Self::Whole(lu) => &mut lu.values,
            Self::LowRank(lu) => lu.values_mut(),
        }
    }

    /// The storage of the split G = S + U Wᵀ, to be filled before [`LinearSolver::factor`]
    /// instead of [`LinearSolver::values_mut`]; `None` unless this is the low-rank variant.
    pub(crate) fn split_mut(&mut self) -> Option<LowRankParts<'_>> {
        match self {
            Self::LowRank(lu) => Some(lu.split_mut()),
            Self::Whole(_) => None,
        }
    }

    /// Factorises what was written last.
    pub(crate) fn factor(&mut self) -> Result<(), ZeroPivot> {
        match self {
            Self::Whole(lu) => lu.factor(),
            Self::LowRank(lu) => lu.factor(),
        }
    }

    /// Overwrites `rhs` with the solution x of A x = rhs, for the last factorisation.
    pub(crate) fn solve_in_place(&mut self, rhs: &mut [f64]) {
        match self {
            Self::Whole(lu) => lu.solve_in_place(rhs),
            Self::LowRank(lu) => lu.solve_in_place(rhs),
        }
    }
}

/// An LU of a matrix whose values arrive in the order of a fixed input pattern.
pub(crate) struct MatrixLu {
    /// The values in the input pattern's order.
    values: Vec<f64>,
    factor: Factor,
}

/// The factorisation behind a [`MatrixLu`].
enum Factor {
    /// Dense: the values are scattered into the n × n matrix (`input` says where).
    Dense { lu: Box<DenseLu>, input: Pattern },
    /// Sparse: the LUs of the diagonal blocks of the block triangular form.
    Sparse(Box<BlockLu>),
}

impl MatrixLu {
    pub(crate) fn dense(input: &Pattern) -> Self {
        Self {
            values: vec![0.0; input.nnz()],
            factor: Factor::Dense {
                lu: Box::new(DenseLu::new(input.n())),
                input: input.clone(),
            },
        }
    }

    pub(crate) fn sparse(input: &Pattern, max_fill: Option<f64>) -> Option<Self> {
        Some(Self {
            values: vec![0.0; input.nnz()],
            factor: Factor::Sparse(Box::new(BlockLu::new(input, max_fill)?)),
        })
    }

    pub(crate) fn factor(&mut self) -> Result<(), ZeroPivot> {
        match &mut self.factor {
            Factor::Dense { lu, input } => {
                if !input.is_dense() {
                    lu.matrix.fill(0.0);
                }
                for col in 0..input.n() {
                    let range = input.col_ptr()[col]..input.col_ptr()[col + 1];
                    let dst = lu.matrix.col_as_slice_mut(col);
                    for k in range {
                        dst[input.row_idx()[k]] = self.values[k];
                    }
                }
                lu.factor()
            }
            Factor::Sparse(lu) => lu.factor(&self.values),
        }
    }

    pub(crate) fn solve_in_place(&mut self, rhs: &mut [f64]) {
        match &mut self.factor {
            Factor::Dense { lu, .. } => lu.solve_in_place(rhs),
            Factor::Sparse(lu) => lu.solve_in_place(rhs),
        }
    }
}

/// The sparse LU of a matrix by the blocks of its block triangular form
/// ([`Pattern::block_triangular`]): each diagonal block is factorised alone (a 1 × 1 block by
/// one division, a larger one by [`SparseLu`]), and a solve substitutes block by block, the
/// entries left of the diagonal blocks used as they are. A pattern whose diagonal is not
/// zero-free is one block, the [`SparseLu`] of the whole (partial pivoting then finds the
/// transversal numerically).
pub(crate) struct BlockLu {
    /// The original index at every position.
    order: Vec<usize>,
    /// The position ranges of the blocks.
    bounds: Vec<usize>,
    blocks: Vec<Block>,
    /// The entries left of the diagonal blocks, by row position: the column positions and
    /// the input positions of their values (`off_ptr` indexes both by row position).
    off_ptr: Vec<usize>,
    off_col: Vec<usize>,
    off_from: Vec<usize>,
    /// Their values at the last factorisation.
    off_values: Vec<f64>,
    /// The right-hand side and solution in positions.
    work: Vec<f64>,
    /// The George–Ng bound on the entries of the blocks' factors, summed.
    #[cfg_attr(
        not(test),
        expect(dead_code, reason = "read by the tests and measurements")
    )]
    fill_entries: usize,
}

/// One diagonal block of a [`BlockLu`].
enum Block {
    /// A 1 × 1 block: the input position of its value, and 1/value once factorised.
    Scalar { from: usize, inverse: f64 },
    /// A larger block: its LU, the input position of each of its values and their storage.
    Sparse {
        lu: Box<SparseLu>,
        from: Vec<usize>,
        values: Vec<f64>,
    },
}

impl BlockLu {
    /// The block LU of matrices of pattern `input`; with `max_fill`, `None` when the blocks'
    /// factors may fill more than that fraction of the whole triangle n(n + 1)/2.
    fn new(input: &Pattern, max_fill: Option<f64>) -> Option<Self> {
        let n = input.n();
        let budget = max_fill.map_or(usize::MAX, |f| (f * (n * (n + 1) / 2) as f64) as usize);
        let Some(btf) = input.block_triangular() else {
            // One block: the whole matrix, in the input's own order.
            let lu = SparseLu::new(input, budget)?;
            let fill_entries = lu.fill_entries();
            return Some(Self {
                order: (0..n).collect(),
                bounds: vec![0, n],
                blocks: vec![Block::Sparse {
                    lu: Box::new(lu),
                    from: (0..input.nnz()).collect(),
                    values: vec![0.0; input.nnz()],
                }],
                off_ptr: vec![0; n + 1],
                off_col: Vec::new(),
                off_from: Vec::new(),
                off_values: Vec::new(),
                work: vec![0.0; n],
                fill_entries,
            });
        };
        let mut position = vec![0; n];
        for (p, &i) in btf.order.iter().enumerate() {
            position[i] = p;
        }
        let mut block_of = vec![0; n];
        for (b, bounds) in btf.blocks.windows(2).enumerate() {
            block_of[bounds[0]..bounds[1]].fill(b);
        }
        let mut blocks = Vec::with_capacity(btf.blocks.len() - 1);
        let mut fill_entries = 0_usize;
        for b in 0..btf.blocks.len() - 1 {
            let members = &btf.order[btf.blocks[b]..btf.blocks[b + 1]];
            if let [i] = members {
                let from = input.position(*i, *i).expect("a zero-free diagonal");
                blocks.push(Block::Scalar { from, inverse: 0.0 });
                fill_entries += 1;
                continue;
            }
            let (local, from) = input.principal(members);
            let lu = SparseLu::new(&local, budget.saturating_sub(fill_entries))?;
            fill_entries += lu.fill_entries();
            blocks.push(Block::Sparse {
                lu: Box::new(lu),
                values: vec![0.0; from.len()],
                from,
            });
        }
        if fill_entries > budget {
            return None;
        }
        // The entries between blocks, grouped by row position.
        let mut off: Vec<(usize, usize, usize)> = input
            .entries()
            .enumerate()
            .filter_map(|(k, (row, col))| {
                let (p, q) = (position[row], position[col]);
                (block_of[p] != block_of[q]).then_some((p, q, k))
            })
            .collect();
        off.sort_unstable();
        let mut off_ptr = vec![0; n + 1];
        for &(p, _, _) in &off {
            off_ptr[p + 1] += 1;
        }
        for p in 0..n {
            off_ptr[p + 1] += off_ptr[p];
        }
        Some(Self {
            order: btf.order,
            bounds: btf.blocks,
            blocks,
            off_ptr,
            off_col: off.iter().map(|&(_, q, _)| q).collect(),
            off_from: off.iter().map(|&(_, _, k)| k).collect(),
            off_values: vec![0.0; off.len()],
            work: vec![0.0; n],
            fill_entries,
        })
    }

    /// The George–Ng bound on the entries of the blocks' factors, summed.
    #[cfg(test)]
    pub(crate) fn fill_entries(&self) -> usize {
        self.fill_entries
    }

    /// The number of diagonal blocks.
    #[cfg(test)]
    pub(crate) fn n_blocks(&self) -> usize {
        self.blocks.len()
    }

    /// Factorises the diagonal blocks of the matrix whose values are `input`, in the input
    /// pattern's order.
    fn factor(&mut self, input: &[f64]) -> Result<(), ZeroPivot> {
        for (v, &k) in self.off_values.iter_mut().zip(&self.off_from) {
            *v = input[k];
        }
        for (b, block) in self.blocks.iter_mut().enumerate() {
            let start = self.bounds[b];
            match block {
                Block::Scalar { from, inverse } => {
                    let value = input[*from];
                    if value == 0.0 || !value.is_finite() {
                        let i = self.order[start];
                        return Err(ZeroPivot {
                            column: i,
                            pivot_row: i,
                        });
                    }
                    *inverse = value.recip();
                }
                Block::Sparse { lu, from, values } => {
                    for (v, &k) in values.iter_mut().zip(from.iter()) {
                        *v = input[k];
                    }
                    lu.factor_from(values).map_err(|pivot| ZeroPivot {
                        column: self.order[start + pivot.column],
                        pivot_row: self.order[start + pivot.pivot_row],
                    })?;
                }
            }
        }
        Ok(())
    }

    /// Overwrites `rhs` with the solution for the last factorisation: block by block in
    /// order, each block's right-hand side less the entries left of it times the solution
    /// already found.
    fn solve_in_place(&mut self, rhs: &mut [f64]) {
        for (w, &i) in self.work.iter_mut().zip(&self.order) {
            *w = rhs[i];
        }
        for (b, block) in self.blocks.iter_mut().enumerate() {
            let (start, end) = (self.bounds[b], self.bounds[b + 1]);
            for p in start..end {
                let mut sum = self.work[p];
                for k in self.off_ptr[p]..self.off_ptr[p + 1] {
                    sum -= self.off_values[k] * self.work[self.off_col[k]];
                }
                self.work[p] = sum;
            }
            match block {
                Block::Scalar { inverse, .. } => self.work[start] *= *inverse,
                Block::Sparse { lu, .. } => lu.solve_in_place(&mut self.work[start..end]),
            }
        }
        for (w, &i) in self.work.iter().zip(&self.order) {
            rhs[i] = *w;
        }
    }
}

/// Sparse LU on a fixed pattern: the input pattern with the diagonal added.
///
/// faer's simplicial LU (a left-looking Gilbert–Peierls LU with partial pivoting, Gilbert &
/// Peierls, "Sparse partial pivoting in time proportional to arithmetic operations", SIAM J.
/// Sci. Stat. Comput. 9(5), 1988) is always chosen, never the supernodal one, because only the
/// simplicial factor storage can be sized in advance through faer's interface: its L and U
/// arrays only ever grow, column by column, to the fill of the factorisation at hand. Whatever
/// rows partial pivoting picks, L lies within Rᵀ and U within R, for R the symbolic Cholesky
/// factor of (AQ)ᵀ(AQ) with Q faer's column ordering (George & Ng, "Symbolic factorization for
/// sparse Gaussian elimination with partial pivoting", SIAM J. Sci. Stat. Comput. 8(6), 1987).
/// So, while setting up, this variant factorises one matrix whose structure (in elimination
/// order) is R + Rᵀ, strictly column diagonally dominant so that partial pivoting keeps its
/// rows in place and the factors are exactly Rᵀ and R: at every column it reaches the largest
/// storage any later matrix can ask for, and no factorisation allocates after it. The price is
/// O(nnz(R)) memory, which a dense LU would exceed by far. Before this, the factor storage grew
/// twice between steps 20 and 46 of the frms runs with N = 8 … 32, when a later factorisation
/// pivoted into more fill than the first.
pub(crate) struct SparseLu {
    n: usize,
    /// The position in `values` of every input value; `None` when the input pattern is the
    /// LU's (it already holds the diagonal).
    map: Option<Vec<usize>>,
    pattern: SymbolicSparseColMat<usize>,
    values: Vec<f64>,
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, f64>,
    scratch: MemBuffer,
    /// The George–Ng bound nnz(R) on the entries of each factor.
    fill_entries: usize,
}

/// The largest George–Ng fill bound at which the automatic choice takes the sparse LU.
///
/// The ignored test `tests::measure_dense_against_sparse` times both LUs on banded and random
/// patterns for n = 64 … 512 and compares the cost of a step (one factorisation per 20 steps,
/// 1.2 solves per step; `cargo test --release -p runtime --lib measure_dense_against_sparse --
/// --ignored --nocapture`, 2026-12-15). The bound orders the cases: up to 0.33 the sparse LU
/// costs 0.07–0.70× the dense one per step, from 0.55 on 1.14–19×; random patterns of 2–5 %
/// density fill to 0.5–0.99 and lose, bands of any width keep their bound near their density
/// and win. The threshold sits between the two groups.
pub(crate) const SPARSE_MAX_FILL: f64 = 0.4;

impl SparseLu {
    /// The sparse LU of `input`'s pattern with the diagonal added; `None` when the George–Ng
    /// bound on its factors exceeds `fill_limit` entries, or faer's analysis fails.
    pub(crate) fn new(input: &Pattern, fill_limit: usize) -> Option<Self> {
        let n = input.n();
        let own = input.with_diagonal();
        let map = (own.nnz() != input.nnz()).then(|| {
            input
                .positions_in(&own)
                .expect("the input lies in its widening")
        });
        let nnz = own.nnz();
        let pattern = SymbolicSparseColMat::new_checked(
            n,
            n,
            own.col_ptr().to_vec(),
            None,
            own.row_idx().to_vec(),
        );
        let params = LuSymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
            ..Default::default()
        };
        let symbolic = factorize_symbolic_lu(pattern.as_ref(), params).ok()?;
        let (fill_entries, structure) = {
            let position = symbolic.col_perm().arrays().1;
            own.lu_fill_structure(position, fill_limit)?
        };
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        let mut lu = Self {
            n,
            map,
            pattern,
            values: vec![0.0; nnz],
            symbolic,
            numeric: NumericLu::new(),
            scratch: MemBuffer::new(req),
            fill_entries,
        };
        lu.reserve_worst_fill(&structure).ok()?;
        Some(lu)
    }

    /// Factorises a matrix whose structure in elimination order is R + Rᵀ (`lower[k]` the rows
    /// below k of column k of Rᵀ, in positions), strictly column diagonally dominant, so that
    /// faer's simplicial factor storage reaches its largest possible size; see [`SparseLu`].
    /// The factors it leaves behind are overwritten by the first real factorisation.
    fn reserve_worst_fill(&mut self, lower: &[Vec<usize>]) -> Result<(), LuError> {
        let n = self.n;
        let column_of = self.symbolic.col_perm().arrays().0;
        // Column k of R + Rᵀ: the diagonal, the rows below (Rᵀ) and the rows above (R).
        let mut columns: Vec<Vec<usize>> = lower.iter().map(Clone::clone).collect();
        for (k, below) in lower.iter().enumerate() {
            for &i in below {
                columns[i].push(k);
            }
        }
        // Position i is given the original row column_of[i], so that the rows of column k in
        // elimination order are the positions of R + Rᵀ.
        let mut entries: Vec<(usize, usize, f64)> = Vec::new();
        for (k, rows) in columns.iter().enumerate() {
            let col = column_of[k];
            entries.push((col, column_of[k], 2.0 * rows.len() as f64 + 1.0));
            entries.extend(rows.iter().map(|&i| (col, column_of[i], 1.0)));
        }
        entries.sort_unstable_by_key(|&(col, row, _)| (col, row));
        let mut col_ptr = vec![0_usize; n + 1];
        for &(col, _, _) in &entries {
            col_ptr[col + 1] += 1;
        }
        for col in 0..n {
            col_ptr[col + 1] += col_ptr[col];
        }
        let row_idx: Vec<usize> = entries.iter().map(|&(_, row, _)| row).collect();
        let values: Vec<f64> = entries.iter().map(|&(_, _, v)| v).collect();
        let worst = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        let stack = MemStack::new(&mut self.scratch);
        self.symbolic
            .factorize_numeric_lu(
                &mut self.numeric,
                SparseColMatRef::new(worst.as_ref(), &values),
                Par::Seq,
                stack,
                Default::default(),
            )
            .map(|_| ())
    }

    /// The George–Ng bound nnz(R) on the entries of each factor.
    pub(crate) fn fill_entries(&self) -> usize {
        self.fill_entries
    }

    /// Factorises the matrix whose values are `input_values`, in the input pattern's order.
    pub(crate) fn factor_from(&mut self, input_values: &[f64]) -> Result<(), ZeroPivot> {
        match &self.map {
            None => self.values.copy_from_slice(input_values),
            Some(map) => {
                self.values.fill(0.0);
                for (&k, &v) in map.iter().zip(input_values) {
                    self.values[k] = v;
                }
            }
        }
        self.factor()
    }

    fn factor(&mut self) -> Result<(), ZeroPivot> {
        let pattern = self.pattern.as_ref();
        let (col_ptr, row_idx) = (pattern.col_ptr(), pattern.row_idx());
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

    pub(crate) fn solve_in_place(&mut self, rhs: &mut [f64]) {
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

    /// Writes the dense matrix `a` into `lin` in the order of `input`.
    pub(super) fn write(lin: &mut LinearSolver, input: &Pattern, a: &Mat<f64>) {
        for ((row, col), v) in input.entries().zip(lin.values_mut()) {
            *v = a[(row, col)];
        }
    }

    #[test]
    fn dense_lu_solves_a_pivoting_system() {
        // [[0, 2], [3, 1]] x = [4, 5] needs a row swap; x = (1, 2).
        let input = Pattern::dense(2);
        let mut lin = LinearSolver::dense(&input);
        write(
            &mut lin,
            &input,
            &Mat::from_fn(2, 2, |i, j| [[0.0, 2.0], [3.0, 1.0]][i][j]),
        );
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
        let input = Pattern::from_entries(n, entries).expect("in range");
        let mut sparse = LinearSolver::sparse(&input).expect("a valid pattern");
        let mut dense = LinearSolver::dense(&input);
        let mut rng = Uniform(11);
        for diagonal in [4.0 * n as f64, 1e-3] {
            let mut a = Mat::<f64>::zeros(n, n);
            for (i, j) in input.entries() {
                a[(i, j)] = if i == j { diagonal } else { rng.next() };
            }
            let b: Vec<f64> = (0..n).map(|_| rng.next()).collect();
            let mut x = [b.clone(), b.clone()];
            for (lin, x) in [&mut sparse, &mut dense].into_iter().zip(&mut x) {
                write(lin, &input, &a);
                // The storage was sized for the worst fill when the solver was built: neither
                // factorisation allocates, whatever rows partial pivoting moves.
                let info = allocation_counter::measure(|| {
                    lin.factor().expect("nonsingular");
                    lin.solve_in_place(x);
                });
                assert_eq!(info.count_total, 0, "diagonal {diagonal}: allocations");
            }
            let LinearSolver::Whole(MatrixLu {
                factor: Factor::Dense { lu, .. },
                ..
            }) = &dense
            else {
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

    /// A tridiagonal system with a dense last row whose column holds only its diagonal (the
    /// supplied work of the energy audit): two diagonal blocks, the dense row left of the
    /// second, so the factors stay tridiagonal; the block solve equals the dense one, neither
    /// factorisation nor solve allocates, and a zero in the 1 × 1 block is reported at its
    /// original index.
    #[test]
    fn a_dense_integral_row_stays_outside_the_factors() {
        let n = 40;
        let entries = (0..n - 1)
            .flat_map(|i: usize| (i.saturating_sub(1)..(i + 2).min(n - 1)).map(move |j| (i, j)))
            .chain((0..n).map(|j| (n - 1, j)));
        let input = Pattern::from_entries(n, entries).expect("in range");
        let mut sparse = LinearSolver::sparse_if_it_pays(&input).expect("pays");
        let LinearSolver::Whole(MatrixLu {
            factor: Factor::Sparse(block),
            ..
        }) = &sparse
        else {
            unreachable!("built sparse")
        };
        assert_eq!(block.n_blocks(), 2);
        // The tridiagonal block's R has three entries per column at most.
        assert!(block.fill_entries() <= 3 * n, "{}", block.fill_entries());
        let mut dense = LinearSolver::dense(&input);
        let mut rng = Uniform(5);
        let mut a = Mat::<f64>::zeros(n, n);
        for (i, j) in input.entries() {
            a[(i, j)] = rng.next() + if i == j { 4.0 } else { 0.0 };
        }
        let b: Vec<f64> = (0..n).map(|_| rng.next()).collect();
        let (mut x_sparse, mut x_dense) = (b.clone(), b.clone());
        write(&mut sparse, &input, &a);
        write(&mut dense, &input, &a);
        dense.factor().expect("regular");
        dense.solve_in_place(&mut x_dense);
        let info = allocation_counter::measure(|| {
            sparse.factor().expect("regular");
            sparse.solve_in_place(&mut x_sparse);
        });
        assert_eq!(info.count_total, 0);
        for i in 0..n {
            assert!((x_sparse[i] - x_dense[i]).abs() <= 1e-12 * (1.0 + x_dense[i].abs()));
        }
        assert!(backward_error(&a, &x_sparse, &b) < 1e-14);
        a[(n - 1, n - 1)] = 0.0;
        write(&mut sparse, &input, &a);
        assert_eq!(
            sparse.factor(),
            Err(ZeroPivot {
                column: n - 1,
                pivot_row: n - 1
            })
        );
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
                let input = Pattern::from_entries(n, entries.clone()).expect("in range");
                let mut values = Mat::<f64>::zeros(n, n);
                for &(i, j) in &entries {
                    values[(i, j)] = rng.next() + if i == j { n as f64 } else { 0.0 };
                }
                let b: Vec<f64> = (0..n).map(|_| rng.next()).collect();
                let mut dense = LinearSolver::dense(&Pattern::dense(n));
                let mut sparse = LinearSolver::sparse(&input).expect("a usable pattern");
                let batch = (2_000_000 / (n * n * n / 64 + 1)).clamp(3, 2000);
                let mut times = Vec::new();
                for (lin, input) in [
                    (&mut dense, Pattern::dense(n)),
                    (&mut sparse, input.clone()),
                ] {
                    let factor_time = median_seconds(
                        || {
                            write(lin, &input, &values);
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
                let LinearSolver::Whole(MatrixLu {
                    factor: Factor::Sparse(sparse_lu),
                    ..
                }) = &sparse
                else {
                    unreachable!("built sparse")
                };
                println!(
                    "| {n} | {name} | {:.3} | {:.3} | {:.1} µs | {:.1} µs | {:.2} µs | {:.2} µs | {:.2} |",
                    entries.len() as f64 / (n * n) as f64,
                    sparse_lu.fill_entries() as f64 / (n * (n + 1) / 2) as f64,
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
        let input = Pattern::from_entries(2, [(0, 0), (1, 0)]).expect("in range");
        let mut lin = LinearSolver::dense(&input);
        lin.values_mut().copy_from_slice(&[1.0, 2.0]);
        assert_eq!(
            lin.factor(),
            Err(ZeroPivot {
                column: 1,
                pivot_row: 0
            })
        );
    }
}
