//! The split G = S + U Wᵀ of a system's iteration matrix into a sparse S and a few rank-one
//! couplings, found on the residual's expression DAG, as expressions in the Jacobians' pool.
//!
//! The method is the chain rule with *hubs*. If a subexpression h(y, y′) of the residuals is
//! replaced by a fresh symbol σ, giving F^σ(y, y′, σ), then exactly
//!
//! ```text
//! G = ∂F^σ/∂y + c_j·∂F^σ/∂y′ + (∂F^σ/∂σ)·(∂h/∂y + c_j·∂h/∂y′)ᵀ
//! ```
//!
//! for any differentiable h, evaluated at σ = h. Each hub is one column of U (∂F^σ/∂σ, over
//! the equations) and of W (the gradient of h, over the states); S is the Jacobian with every
//! hub held fixed. Hubs are found in rounds: a later hub may contain the symbol of an earlier
//! one (the rotor's equation contains the tip acceleration), and then its W column is the
//! gradient of its *total* expression, with the earlier symbols put back, which is the chain
//! rule applied twice. After the hubs, a state that many equations still depend on directly
//! becomes a column coupling: U is its column of S off the diagonal, W the unit vector.
//!
//! The thresholds ([`MIN_STATES`], [`hub_support`], [`max_rank`]) decide when a split is
//! offered at all; a system without one (small, or dense beyond a few couplings) gets `None`
//! and the solver keeps its dense or sparse LU. This module knows expressions and the
//! `System`; it knows nothing of Rust syntax or of the solver's Woodbury solve.

use std::collections::{BTreeMap, BTreeSet};

use model_dsl::expr::{ExprId, ExprPool, Node, SymId};
use model_dsl::mechanics::System;

use crate::jacobian::Entry;

/// Systems with fewer states get no split: below about 16 states a dense LU of G costs less
/// than the sparse LU of S plus r extra solves, so the split would not pay.
pub(crate) const MIN_STATES: usize = 16;

/// How many rounds of hub detection are tried; each round can only find hubs containing the
/// symbols of the previous rounds, and two suffice for the couplings met so far (a shared
/// acceleration, then the equation that contains it).
const MAX_ROUNDS: usize = 4;

/// The support size K from which a subexpression is a hub and a column a column coupling:
/// max(6, n/4). A quarter of the states makes a coupling worth a rank-one term at any size;
/// the floor of 6 keeps small local groups out, such as a three-phase motor's torque, which
/// reaches the angle and the three currents (4 states) and is cheap to keep in S.
pub(crate) fn hub_support(n: usize) -> usize {
    (n / 4).max(6)
}

/// The largest rank offered: n/4. Beyond it the r solves with S and the n × r products cost
/// about what the dense LU saves.
pub(crate) fn max_rank(n: usize) -> usize {
    n / 4
}

/// What one rank-one term of the split stands for.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum Coupling {
    /// A shared subexpression (a hub) with its symbol held fixed in S; `rows` equations use it
    /// and it depends on `states` states.
    Hub { rows: usize, states: usize },
    /// The off-diagonal part of the column of `state`.
    Column { state: usize },
}

/// One rank-one term u wᵀ of the split: the non-zero entries of u (by equation) and of w (by
/// state), each an expression of t, y, y′, c_j and the parameters.
#[derive(Clone, Debug)]
pub(crate) struct Term {
    pub(crate) coupling: Coupling,
    pub(crate) u: Vec<(usize, ExprId)>,
    pub(crate) w: Vec<(usize, ExprId)>,
}

/// The split G = S + U Wᵀ: S's structurally non-zero entries, row-major, and the terms, the
/// columns of U and W in order.
#[derive(Clone, Debug)]
pub(crate) struct LowRankSplit {
    pub(crate) s: Vec<Entry>,
    pub(crate) terms: Vec<Term>,
}

impl LowRankSplit {
    /// Every expression of the split: S's entries, then each term's U and W entries.
    pub(crate) fn roots(&self) -> Vec<ExprId> {
        let mut roots: Vec<ExprId> = self.s.iter().map(|e| e.expr).collect();
        for term in &self.terms {
            roots.extend(term.u.iter().chain(&term.w).map(|&(_, e)| e));
        }
        roots
    }

    /// S's entries (row, column) in its pattern's order: column by column, rows ascending.
    pub(crate) fn s_order(&self) -> Vec<(usize, usize)> {
        let mut order: Vec<(usize, usize)> = self.s.iter().map(|e| (e.col, e.row)).collect();
        order.sort_unstable();
        order.dedup();
        order.into_iter().map(|(col, row)| (row, col)).collect()
    }
}

/// A hub found so far: its symbol and its definition in terms of the earlier hubs' symbols.
struct Hub {
    sigma: SymId,
    definition: ExprId,
    rows: usize,
    states: usize,
}

/// A hub candidate of one round: the node, the terms of it (when it is a sum) left out of the
/// hub to stay in S, and whether it was given up.
struct Candidate {
    node: ExprId,
    sigma: SymId,
    kept_out: Vec<ExprId>,
    dropped: bool,
}

/// The states each symbol is the value or the rate of.
struct States {
    of_symbol: BTreeMap<SymId, usize>,
    n: usize,
}

impl States {
    fn new(system: &System) -> States {
        let mut of_symbol = BTreeMap::new();
        for (idx, state) in system.states.iter().enumerate() {
            of_symbol.insert(state.y, idx);
            of_symbol.insert(state.yp, idx);
        }
        States {
            of_symbol,
            n: system.states.len(),
        }
    }

    /// The states whose value or rate occurs in `e`.
    fn support(&self, pool: &ExprPool, e: ExprId) -> BTreeSet<usize> {
        pool.free_symbols(e)
            .iter()
            .filter_map(|s| self.of_symbol.get(s).copied())
            .collect()
    }

    /// Whether the value or the rate of `state` occurs in `e`.
    fn mentions(&self, pool: &ExprPool, system: &System, e: ExprId, state: usize) -> bool {
        let s = &system.states[state];
        pool.depends_on(e, s.y) || pool.depends_on(e, s.yp)
    }
}

/// The split of `system`'s iteration matrix, with its expressions added to `pool` (the
/// Jacobians' pool, a copy of the system's, where `c_j` is the symbol of c_j); `None` when
/// the system is small or no split of rank at most [`max_rank`] leaves S sparse.
pub(crate) fn split(system: &System, pool: &mut ExprPool, c_j: SymId) -> Option<LowRankSplit> {
    let states = States::new(system);
    let n = states.n;
    if n < MIN_STATES {
        return None;
    }
    let k = hub_support(n);
    let mut frozen: Vec<ExprId> = system.equations.iter().map(|e| e.residual).collect();
    let mut hubs: Vec<Hub> = Vec::new();
    let mut rejected: BTreeSet<ExprId> = BTreeSet::new();
    for _ in 0..MAX_ROUNDS {
        let candidates = minimal_hubs(pool, &frozen, &states, k, &rejected);
        if candidates.is_empty() {
            break;
        }
        let reach: Vec<Vec<ExprId>> = frozen.iter().map(|&r| pool.postorder(&[r])).collect();
        let mut round: Vec<Candidate> = candidates
            .into_iter()
            .map(|node| Candidate {
                node,
                sigma: pool.new_symbol(&format!("sigma_{}", hubs.len() + node.index())),
                kept_out: Vec::new(),
                dropped: false,
            })
            .collect();
        let next = loop {
            let next = freeze(pool, &frozen, &round);
            if !keep_diagonals(pool, system, &states, k, &frozen, &next, &reach, &mut round) {
                break next;
            }
        };
        frozen = next;
        for candidate in round {
            if candidate.dropped {
                rejected.insert(candidate.node);
                continue;
            }
            let rows = reach
                .iter()
                .filter(|r| r.binary_search(&candidate.node).is_ok())
                .count();
            let definition = hub_definition(pool, &candidate);
            let support = states.support(pool, definition).len();
            hubs.push(Hub {
                sigma: candidate.sigma,
                definition,
                rows,
                states: support,
            });
        }
        if hubs.len() > max_rank(n) {
            return None;
        }
    }
    assemble(system, pool, c_j, &states, k, &frozen, &hubs)
}

/// The nodes of `roots`' DAG that depend on at least `k` states while none of their children
/// does (so no two of them contain each other), ascending, without the `rejected` ones.
fn minimal_hubs(
    pool: &ExprPool,
    roots: &[ExprId],
    states: &States,
    k: usize,
    rejected: &BTreeSet<ExprId>,
) -> Vec<ExprId> {
    let wide = |e: ExprId| states.support(pool, e).len() >= k;
    pool.postorder(roots)
        .into_iter()
        .filter(|&e| !rejected.contains(&e) && wide(e) && !pool.node(e).children().any(wide))
        .collect()
}

/// The hub's own expression: the node, or for a sum with terms kept out the sum of the others.
fn hub_definition(pool: &mut ExprPool, candidate: &Candidate) -> ExprId {
    if candidate.kept_out.is_empty() {
        return candidate.node;
    }
    let Node::Add(terms) = pool.node(candidate.node).clone() else {
        unreachable!("only sums have terms kept out")
    };
    let inside: Vec<ExprId> = terms
        .iter()
        .copied()
        .filter(|t| !candidate.kept_out.contains(t))
        .collect();
    pool.sum(&inside)
}

/// `roots` with every live candidate's node replaced by its symbol plus its kept-out terms.
fn freeze(pool: &mut ExprPool, roots: &[ExprId], round: &[Candidate]) -> Vec<ExprId> {
    let mut map = BTreeMap::new();
    for candidate in round.iter().filter(|c| !c.dropped) {
        let mut terms = vec![pool.sym(candidate.sigma)];
        terms.extend(candidate.kept_out.iter().copied());
        let replacement = pool.sum(&terms);
        map.insert(candidate.node, replacement);
    }
    replace(pool, roots, &map)
}

/// A candidate must not take the whole dependence of an equation on its own (diagonal) state
/// into the hub, or S's diagonal entry would vanish and S be singular. For every equation that
/// lost it, the candidates it uses that contain its state keep the terms with that state out
/// (when they are sums) or are given up; those left with fewer than `k` states are given up
/// too. Returns whether anything changed (then `freeze` is to be repeated).
#[allow(clippy::too_many_arguments)]
fn keep_diagonals(
    pool: &mut ExprPool,
    system: &System,
    states: &States,
    k: usize,
    before: &[ExprId],
    after: &[ExprId],
    reach: &[Vec<ExprId>],
    round: &mut [Candidate],
) -> bool {
    let mut changed = false;
    for row in 0..states.n {
        if !states.mentions(pool, system, before[row], row)
            || states.mentions(pool, system, after[row], row)
        {
            continue;
        }
        for candidate in round.iter_mut().filter(|c| !c.dropped) {
            if reach[row].binary_search(&candidate.node).is_err()
                || !states.mentions(pool, system, candidate.node, row)
            {
                continue;
            }
            changed = true;
            let Node::Add(terms) = pool.node(candidate.node).clone() else {
                candidate.dropped = true;
                continue;
            };
            for &term in terms.iter() {
                if states.mentions(pool, system, term, row) && !candidate.kept_out.contains(&term) {
                    candidate.kept_out.push(term);
                }
            }
            let definition = hub_definition(pool, candidate);
            if candidate.kept_out.len() == terms.len() || states.support(pool, definition).len() < k
            {
                candidate.dropped = true;
            }
        }
    }
    changed
}

/// `roots` with the nodes of `map` replaced, every ancestor rebuilt through the pool's
/// canonicalising constructors.
fn replace(pool: &mut ExprPool, roots: &[ExprId], map: &BTreeMap<ExprId, ExprId>) -> Vec<ExprId> {
    let mut done: BTreeMap<ExprId, ExprId> = BTreeMap::new();
    for n in pool.postorder(roots) {
        if let Some(&to) = map.get(&n) {
            done.insert(n, to);
            continue;
        }
        let node = pool.node(n).clone();
        let children: Vec<ExprId> = node.children().collect();
        let new: Vec<ExprId> = children.iter().map(|c| done[c]).collect();
        let rebuilt = if new == children {
            n
        } else {
            match node {
                Node::Add(_) => pool.sum(&new),
                Node::Mul(_) => pool.product(&new),
                Node::Pow(_, _) => pool.pow(new[0], new[1]),
                Node::Call(f, _) => pool.call(f, &new),
                Node::Rational(_) | Node::Float(_) | Node::Pi | Node::Sym(_) => n,
            }
        };
        done.insert(n, rebuilt);
    }
    roots.iter().map(|r| done[r]).collect()
}

/// `∂e/∂y_j + c_j·∂e/∂y′_j`, or `None` when both are zero.
fn iteration_entry(
    pool: &mut ExprPool,
    system: &System,
    c_j: SymId,
    e: ExprId,
    state: usize,
) -> Option<ExprId> {
    let s = &system.states[state];
    let d_y = pool.diff(e, s.y);
    let d_yp = pool.diff(e, s.yp);
    if pool.is_zero(d_y) && pool.is_zero(d_yp) {
        return None;
    }
    let c_j = pool.sym(c_j);
    let scaled = pool.mul(c_j, d_yp);
    Some(pool.add(d_y, scaled))
}

/// S, U and W from the frozen residuals and the hubs, the column couplings added; `None` when
/// the rank exceeds [`max_rank`], no coupling was found, or a row of S keeps more than `k`
/// entries.
fn assemble(
    system: &System,
    pool: &mut ExprPool,
    c_j: SymId,
    states: &States,
    k: usize,
    frozen: &[ExprId],
    hubs: &[Hub],
) -> Option<LowRankSplit> {
    let n = states.n;
    // The hubs' total expressions, every earlier symbol put back; a hub only contains the
    // symbols of earlier hubs, so one pass in order suffices.
    let mut back: BTreeMap<SymId, ExprId> = BTreeMap::new();
    for hub in hubs {
        let total = pool.subst(hub.definition, &back);
        back.insert(hub.sigma, total);
    }
    // G with the hubs held fixed, by rows, in terms of the symbols.
    let mut held: Vec<Vec<(usize, ExprId)>> = Vec::with_capacity(n);
    for &residual in frozen {
        let support = states.support(pool, residual);
        let row: Vec<(usize, ExprId)> = support
            .into_iter()
            .filter_map(|col| Some((col, iteration_entry(pool, system, c_j, residual, col)?)))
            .collect();
        held.push(row);
    }
    let mut column_rows = vec![0usize; n];
    for (row, entries) in held.iter().enumerate() {
        for &(col, _) in entries {
            if col != row {
                column_rows[col] += 1;
            }
        }
    }
    let columns: Vec<usize> = (0..n).filter(|&c| column_rows[c] >= k).collect();
    let rank = hubs.len() + columns.len();
    if rank == 0 || rank > max_rank(n) {
        return None;
    }
    let is_column = |col: usize| columns.binary_search(&col).is_ok();
    let mut s = Vec::new();
    let mut column_u: Vec<Vec<(usize, ExprId)>> = vec![Vec::new(); columns.len()];
    for (row, entries) in held.iter().enumerate() {
        let mut in_row = 0;
        for &(col, expr) in entries {
            match columns.binary_search(&col) {
                Ok(c) if col != row => column_u[c].push((row, expr)),
                _ => {
                    s.push(Entry { row, col, expr });
                    in_row += 1;
                }
            }
        }
        if in_row > k {
            return None;
        }
    }
    debug_assert!(s.iter().all(|e| e.row == e.col || !is_column(e.col)));
    let mut terms = Vec::with_capacity(rank);
    for hub in hubs {
        let u: Vec<(usize, ExprId)> = frozen
            .iter()
            .enumerate()
            .filter_map(|(row, &residual)| {
                let d = pool.diff(residual, hub.sigma);
                (!pool.is_zero(d)).then_some((row, d))
            })
            .collect();
        let total = back[&hub.sigma];
        let w: Vec<(usize, ExprId)> = states
            .support(pool, total)
            .into_iter()
            .filter_map(|col| Some((col, iteration_entry(pool, system, c_j, total, col)?)))
            .collect();
        terms.push(Term {
            coupling: Coupling::Hub {
                rows: hub.rows,
                states: hub.states,
            },
            u,
            w,
        });
    }
    for (&state, u) in columns.iter().zip(column_u) {
        let one = pool.one();
        terms.push(Term {
            coupling: Coupling::Column { state },
            u,
            w: vec![(state, one)],
        });
    }
    // Everything in terms of the states: every hub symbol put back.
    let mut roots: Vec<ExprId> = s.iter().map(|e| e.expr).collect();
    for term in &terms {
        roots.extend(term.u.iter().map(|&(_, e)| e));
    }
    let restored = pool.subst_all(&roots, &back);
    let mut restored = restored.into_iter();
    for entry in &mut s {
        entry.expr = restored.next().expect("one restored expression per root");
    }
    for term in &mut terms {
        for (_, e) in &mut term.u {
            *e = restored.next().expect("one restored expression per root");
        }
    }
    Some(LowRankSplit { s, terms })
}
