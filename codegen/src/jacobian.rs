//! The symbolic Jacobians of a system: ∂F/∂y, ∂F/∂y′ and the iteration matrix
//! G = ∂F/∂y + c_j·∂F/∂y′, as expressions in (a copy of) the system's pool.
//!
//! Both the generator and the interpreter take their derivatives from here, so that the two
//! evaluate the very same expressions. Every entry is a structural derivative (`ExprPool::diff`)
//! of a residual component with respect to one state symbol; nothing is approximated by finite
//! differences. This module knows nothing of Rust syntax or of evaluation.

use std::collections::{BTreeSet, HashMap};

use model_dsl::expr::{ExprId, ExprPool, SymId};
use model_dsl::mechanics::System;

/// One structurally non-zero entry of a Jacobian.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Entry {
    pub(crate) row: usize,
    pub(crate) col: usize,
    pub(crate) expr: ExprId,
}

/// The derivatives of a system's residual, with the pool that holds them.
#[derive(Clone, Debug)]
pub(crate) struct Jacobians {
    /// The system's pool, extended with the derivative expressions and the symbol `c_j`.
    pub(crate) pool: ExprPool,
    /// The symbol standing for the coefficient c_j in [`Jacobians::iteration`].
    pub(crate) c_j: SymId,
    /// The non-zero entries of ∂F/∂y, column by column, rows ascending.
    pub(crate) dfdy: Vec<Entry>,
    /// The non-zero entries of ∂F/∂y′, column by column, rows ascending.
    pub(crate) dfdyp: Vec<Entry>,
    /// The entries of G = ∂F/∂y + c_j·∂F/∂y′ on the union of both patterns, column by column,
    /// rows ascending: entry k is value k of the model's pattern (compressed sparse columns).
    pub(crate) iteration: Vec<Entry>,
}

impl Jacobians {
    /// Differentiates every residual component of `system` with respect to the state values
    /// and rates it mentions (a component is not differentiated with respect to a symbol it
    /// does not contain, so the work grows with the entries, not with n²).
    pub(crate) fn new(system: &System) -> Jacobians {
        let mut pool = system.pool.clone();
        let c_j = pool.new_symbol("c_j");
        let c_j_expr = pool.sym(c_j);
        let mut state_of: HashMap<SymId, (usize, bool)> = HashMap::new();
        for (col, state) in system.states.iter().enumerate() {
            state_of.insert(state.y, (col, false));
            state_of.insert(state.yp, (col, true));
        }
        let mut dfdy = Vec::new();
        let mut dfdyp = Vec::new();
        let mut iteration = Vec::new();
        for (row, equation) in system.equations.iter().enumerate() {
            let cols: BTreeSet<usize> = pool
                .free_symbols(equation.residual)
                .into_iter()
                .filter_map(|s| state_of.get(&s).map(|&(col, _)| col))
                .collect();
            for col in cols {
                let state = &system.states[col];
                let d_y = pool.diff(equation.residual, state.y);
                let d_yp = pool.diff(equation.residual, state.yp);
                if !pool.is_zero(d_y) {
                    dfdy.push(Entry {
                        row,
                        col,
                        expr: d_y,
                    });
                }
                if !pool.is_zero(d_yp) {
                    dfdyp.push(Entry {
                        row,
                        col,
                        expr: d_yp,
                    });
                }
                if !pool.is_zero(d_y) || !pool.is_zero(d_yp) {
                    let scaled = pool.mul(c_j_expr, d_yp);
                    let g = pool.add(d_y, scaled);
                    iteration.push(Entry { row, col, expr: g });
                }
            }
        }
        for list in [&mut dfdy, &mut dfdyp, &mut iteration] {
            list.sort_by_key(|e| (e.col, e.row));
        }
        Jacobians {
            pool,
            c_j,
            dfdy,
            dfdyp,
            iteration,
        }
    }

    /// The union pattern of ∂F/∂y and ∂F/∂y′ in compressed sparse columns: the column pointers
    /// (n + 1 offsets) and the row of every entry.
    pub(crate) fn pattern(&self, n: usize) -> (Vec<usize>, Vec<usize>) {
        compressed_columns(n, self.iteration.iter().map(|e| (e.row, e.col)))
    }

    /// The position of entry (row, col) in the pattern's order; `None` outside the pattern.
    pub(crate) fn position(&self, row: usize, col: usize) -> Option<usize> {
        self.iteration
            .binary_search_by_key(&(col, row), |e| (e.col, e.row))
            .ok()
    }
}

/// The compressed-sparse-column arrays of (row, column) entries given column by column, rows
/// ascending.
pub(crate) fn compressed_columns(
    n: usize,
    entries: impl Iterator<Item = (usize, usize)>,
) -> (Vec<usize>, Vec<usize>) {
    let mut col_ptr = vec![0; n + 1];
    let mut rows = Vec::new();
    for (row, col) in entries {
        col_ptr[col + 1] += 1;
        rows.push(row);
    }
    for col in 0..n {
        col_ptr[col + 1] += col_ptr[col];
    }
    (col_ptr, rows)
}
