//! Turning model names into Rust identifiers.
//!
//! This module owns the [`Namer`]: it maps the names a user wrote (`J_R`, `der(theta)`, `θ`,
//! `type`) to valid, distinct Rust identifiers within one scope, keeping them as recognisable
//! as it can. It knows nothing of expressions or of the system being generated.

use std::collections::BTreeSet;

/// Words that cannot be plain identifiers (strict and reserved keywords of every edition, and
/// the weak ones that would read confusingly).
const KEYWORDS: &[&str] = &[
    "abstract", "as", "async", "await", "become", "box", "break", "const", "continue", "crate",
    "do", "dyn", "else", "enum", "extern", "false", "final", "fn", "for", "gen", "if", "impl",
    "in", "let", "loop", "macro", "match", "mod", "move", "mut", "override", "priv", "pub", "ref",
    "return", "self", "static", "struct", "super", "trait", "true", "try", "type", "typeof",
    "union", "unsafe", "unsized", "use", "virtual", "where", "while", "yield",
];

/// Greek letters, spelled out, so that `θ` becomes `theta` rather than an anonymous `_`.
const GREEK: &[(char, &str)] = &[
    ('α', "alpha"),
    ('β', "beta"),
    ('γ', "gamma"),
    ('δ', "delta"),
    ('ε', "epsilon"),
    ('ζ', "zeta"),
    ('η', "eta"),
    ('θ', "theta"),
    ('ι', "iota"),
    ('κ', "kappa"),
    ('λ', "lambda"),
    ('μ', "mu"),
    ('ν', "nu"),
    ('ξ', "xi"),
    ('π', "pi"),
    ('ρ', "rho"),
    ('σ', "sigma"),
    ('τ', "tau"),
    ('υ', "upsilon"),
    ('φ', "phi"),
    ('χ', "chi"),
    ('ψ', "psi"),
    ('ω', "omega"),
    ('Ω', "Omega"),
    ('Δ', "Delta"),
    ('Φ', "Phi"),
    ('Ψ', "Psi"),
    ('Θ', "Theta"),
];

/// Hands out distinct identifiers within one scope (one function, one struct).
///
/// Names that the generated code itself uses (`t`, `y`, `out`, ...) are reserved up front;
/// temporaries `t_<digits>` and cached values `d_<digits>` are reserved implicitly, so a user
/// name never shadows one.
#[derive(Clone, Debug, Default)]
pub(crate) struct Namer {
    taken: BTreeSet<String>,
}

impl Namer {
    /// A scope in which `reserved` are already taken.
    pub(crate) fn with_reserved(reserved: &[&str]) -> Namer {
        Namer {
            taken: reserved.iter().map(|s| (*s).to_owned()).collect(),
        }
    }

    /// A fresh identifier for `wanted`: sanitised, then suffixed with `_2`, `_3`, ... until it
    /// is distinct from every identifier handed out or reserved before.
    pub(crate) fn fresh(&mut self, wanted: &str) -> String {
        let base = sanitize(wanted);
        let mut candidate = base.clone();
        // `t_2` would look like a temporary (and `d_2` like a cached value), so a second `t`
        // becomes `t_v2`.
        let separator = if base == "t" || base == "d" {
            "_v"
        } else {
            "_"
        };
        let mut n = 2;
        while self.taken.contains(&candidate) || is_temporary(&candidate) {
            candidate = format!("{base}{separator}{n}");
            n += 1;
        }
        self.taken.insert(candidate.clone());
        candidate
    }
}

/// Whether `s` has the shape of a CSE temporary (`t_17`) or a cached parameter-only value
/// (`d_3`).
fn is_temporary(s: &str) -> bool {
    ["t_", "d_"].iter().any(|prefix| {
        s.strip_prefix(prefix)
            .is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
    })
}

/// A valid identifier resembling `name`: ASCII letters, digits and `_` are kept, Greek letters
/// spelled out, every other run of characters becomes one `_`; a leading digit gets an `n`
/// prefix, keywords get a trailing `_`, and an empty result becomes `x`.
pub(crate) fn sanitize(name: &str) -> String {
    let mut out = String::new();
    for c in name.chars() {
        if c.is_ascii_alphanumeric() || c == '_' {
            out.push(c);
        } else if let Some((_, word)) = GREEK.iter().find(|(g, _)| *g == c) {
            if out
                .chars()
                .last()
                .is_some_and(|l| l.is_ascii_alphanumeric())
            {
                out.push('_');
            }
            out.push_str(word);
        } else if !out.ends_with('_') {
            out.push('_');
        }
    }
    let trimmed = out.trim_matches('_');
    let mut out = if trimmed.is_empty() {
        "x".to_owned()
    } else {
        trimmed.to_owned()
    };
    if out.starts_with(|c: char| c.is_ascii_digit()) {
        out.insert(0, 'n');
    }
    if KEYWORDS.contains(&out.as_str()) || out == "Self" {
        out.push('_');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sanitizes_odd_names() {
        assert_eq!(sanitize("J_R"), "J_R");
        assert_eq!(sanitize("der(theta)"), "der_theta");
        assert_eq!(sanitize("der(der(x))"), "der_der_x");
        assert_eq!(sanitize("θ"), "theta");
        assert_eq!(sanitize("kθ"), "k_theta");
        assert_eq!(sanitize("type"), "type_");
        assert_eq!(sanitize("self"), "self_");
        assert_eq!(sanitize("Self"), "Self_");
        assert_eq!(sanitize("2nd"), "n2nd");
        assert_eq!(sanitize("a-b.c"), "a_b_c");
        assert_eq!(sanitize("€"), "x");
        assert_eq!(sanitize("_"), "x");
    }

    #[test]
    fn resolves_collisions_and_reserved_names() {
        let mut namer = Namer::with_reserved(&["t", "y"]);
        assert_eq!(namer.fresh("t"), "t_v2");
        assert_eq!(namer.fresh("y"), "y_2");
        assert_eq!(namer.fresh("a.b"), "a_b");
        assert_eq!(namer.fresh("a(b)"), "a_b_2");
        assert_eq!(namer.fresh("t_17"), "t_17_2");
        assert_eq!(namer.fresh("d_3"), "d_3_2");
        assert_eq!(namer.fresh("d"), "d");
        assert_eq!(namer.fresh("d"), "d_v2");
        assert_eq!(namer.fresh("x"), "x");
    }
}
