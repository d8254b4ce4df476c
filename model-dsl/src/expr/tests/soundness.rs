//! Soundness of the canonical form: product merging settles and never loses a factor, and the
//! rewrites that hold only on a domain are applied only where the docs say
//! (`expr` module doc, "What the simplifier assumes" in `docs/language.md`).

use proptest::prelude::*;

use super::parse::parse;
use crate::expr::{ExprId, ExprPool, Func, Node, SymId, Tape};

/// `M_0, …, M_{n-1}` with `M_k = y_k·M_{k+1}^(1/2)` and `M_{n-1} = y_{n-1}`, and the symbols.
fn nested_roots(pool: &mut ExprPool, n: usize) -> (Vec<ExprId>, Vec<SymId>) {
    let ys: Vec<SymId> = (0..n).map(|k| pool.new_symbol(&format!("y{k}"))).collect();
    let mut m = pool.sym(ys[n - 1]);
    let mut ms = vec![m];
    for k in (0..n - 1).rev() {
        let root = pool.sqrt(m);
        let y = pool.sym(ys[k]);
        m = pool.mul(y, root);
        ms.push(m);
    }
    ms.reverse();
    (ms, ys)
}

/// `M_0^(1/2)·M_0^(1/2)·M_1^(1/2)⋯M_{n-1}^(1/2)`: merging the two roots of `M_0` exposes
/// `M_1^(1/2)`, which merges with the other in the next round, and so on: n rounds.
fn chain_factors(pool: &mut ExprPool, n: usize) -> (Vec<ExprId>, Vec<SymId>) {
    let (ms, ys) = nested_roots(pool, n);
    let mut factors = vec![pool.sqrt(ms[0])];
    factors.extend(ms.iter().map(|&m| pool.sqrt(m)));
    (factors, ys)
}

/// The product of the factors' values, each evaluated on its own (not merged).
fn plain_product(pool: &ExprPool, factors: &[ExprId], at: &[f64]) -> f64 {
    factors.iter().map(|&f| pool.eval(f, at)).product()
}

#[test]
fn product_merging_runs_as_many_rounds_as_the_powers_nest() {
    // 100 rounds: beyond the former cap of 64, where a release build dropped the factors still
    // waiting to merge (and a debug build failed an assertion).
    let mut pool = ExprPool::new();
    let (factors, ys) = chain_factors(&mut pool, 100);
    let product = pool.product(&factors);
    let ys: Vec<ExprId> = ys.iter().map(|&y| pool.sym(y)).collect();
    let expected = pool.product(&ys);
    assert!(matches!(pool.node(expected), Node::Mul(fs) if fs.len() == 100));
    assert_eq!(product, expected, "{}", pool.display(product));
    assert_eq!(pool.rebuild(product), product);
    let at: Vec<f64> = (0..100).map(|k| 1.0 + 0.01 * k as f64).collect();
    let (merged, plain) = (pool.eval(product, &at), plain_product(&pool, &factors, &at));
    assert!(
        (merged - plain).abs() <= 1e-12 * plain.abs(),
        "{merged} vs {plain}"
    );
}

#[test]
fn a_product_cut_short_keeps_every_factor() {
    // The safety net: with the rounds bounded below what the chain needs, the factors left to
    // merge stay in the product, which is less canonical but has the same value.
    let mut pool = ExprPool::new();
    let (factors, _) = chain_factors(&mut pool, 12);
    let canonical = pool.product(&factors);
    let at: Vec<f64> = (0..12).map(|k| 0.5 + 0.1 * k as f64).collect();
    let plain = plain_product(&pool, &factors, &at);
    for rounds in 0..12 {
        let cut = pool.product_within(&factors, rounds);
        assert_ne!(cut, canonical, "{rounds} rounds do not settle 12 levels");
        let value = pool.eval(cut, &at);
        assert!(
            (value - plain).abs() <= 1e-12 * plain.abs(),
            "{rounds} rounds: {} = {value}, the factors give {plain}",
            pool.display(cut)
        );
        // Still a product in canonical order: coefficient first (none here), bases sorted.
        let Node::Mul(fs) = pool.node(cut) else {
            panic!("a product")
        };
        assert!(fs.len() >= 2);
    }
    assert_eq!(pool.product_within(&factors, 12), canonical);
}

/// A pool with the symbols `x`, `y`, `z`.
fn pool_xyz() -> (ExprPool, [SymId; 3]) {
    let mut pool = ExprPool::new();
    let syms = [
        pool.new_symbol("x"),
        pool.new_symbol("y"),
        pool.new_symbol("z"),
    ];
    (pool, syms)
}

/// Parses `text` with the test grammar.
fn p(pool: &mut ExprPool, text: &str) -> ExprId {
    parse(pool, text).unwrap_or_else(|e| panic!("{e}"))
}

/// `a` and `b` are the same number, or both NaN.
fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * (1.0 + a.abs().max(b.abs())) || (a.is_nan() && b.is_nan())
}

#[test]
fn rewrites_that_hold_only_on_a_domain_are_not_applied() {
    let (mut pool, _) = pool_xyz();
    // (written, the rewrite that is not made, a point where the two differ, the written value
    // there).
    let cases = [
        // (x^a)^b = x^(a·b) needs x ≥ 0 for a non-integer b: (x²)^(1/2) is |x|.
        ("(x^2)^(1/2)", "x", [-3.0, 0.0, 0.0], 3.0),
        ("(x^2)^(3/2)", "x^3", [-2.0, 0.0, 0.0], 8.0),
        ("sqrt(x^2*y^2)", "x*y", [-1.0, 2.0, 0.0], 2.0),
        ("(x^4)^(1/4)", "x", [-2.0, 0.0, 0.0], 2.0),
        // (x·y)^b = x^b·y^b needs x, y ≥ 0 for a non-integer b.
        ("sqrt(x*y)", "sqrt(x)*sqrt(y)", [-1.0, -4.0, 0.0], 2.0),
        ("(x*y)^(1/3)", "x^(1/3)*y^(1/3)", [-1.0, -8.0, 0.0], 2.0),
        // The content of a sum comes out of integer powers only: (−x − y)^(1/2) is not
        // (−1)^(1/2)·(x + y)^(1/2).
        (
            "sqrt(-x - y)",
            "sqrt(-1)*sqrt(x + y)",
            [-1.0, -3.0, 0.0],
            2.0,
        ),
        // A power of a negative number to a fractional exponent is NaN (f64 `powf`), so
        // (x³)^(1/3) is not x, and (−8)^(1/3) is not folded to −2.
        ("(x^3)^(1/3)", "x", [-8.0, 0.0, 0.0], f64::NAN),
        ("(-8)^(1/3)", "-2", [0.0, 0.0, 0.0], f64::NAN),
        // Function calls are not rewritten: an inverse does not cancel its function, a
        // logarithm does not split.
        ("asin(sin(x))", "x", [3.0, 0.0, 0.0], (3f64).sin().asin()),
        ("acos(cos(x))", "x", [-1.0, 0.0, 0.0], 1.0),
        (
            "atan2(sin(x), cos(x))",
            "x",
            [4.0, 0.0, 0.0],
            4.0 - 2.0 * std::f64::consts::PI,
        ),
        ("exp(ln(x))", "x", [-1.0, 0.0, 0.0], f64::NAN),
        ("ln(x*y)", "ln(x) + ln(y)", [-1.0, -2.0, 0.0], 2f64.ln()),
        ("ln(x^2)", "2*ln(x)", [-1.0, 0.0, 0.0], 0.0),
        ("abs(x)^2*sign(x)", "x^2", [-1.0, 0.0, 0.0], -1.0),
    ];
    for (written, rewrite, at, value) in cases {
        let e = p(&mut pool, written);
        let r = p(&mut pool, rewrite);
        assert_ne!(e, r, "`{written}` is kept, not made `{rewrite}`");
        let got = pool.eval(e, &at);
        assert!(
            same(got, value),
            "`{written}` = `{}` is {got} at {at:?}, not {value}",
            pool.display(e)
        );
        assert!(
            !same(got, pool.eval(r, &at)),
            "`{written}` and `{rewrite}` differ there"
        );
    }
}

/// An expression of x and y evaluated as written, in `f64` arithmetic.
type AsWrittenXY = fn(f64, f64) -> f64;

#[test]
fn rewrites_that_extend_the_domain_keep_every_defined_value() {
    // Identities wherever the written side is defined, which the canonical form applies; the
    // result is also defined where the written side is not (NaN or infinite).
    let (mut pool, _) = pool_xyz();
    // (written, what it becomes, the written side in f64 arithmetic, a point where that is
    // undefined)
    let cases: [(&str, &str, AsWrittenXY, f64); 9] = [
        ("x/x", "1", |x, _| x / x, 0.0),
        ("x - x", "0", |x, _| x - x, f64::NAN),
        ("0*ln(x)", "0", |x, _| 0.0 * x.ln(), -1.0),
        ("ln(x) - ln(x)", "0", |x, _| x.ln() - x.ln(), -1.0),
        ("sqrt(x)*sqrt(x)", "x", |x, _| x.sqrt() * x.sqrt(), -2.0),
        ("sqrt(x)^2", "x", |x, _| x.sqrt().powi(2), -2.0),
        ("sqrt(x)/sqrt(x)", "1", |x, _| x.sqrt() / x.sqrt(), -2.0),
        ("x^y*x^(-y)", "1", |x, y| x.powf(y) * x.powf(-y), -2.0),
        (
            "(x^(1/2)*y)^2",
            "x*y^2",
            |x, y| (x.sqrt() * y).powi(2),
            -2.0,
        ),
    ];
    for (written, becomes, literal, outside) in cases {
        let e = p(&mut pool, written);
        assert_eq!(e, p(&mut pool, becomes), "`{written}`");
        for x in [0.3, 1.7, 4.0] {
            let y = 0.6;
            assert!(
                same(pool.eval(e, &[x, y, 0.0]), literal(x, y)),
                "`{written}` at x = {x}"
            );
        }
        if !outside.is_nan() {
            assert!(
                !literal(outside, 0.5).is_finite(),
                "`{written}` at {outside}"
            );
            assert!(pool.eval(e, &[outside, 0.5, 0.0]).is_finite());
        }
    }
}

#[test]
fn expansion_extends_the_domain_like_the_canonical_form() {
    // `tidy` and `polynomial_terms` expand; the merged powers of the expansion are the
    // canonical form's, with the same domain extension.
    let (mut pool, _) = pool_xyz();
    let e = p(&mut pool, "(sqrt(x) + 1)*(sqrt(x) - 1)");
    let expanded = pool.expand(e);
    assert_eq!(expanded, p(&mut pool, "x - 1"));
    assert!(pool.eval(e, &[-4.0, 0.0, 0.0]).is_nan());
    assert_eq!(pool.eval(expanded, &[-4.0, 0.0, 0.0]), -5.0);
    // But an expansion never takes a factor out of a fractional power.
    let e = p(&mut pool, "sqrt((x + 1)*(x - 1))");
    assert_eq!(pool.expand(e), e);
}

#[test]
fn integer_powers_of_powers_and_products_are_identities() {
    // (x^a)^n = x^(a·n) and (x·y)^n = x^n·y^n for an integer n hold for every x, y where the
    // left side is defined, negative ones included.
    let (mut pool, _) = pool_xyz();
    for (written, becomes) in [
        ("(x^2)^3", "x^6"),
        ("(x^3)^(-1)", "x^(-3)"),
        ("(x^(1/3))^3", "x"),
        ("(x^y)^2", "x^(2*y)"),
        ("(x*y)^3", "x^3*y^3"),
        ("(-2*x)^2", "4*x^2"),
        ("((x^2)^(1/2))^2", "x^2"),
    ] {
        let e = p(&mut pool, written);
        assert_eq!(e, p(&mut pool, becomes), "`{written}`");
    }
    let e = p(&mut pool, "((x^2)^(1/2))^2");
    assert_eq!(pool.eval(e, &[-3.0, 0.0, 0.0]), 9.0);
}

/// Expressions without the guards of the recipes in `props`: any base to a fractional or
/// symbolic power, any divisor, any logarithm, so that many are undefined somewhere.
#[derive(Clone, Debug)]
enum Wild {
    Sym(usize),
    Num(i64, i64),
    Add(Box<Wild>, Box<Wild>),
    Sub(Box<Wild>, Box<Wild>),
    Mul(Box<Wild>, Box<Wild>),
    Div(Box<Wild>, Box<Wild>),
    /// `a^(p/q)`.
    Pow(Box<Wild>, i64, i64),
    /// `a^b`.
    PowSym(Box<Wild>, Box<Wild>),
    Call(Func, Box<Wild>),
}

fn wild(depth: u32) -> BoxedStrategy<Wild> {
    let leaf = prop_oneof![
        3 => (0..3usize).prop_map(Wild::Sym),
        1 => (-3i64..=3, 1i64..=3).prop_map(|(n, d)| Wild::Num(n, d)),
    ];
    if depth == 0 {
        return leaf.boxed();
    }
    let inner = wild(depth - 1);
    let b = |w: Wild| Box::new(w);
    prop_oneof![
        1 => leaf,
        2 => (inner.clone(), inner.clone()).prop_map(move |(x, y)| Wild::Add(b(x), b(y))),
        1 => (inner.clone(), inner.clone()).prop_map(move |(x, y)| Wild::Sub(b(x), b(y))),
        3 => (inner.clone(), inner.clone()).prop_map(move |(x, y)| Wild::Mul(b(x), b(y))),
        2 => (inner.clone(), inner.clone()).prop_map(move |(x, y)| Wild::Div(b(x), b(y))),
        3 => (inner.clone(), -4i64..=4, 1i64..=4).prop_map(move |(x, p, q)| Wild::Pow(b(x), p, q)),
        1 => (inner.clone(), inner.clone()).prop_map(move |(x, y)| Wild::PowSym(b(x), b(y))),
        1 => (
            prop_oneof![
                Just(Func::Sin),
                Just(Func::Exp),
                Just(Func::Ln),
                Just(Func::Abs),
                Just(Func::Atan),
                Just(Func::Asin),
            ],
            inner
        )
            .prop_map(move |(f, x)| Wild::Call(f, b(x))),
    ]
    .boxed()
}

fn build_wild(pool: &mut ExprPool, syms: &[SymId; 3], w: &Wild) -> ExprId {
    let go = |pool: &mut ExprPool, w: &Wild| build_wild(pool, syms, w);
    match w {
        Wild::Sym(i) => pool.sym(syms[*i]),
        Wild::Num(n, d) => pool.rational(*n, *d),
        Wild::Add(a, c)
        | Wild::Sub(a, c)
        | Wild::Mul(a, c)
        | Wild::Div(a, c)
        | Wild::PowSym(a, c) => {
            let (a, c2) = (go(pool, a), go(pool, c));
            match w {
                Wild::Add(..) => pool.add(a, c2),
                Wild::Sub(..) => pool.sub(a, c2),
                Wild::Mul(..) => pool.mul(a, c2),
                Wild::Div(..) => pool.div(a, c2),
                _ => pool.pow(a, c2),
            }
        }
        Wild::Pow(a, p, q) => {
            let a = go(pool, a);
            let e = pool.rational(*p, *q);
            pool.pow(a, e)
        }
        Wild::Call(f, a) => {
            let a = go(pool, a);
            pool.call(*f, &[a])
        }
    }
}

/// The value of an expression computed as written, in the pool's `f64` meaning (integer
/// powers by `powi`, others by `powf`), with the largest magnitude of its intermediate values
/// and whether rounding is amplified without bound somewhere (a fractional power or logarithm
/// of a value within rounding of zero, `asin` within rounding of ±1, a negative number to a
/// symbolic power), where the rounding of a different but equal arrangement is not small.
#[derive(Default)]
struct AsWritten {
    largest: f64,
    ill_conditioned: bool,
}

impl AsWritten {
    fn value(&mut self, w: &Wild, at: &[f64; 3]) -> f64 {
        let v = match w {
            Wild::Sym(i) => at[*i],
            Wild::Num(n, d) => *n as f64 / *d as f64,
            Wild::Add(a, b) => self.value(a, at) + self.value(b, at),
            Wild::Sub(a, b) => self.value(a, at) - self.value(b, at),
            Wild::Mul(a, b) => self.value(a, at) * self.value(b, at),
            Wild::Div(a, b) => self.value(a, at) / self.value(b, at),
            Wild::Pow(a, p, q) => {
                let a = self.value(a, at);
                if p % q == 0 {
                    a.powi((p / q) as i32)
                } else {
                    self.near_zero(a);
                    a.powf(*p as f64 / *q as f64)
                }
            }
            Wild::PowSym(a, b) => {
                let (a, b) = (self.value(a, at), self.value(b, at));
                self.near_zero(a);
                if a < 0.0 {
                    // Defined only where the exponent is a whole number, which rounding decides.
                    self.ill_conditioned = true;
                }
                a.powf(b)
            }
            Wild::Call(f, a) => {
                let a = self.value(a, at);
                match f {
                    Func::Ln => self.near_zero(a),
                    Func::Asin => self.near_zero(1.0 - a.abs()),
                    _ => {}
                }
                f.apply(&[a])
            }
        };
        self.largest = self.largest.max(v.abs());
        v
    }

    fn near_zero(&mut self, a: f64) {
        if a.abs() <= 1e-6 * (1.0 + self.largest) {
            self.ill_conditioned = true;
        }
    }
}

proptest! {
    /// The canonical form never changes a defined value: wherever an expression written
    /// without guards evaluates (as written) to a finite number, its canonical form evaluates
    /// to the same number up to rounding. (Where it is undefined, the canonical form may be
    /// defined: `x/x` is 1.)
    #[test]
    fn canonical_form_never_changes_a_defined_value(
        w in wild(5),
        at in [-2.0f64..2.0, -2.0f64..2.0, -2.0f64..2.0],
    ) {
        let (mut pool, syms) = pool_xyz();
        let e = build_wild(&mut pool, &syms, &w);
        let mut written = AsWritten::default();
        let literal = written.value(&w, &at);
        let largest = written.largest;
        prop_assume!(literal.is_finite() && largest < 1e6 && !written.ill_conditioned);
        // The canonical arrangement may have intermediate values out of range where the written
        // one has not (`(x·(z/x)^(2/3))^6561` is `x^2187·z^4374`, an overflow times an
        // underflow): that is rounding, not a changed value.
        let nodes = pool.postorder(&[e]);
        let tape = Tape::new(&pool, &nodes);
        let (mut slots, mut values) = (vec![0.0; tape.n_slots()], vec![0.0; nodes.len()]);
        tape.eval(&at, &mut slots, &mut values);
        prop_assume!(values.iter().all(|v| v.abs() < 1e12 || v.is_nan()));
        let canonical = pool.eval(e, &at);
        prop_assert!(
            (canonical - literal).abs() <= 1e-9 * (1.0 + largest),
            "{w:?} = {} is {canonical}, as written {literal}",
            pool.display(e)
        );
    }
}
