//! Specific identities of the canonical form, derivatives and printing.

use super::parse::parse;
use crate::expr::{ExprPool, Func, Node, Rational, SymId, Tangent, Tape};

fn pool_xyz() -> (ExprPool, [SymId; 3]) {
    let mut pool = ExprPool::new();
    let x = pool.new_symbol("x");
    let y = pool.new_symbol("y");
    let z = pool.new_symbol("z");
    (pool, [x, y, z])
}

/// Parses `text` with the test grammar (the symbols must exist).
fn p(pool: &mut ExprPool, text: &str) -> crate::expr::ExprId {
    parse(pool, text).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn like_terms_and_powers_collect() {
    let (mut pool, [x, ..]) = pool_xyz();
    let x = pool.sym(x);
    let xx = pool.add(x, x);
    let two = pool.int(2);
    assert_eq!(xx, pool.mul(two, x));
    assert_eq!(pool.mul(x, x), pool.powi(x, 2));
    assert_eq!(pool.div(x, x), pool.one());
    let one = pool.one();
    let a = pool.add(x, one);
    let b = pool.add(one, x);
    assert_eq!(a, b);
    let d = pool.sub(a, b);
    assert!(pool.is_zero(d));
}

#[test]
fn rational_arithmetic_is_exact() {
    let mut pool = ExprPool::new();
    let half = pool.rational(1, 2);
    let third = pool.rational(1, 3);
    let s = pool.add(half, third);
    assert_eq!(pool.as_rational(s), Rational::new(5, 6));
    assert_eq!(pool.node(s), &Node::Rational(Rational::new(5, 6).unwrap()));
    // 2^70 overflows i64 and falls back to a float.
    let two = pool.int(2);
    let big = pool.powi(two, 70);
    assert_eq!(pool.const_value(big), Some(2f64.powi(70)));
    assert!(matches!(pool.node(big), Node::Float(_)));
    // Exact roots fold, others stay symbolic.
    let four = pool.rational(9, 4);
    let r = pool.sqrt(four);
    assert_eq!(pool.as_rational(r), Rational::new(3, 2));
    let s2 = pool.sqrt(two);
    assert!(matches!(pool.node(s2), Node::Pow(..)));
    assert_eq!(pool.mul(s2, s2), two);
}

#[test]
fn floats_mix_with_rationals() {
    let mut pool = ExprPool::new();
    let a = pool.float(0.25);
    let b = pool.rational(1, 2);
    let s = pool.add(a, b);
    assert_eq!(pool.as_rational(s), None);
    assert_eq!(pool.const_value(s), Some(0.75));
    assert_eq!(pool.float(3.0), pool.int(3));
    assert_eq!(pool.float(-0.0), pool.zero());
    let c = pool.float(0.5);
    assert_eq!(pool.add(a, a), c);
    // 0.25 · 4 lands on an integer and becomes exact.
    let four = pool.int(4);
    assert_eq!(pool.mul(a, four), pool.one());
}

#[test]
fn quotients_cancel_and_powers_of_products_distribute() {
    let (mut pool, [x, y, _]) = pool_xyz();
    let e = p(&mut pool, "(2*x*y)^2/(4*x)");
    assert_eq!(e, p(&mut pool, "x*y^2"));
    let e = p(&mut pool, "(x^2)^(1/2)");
    assert!(matches!(pool.node(e), Node::Pow(..)), "not simplified to x");
    let sx = pool.sym(x);
    let sy = pool.sym(y);
    let q = pool.div(sx, sy);
    assert_eq!(pool.mul(q, sy), sx);
}

#[test]
fn special_values_fold_and_arguments_stay() {
    let (mut pool, [x, ..]) = pool_xyz();
    let zero = pool.zero();
    let one = pool.one();
    assert_eq!(pool.sin(zero), zero);
    assert_eq!(pool.cos(zero), one);
    assert_eq!(pool.ln(one), zero);
    assert_eq!(pool.exp(zero), one);
    let m3 = pool.int(-3);
    let three = pool.int(3);
    assert_eq!(pool.abs(m3), three);
    assert_eq!(pool.call(Func::Sign, &[m3]), pool.int(-1));
    assert_eq!(pool.call(Func::Step, &[zero]), zero);
    assert_eq!(pool.call(Func::Max, &[m3, three]), three);
    let sx0 = pool.sym(x);
    assert_eq!(pool.call(Func::Min, &[sx0, sx0]), sx0);
    // sin(1) is not folded: it is exact only symbolically.
    let s1 = pool.sin(one);
    assert!(matches!(pool.node(s1), Node::Call(..)));
    let sx = pool.sym(x);
    let e = p(&mut pool, "cos(x - 2*pi/3)");
    let Node::Call(Func::Cos, args) = pool.node(e).clone() else {
        panic!("not a cosine")
    };
    let shift = p(&mut pool, "2*pi/3");
    assert_eq!(args[0], pool.sub(sx, shift));
}

#[test]
fn derivative_of_sin_of_square() {
    let (mut pool, [x, ..]) = pool_xyz();
    let e = p(&mut pool, "sin(x^2)");
    let d = pool.diff(e, x);
    assert_eq!(d, p(&mut pool, "2*x*cos(x^2)"));
    assert_eq!(pool.display(d).to_string(), "2*x*cos(x^2)");
    // The memo makes a repeated derivative free and the second derivative is consistent.
    let len = pool.len();
    assert_eq!(pool.diff(e, x), d);
    assert_eq!(pool.len(), len);
    let dd = pool.diff(d, x);
    assert_eq!(dd, p(&mut pool, "2*cos(x^2) - 4*x^2*sin(x^2)"));
}

#[test]
fn derivative_rules() {
    let (mut pool, [x, y, _]) = pool_xyz();
    let cases = [
        ("x^x", "x^x*(ln(x) + 1)"),
        ("x^y", "y*x^(y - 1)"),
        ("tan(x)", "1 + tan(x)^2"),
        ("tanh(2*x)", "2*(1 - tanh(2*x)^2)"),
        ("exp(x*y)", "y*exp(x*y)"),
        ("ln(1 + x^2)", "2*x/(1 + x^2)"),
        ("abs(x)", "sign(x)"),
        ("step(x) + sign(x)", "0"),
        ("min(x, y^2)", "step(y^2 - x)"),
        ("max(x, 3*x)", "3 - 2*step(-2*x)"),
        ("1/x", "-1/x^2"),
        ("sqrt(x)", "1/(2*sqrt(x))"),
    ];
    for (e, d) in cases {
        let e = p(&mut pool, e);
        let d = p(&mut pool, d);
        let got = pool.diff(e, x);
        assert_eq!(
            got,
            d,
            "d/dx {} = {}, expected {}",
            pool.display(e),
            pool.display(got),
            pool.display(d)
        );
    }
    let e = p(&mut pool, "x*y");
    assert_eq!(pool.diff(e, y), pool.sym(x));
}

/// The total time derivative of `cⱼ·S²/2` for a shared sum `S = v + Σₖ cₖ·q̇ₖ` is
/// `cⱼ·S·Ṡ`-shaped: every j reuses the one node `Ṡ = v̇ + Σₖ cₖ·q̈ₖ`, where the sum over symbols
/// `Σₖ ∂/∂q̇ₖ(·)·q̈ₖ` would give each j its own n-term sum.
#[test]
fn derivative_along_a_tangent_shares_the_derivative_of_a_shared_sum() {
    let mut pool = ExprPool::new();
    let n = 8;
    let v = pool.new_symbol("v");
    let dv = pool.new_symbol("der(v)");
    let rates: Vec<SymId> = (0..n)
        .map(|k| pool.new_symbol(&format!("der(q_{k})")))
        .collect();
    let accelerations: Vec<SymId> = (0..n)
        .map(|k| pool.new_symbol(&format!("der(der(q_{k}))")))
        .collect();
    let mut terms = vec![pool.sym(v)];
    for (k, &r) in rates.iter().enumerate() {
        let c = pool.int(k as i64 + 2);
        let r = pool.sym(r);
        terms.push(pool.mul(c, r));
    }
    let s = pool.sum(&terms);
    let mut map = std::collections::BTreeMap::new();
    map.insert(v, pool.sym(dv));
    for (&r, &a) in rates.iter().zip(&accelerations) {
        map.insert(r, pool.sym(a));
    }
    let mut tangent = Tangent::new(map);
    let ds = pool.diff_along(s, &mut tangent);
    assert_eq!(
        pool.display(ds).to_string(),
        "der(v) + 2*der(der(q_0)) + 3*der(der(q_1)) + 4*der(der(q_2)) + 5*der(der(q_3)) \
         + 6*der(der(q_4)) + 7*der(der(q_5)) + 8*der(der(q_6)) + 9*der(der(q_7))"
    );
    let square = pool.powi(s, 2);
    let m = pool.new_symbol("m");
    let m = pool.sym(m);
    for &r in &rates {
        let momentum = {
            let d = pool.diff(square, r);
            pool.mul(m, d)
        };
        let d_momentum = pool.diff_along(momentum, &mut tangent);
        // m·cⱼ·2·S is a product with S as a factor; its time derivative has Ṡ as a factor.
        let Node::Mul(factors) = pool.node(d_momentum).clone() else {
            panic!("not a product: {}", pool.display(d_momentum))
        };
        assert!(factors.contains(&ds), "{}", pool.display(d_momentum));
    }
}

#[test]
fn lazy_expansion_is_refused_past_its_limit() {
    let (mut pool, [x, y, _]) = pool_xyz();
    let e = p(&mut pool, "z*(1 + x + y)^3");
    // 3·3 = 9 terms, then 9·3 = 27: refused at the cube with a limit of 26.
    match pool.lazy_polynomial_terms(e, &[x, y], 26) {
        Err(crate::expr::ExpansionError::TooManyTerms { at, terms, limit }) => {
            assert_eq!(
                (pool.display(at).to_string(), terms, limit),
                ("(x + y + 1)^3".to_string(), 27, 26)
            );
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
    let terms = pool
        .lazy_polynomial_terms(e, &[x, y], 27)
        .expect("within the limit");
    // The monomials of degree ≤ 3 in two variables; x·y²'s coefficient is 3·z.
    assert_eq!(terms.len(), 10);
    let xy2 = terms
        .iter()
        .find(|t| t.exponents == [(0, 1), (1, 2)])
        .expect("x*y^2");
    let c = pool.lazy_coefficient(xy2);
    assert_eq!(pool.display(c).to_string(), "3*z");
}

#[test]
fn printing_is_clean() {
    let mut pool = ExprPool::new();
    let _theta = pool.new_symbol("theta");
    let _x = pool.new_symbol("x");
    let _y = pool.new_symbol("y");
    let cases = [
        ("sin(theta - 2*pi/3)", "sin(theta - 2*pi/3)"),
        ("-x^2", "-x^2"),
        ("(-x)^2", "x^2"),
        ("x/(2*y)", "x/(2*y)"),
        ("1/(x + 1)", "1/(x + 1)"),
        ("x - y - 3/4", "x - y - 3/4"),
        ("(x + y)^(3/2)", "(x + y)^(3/2)"),
        ("x^y^2", "x^y^2"),
        ("(x^y)^(1/2)", "sqrt(x^y)"),
        ("2^(1/3)", "2^(1/3)"),
        ("(1/2)^x", "(1/2)^x"),
        ("(-1)^x", "(-1)^x"),
        ("x^(-y)", "x^(-y)"),
        ("1.5e-5*x", "1.5e-5*x"),
        ("-0.25*x/y", "-0.25*x/y"),
        ("min(x, -y)", "min(x, -y)"),
        ("x*(y + 1)^2/x^3", "(y + 1)^2/x^2"),
        ("1/sqrt(x)", "1/sqrt(x)"),
        ("2 + 2*pi*x", "2*pi*x + 2"),
    ];
    for (text, printed) in cases {
        let e = p(&mut pool, text);
        assert_eq!(pool.display(e).to_string(), printed, "printing `{text}`");
    }
}

#[test]
fn substitution_is_simultaneous() {
    let (mut pool, [x, y, _]) = pool_xyz();
    let e = p(&mut pool, "x^2 + sin(y)");
    let sx = pool.sym(x);
    let sy = pool.sym(y);
    let map = [(x, sy), (y, sx)].into_iter().collect();
    assert_eq!(pool.subst(e, &map), p(&mut pool, "y^2 + sin(x)"));
    let two = pool.int(2);
    let map = [(x, two)].into_iter().collect();
    assert_eq!(pool.subst(e, &map), p(&mut pool, "4 + sin(y)"));
    let f = p(&mut pool, "sin(y)*x");
    let both = pool.subst_all(&[e, f, sy], &map);
    assert_eq!(
        both,
        [p(&mut pool, "4 + sin(y)"), p(&mut pool, "2*sin(y)"), sy]
    );
}

#[test]
fn tape_evaluates_shared_roots() {
    let (mut pool, _) = pool_xyz();
    let a = p(&mut pool, "sqrt(1 + x^2)*y - 1/sqrt(1 + x^2)");
    let b = p(&mut pool, "x^1.5 + y^y + min(x, y)");
    let tape = Tape::new(&pool, &[a, b, a]);
    let mut slots = vec![0.0; tape.n_slots()];
    let mut out = [0.0; 3];
    let values = [0.7, 1.3, 0.0];
    tape.eval(&values, &mut slots, &mut out);
    let r = (1.0f64 + 0.49).sqrt();
    assert!((out[0] - (r * 1.3 - 1.0 / r)).abs() < 1e-14);
    assert!((out[1] - (0.7f64.powf(1.5) + 1.3f64.powf(1.3) + 0.7)).abs() < 1e-14);
    assert_eq!(out[0], out[2]);
}

#[test]
fn latex_snapshot() {
    let mut pool = ExprPool::new();
    for name in ["J", "omega", "psi_f", "i_q", "theta", "k", "x", "c"] {
        pool.new_symbol(name);
    }
    let text = "1/2*J*omega^2 + 3/2*psi_f*i_q*cos(theta - 2*pi/3) - k*x^2/(2*(1 + x^2)) \
                + sqrt(1 + x^2) - 1.3e-5*abs(omega)*sign(omega) + min(x, 0)^(3/2) + 2^x*3^c \
                + exp(-x)/sqrt(x)";
    let e = p(&mut pool, text);
    let name = |s: SymId| match pool.symbol_name(s) {
        "omega" => "\\omega".to_owned(),
        "theta" => "\\theta".to_owned(),
        "psi_f" => "\\psi_{f}".to_owned(),
        "i_q" => "i_{q}".to_owned(),
        other => other.to_owned(),
    };
    let latex = pool.latex(e, &name);
    insta::assert_snapshot!(format!("{}\n\n{latex}", pool.display(e)));
}

#[test]
fn expansion_and_polynomial_terms() {
    let (mut pool, [x, y, _]) = pool_xyz();
    let e = p(&mut pool, "(x + 1)^2*(y - 1) + z*(x - y)");
    let expanded = pool.expand(e);
    assert_eq!(
        pool.display(expanded).to_string(),
        "y - 2*x - x^2 + x^2*y + 2*x*y + x*z - y*z - 1"
    );
    let terms = pool
        .polynomial_terms(e, &[x, y])
        .expect("a polynomial in x and y");
    let shown: Vec<String> = terms
        .iter()
        .map(|(exps, c)| format!("{exps:?}: {}", pool.display(*c)))
        .collect();
    assert_eq!(
        shown,
        [
            "[0, 0]: -1",
            "[0, 1]: 1 - z",
            "[1, 0]: z - 2",
            "[1, 1]: 2",
            "[2, 0]: -1",
            "[2, 1]: 1"
        ]
    );
    // Function calls are atoms of the expansion: their arguments are left alone, and a call is
    // a coefficient when free of the variables.
    let e = p(&mut pool, "(sin(z*(z + 1)) + x)^2");
    let terms = pool.polynomial_terms(e, &[x]).expect("a polynomial in x");
    assert_eq!(terms.len(), 3);
    assert_eq!(terms[0].1, p(&mut pool, "sin(z*(z + 1))^2"));
}

#[test]
fn non_polynomials_name_the_offending_factor() {
    let (mut pool, [x, y, _]) = pool_xyz();
    for (text, offending) in [
        ("y*sin(x) + 1", "sin(x)"),
        ("y/(1 + x)", "1/(1 + x)"),
        ("x^(1/2)*y", "sqrt(x)"),
        ("y^x", "y^x"),
        ("1/x", "1/x"),
    ] {
        let e = p(&mut pool, text);
        let offending = p(&mut pool, offending);
        assert_eq!(
            pool.polynomial_terms(e, &[x]),
            Err(crate::expr::NotPolynomial { offending })
        );
    }
    let e = p(&mut pool, "y^x");
    assert!(pool.polynomial_terms(e, &[y]).is_err(), "symbolic exponent");
    let e = p(&mut pool, "y^2/(1 + x)");
    assert!(pool.polynomial_terms(e, &[y]).is_ok(), "x is a coefficient");
}

#[test]
fn symbol_sets_span_many_words() {
    let mut pool = ExprPool::new();
    let syms: Vec<SymId> = (0..200)
        .map(|i| pool.new_symbol(&format!("s{i}")))
        .collect();
    let a = pool.sym(syms[3]);
    let b = pool.sym(syms[130]);
    let c = pool.sym(syms[199]);
    let ab = pool.mul(a, b);
    let e = pool.add(ab, c);
    assert!(pool.depends_on(e, syms[130]) && pool.depends_on(e, syms[3]));
    assert!(!pool.depends_on(e, syms[64]) && !pool.depends_on(ab, syms[199]));
    let free: Vec<SymId> = pool.free_symbols(e).into_iter().collect();
    assert_eq!(free, [syms[3], syms[130], syms[199]]);
    assert_eq!(
        format!("{:?} {:?}", syms[130], e),
        format!("s130 e{}", e.index())
    );
    assert_eq!(pool.diff(e, syms[130]), a);
    let pi = pool.pi();
    let two = pool.int(2);
    let k = pool.product(&[two, pi]);
    assert!(pool.is_constant(k) && !pool.is_constant(e));
    assert_eq!(pool.const_value(k), Some(2.0 * std::f64::consts::PI));
    assert_eq!(pool.const_value(e), None);
}

#[test]
fn numbers_print_and_reparse() {
    let (mut pool, _) = pool_xyz();
    for (x, printed) in [
        (1e20, "1e20"),
        (-1.5e-300, "-1.5e-300"),
        (0.1, "0.1"),
        (3.0, "3"),
    ] {
        let e = pool.float(x);
        let text = pool.display(e).to_string();
        assert_eq!(text, printed);
        assert_eq!(parse(&mut pool, &text), Ok(e));
    }
    let e = pool.rational(-3, 4);
    assert_eq!(pool.display(e).to_string(), "-3/4");
    let ten = pool.int(10);
    let huge = pool.powi(ten, 400);
    assert!(
        matches!(pool.node(huge), Node::Pow(..)),
        "10^400 overflows a float: kept symbolic"
    );
}

/// A sum as a factor is primitive: its content (gcd of the rational coefficients, with the sign
/// of its first term) moves into the product's coefficient, so equal products are one node.
#[test]
fn sum_factors_are_primitive() {
    let (mut pool, _) = pool_xyz();
    let k = pool.new_symbol("k");
    let _ = pool.sym(k);
    let a = p(&mut pool, "k*(2*x - 2*y)/2");
    let b = p(&mut pool, "k*(x - y)");
    assert_eq!(a, b);
    assert_eq!(pool.display(a).to_string(), "k*(x - y)");
    // The sign: -(-x - y) is x + y; opposite sums cancel.
    let c = p(&mut pool, "-k*(-x - y)");
    assert_eq!(c, p(&mut pool, "k*(x + y)"));
    let d = p(&mut pool, "k*(x - y) + k*(y - x)");
    assert!(pool.is_zero(d), "{}", pool.display(d));
    // The gcd over the lcm of the denominators.
    let e = p(&mut pool, "z*(x/2 + y/3)");
    assert_eq!(e, p(&mut pool, "z*(3*x + 2*y)/6"));
    assert_eq!(pool.display(e).to_string(), "z*(3*x + 2*y)/6");
    // Integer powers take the content out too; other powers leave the sum alone.
    let f = p(&mut pool, "(2*x - 2*y)^2");
    assert_eq!(f, p(&mut pool, "4*(y - x)^2"));
    let g = p(&mut pool, "1/(2*x + 2*y)");
    assert_eq!(pool.display(g).to_string(), "1/(2*(x + y))");
    let h = p(&mut pool, "sqrt(2*x + 2*y)");
    assert_eq!(pool.display(h).to_string(), "sqrt(2*x + 2*y)");
    // A constant term takes part in the gcd; a float keeps only the sign rule.
    let i = p(&mut pool, "z*(4*x + 6)");
    assert_eq!(pool.display(i).to_string(), "2*z*(2*x + 3)");
    for e in [a, c, e, f, g, h, i] {
        assert_eq!(pool.rebuild(e), e, "{}", pool.display(e));
    }
}

/// A minus sign in front of a product with a mostly negative sum factor is printed inside the
/// sum: `k*(x - y + z)`, not `-k*(y - x - z)`; the text reads back as the same node.
#[test]
fn minus_signs_are_absorbed_by_mostly_negative_sums() {
    let (mut pool, _) = pool_xyz();
    let k = pool.new_symbol("k");
    let _ = pool.sym(k);
    for (text, printed) in [
        // (`y` is interned first here, so a canonical sum of `x` and `y` starts with `y`.)
        ("k*(y - x)", "k*(y - x)"),
        ("z - k*(x - y)", "k*(y - x) + z"),
        ("-k*(x + y)", "-k*(y + x)"),
        ("-(x - y)", "y - x"),
        // Absorbed: two of three terms negative, so `-k*(y - x - z)` prints without a minus.
        ("-k*(y - x - z)", "k*(x - y + z)"),
        // Not absorbed: one of three.
        ("-k*(y + x - z)", "-k*(y + x - z)"),
    ] {
        let e = p(&mut pool, text);
        let shown = pool.display(e).to_string();
        assert_eq!(shown, printed, "`{text}`");
        assert_eq!(p(&mut pool, &shown), e, "`{shown}` reads back");
    }
    let e = p(&mut pool, "z - k*(y - x - z)");
    let latex = pool.latex(e, &|s| pool_name(s));
    assert_eq!(latex, "z + k \\left(x - y + z\\right)");
}

fn pool_name(s: SymId) -> String {
    ["x", "y", "z", "k"][s.index()].to_string()
}

#[test]
fn inverse_and_hyperbolic_derivative_rules() {
    let (mut pool, [x, y, _]) = pool_xyz();
    let cases = [
        ("atan(x)", "1/(1 + x^2)"),
        ("atan(3*x)", "3/(1 + 9*x^2)"),
        ("asin(x)", "1/sqrt(1 - x^2)"),
        ("asin(2*x)", "2/sqrt(1 - 4*x^2)"),
        ("acos(x)", "-1/sqrt(1 - x^2)"),
        ("sinh(x^2)", "2*x*cosh(x^2)"),
        ("cosh(x)", "sinh(x)"),
        ("cosh(x*y)", "y*sinh(x*y)"),
        ("atan2(y, x)", "-y/(x^2 + y^2)"),
        ("atan2(x, y)", "y/(x^2 + y^2)"),
        ("atan2(x, 2*x)", "0"),
    ];
    for (e, d) in cases {
        let e = p(&mut pool, e);
        let d = p(&mut pool, d);
        let got = pool.diff(e, x);
        assert_eq!(
            got,
            d,
            "d/dx {} = {}, expected {}",
            pool.display(e),
            pool.display(got),
            pool.display(d)
        );
        assert_eq!(pool.rebuild(got), got);
    }
    // Both arguments of atan2, symmetrically: d/dy atan2(y, x) = x/(x² + y²).
    let e = p(&mut pool, "atan2(y, x)");
    let d = p(&mut pool, "x/(x^2 + y^2)");
    assert_eq!(pool.diff(e, y), d);
}

/// Each new function's derivative agrees with a central difference at points inside its
/// domain, and with the identity it is known by.
#[test]
fn inverse_and_hyperbolic_derivatives_match_finite_differences() {
    let (mut pool, [x, y, _]) = pool_xyz();
    type Known = dyn Fn(f64, f64) -> f64;
    let cases: [(&str, &Known); 7] = [
        ("atan(x*y)", &|x, y| y / (1.0 + (x * y).powi(2))),
        ("asin(x/2)", &|x, _| 0.5 / (1.0 - x * x / 4.0).sqrt()),
        ("acos(x/2)", &|x, _| -0.5 / (1.0 - x * x / 4.0).sqrt()),
        ("sinh(x - y)", &|x, y| (x - y).cosh()),
        ("cosh(x*y)", &|x, y| y * (x * y).sinh()),
        ("atan2(y, x)", &|x, y| -y / (x * x + y * y)),
        ("atan2(x^2, y + 3)", &|x, y| {
            2.0 * x * (y + 3.0) / ((y + 3.0).powi(2) + x.powi(4))
        }),
    ];
    let points = [
        (0.3, 0.7),
        (-1.1, 0.4),
        (1.5, -0.9),
        (-0.2, -1.7),
        (0.0, 1.0),
    ];
    for (text, known) in cases {
        let e = p(&mut pool, text);
        let d = pool.diff(e, x);
        for (px, py) in points {
            let exact = pool.eval(d, &[px, py, 0.0]);
            let h = 1e-6;
            let fd =
                (pool.eval(e, &[px + h, py, 0.0]) - pool.eval(e, &[px - h, py, 0.0])) / (2.0 * h);
            assert!(
                (exact - fd).abs() <= 1e-7 * (1.0 + fd.abs()),
                "d/dx {text} at ({px}, {py}): {exact} vs finite difference {fd}"
            );
            let k = known(px, py);
            assert!(
                (exact - k).abs() <= 1e-13 * (1.0 + k.abs()),
                "d/dx {text} at ({px}, {py}): {exact} vs {k}"
            );
        }
    }
    // atan2 in its first argument, against finite differences, and the mixed second
    // derivatives of atan2 agree (the symbolic engine does not know they are equal).
    let e = p(&mut pool, "atan2(y, x)");
    let dy = pool.diff(e, y);
    let dxy = {
        let dx = pool.diff(e, x);
        pool.diff(dx, y)
    };
    let dyx = pool.diff(dy, x);
    for (px, py) in points {
        let h = 1e-6;
        let fd = (pool.eval(e, &[px, py + h, 0.0]) - pool.eval(e, &[px, py - h, 0.0])) / (2.0 * h);
        let exact = pool.eval(dy, &[px, py, 0.0]);
        assert!(
            (exact - fd).abs() <= 1e-7 * (1.0 + fd.abs()),
            "{exact} vs {fd}"
        );
        assert!((exact - px / (px * px + py * py)).abs() < 1e-14);
        let (a, b) = (
            pool.eval(dxy, &[px, py, 0.0]),
            pool.eval(dyx, &[px, py, 0.0]),
        );
        assert!((a - b).abs() <= 1e-12 * (1.0 + a.abs()), "{a} vs {b}");
    }
    // Identities the derivatives are built on: atan' = cos²(atan), cosh² - sinh² = 1 and
    // asin' · acos' = -asin'².
    let id = p(&mut pool, "cosh(x)^2 - sinh(x)^2");
    for v in [-2.0, -0.5, 0.0, 0.3, 1.9] {
        assert!((pool.eval(id, &[v, 0.0, 0.0]) - 1.0).abs() < 1e-12);
    }
    let a = p(&mut pool, "atan(x)");
    let da = pool.diff(a, x);
    let cos_sq = p(&mut pool, "cos(atan(x))^2");
    for v in [-3.0, -0.5, 0.0, 0.3, 4.0] {
        let (l, r) = (
            pool.eval(da, &[v, 0.0, 0.0]),
            pool.eval(cos_sq, &[v, 0.0, 0.0]),
        );
        assert!((l - r).abs() < 1e-15, "{l} vs {r}");
    }
    // asin + acos = π/2, so their derivatives cancel.
    let s = p(&mut pool, "asin(x) + acos(x)");
    assert_eq!(pool.diff(s, x), pool.zero());
}

#[test]
fn inverse_and_hyperbolic_special_values() {
    let (mut pool, [x, ..]) = pool_xyz();
    let zero = pool.zero();
    let one = pool.one();
    for f in [Func::Atan, Func::Asin, Func::Sinh] {
        assert_eq!(pool.call(f, &[zero]), zero, "{f:?}(0)");
    }
    assert_eq!(pool.call(Func::Cosh, &[zero]), one);
    assert_eq!(pool.call(Func::Acos, &[one]), zero);
    let two = pool.int(2);
    assert_eq!(pool.call(Func::Atan2, &[zero, two]), zero);
    // atan2(0, -1) = π is not folded (the fold would be π, not a number), nor atan(1).
    let m1 = pool.int(-1);
    let e = pool.call(Func::Atan2, &[zero, m1]);
    assert!(matches!(pool.node(e), Node::Call(Func::Atan2, _)));
    let e = pool.call(Func::Atan, &[one]);
    assert!(matches!(pool.node(e), Node::Call(Func::Atan, _)));
    // Floats fold to floats; out of the domain they stay calls (NaN is not a number node).
    let half = pool.float(0.5);
    let folded = pool.call(Func::Atan2, &[half, two]);
    assert!(
        matches!(pool.node(folded), Node::Float(v) if v.value() == 0.5f64.atan2(2.0)),
        "{}",
        pool.display(folded)
    );
    let big = pool.float(2.5);
    let e = pool.call(Func::Asin, &[big]);
    assert!(matches!(pool.node(e), Node::Call(Func::Asin, _)));
    assert!(pool.eval(e, &[]).is_nan());
    // An inverse does not cancel its function: asin(sin(x)) = x only for |x| ≤ π/2.
    let e = p(&mut pool, "asin(sin(x))");
    assert!(matches!(pool.node(e), Node::Call(Func::Asin, _)));
    assert!((pool.eval(e, &[3.0, 0.0, 0.0]) - (std::f64::consts::PI - 3.0)).abs() < 1e-15);
    let e = p(&mut pool, "atan2(sin(x), cos(x))");
    assert_ne!(e, pool.sym(x));
}

#[test]
fn inverse_and_hyperbolic_functions_print() {
    let mut pool = ExprPool::new();
    for name in ["x", "y", "theta"] {
        pool.new_symbol(name);
    }
    let text = "atan(x) + atan2(y, -x) - asin(x/2)*acos(theta) + sinh(x)^2/cosh(2*y)";
    let e = p(&mut pool, text);
    let printed = pool.display(e).to_string();
    assert_eq!(
        printed,
        "atan(x) + atan2(y, -x) - asin(x/2)*acos(theta) + sinh(x)^2/cosh(2*y)"
    );
    assert_eq!(p(&mut pool, &printed), e);
    let name = |s: SymId| match pool.symbol_name(s) {
        "theta" => "\\theta".to_owned(),
        other => other.to_owned(),
    };
    assert_eq!(
        pool.latex(e, &name),
        "\\arctan\\left(x\\right) + \\operatorname{atan2}\\left(y, -x\\right) \
         - \\arcsin\\left(\\frac{x}{2}\\right) \\arccos\\left(\\theta\\right) \
         + \\frac{\\sinh\\left(x\\right)^{2}}{\\cosh\\left(2 y\\right)}"
    );
}

/// A chain's worth of terms: `c·xᵢ·xᵢ₊₁` for i < n, over symbols made for them (with a
/// parameter `c` first), and the symbols.
fn chain_terms(pool: &mut ExprPool, n: usize) -> (Vec<crate::expr::ExprId>, Vec<SymId>) {
    let c = pool.new_symbol("c");
    let x: Vec<SymId> = (0..n).map(|i| pool.new_symbol(&format!("x_{i}"))).collect();
    let c = pool.sym(c);
    let terms = (0..n - 1)
        .map(|i| {
            let a = pool.sym(x[i]);
            let b = pool.sym(x[i + 1]);
            pool.product(&[c, a, b])
        })
        .collect();
    (terms, x)
}

#[test]
fn symbol_sets_of_few_and_many_symbols_are_the_symbols_used() {
    let mut pool = ExprPool::new();
    let (terms, x) = chain_terms(&mut pool, 300);
    // Sums of 1 to 299 terms: their sets grow from a few symbols (sorted lists) to many
    // (bit sets); both forms answer alike.
    for len in [1, 2, 7, 8, 9, 20, 64, 65, 299] {
        let sum = pool.sum(&terms[..len]);
        let used: Vec<SymId> = std::iter::once(SymId(0))
            .chain(x[..=len].iter().copied())
            .collect();
        assert_eq!(
            pool.symbols_in(sum).collect::<Vec<_>>(),
            used,
            "{len} terms"
        );
        assert_eq!(
            pool.free_symbols(sum),
            used.iter().copied().collect(),
            "{len} terms"
        );
        for (i, &s) in x.iter().enumerate() {
            assert_eq!(pool.depends_on(sum, s), i <= len, "x_{i} in {len} terms");
        }
    }
    // Equal sets are one set, whichever form: the sum and its derivative by the parameter
    // (each term divided by it) mention the same symbols but `c`.
    let sum = pool.sum(&terms);
    let d = pool.diff(sum, SymId(0));
    assert!(!pool.depends_on(d, SymId(0)));
    assert_eq!(pool.symbols_in(d).count(), 300);
}

#[test]
fn the_derivative_of_a_long_sum_is_the_sum_of_its_terms_derivatives() {
    let mut pool = ExprPool::new();
    let (terms, x) = chain_terms(&mut pool, 200);
    let sum = pool.sum(&terms);
    for k in [0, 1, 100, 198, 199] {
        let d = pool.diff(sum, x[k]);
        let by_terms: Vec<_> = terms.iter().map(|&t| pool.diff(t, x[k])).collect();
        assert_eq!(d, pool.sum(&by_terms), "∂/∂x_{k}");
        // xₖ is in at most two terms: its derivative has at most two.
        let n_terms = match pool.node(d) {
            Node::Add(t) => t.len(),
            _ => 1,
        };
        assert!(n_terms <= 2, "∂/∂x_{k} has {n_terms} terms");
    }
}
