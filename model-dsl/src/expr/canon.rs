//! The canonicalising constructors: the only way nodes other than leaves enter the pool.
//!
//! This module owns the canonical form described in the `expr` module doc (flattening, constant
//! folding, collection of like terms and powers, ordering); it knows nothing of calculus or
//! printing.

use super::number::{Num, Rational};
use super::{ExprId, ExprPool, Func, Node};

/// A safety net on the merge rounds of [`ExprPool::product`], which settle by themselves (see
/// there): far beyond any nesting of powers a model writes. Were it ever reached, the factors
/// still waiting would be kept in the product unmerged — a correct, if less canonical, result —
/// never dropped.
const MAX_PRODUCT_ROUNDS: usize = 10_000;

impl ExprPool {
    /// `a + b`.
    pub fn add(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.sum(&[a, b])
    }

    /// `a - b`.
    pub fn sub(&mut self, a: ExprId, b: ExprId) -> ExprId {
        let nb = self.neg(b);
        self.sum(&[a, nb])
    }

    /// `-a`, that is `(-1)·a`.
    pub fn neg(&mut self, a: ExprId) -> ExprId {
        let m = self.minus_one;
        self.product(&[m, a])
    }

    /// `a · b`.
    pub fn mul(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.product(&[a, b])
    }

    /// `a / b`, that is `a·b^(-1)`.
    pub fn div(&mut self, a: ExprId, b: ExprId) -> ExprId {
        let m = self.minus_one;
        let inv = self.pow(b, m);
        self.product(&[a, inv])
    }

    /// `base^n`.
    pub fn powi(&mut self, base: ExprId, n: i64) -> ExprId {
        let n = self.int(n);
        self.pow(base, n)
    }

    /// `a^(1/2)`.
    pub fn sqrt(&mut self, a: ExprId) -> ExprId {
        let half = self.rational(1, 2);
        self.pow(a, half)
    }

    /// `sin(a)`.
    pub fn sin(&mut self, a: ExprId) -> ExprId {
        self.call(Func::Sin, &[a])
    }
    /// `cos(a)`.
    pub fn cos(&mut self, a: ExprId) -> ExprId {
        self.call(Func::Cos, &[a])
    }
    /// `tan(a)`.
    pub fn tan(&mut self, a: ExprId) -> ExprId {
        self.call(Func::Tan, &[a])
    }
    /// `tanh(a)`.
    pub fn tanh(&mut self, a: ExprId) -> ExprId {
        self.call(Func::Tanh, &[a])
    }
    /// `exp(a)`.
    pub fn exp(&mut self, a: ExprId) -> ExprId {
        self.call(Func::Exp, &[a])
    }
    /// `ln(a)`.
    pub fn ln(&mut self, a: ExprId) -> ExprId {
        self.call(Func::Ln, &[a])
    }
    /// `abs(a)`.
    pub fn abs(&mut self, a: ExprId) -> ExprId {
        self.call(Func::Abs, &[a])
    }

    /// The sum of `terms` in canonical form (0 when empty).
    ///
    /// Cost O(k log k) in the number of terms after flattening: build long sums with one call,
    /// not with repeated `add`, which is quadratic.
    pub fn sum(&mut self, terms: &[ExprId]) -> ExprId {
        match terms {
            [] => return self.zero,
            [t] => return *t,
            _ => {}
        }
        let mut constant = Num::ZERO;
        let mut parts: Vec<(ExprId, Num)> = Vec::with_capacity(terms.len());
        for &t in terms {
            let (scale, inner) = match self.node(t) {
                Node::Add(_) => (Num::ONE, t),
                // A number times a sum, as a term of a sum, is flattened too: `-(x + 1)` is
                // kept as a product on its own, but `y - (x + 1)` is `y - x - 1`.
                Node::Mul(fs) if fs.len() == 2 && matches!(self.node(fs[1]), Node::Add(_)) => {
                    match self.as_num(fs[0]) {
                        Some(c) => (c, fs[1]),
                        None => (Num::ONE, t),
                    }
                }
                _ => (Num::ONE, t),
            };
            if let Node::Add(children) = self.node(inner) {
                let children = children.clone();
                for &c in children.iter() {
                    self.push_term(c, scale, &mut constant, &mut parts);
                }
            } else {
                self.push_term(t, Num::ONE, &mut constant, &mut parts);
            }
        }
        // A stable sort keeps the float summation order of equal rests deterministic.
        parts.sort_by_key(|&(rest, _)| (self.is_constant(rest), rest));
        let mut out = Vec::with_capacity(parts.len() + 1);
        let mut i = 0;
        while i < parts.len() {
            let rest = parts[i].0;
            let mut coeff = parts[i].1;
            let mut j = i + 1;
            while j < parts.len() && parts[j].0 == rest {
                coeff = coeff.add(parts[j].1);
                j += 1;
            }
            // Domain: `X - X = 0` also where X is undefined (`ln(x) - ln(x)` at x ≤ 0); an
            // identity wherever the sum as written is defined (see "What the canonical form
            // assumes" in the module doc of `expr`).
            if !coeff.is_zero() {
                out.push(self.scale(coeff, rest));
            }
            i = j;
        }
        if !constant.is_zero() {
            out.push(self.number(constant));
        }
        match out.len() {
            0 => self.zero,
            1 => out[0],
            _ => self.intern(Node::Add(out.into_boxed_slice())),
        }
    }

    fn push_term(
        &mut self,
        t: ExprId,
        scale: Num,
        constant: &mut Num,
        parts: &mut Vec<(ExprId, Num)>,
    ) {
        if let Some(n) = self.as_num(t) {
            *constant = constant.add(scale.mul(n));
        } else {
            let (coeff, rest) = self.split_coefficient(t);
            parts.push((rest, scale.mul(coeff)));
        }
    }

    /// A term as (numeric coefficient, rest): `3·x·y` is `(3, x·y)`, `x` is `(1, x)`.
    /// The rest of a canonical product is itself canonical (sorted, no coefficient).
    pub(crate) fn split_coefficient(&mut self, t: ExprId) -> (Num, ExprId) {
        if let Node::Mul(factors) = self.node(t)
            && let Some(c) = self.as_num(factors[0])
        {
            let rest = match &factors[1..] {
                [single] => *single,
                more => {
                    let more: Box<[ExprId]> = more.into();
                    self.intern(Node::Mul(more))
                }
            };
            return (c, rest);
        }
        (Num::ONE, t)
    }

    /// `coeff · rest` for a non-numeric `rest` without coefficient (as from `split_coefficient`).
    fn scale(&mut self, coeff: Num, rest: ExprId) -> ExprId {
        if coeff.is_one() {
            return rest;
        }
        let c = self.number(coeff);
        let factors: Box<[ExprId]> = match self.node(rest) {
            Node::Mul(fs) => std::iter::once(c).chain(fs.iter().copied()).collect(),
            _ => Box::new([c, rest]),
        };
        self.intern(Node::Mul(factors))
    }

    /// A sum as `content · primitive`: the content is the greatest common divisor of the
    /// terms' rational coefficients (the gcd of their numerators over the lcm of their
    /// denominators), with the sign of the first term, so that the primitive sum's first term
    /// is positive and its coefficients have no common factor: `2*x - 4*y` is `2·(x - 2*y)`,
    /// `-x/2 - y/3` is `(-1/6)·(3*x + 2*y)`.
    /// With a float coefficient only the sign is taken out (floats have no gcd); when a gcd
    /// would overflow, likewise.
    /// This is the canonical rule for a sum as a factor (in `product` and in `pow` with an
    /// integer exponent), the analogue of a primitive polynomial's content in computer algebra.
    pub(crate) fn sum_content(&mut self, s: ExprId) -> (Num, ExprId) {
        let Node::Add(terms) = self.node(s) else {
            return (Num::ONE, s);
        };
        let terms = terms.clone();
        let mut split: Vec<(Num, Option<ExprId>)> = Vec::with_capacity(terms.len());
        for &t in terms.iter() {
            split.push(match self.as_num(t) {
                Some(n) => (n, None),
                None => {
                    let (c, rest) = self.split_coefficient(t);
                    (c, Some(rest))
                }
            });
        }
        let negative = split[0].0.is_negative();
        let magnitude = rational_gcd(split.iter().map(|(c, _)| *c)).unwrap_or(Rational::ONE);
        let content = if negative { -magnitude } else { magnitude };
        if content.is_one() {
            return (Num::ONE, s);
        }
        let inverse = Num::Rat(content.checked_recip().expect("a gcd is not zero"));
        let scaled: Vec<ExprId> = split
            .into_iter()
            .map(|(c, rest)| {
                let c = c.mul(inverse);
                match rest {
                    Some(rest) => self.scale(c, rest),
                    None => self.number(c),
                }
            })
            .collect();
        (Num::Rat(content), self.sum(&scaled))
    }

    /// The sort key of a factor's base: π first, then by id.
    fn base_key(&self, base: ExprId) -> (bool, ExprId) {
        (!matches!(self.node(base), Node::Pi), base)
    }

    /// The product of `factors` in canonical form (1 when empty).
    ///
    /// Powers of one base are merged (`X^a·X^b = X^(a + b)`), and a merged power can expose new
    /// factors to merge: `(x·y)^(1/2)·(x·y)^(1/2)` is `x·y`, whose `x` may meet another `x`. So
    /// merging runs in rounds until no base repeats. The rounds end. Measure a base by the size
    /// of its tree without numbers, a product `c·f` of a number and one factor counting as `f`
    /// (so that a sum and its primitive part measure alike, and so do `2*x` and `x`).
    /// By the rules of [`pow`](Self::pow), merging the k ≥ 2 factors of a base B of measure s
    /// gives at most one factor whose base measures s (B, its primitive part, or `f` of
    /// `B = c·f`), and otherwise numbers and factors whose bases come from B's children, which
    /// measure less. So every merge makes the multiset of the measures of the factors strictly smaller
    /// in the multiset order, which is well founded (Dershowitz–Manna): k entries of measure s
    /// give way to at most one of s and any number of smaller ones. `MAX_PRODUCT_ROUNDS` is
    /// only a safety net in case a future rule of `pow` breaks this argument; it never drops a
    /// factor.
    ///
    /// Domain: merging is an identity wherever the product as written is defined (a negative
    /// base has a value only to integer powers, where `X^a·X^b = X^(a + b)` holds; a zero base
    /// only to non-negative ones), and it extends the domain: `x/x = 1` also at `x = 0`,
    /// `sqrt(x)·sqrt(x) = x` also for `x < 0`; likewise a zero coefficient gives 0 whatever the
    /// other factors (`0·ln(x)` at `x ≤ 0`). Powers of *different* bases are never merged, so
    /// `sqrt(x)·sqrt(y)` is not `sqrt(x·y)`, which is defined for `x, y < 0`.
    pub fn product(&mut self, factors: &[ExprId]) -> ExprId {
        self.product_within(factors, MAX_PRODUCT_ROUNDS)
    }

    /// [`product`](Self::product) with at most `max_rounds` merge rounds; the factors a last
    /// round leaves to merge are kept as they are (sorted in, their bases possibly repeated).
    pub(crate) fn product_within(&mut self, factors: &[ExprId], max_rounds: usize) -> ExprId {
        match factors {
            [] => return self.one,
            [f] => return *f,
            _ => {}
        }
        let mut coeff = Num::ONE;
        // (base, exponent, the factor itself)
        let mut entries: Vec<(ExprId, ExprId, ExprId)> = Vec::with_capacity(factors.len());
        let mut work: Vec<ExprId> = factors.to_vec();
        let mut rounds = 0;
        loop {
            while let Some(f) = work.pop() {
                if let Some(n) = self.as_num(f) {
                    coeff = coeff.mul(n);
                    continue;
                }
                match self.node(f) {
                    Node::Mul(children) => work.extend(children.iter().copied()),
                    Node::Add(_) => {
                        // A sum factor is kept primitive, its content moved to the coefficient,
                        // so that `2·(x/2 + y/2)`, `(x + y)` and `-(-x - y)` are one node.
                        let (content, primitive) = self.sum_content(f);
                        coeff = coeff.mul(content);
                        entries.push((primitive, self.one, primitive));
                    }
                    Node::Pow(base, exponent) => entries.push((*base, *exponent, f)),
                    _ => entries.push((f, self.one, f)),
                }
            }
            if coeff.is_zero() {
                return self.zero;
            }
            entries.sort_by_key(|&(base, _, _)| self.base_key(base));
            if rounds == max_rounds {
                break;
            }
            rounds += 1;
            let mut kept = Vec::with_capacity(entries.len());
            let mut i = 0;
            while i < entries.len() {
                let base = entries[i].0;
                let mut j = i + 1;
                while j < entries.len() && entries[j].0 == base {
                    j += 1;
                }
                if j == i + 1 {
                    kept.push(entries[i]);
                } else {
                    let exponents: Vec<ExprId> = entries[i..j].iter().map(|e| e.1).collect();
                    let exponent = self.sum(&exponents);
                    let merged = self.pow(base, exponent);
                    work.push(merged);
                }
                i = j;
            }
            entries = kept;
            if work.is_empty() {
                break;
            }
        }
        let mut out: Vec<ExprId> = Vec::with_capacity(entries.len() + 1);
        if !coeff.is_one() {
            out.push(self.number(coeff));
        }
        out.extend(entries.iter().map(|e| e.2));
        match out.len() {
            0 => self.one,
            1 => out[0],
            _ => self.intern(Node::Mul(out.into_boxed_slice())),
        }
    }

    /// `base^exponent` in canonical form.
    ///
    /// Domain: a power of a power, a product or a sum is only rewritten for an integer exponent
    /// `n`, where `(X^a)^n = X^(a·n)`, `(X·Y)^n = X^n·Y^n` and `(c·S)^n = c^n·S^n` hold wherever
    /// the left side is defined; `(X^a)^n` extends the domain (`sqrt(x)^2 = x` also for
    /// `x < 0`). For a non-integer exponent those identities need non-negative bases and are not
    /// applied: `(x^2)^(1/2)` is `|x|`, `sqrt(x·y)` is defined for `x, y < 0`, and
    /// `sqrt(-x - y)` is not `sqrt(-1)·sqrt(x + y)`. A numeric power folds only when exact or
    /// in floats (`Num::pow`): a negative number to a fractional power stays symbolic and is
    /// NaN, as `powf` makes it (`(-8)^(1/3)` is not −2).
    pub fn pow(&mut self, base: ExprId, exponent: ExprId) -> ExprId {
        let exponent_num = self.as_num(exponent);
        if let Some(e) = exponent_num {
            if e.is_zero() {
                return self.one;
            }
            if e.is_one() {
                return base;
            }
        }
        if let Some(b) = self.as_num(base) {
            if b.is_one() {
                return self.one;
            }
            if let Some(e) = exponent_num {
                if b.is_zero() && !e.is_negative() {
                    return self.zero;
                }
                if let Some(value) = b.pow(e) {
                    return self.number(value);
                }
            }
        }
        let integer_exponent = exponent_num.and_then(Num::as_integer).is_some();
        if integer_exponent {
            match self.node(base).clone() {
                Node::Add(_) => {
                    // `(c·S)^n = c^n·S^n` with `S` primitive, as for products below.
                    let (content, primitive) = self.sum_content(base);
                    if !content.is_one() {
                        let c = self.number(content);
                        let c = self.pow(c, exponent);
                        let p = self.pow(primitive, exponent);
                        return self.product(&[c, p]);
                    }
                }
                Node::Pow(inner_base, inner_exponent) => {
                    let e = self.mul(inner_exponent, exponent);
                    return self.pow(inner_base, e);
                }
                Node::Mul(factors) => {
                    let powers: Vec<ExprId> =
                        factors.iter().map(|&f| self.pow(f, exponent)).collect();
                    return self.product(&powers);
                }
                _ => {}
            }
        }
        self.intern(Node::Pow(base, exponent))
    }

    /// `f(args)` in canonical form (`args.len() == f.arity()`).
    pub fn call(&mut self, f: Func, args: &[ExprId]) -> ExprId {
        debug_assert_eq!(args.len(), f.arity(), "wrong number of arguments to {f:?}");
        if let Some(folded) = self.fold_call(f, args) {
            return folded;
        }
        self.intern(Node::Call(f, args.into()))
    }

    fn fold_call(&mut self, f: Func, args: &[ExprId]) -> Option<ExprId> {
        if let (Func::Min | Func::Max, [a, b]) = (f, args)
            && a == b
        {
            return Some(*a);
        }
        let values: Vec<Num> = args
            .iter()
            .map(|&a| self.as_num(a))
            .collect::<Option<_>>()?;
        let exact = |r: Rational| Some(Num::Rat(r));
        let value = match (f, values.as_slice()) {
            (Func::Min, &[a, b]) => {
                return Some(if b.cmp_value(a).is_lt() {
                    args[1]
                } else {
                    args[0]
                });
            }
            (Func::Max, &[a, b]) => {
                return Some(if b.cmp_value(a).is_gt() {
                    args[1]
                } else {
                    args[0]
                });
            }
            (Func::Atan2, &[Num::Rat(y), Num::Rat(x)]) => {
                if y.is_zero() && x.num() > 0 {
                    exact(Rational::ZERO)
                } else {
                    None
                }
            }
            (Func::Atan2, &[y, x]) => {
                let v = f.apply(&[y.to_f64(), x.to_f64()]);
                v.is_finite().then(|| Num::from_f64(v))
            }
            (_, &[Num::Rat(r)]) => match f {
                Func::Sin | Func::Tan | Func::Tanh | Func::Atan | Func::Asin | Func::Sinh
                    if r.is_zero() =>
                {
                    exact(Rational::ZERO)
                }
                Func::Cos | Func::Exp | Func::Cosh if r.is_zero() => exact(Rational::ONE),
                Func::Ln | Func::Acos if r.is_one() => exact(Rational::ZERO),
                Func::Abs => exact(r.abs()),
                Func::Sign => Rational::integer(r.num().signum()).map(Num::Rat),
                Func::Step => exact(if r.num() > 0 {
                    Rational::ONE
                } else {
                    Rational::ZERO
                }),
                _ => None,
            },
            (_, &[Num::Float(x)]) => {
                let y = f.apply(&[x]);
                y.is_finite().then(|| Num::from_f64(y))
            }
            _ => None,
        }?;
        Some(self.number(value))
    }

    /// Rebuilds every node of `e` through the constructors, children first.
    ///
    /// For a canonical expression (anything built by this pool) the result is `e` itself: this
    /// is the idempotence check of the canonical form, used by the property tests.
    pub fn rebuild(&mut self, e: ExprId) -> ExprId {
        let order = self.postorder(&[e]);
        let mut map = super::pool::FxHashMap::default();
        for n in order {
            let node = self.node(n).clone();
            let children: Vec<ExprId> = node.children().map(|c| map[&c]).collect();
            let rebuilt = self.with_children(&node, &children);
            map.insert(n, rebuilt);
        }
        map[&e]
    }

    /// A node of the same kind as `node` with new `children`, through the constructors; leaves
    /// are re-interned as they are.
    pub(crate) fn with_children(&mut self, node: &Node, children: &[ExprId]) -> ExprId {
        match node {
            Node::Add(_) => self.sum(children),
            Node::Mul(_) => self.product(children),
            Node::Pow(_, _) => self.pow(children[0], children[1]),
            Node::Call(f, _) => self.call(*f, children),
            Node::Rational(_) | Node::Float(_) | Node::Pi | Node::Sym(_) => {
                self.intern(node.clone())
            }
        }
    }
}

/// The greatest common divisor of rationals, gcd(numerators)/lcm(denominators), positive;
/// `None` when one is a float or the lcm overflows.
fn rational_gcd(values: impl Iterator<Item = Num>) -> Option<Rational> {
    fn gcd(mut a: i128, mut b: i128) -> i128 {
        while b != 0 {
            (a, b) = (b, a % b);
        }
        a.abs()
    }
    let (mut num, mut den): (i128, i128) = (0, 1);
    for v in values {
        let Num::Rat(r) = v else { return None };
        num = gcd(num, i128::from(r.num()));
        let d = i128::from(r.den());
        den = den.checked_mul(d / gcd(den, d))?;
        if den > i128::from(i64::MAX) {
            return None;
        }
    }
    if num == 0 {
        return None;
    }
    Rational::new(i64::try_from(num).ok()?, i64::try_from(den).ok()?)
}
