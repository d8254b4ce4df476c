//! Data-driven tests of the front end: every `tests/data/ok/*.lm` checks, and its resolved
//! summary is snapshotted; every `tests/data/bad/*.lm` fails, and its fully rendered
//! diagnostics are snapshotted.

use model_dsl::diagnostics::render;
use model_dsl::resolve::check;

#[test]
fn ok_models_check() {
    insta::glob!("../../models", "*.lm", |path| {
        let source = std::fs::read_to_string(path).expect("readable test file");
        let name = path
            .file_name()
            .expect("a file")
            .to_string_lossy()
            .into_owned();
        match check(&source) {
            Ok(model) => insta::assert_snapshot!(model.summary()),
            Err(diagnostics) => panic!("{}", render(&diagnostics, &name, &source)),
        }
    });
}

#[test]
fn bad_models_report_their_errors() {
    insta::glob!("data/bad/*.lm", |path| {
        let source = std::fs::read_to_string(path).expect("readable test file");
        let name = path
            .file_name()
            .expect("a file")
            .to_string_lossy()
            .into_owned();
        match check(&source) {
            Ok(model) => panic!("{name} should not check:\n{}", model.summary()),
            Err(diagnostics) => insta::assert_snapshot!(render(&diagnostics, &name, &source)),
        }
    });
}

/// `check` must not panic on any prefix of a valid model (a cheap stand-in for fuzzing: the
/// prefixes cut statements, strings, brackets and multi-line expressions at every point).
#[test]
fn check_never_panics_on_prefixes() {
    let prefixes = |path: &std::path::Path| {
        let source = std::fs::read_to_string(path).expect("readable test file");
        for (end, _) in source.char_indices() {
            let _ = check(&source[..end]);
        }
    };
    insta::glob!("../../models", "*.lm", prefixes);
    // The example chain: families, members and sums cut anywhere.
    insta::glob!("../../examples", "*.lm", prefixes);
}

/// The example chain checks: 400 coordinates named by their index, and no sum left.
#[test]
fn the_example_chain_checks() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../examples/chain.lm");
    let source = std::fs::read_to_string(path).expect("the example chain");
    let model = match check(&source) {
        Ok(model) => model,
        Err(diagnostics) => panic!("{}", render(&diagnostics, "chain.lm", &source)),
    };
    assert_eq!(model.coords.len(), 400);
    assert_eq!(model.coords[399].name, "x_400");
    assert_eq!(model.expr_to_string(&model.outputs[0].expr), "x_400");
    let summary = model.summary();
    assert!(!summary.contains("sum("), "expanded: {summary}");
}

/// `check` must not panic when single characters of a valid model are replaced by characters
/// that break its structure (brackets, quotes, operators, a name, a digit, a line break).
#[test]
fn check_never_panics_on_mutations() {
    insta::glob!("../../models", "*.lm", |path| {
        let source = std::fs::read_to_string(path).expect("readable test file");
        let boundaries: Vec<usize> = source.char_indices().map(|(i, _)| i).collect();
        for (k, &start) in boundaries.iter().enumerate().step_by(13) {
            let end = boundaries.get(k + 1).copied().unwrap_or(source.len());
            for replacement in ["(", "]", "\"", "^", "=", "x", "0", "\n", ""] {
                let mutated = format!("{}{replacement}{}", &source[..start], &source[end..]);
                let _ = check(&mutated);
            }
        }
    });
}

/// The resolved model's printer writes expressions that parse back to the same text (so its
/// brackets are where the tree needs them, and the output is valid source).
#[test]
fn printed_expressions_parse_back() {
    insta::glob!("../../models", "*.lm", |path| {
        let source = std::fs::read_to_string(path).expect("readable test file");
        let model = check(&source).expect("an ok model");
        let mut exprs: Vec<&model_dsl::resolve::RExpr> = Vec::new();
        exprs.extend(model.lets.iter().map(|l| &l.expr));
        exprs.extend(model.energies.iter().map(|e| &e.expr));
        exprs.extend(model.forces.iter().chain(&model.voltages).map(|g| &g.expr));
        exprs.extend(model.equations.iter().flat_map(|e| [&e.lhs, &e.rhs]));
        exprs.extend(model.outputs.iter().map(|o| &o.expr));
        assert!(!exprs.is_empty());
        for e in exprs {
            let printed = model.expr_to_string(e);
            let parsed = model_dsl::syntax::parse_expr(&printed)
                .unwrap_or_else(|d| panic!("`{printed}` does not parse: {d:?}"));
            assert_eq!(parsed.to_string(), printed);
        }
    });
}
