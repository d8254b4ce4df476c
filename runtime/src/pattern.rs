//! The structure of a sparse square matrix: [`Pattern`], in compressed sparse column form, and
//! the two things the solver computes from it once — a column colouring for difference
//! quotients ([`Colouring`], Curtis, Powell & Reid), the block triangular form
//! (`Pattern::block_triangular`, Tarjan) and an upper bound on the fill of an LU with partial
//! pivoting (`Pattern::lu_fill_structure`, George & Ng).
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

    /// The structure of R, the symbolic Cholesky factor of (AQ)ᵀ(AQ) for the symmetric column
    /// ordering `position` (`position[col]` the elimination step of column `col`): for every
    /// step k the later steps of column k of Rᵀ, ascending. Whatever rows partial pivoting
    /// picks, L lies within Rᵀ and U within R (George & Ng, "Symbolic factorization for
    /// sparse Gaussian elimination with partial pivoting", SIAM J. Sci. Stat. Comput. 8(6),
    /// 1987), so nnz(R) (counting the diagonal) bounds each factor's size, and nnz(R) /
    /// (n(n + 1)/2) near 1 means an LU would do dense work through sparse data structures.
    ///
    /// `None` as soon as more than `limit` entries of R (or of (AQ)ᵀ(AQ) below its diagonal,
    /// which R contains) are found, so that a dense pattern costs no more than the limit. Work
    /// O(Σᵢ rᵢ² + nnz(R)·d) otherwise, with rᵢ the entries of row i and d the longest column
    /// of R; memory O(nnz(R)).
    pub(crate) fn lu_fill_structure(
        &self,
        position: &[usize],
        limit: usize,
    ) -> Option<(usize, Vec<Vec<usize>>)> {
        let n = self.n;
        // B = (AQ)ᵀ(AQ) in positions: a and b are linked when some row holds both. Only the
        // entries below the diagonal of B are kept, column by column.
        let mut b_lower: Vec<Vec<usize>> = vec![Vec::new(); n];
        let mut b_entries = 0_usize;
        for cols in self.rows() {
            let r = cols.len();
            b_entries = b_entries.saturating_add(r * r.saturating_sub(1) / 2);
            if b_entries > limit.saturating_mul(2) {
                return None;
            }
            let mut positions: Vec<usize> = cols.iter().map(|&c| position[c]).collect();
            positions.sort_unstable();
            for (i, &a) in positions.iter().enumerate() {
                b_lower[a].extend_from_slice(&positions[i + 1..]);
            }
        }
        // Symbolic Cholesky by the elimination tree: the structure of column k of R is that
        // of B's column k merged with the structures of its children, less k itself; its
        // parent is its first entry below k. Children are formed before their parent (a
        // parent's position is larger).
        let mut columns: Vec<Vec<usize>> = vec![Vec::new(); n];
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
        let mut nnz = 0_usize;
        let mut mark = vec![usize::MAX; n];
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
            if nnz > limit {
                return None;
            }
            if let Some(&parent) = structure.first() {
                children[parent].push(k);
            }
            columns[k] = structure;
        }
        Some((nnz, columns))
    }
}

/// A symmetric permutation of a matrix with a zero-free diagonal to block lower triangular
/// form: position p holds row and column `order[p]`, and the diagonal blocks are the position
/// ranges `blocks[b] .. blocks[b + 1]`. Every entry (i, j) lies in a diagonal block or left of
/// it (block(j) < block(i)), so a system is solved block by block in order and only the
/// diagonal blocks are ever factorised — the off-diagonal part, a dense row of an integral
/// state such as the supplied work, never fills (Duff & Reid, "An implementation of Tarjan's
/// algorithm for the block triangularization of a matrix", ACM TOMS 4(2), 1978; KLU does the
/// same, Davis & Palamadai Natarajan, ACM TOMS 37(3), 2010).
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct BlockTriangular {
    /// The original index at every position.
    pub(crate) order: Vec<usize>,
    /// The block boundaries in positions (length blocks + 1, from 0 to n).
    pub(crate) blocks: Vec<usize>,
}

impl Pattern {
    /// The block triangular form of this pattern (the strongly connected components of its
    /// graph, row i → column j for every entry, by Tarjan's algorithm, iteratively so that a
    /// long chain cannot exhaust the stack), or `None` when the diagonal is not zero-free
    /// (then the diagonal is not a transversal and the blocks would not be square and
    /// nonsingular). O(n + nnz).
    pub(crate) fn block_triangular(&self) -> Option<BlockTriangular> {
        let n = self.n;
        if (0..n).any(|i| self.position(i, i).is_none()) {
            return None;
        }
        // Row i's neighbours are the columns of its entries: the transposed structure.
        let mut row_ptr = vec![0_usize; n + 1];
        for &row in &self.row_idx {
            row_ptr[row + 1] += 1;
        }
        for i in 0..n {
            row_ptr[i + 1] += row_ptr[i];
        }
        let mut cols = vec![0_usize; self.nnz()];
        let mut fill = row_ptr.clone();
        for (row, col) in self.entries() {
            cols[fill[row]] = col;
            fill[row] += 1;
        }
        const UNSEEN: usize = usize::MAX;
        let mut index = vec![UNSEEN; n];
        let mut low = vec![0_usize; n];
        let mut on_stack = vec![false; n];
        let mut stack: Vec<usize> = Vec::new();
        // The depth-first path: (node, next neighbour to visit).
        let mut path: Vec<(usize, usize)> = Vec::new();
        let mut order = Vec::with_capacity(n);
        let mut blocks = vec![0_usize];
        let mut counter = 0;
        for root in 0..n {
            if index[root] != UNSEEN {
                continue;
            }
            path.push((root, row_ptr[root]));
            index[root] = counter;
            low[root] = counter;
            counter += 1;
            stack.push(root);
            on_stack[root] = true;
            while let Some(top) = path.last_mut() {
                let v = top.0;
                if top.1 < row_ptr[v + 1] {
                    let w = cols[top.1];
                    top.1 += 1;
                    if index[w] == UNSEEN {
                        index[w] = counter;
                        low[w] = counter;
                        counter += 1;
                        stack.push(w);
                        on_stack[w] = true;
                        path.push((w, row_ptr[w]));
                    } else if on_stack[w] {
                        low[v] = low[v].min(index[w]);
                    }
                    continue;
                }
                path.pop();
                if let Some(&(parent, _)) = path.last() {
                    low[parent] = low[parent].min(low[v]);
                }
                if low[v] == index[v] {
                    // v is the root of a component: everything above it on the stack. Its
                    // members keep their original order inside the block.
                    let start = order.len();
                    while let Some(w) = stack.pop() {
                        on_stack[w] = false;
                        order.push(w);
                        if w == v {
                            break;
                        }
                    }
                    order[start..].sort_unstable();
                    blocks.push(order.len());
                }
            }
        }
        Some(BlockTriangular { order, blocks })
    }

    /// The pattern of the principal submatrix of the given original indices (ascending), in
    /// their local numbering, and for each of its entries the position of the entry in this
    /// pattern's value order.
    pub(crate) fn principal(&self, indices: &[usize]) -> (Pattern, Vec<usize>) {
        let mut local = std::collections::HashMap::with_capacity(indices.len());
        for (k, &i) in indices.iter().enumerate() {
            local.insert(i, k);
        }
        let m = indices.len();
        let mut col_ptr = Vec::with_capacity(m + 1);
        col_ptr.push(0);
        let mut rows = Vec::new();
        let mut from = Vec::new();
        for &col in indices {
            let start = self.col_ptr[col];
            let mut column: Vec<(usize, usize)> = self
                .rows_of(col)
                .iter()
                .enumerate()
                .filter_map(|(k, row)| local.get(row).map(|&r| (r, start + k)))
                .collect();
            column.sort_unstable();
            for (r, k) in column {
                rows.push(r);
                from.push(k);
            }
            col_ptr.push(rows.len());
        }
        (
            Pattern {
                n: m,
                col_ptr,
                row_idx: rows,
            },
            from,
        )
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

    /// Checks that `btf` is a valid block lower triangular form of `pattern`.
    fn assert_block_lower(pattern: &Pattern, btf: &BlockTriangular) {
        let n = pattern.n();
        let mut sorted = btf.order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..n).collect::<Vec<_>>(), "a permutation");
        let mut block_of = vec![0; n];
        for b in 0..btf.blocks.len() - 1 {
            for p in btf.blocks[b]..btf.blocks[b + 1] {
                block_of[btf.order[p]] = b;
            }
        }
        for (row, col) in pattern.entries() {
            assert!(
                block_of[col] <= block_of[row],
                "entry ({row}, {col}) above the diagonal blocks"
            );
        }
    }

    #[test]
    fn a_dense_integral_row_becomes_its_own_block_and_cycles_stay_together() {
        // A tridiagonal system of 6 plus a last row reaching every column and only its own
        // diagonal in its column (the supplied work of the energy audit): two blocks, the
        // tridiagonal one first.
        let n = 7;
        let entries = (0..6)
            .flat_map(|i: usize| (i.saturating_sub(1)..(i + 2).min(6)).map(move |j| (i, j)))
            .chain((0..7).map(|j| (6, j)));
        let pattern = Pattern::from_entries(n, entries).unwrap();
        let btf = pattern.block_triangular().expect("zero-free diagonal");
        assert_block_lower(&pattern, &btf);
        assert_eq!(btf.blocks, [0, 6, 7]);
        assert_eq!(btf.order[6], 6);
        // A lower triangular matrix: every index its own block, dependencies first.
        let lower =
            Pattern::from_entries(5, (0..5).flat_map(|i| (0..=i).map(move |j| (i, j)))).unwrap();
        let btf = lower.block_triangular().unwrap();
        assert_block_lower(&lower, &btf);
        assert_eq!(btf.blocks.len(), 6);
        // Upper triangular: the same, in the opposite order.
        let upper =
            Pattern::from_entries(5, (0..5).flat_map(|i| (i..5).map(move |j| (i, j)))).unwrap();
        let btf = upper.block_triangular().unwrap();
        assert_block_lower(&upper, &btf);
        assert_eq!(btf.order, [4, 3, 2, 1, 0]);
        // A zero on the diagonal: no form.
        assert!(
            Pattern::from_entries(2, [(0, 1), (1, 0)])
                .unwrap()
                .block_triangular()
                .is_none()
        );
        // A long chain does not exhaust the stack.
        let long = Pattern::from_entries(
            200_000,
            (0..200_000).flat_map(|i: usize| [(i, i), (i, i.saturating_sub(1))]),
        )
        .unwrap();
        let btf = long.block_triangular().unwrap();
        assert_eq!(btf.blocks.len(), 200_001);
        assert_eq!(btf.order[..3], [0, 1, 2]);
    }

    #[test]
    fn principal_submatrices_keep_their_entries_positions() {
        let pattern =
            Pattern::from_entries(4, [(0, 0), (2, 0), (1, 1), (3, 1), (2, 2), (0, 3), (3, 3)])
                .unwrap();
        let (sub, from) = pattern.principal(&[0, 2, 3]);
        assert_eq!(
            sub,
            Pattern::from_entries(3, [(0, 0), (1, 0), (1, 1), (0, 2), (2, 2)]).unwrap()
        );
        assert_eq!(from, [0, 1, 4, 5, 6]);
    }

    #[test]
    fn fill_bound_of_diagonal_tridiagonal_and_full_patterns() {
        let n = 50;
        let identity: Vec<usize> = (0..n).collect();
        let triangle = (n * (n + 1) / 2) as f64;
        let bound = |p: &Pattern| {
            let (nnz, _) = p
                .lu_fill_structure(&identity, usize::MAX)
                .expect("no limit");
            nnz as f64 / triangle
        };
        let diagonal = bound(&band(n, 0));
        assert!((diagonal - n as f64 / triangle).abs() < 1e-12, "{diagonal}");
        let full = bound(&Pattern::dense(n));
        assert!((full - 1.0).abs() < 1e-12, "{full}");
        // A tridiagonal A: AᵀA is pentadiagonal, and its Cholesky factor has two entries
        // below the diagonal per column (fewer in the last two).
        let tridiagonal = bound(&band(n, 1));
        let expected = (n + 2 * (n - 2) + 1) as f64 / triangle;
        assert!(
            (tridiagonal - expected).abs() < 1e-12,
            "{tridiagonal} against {expected}"
        );
        // A limit stops the analysis of a dense pattern early.
        assert!(
            Pattern::dense(n)
                .lu_fill_structure(&identity, 100)
                .is_none()
        );
        assert!(band(n, 1).lu_fill_structure(&identity, 3 * n).is_some());
    }
}
