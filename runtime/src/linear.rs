//! The linear solver behind the Newton iteration: a dense LU with partial pivoting on faer,
//! factorised in place into storage allocated once.
//!
//! [`LinearSolver`] has two variants: the dense LU (the default), and a sparse LU on faer's
//! sparse module for models that expose a [`crate::Sparsity`] pattern. Because the model trait
//! writes the iteration matrix densely, the sparse variant keeps a dense n × n buffer and
//! gathers the pattern's entries from it before each numeric factorisation; the symbolic
//! analysis (fill-reducing column ordering) is done once. The dense variant never allocates
//! after construction; the sparse one allocates only when a factorisation produces more fill
//! than every earlier one (faer grows its factor storage then). This module knows matrices and
//! right-hand sides, never models or time.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::perm::PermRef;
use faer::sparse::linalg::LuError;
use faer::sparse::linalg::lu::{LuRef, NumericLu, SymbolicLu, factorize_symbolic_lu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, Mat, MatMut, Par};

use crate::model::Sparsity;

/// A factorisation failed: the pivot of column `column` is zero (or not finite), and
/// `pivot_row` is the original row that ended at that position.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct ZeroPivot {
    pub(crate) column: usize,
    pub(crate) pivot_row: usize,
}

/// The linear solver of the iteration matrix.
pub(crate) enum LinearSolver {
    /// Dense LU with partial pivoting.
    Dense(DenseLu),
    /// Sparse LU (faer's simplicial or supernodal LU with partial pivoting) on a fixed pattern.
    Sparse(Box<SparseLu>),
}

impl LinearSolver {
    /// A dense solver for n × n systems.
    pub(crate) fn dense(n: usize) -> Self {
        Self::Dense(DenseLu::new(n))
    }

    /// A sparse solver for the given pattern (the diagonal is added), or `None` when the
    /// pattern is unusable (wrong size, out-of-range entries) or faer's analysis fails.
    pub(crate) fn sparse(n: usize, sparsity: &Sparsity) -> Option<Self> {
        SparseLu::new(n, sparsity).map(|lu| Self::Sparse(Box::new(lu)))
    }

    /// Whether this is the sparse variant.
    pub(crate) fn is_sparse(&self) -> bool {
        matches!(self, Self::Sparse(_))
    }

    /// The matrix to be filled before [`LinearSolver::factor`].
    pub(crate) fn matrix_mut(&mut self) -> MatMut<'_, f64> {
        match self {
            Self::Dense(lu) => lu.matrix.as_mut(),
            Self::Sparse(lu) => lu.dense.as_mut(),
        }
    }

    /// Column `col` of the matrix, as a slice (the dense matrix is column major).
    pub(crate) fn column_mut(&mut self, col: usize) -> &mut [f64] {
        match self {
            Self::Dense(lu) => lu.matrix.col_as_slice_mut(col),
            Self::Sparse(lu) => lu.dense.col_as_slice_mut(col),
        }
    }

    /// Factorises the matrix (in place for the dense variant).
    pub(crate) fn factor(&mut self) -> Result<(), ZeroPivot> {
        match self {
            Self::Dense(lu) => lu.factor(),
            Self::Sparse(lu) => lu.factor(),
        }
    }

    /// Overwrites `rhs` with the solution x of A x = rhs, for the last factorisation.
    pub(crate) fn solve_in_place(&mut self, rhs: &mut [f64]) {
        match self {
            Self::Dense(lu) => lu.solve_in_place(rhs),
            Self::Sparse(lu) => lu.solve_in_place(rhs),
        }
    }
}

/// Sparse LU on a fixed pattern, fed from a dense buffer.
pub(crate) struct SparseLu {
    n: usize,
    dense: Mat<f64>,
    pattern: SymbolicSparseColMat<usize>,
    values: Vec<f64>,
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, f64>,
    scratch: MemBuffer,
}

impl SparseLu {
    fn new(n: usize, sparsity: &Sparsity) -> Option<Self> {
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
        let symbolic = factorize_symbolic_lu(pattern.as_ref(), Default::default()).ok()?;
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        Some(Self {
            n,
            dense: Mat::zeros(n, n),
            pattern,
            values: vec![0.0; nnz],
            symbolic,
            numeric: NumericLu::new(),
            scratch: MemBuffer::new(req),
        })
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

/// Dense LU with partial pivoting, P A = L U, stored over A.
pub(crate) struct DenseLu {
    n: usize,
    matrix: Mat<f64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    scratch: MemBuffer,
}

impl DenseLu {
    fn new(n: usize) -> Self {
        let req = StackReq::any_of(&[
            factor::lu_in_place_scratch::<usize, f64>(n, n, Par::Seq, Default::default()),
            solve::solve_in_place_scratch::<usize, f64>(n, 1, Par::Seq),
        ]);
        Self {
            n,
            matrix: Mat::zeros(n, n),
            perm: (0..n).collect(),
            perm_inv: (0..n).collect(),
            scratch: MemBuffer::new(req),
        }
    }

    fn factor(&mut self) -> Result<(), ZeroPivot> {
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
        }
        Ok(())
    }

    fn solve_in_place(&mut self, rhs: &mut [f64]) {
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
