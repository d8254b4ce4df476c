//! Traversal, structural differentiation and substitution.
//!
//! This module owns the derivative rules (one per node kind, memoised in the pool) and
//! simultaneous substitution; it builds results only through the canonicalising constructors.
//!
//! The passes avoid recursion: they collect the nodes that need work (pruning subtrees that do
//! not mention the symbol or are already memoised), sort them by id, which puts children before
//! parents (the pool's invariant), and process them in that order.

use std::collections::BTreeMap;

use super::pool::{FxHashMap, FxHashSet};
use super::{ExprId, ExprPool, Func, Node, SymId};

/// From how many terms a sum is differentiated through its index of terms by symbol
/// (`ExprPool::term_index`) rather than term by term.
const INDEXED_SUM: usize = 32;

/// A derivation on the pool for [`ExprPool::diff_along`]: the derivative of each symbol it
/// names, and the memo of the derivatives computed so far.
///
/// The memo is only valid for the pool the tangent is used with (nodes are never changed or
/// removed, so it stays valid as that pool grows); use one tangent per pool.
#[derive(Clone, Debug, Default)]
pub struct Tangent {
    rates: BTreeMap<SymId, ExprId>,
    /// The symbols of `rates` as a bit set, to prune subtrees that mention none of them.
    keys: Vec<u64>,
    memo: FxHashMap<ExprId, ExprId>,
}

impl Tangent {
    /// The derivation with `D(s) = rates[s]` for the symbols of `rates`, zero for others.
    pub fn new(rates: BTreeMap<SymId, ExprId>) -> Tangent {
        let mut keys = vec![0u64; rates.keys().next_back().map_or(0, |s| s.index() / 64 + 1)];
        for s in rates.keys() {
            keys[s.index() / 64] |= 1 << (s.index() % 64);
        }
        Tangent {
            rates,
            keys,
            memo: FxHashMap::default(),
        }
    }
}

impl ExprPool {
    /// Every node reachable from `roots`, once, children before parents (ascending id).
    pub fn postorder(&self, roots: &[ExprId]) -> Vec<ExprId> {
        self.collect_sorted(roots, |_| true)
    }

    /// The nodes reachable from `roots` through nodes accepted by `descend`, sorted by id; a
    /// rejected node is neither returned nor descended into.
    fn collect_sorted(
        &self,
        roots: &[ExprId],
        mut descend: impl FnMut(ExprId) -> bool,
    ) -> Vec<ExprId> {
        let mut seen = FxHashSet::default();
        let mut stack: Vec<ExprId> = roots.to_vec();
        let mut out = Vec::new();
        while let Some(n) = stack.pop() {
            if !seen.insert(n) || !descend(n) {
                continue;
            }
            out.push(n);
            stack.extend(self.node(n).children());
        }
        out.sort_unstable();
        out
    }

    /// `∂e/∂s`, by the structural rules below, memoised on `(node, s)` in the pool across calls
    /// (so a second derivative reuses the first's subresults).
    ///
    /// Rules: sums term by term; products by Leibniz over the factors; `u^c` for a `c` free of
    /// `s` as `c·u^(c-1)·u'`, and `u^v` otherwise as `u^v·(v'·ln(u) + v·u'/u)`;
    /// `sin' = cos`, `cos' = -sin`, `tan' = 1 + tan²`, `tanh' = 1 - tanh²`, `exp' = exp`,
    /// `ln(u)' = u'/u`, `abs(u)' = sign(u)·u'`, `sign' = step' = 0` (almost everywhere);
    /// `min(a, b)' = h·a' + (1 - h)·b'` with `h = step(b - a)`, and
    /// `max(a, b)' = h·a' + (1 - h)·b'` with `h = step(a - b)`: at a tie (`a = b`) both give
    /// `b'`, one of the two one-sided derivatives, rather than 0;
    /// `atan(u)' = u'/(1 + u²)`, `asin(u)' = u'/sqrt(1 - u²)`, `acos(u)' = -u'/sqrt(1 - u²)`,
    /// `sinh' = cosh`, `cosh' = sinh`, and `atan2(y, x)' = (x·y' - y·x')/(x² + y²)`.
    ///
    /// Domain: where a function is not differentiable these rules pick a value (`abs'(0) = 0`,
    /// no impulse for `sign` and `step`, the second argument's derivative at a tie of `min` or
    /// `max`), and the rule for `u^v` with `v` depending on `s` contains `ln(u)`, so it assumes
    /// `u > 0` (a negative `u` has a power only at whole `v`, where the derivative along `v`
    /// does not exist; the formula gives NaN there).
    pub fn diff(&mut self, e: ExprId, s: SymId) -> ExprId {
        if !self.depends_on(e, s) {
            return self.zero;
        }
        if let Some(&d) = self.diff_memo.get(&(e, s)) {
            return d;
        }
        // The nodes to differentiate: those that mention `s` and are not memoised, reached
        // through a long sum only by its terms that mention `s`.
        let mut todo = Vec::new();
        let mut seen = FxHashSet::default();
        let mut stack = vec![e];
        while let Some(n) = stack.pop() {
            if !seen.insert(n) || !self.depends_on(n, s) || self.diff_memo.contains_key(&(n, s)) {
                continue;
            }
            todo.push(n);
            match self.terms_with(n, s) {
                Some(terms) => stack.extend(terms),
                None => stack.extend(self.node(n).children()),
            }
        }
        todo.sort_unstable();
        for n in todo {
            let d = match *self.node(n) {
                Node::Sym(t) => {
                    if t == s {
                        self.one
                    } else {
                        self.zero
                    }
                }
                // A long sum: the sum of the derivatives of its terms that mention `s`, in
                // their order (the other terms' derivatives are zeros, which a sum drops).
                Node::Add(ref terms) if terms.len() >= INDEXED_SUM => {
                    let terms = self.terms_with(n, s).expect("an indexed sum");
                    let d_terms: Vec<ExprId> =
                        terms.iter().map(|&c| self.diff_memo[&(c, s)]).collect();
                    self.sum(&d_terms)
                }
                _ => {
                    let d_children: Vec<ExprId> = self
                        .node(n)
                        .children()
                        .map(|c| self.diff_child(c, s))
                        .collect();
                    self.chain_rule(n, &d_children)
                }
            };
            self.diff_memo.insert((n, s), d);
        }
        self.diff_memo[&(e, s)]
    }

    /// The terms of a sum of at least [`INDEXED_SUM`] terms that mention `s`, in their order
    /// (from the sum's index, made on first use); `None` for any other node.
    fn terms_with(&mut self, n: ExprId, s: SymId) -> Option<Vec<ExprId>> {
        let Node::Add(terms) = self.node(n) else {
            return None;
        };
        if terms.len() < INDEXED_SUM {
            return None;
        }
        if !self.term_index.contains_key(&n) {
            let mut index: FxHashMap<SymId, Vec<u32>> = FxHashMap::default();
            for (position, &term) in terms.iter().enumerate() {
                for symbol in self.symbols_in(term) {
                    index.entry(symbol).or_default().push(position as u32);
                }
            }
            let index = index
                .into_iter()
                .map(|(symbol, positions)| (symbol, positions.into_boxed_slice()))
                .collect();
            self.term_index.insert(n, index);
        }
        let Node::Add(terms) = self.node(n) else {
            unreachable!("checked above")
        };
        let positions = self.term_index[&n].get(&s).map_or(&[][..], |p| &p[..]);
        Some(positions.iter().map(|&p| terms[p as usize]).collect())
    }

    /// The derivative of a child whose own derivative is memoised (or zero).
    fn diff_child(&self, c: ExprId, s: SymId) -> ExprId {
        if self.depends_on(c, s) {
            self.diff_memo[&(c, s)]
        } else {
            self.zero
        }
    }

    /// The derivative `D` of `e` along `tangent`: the derivation with `D(s) = tangent[s]` for
    /// the symbols the tangent names and `D(s) = 0` for all others, extended to every node by
    /// the rules of [`diff`](Self::diff) (forward mode: one pass over the DAG of `e`).
    ///
    /// With `tangent = {t ↦ 1, q ↦ q̇, q̇ ↦ q̈}` this is the total time derivative
    /// `∂e/∂t + Σ ∂e/∂q·q̇ + Σ ∂e/∂q̇·q̈`, but computed node by node rather than as that sum
    /// over symbols: a shared subexpression such as `v + Σₖ cₖ·q̇ₖ` gets *one* derivative
    /// node, which every expression containing it reuses, where the sum over symbols would
    /// distribute it into each of them. The memo lives in the tangent, across calls.
    pub fn diff_along(&mut self, e: ExprId, tangent: &mut Tangent) -> ExprId {
        if !self.mentions_any(e, &tangent.keys) {
            return self.zero;
        }
        if let Some(&d) = tangent.memo.get(&e) {
            return d;
        }
        let todo = self.collect_sorted(&[e], |n| {
            self.mentions_any(n, &tangent.keys) && !tangent.memo.contains_key(&n)
        });
        for n in todo {
            let d = match *self.node(n) {
                Node::Sym(s) => tangent.rates.get(&s).copied().unwrap_or(self.zero),
                _ => {
                    let d_children: Vec<ExprId> = self
                        .node(n)
                        .children()
                        .map(|c| {
                            if self.mentions_any(c, &tangent.keys) {
                                tangent.memo[&c]
                            } else {
                                self.zero
                            }
                        })
                        .collect();
                    self.chain_rule(n, &d_children)
                }
            };
            tangent.memo.insert(n, d);
        }
        tangent.memo[&e]
    }

    /// The derivative of the inner node `n` from the derivatives of its children (in the
    /// order of `Node::children`, zero for a child independent of the variable): the rules
    /// shared by [`diff`](Self::diff) and [`diff_along`](Self::diff_along).
    fn chain_rule(&mut self, n: ExprId, d_children: &[ExprId]) -> ExprId {
        match self.node(n).clone() {
            Node::Rational(_) | Node::Float(_) | Node::Pi | Node::Sym(_) => self.zero,
            Node::Add(_) => self.sum(d_children),
            Node::Mul(factors) => {
                let mut terms = Vec::new();
                for (i, &d) in d_children.iter().enumerate() {
                    if self.is_zero(d) {
                        continue;
                    }
                    let mut fs = factors.to_vec();
                    fs[i] = d;
                    terms.push(self.product(&fs));
                }
                self.sum(&terms)
            }
            Node::Pow(u, v) => {
                let (du, dv) = (d_children[0], d_children[1]);
                if self.is_zero(dv) {
                    let m = self.minus_one;
                    let v1 = self.add(v, m);
                    let p = self.pow(u, v1);
                    self.product(&[v, p, du])
                } else {
                    let ln_u = self.ln(u);
                    let t1 = self.mul(dv, ln_u);
                    let m = self.minus_one;
                    let inv_u = self.pow(u, m);
                    let t2 = self.product(&[v, du, inv_u]);
                    let inner = self.add(t1, t2);
                    self.mul(n, inner)
                }
            }
            Node::Call(f, args) => self.diff_call(n, f, &args, d_children),
        }
    }

    fn diff_call(&mut self, n: ExprId, f: Func, args: &[ExprId], d_args: &[ExprId]) -> ExprId {
        let u = args[0];
        let du = d_args[0];
        let outer = match f {
            Func::Sin => self.cos(u),
            Func::Cos => {
                let sin = self.sin(u);
                self.neg(sin)
            }
            Func::Tan | Func::Tanh => {
                let sq = self.powi(n, 2);
                let one = self.one;
                if f == Func::Tan {
                    self.add(one, sq)
                } else {
                    self.sub(one, sq)
                }
            }
            Func::Exp => n,
            Func::Sinh => self.call(Func::Cosh, &[u]),
            Func::Cosh => self.call(Func::Sinh, &[u]),
            Func::Atan => {
                let sq = self.powi(u, 2);
                let one = self.one;
                let d = self.add(one, sq);
                self.powi(d, -1)
            }
            Func::Asin | Func::Acos => {
                let sq = self.powi(u, 2);
                let one = self.one;
                let d = self.sub(one, sq);
                let m = self.rational(-1, 2);
                let r = self.pow(d, m);
                if f == Func::Asin { r } else { self.neg(r) }
            }
            Func::Atan2 => {
                // d atan2(y, x) = (x·dy - y·dx)/(x² + y²)
                let (y, x) = (args[0], args[1]);
                let (dy, dx) = (d_args[0], d_args[1]);
                let a = self.mul(x, dy);
                let b = self.mul(y, dx);
                let num = self.sub(a, b);
                let x2 = self.powi(x, 2);
                let y2 = self.powi(y, 2);
                let r2 = self.add(x2, y2);
                return self.div(num, r2);
            }
            Func::Ln => {
                let m = self.minus_one;
                self.pow(u, m)
            }
            Func::Abs => self.call(Func::Sign, &[u]),
            Func::Sign | Func::Step => self.zero,
            Func::Min | Func::Max => {
                let (a, b) = (args[0], args[1]);
                let db = d_args[1];
                let switch = if f == Func::Min {
                    self.sub(b, a)
                } else {
                    self.sub(a, b)
                };
                let h = self.call(Func::Step, &[switch]);
                let one = self.one;
                let not_h = self.sub(one, h);
                let ta = self.mul(h, du);
                let tb = self.mul(not_h, db);
                return self.add(ta, tb);
            }
        };
        self.mul(outer, du)
    }

    /// `e` with every symbol `s` in `map` replaced by `map[s]`, simultaneously (a replacement is
    /// not itself substituted into). Memoised within the call; subtrees that mention none of
    /// the symbols are kept as they are.
    pub fn subst(&mut self, e: ExprId, map: &BTreeMap<SymId, ExprId>) -> ExprId {
        self.subst_all(&[e], map)[0]
    }

    /// `roots` with every node that is a key of `map` replaced by its value, simultaneously (a
    /// replacement is not itself searched), and every node above a replaced one rebuilt
    /// through the constructors. Memoised within the call: shared subexpressions are rebuilt
    /// once.
    pub fn replace_all(&mut self, roots: &[ExprId], map: &BTreeMap<ExprId, ExprId>) -> Vec<ExprId> {
        if map.is_empty() {
            return roots.to_vec();
        }
        let mut done: FxHashMap<ExprId, ExprId> = FxHashMap::default();
        // Sorted by id, so children come before their parents.
        for n in self.postorder(roots) {
            if let Some(&to) = map.get(&n) {
                done.insert(n, to);
                continue;
            }
            let node = self.node(n).clone();
            let children: Vec<ExprId> = node
                .children()
                .map(|c| done.get(&c).copied().unwrap_or(c))
                .collect();
            if children.iter().zip(node.children()).any(|(a, b)| *a != b) {
                let rebuilt = self.with_children(&node, &children);
                done.insert(n, rebuilt);
            }
        }
        roots
            .iter()
            .map(|r| done.get(r).copied().unwrap_or(*r))
            .collect()
    }

    /// [`subst`](Self::subst) applied to several roots, sharing the work on common
    /// subexpressions.
    pub fn subst_all(&mut self, roots: &[ExprId], map: &BTreeMap<SymId, ExprId>) -> Vec<ExprId> {
        let Some(max) = map.keys().next_back() else {
            return roots.to_vec();
        };
        let mut keys = vec![0u64; max.index() / 64 + 1];
        for s in map.keys() {
            keys[s.index() / 64] |= 1 << (s.index() % 64);
        }
        let todo = self.collect_sorted(roots, |n| self.mentions_any(n, &keys));
        let mut done: FxHashMap<ExprId, ExprId> = FxHashMap::default();
        for n in todo {
            let node = self.node(n).clone();
            let result = match node {
                Node::Sym(s) => map[&s],
                _ => {
                    let children: Vec<ExprId> = node
                        .children()
                        .map(|c| done.get(&c).copied().unwrap_or(c))
                        .collect();
                    self.with_children(&node, &children)
                }
            };
            done.insert(n, result);
        }
        roots
            .iter()
            .map(|r| done.get(r).copied().unwrap_or(*r))
            .collect()
    }
}
