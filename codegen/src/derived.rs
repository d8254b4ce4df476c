//! Which subexpressions the generated model computes once per parameter set.
//!
//! This module owns the classification of pool nodes as *parameter-only*: free of time, of
//! every state and rate, and of `c_j`, so that their value changes only when a parameter does
//! (a mass-matrix entry, `D.powi(4)`, `(f / f_ref).powf(alpha)`). The generated model caches
//! the maximal such subexpressions of its hot functions (residual, both Jacobian functions,
//! outputs) and recomputes them when its parameters change. A maximal subexpression is either
//! a whole node or, inside a product that also depends on the state, the product of its
//! parameter-only factors (`-psi_f * p` in `-psi_f * p * sin(p·θ)`, a mass entry in
//! `c_j · m`). Bare parameters and numbers are not cached: reading them costs what reading
//! the cache would. Sums are not split, so that no sum is evaluated in another order than
//! the interpreter's (products are, which moves their rounding by a few ulps at most).
//! This module knows nothing of Rust syntax; `generate` names and emits the cache.

use std::collections::BTreeSet;

use model_dsl::expr::{ExprId, ExprPool, Node, SymId};

use crate::emit::Split;
use crate::jacobian::Jacobians;
use crate::plan::Roots;

/// The cache of one generated model.
pub(crate) struct Cache {
    /// The cached nodes, ascending, so that a node comes after the nodes it contains (a cached
    /// node may contain another one, reached from elsewhere, which its computation reuses).
    pub(crate) values: Vec<ExprId>,
    /// The products evaluated as a cached group of their parameter-only factors times the
    /// others; every group is in `values`.
    pub(crate) split: Split,
}

/// The cache of the hot functions (the plan's residuals and outputs, the three Jacobians of
/// `jacobians`, and the `extra` expressions: the low-rank split's, when there is one) over the
/// parameters `params`; the groups of split products are added to the pool of `jacobians`.
pub(crate) fn parameter_only(
    params: &BTreeSet<SymId>,
    plan_roots: &Roots,
    jacobians: &mut Jacobians,
    extra: &[ExprId],
) -> Cache {
    let mut roots: Vec<ExprId> = plan_roots.residuals.clone();
    for entries in [&jacobians.iteration, &jacobians.dfdy, &jacobians.dfdyp] {
        roots.extend(entries.iter().map(|e| e.expr));
    }
    roots.extend(plan_roots.outputs.iter().copied());
    roots.extend(extra.iter().copied());
    let pool = &mut jacobians.pool;
    let mut seen = BTreeSet::new();
    let mut values = BTreeSet::new();
    let mut split = Split::new();
    let mut stack = roots;
    while let Some(n) = stack.pop() {
        if !seen.insert(n) {
            continue;
        }
        let only_params = |e: ExprId| pool.free_symbols(e).iter().all(|s| params.contains(s));
        let node = pool.node(n).clone();
        if only_params(n) && worth_caching(pool, &node) {
            values.insert(n);
            continue;
        }
        if let Node::Mul(factors) = &node {
            let (fixed, rest): (Vec<ExprId>, Vec<ExprId>) =
                factors.iter().partition(|&&f| only_params(f));
            let product = Node::Mul(fixed.clone().into_boxed_slice());
            if worth_caching(pool, &product) && fixed.len() < factors.len() {
                let group = fixed
                    .iter()
                    .copied()
                    .reduce(|a, b| pool.mul(a, b))
                    .expect("at least two factors");
                // The pool may canonicalise the group into something else (a coefficient
                // distributed over a sum); then the product is left whole.
                if matches!(pool.node(group), Node::Mul(g) if **g == *fixed) {
                    values.insert(group);
                    stack.extend(rest.iter().copied());
                    split.insert(n, (group, rest));
                    continue;
                }
            }
        }
        stack.extend(node.children());
    }
    Cache {
        values: values.into_iter().collect(),
        split,
    }
}

/// Whether caching the parameter-only `node` saves work: not for a number times one factor
/// (`-c`, `0.5 * k`, `2.0 * (B_1 + B_e)`), whose one multiplication costs what reading the
/// cache does and which reads better inline; a compound factor of it is cached on its own.
fn worth_caching(pool: &ExprPool, node: &Node) -> bool {
    match node {
        Node::Mul(factors) => {
            factors
                .iter()
                .filter(|&&f| !matches!(pool.node(f), Node::Rational(_) | Node::Float(_)))
                .count()
                >= 2
        }
        _ => !is_leaf(node),
    }
}

fn is_leaf(node: &Node) -> bool {
    matches!(
        node,
        Node::Rational(_) | Node::Float(_) | Node::Pi | Node::Sym(_)
    )
}
