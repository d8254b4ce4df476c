//! Print → parse round trips through the *real* front end: `ExprPool::display` must write the
//! model language, so that `syntax::parse_expr` followed by `mechanics::lower_ast` (names
//! resolved to the same symbols) gives back the same hash-consed expression.
//!
//! The expression strategy follows the one of the pool's own property tests (`src/expr/tests`),
//! which check printing against a test-only parser; this file checks it against the parser that
//! users' models go through. Float constants (quadrature results) are exempt from identity:
//! the language's number literals are exact decimals, so a float prints as its shortest
//! decimal and reads back as that exact rational — the same value, a different node; for
//! them the round trip must preserve the value to the last bit.

use std::collections::BTreeMap;

use model_dsl::expr::{ExprId, ExprPool, Func, Node, SymId};
use model_dsl::mechanics::lower_ast;
use model_dsl::syntax::parse_expr;
use proptest::prelude::*;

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
    Div(Box<Recipe>, Box<Recipe>),
    Neg(Box<Recipe>),
    /// `a^n` for an integer `-3 ≤ n ≤ 4`.
    Powi(Box<Recipe>, i64),
    /// `a^(p/q)`.
    Pow(Box<Recipe>, i64, i64),
    /// `a^b` with a symbolic exponent.
    PowExpr(Box<Recipe>, Box<Recipe>),
    Call(Func, Box<Recipe>),
    Call2(Func, Box<Recipe>, Box<Recipe>),
}

fn leaf(floats: bool) -> BoxedStrategy<Recipe> {
    let exact = prop_oneof![
        4 => (0..3usize).prop_map(Recipe::Sym),
        2 => (-12i64..=12).prop_map(Recipe::Int),
        2 => (-7i64..=7, 1i64..=6).prop_map(|(n, d)| Recipe::Rational(n, d)),
        1 => Just(Recipe::Pi),
    ];
    if floats {
        prop_oneof![
            6 => exact,
            1 => prop_oneof![-3.0f64..3.0, -1e-7f64..1e-7, -1e3f64..1e3].prop_map(Recipe::Float),
        ]
        .boxed()
    } else {
        exact.boxed()
    }
}

fn recipe(depth: u32, floats: bool) -> BoxedStrategy<Recipe> {
    if depth == 0 {
        return leaf(floats);
    }
    let inner = recipe(depth - 1, floats);
    let b = |r: Recipe| Box::new(r);
    let funcs = prop::sample::select(
        Func::ALL
            .into_iter()
            .filter(|f| f.arity() == 1)
            .collect::<Vec<_>>(),
    );
    let ops = prop_oneof![
        3 => (inner.clone(), inner.clone()).prop_map(move |(x, y)| Recipe::Add(b(x), b(y))),
        3 => (inner.clone(), inner.clone()).prop_map(move |(x, y)| Recipe::Sub(b(x), b(y))),
        3 => (inner.clone(), inner.clone()).prop_map(move |(x, y)| Recipe::Mul(b(x), b(y))),
        2 => (inner.clone(), inner.clone()).prop_map(move |(x, y)| Recipe::Div(b(x), b(y))),
        2 => inner.clone().prop_map(move |x| Recipe::Neg(b(x))),
        2 => (inner.clone(), -3i64..=4).prop_map(move |(x, n)| Recipe::Powi(b(x), n)),
        1 => (inner.clone(), -5i64..=5, 1i64..=4).prop_map(move |(x, p, q)| Recipe::Pow(b(x), p, q)),
        1 => (inner.clone(), inner.clone()).prop_map(move |(x, y)| Recipe::PowExpr(b(x), b(y))),
        2 => (funcs, inner.clone()).prop_map(move |(f, x)| Recipe::Call(f, b(x))),
        1 => (prop_oneof![Just(Func::Min), Just(Func::Max), Just(Func::Atan2)], inner.clone(), inner)
            .prop_map(move |(f, x, y)| Recipe::Call2(f, b(x), b(y))),
    ];
    prop_oneof![1 => leaf(floats), 4 => ops].boxed()
}

fn build(pool: &mut ExprPool, syms: &[SymId; 3], r: &Recipe) -> ExprId {
    let go = |pool: &mut ExprPool, r: &Recipe| build(pool, syms, r);
    match r {
        Recipe::Sym(i) => pool.sym(syms[*i]),
        Recipe::Int(n) => pool.int(*n),
        Recipe::Rational(n, d) => pool.rational(*n, *d),
        Recipe::Float(x) => pool.float(*x),
        Recipe::Pi => pool.pi(),
        Recipe::Add(a, c) | Recipe::Sub(a, c) | Recipe::Mul(a, c) | Recipe::Div(a, c) => {
            let (a2, c2) = (go(pool, a), go(pool, c));
            match r {
                Recipe::Add(..) => pool.add(a2, c2),
                Recipe::Sub(..) => pool.sub(a2, c2),
                Recipe::Mul(..) => pool.mul(a2, c2),
                _ => pool.div(a2, c2),
            }
        }
        Recipe::Neg(a) => {
            let a = go(pool, a);
            pool.neg(a)
        }
        Recipe::Powi(a, n) => {
            let a = go(pool, a);
            pool.powi(a, *n)
        }
        Recipe::Pow(a, p, q) => {
            let a = go(pool, a);
            let e = pool.rational(*p, *q);
            pool.pow(a, e)
        }
        Recipe::PowExpr(a, e) => {
            let a = go(pool, a);
            let e = go(pool, e);
            pool.pow(a, e)
        }
        Recipe::Call(f, a) => {
            let a = go(pool, a);
            pool.call(*f, &[a])
        }
        Recipe::Call2(f, a, c) => {
            let a = go(pool, a);
            let c = go(pool, c);
            pool.call(*f, &[a, c])
        }
    }
}

/// Parses `text` with the real parser and lowers it, resolving names by the pool's symbol
/// names (`der(...)` included, as `lower_ast` looks rates up by their printed text).
fn read_back(
    pool: &mut ExprPool,
    names: &BTreeMap<String, SymId>,
    text: &str,
) -> Result<ExprId, String> {
    let ast = parse_expr(text).map_err(|d| format!("`{text}` does not parse: {}", d[0].message))?;
    let mut lookup = |name: &str, pool: &mut ExprPool| names.get(name).map(|&s| pool.sym(s));
    lower_ast(pool, &ast, &mut lookup).map_err(|e| format!("`{text}` does not lower: {e}"))
}

fn setup() -> (ExprPool, [SymId; 3], BTreeMap<String, SymId>) {
    let mut pool = ExprPool::new();
    let syms = [
        pool.new_symbol("x"),
        pool.new_symbol("y"),
        pool.new_symbol("θ"),
    ];
    let names = syms
        .iter()
        .map(|&s| (pool.symbol_name(s).to_string(), s))
        .collect();
    (pool, syms, names)
}

fn has_float(pool: &ExprPool, e: ExprId) -> bool {
    pool.postorder(&[e])
        .into_iter()
        .any(|n| matches!(pool.node(n), Node::Float(_)))
}

/// The largest magnitude of any subexpression of `e` at `at`.
fn largest_intermediate(pool: &ExprPool, e: ExprId, at: &[f64]) -> f64 {
    pool.postorder(&[e])
        .into_iter()
        .map(|n| pool.eval(n, at).abs())
        .filter(|v| !v.is_nan())
        .fold(0.0, f64::max)
}

fn cases() -> u32 {
    std::env::var("LMC_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(500)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    /// Exact expressions come back as the very same node.
    #[test]
    fn display_parse_lower_is_the_identity(r in recipe(5, false)) {
        let (mut pool, syms, names) = setup();
        let e = build(&mut pool, &syms, &r);
        // Exact arithmetic that overflows `i64` falls back to floats (see above).
        if has_float(&pool, e) {
            return Ok(());
        }
        let text = pool.display(e).to_string();
        let back = read_back(&mut pool, &names, &text);
        prop_assert!(back.is_ok(), "{}", back.unwrap_err());
        let back = back.expect("checked");
        prop_assert_eq!(back, e, "`{}` reads back as `{}`", text, pool.display(back));
    }

    /// With floats, the value survives (every float prints in its shortest round-trip form, so
    /// the decimal read back is the same `f64`, up to the rounding of exact rational arithmetic
    /// on it) and a second round trip is the identity.
    #[test]
    fn floats_keep_their_value(r in recipe(4, true), at in [-2.0f64..2.0, -2.0f64..2.0, -2.0f64..2.0]) {
        let (mut pool, syms, names) = setup();
        let e = build(&mut pool, &syms, &r);
        let text = pool.display(e).to_string();
        let back = read_back(&mut pool, &names, &text);
        prop_assert!(back.is_ok(), "{}", back.unwrap_err());
        let back = back.expect("checked");
        if !has_float(&pool, e) {
            prop_assert_eq!(back, e, "`{}`", text);
        }
        // Rounding differs between float and exact arithmetic; where intermediate values are
        // large (a sine of 10⁸), that difference is no longer small, so skip.
        if largest_intermediate(&pool, e, &at) > 1e4 || largest_intermediate(&pool, back, &at) > 1e4 {
            return Ok(());
        }
        let (a, b) = (pool.eval(e, &at), pool.eval(back, &at));
        prop_assert!(
            a == b || (a - b).abs() <= 1e-9 * (1.0 + a.abs()) || (a.is_nan() && b.is_nan()),
            "`{}` = {} but reads back as `{}` = {}", text, a, pool.display(back), b
        );
        // (Exact arithmetic on long decimals may overflow into floats again; then only the
        // value is kept.)
        if !has_float(&pool, back) {
            let again = pool.display(back).to_string();
            let twice = read_back(&mut pool, &names, &again);
            prop_assert_eq!(twice, Ok(back), "`{}`", again);
        }
    }
}

/// Every derived equation, output and initial value of the shipped models (and of
/// `tests/data/functions.lm`) prints as text that
/// reads back (with the system's symbol names) as the same expression, or, with quadrature
/// floats in it, one of the same value.
#[test]
fn derived_equations_round_trip() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("the models folder")
        .map(|e| e.expect("an entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "lm"))
        .collect();
    files.sort();
    assert!(files.len() >= 5);
    // And the test model of the inverse and hyperbolic functions.
    files.push(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/functions.lm"));
    for path in files {
        let source = std::fs::read_to_string(&path).expect("readable");
        let system = model_dsl::compile(&source, &Default::default())
            .unwrap_or_else(|d| panic!("{}: {}", path.display(), d[0].message));
        let mut pool = system.pool.clone();
        // The rates y′ of the first-order form are named `x'`, which is not a name of the
        // language (a system is not a model): rename them to fresh symbols for the test.
        let mut rename = BTreeMap::new();
        for s in pool.symbols().collect::<Vec<_>>() {
            if pool.symbol_name(s).contains('\'') {
                let fresh = pool.new_symbol(&format!("rate_{}", s.index()));
                rename.insert(s, pool.sym(fresh));
            }
        }
        let mut names = BTreeMap::new();
        for s in pool.symbols().collect::<Vec<_>>() {
            if rename.contains_key(&s) {
                continue;
            }
            let previous = names.insert(pool.symbol_name(s).to_string(), s);
            assert!(
                previous.is_none(),
                "{}: two symbols named `{}`",
                path.display(),
                pool.symbol_name(s)
            );
        }
        let mut values = vec![0.5; pool.n_symbols()];
        for p in &system.params {
            values[p.sym.index()] = p.value;
        }
        let exprs = system
            .equations
            .iter()
            .map(|e| e.residual)
            .chain(system.outputs.iter().map(|o| o.expr))
            .chain(system.states.iter().map(|s| s.init));
        let exprs: Vec<ExprId> = exprs.collect();
        for e in pool.subst_all(&exprs, &rename) {
            let text = pool.display(e).to_string();
            let back = read_back(&mut pool, &names, &text)
                .unwrap_or_else(|err| panic!("{}: {err}", path.display()));
            if has_float(&pool, e) {
                let (a, b) = (pool.eval(e, &values), pool.eval(back, &values));
                assert!(
                    (a - b).abs() <= 1e-12 * (1.0 + a.abs()),
                    "`{text}`: {a} vs {b}"
                );
            } else {
                assert_eq!(
                    back,
                    e,
                    "{}: `{text}` reads back as `{}`",
                    path.display(),
                    pool.display(back)
                );
            }
        }
    }
}

/// Found by `display_parse_lower_is_the_identity`: `x/0^2` (a symbolic `0^-2`, which has no
/// value) printed as `x/0^2`, which reads back as `x/0`, that is `x*0^-1`; and
/// `1/(1/8)^343` likewise.
#[test]
fn negative_powers_of_zero_print_as_written() {
    let (mut pool, syms, names) = setup();
    let x = pool.sym(syms[0]);
    let zero = pool.zero();
    for n in [-1, -2, -3] {
        let p = pool.powi(zero, n);
        let e = pool.mul(x, p);
        let text = pool.display(e).to_string();
        assert_eq!(read_back(&mut pool, &names, &text), Ok(e), "`{text}`");
    }
    // The same for a power of a number that overflows: `(1/8)^-343` is kept symbolic, and
    // `1/(1/8)^343` would read back as the inverse of a subnormal float.
    let eighth = pool.rational(1, 8);
    let p = pool.powi(eighth, -343);
    let e = pool.mul(x, p);
    let text = pool.display(e).to_string();
    assert_eq!(text, "x*(1/8)^(-343)");
    assert_eq!(read_back(&mut pool, &names, &text), Ok(e));
    let half = pool.rational(-1, 2);
    let p = pool.pow(zero, half);
    let text = pool.display(p).to_string();
    assert_eq!(text, "0^(-1/2)");
    assert_eq!(read_back(&mut pool, &names, &text), Ok(p));
}

/// Sums of products of a few atoms chosen so that the display simplifications apply often:
/// like terms, cancelling terms, `sin²u + cos²u`, shared parameter factors (`x` is the
/// parameter, `y` and `θ` the variables) and squares of sums to expand.
fn identity_rich() -> BoxedStrategy<Recipe> {
    let b = |r: Recipe| Box::new(r);
    let atom = prop_oneof![
        (0..3usize).prop_map(Recipe::Sym),
        (0..3usize)
            .prop_map(move |i| Recipe::Powi(b(Recipe::Call(Func::Sin, b(Recipe::Sym(i)))), 2)),
        (0..3usize)
            .prop_map(move |i| Recipe::Powi(b(Recipe::Call(Func::Cos, b(Recipe::Sym(i)))), 2)),
        (0..3usize, 0..3usize)
            .prop_map(move |(i, j)| Recipe::Add(b(Recipe::Sym(i)), b(Recipe::Sym(j)))),
        (0..3usize, 0..3usize).prop_map(move |(i, j)| Recipe::Powi(
            b(Recipe::Sub(b(Recipe::Sym(i)), b(Recipe::Sym(j)))),
            2
        )),
        Just(Recipe::Float(std::f64::consts::PI / 3.0)),
        Just(Recipe::Float(0.1 + 0.2)),
    ];
    let term = (
        prop_oneof![
            (-4i64..=4).prop_map(Recipe::Int),
            (-3i64..=3, 1i64..=3).prop_map(|(n, d)| Recipe::Rational(n, d))
        ],
        prop::collection::vec(atom, 0..4),
    )
        .prop_map(move |(c, atoms)| {
            atoms
                .into_iter()
                .fold(c, |acc, a| Recipe::Mul(b(acc), b(a)))
        });
    prop::collection::vec(term, 1..7)
        .prop_map(move |terms| {
            terms
                .into_iter()
                .reduce(|acc, t| Recipe::Add(b(acc), b(t)))
                .expect("at least one term")
        })
        .boxed()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    /// The display form (simplified by `tidy`, broken into lines) reads back, through the real
    /// parser, to an expression numerically equal to the original at random points.
    #[test]
    fn tidied_text_reads_back_numerically_equal(
        r in prop_oneof![recipe(4, true), identity_rich()],
        at in [-2.0f64..2.0, -2.0f64..2.0, -2.0f64..2.0],
        width in 20usize..100,
    ) {
        let (mut pool, syms, names) = setup();
        let e = build(&mut pool, &syms, &r);
        let parameter = syms[0];
        let tidied = pool.tidy(e, &|s| s == parameter);
        let one_line = pool.display(tidied).to_string();
        let text = model_dsl::expr::wrap_text(&one_line, 0, 4, width);
        let back = read_back(&mut pool, &names, &text);
        prop_assert!(back.is_ok(), "{}", back.unwrap_err());
        let back = back.expect("checked");
        let (a, b) = (pool.eval(e, &at), pool.eval(back, &at));
        if !a.is_finite() {
            return Ok(());
        }
        // Rounding differs between the forms (an expanded square, a float read back as an
        // exact constant); it is relative to the largest intermediate value.
        let scale = largest_intermediate(&pool, e, &at).max(largest_intermediate(&pool, back, &at));
        if scale > 1e6 {
            return Ok(());
        }
        prop_assert!(
            (a - b).abs() <= 1e-9 * (1.0 + scale),
            "`{}` = {} but its display form `{}` = {}", pool.display(e), a, text, b
        );
    }
}
