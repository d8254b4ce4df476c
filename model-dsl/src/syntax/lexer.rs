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
        next_content: None,
        character_errors: 0,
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
    /// Where the next line with content (neither blank nor only a comment) starts, as last
    /// found by [`Lexer::next_content_start`]. Every line between a line break that asked and
    /// that position is blank or a comment, so later line breaks before it reuse the answer:
    /// without it, a run of n blank lines would be scanned n times (quadratic).
    next_content: Option<usize>,
    /// How many character-level diagnostics were recorded (see [`Lexer::report`]).
    character_errors: usize,
}

/// How many diagnostics about single characters one file gets at most.
const MAX_CHARACTER_ERRORS: usize = 1000;

/// Why `c` may not appear anywhere in a model file (not even in a comment or a string), or
/// `None` for an ordinary character.
///
/// These characters either end a line for some programs and not for others (so that an
/// editor, `ariadne` and the lexer would disagree about where a statement or comment ends),
/// change how text is displayed without being visible (the text-direction controls of
/// "Trojan Source"), or are terminal controls. Tab, line feed and carriage return are allowed.
pub(crate) fn hidden_character(c: char) -> Option<&'static str> {
    match c {
        '\t' | '\n' | '\r' => None,
        '\u{2028}' => Some("a line separator"),
        '\u{2029}' => Some("a paragraph separator"),
        '\u{0085}' => Some("a next-line control"),
        '\u{0b}' => Some("a vertical tab"),
        '\u{0c}' => Some("a form feed"),
        '\u{202a}'..='\u{202e}'
        | '\u{2066}'..='\u{2069}'
        | '\u{200e}'
        | '\u{200f}'
        | '\u{061c}' => Some("a text-direction control"),
        c if c.is_control() => Some("a control character"),
        _ => None,
    }
}

/// How a character is named in a message: as written when it is visible ASCII, with its code
/// point otherwise (an invisible or control character in a message would hide or act on the
/// terminal).
pub(crate) fn describe_char(c: char) -> String {
    match hidden_character(c) {
        Some(what) => format!("U+{:04X} ({what})", u32::from(c)),
        None if c.is_ascii_graphic() => format!("`{c}`"),
        None if c.is_whitespace() || c.is_control() => format!("U+{:04X}", u32::from(c)),
        None => format!("`{c}` (U+{:04X})", u32::from(c)),
    }
}

/// The help for a hidden character: what to do instead.
fn hidden_character_help(c: char) -> &'static str {
    match c {
        '\u{2028}' | '\u{2029}' | '\u{0085}' | '\u{0b}' | '\u{0c}' => {
            "end lines with a plain line break (LF, or CR LF); editors and this compiler \
             disagree about where this character ends a line"
        }
        '\u{202a}'..='\u{202e}'
        | '\u{2066}'..='\u{2069}'
        | '\u{200e}'
        | '\u{200f}'
        | '\u{061c}' => "remove it: it makes the text display in a different order than it is read",
        _ => {
            "remove it: a model file is plain text (a tab is the only control character \
              allowed besides line breaks)"
        }
    }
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
                // A line break is LF, CR LF, or a lone CR (the line ending of old Mac files);
                // `ariadne`, which computes the positions in messages, counts the same.
                '\n' | '\r' => {
                    self.pos += 1;
                    if c == '\r' && self.peek() == Some('\n') {
                        self.pos += 1;
                    }
                    self.line_break(start);
                }
                c if hidden_character(c).is_some() => {
                    self.pos += c.len_utf8();
                    self.hidden(c, start, "not part of the language");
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
                            self.report(Diagnostic::error(
                                format!("unexpected character {}", describe_char(c)),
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

    /// Records a character-level diagnostic. A repeat of the previous one right after it (a
    /// run of the same bad character) extends that one's span instead, and after
    /// [`MAX_CHARACTER_ERRORS`] no more are recorded: a file of junk gives a bounded list.
    fn report(&mut self, diagnostic: Diagnostic) {
        if let Some(last) = self.diagnostics.last_mut()
            && last.primary.span.end == diagnostic.primary.span.start
            && last.message == diagnostic.message
        {
            last.primary.span.end = diagnostic.primary.span.end;
            return;
        }
        match self.character_errors {
            n if n < MAX_CHARACTER_ERRORS => self.diagnostics.push(diagnostic),
            n if n == MAX_CHARACTER_ERRORS => self.diagnostics.push(
                Diagnostic::error(
                    "too many invalid characters",
                    diagnostic.primary.span,
                    "the rest of the file is not checked for them",
                )
                .with_help("is this a model file? it should be plain UTF-8 text"),
            ),
            _ => {}
        }
        self.character_errors += 1;
    }

    /// Reports the hidden character `c` (see [`hidden_character`]) at `start`.
    fn hidden(&mut self, c: char, start: usize, label: &str) {
        let what = hidden_character(c).unwrap_or("a control character");
        self.report(
            Diagnostic::error(
                format!("{what} (U+{:04X}) in the model file", u32::from(c)),
                Span::new(start, start + c.len_utf8()),
                label,
            )
            .with_help(hidden_character_help(c)),
        );
    }

    fn skip_comment(&mut self) {
        // A comment is not code, but a hidden character in it can still make the file read
        // differently from how it displays (a line separator that an editor shows as a line
        // break, after which "code" is comment), so it is reported there too.
        while let Some(c) = self.peek().filter(|&c| c != '\n' && c != '\r') {
            let at = self.pos;
            self.pos += c.len_utf8();
            if hidden_character(c).is_some() {
                self.hidden(c, at, "in this comment");
            }
        }
    }

    /// Where the next line with content starts at or after `self.pos`, which is at the start
    /// of a line (or the end of the source).
    fn next_content_start(&mut self) -> usize {
        if let Some(at) = self.next_content
            && at >= self.pos
        {
            return at;
        }
        let bytes = self.source.as_bytes();
        let mut i = self.pos;
        loop {
            // Leading white space (not line breaks).
            while let Some(c) = self.source[i..].chars().next() {
                if c == '\n' || c == '\r' || !c.is_whitespace() || hidden_character(c).is_some() {
                    break;
                }
                i += c.len_utf8();
            }
            let comment = bytes.get(i) == Some(&b'#')
                || (bytes.get(i) == Some(&b'/') && bytes.get(i + 1) == Some(&b'/'));
            if comment {
                while i < bytes.len() && bytes[i] != b'\n' && bytes[i] != b'\r' {
                    i += 1;
                }
            }
            match bytes.get(i) {
                Some(b'\n') => i += 1,
                Some(b'\r') => {
                    i += if bytes.get(i + 1) == Some(&b'\n') {
                        2
                    } else {
                        1
                    }
                }
                _ => break,
            }
        }
        self.next_content = Some(i);
        i
    }

    /// Decides whether the line break at `start` ends a statement (see the module doc).
    fn line_break(&mut self, start: usize) {
        // Look at the next line that is neither blank nor a comment.
        let at = self.next_content_start();
        let next_line = &self.source[at..];
        // A line that starts with a statement keyword always starts a new statement: a keyword
        // cannot continue an expression, and an unclosed bracket or a dangling operator would
        // otherwise swallow the rest of the file. The parser reports what is missing.
        let word_len: usize = next_line
            .chars()
            .take_while(|c| is_ident_continue(*c))
            .map(char::len_utf8)
            .sum();
        let keyword_next = STATEMENT_KEYWORDS.contains(&&next_line[..word_len]);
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
                Some('\n' | '\r') | None => {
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
                    if let Some(what) = hidden_character(c) {
                        // A description is copied into generated code and printed on
                        // terminals: only visible text and spaces belong in it.
                        self.report(
                            Diagnostic::error(
                                format!("a string cannot contain {what} (U+{:04X})", u32::from(c)),
                                Span::new(self.pos, self.pos + c.len_utf8()),
                                "in this string",
                            )
                            .with_help(hidden_character_help(c)),
                        );
                    }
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
    fn carriage_returns_alone_or_before_line_feeds_end_lines() {
        let expected = vec![
            id("a"),
            Eq,
            num("1"),
            Newline,
            id("b"),
            Eq,
            num("2"),
            Newline,
            Eof,
        ];
        assert_eq!(kinds("a = 1\rb = 2\r"), expected);
        assert_eq!(kinds("a = 1\r\nb = 2\r\n"), expected);
        // A comment ends at a lone CR too, and the continuation rule sees the next line.
        assert_eq!(
            kinds("a = 1 # note\r\r  # more\r+ 2"),
            vec![id("a"), Eq, num("1"), Plus, num("2"), Newline, Eof]
        );
    }

    /// Every diagnostic of `source`, as (message, the text it points at, has a help line).
    fn errors(source: &str) -> Vec<(String, String, bool)> {
        let (_, diagnostics) = lex(source);
        diagnostics
            .into_iter()
            .map(|d| {
                let at = &source[d.primary.span.start..d.primary.span.end];
                (d.message, at.to_string(), d.help.is_some())
            })
            .collect()
    }

    #[test]
    fn hidden_characters_are_refused_in_strings_comments_and_code() {
        for (c, what) in [
            ('\0', "a control character"),
            ('\u{1b}', "a control character"),
            ('\u{7f}', "a control character"),
            ('\u{2028}', "a line separator"),
            ('\u{2029}', "a paragraph separator"),
            ('\u{85}', "a next-line control"),
            ('\u{0b}', "a vertical tab"),
            ('\u{202e}', "a text-direction control"),
            ('\u{2066}', "a text-direction control"),
            ('\u{200f}', "a text-direction control"),
        ] {
            let code = format!("U+{:04X}", u32::from(c));
            let string = format!("model m \"a{c}b\"\n");
            assert_eq!(
                errors(&string),
                [(
                    format!("a string cannot contain {what} ({code})"),
                    c.to_string(),
                    true
                )],
                "{string:?}"
            );
            let comment = format!("a = 1 # x{c}y\n");
            assert_eq!(
                errors(&comment),
                [(
                    format!("{what} ({code}) in the model file"),
                    c.to_string(),
                    true
                )],
                "{comment:?}"
            );
            let code_line = format!("a = 1 {c} 2\n");
            assert_eq!(
                errors(&code_line),
                [(
                    format!("{what} ({code}) in the model file"),
                    c.to_string(),
                    true
                )],
                "{code_line:?}"
            );
        }
        // Tabs are ordinary white space, in strings too.
        assert!(errors("a =\t1 \"a\tb\"\n").is_empty());
    }

    #[test]
    fn runs_of_bad_characters_are_one_error_and_junk_is_bounded() {
        let (_, diagnostics) = lex(&format!("a = 1 {}\n", "@".repeat(100_000)));
        assert_eq!(diagnostics.len(), 1);
        assert_eq!(diagnostics[0].primary.span, Span::new(6, 100_006));
        let junk: String = (0..100_000)
            .map(|i| if i % 2 == 0 { '@' } else { '\0' })
            .collect();
        let (_, diagnostics) = lex(&junk);
        assert_eq!(diagnostics.len(), MAX_CHARACTER_ERRORS + 1);
        assert_eq!(
            diagnostics[MAX_CHARACTER_ERRORS].message,
            "too many invalid characters"
        );
    }

    #[test]
    fn a_bare_carriage_return_ends_a_string() {
        let (_, diagnostics) = lex("model m \"open\rparam a = 1\n");
        assert_eq!(diagnostics.len(), 1);
        assert_eq!(diagnostics[0].message, "unterminated string");
    }

    /// Runs of blank and comment lines are looked ahead through once, not once per line
    /// (which took 20 s for 40 000 blank lines): these inputs finish quickly only if linear.
    #[test]
    fn long_runs_of_blank_and_comment_lines() {
        for filler in ["\n", "\r\n", "# a comment\n", "   // another\r"] {
            let source = format!("a = 1{}+ 2\n", filler.repeat(200_000));
            assert_eq!(
                kinds(&source),
                vec![id("a"), Eq, num("1"), Plus, num("2"), Newline, Eof],
                "{filler:?}"
            );
        }
        let source = format!("a = 1\n# {}\nb = 2\n", "c".repeat(4 << 20));
        assert_eq!(kinds(&source).len(), 9);
    }

    #[test]
    fn bad_characters_are_reported_and_skipped() {
        let (tokens, diagnostics) = lex("a @ b");
        assert_eq!(diagnostics[0].message, "unexpected character `@`");
        assert_eq!(tokens.len(), 4);
    }
}
