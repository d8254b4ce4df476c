//! Resolution: the syntax tree → a checked [`ResolvedModel`], or every error of the file.
//!
//! It owns name resolution (one namespace for parameters, lets, coordinates, fields, states and
//! algebraics; outputs have their own), the dependency order of lets, dimensional analysis of
//! every expression, and the structural rules of `docs/language.md` (field terms only inside
//! integrals or at points, polynomial integrands, one equation per extra unknown, every
//! coordinate in some energy). It knows nothing about the expression pool or the derivation:
//! its output is plain trees of [`RExpr`] with indices into the model's lists.

mod checks;
mod decls;
mod expr;
mod index;
mod model;
mod summary;

use indexmap::IndexMap;

pub use index::{MAX_EXPANSION, MAX_FAMILY_MEMBERS};
pub use model::*;

use crate::diagnostics::{Diagnostic, Span};
use crate::syntax;
use crate::units::Unit;
use expr::Facts;

/// Parses a model file: the tree and every syntax error (see [`syntax::parse`]).
pub fn parse(source: &str) -> (syntax::ast::Model, Vec<Diagnostic>) {
    syntax::parse(source)
}

/// Parses and checks a model file, collecting every error of the file, in source order.
pub fn check(source: &str) -> Result<ResolvedModel, Vec<Diagnostic>> {
    // Parsing and resolution recurse as deep as the expressions nest.
    crate::stack::with_large_stack(|| check_here(source))
}

/// [`check`] on the current thread.
fn check_here(source: &str) -> Result<ResolvedModel, Vec<Diagnostic>> {
    let (ast, mut diagnostics) = syntax::parse(source);
    let mut resolver = Resolver::default();
    let model = resolver.run(&ast, !diagnostics.is_empty());
    diagnostics.append(&mut resolver.diagnostics);
    diagnostics.sort_by_key(|d| d.primary.span.start);
    match model {
        Some(model) if diagnostics.is_empty() => Ok(model),
        None if diagnostics.is_empty() => Err(vec![Diagnostic::error(
            "internal error: resolution failed without a diagnostic (a bug in `model-dsl`)",
            Span::new(0, 0),
            "",
        )]),
        _ => Err(diagnostics),
    }
}

/// What a name in the model's namespace refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Symbol {
    Param(usize),
    /// A let, by source order (renumbered to dependency order at the end).
    Let(usize),
    Coord(usize),
    State(usize),
    Algebraic(usize),
    Field(usize),
    /// A modal coordinate `w_k` of a field.
    Modal(usize),
    /// An indexed family of coordinates `x[A .. B]` (`Resolver::families`).
    Family(usize),
    /// The name `x_k` of a family's member, which is the coordinate `Coord(i)`; the model
    /// file writes it `x[k]`.
    Element(usize),
    /// The name of a statement that failed to parse: uses stay silent.
    Poisoned,
}

#[derive(Clone, Debug)]
struct Entry {
    symbol: Symbol,
    span: Span,
}

/// The state of one resolution run; an explicit value, no globals.
#[derive(Default)]
struct Resolver {
    symbols: IndexMap<String, Entry>,
    params: Vec<ParamDecl>,
    /// Whether a name was defined twice (then the structural checks, which would count the
    /// uses of a poisoned name as missing, are skipped).
    duplicates: bool,
    /// The parameters whose unit annotation is invalid (reported once; uses stay silent).
    param_unit_unknown: std::collections::BTreeSet<usize>,
    let_units: Vec<Option<Unit>>,
    let_facts: Vec<Option<Facts>>,
    /// Whether lets may be referred to yet (field domains are resolved before them).
    lets_ready: bool,
    coord_units: Vec<Option<Unit>>,
    state_units: Vec<Option<Unit>>,
    algebraic_units: Vec<Option<Unit>>,
    field_names: Vec<String>,
    field_vars: Vec<String>,
    field_units: Vec<Option<Unit>>,
    field_var_units: Vec<Option<Unit>>,
    field_bounds: Vec<Option<(RExpr, RExpr)>>,
    field_domain_spans: Vec<Span>,
    /// Every output's name with the span of its first definition.
    output_names: IndexMap<String, Span>,
    /// The indexed families of coordinates, in source order.
    families: Vec<index::Family>,
    /// The variables of the enclosing sums, innermost last.
    bindings: Vec<index::Binding>,
    /// Whether a summand is being checked for every index at once (the depth of such checks).
    symbolic: usize,
    /// Whether a checked summand is being expanded (the depth of expansions).
    expanding: usize,
    /// The syntax nodes produced by expanding sums so far ([`MAX_EXPANSION`]).
    expanded: usize,
    /// Whether the expansion limit was reported.
    expansion_reported: bool,
    /// Every let's expression and unit text, for the whole numbers of bounds and indices.
    let_asts: Vec<(syntax::ast::Expr, Option<String>)>,
    let_wholes: Vec<index::LetWhole>,
    diagnostics: Vec<Diagnostic>,
}

impl Resolver {
    fn error(&mut self, diagnostic: Diagnostic) {
        self.diagnostics.push(diagnostic);
    }
}

/// The candidate closest to `name` by edit distance, if close enough to be a plausible typo.
pub(crate) fn suggest<'c>(name: &str, candidates: impl Iterator<Item = &'c str>) -> Option<String> {
    let limit = (name.chars().count() / 3).max(1);
    let mut best: Option<(usize, &str)> = None;
    for candidate in candidates {
        if candidate == name {
            continue;
        }
        let distance = if candidate.to_lowercase() == name.to_lowercase() {
            0
        } else {
            edit_distance(name, candidate)
        };
        if distance <= limit && best.is_none_or(|(d, _)| distance < d) {
            best = Some((distance, candidate));
        }
    }
    best.map(|(_, c)| c.to_string())
}

/// The Levenshtein distance over characters (Wagner–Fischer, one row).
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let substitution = diagonal + usize::from(ca != *cb);
            diagonal = row[j + 1];
            row[j + 1] = substitution.min(row[j] + 1).min(row[j + 1] + 1);
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distances() {
        assert_eq!(edit_distance("theta", "thta"), 1);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("θ_m", "θ_n"), 1);
    }

    #[test]
    fn suggestions_need_to_be_close() {
        let names = ["theta", "omega", "m_s"];
        assert_eq!(suggest("thta", names.into_iter()).as_deref(), Some("theta"));
        assert_eq!(
            suggest("Omega", names.into_iter()).as_deref(),
            Some("omega")
        );
        assert_eq!(suggest("zzz", names.into_iter()), None);
    }
}

#[cfg(test)]
mod resolution_tests {
    use super::*;

    fn ok(source: &str) -> ResolvedModel {
        match check(source) {
            Ok(model) => model,
            Err(d) => panic!("{}", crate::diagnostics::render(&d, "test.lm", source)),
        }
    }

    fn errors(source: &str) -> Vec<String> {
        match check(source) {
            Ok(model) => panic!("should fail:\n{}", model.summary()),
            Err(d) => d.into_iter().map(|d| d.message).collect(),
        }
    }

    const HEAD: &str = "model m\nparam k = 2 [N/m]\nparam mass = 1 [kg]\ncoord x [m] = 0.1\n";

    #[test]
    fn lets_are_put_in_dependency_order_and_references_renumbered() {
        let model = ok(&format!(
            "{HEAD}let a = 2*b\nlet b = 1/2*k*x^2\npotential = a\nkinetic = 1/2*mass*der(x)^2\n"
        ));
        let names: Vec<&str> = model.lets.iter().map(|l| l.name.as_str()).collect();
        assert_eq!(names, ["b", "a"]);
        let RExprKind::Binary(BinOp::Mul, _, b) = &model.lets[1].expr.kind else {
            panic!("{:?}", model.lets[1].expr)
        };
        assert_eq!(b.kind, RExprKind::Let(0));
        assert_eq!(model.energies[0].expr.kind, RExprKind::Let(1));
        assert_eq!(model.lets[1].unit, Unit::symbol("J").expect("known"));
    }

    #[test]
    fn every_node_carries_its_unit() {
        let model = ok(
            "model beam\nparam L = 1 [m]\nparam EI = 2 [N*m^2]\nparam rho_A = 1 [kg/m]\n\
             field w(x in 0 .. L) [m] basis polynomial modes 3\n\
             kinetic = 1/2*integral(rho_A*der(w)^2, x)\n\
             potential = 1/2*integral(EI*dx(w, 2)^2, x = 0 .. L)\n\
             output tip = dx(w)(L)\n",
        );
        let RExprKind::Binary(_, _, integral) = &model.energies[1].expr.kind else {
            panic!()
        };
        let RExprKind::Integral(integrand, 0) = &integral.kind else {
            panic!("{integral:?}")
        };
        assert_eq!(integral.unit, Unit::symbol("J").expect("known"));
        let RExprKind::Binary(_, _, square) = &integrand.kind else {
            panic!()
        };
        let RExprKind::Binary(BinOp::Pow, dx, _) = &square.kind else {
            panic!("{square:?}")
        };
        assert!(matches!(dx.kind, RExprKind::Dx(_, 2)));
        assert_eq!(dx.unit, Unit::parse("1/m").expect("valid"));
        let tip = &model.outputs[0].expr;
        assert!(matches!(&tip.kind, RExprKind::At(term, point)
            if matches!(term.kind, RExprKind::Dx(_, 1)) && point.kind == RExprKind::Param(0)));
        assert_eq!(tip.unit, Unit::ONE);
    }

    #[test]
    fn the_literal_zero_takes_any_unit() {
        ok(&format!(
            "{HEAD}potential = 1/2*k*(x - 0)^2 + 0\nkinetic = 1/2*mass*der(x)^2\n"
        ));
        assert_eq!(
            errors(&format!(
                "{HEAD}potential = 1/2*k*(x - 1)^2\nkinetic = 1/2*mass*der(x)^2\n"
            )),
            ["cannot subtract `1` from `m`"]
        );
    }

    #[test]
    fn initial_values_take_the_declared_unit_only_as_bare_numbers() {
        let model = ok(&format!(
            "{HEAD}initial der(x) = -0.5\nkinetic = 1/2*mass*der(x)^2\npotential = 1/2*k*x^2\n"
        ));
        assert_eq!(
            model.coords[0].init_rate.unit,
            Unit::parse("m/s").expect("valid")
        );
        assert_eq!(model.coords[0].init.unit, Unit::parse("m").expect("valid"));
        assert_eq!(
            errors(&format!(
                "{HEAD}initial der(x) = k\nkinetic = 1/2*mass*der(x)^2\npotential = 1/2*k*x^2\n"
            )),
            ["the initial rate of `x` must have unit `m/s`, found `kg/s^2`"]
        );
    }

    #[test]
    fn allow_units_waives_and_records() {
        let model = ok(&format!(
            "{HEAD}kinetic = 1/2*mass*der(x)^2\npotential = k*x allow units \"a test\"\n"
        ));
        assert_eq!(model.energies[1].allow_units.as_deref(), Some("a test"));
    }

    #[test]
    fn did_you_mean_and_outputs_namespace() {
        let source = format!(
            "{HEAD}kinetic = 1/2*mass*der(x)^2\npotential = 1/2*k*x^2 + 0*xx + 0*e_total\n\
             output e_total = 1/2*k*x^2\n"
        );
        let Err(d) = check(&source) else {
            panic!("should fail")
        };
        assert_eq!(d[0].message, "unknown name `xx`");
        assert_eq!(d[0].help.as_deref(), Some("did you mean `x`?"));
        assert_eq!(d[1].message, "unknown name `e_total`");
        assert_eq!(
            d[1].notes,
            ["`e_total` is an output; outputs cannot be used in expressions"]
        );
    }

    #[test]
    fn unicode_names_and_operator_aliases() {
        let model = ok(
            "model m\nparam ψ_f = 0.3 [Wb]\nparam J = 1 [kg·m^2]\ncharge e\ncoord θ [rad]\n\
             kinetic = 1/2·J×der(θ)^2\nmagnetic = ψ_f·der(e)·cos(θ − 2·π/3)\n",
        );
        assert_eq!(model.coords[1].name, "θ");
        assert_eq!(
            model.expr_to_string(&model.energies[1].expr),
            "ψ_f * der(e) * cos(θ - 2 * pi / 3)"
        );
    }

    #[test]
    fn parameters_are_evaluated() {
        let model = ok("model m\nparam a = -2*pi/4 [rad]\nparam b = sqrt(16)\nparam c = 1e-3\n");
        assert_eq!(model.params[0].value, -std::f64::consts::FRAC_PI_2);
        assert_eq!(model.params[1].value, 4.0);
        assert_eq!(model.params[2].value, 1e-3);
    }
}

#[cfg(test)]
mod limit_tests {
    use super::*;

    /// The deepest trees the parser lets through (nested to its depth limit, with its maximum
    /// number of operators) must resolve without exhausting a test thread's stack.
    #[test]
    fn the_largest_accepted_expressions_resolve() {
        let chain = vec!["x"; 1000].join(" - ");
        let nested = format!("{}x{}", "(".repeat(190), ")".repeat(190));
        for body in [chain, nested] {
            let source = format!("model m\ncoord x\nlet a = {body}\nkinetic = a*0\n");
            let result = check(&source);
            let messages: Vec<String> = result
                .err()
                .unwrap_or_default()
                .into_iter()
                .map(|d| d.message)
                .collect();
            assert_eq!(messages, ["a kinetic energy must have unit `J`, found `1`"]);
        }
    }
}
