//! Syntax: model source text → a source-faithful [`ast::Model`] with spans, plus diagnostics.
//!
//! `lexer` turns text into tokens (implementing the newline rule), `parser` builds the tree and
//! recovers from errors statement by statement, `ast` is the tree. Parsing never fails: it
//! returns the tree of everything it understood and every diagnostic. This module knows
//! nothing about what names mean, units or the derivation.

pub mod ast;
mod lexer;
mod parser;

pub(crate) use lexer::{describe_char, hidden_character};
pub use parser::{MAX_DEPTH, MAX_OPERATIONS};

use crate::diagnostics::Diagnostic;
pub use crate::diagnostics::Span;

/// The words that start statements; they cannot be used as names.
pub(crate) const STATEMENT_KEYWORDS: &[&str] = &[
    "model",
    "param",
    "let",
    "input",
    "coord",
    "charge",
    "field",
    "initial",
    "when",
    "kinetic",
    "potential",
    "magnetic",
    "electric",
    "dissipation",
    "force",
    "voltage",
    "state",
    "algebraic",
    "equation",
    "output",
    "variants",
];

/// Whether `name` is reserved: a statement keyword or `integral`. (The contextual words `in`,
/// `basis`, `modes`, `allow`, `units` are only special where the grammar expects them.)
pub(crate) fn is_keyword(name: &str) -> bool {
    name == "integral" || STATEMENT_KEYWORDS.contains(&name)
}

/// Parses a model file. The tree holds every statement understood (failed statements as
/// [`ast::StmtKind::Error`]); the diagnostics are every lexical and syntax error, in source
/// order.
pub fn parse(source: &str) -> (ast::Model, Vec<Diagnostic>) {
    crate::stack::with_large_stack(|| parse_here(source))
}

/// [`parse`] on the current thread.
fn parse_here(source: &str) -> (ast::Model, Vec<Diagnostic>) {
    let (tokens, mut diagnostics) = lexer::lex(source);
    let mut parser = parser::Parser::new(source, tokens);
    let model = parser.model();
    diagnostics.append(&mut parser.diagnostics);
    diagnostics.sort_by_key(|d| d.primary.span.start);
    (model, diagnostics)
}

/// Parses one expression alone (for tests of printers: print → parse → print).
pub fn parse_expr(source: &str) -> Result<ast::Expr, Vec<Diagnostic>> {
    crate::stack::with_large_stack(|| parse_expr_here(source))
}

/// [`parse_expr`] on the current thread.
fn parse_expr_here(source: &str) -> Result<ast::Expr, Vec<Diagnostic>> {
    let (tokens, diagnostics) = lexer::lex(source);
    if !diagnostics.is_empty() {
        return Err(diagnostics);
    }
    let mut parser = parser::Parser::new(source, tokens);
    let expr = parser.expr().map_err(|d| vec![d])?;
    parser.finish_expr().map_err(|d| vec![d])?;
    Ok(expr)
}

#[cfg(test)]
mod tests {
    use super::ast::{ExprKind, StmtKind};
    use super::*;

    fn round_trip(text: &str) {
        let expr = parse_expr(text).unwrap_or_else(|d| panic!("`{text}`: {d:?}"));
        let printed = expr.to_string();
        let again = parse_expr(&printed).unwrap_or_else(|d| panic!("`{printed}`: {d:?}"));
        assert_eq!(
            again.to_string(),
            printed,
            "print → parse → print of `{text}`"
        );
    }

    #[test]
    fn precedence_and_associativity() {
        let e = parse_expr("-x^2").expect("parses");
        assert!(
            matches!(e.kind, ExprKind::Neg(_)),
            "`-x^2` is `-(x^2)`: {e:?}"
        );
        let e = parse_expr("a^b^c").expect("parses");
        let ExprKind::Binary(_, lhs, _) = &e.kind else {
            panic!("{e:?}")
        };
        assert!(
            matches!(lhs.kind, ExprKind::Name(_)),
            "`^` is right associative: {e:?}"
        );
        let e = parse_expr("a - b - c").expect("parses");
        let ExprKind::Binary(_, lhs, _) = &e.kind else {
            panic!("{e:?}")
        };
        assert!(
            matches!(lhs.kind, ExprKind::Binary(..)),
            "`-` is left associative: {e:?}"
        );
        assert_eq!(
            parse_expr("2^-1*3").expect("parses").to_string(),
            "2^-1 * 3"
        );
    }

    #[test]
    fn expressions_round_trip() {
        for text in [
            "1/2*J*der(theta)^2",
            "-(D/2)*mu*m_s*g*tanh((D/2)*der(theta)/v_s)",
            "integral(rho*A*(v + der(w))^2, x)",
            "integral(E*I*dx(w, 2)^2, x = 0 .. L)",
            "der(w)(L) + w(L)",
            "U_ref*(f/f_ref)^alpha*sin(2*π*f*t − 2*π/3)",
            "a·b × c",
        ] {
            round_trip(text);
        }
    }

    #[test]
    fn indexed_names_and_sums() {
        let e = parse_expr("sum(i in 1 .. N - 1, k/2*(x[i+1] - x[i])^2)").expect("parses");
        let ExprKind::Sum {
            var,
            lower,
            upper,
            body,
        } = &e.kind
        else {
            panic!("{e:?}")
        };
        assert_eq!(var.name, "i");
        assert_eq!(
            (lower.to_string(), upper.to_string()),
            ("1".into(), "N - 1".into())
        );
        assert!(body.to_string().contains("x[i + 1]"), "{body}");
        for text in [
            "sum(i in 1 .. N, m/2*der(x[i])^2)",
            "sum(i in 1 .. N, sum(j in i .. N, x[i]*x[j]))",
            "x[N] + der(q[2*k - 1])",
        ] {
            round_trip(text);
        }
        let errors = parse_expr("sum(i = 1 .. N, x[i])").expect_err("not a sum");
        assert_eq!(errors[0].message, "expected `in`, found `=`");
        assert!(
            errors[0]
                .help
                .as_deref()
                .is_some_and(|h| h.contains("sum(i in A .. B, E)"))
        );
        let errors = parse_expr("x[1").expect_err("unclosed");
        assert_eq!(errors[0].message, "unclosed `[`");
    }

    #[test]
    fn families_are_declared_with_a_range_and_units_stay_units() {
        let (model, diagnostics) = parse(
            "model m\ncoord x[i in 1 .. N] [m] = 0.01*i \"d\"\ncharge q[0 .. 3]\n\
             coord y [m]\nparam phi = pi [rad]\nforce x[N] = 1\nstate s[1 .. 2]\n",
        );
        assert_eq!(diagnostics.len(), 1, "{diagnostics:?}");
        assert!(
            diagnostics[0]
                .help
                .as_deref()
                .is_some_and(|h| h.contains("only `coord` and `charge`"))
        );
        let StmtKind::Coord {
            range: Some(range),
            unit: Some(unit),
            ..
        } = &model.statements[1].kind
        else {
            panic!("{:?}", model.statements[1])
        };
        assert_eq!(range.var.as_ref().map(|v| v.name.as_str()), Some("i"));
        assert_eq!(range.upper.to_string(), "N");
        assert_eq!(unit.text, "m");
        assert!(matches!(
            &model.statements[2].kind,
            StmtKind::Charge { range: Some(r), unit: None, .. } if r.var.is_none()
        ));
        assert!(matches!(
            &model.statements[3].kind,
            StmtKind::Coord { range: None, unit: Some(u), .. } if u.text == "m"
        ));
        assert!(matches!(
            &model.statements[4].kind,
            StmtKind::Param { unit: Some(u), .. } if u.text == "rad"
        ));
        assert!(matches!(
            &model.statements[5].kind,
            StmtKind::Force { index: Some(i), .. } if i.to_string() == "N"
        ));
    }

    #[test]
    fn spans_cover_the_written_text() {
        let text = "1 + der(w)(L)";
        let e = parse_expr(text).expect("parses");
        assert_eq!((e.span.start, e.span.end), (0, text.len()));
        let ExprKind::Binary(_, _, rhs) = &e.kind else {
            panic!("{e:?}")
        };
        assert_eq!(&text[rhs.span.start..rhs.span.end], "der(w)(L)");
    }

    #[test]
    fn recovers_and_reports_every_statement_error() {
        let source = "model m\nparam a = \nparam b = 2 [kg]\nlet c = (1 +\nlet d = b\nkinetic 3\n";
        let (model, diagnostics) = parse(source);
        let messages: Vec<_> = diagnostics.iter().map(|d| d.message.as_str()).collect();
        assert_eq!(
            messages,
            [
                "expected an expression, found the end of the line",
                "expected an expression, found the end of the line",
                "expected `=` after `kinetic`, found number `3`"
            ]
        );
        assert_eq!(model.statements.len(), 6);
        assert!(matches!(
            &model.statements[1].kind,
            StmtKind::Error { declares: Some(name), .. } if name.name == "a"
        ));
        assert!(matches!(&model.statements[4].kind, StmtKind::Let { .. }));
    }

    #[test]
    fn keywords_are_not_names() {
        let (_, diagnostics) = parse("model m\nparam kinetic = 1\n");
        assert_eq!(
            diagnostics[0].message,
            "`kinetic` is a keyword and cannot be used as a name"
        );
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_crash() {
        let n = MAX_DEPTH + 1;
        let text = format!("{}1{}", "(".repeat(n), ")".repeat(n));
        let errors = parse_expr(&text).expect_err("too deep");
        assert_eq!(errors[0].message, "expression nested too deeply");
        assert!(errors[0].help.is_some(), "{:?}", errors[0]);
        let text = format!("{}1", "-".repeat(n));
        assert!(parse_expr(&text).is_err());
        // Just within the bound, on a caller's ordinary stack.
        let n = MAX_DEPTH - 1;
        let text = format!("{}1{}", "(".repeat(n), ")".repeat(n));
        parse_expr(&text).expect("nesting within the limit parses");
    }

    #[test]
    fn long_chains_parse_up_to_the_operator_limit() {
        let text = vec!["x"; 100_000].join(" + ");
        let expr = parse_expr(&text).expect("a 100 000-term sum parses");
        assert_eq!((expr.span.start, expr.span.end), (0, text.len()));
        let text = format!("1{}", "+1".repeat(MAX_OPERATIONS + 1));
        let errors = parse_expr(&text).expect_err("too long");
        assert_eq!(
            errors[0].message,
            format!("expression too long: more than {MAX_OPERATIONS} operators")
        );
        assert!(errors[0].help.is_some());
    }

    /// The depth of a tree of nested binary operators.
    fn depth(e: &ast::Expr) -> usize {
        match &e.kind {
            ExprKind::Binary(_, a, b) => 1 + depth(a).max(depth(b)),
            _ => 0,
        }
    }

    /// Evaluates a tree of numbers and `+ - * /`.
    fn value(e: &ast::Expr) -> f64 {
        match &e.kind {
            ExprKind::Number(text) => text.parse().expect("a number"),
            ExprKind::Binary(op, a, b) => {
                let (a, b) = (value(a), value(b));
                op.apply(a, b)
            }
            other => panic!("unexpected {other:?}"),
        }
    }

    #[test]
    fn long_chains_are_balanced_with_the_value_as_written() {
        // Operators chosen pseudo-randomly; the left fold is the value as written.
        for ops in ["+-", "*/"] {
            let additive = ops == "+-";
            let ops: Vec<char> = ops.chars().collect();
            let mut text = String::from("1");
            let mut expected = 1.0_f64;
            for i in 0..200_u32 {
                // Small factors, so that the product stays far from overflow.
                let n = if additive { i + 1 } else { i % 5 + 1 };
                let op = ops[((i * 7 + i / 3) % 2) as usize];
                text.push_str(&format!(" {op} {n}"));
                let n = f64::from(n);
                expected = match op {
                    '+' => expected + n,
                    '-' => expected - n,
                    '*' => expected * n,
                    _ => expected / n,
                };
            }
            let expr = parse_expr(&text).expect("parses");
            assert!(depth(&expr) <= 10, "balanced: depth {}", depth(&expr));
            let got = value(&expr);
            assert!(
                (got - expected).abs() <= 1e-9 * expected.abs().max(1.0),
                "{text}: {got} ≠ {expected}"
            );
        }
        // A short chain keeps the left-leaning tree of the grammar.
        let expr = parse_expr("1 - 2 - 3").expect("parses");
        assert_eq!(depth(&expr), 2);
        assert_eq!(value(&expr), -4.0);
    }
}
