//! Printing the derived equations the way papers write them.
//!
//! Each Lagrange–Maxwell equation is shown as Σ (coefficient)·(rate) + (remaining terms) =
//! (generalised force or source voltage): the coefficients of every acceleration and current
//! rate are collected, which is exactly a row of the mass/inductance matrix. Plain text uses the
//! model language's expression syntax (so an equation can be pasted back into a model file);
//! LaTeX uses dots for time derivatives and Greek letters for their spelled-out names.
//!
//! Every printed expression is first simplified for reading by `ExprPool::tidy` (in a copy
//! of the system's pool, with the parameters as the symbols that may be factored out), and
//! long ones are broken into lines: text continuation lines start with the binary operator
//! (which the language reads as a continuation), LaTeX continues on further `align*` rows.
//! The simplified text reads back to an expression numerically equal to the derived one;
//! the numeric paths (codegen, the interpreter) never see it.

use std::collections::BTreeSet;
use std::fmt::Write as _;

use crate::expr::{ExprId, ExprPool, SymId, wrap_latex, wrap_text};
use crate::mechanics::system::{EquationKind, System};

/// The column width that printed equations are broken at.
pub const WIDTH: usize = 100;

/// Up to how many states the header of [`equations_text`] names them all.
const STATES_LISTED: usize = 24;

/// The rendered width that LaTeX equations are broken at.
const LATEX_WIDTH: usize = 100;

/// A system's expressions simplified for display (see `ExprPool::tidy`), in a copy of its
/// pool, so that printing never changes the system.
pub struct Tidied {
    pool: ExprPool,
    map: std::collections::BTreeMap<ExprId, ExprId>,
}

impl Tidied {
    /// `roots` of `system` simplified, with the system's parameters as the symbols that may be
    /// factored out of sums.
    pub fn new(system: &System, roots: &[ExprId]) -> Tidied {
        let mut pool = system.pool.clone();
        let params: BTreeSet<SymId> = system.params.iter().map(|p| p.sym).collect();
        let tidied = pool.tidy_all(roots, &|s| params.contains(&s));
        Tidied {
            pool,
            map: roots.iter().copied().zip(tidied).collect(),
        }
    }

    /// The pool holding the simplified expressions.
    pub fn pool(&self) -> &ExprPool {
        &self.pool
    }

    /// The simplified form of `e` (one of the roots), in [`pool`](Self::pool).
    pub fn get(&self, e: ExprId) -> ExprId {
        self.map.get(&e).copied().unwrap_or(e)
    }

    /// The simplified `e` as model-language text on one line.
    pub fn text(&self, e: ExprId) -> String {
        self.pool.display(self.get(e)).to_string()
    }
}

/// `e` simplified and printed in the model language, broken into lines of at most [`WIDTH`]
/// columns: the text starts at column `start` and continuation lines are indented by
/// `indent`. Reading the text back gives an expression numerically equal to `e`.
pub fn expr_text(system: &System, e: ExprId, start: usize, indent: usize) -> String {
    let tidied = Tidied::new(system, &[e]);
    wrap_text(&tidied.text(e), start, indent, WIDTH)
}

/// Every expression the equation printers show.
fn printed_roots(system: &System) -> Vec<ExprId> {
    let mut roots = Vec::new();
    for eq in &system.equations {
        match eq.kind {
            EquationKind::Kinematic => {}
            EquationKind::Motion | EquationKind::Modal | EquationKind::Voltage => {
                roots.extend(eq.rates.iter().map(|&(_, c)| c));
                roots.push(eq.rest);
                roots.push(eq.source);
            }
            EquationKind::User | EquationKind::Work => roots.push(eq.residual),
        }
    }
    roots
}

/// The equations of a system as plain text, grouped by kind, simplified for reading and
/// broken into lines of at most [`WIDTH`] columns.
pub fn equations_text(system: &System) -> String {
    let tidied = Tidied::new(system, &printed_roots(system));
    let pool = tidied.pool();
    let mut out = String::new();
    let _ = writeln!(out, "model {}", system.name);
    if let Some(d) = &system.description {
        let _ = writeln!(out, "  {d}");
    }
    let names: Vec<&str> = system.states.iter().map(|s| s.name.as_str()).collect();
    // A large model (a family of thousands of coordinates) shows the first and last states;
    // `lmc states` and the results' columns list them all.
    let listed = if names.len() > STATES_LISTED {
        format!(
            "{}, …, {}",
            names[..STATES_LISTED - 4].join(", "),
            names[names.len() - 3..].join(", ")
        )
    } else {
        names.join(", ")
    };
    let _ = writeln!(out, "states ({}): {listed}", names.len());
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
                    let term = coefficient_times(pool, tidied.get(coef), &rate);
                    let _ = writeln!(out, "    {}", continued(&term, first));
                    first = false;
                }
                let rest = tidied.get(eq.rest);
                if !pool.is_zero(rest) {
                    let rest = pool.display(rest).to_string();
                    let _ = writeln!(out, "    {}", continued(&rest, first));
                }
                let source = wrap_text(&tidied.text(eq.source), 6, 6, WIDTH);
                let _ = writeln!(out, "    = {source}");
            }
            EquationKind::User | EquationKind::Work => {
                let _ = writeln!(out, "\n{}:", eq.name);
                let residual = wrap_text(&tidied.text(eq.residual), 8, 4, WIDTH);
                let _ = writeln!(out, "    0 = {residual}");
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

/// The equations of a system as a LaTeX `align*` environment, simplified for reading; a long
/// equation continues on further rows (`\\`), each starting at the alignment point.
pub fn equations_latex(system: &System) -> String {
    let tidied = Tidied::new(system, &printed_roots(system));
    let pool = tidied.pool();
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
                    lhs.push(latex_coefficient_times(
                        pool,
                        tidied.get(coef),
                        &rate,
                        &name,
                    ));
                }
                let rest = tidied.get(eq.rest);
                if !pool.is_zero(rest) {
                    lhs.push(pool.latex(rest, &name));
                }
                let lhs = join_latex_terms(&lhs);
                let rhs = pool.latex(tidied.get(eq.source), &name);
                lines.push(format!("  % {}\n  {}", eq.name, latex_row(&lhs, &rhs)));
            }
            EquationKind::User | EquationKind::Work => {
                let rhs = pool.latex(tidied.get(eq.residual), &name);
                lines.push(format!("  % {}\n  {}", eq.name, latex_row("0", &rhs)));
            }
        }
    }
    out.push_str(&lines.join(" \\\\\n"));
    out.push_str("\n\\end{align*}\n");
    out
}

/// One equation `lhs = rhs` as rows of an `align*`: on one row when it fits, otherwise the
/// left side's first part on the first row and every further part, then `= rhs`, on rows of
/// their own at the alignment point.
fn latex_row(lhs: &str, rhs: &str) -> String {
    let one_row = format!("{lhs} &= {rhs}");
    if crate::expr::rendered_width(&one_row) <= LATEX_WIDTH {
        return one_row;
    }
    let lhs_lines = wrap_latex(lhs, LATEX_WIDTH);
    let rhs_lines = wrap_latex(rhs, LATEX_WIDTH);
    let mut rows: Vec<String> = Vec::new();
    if lhs_lines.len() == 1 {
        rows.push(format!("{lhs} &= {}", rhs_lines[0]));
    } else {
        rows.push(lhs_lines[0].clone());
        for l in &lhs_lines[1..] {
            rows.push(format!("&\\quad {l}"));
        }
        rows.push(format!("&= {}", rhs_lines[0]));
    }
    for l in &rhs_lines[1..] {
        rows.push(format!("&\\quad {l}"));
    }
    rows.join(" \\\\\n  ")
}

/// A term on a continuation line: `+ a` or `- a` (the first line is indented instead), broken
/// into lines of at most [`WIDTH`] columns, continuing at the same indent.
fn continued(term: &str, first: bool) -> String {
    let line = match (first, term.strip_prefix('-')) {
        (true, _) => format!("  {term}"),
        (false, Some(rest)) => format!("- {rest}"),
        (false, None) => format!("+ {term}"),
    };
    wrap_text(&line, 4, 4, WIDTH)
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
