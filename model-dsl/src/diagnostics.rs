//! Diagnostics: the one error currency of `model-dsl` and its one renderer.
//!
//! Every phase (syntax, resolve, the derivation) reports user errors as [`Diagnostic`] values
//! with byte-offset [`Span`]s into the model source; [`render`] turns them into plain text with
//! `ariadne`, the only place in the workspace that knows about `ariadne`.
//! This module knows nothing about the language: it does not look inside messages.
//!
//! Message style: lower-case, no trailing period, user identifiers in backticks.

use std::fmt;

/// A byte range `start..end` into the model source.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct Span {
    /// The first byte.
    pub start: usize,
    /// One past the last byte.
    pub end: usize,
}

impl Span {
    /// The span `start..end`.
    pub fn new(start: usize, end: usize) -> Span {
        Span { start, end }
    }

    /// The smallest span covering both `self` and `other`.
    pub fn to(self, other: Span) -> Span {
        Span {
            start: self.start.min(other.start),
            end: self.end.max(other.end),
        }
    }

    /// The empty span at the end of `self`.
    pub fn end_point(self) -> Span {
        Span {
            start: self.end,
            end: self.end,
        }
    }
}

/// A labelled source location.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Label {
    /// Where.
    pub span: Span,
    /// What is there (may be empty).
    pub message: String,
}

impl Label {
    /// A label at `span` saying `message`.
    pub fn new(span: Span, message: impl Into<String>) -> Label {
        Label {
            span,
            message: message.into(),
        }
    }
}

/// One user-facing error.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostic {
    /// The headline: lower-case, no trailing period, identifiers in backticks.
    pub message: String,
    /// The main location.
    pub primary: Label,
    /// Further locations (the first definition of a duplicate, the other members of a cycle).
    pub secondary: Vec<Label>,
    /// Explanations, each rendered on its own `note:` line.
    pub notes: Vec<String>,
    /// A suggestion, rendered as a `help:` line.
    pub help: Option<String>,
}

impl Diagnostic {
    /// A diagnostic with a headline and a primary label.
    pub fn error(message: impl Into<String>, span: Span, label: impl Into<String>) -> Diagnostic {
        Diagnostic {
            message: message.into(),
            primary: Label::new(span, label),
            secondary: Vec::new(),
            notes: Vec::new(),
            help: None,
        }
    }

    /// Adds a secondary label.
    pub fn with_secondary(mut self, span: Span, message: impl Into<String>) -> Diagnostic {
        self.secondary.push(Label::new(span, message));
        self
    }

    /// Adds a note.
    pub fn with_note(mut self, note: impl Into<String>) -> Diagnostic {
        self.notes.push(note.into());
        self
    }

    /// Sets the help line.
    pub fn with_help(mut self, help: impl Into<String>) -> Diagnostic {
        self.help = Some(help.into());
        self
    }
}

/// All diagnostics of one model, as an error value.
///
/// `Display` gives the headlines only (one per line); use [`Diagnostics::render`] for the full
/// report with source excerpts.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostics(pub Vec<Diagnostic>);

impl Diagnostics {
    /// The full report, as [`render`] gives it.
    pub fn render(&self, file_name: &str, source: &str) -> String {
        render(&self.0, file_name, source)
    }
}

impl fmt::Display for Diagnostics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, d) in self.0.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "error: {}", d.message)?;
        }
        Ok(())
    }
}

impl std::error::Error for Diagnostics {}

impl From<Vec<Diagnostic>> for Diagnostics {
    fn from(diagnostics: Vec<Diagnostic>) -> Diagnostics {
        Diagnostics(diagnostics)
    }
}

/// Renders `diagnostics` against `source` as plain text without colour.
///
/// Each diagnostic shows `file:line:column`, an excerpt with the labels, its notes and help;
/// the output ends with `found N errors` when there is more than one.
/// The output is deterministic (no colour, no terminal width), fit for snapshots.
///
/// At most [`MAX_RENDERED`] diagnostics are shown (a line says how many more there are): each
/// shows its source line, so that a file of many errors on one long line would otherwise give
/// an output quadratic in its size. The file's line table is built once for all of them.
pub fn render(diagnostics: &[Diagnostic], file_name: &str, source: &str) -> String {
    // The excerpts never show a hidden character (a terminal control, a line separator that
    // `ariadne` would count as a line break where the lexer does not, a text-direction
    // control): each is replaced by a visible one of the same length in bytes, so that every
    // span still points at the same text.
    let shown = visible(source);
    let source = shown.as_ref();
    let lines = ariadne::Source::from(source);
    let mut out = String::new();
    for diagnostic in diagnostics.iter().take(MAX_RENDERED) {
        out.push_str(&render_one(diagnostic, file_name, source, &lines));
    }
    if diagnostics.len() > MAX_RENDERED {
        out.push_str(&format!(
            "{} more errors not shown\n",
            diagnostics.len() - MAX_RENDERED
        ));
    }
    if diagnostics.len() > 1 {
        out.push_str(&format!("found {} errors\n", diagnostics.len()));
    }
    out
}

/// `source` with every hidden character other than tab, line feed and carriage return
/// replaced by `?`, `¿` or `�` (one, two or three bytes, as the character it replaces).
fn visible(source: &str) -> std::borrow::Cow<'_, str> {
    let hidden = |c: char| !matches!(c, '\t' | '\n' | '\r') && crate::source::is_hidden(c);
    if !source.chars().any(hidden) {
        return std::borrow::Cow::Borrowed(source);
    }
    source
        .chars()
        .map(|c| match (hidden(c), c.len_utf8()) {
            (false, _) => c,
            (true, 1) => '?',
            (true, 2) => '¿',
            (true, _) => '\u{fffd}',
        })
        .collect::<String>()
        .into()
}

/// How many diagnostics [`render`] shows.
pub const MAX_RENDERED: usize = 100;

/// Clamps a span into `source`, on character boundaries, so that `ariadne` never sees an
/// invalid range (a derivation may hand us a span of a different source by mistake).
fn clamp(span: Span, source: &str) -> std::ops::Range<usize> {
    let mut start = span.start.min(source.len());
    while !source.is_char_boundary(start) {
        start -= 1;
    }
    let mut end = span.end.clamp(start, source.len());
    while !source.is_char_boundary(end) {
        end += 1;
    }
    start..end
}

fn render_one(
    diagnostic: &Diagnostic,
    file_name: &str,
    source: &str,
    lines: &ariadne::Source<&str>,
) -> String {
    use ariadne::{Config, IndexType, Label as ALabel, Report, ReportKind};

    let name = crate::source::escape_hidden(file_name).into_owned();
    let config = Config::new()
        .with_color(false)
        .with_index_type(IndexType::Byte);
    let primary = clamp(diagnostic.primary.span, source);
    let escape = |text: &str| crate::source::escape_hidden(text).into_owned();
    let mut builder = Report::build(ReportKind::Error, (name.clone(), primary.clone()))
        .with_config(config)
        .with_message(escape(&diagnostic.message));
    // `ariadne` starts a new excerpt whenever a label's line precedes the previous label's (in
    // label order), so the labels go in by position: one excerpt per diagnostic.
    let mut labels: Vec<(std::ops::Range<usize>, &str)> =
        vec![(primary, diagnostic.primary.message.as_str())];
    for secondary in &diagnostic.secondary {
        labels.push((clamp(secondary.span, source), secondary.message.as_str()));
    }
    labels.sort_by_key(|(range, _)| (range.start, range.end));
    for (order, (range, message)) in labels.into_iter().enumerate() {
        let mut label = ALabel::new((name.clone(), range)).with_order(order as i32);
        if !message.is_empty() {
            label = label.with_message(escape(message));
        }
        builder = builder.with_label(label);
    }
    for note in &diagnostic.notes {
        builder = builder.with_note(escape(note));
    }
    if let Some(help) = &diagnostic.help {
        builder = builder.with_help(escape(help));
    }
    let mut buffer = Vec::new();
    let written = builder.finish().write((name, lines), &mut buffer);
    match written {
        Ok(()) => String::from_utf8_lossy(&buffer).into_owned(),
        // Writing into a `Vec` cannot fail; if `ariadne` still reports an error, fall back to
        // the headline so that the user sees the message.
        Err(_) => format!("error: {}\n", diagnostic.message),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_location_labels_notes_and_help() {
        let source = "model m\nparam a = 1 [kg]\nlet b = a + c\n";
        let at = source.find("c\n").expect("c is in the source");
        let d = Diagnostic::error("unknown name `c`", Span::new(at, at + 1), "not defined")
            .with_secondary(Span::new(14, 15), "`a` is defined here")
            .with_note("a note")
            .with_help("did you mean `a`?");
        let text = render(&[d.clone(), d], "m.lm", source);
        assert!(text.contains("m.lm:3:13"), "{text}");
        assert!(text.contains("not defined"), "{text}");
        assert!(text.contains("Note: a note"), "{text}");
        assert!(text.contains("Help: did you mean `a`?"), "{text}");
        assert!(text.ends_with("found 2 errors\n"), "{text}");
        assert!(!text.contains('\u{1b}'), "no colour escapes: {text}");
    }

    #[test]
    fn many_diagnostics_are_rendered_up_to_the_limit() {
        let source = "x\n".repeat(1000);
        let all: Vec<Diagnostic> = (0..1000)
            .map(|i| Diagnostic::error(format!("error {i}"), Span::new(2 * i, 2 * i + 1), ""))
            .collect();
        let text = render(&all, "m.lm", &source);
        assert!(text.contains("m.lm:100:1"), "{text}");
        assert!(!text.contains("error 100\n"), "{text}");
        assert!(text.ends_with("900 more errors not shown\nfound 1000 errors\n"));
    }

    #[test]
    fn hidden_characters_are_never_rendered() {
        let source = "model m \"a\u{1b}[2J\u{202e}b\u{2028}c\"\nparam a\u{85} = 1\n";
        let at = source.find("param").expect("there");
        let d = Diagnostic::error("x\u{1b}y", Span::new(at, at + 5), "label\u{2028}")
            .with_note("n\u{202e}")
            .with_help("h\r");
        let text = render(&[d], "m\u{1b}.lm", source);
        assert!(
            !text
                .chars()
                .any(|c| c != '\n' && crate::source::is_hidden(c)),
            "{text:?}"
        );
        assert!(
            text.contains("m\\u{001B}.lm:2:1"),
            "same line as the lexer's: {text}"
        );
        assert!(text.contains("x\\u{001B}y"), "{text}");
    }

    #[test]
    fn out_of_range_spans_do_not_panic() {
        let d = Diagnostic::error("x", Span::new(100, 50), "");
        let text = render(&[d], "m.lm", "abc θ");
        assert!(text.contains("x"));
        let d = Diagnostic::error("y", Span::new(5, 6), "inside θ");
        let _ = render(&[d], "m.lm", "abc θ");
    }
}
