//! The generated model's split G = S + U Wᵀ (its `runtime::LowRankJacobian` implementation),
//! from the split that `crate::low_rank` found.
//!
//! This module owns the shape of those two functions and of the `LOW_RANK_*` constants: the
//! pattern and rank are static data, and the one evaluation function lowers S's entries and
//! U's and W's entries together, so that the CSE of `emit` shares their subexpressions (the
//! hub itself, the sines of the motor angle). S's values are written in its pattern's order
//! (compressed sparse columns); U and W are zero-filled first, so they are zero where no
//! entry is written. It knows nothing of how
//! the split was found.

use model_dsl::expr::ExprId;
use proc_macro2::{Literal, TokenStream};
use quote::quote;

use super::{Generator, Signature, Target};
use crate::emit::ident;
use crate::jacobian::compressed_columns;
use crate::low_rank::{Coupling, LowRankSplit, Term};
use crate::reroll;

impl Generator<'_> {
    /// The `LOW_RANK_*` constants (S's pattern in compressed sparse columns and the rank), or
    /// nothing without a split.
    pub(super) fn low_rank_constants(&self) -> TokenStream {
        let Some(split) = &self.low_rank else {
            return quote! {};
        };
        let rank = Literal::usize_unsuffixed(split.terms.len());
        let (col_ptr, rows) = compressed_columns(self.n_states(), split.s_order().into_iter());
        let nnz = Literal::usize_unsuffixed(rows.len());
        let col_ptr = col_ptr.into_iter().map(Literal::usize_unsuffixed);
        let rows = rows.into_iter().map(Literal::usize_unsuffixed);
        quote! {
            /// The number of structural non-zeros of S in the split G = S + U Wᵀ.
            pub const LOW_RANK_NNZ: usize = #nnz;
            /// S's pattern in compressed sparse columns (as `PATTERN_COLUMNS`).
            pub const LOW_RANK_COLUMNS: [usize; N_STATES + 1] = [#(#col_ptr),*];
            /// The row of every structural non-zero of S, column by column.
            pub const LOW_RANK_ROWS: [usize; LOW_RANK_NNZ] = [#(#rows),*];
            /// The rank r of the split: the number of columns of U and W.
            pub const LOW_RANK: usize = #rank;
        }
    }

    /// The `runtime::LowRankJacobian` implementation, or nothing without a split.
    pub(super) fn low_rank_functions(&self) -> TokenStream {
        let Some(split) = &self.low_rank else {
            return quote! {};
        };
        let blank = self.comments.blank();
        let evaluation = self.low_rank_jacobian(split);
        quote! {
            #blank
            impl ::runtime::LowRankJacobian for Model {
                fn split(&self) -> ::runtime::LowRank {
                    ::runtime::LowRank {
                        pattern: ::runtime::Pattern::new(
                            N_STATES,
                            LOW_RANK_COLUMNS.to_vec(),
                            LOW_RANK_ROWS.to_vec(),
                        )
                        .expect("the generated pattern is valid compressed sparse columns"),
                        rank: LOW_RANK,
                    }
                }
                #blank
                #evaluation
            }
        }
    }

    /// What the rank-one term `term` (column `k` of U and W) is, for the comment above its
    /// entries.
    fn coupling_comment(&self, k: usize, term: &Term) -> String {
        match term.coupling {
            Coupling::Hub { rows, states } => format!(
                "Coupling {k}: a subexpression h shared by {rows} equation(s) and depending on \
                 {states} states,\nheld fixed in S; U = ∂F/∂h, W = ∂h/∂y + c_j·∂h/∂y′."
            ),
            Coupling::Column { state } => format!(
                "Coupling {k}: the column of `{}` off the diagonal, reached by {} equations;\n\
                 U = that column, W = e_{state}.",
                self.system.states[state].name,
                term.u.len(),
            ),
        }
    }

    fn low_rank_jacobian(&self, split: &LowRankSplit) -> TokenStream {
        let roots: Vec<ExprId> = split.roots();
        let all = Signature {
            states: true,
            rates: true,
        };
        let order = split.s_order();
        let no_comment = || -> Box<dyn Fn(usize) -> Option<String>> { Box::new(|_| None) };
        let mut targets = vec![Target {
            place: Box::new(|slot| quote! { parts.s[#slot] }),
            anchor: "col",
            writes: split
                .s
                .iter()
                .map(|entry| reroll::Write {
                    slot: order
                        .binary_search_by_key(&(entry.col, entry.row), |&(row, col)| (col, row))
                        .expect("every entry of S is in its pattern"),
                    anchor: entry.col,
                    expr: entry.expr,
                })
                .collect(),
            comment: no_comment(),
        }];
        for (k, term) in split.terms.iter().enumerate() {
            let column = Literal::usize_unsuffixed(k);
            for (entries, factor) in [(&term.u, "u"), (&term.w, "w")] {
                let column = column.clone();
                let factor = ident(factor);
                targets.push(Target {
                    place: Box::new(move |slot| quote! { parts.#factor[(#slot, #column)] }),
                    anchor: "row",
                    writes: entries
                        .iter()
                        .map(|&(slot, expr)| reroll::Write {
                            slot,
                            anchor: slot,
                            expr,
                        })
                        .collect(),
                    comment: no_comment(),
                });
            }
        }
        let (bindings, mut statements) = self.lower_writes(&targets, all);
        let mut statements = statements.drain(..);
        let mut writes = Vec::new();
        writes.push(
            self.comments.marker(
                "S: the iteration matrix with every coupling held fixed, the coupled columns \
             without\ntheir off-diagonal entries."
                    .to_owned(),
            ),
        );
        writes.extend(statements.next().expect("the statements of S"));
        for (k, term) in split.terms.iter().enumerate() {
            writes.push(self.comments.marker(self.coupling_comment(k, term)));
            for _ in 0..2 {
                writes.extend(statements.next().expect("the statements of U and W"));
            }
        }
        let c_j_binding = self.c_j_binding(&roots);
        quote! {
            fn split_values(
                &self,
                t: f64,
                y: &[f64],
                yp: &[f64],
                c_j: f64,
                mut parts: ::runtime::LowRankParts<'_>,
            ) {
                if y.len() != N_STATES
                    || yp.len() != N_STATES
                    || parts.s.len() != LOW_RANK_NNZ
                    || parts.u.nrows() != N_STATES
                    || parts.u.ncols() != LOW_RANK
                    || parts.w.nrows() != N_STATES
                    || parts.w.ncols() != LOW_RANK
                {
                    parts.s.fill(f64::NAN);
                    parts.u.fill(f64::NAN);
                    parts.w.fill(f64::NAN);
                    return;
                }
                parts.u.fill(0.0);
                parts.w.fill(0.0);
                #c_j_binding
                #bindings
                #(#writes)*
            }
        }
    }
}
