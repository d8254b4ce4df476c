//! Simplification for display (`ExprPool::tidy`) and line breaking: specific identities.

use super::parse::parse;
use crate::expr::{ExprPool, SymId, rendered_width, wrap_latex, wrap_text};

/// A pool with parameters `a`, `b`, `c` and variables `x`, `y`, `u`.
fn pool() -> (ExprPool, Vec<SymId>) {
    let mut pool = ExprPool::new();
    let syms = ["a", "b", "c", "x", "y", "u"]
        .iter()
        .map(|n| pool.new_symbol(n))
        .collect();
    (pool, syms)
}

/// `text` tidied (parameters `a`, `b`, `c`) and printed.
fn tidy(text: &str) -> String {
    let (mut pool, syms) = pool();
    let e = parse(&mut pool, text).unwrap_or_else(|e| panic!("{e}"));
    let params = &syms[..3];
    let t = pool.tidy(e, &|s| params.contains(&s));
    pool.display(t).to_string()
}

#[test]
fn terms_that_cancel_vanish() {
    assert_eq!(tidy("x*(a*x + b*y) - a*x^2"), "x*b*y");
    assert_eq!(tidy("(x + y)^2 - x^2 - y^2"), "2*x*y");
    assert_eq!(tidy("x + 2*x"), "3*x");
    assert_eq!(tidy("a*x - x*a + y"), "y");
}

#[test]
fn the_pythagorean_identity_applies_where_it_shortens() {
    assert_eq!(tidy("sin(u)^2 + cos(u)^2"), "1");
    assert_eq!(tidy("c*x^2*sin(u)^2 + c*x^2*cos(u)^2"), "c*x^2");
    assert_eq!(tidy("(a*cos(u)*y)^2 + (a*sin(u)*y)^2"), "a^2*y^2");
    // Unequal rational coefficients keep one of the squares.
    assert_eq!(tidy("3*sin(u)^2 + cos(u)^2"), "3 - 2*cos(u)^2");
    // Different arguments are left alone.
    assert_eq!(tidy("sin(u)^2 + cos(x)^2"), "sin(u)^2 + cos(x)^2");
}

#[test]
fn terms_collect_by_their_variables_and_parameters_factor() {
    assert_eq!(tidy("a*x^2/2 + b*x^2/2"), "x^2*(a + b)/2");
    assert_eq!(tidy("a*b*x + a*b*y"), "a*b*(x + y)");
    // Variables are not factored out of sums of parameters.
    assert_eq!(tidy("x*y + x*u"), "x*y + x*u");
    // Nothing to gain: unchanged.
    assert_eq!(tidy("a*x + b*y"), "a*x + b*y");
}

#[test]
fn floats_print_in_closed_form_when_they_are_one() {
    let (mut pool, _) = pool();
    let cases = [
        (std::f64::consts::PI / 3.0, "pi/3"),
        (2.0 * std::f64::consts::PI, "2*pi"),
        (0.1 + 0.2, "3/10"),
        (1.5, "3/2"),
        (std::f64::consts::SQRT_2, "sqrt(2)"),
        (3f64.sqrt() / 2.0, "sqrt(3)/2"),
        (-0.25, "-1/4"),
        (0.3914958780198129, "0.3914958780198129"),
        (1.0301969473605157, "1.0301969473605157"),
        (1e-9, "1e-9"),
    ];
    for (x, text) in cases {
        let e = pool.float(x);
        let t = pool.tidy(e, &|_| true);
        assert_eq!(pool.display(t).to_string(), text, "{x:?}");
    }
}

#[test]
fn long_rationals_print_as_closed_forms_or_decimals() {
    // The model language reads decimal literals exactly: `1.0471975511965976` is
    // 1308996938995747/1250000000000000 (the test parser here reads them as floats).
    let (mut pool, syms) = pool();
    let x = pool.sym(syms[3]);
    let cases = [
        ((1308996938995747, 1250000000000000), "pi*x/3"),
        ((7071067811865476, 10000000000000000), "x*sqrt(2)/2"),
        (
            (10301969473605157, 10000000000000000),
            "1.0301969473605157*x",
        ),
        ((123, 1000000), "0.000123*x"),
        // Not the shortest decimal of its float: kept as the exact fraction.
        ((1, 1234567), "x/1234567"),
    ];
    for ((n, d), text) in cases {
        let c = pool.rational(n, d);
        let e = pool.mul(c, x);
        let t = pool.tidy(e, &|_| true);
        assert_eq!(pool.display(t).to_string(), text, "{n}/{d}");
    }
}

#[test]
fn long_text_breaks_before_operators_and_inside_parentheses() {
    let text = "a*x + b*y - c*u + a*b*c*(x + y + u + x*y + y*u + x*u) - x*y*u";
    assert_eq!(
        wrap_text(text, 0, 4, 30),
        "a*x + b*y - c*u\n    + a*b*c*(x + y + u + x*y\n        + y*u + x*u)\n    - x*y*u"
    );
    assert_eq!(wrap_text(text, 0, 4, 100), text);
    // A sum inside a function call's parentheses at depth 0 of the term is broken there too;
    // nothing else is ever split.
    assert_eq!(wrap_text("sin(x*y*u*a*b*c)", 0, 4, 5), "sin(x*y*u*a*b*c)");
}

#[test]
fn long_latex_breaks_only_outside_brackets() {
    let s = "a x + \\left(b + c\\right) y - \\frac{c u}{2} + a b c x y u";
    let lines = wrap_latex(s, 16);
    assert_eq!(
        lines,
        vec![
            "a x + \\left(b + c\\right) y",
            "- \\frac{c u}{2}",
            "+ a b c x y u"
        ]
    );
    assert_eq!(wrap_latex(s, 100), vec![s.to_string()]);
}

#[test]
fn latex_width_counts_what_is_rendered() {
    assert_eq!(rendered_width("\\frac{a b c}{2}"), 5);
    assert_eq!(rendered_width("\\left(x + y\\right)^{2}"), 8);
    assert_eq!(
        rendered_width("\\sin\\left(\\theta\\right) \\, \\ddot{w}_{1}"),
        11
    );
}
