//! Printing the derived equations the way papers write them.
//!
//! Each Lagrange–Maxwell equation is shown as Σ (coefficient)·(rate) + (remaining terms) =
//! (generalised force or source voltage): the coefficients of every acceleration and current
//! rate are collected, which is exactly a row of the mass/inductance matrix. Plain text uses the
//! model language's expression syntax (so an equation can be pasted back into a model file);
//! LaTeX uses dots for time derivatives and Greek letters for their spelled-out names.

use std::fmt::Write as _;

use crate::expr::{ExprId, ExprPool, SymId};
use crate::mechanics::system::{EquationKind, System};

/// The equations of a system as plain text, grouped by kind.
pub fn equations_text(system: &System) -> String {
    let pool = &system.pool;
    let mut out = String::new();
    let _ = writeln!(out, "model {}", system.name);
    if let Some(d) = &system.description {
        let _ = writeln!(out, "  {d}");
    }
    let names: Vec<&str> = system.states.iter().map(|s| s.name.as_str()).collect();
    let _ = writeln!(out, "states ({}): {}", names.len(), names.join(", "));
    let _ = writeln!(
        out,
        "(der(x) of a coordinate x is its velocity state; der(der(x)) its rate)"
    );
    for eq in &system.equations {
        match eq.kind {
            EquationKind::Kinematic => {}
            EquationKind::Motion | EquationKind::Modal | EquationKind::Voltage => {
                let _ = writeln!(out, "\n{}:", eq.name);
                let mut first = true;
                for &(state, coef) in &eq.rates {
                    let rate = format!("der({})", system.states[state].name);
                    let term = coefficient_times(pool, coef, &rate);
                    let _ = writeln!(out, "    {}", continued(&term, first));
                    first = false;
                }
                if !pool.is_zero(eq.rest) {
                    let rest = pool.display(eq.rest).to_string();
                    let _ = writeln!(out, "    {}", continued(&rest, first));
                }
                let _ = writeln!(out, "    = {}", pool.display(eq.source));
            }
            EquationKind::User | EquationKind::Work => {
                let _ = writeln!(out, "\n{}:", eq.name);
                let _ = writeln!(out, "    0 = {}", pool.display(eq.residual));
            }
        }
    }
    for event in &system.events {
        let _ = writeln!(out, "\nevent {}:", event.name);
        for &(state, value) in &event.resets {
            let _ = writeln!(
                out,
                "    reinit {} = {}",
                system.states[state].name,
                pool.display(value)
            );
        }
    }
    out
}

/// The equations of a system as a LaTeX `align*` environment.
pub fn equations_latex(system: &System) -> String {
    let pool = &system.pool;
    let name = |s: SymId| latex_name(pool.symbol_name(s));
    let mut out = String::from("\\begin{align*}\n");
    let mut lines = Vec::new();
    for eq in &system.equations {
        match eq.kind {
            EquationKind::Kinematic => {}
            EquationKind::Motion | EquationKind::Modal | EquationKind::Voltage => {
                let mut lhs = Vec::new();
                for &(state, coef) in &eq.rates {
                    let rate = latex_name(&format!("der({})", system.states[state].name));
                    lhs.push(latex_coefficient_times(pool, coef, &rate, &name));
                }
                if !pool.is_zero(eq.rest) {
                    lhs.push(pool.latex(eq.rest, &name));
                }
                let lhs = join_latex_terms(&lhs);
                lines.push(format!(
                    "  % {}\n  {lhs} &= {}",
                    eq.name,
                    pool.latex(eq.source, &name)
                ));
            }
            EquationKind::User | EquationKind::Work => {
                lines.push(format!(
                    "  % {}\n  0 &= {}",
                    eq.name,
                    pool.latex(eq.residual, &name)
                ));
            }
        }
    }
    out.push_str(&lines.join(" \\\\\n"));
    out.push_str("\n\\end{align*}\n");
    out
}

/// A term on a continuation line: `+ a` or `- a` (the first line is indented instead).
fn continued(term: &str, first: bool) -> String {
    match (first, term.strip_prefix('-')) {
        (true, _) => format!("  {term}"),
        (false, Some(rest)) => format!("- {rest}"),
        (false, None) => format!("+ {term}"),
    }
}

fn coefficient_times(pool: &ExprPool, coef: ExprId, rate: &str) -> String {
    if pool
        .as_rational(coef)
        .is_some_and(|r| r.num() == 1 && r.den() == 1)
    {
        return rate.to_string();
    }
    if pool
        .as_rational(coef)
        .is_some_and(|r| r.num() == -1 && r.den() == 1)
    {
        return format!("-{rate}");
    }
    let text = pool.display(coef).to_string();
    match text.strip_prefix('-') {
        // A negative product prints as a subtraction: `- 4*m_e*der(der(w_2))`.
        Some(magnitude) if is_atomic(magnitude) => format!("-{magnitude}*{rate}"),
        _ if is_atomic(&text) => format!("{text}*{rate}"),
        _ => format!("({text})*{rate}"),
    }
}

fn latex_coefficient_times(
    pool: &ExprPool,
    coef: ExprId,
    rate: &str,
    name: &dyn Fn(SymId) -> String,
) -> String {
    if pool
        .as_rational(coef)
        .is_some_and(|r| r.num() == 1 && r.den() == 1)
    {
        return rate.to_string();
    }
    let text = pool.latex(coef, name);
    if matches!(pool.node(coef), crate::expr::Node::Add(_)) {
        format!("\\left({text}\\right) {rate}")
    } else {
        format!("{text} \\, {rate}")
    }
}

fn join_latex_terms(terms: &[String]) -> String {
    let mut out = String::new();
    for (i, t) in terms.iter().enumerate() {
        if i == 0 {
            out.push_str(t);
        } else if let Some(rest) = t.strip_prefix('-') {
            out.push_str(" - ");
            out.push_str(rest);
        } else {
            out.push_str(" + ");
            out.push_str(t);
        }
    }
    out
}

/// Whether a printed expression needs no parentheses as a factor.
fn is_atomic(text: &str) -> bool {
    let mut depth = 0i32;
    for (i, c) in text.char_indices() {
        match c {
            '(' => depth += 1,
            ')' => depth -= 1,
            '+' | '-' if depth == 0 && i > 0 => return false,
            '-' if depth == 0 && i == 0 => return false,
            _ => {}
        }
    }
    true
}

/// The LaTeX spelling of a model name: `der(der(theta))` → `\ddot{\theta}`, `psi_f` →
/// `\psi_{f}`, `U_ref` → `U_{\mathrm{ref}}`.
pub fn latex_name(name: &str) -> String {
    let mut dots = 0;
    let mut inner = name;
    while let Some(rest) = inner.strip_suffix('\'') {
        dots += 1;
        inner = rest;
    }
    while let Some(rest) = inner.strip_prefix("der(").and_then(|r| r.strip_suffix(')')) {
        dots += 1;
        inner = rest;
    }
    let (base, sub) = match inner.split_once('_') {
        Some((b, s)) => (b, Some(s)),
        None => (inner, None),
    };
    let base = greek(base).map(str::to_string).unwrap_or_else(|| {
        if base.chars().count() == 1 {
            base.to_string()
        } else {
            format!("\\mathrm{{{base}}}")
        }
    });
    let mut out = match dots {
        0 => base,
        1 => format!("\\dot{{{base}}}"),
        2 => format!("\\ddot{{{base}}}"),
        n => format!("{base}^{{({n})}}"),
    };
    if let Some(sub) = sub {
        let sub = sub.replace('_', ",");
        let sub = if sub.chars().count() > 1 && sub.chars().all(|c| c.is_alphabetic()) {
            greek(&sub)
                .map(str::to_string)
                .unwrap_or_else(|| format!("\\mathrm{{{sub}}}"))
        } else {
            greek(&sub).map(str::to_string).unwrap_or(sub)
        };
        let _ = write!(out, "_{{{sub}}}");
    }
    out
}

fn greek(name: &str) -> Option<&'static str> {
    const GREEK: [(&str, &str); 30] = [
        ("alpha", "\\alpha"),
        ("beta", "\\beta"),
        ("gamma", "\\gamma"),
        ("delta", "\\delta"),
        ("epsilon", "\\epsilon"),
        ("zeta", "\\zeta"),
        ("eta", "\\eta"),
        ("theta", "\\theta"),
        ("iota", "\\iota"),
        ("kappa", "\\kappa"),
        ("lambda", "\\lambda"),
        ("mu", "\\mu"),
        ("nu", "\\nu"),
        ("xi", "\\xi"),
        ("pi", "\\pi"),
        ("rho", "\\rho"),
        ("sigma", "\\sigma"),
        ("tau", "\\tau"),
        ("phi", "\\phi"),
        ("varphi", "\\varphi"),
        ("chi", "\\chi"),
        ("psi", "\\psi"),
        ("omega", "\\omega"),
        ("Gamma", "\\Gamma"),
        ("Delta", "\\Delta"),
        ("Theta", "\\Theta"),
        ("Phi", "\\Phi"),
        ("Psi", "\\Psi"),
        ("Omega", "\\Omega"),
        ("Sigma", "\\Sigma"),
    ];
    GREEK.iter().find(|(n, _)| *n == name).map(|(_, l)| *l)
}
