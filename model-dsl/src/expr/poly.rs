//! Polynomial expansion and the decomposition of an expression into monomials of chosen
//! symbols.
//!
//! This module owns `expand` (distribution of products over sums), `polynomial_terms` and its
//! lazy form `lazy_polynomial_terms`; it leaves function calls and the bases of negative or
//! non-integer powers alone, so an expanded expression is a sum of products whose factors are
//! atoms, calls, or such powers.
//!
//! The lazy form exists for integrands of assumed modes: `(v + Σₖ φₖ·q̇ₖ)²` has N² monomials
//! φⱼφₖ, of which the integration keeps only the few whose integral is not zero (orthogonal
//! modes keep N). Expanding first would intern all N² coefficient nodes `q̇ⱼ·q̇ₖ`; the lazy form
//! keeps each coefficient as a list of unbuilt products until the caller asks for it.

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

/// What stops [`ExprPool::lazy_polynomial_terms`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ExpansionError {
    /// The expression is not a polynomial in the requested symbols.
    #[error(transparent)]
    NotPolynomial(#[from] NotPolynomial),
    /// Expanding would produce more terms than allowed.
    #[error("expanding {at:?} would produce {terms} terms (more than {limit})")]
    TooManyTerms {
        /// The product or power whose expansion is too large.
        at: ExprId,
        /// The number of terms its expansion would have, before collecting like monomials
        /// (saturating).
        terms: usize,
        /// The limit that was asked for.
        limit: usize,
    },
}

/// One monomial of a lazily expanded polynomial: `Π vars[i]^p` for the `(i, p)` of
/// `exponents`, times a coefficient that is the sum of `products`, each a list of factors free
/// of the variables, not yet built into the pool ([`ExprPool::lazy_coefficient`] builds it).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LazyTerm {
    /// `(variable index, power)` with ascending indices and powers ≥ 1.
    pub exponents: Vec<(usize, u32)>,
    products: Vec<Vec<ExprId>>,
}

/// A polynomial as unbuilt terms, each a sparse exponent vector and the factors of its
/// coefficient (before collecting like monomials).
type LazyPolynomial = Vec<(Vec<(usize, u32)>, Vec<ExprId>)>;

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
        // Collecting powers can recreate a sum (`(x + 1)^(1/2)·(x + 1)^(1/2) = x + 1`, which
        // extends the domain to x < -1, see "What the canonical form assumes" in the module
        // doc of `expr`); such a sum is smaller than the product it came from, so expanding it
        // again terminates.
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

    /// `e` as monomials in `vars` with unbuilt coefficients, in ascending lexicographic order
    /// of their (dense) exponent vectors, one per exponent vector.
    ///
    /// The same decomposition as [`polynomial_terms`](Self::polynomial_terms), but the
    /// coefficients are only interned by [`lazy_coefficient`](Self::lazy_coefficient), for the
    /// monomials the caller keeps: the pool does not grow with the monomials it drops.
    /// Subexpressions free of `vars` are not expanded (they are factors of coefficients).
    /// Fails with [`ExpansionError::TooManyTerms`] before any product would give more than
    /// `max_terms` terms, so that a high power of a long sum is refused instead of exhausting
    /// time and memory; a coefficient of zero is not detected (it is built as zero).
    pub fn lazy_polynomial_terms(
        &mut self,
        e: ExprId,
        vars: &[SymId],
        max_terms: usize,
    ) -> Result<Vec<LazyTerm>, ExpansionError> {
        let mut keys = vec![0u64; vars.iter().map(|v| v.index() / 64 + 1).max().unwrap_or(0)];
        for v in vars {
            keys[v.index() / 64] |= 1 << (v.index() % 64);
        }
        let mut memo: FxHashMap<ExprId, LazyPolynomial> = FxHashMap::default();
        let order = self.postorder(&[e]);
        for n in order {
            if !self.mentions_any(n, &keys) {
                continue;
            }
            let child = |memo: &FxHashMap<ExprId, LazyPolynomial>, c: ExprId| -> LazyPolynomial {
                match memo.get(&c) {
                    Some(p) => p.clone(),
                    None => vec![(Vec::new(), vec![c])],
                }
            };
            let poly = match self.node(n).clone() {
                Node::Sym(s) => {
                    let i = vars
                        .iter()
                        .position(|&v| v == s)
                        .expect("a mentioned variable");
                    vec![(vec![(i, 1)], Vec::new())]
                }
                Node::Add(terms) => {
                    let sum: LazyPolynomial = terms.iter().flat_map(|&t| child(&memo, t)).collect();
                    if sum.len() > max_terms {
                        return Err(ExpansionError::TooManyTerms {
                            at: n,
                            terms: sum.len(),
                            limit: max_terms,
                        });
                    }
                    sum
                }
                Node::Mul(factors) => {
                    let mut acc: LazyPolynomial = vec![(Vec::new(), Vec::new())];
                    for &f in factors.iter() {
                        acc = lazy_product(&acc, &child(&memo, f), n, max_terms)?;
                    }
                    acc
                }
                Node::Pow(base, exponent) => {
                    let power = self
                        .as_rational(exponent)
                        .and_then(|r| r.to_integer())
                        .filter(|&p| p >= 1);
                    let (Some(power), false) = (power, self.mentions_any(exponent, &keys)) else {
                        return Err(NotPolynomial { offending: n }.into());
                    };
                    let base = child(&memo, base);
                    let mut acc = base.clone();
                    for _ in 1..power {
                        acc = lazy_product(&acc, &base, n, max_terms)?;
                    }
                    acc
                }
                Node::Call(..) | Node::Rational(_) | Node::Float(_) | Node::Pi => {
                    return Err(NotPolynomial { offending: n }.into());
                }
            };
            memo.insert(n, poly);
        }
        let poly = memo
            .remove(&e)
            .unwrap_or_else(|| vec![(Vec::new(), vec![e])]);
        let mut by_exponents: BTreeMap<Vec<u32>, LazyTerm> = BTreeMap::new();
        for (exponents, factors) in poly {
            let mut dense = vec![0u32; vars.len()];
            for &(i, p) in &exponents {
                dense[i] = p;
            }
            by_exponents
                .entry(dense)
                .or_insert_with(|| LazyTerm {
                    exponents,
                    products: Vec::new(),
                })
                .products
                .push(factors);
        }
        Ok(by_exponents.into_values().collect())
    }

    /// The coefficient of a [`LazyTerm`], built and expanded, so that it has the form
    /// [`polynomial_terms`](Self::polynomial_terms) gives it.
    pub fn lazy_coefficient(&mut self, term: &LazyTerm) -> ExprId {
        let products: Vec<ExprId> = term.products.iter().map(|p| self.product(p)).collect();
        let sum = self.sum(&products);
        self.expand(sum)
    }
}

/// The product of two lazy polynomials, refused when it would have more than `max_terms` terms.
fn lazy_product(
    a: &LazyPolynomial,
    b: &LazyPolynomial,
    at: ExprId,
    max_terms: usize,
) -> Result<LazyPolynomial, ExpansionError> {
    let terms = a.len().saturating_mul(b.len());
    if terms > max_terms {
        return Err(ExpansionError::TooManyTerms {
            at,
            terms,
            limit: max_terms,
        });
    }
    let mut out = Vec::with_capacity(terms);
    for (ea, fa) in a {
        for (eb, fb) in b {
            let mut exponents = Vec::with_capacity(ea.len() + eb.len());
            let (mut i, mut j) = (0, 0);
            while i < ea.len() || j < eb.len() {
                match (ea.get(i), eb.get(j)) {
                    (Some(&(va, pa)), Some(&(vb, pb))) if va == vb => {
                        exponents.push((va, pa + pb));
                        i += 1;
                        j += 1;
                    }
                    (Some(&x), Some(&(vb, _))) if x.0 < vb => {
                        exponents.push(x);
                        i += 1;
                    }
                    (Some(&x), None) => {
                        exponents.push(x);
                        i += 1;
                    }
                    (_, Some(&y)) => {
                        exponents.push(y);
                        j += 1;
                    }
                    (None, None) => unreachable!("the loop condition"),
                }
            }
            let mut factors = Vec::with_capacity(fa.len() + fb.len());
            factors.extend_from_slice(fa);
            factors.extend_from_slice(fb);
            out.push((exponents, factors));
        }
    }
    Ok(out)
}
