//! The oracle of the fuzz tests: what must hold for *any* input given to `compile`.
//!
//! The properties: `compile` returns (no panic, no stack overflow — a test process would abort);
//! an error is a non-empty list of diagnostics whose spans lie within the source on character
//! boundaries and whose rendering names `file:line:col`; a success is a system that passes
//! `verify`, whose residuals evaluate at the initial state without panicking, and whose
//! equations print.

use model_dsl::diagnostics::render;
use model_dsl::{DeriveOptions, System, compile};

/// The file name used in rendered diagnostics.
pub(crate) const FILE: &str = "fuzz.lm";

/// The number of cases of a property: `default`, or `LMC_FUZZ_CASES` when set (for long runs).
pub(crate) fn cases(default: u32) -> u32 {
    std::env::var("LMC_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// The outcome of one input, for statistics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Outcome {
    Compiled,
    Rejected,
}

/// The line breaks of a model file: `\n`, `\r\n` and a lone `\r`, as the lexer counts them;
/// `render` shows every other character that `ariadne` would count as a line break (U+2028, a
/// form feed, …) as a visible one, so rendered line numbers agree with the lexer's.
const LINE_BREAKS: [char; 2] = ['\r', '\n'];

/// The 1-based line of byte `at`.
fn line_of(source: &str, at: usize) -> usize {
    let before = &source[..at];
    before.matches(LINE_BREAKS).count() - before.matches("\r\n").count() + 1
}

/// Compiles `source` and checks every property; returns a description of the first broken one.
pub(crate) fn check_source(source: &str) -> Result<Outcome, String> {
    match compile(source, &DeriveOptions::default()) {
        Ok(system) => {
            check_system(&system)?;
            Ok(Outcome::Compiled)
        }
        Err(diagnostics) => {
            if diagnostics.is_empty() {
                return Err("compile failed without a diagnostic".to_string());
            }
            for d in &diagnostics {
                let spans = std::iter::once(&d.primary)
                    .chain(&d.secondary)
                    .map(|l| l.span);
                for span in spans {
                    if span.start > span.end
                        || span.end > source.len()
                        || !source.is_char_boundary(span.start)
                        || !source.is_char_boundary(span.end)
                    {
                        return Err(format!(
                            "diagnostic `{}` has the span {}..{} outside the source of {} bytes \
                             or not on character boundaries",
                            d.message,
                            span.start,
                            span.end,
                            source.len()
                        ));
                    }
                }
                if d.message.is_empty() {
                    return Err("a diagnostic without a message".to_string());
                }
                let text = render(std::slice::from_ref(d), FILE, source);
                let line = line_of(source, d.primary.span.start);
                // `ariadne` shows a span at the very end of a file that ends with a line break
                // on the last line (the end of that line), not on the empty line after it.
                let at_final_newline =
                    d.primary.span.start == source.len() && source.ends_with(LINE_BREAKS);
                let located = text.contains(&format!("{FILE}:{line}:"))
                    || (at_final_newline && text.contains(&format!("{FILE}:{}:", line - 1)));
                // `render` shows messages with hidden characters escaped.
                let message = model_dsl::source::escape_hidden(&d.message);
                if !located || !text.contains(message.as_ref()) {
                    return Err(format!(
                        "the rendering of `{}` lacks `{FILE}:{line}:col` or its message:\n{text}",
                        d.message
                    ));
                }
            }
            Ok(Outcome::Rejected)
        }
    }
}

/// The properties of a derived system.
pub(crate) fn check_system(system: &System) -> Result<(), String> {
    system
        .verify()
        .map_err(|bug| format!("verify failed: {bug}"))?;
    let pool = &system.pool;
    let mut values = vec![0.0; pool.n_symbols()];
    for p in &system.params {
        values[p.sym.index()] = p.value;
    }
    for s in &system.states {
        let v = pool.eval(s.init, &values);
        values[s.y.index()] = v;
    }
    for eq in &system.equations {
        let r = pool.eval(eq.residual, &values);
        // Finite, infinite and NaN are all acceptable outcomes for a random model (a logarithm
        // of a negative parameter is NaN); what matters is that evaluation returns.
        let _ = r;
    }
    for o in &system.outputs {
        let _ = pool.eval(o.expr, &values);
    }
    let text = model_dsl::mechanics::equations_text(system);
    if text.is_empty() {
        return Err("the equations print as nothing".to_string());
    }
    let _ = model_dsl::mechanics::equations_latex(system);
    Ok(())
}

/// The shipped models, as (file name, text).
pub(crate) fn shipped_models() -> Vec<(String, String)> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    let mut out: Vec<(String, String)> = std::fs::read_dir(&dir)
        .expect("the models folder exists")
        .filter_map(|entry| {
            let path = entry.expect("a readable entry").path();
            (path.extension()? == "lm").then(|| {
                let name = path
                    .file_name()
                    .expect("a file")
                    .to_string_lossy()
                    .into_owned();
                let text = std::fs::read_to_string(&path).expect("a readable model");
                (name, text)
            })
        })
        .collect();
    out.sort();
    // The example chain, at a size whose mutations derive in milliseconds.
    let chain = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/chain.lm");
    let text = std::fs::read_to_string(chain).expect("the example chain");
    out.push((
        "chain.lm".to_string(),
        text.replace("let N = 400", "let N = 4"),
    ));
    out
}
