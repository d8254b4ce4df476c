//! Simplification for display: an expression equal to a given one by exact symbolic identities
//! that reads shorter, for the printed equations and energies only (the numeric code paths
//! never see it).
//!
//! This module owns [`ExprPool::tidy`]. It works bottom-up over the expression's nodes; at each
//! sum it compares a few candidate arrangements by their (estimated) printed length and keeps
//! the shortest, the unchanged sum on ties:
//!
//! - the sum as built from its tidied terms;
//! - the sum expanded (bounded: a sum whose expansion would have more than
//!   [`MAX_EXPANDED_TERMS`] terms, or once the call's budget is spent, is not expanded), so
//!   that terms that cancel vanish and like terms are collected by the canonical constructors;
//! - in either, `c·R·sin²u + d·R·cos²u` rewritten as `c·R + (d − c)·R·cos²u` (for exact
//!   rational `c`, `d`; for floats only when `c = d`, which gives `c·R`);
//! - terms collected by their part in the *variables* (the symbols that are not parameters),
//!   `a·x² + b·x²` as `(a + b)·x²`;
//! - common parameter factors taken out of groups of terms, `L_s·a + L_s·b` as `L_s·(a + b)`,
//!   greedily (the factor shared by the most terms first, ties to the longer factor, then the
//!   lower id), only where it shortens the group and never over terms whose rational
//!   coefficients have different denominators (which would print as `l*(420*a - 105*b)/420`).
//!
//! Float constants that equal a closed form to the last bits (a rational with a small
//! denominator, such a rational times π, √2 or √3) become that closed form, so that
//! `1.0471975511965976` prints as `pi/3`; so do rationals with long denominators (decimal
//! literals read exactly: `1.0471975511965976` is `1308996938995747/1250000000000000`), which
//! otherwise print as their decimal when that is exact.
//!
//! Every rewrite is an identity of real arithmetic (up to the rounding of floats), so the
//! result evaluates to the same value as the input wherever the input is defined (and, through
//! the canonical constructors, may be defined where the input is not: the expansion of
//! `(sqrt(x) + 1)·(sqrt(x) - 1)` is `x - 1`, see "What the canonical form assumes" in the
//! module doc of `expr`); the closed forms of floats differ from them by at most two units in
//! the last place, for display. This is
//! checked by a property test (`model-dsl/tests/roundtrip.rs`) through the printer and the
//! parser. The work is bounded: expansion by term counts, factoring by the number of terms.

use super::number::{Num, Rational};
use super::pool::FxHashMap;
use super::{ExprId, ExprPool, Func, Node, SymId};

/// A sum is expanded for display only if its expansion has at most this many terms.
pub const MAX_EXPANDED_TERMS: usize = 2_000;

/// The total number of expanded terms one [`ExprPool::tidy_all`] call may produce.
const EXPANSION_BUDGET: usize = 200_000;

/// Sums with more terms than this are not factored (factoring is quadratic in the terms).
const MAX_FACTOR_TERMS: usize = 400;

/// Largest denominator of a rational recognised in a float.
const MAX_DENOMINATOR: i64 = 1_000;

impl ExprPool {
    /// `e` simplified for display; see the module doc of `tidy`. `is_parameter` tells which
    /// symbols may be factored out of sums (the others are the variables terms are collected
    /// by).
    pub fn tidy(&mut self, e: ExprId, is_parameter: &dyn Fn(SymId) -> bool) -> ExprId {
        self.tidy_all(&[e], is_parameter)[0]
    }

    /// [`tidy`](Self::tidy) of several expressions, sharing the work on common subexpressions.
    pub fn tidy_all(
        &mut self,
        roots: &[ExprId],
        is_parameter: &dyn Fn(SymId) -> bool,
    ) -> Vec<ExprId> {
        let mut variables = vec![0u64; self.n_symbols() / 64 + 1];
        for s in self.symbols() {
            if !is_parameter(s) {
                variables[s.index() / 64] |= 1 << (s.index() % 64);
            }
        }
        let mut tidier = Tidier {
            variables,
            memo: FxHashMap::default(),
            cost: FxHashMap::default(),
            terms: FxHashMap::default(),
            budget: EXPANSION_BUDGET,
        };
        roots.iter().map(|&r| tidier.tidy(self, r)).collect()
    }
}

struct Tidier {
    /// Bit set of the variable symbols.
    variables: Vec<u64>,
    memo: FxHashMap<ExprId, ExprId>,
    cost: FxHashMap<ExprId, usize>,
    /// Estimated number of terms of a node's expansion (saturating).
    terms: FxHashMap<ExprId, usize>,
    budget: usize,
}

/// A term as numeric coefficient times factors (none of them a number).
struct Term {
    coeff: Num,
    factors: Vec<ExprId>,
}

impl Tidier {
    fn tidy(&mut self, pool: &mut ExprPool, root: ExprId) -> ExprId {
        for n in pool.postorder(&[root]) {
            if self.memo.contains_key(&n) {
                continue;
            }
            let node = pool.node(n).clone();
            let children: Vec<ExprId> = node.children().map(|c| self.memo[&c]).collect();
            let t = match node {
                Node::Rational(r) if r.den() > MAX_DENOMINATOR => {
                    long_rational(pool, r).unwrap_or(n)
                }
                Node::Rational(_) | Node::Pi | Node::Sym(_) => n,
                Node::Float(x) => closed_form(pool, x.value()).unwrap_or(n),
                Node::Add(_) => {
                    let built = pool.sum(&children);
                    self.arrange_sum(pool, built)
                }
                Node::Mul(_) => pool.product(&children),
                Node::Pow(..) => pool.pow(children[0], children[1]),
                Node::Call(f, _) => pool.call(f, &children),
            };
            self.memo.insert(n, t);
        }
        self.memo[&root]
    }

    /// The shortest of the candidate arrangements of a sum (see the module doc).
    fn arrange_sum(&mut self, pool: &mut ExprPool, built: ExprId) -> ExprId {
        if !matches!(pool.node(built), Node::Add(_)) {
            return built;
        }
        let mut best = built;
        let mut best_cost = self.cost(pool, built);
        let mut consider = |this: &mut Self, pool: &mut ExprPool, candidate: ExprId| {
            let c = this.cost(pool, candidate);
            if c < best_cost {
                best = candidate;
                best_cost = c;
            }
        };
        let rearranged = self.rearrange(pool, built);
        consider(self, pool, rearranged);
        let n = self.expanded_terms(pool, built);
        if n <= MAX_EXPANDED_TERMS && n <= self.budget {
            self.budget -= n;
            let expanded = pool.expand(built);
            consider(self, pool, expanded);
            let rearranged = self.rearrange(pool, expanded);
            consider(self, pool, rearranged);
        }
        best
    }

    /// The Pythagorean identity, collection by variables and factoring, on one sum.
    fn rearrange(&mut self, pool: &mut ExprPool, e: ExprId) -> ExprId {
        let Node::Add(terms) = pool.node(e) else {
            return e;
        };
        let terms = terms.to_vec();
        let terms = pythagoras(pool, &terms);
        let terms = self.collect_by_variables(pool, &terms);
        self.factor(pool, &terms)
    }

    fn is_variable_free(&self, pool: &ExprPool, e: ExprId) -> bool {
        !pool.mentions_any(e, &self.variables)
    }

    /// Terms with equal variable parts, merged: `a·x + b·x = (a + b)·x`, the coefficient
    /// factored.
    fn collect_by_variables(&mut self, pool: &mut ExprPool, terms: &[ExprId]) -> Vec<ExprId> {
        let mut groups: Vec<(Vec<ExprId>, Vec<ExprId>)> = Vec::new();
        let mut index: FxHashMap<Vec<ExprId>, usize> = FxHashMap::default();
        for &t in terms {
            let term = split(pool, t);
            let (vars, params): (Vec<ExprId>, Vec<ExprId>) = term
                .factors
                .iter()
                .partition(|&&f| !self.is_variable_free(pool, f));
            let mut coefficient = params;
            coefficient.push(pool.number(term.coeff));
            let coefficient = pool.product(&coefficient);
            match index.get(&vars) {
                Some(&i) => groups[i].1.push(coefficient),
                None => {
                    index.insert(vars.clone(), groups.len());
                    groups.push((vars, vec![coefficient]));
                }
            }
        }
        if groups.len() == terms.len() {
            return terms.to_vec();
        }
        let mut out = Vec::with_capacity(groups.len());
        for (vars, coefficients) in groups {
            let c = if coefficients.len() == 1 {
                coefficients[0]
            } else {
                let s = pool.sum(&coefficients);
                match pool.node(s) {
                    Node::Add(ts) => {
                        let ts = ts.to_vec();
                        self.factor(pool, &ts)
                    }
                    _ => s,
                }
            };
            let mut factors = vars;
            factors.push(c);
            out.push(pool.product(&factors));
        }
        out
    }

    /// The sum of `terms` with common parameter factors taken out where that shortens it.
    fn factor(&mut self, pool: &mut ExprPool, terms: &[ExprId]) -> ExprId {
        if terms.len() < 2 || terms.len() > MAX_FACTOR_TERMS {
            return pool.sum(terms);
        }
        let split_terms: Vec<Term> = terms.iter().map(|&t| split(pool, t)).collect();
        // The candidate factor shared by the most terms (then the longest, then the lowest id).
        let mut counts: FxHashMap<ExprId, usize> = FxHashMap::default();
        for t in &split_terms {
            let mut seen: Vec<ExprId> = Vec::new();
            for &f in &t.factors {
                if self.is_variable_free(pool, f) && !seen.contains(&f) {
                    seen.push(f);
                    *counts.entry(f).or_default() += 1;
                }
            }
        }
        let mut candidates: Vec<(usize, usize, ExprId)> = counts
            .into_iter()
            .filter(|&(_, n)| n >= 2)
            .map(|(f, n)| (n, self.cost(pool, f), f))
            .collect();
        candidates.sort_by(|a, b| b.0.cmp(&a.0).then(b.1.cmp(&a.1)).then(a.2.cmp(&b.2)));
        for &(_, _, best) in candidates.iter().take(4) {
            let (group, rest): (Vec<usize>, Vec<usize>) =
                (0..terms.len()).partition(|&i| split_terms[i].factors.contains(&best));
            // Rational coefficients with different denominators would be brought to a common
            // one (`l*(420*a - 105*b)/420`): not factored.
            let denominator = |i: usize| match split_terms[i].coeff {
                Num::Rat(r) => Some(r.den()),
                Num::Float(_) => None,
            };
            let denominators: Vec<i64> = group.iter().filter_map(|&i| denominator(i)).collect();
            if denominators.windows(2).any(|w| w[0] != w[1]) {
                continue;
            }
            // The factors every term of the group has (with multiplicity), and the coefficient
            // when it is the same in all.
            let mut common = split_terms[group[0]].factors.clone();
            common.retain(|&f| self.is_variable_free(pool, f));
            for &i in &group[1..] {
                let mut available = split_terms[i].factors.clone();
                common.retain(|f| match available.iter().position(|g| g == f) {
                    Some(p) => {
                        available.remove(p);
                        true
                    }
                    None => false,
                });
            }
            let first_coeff = split_terms[group[0]].coeff;
            let same_coeff =
                group.iter().all(|&i| split_terms[i].coeff == first_coeff) && !first_coeff.is_one();
            let inner: Vec<ExprId> = group
                .iter()
                .map(|&i| {
                    let mut factors = split_terms[i].factors.clone();
                    for f in &common {
                        let p = factors
                            .iter()
                            .position(|g| g == f)
                            .expect("a common factor");
                        factors.remove(p);
                    }
                    if !same_coeff {
                        factors.push(pool.number(split_terms[i].coeff));
                    }
                    pool.product(&factors)
                })
                .collect();
            let mut factors = common;
            if same_coeff {
                factors.push(pool.number(first_coeff));
            }
            // Decided on the grouping with the inner sum as it is, so that only the accepted
            // candidate recurses (factoring the inner sum further only shortens it): the work
            // stays polynomial in the number of terms.
            let inner_sum = pool.sum(&inner);
            factors.push(inner_sum);
            let grouped = pool.product(&factors);
            let group_terms: Vec<ExprId> = group.iter().map(|&i| terms[i]).collect();
            let plain = pool.sum(&group_terms);
            if self.cost(pool, grouped) >= self.cost(pool, plain) {
                continue;
            }
            let inner = self.factor(pool, &inner);
            factors.pop();
            factors.push(inner);
            let grouped = pool.product(&factors);
            let rest_terms: Vec<ExprId> = rest.iter().map(|&i| terms[i]).collect();
            let rest = self.factor(pool, &rest_terms);
            // A grouped term is a product with a non-numeric factor, so the sum keeps it whole.
            return pool.sum(&[grouped, rest]);
        }
        pool.sum(terms)
    }

    /// The number of terms `pool.expand(e)` would produce before collecting (saturating).
    fn expanded_terms(&mut self, pool: &ExprPool, e: ExprId) -> usize {
        if let Some(&n) = self.terms.get(&e) {
            return n;
        }
        let n = match pool.node(e) {
            Node::Add(ts) => ts.iter().fold(0usize, |acc, &t| {
                acc.saturating_add(self.expanded_terms(pool, t))
            }),
            Node::Mul(fs) => fs.iter().fold(1usize, |acc, &f| {
                acc.saturating_mul(self.expanded_terms(pool, f))
            }),
            Node::Pow(base, exponent) => {
                match pool.as_rational(*exponent).and_then(|r| r.to_integer()) {
                    Some(k) if k > 1 => {
                        let b = self.expanded_terms(pool, *base);
                        let k = u32::try_from(k).unwrap_or(u32::MAX);
                        b.checked_pow(k).unwrap_or(usize::MAX)
                    }
                    _ => 1,
                }
            }
            _ => 1,
        };
        self.terms.insert(e, n);
        n
    }

    /// About the printed length of `e` (memoised, saturating).
    fn cost(&mut self, pool: &ExprPool, e: ExprId) -> usize {
        if let Some(&c) = self.cost.get(&e) {
            return c;
        }
        let sum = |this: &mut Self, xs: &[ExprId]| {
            xs.iter()
                .fold(0usize, |acc, &x| acc.saturating_add(this.cost(pool, x)))
        };
        let c = match pool.node(e) {
            Node::Rational(r) => r.to_string().len(),
            Node::Float(x) => format!("{:?}", x.value()).len(),
            Node::Pi => 2,
            Node::Sym(s) => pool.symbol_name(*s).len(),
            Node::Add(ts) => sum(self, ts).saturating_add(3 * (ts.len() - 1)),
            Node::Mul(fs) => {
                let parens = fs
                    .iter()
                    .filter(|&&f| matches!(pool.node(f), Node::Add(_)))
                    .count();
                let one = match pool.as_num(fs[0]) {
                    Some(n) if n.abs().is_one() => 2,
                    _ => 0,
                };
                sum(self, fs)
                    .saturating_add(fs.len() - 1 + 2 * parens)
                    .saturating_sub(one)
            }
            Node::Pow(base, exponent) => {
                let parens = if matches!(pool.node(*base), Node::Add(_) | Node::Mul(_)) {
                    2
                } else {
                    0
                };
                let b = self.cost(pool, *base);
                let x = self.cost(pool, *exponent);
                b.saturating_add(x).saturating_add(1 + parens)
            }
            Node::Call(f, args) => sum(self, args)
                .saturating_add(f.name().len() + 1 + args.len())
                .saturating_add(usize::from(matches!(f, Func::Min | Func::Max))),
        };
        self.cost.insert(e, c);
        c
    }
}

/// `t` as coefficient times non-numeric factors.
fn split(pool: &ExprPool, t: ExprId) -> Term {
    match pool.node(t) {
        Node::Mul(fs) => match pool.as_num(fs[0]) {
            Some(c) => Term {
                coeff: c,
                factors: fs[1..].to_vec(),
            },
            None => Term {
                coeff: Num::ONE,
                factors: fs.to_vec(),
            },
        },
        _ => match pool.as_num(t) {
            Some(c) => Term {
                coeff: c,
                factors: Vec::new(),
            },
            None => Term {
                coeff: Num::ONE,
                factors: vec![t],
            },
        },
    }
}

/// `sin(u)^2` or `cos(u)^2` as (is it a sine, u).
fn trig_square(pool: &ExprPool, f: ExprId) -> Option<(bool, ExprId)> {
    let Node::Pow(base, exponent) = pool.node(f) else {
        return None;
    };
    if pool.as_rational(*exponent) != Rational::integer(2) {
        return None;
    }
    match pool.node(*base) {
        Node::Call(Func::Sin, args) => Some((true, args[0])),
        Node::Call(Func::Cos, args) => Some((false, args[0])),
        _ => None,
    }
}

/// `c·R·sin²u + d·R·cos²u = c·R + (d − c)·R·cos²u` on the terms of a sum (for floats only
/// with `c = d`); the terms of the result, not yet summed.
fn pythagoras(pool: &mut ExprPool, terms: &[ExprId]) -> Vec<ExprId> {
    // (u, the other factors) → index of the sine term.
    let mut sines: FxHashMap<(ExprId, Vec<ExprId>), usize> = FxHashMap::default();
    let split_terms: Vec<Term> = terms.iter().map(|&t| split(pool, t)).collect();
    let others = |t: &Term, at: usize| -> Vec<ExprId> {
        let mut fs = t.factors.clone();
        fs.remove(at);
        fs
    };
    for (i, t) in split_terms.iter().enumerate() {
        for (k, &f) in t.factors.iter().enumerate() {
            if let Some((true, u)) = trig_square(pool, f) {
                sines.entry((u, others(t, k))).or_insert(i);
            }
        }
    }
    if sines.is_empty() {
        return terms.to_vec();
    }
    let mut out: Vec<Option<ExprId>> = terms.iter().map(|&t| Some(t)).collect();
    let mut extra = Vec::new();
    for (j, t) in split_terms.iter().enumerate() {
        if out[j].is_none() {
            continue;
        }
        for (k, &f) in t.factors.iter().enumerate() {
            let Some((false, u)) = trig_square(pool, f) else {
                continue;
            };
            let rest = others(t, k);
            let Some(&i) = sines.get(&(u, rest.clone())) else {
                continue;
            };
            if out[i].is_none() || i == j {
                continue;
            }
            let (c, d) = (split_terms[i].coeff, t.coeff);
            let difference = match (c, d) {
                (Num::Rat(c), Num::Rat(d)) => d.checked_sub(c).map(Num::Rat),
                _ if c == d => Some(Num::ZERO),
                _ => None,
            };
            let Some(difference) = difference else {
                continue;
            };
            let r = pool.product(&rest);
            let cn = pool.number(c);
            extra.push(pool.mul(cn, r));
            if !difference.is_zero() {
                let dn = pool.number(difference);
                extra.push(pool.product(&[dn, r, f]));
            }
            out[i] = None;
            out[j] = None;
            break;
        }
    }
    out.into_iter().flatten().chain(extra).collect()
}

/// The exact constant a float stands for, when it matches one to the last bits: a rational
/// `p/q` with `q ≤ 1000`, or such a rational times π, √2 or √3.
fn closed_form(pool: &mut ExprPool, x: f64) -> Option<ExprId> {
    if !x.is_finite() || x == 0.0 {
        return None;
    }
    if let Some(r) = rational_near(x) {
        return Some(pool.rational(r.num(), r.den()));
    }
    let pi = pool.pi();
    let two = pool.int(2);
    let three = pool.int(3);
    let sqrt2 = pool.sqrt(two);
    let sqrt3 = pool.sqrt(three);
    for (unit, value) in [
        (pi, std::f64::consts::PI),
        (sqrt2, std::f64::consts::SQRT_2),
        (sqrt3, 3f64.sqrt()),
    ] {
        if let Some(r) = rational_near(x / value)
            && close(r.to_f64() * value, x)
        {
            let c = pool.rational(r.num(), r.den());
            return Some(pool.mul(c, unit));
        }
    }
    None
}

/// A rational with a long denominator, as a decimal literal of the model language reads
/// (`1.0471975511965976` is `1308996938995747/1250000000000000`): the closed form its value
/// matches to the last bits (`pi/3`), else, when it is exactly the shortest decimal of its
/// `f64`, a float node, which prints as that decimal (and reads back as this rational).
fn long_rational(pool: &mut ExprPool, r: Rational) -> Option<ExprId> {
    let x = r.to_f64();
    if let Some(c) = closed_form(pool, x) {
        return Some(c);
    }
    let text = format!("{x:?}");
    (Rational::from_decimal(&text)? == r).then(|| pool.float(x))
}

/// Whether `a` and `b` differ by at most two units in the last place.
fn close(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 2.0 * f64::EPSILON * a.abs().max(b.abs())
}

/// The rational with the smallest denominator `q ≤ MAX_DENOMINATOR` within two ulps of `x`
/// (by the continued fraction of `x`), if any.
fn rational_near(x: f64) -> Option<Rational> {
    if x.abs() > 1e12 || x.abs() < 1e-6 {
        return None;
    }
    // Convergents h/k of the continued fraction of x.
    let (mut h0, mut h1) = (0i64, 1i64);
    let (mut k0, mut k1) = (1i64, 0i64);
    let mut rest = x;
    for _ in 0..40 {
        let a = rest.floor();
        if a.abs() > 1e12 {
            return None;
        }
        let a = a as i64;
        let h = a.checked_mul(h1)?.checked_add(h0)?;
        let k = a.checked_mul(k1)?.checked_add(k0)?;
        if k > MAX_DENOMINATOR {
            return None;
        }
        if close(h as f64 / k as f64, x) {
            return Rational::new(h, k);
        }
        (h0, h1, k0, k1) = (h1, h, k1, k);
        let frac = rest - a as f64;
        if frac == 0.0 {
            return None;
        }
        rest = 1.0 / frac;
    }
    None
}
