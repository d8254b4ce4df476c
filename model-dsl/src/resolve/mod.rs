//! Resolution: the syntax tree → a checked [`ResolvedModel`], or every error of the file.
//!
//! It owns name resolution (one namespace for parameters, lets, coordinates, fields, states and
//! algebraics; outputs have their own), the dependency order of lets, dimensional analysis of
//! every expression, and the structural rules of `docs/language.md` (field terms only inside
//! integrals or at points, polynomial integrands, one equation per extra unknown, every
//! coordinate in some energy). It knows nothing about the expression pool or the derivation:
//! its output is plain trees of [`RExpr`] with indices into the model's lists.

mod decls;
mod expr;
mod model;
mod summary;

use indexmap::IndexMap;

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
    let (ast, mut diagnostics) = syntax::parse(source);
    let mut resolver = Resolver::default();
    let model = resolver.run(&ast, !diagnostics.is_empty());
    diagnostics.append(&mut resolver.diagnostics);
    diagnostics.sort_by_key(|d| d.primary.span.start);
    match model {
        Some(model) if diagnostics.is_empty() => Ok(model),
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
    output_names: Vec<String>,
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
