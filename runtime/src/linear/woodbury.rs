//! The low-rank variant of the linear solver: G = S + U Wᵀ with S sparse and U, W thin (n × r),
//! solved by the Sherman–Morrison–Woodbury identity
//!
//! ```text
//! (S + U Wᵀ)⁻¹ b = S⁻¹ b − Z C⁻¹ Wᵀ S⁻¹ b,   Z = S⁻¹ U,   C = I_r + Wᵀ Z
//! ```
//!
//! (Golub & Van Loan, *Matrix Computations*, 4th ed., §2.1.4; Hager, "Updating the inverse of a
//! matrix", SIAM Review 31(2), 1989). A factorisation is one sparse LU of S, r solves for Z and
//! a dense LU of the r × r capacitance matrix C; a solve is one sparse solve, r dot products, an
//! r × r solve and r axpys, all O(nnz + n r). Everything is allocated on construction.
//!
//! Because det G = det S · det C, G can be regular while S or C is singular. Such a
//! factorisation is not attempted by Woodbury: G = S + U Wᵀ is then formed densely and
//! factorised by the dense LU, which also serves the callers that write G whole (the
//! initial-value iteration). This module knows matrices, never models or time.

use faer::{Mat, MatMut};

use super::{DenseLu, SparseLu, ZeroPivot};
use crate::model::LowRank;

/// Which factorisation the next solve uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Active {
    /// Woodbury over the sparse LU of S.
    Woodbury,
    /// The dense LU of the whole matrix.
    Dense,
}

/// The Woodbury solver of G = S + U Wᵀ, with a dense LU for G whole.
pub(crate) struct LowRankLu {
    n: usize,
    rank: usize,
    /// The sparse LU of S; its dense buffer holds S as the model wrote it.
    s: SparseLu,
    u: Mat<f64>,
    w: Mat<f64>,
    /// Z = S⁻¹ U, n × r.
    z: Mat<f64>,
    /// The LU of C = I_r + Wᵀ Z.
    capacitance: DenseLu,
    /// Wᵀ x and then C⁻¹ Wᵀ x, length r.
    small: Vec<f64>,
    /// The dense LU of G whole: written by callers of [`LowRankLu::matrix_mut`], or formed
    /// from the split when S or C is singular.
    full: DenseLu,
    /// Whether the last matrix written was the split ([`LowRankLu::split_mut`]) or G whole.
    split_written: bool,
    active: Active,
    /// How many factorisations of a split fell back to the dense LU of S + U Wᵀ.
    dense_fallbacks: usize,
}

impl LowRankLu {
    /// The solver for `structure`'s split of n × n matrices, or `None` when its pattern is
    /// unusable (wrong size, out-of-range entries) or faer's analysis fails.
    pub(super) fn new(n: usize, structure: &LowRank) -> Option<Self> {
        let r = structure.rank;
        Some(Self {
            n,
            rank: r,
            s: SparseLu::new(n, &structure.sparsity, None)?,
            u: Mat::zeros(n, r),
            w: Mat::zeros(n, r),
            z: Mat::zeros(n, r),
            capacitance: DenseLu::new(r),
            small: vec![0.0; r],
            full: DenseLu::new(n),
            split_written: false,
            active: Active::Dense,
            dense_fallbacks: 0,
        })
    }

    /// S, U and W, to be written before [`LowRankLu::factor`].
    pub(super) fn split_mut(&mut self) -> (MatMut<'_, f64>, MatMut<'_, f64>, MatMut<'_, f64>) {
        self.split_written = true;
        (self.s.dense.as_mut(), self.u.as_mut(), self.w.as_mut())
    }

    /// G whole, to be written before [`LowRankLu::factor`] (factorised densely).
    pub(super) fn matrix_mut(&mut self) -> MatMut<'_, f64> {
        self.split_written = false;
        self.full.matrix_mut()
    }

    /// Column `col` of G whole (see [`LowRankLu::matrix_mut`]).
    pub(super) fn column_mut(&mut self, col: usize) -> &mut [f64] {
        self.split_written = false;
        self.full.matrix.col_as_slice_mut(col)
    }

    /// How many factorisations of a split fell back to the dense LU.
    pub(super) fn dense_fallbacks(&self) -> usize {
        self.dense_fallbacks
    }

    /// Factorises what was written last: the split by Woodbury (densely when S or C is
    /// singular), G whole by the dense LU.
    pub(super) fn factor(&mut self) -> Result<(), ZeroPivot> {
        if !self.split_written {
            self.active = Active::Dense;
            return self.full.factor();
        }
        if self.factor_woodbury().is_ok() {
            self.active = Active::Woodbury;
            return Ok(());
        }
        self.dense_fallbacks += 1;
        self.active = Active::Dense;
        self.form_whole();
        self.full.factor()
    }

    /// The sparse LU of S, Z = S⁻¹ U and the LU of C = I_r + Wᵀ Z; `Err` when S or C has a
    /// zero pivot, or Z is not finite (S numerically singular).
    fn factor_woodbury(&mut self) -> Result<(), ZeroPivot> {
        self.s.factor()?;
        self.z.copy_from(&self.u);
        for k in 0..self.rank {
            self.s.solve_in_place(self.z.col_as_slice_mut(k));
        }
        let mut c = self.capacitance.matrix_mut();
        for j in 0..self.rank {
            let z_j = self.z.col_as_slice(j);
            if let Some(row) = z_j.iter().position(|v| !v.is_finite()) {
                return Err(ZeroPivot {
                    column: j,
                    pivot_row: row,
                });
            }
            for i in 0..self.rank {
                let dot: f64 = self
                    .w
                    .col_as_slice(i)
                    .iter()
                    .zip(z_j)
                    .map(|(a, b)| a * b)
                    .sum();
                c[(i, j)] = dot + if i == j { 1.0 } else { 0.0 };
            }
        }
        self.capacitance.factor()
    }

    /// G = S + U Wᵀ into the dense LU's storage (n² r operations; only after a failed
    /// Woodbury factorisation).
    fn form_whole(&mut self) {
        let mut g = self.full.matrix_mut();
        for col in 0..self.n {
            let s_col = self.s.dense.col_as_slice(col);
            for row in 0..self.n {
                let mut value = s_col[row];
                for k in 0..self.rank {
                    value += self.u[(row, k)] * self.w[(col, k)];
                }
                g[(row, col)] = value;
            }
        }
    }

    /// Overwrites `rhs` with G⁻¹ rhs for the last factorisation: x = S⁻¹ b, then
    /// x −= Z (C⁻¹ (Wᵀ x)).
    pub(super) fn solve_in_place(&mut self, rhs: &mut [f64]) {
        if self.active == Active::Dense {
            self.full.solve_in_place(rhs);
            return;
        }
        self.s.solve_in_place(rhs);
        for (k, t) in self.small.iter_mut().enumerate() {
            *t = self
                .w
                .col_as_slice(k)
                .iter()
                .zip(&*rhs)
                .map(|(a, b)| a * b)
                .sum();
        }
        self.capacitance.solve_in_place(&mut self.small);
        for (k, &t) in self.small.iter().enumerate() {
            for (x, z) in rhs.iter_mut().zip(self.z.col_as_slice(k)) {
                *x -= z * t;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    // The parent module's deterministic uniform numbers in [−1, 1).
    use crate::linear::LinearSolver;
    use crate::linear::tests::Uniform;
    use crate::model::Sparsity;

    fn tridiagonal(n: usize) -> Sparsity {
        let entries = (0..n)
            .flat_map(|i| (i.saturating_sub(1)..(i + 2).min(n)).map(move |j| (i, j)))
            .collect();
        Sparsity { n, entries }
    }

    /// Writes a random tridiagonal S (diagonal `diagonal` + noise) and random U, W of rank
    /// `r` into `lin` and returns G = S + U Wᵀ densely.
    fn write_split(lin: &mut LowRankLu, r: usize, diagonal: f64, rng: &mut Uniform) -> Mat<f64> {
        let n = lin.n;
        let (mut s, mut u, mut w) = lin.split_mut();
        for i in 0..n {
            for j in 0..n {
                s[(i, j)] = if i.abs_diff(j) <= 1 { rng.next() } else { 0.0 };
            }
            s[(i, i)] += diagonal;
            for k in 0..r {
                u[(i, k)] = rng.next();
                w[(i, k)] = rng.next();
            }
        }
        Mat::from_fn(n, n, |i, j| {
            s[(i, j)] + (0..r).map(|k| u[(i, k)] * w[(j, k)]).sum::<f64>()
        })
    }

    /// max |x − y| / max |y|.
    fn relative_difference(x: &[f64], y: &[f64]) -> f64 {
        let scale = y.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        x.iter()
            .zip(y)
            .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()))
            / scale
    }

    #[test]
    fn woodbury_solve_matches_the_dense_lu_of_s_plus_u_w_transposed() {
        let mut rng = Uniform(20_261_216);
        for n in [3, 10, 40, 134] {
            let r = 2;
            let structure = LowRank {
                sparsity: tridiagonal(n),
                rank: r,
            };
            let mut lin = LowRankLu::new(n, &structure).expect("a usable pattern");
            // Three matrices in a row through the same storage: the factorisation must not
            // keep anything from the previous one.
            for _ in 0..3 {
                let g = write_split(&mut lin, r, 4.0, &mut rng);
                lin.factor().expect("regular");
                assert_eq!(lin.active, Active::Woodbury, "n = {n}");
                let mut dense = LinearSolver::dense(n);
                dense.matrix_mut().copy_from(&g);
                dense.factor().expect("regular");
                let b: Vec<f64> = (0..n).map(|_| rng.next()).collect();
                let (mut x, mut x_dense) = (b.clone(), b.clone());
                lin.solve_in_place(&mut x);
                dense.solve_in_place(&mut x_dense);
                let difference = relative_difference(&x, &x_dense);
                assert!(difference < 1e-12, "n = {n}: {difference:e}");
            }
        }
    }

    #[test]
    fn singular_s_with_a_regular_sum_falls_back_to_the_dense_lu() {
        // S = diag(0, 1, 1, 1) is singular; U Wᵀ = e₀ e₀ᵀ makes G = I regular.
        let n = 4;
        let structure = LowRank {
            sparsity: Sparsity {
                n,
                entries: (0..n).map(|i| (i, i)).collect(),
            },
            rank: 1,
        };
        let mut lin = LowRankLu::new(n, &structure).expect("a usable pattern");
        {
            let (mut s, mut u, mut w) = lin.split_mut();
            for i in 1..n {
                s[(i, i)] = 1.0;
            }
            u[(0, 0)] = 1.0;
            w[(0, 0)] = 1.0;
        }
        lin.factor().expect("G is regular");
        assert_eq!((lin.active, lin.dense_fallbacks()), (Active::Dense, 1));
        let mut x = [1.0, 2.0, 3.0, 4.0];
        lin.solve_in_place(&mut x);
        assert_eq!(x, [1.0, 2.0, 3.0, 4.0]);
    }

    #[test]
    fn a_whole_matrix_is_factorised_densely() {
        // Written through matrix_mut (as the initial-value iteration does), G is used whole,
        // even though the last factorisation was a split.
        let n = 5;
        let structure = LowRank {
            sparsity: tridiagonal(n),
            rank: 2,
        };
        let mut lin = LowRankLu::new(n, &structure).expect("a usable pattern");
        let mut rng = Uniform(3);
        write_split(&mut lin, 2, 4.0, &mut rng);
        lin.factor().expect("regular");
        assert_eq!(lin.active, Active::Woodbury);
        {
            let mut g = lin.matrix_mut();
            for i in 0..n {
                g[(i, (i + 1) % n)] = 2.0;
            }
        }
        lin.factor().expect("a permutation matrix times 2");
        assert_eq!(lin.active, Active::Dense);
        let mut x = [2.0, 4.0, 6.0, 8.0, 10.0];
        lin.solve_in_place(&mut x);
        // x_{i+1} = b_i / 2.
        assert_eq!(x, [5.0, 1.0, 2.0, 3.0, 4.0]);
    }
}
