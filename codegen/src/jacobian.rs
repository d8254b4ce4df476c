//! The symbolic Jacobians of a system: ∂F/∂y, ∂F/∂y′ and the iteration matrix
//! G = ∂F/∂y + c_j·∂F/∂y′, as expressions in (a copy of) the system's pool.
//!
//! Both the generator and the interpreter take their derivatives from here, so that the two
//! evaluate the very same expressions. Every entry is a structural derivative (`ExprPool::diff`)
//! of a residual component with respect to one state symbol; nothing is approximated by finite
//! differences. This module knows nothing of Rust syntax or of evaluation.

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
    /// The non-zero entries of ∂F/∂y, row-major.
    pub(crate) dfdy: Vec<Entry>,
    /// The non-zero entries of ∂F/∂y′, row-major.
    pub(crate) dfdyp: Vec<Entry>,
    /// The entries of G = ∂F/∂y + c_j·∂F/∂y′ on the union of both patterns, row-major.
    pub(crate) iteration: Vec<Entry>,
}

impl Jacobians {
    /// Differentiates every residual component of `system` with respect to every state's
    /// value and rate symbol.
    pub(crate) fn new(system: &System) -> Jacobians {
        let mut pool = system.pool.clone();
        let c_j = pool.new_symbol("c_j");
        let c_j_expr = pool.sym(c_j);
        let mut dfdy = Vec::new();
        let mut dfdyp = Vec::new();
        let mut iteration = Vec::new();
        for (row, equation) in system.equations.iter().enumerate() {
            for (col, state) in system.states.iter().enumerate() {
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
        Jacobians {
            pool,
            c_j,
            dfdy,
            dfdyp,
            iteration,
        }
    }

    /// The union pattern of ∂F/∂y and ∂F/∂y′ as (row, column), row-major.
    pub(crate) fn pattern(&self) -> Vec<(usize, usize)> {
        self.iteration.iter().map(|e| (e.row, e.col)).collect()
    }
}
