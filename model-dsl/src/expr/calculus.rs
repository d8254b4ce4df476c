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
    /// `b'`, one of the two one-sided derivatives, rather than 0.
    pub fn diff(&mut self, e: ExprId, s: SymId) -> ExprId {
        if !self.depends_on(e, s) {
            return self.zero;
        }
        if let Some(&d) = self.diff_memo.get(&(e, s)) {
            return d;
        }
        let todo = {
            let memo = &self.diff_memo;
            self.collect_sorted(&[e], |n| {
                self.depends_on(n, s) && !memo.contains_key(&(n, s))
            })
        };
        for n in todo {
            let d = self.diff_node(n, s);
            self.diff_memo.insert((n, s), d);
        }
        self.diff_memo[&(e, s)]
    }

    /// The derivative of a child whose own derivative is memoised (or zero).
    fn diff_child(&self, c: ExprId, s: SymId) -> ExprId {
        if self.depends_on(c, s) {
            self.diff_memo[&(c, s)]
        } else {
            self.zero
        }
    }

    fn diff_node(&mut self, n: ExprId, s: SymId) -> ExprId {
        match self.node(n).clone() {
            Node::Rational(_) | Node::Float(_) | Node::Pi => self.zero,
            Node::Sym(t) => {
                if t == s {
                    self.one
                } else {
                    self.zero
                }
            }
            Node::Add(terms) => {
                let ds: Vec<ExprId> = terms.iter().map(|&t| self.diff_child(t, s)).collect();
                self.sum(&ds)
            }
            Node::Mul(factors) => {
                let mut terms = Vec::new();
                for (i, &f) in factors.iter().enumerate() {
                    if !self.depends_on(f, s) {
                        continue;
                    }
                    let mut fs = factors.to_vec();
                    fs[i] = self.diff_child(f, s);
                    terms.push(self.product(&fs));
                }
                self.sum(&terms)
            }
            Node::Pow(u, v) => {
                let du = self.diff_child(u, s);
                if !self.depends_on(v, s) {
                    let m = self.minus_one;
                    let v1 = self.add(v, m);
                    let p = self.pow(u, v1);
                    self.product(&[v, p, du])
                } else {
                    let dv = self.diff_child(v, s);
                    let ln_u = self.ln(u);
                    let t1 = self.mul(dv, ln_u);
                    let m = self.minus_one;
                    let inv_u = self.pow(u, m);
                    let t2 = self.product(&[v, du, inv_u]);
                    let inner = self.add(t1, t2);
                    self.mul(n, inner)
                }
            }
            Node::Call(f, args) => self.diff_call(n, f, &args, s),
        }
    }

    fn diff_call(&mut self, n: ExprId, f: Func, args: &[ExprId], s: SymId) -> ExprId {
        let u = args[0];
        let du = self.diff_child(u, s);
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
            Func::Ln => {
                let m = self.minus_one;
                self.pow(u, m)
            }
            Func::Abs => self.call(Func::Sign, &[u]),
            Func::Sign | Func::Step => self.zero,
            Func::Min | Func::Max => {
                let (a, b) = (args[0], args[1]);
                let db = self.diff_child(b, s);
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
