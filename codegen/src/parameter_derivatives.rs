//! The derivatives with respect to the parameters and the inputs: ∂F/∂(p, u), ∂y₀/∂p, and the
//! outputs' ∂g/∂y, ∂g/∂y′ and ∂g/∂(p, u) — what forward sensitivities and the B, C and D of a
//! linearisation are made of (`runtime::ParameterJacobian`).
//!
//! Columns are numbered as the runtime numbers them: the parameters in declaration order,
//! then the inputs. A parameter's derivative is the total one: the residual is an expression
//! of the parameters with every derived quantity and every input's value u₀(t, p) inlined,
//! so `ExprPool::diff` with respect to the parameter's symbol sees all of its paths. An
//! input's derivatives come from the system (`System::inputs`, taken by the derivation before
//! the perturbation δu was set to zero). Every entry is structural: an expression is
//! differentiated only with respect to the symbols it contains, and zero entries are left out.

use std::collections::BTreeSet;

use model_dsl::expr::{ExprId, ExprPool, SymId};
use model_dsl::mechanics::System;

use crate::jacobian::Entry;

/// The structurally non-zero derivatives of a system with respect to its parameters and
/// inputs, each list ordered column by column, rows ascending.
#[derive(Clone, Debug, Default)]
pub(crate) struct ParameterDerivatives {
    /// The number of columns: parameters, then inputs.
    pub(crate) n_columns: usize,
    /// ∂Fᵢ/∂(p, u)ⱼ: row i an equation.
    pub(crate) dfdp: Vec<Entry>,
    /// ∂y₀ᵢ/∂pⱼ: row i a state (functions of the parameters alone).
    pub(crate) dy0dp: Vec<Entry>,
    /// ∂gₖ/∂yᵢ: row k an output, column i a state.
    pub(crate) dgdy: Vec<Entry>,
    /// ∂gₖ/∂y′ᵢ.
    pub(crate) dgdyp: Vec<Entry>,
    /// ∂gₖ/∂(p, u)ⱼ.
    pub(crate) dgdp: Vec<Entry>,
}

impl ParameterDerivatives {
    /// The derivatives of `system` (frozen), with their expressions added to `pool` (a copy
    /// of the system's, as `Jacobians::pool` is).
    pub(crate) fn new(system: &System, pool: &mut ExprPool) -> ParameterDerivatives {
        let params: Vec<SymId> = system.params.iter().map(|p| p.sym).collect();
        let n_params = params.len();
        let mut dfdp = derivatives(pool, system.equations.iter().map(|e| e.residual), &params);
        let dy0dp = derivatives(pool, system.states.iter().map(|s| s.init), &params);
        let mut dgdp = derivatives(pool, system.outputs.iter().map(|o| o.expr), &params);
        let ys: Vec<SymId> = system.states.iter().map(|s| s.y).collect();
        let yps: Vec<SymId> = system.states.iter().map(|s| s.yp).collect();
        let dgdy = derivatives(pool, system.outputs.iter().map(|o| o.expr), &ys);
        let dgdyp = derivatives(pool, system.outputs.iter().map(|o| o.expr), &yps);
        for (k, input) in system.inputs.iter().enumerate() {
            let col = n_params + k;
            let nonzero = |(row, &expr): (usize, &ExprId)| {
                (!pool.is_zero(expr)).then_some(Entry { row, col, expr })
            };
            dfdp.extend(
                input
                    .residual_derivatives
                    .iter()
                    .enumerate()
                    .filter_map(nonzero),
            );
            dgdp.extend(
                input
                    .output_derivatives
                    .iter()
                    .enumerate()
                    .filter_map(nonzero),
            );
        }
        for list in [&mut dfdp, &mut dgdp] {
            list.sort_by_key(|e| (e.col, e.row));
        }
        ParameterDerivatives {
            n_columns: n_params + system.inputs.len(),
            dfdp,
            dy0dp,
            dgdy,
            dgdyp,
            dgdp,
        }
    }

    /// The expressions evaluated with the states (all but ∂y₀/∂p), for the parameter cache.
    pub(crate) fn hot_roots(&self) -> Vec<ExprId> {
        [&self.dfdp, &self.dgdy, &self.dgdyp, &self.dgdp]
            .into_iter()
            .flatten()
            .map(|e| e.expr)
            .collect()
    }
}

/// The non-zero derivatives of every expression of `rows` with respect to every symbol of
/// `columns` it contains, column by column, rows ascending.
fn derivatives(
    pool: &mut ExprPool,
    rows: impl Iterator<Item = ExprId>,
    columns: &[SymId],
) -> Vec<Entry> {
    let mut entries = Vec::new();
    for (row, e) in rows.enumerate() {
        let free: BTreeSet<SymId> = pool.free_symbols(e);
        for (col, &s) in columns.iter().enumerate() {
            if !free.contains(&s) {
                continue;
            }
            let expr = pool.diff(e, s);
            if !pool.is_zero(expr) {
                entries.push(Entry { row, col, expr });
            }
        }
    }
    entries.sort_by_key(|e| (e.col, e.row));
    entries
}
