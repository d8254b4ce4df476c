//! Property tests over random expressions in three symbols.
//!
//! Expressions are generated as plain recipes and built through the pool's constructors.
//! Recipes avoid the domains where functions are undefined: logarithms, square roots, negative
//! and fractional powers and denominators only ever see `1 + a²`, `exp`, `sinh` and `cosh` see
//! `tanh(a)`, and `tan`, `asin` and `acos` see `a/(1 + a²)` (at most ½ in magnitude), so every
//! recipe is finite at every point (`atan2` is finite everywhere; its derivative is not at the
//! origin, where the finite-difference test skips the point).

use proptest::prelude::*;

use super::parse::parse;
use crate::expr::{ExprId, ExprPool, Func, Node, SymId, Tangent, Tape};

#[derive(Clone, Debug)]
enum Recipe {
    Sym(usize),
    Int(i64),
    Rational(i64, i64),
    Float(f64),
    Pi,
    Add(Box<Recipe>, Box<Recipe>),
    Sub(Box<Recipe>, Box<Recipe>),
    Mul(Box<Recipe>, Box<Recipe>),
    Neg(Box<Recipe>),
    /// `a / (1 + b²)`.
    Div(Box<Recipe>, Box<Recipe>),
    /// `a^n`, `0 ≤ n ≤ 3`.
    Powi(Box<Recipe>, i64),
    /// `(1 + a²)^(p/q)` for a possibly negative, fractional exponent.
    SafePow(Box<Recipe>, i64, i64),
    /// `f(safe(a))` with the argument made safe for `f`.
    Call(Func, Box<Recipe>),
    Call2(Func, Box<Recipe>, Box<Recipe>),
}

fn leaf() -> impl Strategy<Value = Recipe> {
    prop_oneof![
        4 => (0..3usize).prop_map(Recipe::Sym),
        2 => (-3i64..=3).prop_map(Recipe::Int),
        1 => (-5i64..=5, 1i64..=4).prop_map(|(n, d)| Recipe::Rational(n, d)),
        1 => (-2.0f64..2.0).prop_map(Recipe::Float),
        1 => Just(Recipe::Pi),
    ]
}

/// Random recipes of depth at most 6; an inner node is four to five times as likely as a leaf, so
/// typical expressions have a few dozen nodes.
fn recipe(polynomial: bool) -> BoxedStrategy<Recipe> {
    recipe_at(6, polynomial)
}

fn recipe_at(depth: u32, polynomial: bool) -> BoxedStrategy<Recipe> {
    let leaves = if polynomial {
        prop_oneof![
            4 => (0..3usize).prop_map(Recipe::Sym),
            2 => (-3i64..=3).prop_map(Recipe::Int),
            1 => (-5i64..=5, 1i64..=4).prop_map(|(n, d)| Recipe::Rational(n, d)),
        ]
        .boxed()
    } else {
        leaf().boxed()
    };
    if depth == 0 {
        return leaves;
    }
    let inner = recipe_at(depth - 1, polynomial);
    let b = |r: Recipe| Box::new(r);
    let poly = prop_oneof![
        (inner.clone(), inner.clone()).prop_map(move |(x, y)| Recipe::Add(b(x), b(y))),
        (inner.clone(), inner.clone()).prop_map(move |(x, y)| Recipe::Sub(b(x), b(y))),
        (inner.clone(), inner.clone()).prop_map(move |(x, y)| Recipe::Mul(b(x), b(y))),
        inner.clone().prop_map(move |x| Recipe::Neg(b(x))),
        (inner.clone(), 0i64..=3).prop_map(move |(x, n)| Recipe::Powi(b(x), n)),
    ];
    if polynomial {
        return prop_oneof![1 => leaves, 4 => poly].boxed();
    }
    let funcs = prop_oneof![
        Just(Func::Sin),
        Just(Func::Cos),
        Just(Func::Tan),
        Just(Func::Tanh),
        Just(Func::Exp),
        Just(Func::Ln),
        Just(Func::Abs),
        Just(Func::Sign),
        Just(Func::Step),
        Just(Func::Atan),
        Just(Func::Asin),
        Just(Func::Acos),
        Just(Func::Sinh),
        Just(Func::Cosh),
    ];
    let ops = prop_oneof![
        5 => poly,
        1 => (inner.clone(), inner.clone()).prop_map(move |(x, y)| Recipe::Div(b(x), b(y))),
        1 => (inner.clone(), -3i64..=3, 1i64..=3)
            .prop_map(move |(x, p, q)| Recipe::SafePow(b(x), p, q)),
        2 => (funcs, inner.clone()).prop_map(move |(f, x)| Recipe::Call(f, b(x))),
        1 => (prop_oneof![Just(Func::Min), Just(Func::Max), Just(Func::Atan2)], inner.clone(), inner)
            .prop_map(move |(f, x, y)| Recipe::Call2(f, b(x), b(y))),
    ];
    prop_oneof![1 => leaves, 5 => ops].boxed()
}

fn one_plus_square(pool: &mut ExprPool, a: ExprId) -> ExprId {
    let one = pool.one();
    let sq = pool.powi(a, 2);
    pool.add(one, sq)
}

fn build(pool: &mut ExprPool, syms: &[SymId; 3], r: &Recipe) -> ExprId {
    match r {
        Recipe::Sym(i) => pool.sym(syms[*i]),
        Recipe::Int(n) => pool.int(*n),
        Recipe::Rational(n, d) => pool.rational(*n, *d),
        Recipe::Float(x) => pool.float(*x),
        Recipe::Pi => pool.pi(),
        Recipe::Add(a, b) | Recipe::Sub(a, b) | Recipe::Mul(a, b) => {
            let (a, b2) = (build(pool, syms, a), build(pool, syms, b));
            match r {
                Recipe::Add(..) => pool.add(a, b2),
                Recipe::Sub(..) => pool.sub(a, b2),
                _ => pool.mul(a, b2),
            }
        }
        Recipe::Neg(a) => {
            let a = build(pool, syms, a);
            pool.neg(a)
        }
        Recipe::Div(a, b) => {
            let a = build(pool, syms, a);
            let b = build(pool, syms, b);
            let d = one_plus_square(pool, b);
            pool.div(a, d)
        }
        Recipe::Powi(a, n) => {
            let a = build(pool, syms, a);
            pool.powi(a, *n)
        }
        Recipe::SafePow(a, p, q) => {
            let a = build(pool, syms, a);
            let base = one_plus_square(pool, a);
            let e = pool.rational(*p, *q);
            pool.pow(base, e)
        }
        Recipe::Call(f, a) => {
            let a = build(pool, syms, a);
            let arg = match f {
                Func::Ln => one_plus_square(pool, a),
                Func::Exp | Func::Sinh | Func::Cosh => pool.tanh(a),
                Func::Tan | Func::Asin | Func::Acos => {
                    let d = one_plus_square(pool, a);
                    pool.div(a, d)
                }
                _ => a,
            };
            pool.call(*f, &[arg])
        }
        Recipe::Call2(f, a, b) => {
            let a = build(pool, syms, a);
            let b = build(pool, syms, b);
            pool.call(*f, &[a, b])
        }
    }
}

/// The value of a recipe evaluated as written, without the pool's canonical form, with the
/// largest magnitude of its intermediate values and whether a discontinuity (`sign`, `step`,
/// the cut of `atan2`) is within rounding of its argument.
#[derive(Default)]
struct Literal {
    largest: f64,
    near_jump: bool,
}

impl Literal {
    fn value(&mut self, r: &Recipe, at: &[f64; 3]) -> f64 {
        let one_plus_square = |a: f64| 1.0 + a * a;
        let v = match r {
            Recipe::Sym(i) => at[*i],
            Recipe::Int(n) => *n as f64,
            Recipe::Rational(n, d) => *n as f64 / *d as f64,
            Recipe::Float(x) => *x,
            Recipe::Pi => std::f64::consts::PI,
            Recipe::Add(a, b) => self.value(a, at) + self.value(b, at),
            Recipe::Sub(a, b) => self.value(a, at) - self.value(b, at),
            Recipe::Mul(a, b) => self.value(a, at) * self.value(b, at),
            Recipe::Neg(a) => -self.value(a, at),
            Recipe::Div(a, b) => self.value(a, at) / one_plus_square(self.value(b, at)),
            Recipe::Powi(a, n) => self.value(a, at).powi(*n as i32),
            Recipe::SafePow(a, p, q) => {
                one_plus_square(self.value(a, at)).powf(*p as f64 / *q as f64)
            }
            Recipe::Call(f, a) => {
                let a = self.value(a, at);
                let arg = match f {
                    Func::Ln => one_plus_square(a),
                    Func::Exp | Func::Sinh | Func::Cosh => a.tanh(),
                    Func::Tan | Func::Asin | Func::Acos => a / one_plus_square(a),
                    _ => a,
                };
                if matches!(f, Func::Sign | Func::Step) && arg.abs() <= 1e-9 * (1.0 + self.largest)
                {
                    self.near_jump = true;
                }
                f.apply(&[arg])
            }
            Recipe::Call2(f, a, b) => {
                let (a, b) = (self.value(a, at), self.value(b, at));
                if *f == Func::Atan2 && b <= 0.0 && a.abs() <= 1e-9 * (1.0 + self.largest) {
                    self.near_jump = true;
                }
                f.apply(&[a, b])
            }
        };
        self.largest = self.largest.max(v.abs());
        v
    }
}

/// A factor of a product for `product_matches_the_plain_product`, over two shared recipes
/// (so that bases repeat and merge).
#[derive(Clone, Debug)]
enum Factor {
    /// `r^n`, `0 ≤ n ≤ 3`.
    Plain(usize, i64),
    /// `(1 + r²)^(p/q)`: positive.
    Positive(usize, i64, i64),
    /// `(Π factors)^(p/q)` of positive factors.
    Root(Vec<Factor>, i64, i64),
}

fn positive_factor(depth: u32) -> BoxedStrategy<Factor> {
    let leaf = (0..2usize, -3i64..=3, 1i64..=3).prop_map(|(i, p, q)| Factor::Positive(i, p, q));
    if depth == 0 {
        return leaf.boxed();
    }
    prop_oneof![
        2 => leaf,
        1 => (prop::collection::vec(positive_factor(depth - 1), 1..4), -3i64..=3, 1i64..=2)
            .prop_map(|(fs, p, q)| Factor::Root(fs, p, q)),
    ]
    .boxed()
}

fn factor() -> BoxedStrategy<Factor> {
    prop_oneof![
        1 => (0..2usize, 0i64..=3).prop_map(|(i, n)| Factor::Plain(i, n)),
        3 => positive_factor(2),
    ]
    .boxed()
}

fn build_factor(pool: &mut ExprPool, recipes: &[ExprId; 2], f: &Factor) -> ExprId {
    match f {
        Factor::Plain(i, n) => pool.powi(recipes[*i], *n),
        Factor::Positive(i, p, q) => {
            let base = one_plus_square(pool, recipes[*i]);
            let e = pool.rational(*p, *q);
            pool.pow(base, e)
        }
        Factor::Root(fs, p, q) => {
            let fs: Vec<ExprId> = fs.iter().map(|f| build_factor(pool, recipes, f)).collect();
            let base = pool.product(&fs);
            let e = pool.rational(*p, *q);
            pool.pow(base, e)
        }
    }
}

/// A factor's value from the recipes' literal values (`values`), with the largest magnitude
/// of its intermediate values.
fn factor_value(values: &[f64; 2], f: &Factor) -> (f64, f64) {
    let (v, largest) = match f {
        Factor::Plain(i, n) => (values[*i].powi(*n as i32), values[*i].abs()),
        Factor::Positive(i, p, q) => {
            let base = 1.0 + values[*i] * values[*i];
            (base.powf(*p as f64 / *q as f64), base)
        }
        Factor::Root(fs, p, q) => {
            let (mut base, mut largest) = (1.0, 0.0f64);
            for f in fs {
                let (v, l) = factor_value(values, f);
                base *= v;
                largest = largest.max(l).max(base.abs());
            }
            (base.powf(*p as f64 / *q as f64), largest)
        }
    };
    (v, largest.max(v.abs()))
}

fn setup() -> (ExprPool, [SymId; 3]) {
    let mut pool = ExprPool::new();
    let syms = [
        pool.new_symbol("x"),
        pool.new_symbol("y"),
        pool.new_symbol("z"),
    ];
    (pool, syms)
}

fn point() -> impl Strategy<Value = [f64; 3]> {
    [-2.0f64..2.0, -2.0f64..2.0, -2.0f64..2.0]
}

/// An upper bound on the number of terms `expand(e)` produces; random nests of cubes of sums
/// expand into millions of terms, so the expansion tests skip expressions above a limit.
fn expanded_terms_bound(pool: &ExprPool, e: ExprId) -> f64 {
    let mut bound: std::collections::HashMap<ExprId, f64> = std::collections::HashMap::new();
    for n in pool.postorder(&[e]) {
        let b = |c: &ExprId| bound[c];
        let value = match pool.node(n) {
            Node::Add(ts) => ts.iter().map(b).sum(),
            Node::Mul(fs) => fs.iter().map(b).product(),
            Node::Pow(base, exponent) => match pool.as_rational(*exponent) {
                Some(r) if r.is_integer() && r.num() > 1 => b(base).powi(r.num() as i32),
                _ => 1.0,
            },
            _ => 1.0,
        };
        bound.insert(n, value);
    }
    bound[&e]
}

const MAX_EXPANDED_TERMS: f64 = 2000.0;

/// The largest magnitude of any subexpression of `e` at `at`.
fn largest_intermediate(pool: &ExprPool, e: ExprId, at: &[f64]) -> f64 {
    let nodes = pool.postorder(&[e]);
    let tape = Tape::new(pool, &nodes);
    let mut slots = vec![0.0; tape.n_slots()];
    let mut out = vec![0.0; nodes.len()];
    tape.eval(at, &mut slots, &mut out);
    out.iter().fold(0.0, |m, v| m.max(v.abs()))
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * (1.0 + a.abs().max(b.abs()))
}

proptest! {

    /// The symbolic derivative agrees with a central finite difference.
    ///
    /// The difference quotient is only trusted where it is well conditioned: it must agree with
    /// the quotient of twice the step (else the point is near a kink of `abs`, `min`, `step`
    /// ..., or the truncation error is large) and be finite; other points are skipped.
    #[test]
    fn diff_matches_finite_differences(r in recipe(false), at in point(), which in 0..3usize) {
        let (mut pool, syms) = setup();
        let e = build(&mut pool, &syms, &r);
        let d = pool.diff(e, syms[which]);
        let f = |x: f64| {
            let mut v = at;
            v[which] = x;
            pool.eval(e, &v)
        };
        let x = at[which];
        let h = 1e-5 * (1.0 + x.abs());
        let fd = (f(x + h) - f(x - h)) / (2.0 * h);
        let fd2 = (f(x + 2.0 * h) - f(x - 2.0 * h)) / (4.0 * h);
        let scale = 1.0 + f(x).abs();
        if !fd.is_finite() || !fd2.is_finite() || (fd - fd2).abs() > 1e-6 * (scale + fd.abs()) {
            return Ok(());
        }
        let exact = pool.eval(d, &at);
        prop_assert!(
            (exact - fd).abs() <= 1e-5 * (scale + fd.abs()),
            "d/d{} {} = {} = {exact}, finite difference {fd}",
            pool.symbol_name(syms[which]), pool.display(e), pool.display(d)
        );
    }

    /// The derivative along a tangent is the tangent's combination of partial derivatives:
    /// with `D(x) = 2`, `D(y) = x` and `D(z) = 0`, `D(e) = 2·∂e/∂x + x·∂e/∂y`.
    #[test]
    fn diff_along_is_the_combination_of_partials(r in recipe(false), at in point()) {
        let (mut pool, syms) = setup();
        let e = build(&mut pool, &syms, &r);
        let two = pool.int(2);
        let x = pool.sym(syms[0]);
        let mut tangent = Tangent::new([(syms[0], two), (syms[1], x)].into_iter().collect());
        let along = pool.diff_along(e, &mut tangent);
        let dx = pool.diff(e, syms[0]);
        let dy = pool.diff(e, syms[1]);
        let a = pool.mul(two, dx);
        let b = pool.mul(x, dy);
        let partials = pool.add(a, b);
        let (got, expected) = (pool.eval(along, &at), pool.eval(partials, &at));
        let scale = largest_intermediate(&pool, partials, &at);
        prop_assume!(got.is_finite() && expected.is_finite() && scale.is_finite());
        prop_assert!(
            (got - expected).abs() <= 1e-9 * (1.0 + scale),
            "D({}) = {} = {got}, partials {} = {expected}",
            pool.display(e), pool.display(along), pool.display(partials)
        );
        prop_assert_eq!(pool.rebuild(along), along);
        // The memo makes a second request free.
        let len = pool.len();
        prop_assert_eq!(pool.diff_along(e, &mut tangent), along);
        prop_assert_eq!(pool.len(), len);
    }

    /// Merging the powers of a product changes its value by no more than rounding: the
    /// canonical product of factors whose bases repeat and nest (powers of products of powers)
    /// evaluates as the product of the factors' values, computed without the canonical form.
    /// No factor is dropped, whatever the number of merge rounds.
    #[test]
    fn product_matches_the_plain_product(
        r in recipe(false),
        s in recipe(false),
        factors in prop::collection::vec(factor(), 2..7),
        at in point(),
    ) {
        let (mut pool, syms) = setup();
        let recipes = [build(&mut pool, &syms, &r), build(&mut pool, &syms, &s)];
        let built: Vec<ExprId> = factors.iter().map(|f| build_factor(&mut pool, &recipes, f)).collect();
        let product = pool.product(&built);
        let mut literal = Literal::default();
        let values = [literal.value(&r, &at), literal.value(&s, &at)];
        prop_assume!(!literal.near_jump && literal.largest < 1e4);
        let (mut plain, mut bound) = (1.0, 1.0);
        for f in &factors {
            let (v, largest) = factor_value(&values, f);
            plain *= v;
            bound *= 1.0 + largest * (1.0 + literal.largest);
        }
        prop_assume!(plain.is_finite() && bound < 1e12);
        let got = pool.eval(product, &at);
        prop_assert!(
            (got - plain).abs() <= 1e-9 * bound,
            "{} = {got}, the factors {:?} give {plain}",
            pool.display(product),
            built.iter().map(|&f| pool.display(f).to_string()).collect::<Vec<_>>()
        );
        prop_assert_eq!(pool.rebuild(product), product);
    }

    /// Rebuilding a canonical expression through the constructors changes nothing.
    #[test]
    fn canonical_form_is_idempotent(r in recipe(false)) {
        let (mut pool, syms) = setup();
        let e = build(&mut pool, &syms, &r);
        prop_assert_eq!(pool.rebuild(e), e, "{}", pool.display(e));
        let d = pool.diff(e, syms[0]);
        prop_assert_eq!(pool.rebuild(d), d, "{}", pool.display(d));
    }

    /// Substituting `x := g, y := x` evaluates like evaluating at the substituted point, and
    /// the result is canonical.
    #[test]
    fn subst_matches_evaluation(r in recipe(false), g in recipe(false), at in point()) {
        let (mut pool, syms) = setup();
        let e = build(&mut pool, &syms, &r);
        let g = build(&mut pool, &syms, &g);
        let sx = pool.sym(syms[0]);
        let map = [(syms[0], g), (syms[1], sx)].into_iter().collect();
        let substituted = pool.subst(e, &map);
        prop_assert_eq!(pool.rebuild(substituted), substituted);
        let moved = [pool.eval(g, &at), at[0], at[2]];
        // Rounding differs between the two evaluation orders; where intermediate values are
        // huge (a sine of 10¹², say), that difference is no longer small, so skip.
        if largest_intermediate(&pool, substituted, &at) > 1e4
            || largest_intermediate(&pool, e, &moved) > 1e4
        {
            return Ok(());
        }
        let (a, b) = (pool.eval(substituted, &at), pool.eval(e, &moved));
        prop_assert!(close(a, b, 1e-9) || (a.is_nan() && b.is_nan()),
            "{} at x = {}, y = x: {a} vs {b}", pool.display(e), pool.display(g));
    }

    /// Printing and parsing back gives the same expression, so printing is a fixed point.
    #[test]
    fn print_parse_round_trip(r in recipe(false)) {
        let (mut pool, syms) = setup();
        let e = build(&mut pool, &syms, &r);
        let text = pool.display(e).to_string();
        let back = parse(&mut pool, &text);
        prop_assert_eq!(back.clone(), Ok(e), "`{}` parsed to `{}`", text,
            back.map(|b| pool.display(b).to_string()).unwrap_or_default());
    }

    /// The tape and the direct interpreter agree.
    #[test]
    fn tape_matches_eval(r in recipe(false), s in recipe(false), at in point()) {
        let (mut pool, syms) = setup();
        let a = build(&mut pool, &syms, &r);
        let b = build(&mut pool, &syms, &s);
        let d = pool.diff(a, syms[1]);
        let roots = [a, b, d];
        let tape = Tape::new(&pool, &roots);
        let mut slots = vec![0.0; tape.n_slots()];
        let mut out = [0.0; 3];
        tape.eval(&at, &mut slots, &mut out);
        for (root, value) in roots.iter().zip(out) {
            let direct = pool.eval(*root, &at);
            prop_assert!(close(direct, value, 1e-12) || (direct.is_nan() && value.is_nan()),
                "{}: eval {direct}, tape {value}", pool.display(*root));
        }
    }

    /// Expansion preserves the value of any expression.
    #[test]
    fn expand_preserves_value(r in recipe(false), at in point()) {
        let (mut pool, syms) = setup();
        let e = build(&mut pool, &syms, &r);
        if expanded_terms_bound(&pool, e) > MAX_EXPANDED_TERMS {
            return Ok(());
        }
        let x = pool.expand(e);
        let (a, b) = (pool.eval(e, &at), pool.eval(x, &at));
        // The expanded sum may cancel heavily: compare relative to its terms' magnitudes.
        let magnitude: f64 = match pool.node(x) {
            Node::Add(ts) => ts.iter().map(|&t| pool.eval(t, &at).abs()).sum(),
            _ => b.abs(),
        };
        prop_assert!((a - b).abs() <= 1e-9 * (1.0 + magnitude), "{} = {a}, expanded {} = {b}", pool.display(e), pool.display(x));
        prop_assert_eq!(pool.expand(x), x, "expansion is idempotent");
    }

    /// A polynomial expands into a sum of monomials, which `polynomial_terms` reproduces.
    #[test]
    fn polynomial_terms_reconstruct(r in recipe(true), at in point()) {
        let (mut pool, syms) = setup();
        let e = build(&mut pool, &syms, &r);
        if expanded_terms_bound(&pool, e) > MAX_EXPANDED_TERMS {
            return Ok(());
        }
        let x = pool.expand(e);
        let terms = pool.polynomial_terms(e, &syms);
        prop_assert!(terms.is_ok(), "{} is a polynomial", pool.display(e));
        let terms = terms.expect("checked");
        let mut total = 0.0;
        let mut magnitude = 0.0;
        let mut rebuilt = Vec::new();
        for (exps, c) in &terms {
            prop_assert!(pool.is_constant(*c), "coefficient {} is free of the symbols", pool.display(*c));
            let v: f64 = exps.iter().zip(at).map(|(&k, x)| x.powi(k as i32)).product();
            let term = pool.const_value(*c).expect("constant") * v;
            total += term;
            magnitude += term.abs();
            let mut factors = vec![*c];
            for (&k, &s) in exps.iter().zip(&syms) {
                let s = pool.sym(s);
                factors.push(pool.powi(s, i64::from(k)));
            }
            rebuilt.push(pool.product(&factors));
        }
        let direct = pool.eval(e, &at);
        prop_assert!(
            (direct - total).abs() <= 1e-9 * (1.0 + magnitude),
            "{}: {direct} vs terms {total}",
            pool.display(e)
        );
        let rebuilt = pool.sum(&rebuilt);
        prop_assert_eq!(rebuilt, x, "the terms sum to the expansion");
        for t in match pool.node(x) { Node::Add(ts) => ts.to_vec(), _ => vec![x] } {
            prop_assert!(!pool.postorder(&[t]).iter().any(|&n| matches!(pool.node(n), Node::Add(_))),
                "expanded term {} contains no sum", pool.display(t));
        }
    }

    /// The lazy decomposition has the monomials and, once built, the very coefficients of
    /// `polynomial_terms` (here in x and y, with z inside the coefficients).
    #[test]
    fn lazy_polynomial_terms_match_polynomial_terms(r in recipe(true)) {
        let (mut pool, syms) = setup();
        let e = build(&mut pool, &syms, &r);
        if expanded_terms_bound(&pool, e) > MAX_EXPANDED_TERMS {
            return Ok(());
        }
        let vars = [syms[0], syms[1]];
        let eager = pool.polynomial_terms(e, &vars).expect("a polynomial");
        let lazy = pool.lazy_polynomial_terms(e, &vars, 100_000).expect("a polynomial");
        let mut built = Vec::new();
        for term in &lazy {
            let c = pool.lazy_coefficient(term);
            if pool.is_zero(c) {
                continue;
            }
            let mut dense = vec![0u32; vars.len()];
            for &(i, p) in &term.exponents {
                dense[i] = p;
            }
            built.push((dense, c));
        }
        prop_assert_eq!(&built, &eager, "{}", pool.display(e));
    }
}
