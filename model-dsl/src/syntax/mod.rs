//! Syntax: model source text → a source-faithful [`ast::Model`] with spans, plus diagnostics.
//!
//! `lexer` turns text into tokens (implementing the newline rule), `parser` builds the tree and
//! recovers from errors statement by statement, `ast` is the tree. Parsing never fails: it
//! returns the tree of everything it understood and every diagnostic. This module knows
//! nothing about what names mean, units or the derivation.

pub mod ast;
mod lexer;
mod parser;

use crate::diagnostics::Diagnostic;
pub use crate::diagnostics::Span;

/// The words that start statements; they cannot be used as names.
pub(crate) const STATEMENT_KEYWORDS: &[&str] = &[
    "model",
    "param",
    "let",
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
    let (tokens, mut diagnostics) = lexer::lex(source);
    let mut parser = parser::Parser::new(source, tokens);
    let model = parser.model();
    diagnostics.append(&mut parser.diagnostics);
    diagnostics.sort_by_key(|d| d.primary.span.start);
    (model, diagnostics)
}

/// Parses one expression alone (for tests of printers: print → parse → print).
pub fn parse_expr(source: &str) -> Result<ast::Expr, Vec<Diagnostic>> {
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
        let text = format!("{}1{}", "(".repeat(5000), ")".repeat(5000));
        let errors = parse_expr(&text).expect_err("too deep");
        assert_eq!(errors[0].message, "expression nested too deeply");
        let text = format!("{}1", "-".repeat(5000));
        assert!(parse_expr(&text).is_err());
        let text = vec!["x"; 5000].join(" + ");
        let errors = parse_expr(&text).expect_err("too long");
        assert_eq!(
            errors[0].message,
            "expression too long: more than 1000 operators"
        );
    }
}
