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
//! factorisation is not attempted by Woodbury: G = S + U Wᵀ is then formed on G's own pattern
//! and factorised by an LU of G whole (sparse when G's pattern pays for it, dense otherwise),
//! which also serves the callers that write G whole (the initial-value iteration). This module
//! knows matrices, never models or time.

use faer::Mat;

use super::{DenseLu, MatrixLu, SPARSE_MAX_FILL, SparseLu, ZeroPivot};
use crate::model::{LowRank, LowRankParts};
use crate::pattern::Pattern;

/// Which factorisation the next solve uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Active {
    /// Woodbury over the sparse LU of S.
    Woodbury,
    /// The LU of the whole matrix.
    Whole,
}

/// The Woodbury solver of G = S + U Wᵀ, with an LU of G whole beside it.
pub(crate) struct LowRankLu {
    rank: usize,
    /// The sparse LU of S.
    s: SparseLu,
    /// S's values in the order of its pattern.
    s_values: Vec<f64>,
    /// The position in G's pattern of every entry of S's pattern.
    s_in_g: Vec<usize>,
    /// G's pattern (the order of `whole`'s values).
    g: Pattern,
    u: Mat<f64>,
    w: Mat<f64>,
    /// Z = S⁻¹ U, n × r.
    z: Mat<f64>,
    /// The LU of C = I_r + Wᵀ Z.
    capacitance: DenseLu,
    /// Wᵀ x and then C⁻¹ Wᵀ x, length r.
    small: Vec<f64>,
    /// The LU of G whole: written by callers of [`LowRankLu::values_mut`], or formed from the
    /// split when S or C is singular.
    whole: MatrixLu,
    /// Whether the last matrix written was the split ([`LowRankLu::split_mut`]) or G whole.
    split_written: bool,
    active: Active,
    /// How many factorisations of a split fell back to the LU of S + U Wᵀ.
    dense_fallbacks: usize,
}

impl LowRankLu {
    /// The solver for `structure`'s split of matrices of pattern `g`, or `None` when S's
    /// pattern does not lie within `g` or faer's analysis fails.
    pub(super) fn new(g: &Pattern, structure: &LowRank) -> Option<Self> {
        let n = g.n();
        let r = structure.rank;
        if structure.pattern.n() != n {
            return None;
        }
        let whole =
            MatrixLu::sparse(g, Some(SPARSE_MAX_FILL)).unwrap_or_else(|| MatrixLu::dense(g));
        Some(Self {
            rank: r,
            s: SparseLu::new(&structure.pattern, usize::MAX)?,
            s_values: vec![0.0; structure.pattern.nnz()],
            s_in_g: structure.pattern.positions_in(g)?,
            g: g.clone(),
            u: Mat::zeros(n, r),
            w: Mat::zeros(n, r),
            z: Mat::zeros(n, r),
            capacitance: DenseLu::new(r),
            small: vec![0.0; r],
            whole,
            split_written: false,
            active: Active::Whole,
            dense_fallbacks: 0,
        })
    }

    /// S, U and W, to be written before [`LowRankLu::factor`].
    pub(super) fn split_mut(&mut self) -> LowRankParts<'_> {
        self.split_written = true;
        LowRankParts {
            s: &mut self.s_values,
            u: self.u.as_mut(),
            w: self.w.as_mut(),
        }
    }

    /// G whole in its pattern's order, to be written before [`LowRankLu::factor`].
    pub(super) fn values_mut(&mut self) -> &mut [f64] {
        self.split_written = false;
        &mut self.whole.values
    }

    /// How many factorisations of a split fell back to the LU of G whole.
    pub(super) fn dense_fallbacks(&self) -> usize {
        self.dense_fallbacks
    }

    /// Factorises what was written last: the split by Woodbury (as G whole when S or C is
    /// singular), G whole by its LU.
    pub(super) fn factor(&mut self) -> Result<(), ZeroPivot> {
        if !self.split_written {
            self.active = Active::Whole;
            return self.whole.factor();
        }
        if self.factor_woodbury().is_ok() {
            self.active = Active::Woodbury;
            return Ok(());
        }
        self.dense_fallbacks += 1;
        self.active = Active::Whole;
        self.form_whole();
        self.whole.factor()
    }

    /// The sparse LU of S, Z = S⁻¹ U and the LU of C = I_r + Wᵀ Z; `Err` when S or C has a
    /// zero pivot, or Z is not finite (S numerically singular).
    fn factor_woodbury(&mut self) -> Result<(), ZeroPivot> {
        self.s.factor_from(&self.s_values)?;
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

    /// G = S + U Wᵀ on G's pattern into the whole LU's values (nnz(G)·r operations; only
    /// after a failed Woodbury factorisation). Entries of U Wᵀ outside G's pattern are zero by
    /// the model's promise and are not formed.
    fn form_whole(&mut self) {
        let values = &mut self.whole.values;
        for ((row, col), value) in self.g.entries().zip(values.iter_mut()) {
            *value = (0..self.rank)
                .map(|k| self.u[(row, k)] * self.w[(col, k)])
                .sum();
        }
        for (&k, &s) in self.s_in_g.iter().zip(&self.s_values) {
            values[k] += s;
        }
    }

    /// Overwrites `rhs` with G⁻¹ rhs for the last factorisation: x = S⁻¹ b, then
    /// x −= Z (C⁻¹ (Wᵀ x)).
    pub(super) fn solve_in_place(&mut self, rhs: &mut [f64]) {
        if self.active == Active::Whole {
            self.whole.solve_in_place(rhs);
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
    use crate::linear::tests::{Uniform, write};

    fn tridiagonal(n: usize) -> Pattern {
        Pattern::from_entries(
            n,
            (0..n).flat_map(|i| (i.saturating_sub(1)..(i + 2).min(n)).map(move |j| (i, j))),
        )
        .expect("in range")
    }

    /// Writes a random tridiagonal S (diagonal `diagonal` + noise) and random U, W of rank
    /// `r` into `lin` and returns G = S + U Wᵀ densely.
    fn write_split(lin: &mut LowRankLu, r: usize, diagonal: f64, rng: &mut Uniform) -> Mat<f64> {
        let n = lin.u.nrows();
        let s_pattern = tridiagonal(n);
        let mut s_dense = Mat::<f64>::zeros(n, n);
        let parts = lin.split_mut();
        for ((i, j), v) in s_pattern.entries().zip(parts.s.iter_mut()) {
            *v = rng.next() + if i == j { diagonal } else { 0.0 };
            s_dense[(i, j)] = *v;
        }
        let (mut u, mut w) = (parts.u, parts.w);
        for i in 0..n {
            for k in 0..r {
                u[(i, k)] = rng.next();
                w[(i, k)] = rng.next();
            }
        }
        Mat::from_fn(n, n, |i, j| {
            s_dense[(i, j)] + (0..r).map(|k| u[(i, k)] * w[(j, k)]).sum::<f64>()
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
                pattern: tridiagonal(n),
                rank: r,
            };
            let dense = Pattern::dense(n);
            let mut lin = LowRankLu::new(&dense, &structure).expect("a usable pattern");
            // Three matrices in a row through the same storage: the factorisation must not
            // keep anything from the previous one.
            for _ in 0..3 {
                let g = write_split(&mut lin, r, 4.0, &mut rng);
                lin.factor().expect("regular");
                assert_eq!(lin.active, Active::Woodbury, "n = {n}");
                let mut reference = LinearSolver::dense(&dense);
                write(&mut reference, &dense, &g);
                reference.factor().expect("regular");
                let b: Vec<f64> = (0..n).map(|_| rng.next()).collect();
                let (mut x, mut x_dense) = (b.clone(), b.clone());
                lin.solve_in_place(&mut x);
                reference.solve_in_place(&mut x_dense);
                let difference = relative_difference(&x, &x_dense);
                assert!(difference < 1e-12, "n = {n}: {difference:e}");
            }
        }
    }

    #[test]
    fn singular_s_with_a_regular_sum_falls_back_to_the_whole_lu() {
        // S = diag(0, 1, 1, 1) is singular; U Wᵀ = e₀ e₀ᵀ makes G = I regular. G's pattern is
        // the diagonal, so the whole LU is a sparse one.
        let n = 4;
        let diagonal = Pattern::from_entries(n, (0..n).map(|i| (i, i))).expect("in range");
        let structure = LowRank {
            pattern: diagonal.clone(),
            rank: 1,
        };
        let mut lin = LowRankLu::new(&diagonal, &structure).expect("a usable pattern");
        {
            let mut parts = lin.split_mut();
            parts.s.copy_from_slice(&[0.0, 1.0, 1.0, 1.0]);
            parts.u[(0, 0)] = 1.0;
            parts.w[(0, 0)] = 1.0;
        }
        lin.factor().expect("G is regular");
        assert_eq!((lin.active, lin.dense_fallbacks()), (Active::Whole, 1));
        let mut x = [1.0, 2.0, 3.0, 4.0];
        lin.solve_in_place(&mut x);
        assert_eq!(x, [1.0, 2.0, 3.0, 4.0]);
    }

    #[test]
    fn a_whole_matrix_is_factorised_whole() {
        // Written through values_mut (as the initial-value iteration does), G is used whole,
        // even though the last factorisation was a split.
        let n = 5;
        let structure = LowRank {
            pattern: tridiagonal(n),
            rank: 2,
        };
        let dense = Pattern::dense(n);
        let mut lin = LowRankLu::new(&dense, &structure).expect("a usable pattern");
        let mut rng = Uniform(3);
        write_split(&mut lin, 2, 4.0, &mut rng);
        lin.factor().expect("regular");
        assert_eq!(lin.active, Active::Woodbury);
        let g = Mat::from_fn(n, n, |i, j| if j == (i + 1) % n { 2.0 } else { 0.0 });
        for ((i, j), v) in dense.entries().zip(lin.values_mut()) {
            *v = g[(i, j)];
        }
        lin.factor().expect("a permutation matrix times 2");
        assert_eq!(lin.active, Active::Whole);
        let mut x = [2.0, 4.0, 6.0, 8.0, 10.0];
        lin.solve_in_place(&mut x);
        // x_{i+1} = b_i / 2.
        assert_eq!(x, [5.0, 1.0, 2.0, 3.0, 4.0]);
    }

    #[test]
    fn a_split_outside_the_pattern_of_g_is_refused() {
        let structure = LowRank {
            pattern: tridiagonal(4),
            rank: 1,
        };
        let diagonal = Pattern::from_entries(4, (0..4).map(|i| (i, i))).expect("in range");
        assert!(LowRankLu::new(&diagonal, &structure).is_none());
    }
}
