//! Random token streams and token-level mutations of the shipped models.
//!
//! The vocabulary covers every lexical class of the language (keywords, contextual words,
//! built-in names, user names with Unicode, numbers including out-of-range ones, operators and
//! their Unicode aliases, brackets, strings with escapes and unterminated ones, units,
//! comments, line breaks) plus characters the language does not have (control characters,
//! exotic line separators, emoji, a byte-order mark), so that the lexer's error paths and the
//! parser's recovery run too.

use proptest::prelude::*;

/// The vocabulary of random token streams.
pub(crate) const VOCABULARY: &[&str] = &[
    // Statement keywords and `integral`.
    "model",
    "param",
    "let",
    "coord",
    "charge",
    "field",
    "initial",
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
    "integral",
    // Contextual words and built-in names.
    "in",
    "basis",
    "modes",
    "allow",
    "units",
    "cantilever",
    "polynomial",
    "jacobi",
    "der",
    "dx",
    "sum",
    "t",
    "pi",
    "π",
    "sqrt",
    "exp",
    "ln",
    "sin",
    "cos",
    "tan",
    "tanh",
    "abs",
    "min",
    "max",
    "smooth_sign",
    "sign",
    "step",
    "atan",
    "atan2",
    "asin",
    "acos",
    "sinh",
    "cosh",
    // User names.
    "m",
    "x",
    "q",
    "w",
    "w_1",
    "w_2",
    "θ",
    "ψ_f",
    "_a",
    "L",
    "k",
    "z",
    "a",
    "e_u",
    // Numbers.
    "0",
    "1",
    "2",
    "0.5",
    "1e-3",
    "25.24e9",
    "1e400",
    "1e-400",
    "99999999999999999999",
    "0.000000000000000000000001",
    "1.",
    "1e",
    ".5",
    "64",
    "65",
    "0.0",
    // Operators and punctuation.
    "+",
    "-",
    "*",
    "/",
    "^",
    "(",
    ")",
    "[",
    "]",
    ",",
    "=",
    ":",
    "..",
    "·",
    "×",
    "−",
    ".",
    // Units.
    "[kg]",
    "[m]",
    "[rad]",
    "[N*m]",
    "[kg*m^2]",
    "[V]",
    "[H]",
    "[Ohm]",
    "[Ω]",
    "[1/s]",
    "[m^(1/2)]",
    "[mm]",
    "[kg/(m*s^2)]",
    "[]",
    "[foo]",
    // Strings and comments.
    "\"a description\"",
    "\"with \\\" escape\"",
    "\"unterminated",
    "\"\\\\\"",
    "# comment",
    "// comment",
    // Line structure.
    "\n",
    "\n",
    "\n",
    "\r\n",
    "\t",
    "  ",
    // Characters outside the language.
    "\u{0}",
    "\u{7f}",
    "\u{2028}",
    "\u{85}",
    "😀",
    "e\u{301}",
    "\u{feff}",
    "$",
    "@",
    "\\",
    "'",
    "{",
    "}",
    ";",
    "!",
    "?",
    "~",
    "`",
];

/// A random token stream: between 0 and `max_tokens` tokens, joined by a space or nothing,
/// often starting with a `model` line so that later statements get checked too.
pub(crate) fn token_stream(max_tokens: usize) -> impl Strategy<Value = String> {
    let token = prop::sample::select(VOCABULARY);
    (
        any::<bool>(),
        prop::collection::vec((token, any::<bool>()), 0..max_tokens),
    )
        .prop_map(|(header, tokens)| {
            let mut out = String::new();
            if header {
                out.push_str("model m\n");
            }
            for (token, space) in tokens {
                out.push_str(token);
                if space {
                    out.push(' ');
                }
            }
            out
        })
}

/// Splits `source` into tokens for mutation: runs of identifier characters, runs of digits
/// and dots, strings, and single other characters (whitespace is kept as tokens, so that
/// joining the tokens gives back the source).
pub(crate) fn split_tokens(source: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut chars = source.char_indices().peekable();
    while let Some((start, c)) = chars.next() {
        let class = |c: char| -> u8 {
            if c.is_alphanumeric() || c == '_' {
                0
            } else if c == ' ' {
                1
            } else {
                2
            }
        };
        let mut end = start + c.len_utf8();
        if c == '"' {
            for (i, d) in chars.by_ref() {
                end = i + d.len_utf8();
                if d == '"' {
                    break;
                }
            }
        } else if class(c) < 2 {
            while let Some(&(i, d)) = chars.peek() {
                if class(d) != class(c) {
                    break;
                }
                end = i + d.len_utf8();
                chars.next();
            }
        }
        out.push(&source[start..end]);
    }
    out
}

/// One edit of a token list.
#[derive(Clone, Debug)]
pub(crate) enum Edit {
    Delete(prop::sample::Index),
    Insert(prop::sample::Index, &'static str),
    Replace(prop::sample::Index, &'static str),
    /// Copies a token to another place (names and numbers from the model itself).
    Copy(prop::sample::Index, prop::sample::Index),
    /// Swaps two tokens.
    Swap(prop::sample::Index, prop::sample::Index),
}

/// Between 1 and `max` random edits.
pub(crate) fn edits(max: usize) -> impl Strategy<Value = Vec<Edit>> {
    let index = any::<prop::sample::Index>;
    let token = || prop::sample::select(VOCABULARY);
    let edit = prop_oneof![
        2 => index().prop_map(Edit::Delete),
        2 => (index(), token()).prop_map(|(i, t)| Edit::Insert(i, t)),
        2 => (index(), token()).prop_map(|(i, t)| Edit::Replace(i, t)),
        1 => (index(), index()).prop_map(|(i, j)| Edit::Copy(i, j)),
        1 => (index(), index()).prop_map(|(i, j)| Edit::Swap(i, j)),
    ];
    prop::collection::vec(edit, 1..=max)
}

/// `source` with `edits` applied to its tokens.
pub(crate) fn mutate(source: &str, edits: &[Edit]) -> String {
    let mut tokens: Vec<&str> = split_tokens(source);
    for edit in edits {
        if tokens.is_empty() {
            tokens.push("x");
        }
        let n = tokens.len();
        match edit {
            Edit::Delete(i) => {
                tokens.remove(i.index(n));
            }
            Edit::Insert(i, t) => tokens.insert(i.index(n + 1), t),
            Edit::Replace(i, t) => tokens[i.index(n)] = t,
            Edit::Copy(i, j) => {
                let t = tokens[i.index(n)];
                tokens.insert(j.index(n + 1), t);
            }
            Edit::Swap(i, j) => tokens.swap(i.index(n), j.index(n)),
        }
    }
    tokens.concat()
}
