//! The structure of a sparse square matrix: [`Pattern`], in compressed sparse column form, and
//! the two things the solver computes from it once — a column colouring for difference
//! quotients ([`Colouring`], Curtis, Powell & Reid) and an upper bound on the fill of an LU
//! with partial pivoting (`Pattern::lu_fill_bound`, George & Ng).
//!
//! Everything here is O(nnz) or O(Σ rowᵢ²) in work and O(nnz) in memory, never O(n²), so that
//! a model of ten thousand states with three entries per column costs what its entries cost.

use std::fmt;

/// The structural non-zeros of an n × n matrix in compressed sparse column (CSC) form: the
/// entries of column j are the rows `row_idx[col_ptr[j] .. col_ptr[j + 1]]`, ascending and
/// without duplicates.
///
/// A model's iteration matrix G = ∂F/∂y + c_j ∂F/∂y′ is exchanged as a pattern (given once)
/// and a slice of values in the pattern's order (see [`crate::Jacobian`]): value k belongs to
/// row `row_idx[k]` of the column whose range holds k.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pattern {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
}

/// Why a [`Pattern`] could not be built.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PatternError {
    /// An entry lies outside the n × n matrix.
    OutOfRange {
        /// The entry's row.
        row: usize,
        /// The entry's column.
        col: usize,
        /// The dimension.
        n: usize,
    },
    /// The column pointers are not n + 1 non-decreasing offsets from 0 to the number of rows.
    ColumnPointers,
    /// The rows of a column are not strictly ascending.
    Unsorted {
        /// The column.
        col: usize,
    },
}

impl fmt::Display for PatternError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::OutOfRange { row, col, n } => {
                write!(f, "entry ({row}, {col}) lies outside the {n} × {n} matrix")
            }
            Self::ColumnPointers => f.write_str("the column pointers are not valid offsets"),
            Self::Unsorted { col } => {
                write!(f, "the rows of column {col} are not strictly ascending")
            }
        }
    }
}

impl std::error::Error for PatternError {}

impl Pattern {
    /// The pattern with the given CSC arrays, checked.
    ///
    /// # Errors
    /// Column pointers that are not n + 1 non-decreasing offsets ending at `row_idx.len()`, a
    /// row out of range, or rows of a column that are not strictly ascending.
    pub fn new(n: usize, col_ptr: Vec<usize>, row_idx: Vec<usize>) -> Result<Self, PatternError> {
        if col_ptr.len() != n + 1
            || col_ptr[0] != 0
            || col_ptr[n] != row_idx.len()
            || col_ptr.windows(2).any(|w| w[0] > w[1])
        {
            return Err(PatternError::ColumnPointers);
        }
        for col in 0..n {
            let rows = &row_idx[col_ptr[col]..col_ptr[col + 1]];
            if let Some(&row) = rows.iter().find(|&&r| r >= n) {
                return Err(PatternError::OutOfRange { row, col, n });
            }
            if rows.windows(2).any(|w| w[0] >= w[1]) {
                return Err(PatternError::Unsorted { col });
            }
        }
        Ok(Self {
            n,
            col_ptr,
            row_idx,
        })
    }

    /// The pattern of the given (row, column) entries, in any order; duplicates are merged.
    ///
    /// # Errors
    /// An entry outside the n × n matrix.
    pub fn from_entries(
        n: usize,
        entries: impl IntoIterator<Item = (usize, usize)>,
    ) -> Result<Self, PatternError> {
        let mut by_col: Vec<(usize, usize)> = Vec::new();
        for (row, col) in entries {
            if row >= n || col >= n {
                return Err(PatternError::OutOfRange { row, col, n });
            }
            by_col.push((col, row));
        }
        by_col.sort_unstable();
        by_col.dedup();
        let mut col_ptr = vec![0_usize; n + 1];
        for &(col, _) in &by_col {
            col_ptr[col + 1] += 1;
        }
        for col in 0..n {
            col_ptr[col + 1] += col_ptr[col];
        }
        Ok(Self {
            n,
            col_ptr,
            row_idx: by_col.into_iter().map(|(_, row)| row).collect(),
        })
    }

    /// Every entry of an n × n matrix (values in column-major order).
    pub fn dense(n: usize) -> Self {
        Self {
            n,
            col_ptr: (0..=n).map(|col| col * n).collect(),
            row_idx: (0..n * n).map(|k| k % n).collect(),
        }
    }

    /// The dimension n.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The number of entries.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// The column pointers (length n + 1).
    pub fn col_ptr(&self) -> &[usize] {
        &self.col_ptr
    }

    /// The row of every entry, column by column (length nnz).
    pub fn row_idx(&self) -> &[usize] {
        &self.row_idx
    }

    /// The rows of column `col`, ascending.
    pub fn rows_of(&self, col: usize) -> &[usize] {
        &self.row_idx[self.col_ptr[col]..self.col_ptr[col + 1]]
    }

    /// The position of entry (row, col) in the value order, if it is in the pattern.
    pub fn position(&self, row: usize, col: usize) -> Option<usize> {
        let start = self.col_ptr[col];
        self.rows_of(col)
            .binary_search(&row)
            .ok()
            .map(|k| start + k)
    }

    /// The entries (row, column) in value order.
    pub fn entries(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        (0..self.n).flat_map(move |col| self.rows_of(col).iter().map(move |&row| (row, col)))
    }

    /// Whether every entry of the matrix is in the pattern.
    pub fn is_dense(&self) -> bool {
        self.nnz() == self.n * self.n
    }

    /// This pattern with the whole diagonal added.
    pub fn with_diagonal(&self) -> Self {
        if (0..self.n).all(|col| self.position(col, col).is_some()) {
            return self.clone();
        }
        Self::from_entries(self.n, self.entries().chain((0..self.n).map(|i| (i, i))))
            .expect("entries of a valid pattern")
    }

    /// For every entry of `self`, its position in `wider`, a pattern that contains it (as the
    /// pattern with the diagonal added); `None` when an entry is missing from `wider`.
    pub fn positions_in(&self, wider: &Pattern) -> Option<Vec<usize>> {
        if wider.n != self.n {
            return None;
        }
        self.entries()
            .map(|(row, col)| wider.position(row, col))
            .collect()
    }

    /// The columns of every row (the transposed structure), ascending.
    fn rows(&self) -> Vec<Vec<usize>> {
        let mut rows = vec![Vec::new(); self.n];
        for (row, col) in self.entries() {
            rows[row].push(col);
        }
        rows
    }

    /// An upper bound on the fraction of the triangle that the factors of an LU with partial
    /// pivoting of any matrix of this pattern fill, after the symmetric column ordering
    /// `position` (`position[col]` the elimination step of column `col`): nnz(R) /
    /// (n(n + 1)/2) for R the symbolic Cholesky factor of (AQ)ᵀ(AQ). Whatever rows partial
    /// pivoting picks, L lies within Rᵀ and U within R (George & Ng, "Symbolic factorization
    /// for sparse Gaussian elimination with partial pivoting", SIAM J. Sci. Stat. Comput.
    /// 8(6), 1987); so a bound near 1 means a sparse LU would do dense work through sparse
    /// data structures. Also returns the structure of R, column by column (rows ascending, in
    /// elimination positions), which sizes the factors' storage.
    ///
    /// Work O(Σᵢ rᵢ² + nnz(R)·d) with rᵢ the entries of row i and d the longest column of R;
    /// memory O(nnz(R)).
    pub(crate) fn lu_fill_bound(&self, position: &[usize]) -> (f64, Vec<Vec<usize>>) {
        let n = self.n;
        // B = (AQ)ᵀ(AQ) in positions: a and b are linked when some row holds both. Only the
        // entries below the diagonal of B are kept, column by column.
        let mut b_lower: Vec<Vec<usize>> = vec![Vec::new(); n];
        for cols in self.rows() {
            let mut positions: Vec<usize> = cols.iter().map(|&c| position[c]).collect();
            positions.sort_unstable();
            for (i, &a) in positions.iter().enumerate() {
                b_lower[a].extend_from_slice(&positions[i + 1..]);
            }
        }
        // Symbolic Cholesky by the elimination tree: the structure of column k of R is that
        // of B's column k merged with the structures of its children, less k itself; its
        // parent is its first entry below k.
        let mut columns: Vec<Vec<usize>> = vec![Vec::new(); n];
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
        let mut nnz = 0_usize;
        let mut mark = vec![usize::MAX; n];
        // Children are formed before their parent (a parent's position is larger).
        for k in 0..n {
            let mut structure = std::mem::take(&mut b_lower[k]);
            for &child in &children[k] {
                structure.extend(columns[child].iter().copied().filter(|&r| r > k));
            }
            structure.retain(|&r| {
                let fresh = mark[r] != k;
                mark[r] = k;
                fresh
            });
            structure.sort_unstable();
            nnz += 1 + structure.len();
            if let Some(&parent) = structure.first() {
                children[parent].push(k);
            }
            columns[k] = structure;
        }
        (nnz as f64 / (n * (n + 1) / 2).max(1) as f64, columns)
    }
}

/// A partition of the columns of a pattern into groups of structurally orthogonal columns (no
/// two columns of a group have an entry in the same row), so that one residual evaluation with
/// all columns of a group perturbed gives all of their difference quotients (Curtis, Powell &
/// Reid, "On the estimation of sparse Jacobian matrices", J. Inst. Math. Appl. 13, 1974).
///
/// The columns are coloured greedily in the largest-first order (Welsh & Powell), which for a
/// band of half-width w gives at most 2w + 1 groups and for a dense column one group per
/// column, never more groups than columns.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Colouring {
    /// The columns of every group, ascending.
    groups: Vec<Vec<usize>>,
}

impl Colouring {
    /// The greedy colouring of `pattern`'s columns.
    pub fn of(pattern: &Pattern) -> Self {
        let n = pattern.n();
        let rows = pattern.rows();
        let mut order: Vec<usize> = (0..n).collect();
        // Largest first: the columns with the most neighbours are the hardest to place.
        let degree = |col: usize| -> usize {
            pattern
                .rows_of(col)
                .iter()
                .map(|&row| rows[row].len())
                .sum()
        };
        let degrees: Vec<usize> = (0..n).map(degree).collect();
        order.sort_by_key(|&col| (std::cmp::Reverse(degrees[col]), col));
        let mut colour = vec![usize::MAX; n];
        // forbidden[c] == col: colour c is taken by a neighbour of col.
        let mut forbidden: Vec<usize> = Vec::new();
        let mut groups: Vec<Vec<usize>> = Vec::new();
        for &col in &order {
            for &row in pattern.rows_of(col) {
                for &other in &rows[row] {
                    let c = colour[other];
                    if c != usize::MAX {
                        forbidden[c] = col;
                    }
                }
            }
            let c = (0..groups.len())
                .find(|&c| forbidden[c] != col)
                .unwrap_or_else(|| {
                    groups.push(Vec::new());
                    forbidden.push(usize::MAX);
                    groups.len() - 1
                });
            colour[col] = c;
            groups[c].push(col);
        }
        for group in &mut groups {
            group.sort_unstable();
        }
        Self { groups }
    }

    /// Every column alone (for a dense or unknown pattern; O(n), whereas colouring a dense
    /// pattern costs O(n³)).
    pub fn singletons(n: usize) -> Self {
        Self {
            groups: (0..n).map(|col| vec![col]).collect(),
        }
    }

    /// The groups of columns.
    pub fn groups(&self) -> &[Vec<usize>] {
        &self.groups
    }

    /// The number of groups: the residual evaluations one difference-quotient matrix costs.
    pub fn len(&self) -> usize {
        self.groups.len()
    }

    /// Whether there are no groups (a 0 × 0 pattern).
    pub fn is_empty(&self) -> bool {
        self.groups.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn band(n: usize, w: usize) -> Pattern {
        Pattern::from_entries(
            n,
            (0..n).flat_map(|i| (i.saturating_sub(w)..(i + w + 1).min(n)).map(move |j| (i, j))),
        )
        .expect("in range")
    }

    #[test]
    fn patterns_are_checked_and_ordered_by_column() {
        let p = Pattern::from_entries(3, [(2, 0), (0, 0), (1, 2), (0, 0)]).expect("valid");
        assert_eq!(p.col_ptr(), [0, 2, 2, 3]);
        assert_eq!(p.row_idx(), [0, 2, 1]);
        assert_eq!(p.position(2, 0), Some(1));
        assert_eq!(p.position(1, 1), None);
        assert_eq!(p.entries().collect::<Vec<_>>(), [(0, 0), (2, 0), (1, 2)]);
        assert_eq!(
            Pattern::from_entries(2, [(0, 2)]),
            Err(PatternError::OutOfRange {
                row: 0,
                col: 2,
                n: 2
            })
        );
        assert_eq!(
            Pattern::new(2, vec![0, 2, 2], vec![1, 0]),
            Err(PatternError::Unsorted { col: 0 })
        );
        assert_eq!(
            Pattern::new(2, vec![0, 3, 2], vec![0, 1]),
            Err(PatternError::ColumnPointers)
        );
        let d = p.with_diagonal();
        assert_eq!(d.nnz(), 5);
        assert_eq!(
            p.positions_in(&d).expect("contained"),
            [
                d.position(0, 0).unwrap(),
                d.position(2, 0).unwrap(),
                d.position(1, 2).unwrap()
            ]
        );
        assert!(Pattern::dense(4).is_dense());
        assert_eq!(
            Pattern::dense(4),
            Pattern::from_entries(4, (0..16).map(|k| (k % 4, k / 4))).unwrap()
        );
    }

    /// A colouring is valid when no row is hit twice within a group and every column is in
    /// exactly one group.
    fn assert_valid(pattern: &Pattern, colouring: &Colouring) {
        let n = pattern.n();
        let mut seen = vec![0; n];
        for group in colouring.groups() {
            let mut hit = vec![false; n];
            for &col in group {
                seen[col] += 1;
                for &row in pattern.rows_of(col) {
                    assert!(!hit[row], "row {row} twice in group {group:?}");
                    hit[row] = true;
                }
            }
        }
        assert!(seen.iter().all(|&s| s == 1), "{seen:?}");
    }

    #[test]
    fn colourings_are_valid_and_small_for_bands() {
        for (n, w) in [(1, 0), (10, 0), (10, 1), (50, 1), (50, 2), (200, 3)] {
            let p = band(n, w);
            let colouring = Colouring::of(&p);
            assert_valid(&p, &colouring);
            assert!(
                colouring.len() <= (2 * w + 1).min(n),
                "n {n} w {w}: {}",
                colouring.len()
            );
        }
        let dense = Pattern::dense(7);
        let colouring = Colouring::of(&dense);
        assert_valid(&dense, &colouring);
        assert_eq!(colouring.len(), 7);
        // An arrow (first row and column full, a diagonal): the full column alone, the rest
        // cannot share with it but share with each other only if their rows differ — row 0
        // is in every column, so every column needs its own group.
        let arrow =
            Pattern::from_entries(6, (0..6).flat_map(|i| [(0, i), (i, 0), (i, i)])).unwrap();
        let colouring = Colouring::of(&arrow);
        assert_valid(&arrow, &colouring);
        assert_eq!(colouring.len(), 6);
        // Without the full row the diagonal columns share one group beside the full column.
        let column = Pattern::from_entries(6, (0..6).flat_map(|i| [(i, 0), (i, i)])).unwrap();
        let colouring = Colouring::of(&column);
        assert_valid(&column, &colouring);
        assert_eq!(colouring.len(), 2);
    }

    #[test]
    fn fill_bound_of_diagonal_tridiagonal_and_full_patterns() {
        let n = 50;
        let identity: Vec<usize> = (0..n).collect();
        let triangle = (n * (n + 1) / 2) as f64;
        let (diagonal, _) = band(n, 0).lu_fill_bound(&identity);
        assert!((diagonal - n as f64 / triangle).abs() < 1e-12, "{diagonal}");
        let (full, _) = Pattern::dense(n).lu_fill_bound(&identity);
        assert!((full - 1.0).abs() < 1e-12, "{full}");
        // A tridiagonal A: AᵀA is pentadiagonal, and its Cholesky factor has two entries
        // below the diagonal per column (fewer in the last two).
        let (tridiagonal, _) = band(n, 1).lu_fill_bound(&identity);
        let expected = (n + 2 * (n - 2) + 1) as f64 / triangle;
        assert!(
            (tridiagonal - expected).abs() < 1e-12,
            "{tridiagonal} against {expected}"
        );
    }
}
