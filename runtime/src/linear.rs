//! The linear solver behind the Newton iteration: a dense LU with partial pivoting on faer,
//! factorised in place into storage allocated once.
//!
//! [`LinearSolver`] is an enum so that a sparse LU (faer's sparse module, driven by
//! [`crate::Sparsity`]) can be added as a second variant without touching the solver or the
//! model trait. This module knows matrices and right-hand sides, never models or time.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::perm::PermRef;
use faer::{Mat, MatMut, Par};

/// A factorisation failed: the pivot of column `column` is zero (or not finite), and
/// `pivot_row` is the original row that ended at that position.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct ZeroPivot {
    pub(crate) column: usize,
    pub(crate) pivot_row: usize,
}

/// The linear solver of the iteration matrix. Only a dense LU exists now.
pub(crate) enum LinearSolver {
    /// Dense LU with partial pivoting.
    Dense(DenseLu),
}

impl LinearSolver {
    /// A dense solver for n × n systems.
    pub(crate) fn dense(n: usize) -> Self {
        Self::Dense(DenseLu::new(n))
    }

    /// The matrix to be filled before [`LinearSolver::factor`].
    pub(crate) fn matrix_mut(&mut self) -> MatMut<'_, f64> {
        match self {
            Self::Dense(lu) => lu.matrix.as_mut(),
        }
    }

    /// Column `col` of the matrix, as a slice (the dense matrix is column major).
    pub(crate) fn column_mut(&mut self, col: usize) -> &mut [f64] {
        match self {
            Self::Dense(lu) => lu.matrix.col_as_slice_mut(col),
        }
    }

    /// Factorises the matrix in place.
    pub(crate) fn factor(&mut self) -> Result<(), ZeroPivot> {
        match self {
            Self::Dense(lu) => lu.factor(),
        }
    }

    /// Overwrites `rhs` with the solution x of A x = rhs, for the last factorisation.
    pub(crate) fn solve_in_place(&mut self, rhs: &mut [f64]) {
        match self {
            Self::Dense(lu) => lu.solve_in_place(rhs),
        }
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
