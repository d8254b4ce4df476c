//! The generated model's split G = S + U Wᵀ (`DaeModel::low_rank` and
//! `DaeModel::low_rank_jacobian`), from the split that `crate::low_rank` found.
//!
//! This module owns the shape of those two functions and of the `LOW_RANK_*` constants: the
//! pattern and rank are static data, and the one evaluation function lowers S's entries and
//! U's and W's entries together, so that the CSE of `emit` shares their subexpressions (the
//! hub itself, the sines of the motor angle). S, U and W are zero-filled first, so S is zero
//! outside its pattern and U, W are zero where no entry is written. It knows nothing of how
//! the split was found.

use model_dsl::expr::ExprId;
use proc_macro2::{Literal, TokenStream};
use quote::quote;

use super::{Generator, Signature};
use crate::emit::Named;
use crate::low_rank::{Coupling, LowRankSplit, Term};

impl Generator<'_> {
    /// The `LOW_RANK_SPARSITY` and `LOW_RANK` constants, or nothing without a split.
    pub(super) fn low_rank_constants(&self) -> TokenStream {
        let Some(split) = &self.low_rank else {
            return quote! {};
        };
        let rank = Literal::usize_unsuffixed(split.terms.len());
        let entries = split.s.iter().map(|e| {
            let (r, c) = (
                Literal::usize_unsuffixed(e.row),
                Literal::usize_unsuffixed(e.col),
            );
            quote! { (#r, #c) }
        });
        quote! {
            /// The structural non-zeros (row, column) of S in the split G = S + U Wᵀ, row-major.
            pub const LOW_RANK_SPARSITY: &[(usize, usize)] = &[#(#entries),*];
            /// The rank r of the split: the number of columns of U and W.
            pub const LOW_RANK: usize = #rank;
        }
    }

    /// `low_rank` and `low_rank_jacobian`, or nothing without a split (the trait's defaults
    /// then say there is none).
    pub(super) fn low_rank_functions(&self) -> TokenStream {
        let Some(split) = &self.low_rank else {
            return quote! {};
        };
        let blank = self.comments.blank();
        let evaluation = self.low_rank_jacobian(split);
        quote! {
            fn low_rank(&self) -> ::core::option::Option<::runtime::LowRank> {
                ::core::option::Option::Some(::runtime::LowRank {
                    sparsity: ::runtime::Sparsity {
                        n: N_STATES,
                        entries: LOW_RANK_SPARSITY.to_vec(),
                    },
                    rank: LOW_RANK,
                })
            }
            #blank
            #evaluation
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
        let (bindings, values) = self.lower(&roots, all, Named::Given);
        let mut values = values.into_iter();
        let mut next = || values.next().expect("one lowered value per root");
        let mut writes = Vec::new();
        writes.push(
            self.comments.marker(
                "S: the iteration matrix with every coupling held fixed, the coupled columns \
             without\ntheir off-diagonal entries."
                    .to_owned(),
            ),
        );
        for entry in &split.s {
            let value = next();
            let (r, c) = (
                Literal::usize_unsuffixed(entry.row),
                Literal::usize_unsuffixed(entry.col),
            );
            writes.push(quote! { parts.s[(#r, #c)] = #value; });
        }
        for (k, term) in split.terms.iter().enumerate() {
            writes.push(self.comments.marker(self.coupling_comment(k, term)));
            let column = Literal::usize_unsuffixed(k);
            for &(row, _) in &term.u {
                let value = next();
                let row = Literal::usize_unsuffixed(row);
                writes.push(quote! { parts.u[(#row, #column)] = #value; });
            }
            for &(state, _) in &term.w {
                let value = next();
                let state = Literal::usize_unsuffixed(state);
                writes.push(quote! { parts.w[(#state, #column)] = #value; });
            }
        }
        let c_j_binding = self.c_j_binding(&roots);
        quote! {
            fn low_rank_jacobian(
                &self,
                t: f64,
                y: &[f64],
                yp: &[f64],
                c_j: f64,
                mut parts: ::runtime::LowRankParts<'_>,
            ) {
                if y.len() != N_STATES
                    || yp.len() != N_STATES
                    || parts.s.nrows() != N_STATES
                    || parts.s.ncols() != N_STATES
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
                parts.s.fill(0.0);
                parts.u.fill(0.0);
                parts.w.fill(0.0);
                #c_j_binding
                #bindings
                #(#writes)*
            }
        }
    }
}
