//! The lexer: model source text → tokens with byte spans.
//!
//! It implements the lexical rules of `docs/language.md`: comments, Unicode identifiers, the
//! operator aliases `·` `×` `−` `π`, and the newline rule (a line break ends a statement except
//! inside brackets, after a binary operator or `=`, or before a line that starts with a binary
//! operator). It knows nothing about statements or keywords.

use super::STATEMENT_KEYWORDS;
use crate::diagnostics::{Diagnostic, Span};

/// What a token is.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum TokenKind {
    /// A name; `π` arrives as `pi`.
    Ident(String),
    /// A number literal, as written.
    Number(String),
    /// A string literal, with its escapes resolved.
    Str(String),
    Plus,
    Minus,
    Star,
    Slash,
    Caret,
    LParen,
    RParen,
    LBracket,
    RBracket,
    Comma,
    Eq,
    Colon,
    DotDot,
    /// `<` or `<=` (a `when` condition; a crossing does not tell them apart).
    Less,
    /// `>` or `>=`.
    Greater,
    /// The end of a statement.
    Newline,
    Eof,
}

impl TokenKind {
    /// How the token is named in "expected ..., found ..." messages.
    pub(crate) fn describe(&self) -> String {
        match self {
            TokenKind::Ident(name) => format!("`{name}`"),
            TokenKind::Number(text) => format!("number `{text}`"),
            TokenKind::Str(_) => "a string".into(),
            TokenKind::Plus => "`+`".into(),
            TokenKind::Minus => "`-`".into(),
            TokenKind::Star => "`*`".into(),
            TokenKind::Slash => "`/`".into(),
            TokenKind::Caret => "`^`".into(),
            TokenKind::LParen => "`(`".into(),
            TokenKind::RParen => "`)`".into(),
            TokenKind::LBracket => "`[`".into(),
            TokenKind::RBracket => "`]`".into(),
            TokenKind::Comma => "`,`".into(),
            TokenKind::Eq => "`=`".into(),
            TokenKind::Colon => "`:`".into(),
            TokenKind::DotDot => "`..`".into(),
            TokenKind::Less => "`<`".into(),
            TokenKind::Greater => "`>`".into(),
            TokenKind::Newline => "the end of the line".into(),
            TokenKind::Eof => "the end of the file".into(),
        }
    }

    /// Whether a line break after this token continues the statement.
    fn continues_line(&self) -> bool {
        matches!(
            self,
            TokenKind::Plus
                | TokenKind::Minus
                | TokenKind::Star
                | TokenKind::Slash
                | TokenKind::Caret
                | TokenKind::Eq
                | TokenKind::Comma
                | TokenKind::DotDot
                | TokenKind::Less
                | TokenKind::Greater
        )
    }
}

/// A token and where it is.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Token {
    pub(crate) kind: TokenKind,
    pub(crate) span: Span,
}

/// Splits `source` into tokens, ending with one [`TokenKind::Eof`]; lexical errors are
/// reported and the offending characters skipped.
pub(crate) fn lex(source: &str) -> (Vec<Token>, Vec<Diagnostic>) {
    // A byte-order mark, as some editors write, is not part of the text.
    let mut lexer = Lexer {
        source,
        pos: if source.starts_with('\u{feff}') { 3 } else { 0 },
        tokens: Vec::new(),
        diagnostics: Vec::new(),
        depth: 0,
    };
    lexer.run();
    (lexer.tokens, lexer.diagnostics)
}

struct Lexer<'a> {
    source: &'a str,
    pos: usize,
    tokens: Vec<Token>,
    diagnostics: Vec<Diagnostic>,
    /// The nesting depth of `(` and `[`: line breaks inside brackets do not end statements.
    depth: usize,
}

fn is_ident_start(c: char) -> bool {
    c == '_' || (c.is_alphabetic() && c != 'π')
}

fn is_ident_continue(c: char) -> bool {
    c == '_' || c.is_alphanumeric()
}

/// Whether a line starting with `c` continues the previous statement. `/` only counts when it
/// does not open a `//` comment; the caller has already skipped comments.
fn starts_continuation(c: char) -> bool {
    matches!(c, '+' | '-' | '*' | '/' | '^' | '·' | '×' | '−')
}

impl Lexer<'_> {
    fn peek(&self) -> Option<char> {
        self.source[self.pos..].chars().next()
    }

    fn peek_at(&self, offset: usize) -> Option<char> {
        self.source
            .get(self.pos + offset..)
            .and_then(|s| s.chars().next())
    }

    fn push(&mut self, kind: TokenKind, start: usize) {
        self.tokens.push(Token {
            kind,
            span: Span::new(start, self.pos),
        });
    }

    fn run(&mut self) {
        while let Some(c) = self.peek() {
            let start = self.pos;
            match c {
                '\n' => {
                    self.pos += 1;
                    self.line_break(start);
                }
                c if c.is_whitespace() => self.pos += c.len_utf8(),
                '#' => self.skip_comment(),
                '/' if self.peek_at(1) == Some('/') => self.skip_comment(),
                '"' => self.string(),
                c if c.is_ascii_digit() => self.number(),
                'π' => {
                    self.pos += c.len_utf8();
                    self.push(TokenKind::Ident("pi".into()), start);
                }
                c if is_ident_start(c) => {
                    while self.peek().is_some_and(is_ident_continue) {
                        self.pos += self.peek().map_or(1, char::len_utf8);
                    }
                    let name = self.source[start..self.pos].to_string();
                    self.push(TokenKind::Ident(name), start);
                }
                '.' if self.peek_at(1) == Some('.') => {
                    self.pos += 2;
                    self.push(TokenKind::DotDot, start);
                }
                '<' | '>' => {
                    self.pos += 1;
                    if self.peek() == Some('=') {
                        self.pos += 1;
                    }
                    let kind = if c == '<' {
                        TokenKind::Less
                    } else {
                        TokenKind::Greater
                    };
                    self.push(kind, start);
                }
                _ => {
                    self.pos += c.len_utf8();
                    let kind = match c {
                        '+' => TokenKind::Plus,
                        '-' | '−' => TokenKind::Minus,
                        '*' | '·' | '×' => TokenKind::Star,
                        '/' => TokenKind::Slash,
                        '^' => TokenKind::Caret,
                        '(' => TokenKind::LParen,
                        ')' => TokenKind::RParen,
                        '[' => TokenKind::LBracket,
                        ']' => TokenKind::RBracket,
                        ',' => TokenKind::Comma,
                        '=' => TokenKind::Eq,
                        ':' => TokenKind::Colon,
                        _ => {
                            self.diagnostics.push(Diagnostic::error(
                                format!("unexpected character `{c}`"),
                                Span::new(start, self.pos),
                                "not part of the language",
                            ));
                            continue;
                        }
                    };
                    match kind {
                        TokenKind::LParen | TokenKind::LBracket => self.depth += 1,
                        TokenKind::RParen | TokenKind::RBracket => {
                            self.depth = self.depth.saturating_sub(1)
                        }
                        _ => {}
                    }
                    self.push(kind, start);
                }
            }
        }
        self.end_statement(self.pos);
        let end = self.source.len();
        self.tokens.push(Token {
            kind: TokenKind::Eof,
            span: Span::new(end, end),
        });
    }

    fn skip_comment(&mut self) {
        while self.peek().is_some_and(|c| c != '\n') {
            self.pos += self.peek().map_or(1, char::len_utf8);
        }
    }

    /// Decides whether the line break at `start` ends a statement (see the module doc).
    fn line_break(&mut self, start: usize) {
        // Look at the next line that is neither blank nor a comment.
        let rest = &self.source[self.pos..];
        let next_line = rest
            .lines()
            .map(str::trim_start)
            .find(|l| !(l.is_empty() || l.starts_with('#') || l.starts_with("//")))
            .unwrap_or("");
        // A line that starts with a statement keyword always starts a new statement: a keyword
        // cannot continue an expression, and an unclosed bracket or a dangling operator would
        // otherwise swallow the rest of the file. The parser reports what is missing.
        let word: String = next_line
            .chars()
            .take_while(|c| is_ident_continue(*c))
            .collect();
        let keyword_next = STATEMENT_KEYWORDS.contains(&word.as_str());
        if !keyword_next
            && (self.depth > 0
                || self.tokens.last().is_some_and(|t| t.kind.continues_line())
                || next_line.chars().next().is_some_and(starts_continuation))
        {
            return;
        }
        self.end_statement(start);
    }

    fn end_statement(&mut self, at: usize) {
        if self
            .tokens
            .last()
            .is_none_or(|t| t.kind == TokenKind::Newline)
        {
            return;
        }
        self.tokens.push(Token {
            kind: TokenKind::Newline,
            span: Span::new(at, at),
        });
        // A new statement starts at depth zero even after unbalanced brackets.
        self.depth = 0;
    }

    fn number(&mut self) {
        let start = self.pos;
        let digits = |lexer: &mut Self| {
            while lexer.peek().is_some_and(|c| c.is_ascii_digit()) {
                lexer.pos += 1;
            }
        };
        digits(self);
        if self.peek() == Some('.') && self.peek_at(1).is_some_and(|c| c.is_ascii_digit()) {
            self.pos += 1;
            digits(self);
        }
        if matches!(self.peek(), Some('e' | 'E')) {
            let sign = usize::from(matches!(self.peek_at(1), Some('+' | '-')));
            if self.peek_at(1 + sign).is_some_and(|c| c.is_ascii_digit()) {
                self.pos += 1 + sign;
                digits(self);
            }
        }
        if self.peek().is_some_and(is_ident_continue) {
            // `2x` or `1mm`: a number glued to a name is a mistake worth naming.
            let rest_start = self.pos;
            while self.peek().is_some_and(is_ident_continue) {
                self.pos += self.peek().map_or(1, char::len_utf8);
            }
            self.diagnostics.push(
                Diagnostic::error(
                    format!("invalid number `{}`", &self.source[start..self.pos]),
                    Span::new(start, self.pos),
                    "a number cannot be followed by letters",
                )
                .with_help(format!(
                    "write a multiplication, `{} * {}`, or put a unit in brackets",
                    &self.source[start..rest_start],
                    &self.source[rest_start..self.pos]
                )),
            );
        }
        let text = self.source[start..self.pos].to_string();
        self.push(TokenKind::Number(text), start);
    }

    fn string(&mut self) {
        let start = self.pos;
        self.pos += 1;
        let mut value = String::new();
        loop {
            match self.peek() {
                Some('"') => {
                    self.pos += 1;
                    self.push(TokenKind::Str(value), start);
                    return;
                }
                Some('\\') if matches!(self.peek_at(1), Some('"' | '\\')) => {
                    value.push(self.peek_at(1).unwrap_or('\\'));
                    self.pos += 2;
                }
                Some('\n') | None => {
                    self.diagnostics.push(
                        Diagnostic::error(
                            "unterminated string",
                            Span::new(start, self.pos),
                            "this string has no closing `\"`",
                        )
                        .with_help("strings end on the line where they start: add a `\"`"),
                    );
                    // Recover with the text up to the line end as the string's value.
                    self.push(TokenKind::Str(value), start);
                    return;
                }
                Some(c) => {
                    value.push(c);
                    self.pos += c.len_utf8();
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kinds(source: &str) -> Vec<TokenKind> {
        let (tokens, diagnostics) = lex(source);
        assert!(diagnostics.is_empty(), "{diagnostics:?}");
        tokens.into_iter().map(|t| t.kind).collect()
    }

    fn id(name: &str) -> TokenKind {
        TokenKind::Ident(name.into())
    }

    fn num(text: &str) -> TokenKind {
        TokenKind::Number(text.into())
    }

    use TokenKind::{Eof, Eq, Minus, Newline, Plus, Star};

    #[test]
    fn line_breaks_end_statements() {
        assert_eq!(
            kinds("a = 1\nb = 2\n"),
            vec![
                id("a"),
                Eq,
                num("1"),
                Newline,
                id("b"),
                Eq,
                num("2"),
                Newline,
                Eof
            ]
        );
    }

    #[test]
    fn trailing_operator_or_equals_continues() {
        assert_eq!(
            kinds("a = 1 +\n 2"),
            vec![id("a"), Eq, num("1"), Plus, num("2"), Newline, Eof]
        );
        assert_eq!(kinds("a =\n 2"), vec![id("a"), Eq, num("2"), Newline, Eof]);
    }

    #[test]
    fn leading_operator_continues_even_across_comments_and_blank_lines() {
        let source = "a = 1   # first\n\n  # a comment line\n  − 2 · x\nb = 3";
        assert_eq!(
            kinds(source),
            vec![
                id("a"),
                Eq,
                num("1"),
                Minus,
                num("2"),
                Star,
                id("x"),
                Newline,
                id("b"),
                Eq,
                num("3"),
                Newline,
                Eof
            ]
        );
    }

    #[test]
    fn a_comment_line_starting_with_slashes_is_no_continuation() {
        assert_eq!(
            kinds("a = 1\n// note\nb = 2"),
            vec![
                id("a"),
                Eq,
                num("1"),
                Newline,
                id("b"),
                Eq,
                num("2"),
                Newline,
                Eof
            ]
        );
    }

    #[test]
    fn brackets_continue() {
        assert_eq!(
            kinds("f(1,\n2)\n[\nm]"),
            vec![
                id("f"),
                TokenKind::LParen,
                num("1"),
                TokenKind::Comma,
                num("2"),
                TokenKind::RParen,
                Newline,
                TokenKind::LBracket,
                id("m"),
                TokenKind::RBracket,
                Newline,
                Eof
            ]
        );
    }

    #[test]
    fn unicode_names_aliases_and_numbers() {
        assert_eq!(
            kinds("θ × π ψ_f 0..L 25.24e9 1e-3 0.4"),
            vec![
                id("θ"),
                Star,
                id("pi"),
                id("ψ_f"),
                num("0"),
                TokenKind::DotDot,
                id("L"),
                num("25.24e9"),
                num("1e-3"),
                num("0.4"),
                Newline,
                Eof
            ]
        );
    }

    #[test]
    fn spans_are_byte_ranges() {
        let (tokens, _) = lex("θ = π");
        assert_eq!(tokens[0].span, Span::new(0, 2));
        assert_eq!(tokens[2].span, Span::new(5, 7));
    }

    #[test]
    fn strings_with_escapes_and_unterminated() {
        assert_eq!(
            kinds(r#""a \"b\" \\""#),
            vec![TokenKind::Str(r#"a "b" \"#.into()), Newline, Eof]
        );
        let (tokens, diagnostics) = lex("x \"open\ny");
        assert_eq!(diagnostics.len(), 1);
        assert_eq!(diagnostics[0].message, "unterminated string");
        assert_eq!(diagnostics[0].primary.span, Span::new(2, 7));
        assert_eq!(tokens.last().map(|t| &t.kind), Some(&Eof));
    }

    #[test]
    fn an_unclosed_bracket_ends_at_the_next_statement_keyword() {
        assert_eq!(
            kinds("a = (1\nparam b"),
            vec![
                id("a"),
                Eq,
                TokenKind::LParen,
                num("1"),
                Newline,
                id("param"),
                id("b"),
                Newline,
                Eof
            ]
        );
    }

    #[test]
    fn a_byte_order_mark_is_skipped() {
        assert_eq!(kinds("\u{feff}a"), vec![id("a"), Newline, Eof]);
    }

    #[test]
    fn bad_characters_are_reported_and_skipped() {
        let (tokens, diagnostics) = lex("a @ b");
        assert_eq!(diagnostics[0].message, "unexpected character `@`");
        assert_eq!(tokens.len(), 4);
    }
}
