//! Polynomial expansion and the decomposition of an expression into monomials of chosen
//! symbols.
//!
//! This module owns `expand` (distribution of products over sums) and `polynomial_terms`; it
//! leaves function calls and the bases of negative or non-integer powers alone, so an expanded
//! expression is a sum of products whose factors are atoms, calls, or such powers.

use std::collections::BTreeMap;

use super::pool::FxHashMap;
use super::{ExprId, ExprPool, Node, SymId};

/// An expression is not a polynomial in the requested symbols: one of them occurs inside a
/// function call, a negative or non-integer power, or a power with a symbolic exponent.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("expression is not polynomial in the requested symbols (offending factor {offending:?})")]
pub struct NotPolynomial {
    /// The offending factor of the expanded expression.
    pub offending: ExprId,
}

impl ExprPool {
    /// Distributes products over sums and positive integer powers of sums, recursively.
    ///
    /// Function calls are kept as they are (their arguments are not expanded), and so are the
    /// bases of negative, non-integer or symbolic powers (`1/(x + 1)^2` is already expanded).
    pub fn expand(&mut self, e: ExprId) -> ExprId {
        let mut memo = FxHashMap::default();
        self.expand_memo(e, &mut memo)
    }

    fn expand_memo(&mut self, e: ExprId, memo: &mut FxHashMap<ExprId, ExprId>) -> ExprId {
        if let Some(&done) = memo.get(&e) {
            return done;
        }
        let result = match self.node(e).clone() {
            Node::Add(terms) => {
                let expanded: Vec<ExprId> =
                    terms.iter().map(|&t| self.expand_memo(t, memo)).collect();
                self.sum(&expanded)
            }
            Node::Mul(factors) => {
                let expanded: Vec<ExprId> =
                    factors.iter().map(|&f| self.expand_memo(f, memo)).collect();
                self.distribute(&expanded, memo)
            }
            Node::Pow(base, exponent) => {
                let n = self.as_rational(exponent).and_then(|r| r.to_integer());
                match n {
                    Some(n) if n > 1 => {
                        let base = self.expand_memo(base, memo);
                        if matches!(self.node(base), Node::Add(_)) {
                            let copies = vec![base; n as usize];
                            self.distribute(&copies, memo)
                        } else {
                            self.pow(base, exponent)
                        }
                    }
                    _ => e,
                }
            }
            Node::Rational(_) | Node::Float(_) | Node::Pi | Node::Sym(_) | Node::Call(..) => e,
        };
        memo.insert(e, result);
        result
    }

    /// The expanded product of already expanded factors.
    fn distribute(&mut self, factors: &[ExprId], memo: &mut FxHashMap<ExprId, ExprId>) -> ExprId {
        let mut acc: Vec<ExprId> = vec![self.one];
        for &f in factors {
            let terms: Vec<ExprId> = match self.node(f) {
                Node::Add(ts) => ts.to_vec(),
                _ => vec![f],
            };
            let mut next = Vec::with_capacity(acc.len() * terms.len());
            for &a in &acc {
                for &t in &terms {
                    next.push(self.mul(a, t));
                }
            }
            acc = next;
        }
        let total = self.sum(&acc);
        // Collecting powers can recreate a sum (`(x + 1)^(1/2)·(x + 1)^(1/2) = x + 1`); such a
        // sum is smaller than the product it came from, so expanding it again terminates.
        let reexpand = match self.node(total) {
            Node::Add(ts) => ts.iter().any(|&t| self.needs_expansion(t)),
            _ => self.needs_expansion(total),
        };
        if reexpand {
            self.expand_memo(total, memo)
        } else {
            total
        }
    }

    /// Whether a term still contains a sum as a factor or as the base of a positive integer
    /// power.
    fn needs_expansion(&self, t: ExprId) -> bool {
        let is_expandable = |f: ExprId| match self.node(f) {
            Node::Add(_) => true,
            Node::Pow(base, exponent) => {
                matches!(self.node(*base), Node::Add(_))
                    && self
                        .as_rational(*exponent)
                        .and_then(|r| r.to_integer())
                        .is_some_and(|n| n > 1)
            }
            _ => false,
        };
        match self.node(t) {
            Node::Mul(fs) => fs.iter().any(|&f| is_expandable(f)),
            _ => is_expandable(t) && !matches!(self.node(t), Node::Add(_)),
        }
    }

    /// `e` as `Σ coeff · Π vars[i]^exps[i]` with coefficients free of `vars`.
    ///
    /// The terms are in ascending lexicographic order of their exponent vectors, one term per
    /// exponent vector, zero coefficients dropped.
    pub fn polynomial_terms(
        &mut self,
        e: ExprId,
        vars: &[SymId],
    ) -> Result<Vec<(Vec<u32>, ExprId)>, NotPolynomial> {
        let expanded = self.expand(e);
        let terms: Vec<ExprId> = match self.node(expanded) {
            Node::Add(ts) => ts.to_vec(),
            _ => vec![expanded],
        };
        let mut by_exponents: BTreeMap<Vec<u32>, Vec<ExprId>> = BTreeMap::new();
        for t in terms {
            let factors: Vec<ExprId> = match self.node(t) {
                Node::Mul(fs) => fs.to_vec(),
                _ => vec![t],
            };
            let mut exponents = vec![0u32; vars.len()];
            let mut coefficient = Vec::new();
            for f in factors {
                let (base, power) = match self.node(f) {
                    Node::Pow(b, x) => (*b, self.as_rational(*x).and_then(|r| r.to_integer())),
                    _ => (f, Some(1)),
                };
                let var = match self.node(base) {
                    Node::Sym(s) => vars.iter().position(|v| v == s),
                    _ => None,
                };
                match (var, power) {
                    (Some(i), Some(p)) if p > 0 => {
                        let p = u32::try_from(p).map_err(|_| NotPolynomial { offending: f })?;
                        exponents[i] += p;
                    }
                    _ if vars.iter().any(|&v| self.depends_on(f, v)) => {
                        return Err(NotPolynomial { offending: f });
                    }
                    _ => coefficient.push(f),
                }
            }
            let c = self.product(&coefficient);
            by_exponents.entry(exponents).or_default().push(c);
        }
        let mut out = Vec::with_capacity(by_exponents.len());
        for (exponents, coefficients) in by_exponents {
            let c = self.sum(&coefficients);
            if !self.is_zero(c) {
                out.push((exponents, c));
            }
        }
        Ok(out)
    }
}
