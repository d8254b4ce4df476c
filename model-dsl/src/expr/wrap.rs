//! Breaking printed expressions across lines, for text in the model language and for LaTeX.
//!
//! This module owns line breaking only; it works on printed strings and relies on the
//! printers' spacing: the binary `+` and `-` of a sum are the only places with a space on both
//! sides (` + `, ` - `), and parentheses (LaTeX: braces and `\left`/`\right`) nest.
//! A text continuation line starts with the binary operator, which the model language reads
//! as the continuation of the statement (and a line break inside parentheses is ignored), so
//! wrapped text still parses.

/// `text` broken before the `+` and `-` of its outermost sums so that lines stay within
/// `width` columns where possible; `start` is the column at which `text` begins on its first
/// line, continuation lines are indented by `indent` spaces. A term that is too long alone is
/// broken inside its largest parenthesised sum, with a deeper indent.
pub fn wrap_text(text: &str, start: usize, indent: usize, width: usize) -> String {
    let mut out = String::new();
    layout(text, start, indent, width, &mut out);
    out
}

fn columns(s: &str) -> usize {
    s.chars().count()
}

/// Byte offsets of the depth-0 ` + ` and ` - ` of `s`, for the given bracket pairs.
fn split_points(s: &str) -> Vec<usize> {
    let bytes = s.as_bytes();
    let mut depth = 0i32;
    let mut out = Vec::new();
    for (i, &b) in bytes.iter().enumerate() {
        match b {
            b'(' | b'[' => depth += 1,
            b')' | b']' => depth -= 1,
            b' ' if depth == 0
                && i + 2 < bytes.len()
                && matches!(bytes[i + 1], b'+' | b'-')
                && bytes[i + 2] == b' ' =>
            {
                out.push(i);
            }
            _ => {}
        }
    }
    out
}

/// `s` split before its depth-0 binary `+`/`-`: the first piece, then pieces starting with
/// the operator.
fn pieces(s: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut from = 0;
    for p in split_points(s) {
        out.push(&s[from..p]);
        from = p + 1;
    }
    out.push(&s[from..]);
    out
}

fn layout(s: &str, start: usize, indent: usize, width: usize, out: &mut String) {
    if start + columns(s) <= width {
        out.push_str(s);
        return;
    }
    let mut col = start;
    let mut at_line_start = true;
    // After a term broken inside its parentheses, the sum continues on a new line, so that
    // its operators never follow a closing parenthesis at a deeper indent.
    let mut after_broken = false;
    for p in pieces(s) {
        let len = columns(p);
        if !at_line_start && (after_broken || col + 1 + len > width) {
            out.push('\n');
            out.push_str(&" ".repeat(indent));
            col = indent;
            at_line_start = true;
        }
        if !at_line_start {
            out.push(' ');
            col += 1;
        }
        if col + len > width {
            let before = out.len();
            col = break_inside(p, col, indent, width, out);
            after_broken = out[before..].contains('\n');
        } else {
            out.push_str(p);
            col += len;
        }
        at_line_start = false;
    }
}

/// Writes `p`, broken inside its largest depth-0 parenthesised sum; the column after it.
fn break_inside(p: &str, col: usize, indent: usize, width: usize, out: &mut String) -> usize {
    let bytes = p.as_bytes();
    let mut depth = 0i32;
    let mut open = 0;
    let mut best: Option<(usize, usize)> = None;
    for (i, &b) in bytes.iter().enumerate() {
        match b {
            b'(' => {
                if depth == 0 {
                    open = i;
                }
                depth += 1;
            }
            b')' => {
                depth -= 1;
                if depth == 0 {
                    let inner = &p[open + 1..i];
                    let longer = best.is_none_or(|(a, b)| b - a < i - open - 1);
                    if !split_points(inner).is_empty() && longer {
                        best = Some((open + 1, i));
                    }
                }
            }
            _ => {}
        }
    }
    let Some((from, to)) = best else {
        out.push_str(p);
        return col + columns(p);
    };
    out.push_str(&p[..from]);
    let inner_start = col + columns(&p[..from]);
    let mut inner = String::new();
    layout(&p[from..to], inner_start, indent + 4, width, &mut inner);
    out.push_str(&inner);
    out.push_str(&p[to..]);
    let last_line = inner.rsplit('\n').next().unwrap_or("");
    let base = if inner.contains('\n') { 0 } else { inner_start };
    base + columns(last_line) + columns(&p[to..])
}

/// The LaTeX `s` as lines of at most about `width` rendered columns, broken before the
/// `+`/`-` of its outermost sum (never inside `\left … \right` or braces, which must stay on
/// one line); each line after the first starts with the operator.
pub fn wrap_latex(s: &str, width: usize) -> Vec<String> {
    if rendered_width(s) <= width {
        return vec![s.to_string()];
    }
    let mut depth = 0i32;
    let mut cuts = Vec::new();
    let bytes = s.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'{' => depth += 1,
            b'}' => depth -= 1,
            b'\\' if s[i..].starts_with("\\left") => depth += 1,
            b'\\' if s[i..].starts_with("\\right") => depth -= 1,
            b' ' if depth == 0
                && i + 2 < bytes.len()
                && matches!(bytes[i + 1], b'+' | b'-')
                && bytes[i + 2] == b' ' =>
            {
                cuts.push(i);
            }
            _ => {}
        }
        i += 1;
    }
    let mut lines: Vec<String> = Vec::new();
    let mut current = String::new();
    let mut from = 0;
    for end in cuts.into_iter().chain(std::iter::once(s.len())) {
        let piece = s[from..end].trim_start();
        from = end;
        if !current.is_empty() && rendered_width(&current) + rendered_width(piece) > width {
            lines.push(std::mem::take(&mut current));
        }
        if !current.is_empty() {
            current.push(' ');
        }
        current.push_str(piece);
    }
    lines.push(current);
    lines
}

/// About the width of LaTeX math when rendered: a command counts as one column unless it
/// only structures (`\left`, `\mathrm` ...), a fraction as its wider part, braces and
/// sub/superscript marks as none.
pub fn rendered_width(s: &str) -> usize {
    let chars: Vec<char> = s.chars().collect();
    width_of(&chars, &mut 0, false)
}

/// The rendered width of `chars` from `*at`, up to the end or (with `group`) the `}` that
/// closes the group, which is consumed.
fn width_of(chars: &[char], at: &mut usize, group: bool) -> usize {
    let mut n = 0;
    while *at < chars.len() {
        let c = chars[*at];
        *at += 1;
        match c {
            '}' if group => return n,
            '{' => n += width_of(chars, at, true),
            '\\' => {
                let start = *at;
                while *at < chars.len() && chars[*at].is_ascii_alphabetic() {
                    *at += 1;
                }
                let name: String = chars[start..*at].iter().collect();
                if name.is_empty() {
                    *at += 1;
                    n += 1;
                    continue;
                }
                n += match name.as_str() {
                    "frac" => {
                        let mut parts = [0; 2];
                        for part in &mut parts {
                            while *at < chars.len() && chars[*at] != '{' {
                                *at += 1;
                            }
                            *at += 1;
                            *part = width_of(chars, at, true);
                        }
                        parts[0].max(parts[1])
                    }
                    "left" | "right" | "mathrm" | "dot" | "ddot" | "operatorname" => 0,
                    "sin" | "cos" | "tan" | "exp" => 3,
                    "tanh" => 4,
                    "ln" | "quad" => 2,
                    _ => 1,
                };
            }
            '}' | '_' | '^' => {}
            _ => n += 1,
        }
    }
    n
}
