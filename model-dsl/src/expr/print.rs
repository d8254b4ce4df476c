//! Printing expressions: in the model language's own syntax (re-parseable, minimal
//! parentheses) and as LaTeX.
//!
//! This module owns the presentation of the canonical form: products are shown as quotients
//! (negative numeric powers go to the denominator), sums show negative terms as subtraction, a
//! product's minus sign goes into a mostly negative sum factor (`k*(x0 - x)` for
//! `-k*(x - x0)`), and `x^(1/2)` is shown as `sqrt(x)`.
//! It knows the model language's expression grammar (`+ -` lowest, then `* /`, then unary `-`,
//! then `^`, right-associative, `-x^2` = `-(x^2)`), but not its parser.

use std::fmt::{self, Write};

use super::number::{Num, Rational};
use super::{ExprId, ExprPool, Func, Node};

/// Binding strength of the outermost operator of a printed expression.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Prec {
    Add,
    Mul,
    Neg,
    Pow,
    Atom,
}

/// One factor of a printed quotient.
#[derive(Clone, Copy, Debug)]
enum Factor {
    Expr(ExprId),
    /// `base^exponent` with a positive numeric exponent (a denominator's `x^(-2)` as `x^2`).
    Power(ExprId, Num),
}

/// A product, a number or a negative power, arranged for printing as `±num/den`.
#[derive(Debug)]
struct Quotient {
    negative: bool,
    /// The absolute value of the numeric coefficient's numerator part, when shown.
    num_coeff: Option<Num>,
    /// The coefficient's denominator, when not 1.
    den_coeff: Option<i64>,
    num: Vec<Factor>,
    den: Vec<Factor>,
    /// A sum factor of the numerator printed with its terms' signs flipped, which absorbs the
    /// quotient's minus sign: `(b - a)*k` rather than `-(a - b)*k` (see `absorb_sign`).
    negated: Option<ExprId>,
}

impl Quotient {
    fn n_num(&self) -> usize {
        self.num.len() + usize::from(self.num_coeff.is_some())
    }
    fn n_den(&self) -> usize {
        self.den.len() + usize::from(self.den_coeff.is_some())
    }
}

fn is_half(n: Num) -> bool {
    n == Num::Rat(Rational::new(1, 2).expect("1/2 is a rational"))
}

impl ExprPool {
    /// `e` arranged as `±num/den` if it is a number, a product or a negative numeric power.
    fn quotient(&self, e: ExprId) -> Option<Quotient> {
        let mut q = Quotient {
            negative: false,
            num_coeff: None,
            den_coeff: None,
            num: Vec::new(),
            den: Vec::new(),
            negated: None,
        };
        let set_coeff = |q: &mut Quotient, c: Num| {
            q.negative = c.is_negative();
            match c.abs() {
                Num::Rat(r) => {
                    if r.num() != 1 {
                        q.num_coeff = Some(Num::Rat(Rational::integer(r.num()).expect("fits")));
                    }
                    if r.den() != 1 {
                        q.den_coeff = Some(r.den());
                    }
                }
                f @ Num::Float(_) => q.num_coeff = Some(f),
            }
        };
        let push_factor = |q: &mut Quotient, f: ExprId| match self.node(f) {
            Node::Pow(base, exponent) if !self.unfolded_number_power(*base, *exponent) => {
                match self.as_num(*exponent) {
                    Some(n) if n.is_negative() => q.den.push(Factor::Power(*base, n.neg())),
                    _ => q.num.push(Factor::Expr(f)),
                }
            }
            _ => q.num.push(Factor::Expr(f)),
        };
        match self.node(e) {
            Node::Rational(_) | Node::Float(_) => {
                let c = self.as_num(e).expect("a number");
                set_coeff(&mut q, c);
                if q.num_coeff.is_none() {
                    q.num_coeff = Some(Num::ONE);
                }
            }
            Node::Mul(factors) => {
                let mut rest = &factors[..];
                if let Some(c) = self.as_num(factors[0]) {
                    set_coeff(&mut q, c);
                    rest = &factors[1..];
                }
                for &f in rest {
                    push_factor(&mut q, f);
                }
            }
            Node::Pow(base, exponent)
                if !self.unfolded_number_power(*base, *exponent)
                    && self.as_num(*exponent).is_some_and(Num::is_negative) =>
            {
                push_factor(&mut q, e);
            }
            _ => return None,
        }
        if q.num.is_empty() && q.num_coeff.is_none() {
            q.num_coeff = Some(Num::ONE);
        }
        self.absorb_sign(&mut q);
        Some(q)
    }

    /// Whether `base^exponent` is a power of a number that the constructors could not fold:
    /// `0^-2` (no value) or `(1/8)^-343` (overflows). Such a power stays in the numerator as
    /// written, because in a denominator it would read back folded differently: `1/0^2` as
    /// `0^-1`, `1/(1/8)^343` as the inverse of a subnormal float.
    /// (Other negative powers of numbers, such as `2^(-1/2)`, still print as `1/sqrt(2)`.)
    fn unfolded_number_power(&self, base: ExprId, exponent: ExprId) -> bool {
        self.is_zero(base)
            || (self.as_num(base).is_some()
                && self.as_num(exponent).and_then(Num::as_integer).is_some())
    }

    /// The canonical form keeps a sum factor's first term positive (see `sum_content`), so a
    /// minus sign often sits outside a sum whose terms are mostly negative:
    /// `-(der(theta) - omega_ref)*K_p`. When at least half of a numerator sum's terms are
    /// negative, printing that sum negated drops the outer minus without adding signs:
    /// `(omega_ref - der(theta))*K_p`. A lone sum (`-(x - y)`) keeps its minus, so that a
    /// quotient never prints as a bare sum.
    fn absorb_sign(&self, q: &mut Quotient) {
        if !q.negative || q.n_num() < 2 {
            return;
        }
        let mostly_negative = |e: ExprId| match self.node(e) {
            Node::Add(terms) => {
                let negatives = terms
                    .iter()
                    .filter(|&&t| self.has_negative_coefficient(t))
                    .count();
                2 * negatives >= terms.len()
            }
            _ => false,
        };
        q.negated = q.num.iter().find_map(|f| match *f {
            Factor::Expr(e) if mostly_negative(e) => Some(e),
            _ => None,
        });
        if q.negated.is_some() {
            q.negative = false;
        }
    }

    /// Whether `e` is a negative number or a product with a negative coefficient: the sign a
    /// term prints with, before any absorption (a cheap test, so that deciding an absorption
    /// does not recurse into the terms).
    fn has_negative_coefficient(&self, e: ExprId) -> bool {
        match self.node(e) {
            Node::Rational(_) | Node::Float(_) => self.as_num(e).is_some_and(Num::is_negative),
            Node::Mul(factors) => self.as_num(factors[0]).is_some_and(Num::is_negative),
            _ => false,
        }
    }

    /// Whether a term of a sum prints with a minus sign.
    fn is_negative_term(&self, t: ExprId) -> bool {
        self.quotient(t).is_some_and(|q| q.negative)
    }

    /// The order in which a sum's terms (negated when `negate`) are printed: the canonical
    /// order, except that a sum starting with a negative term starts with its first positive
    /// term instead (`1 - z`, not `-z + 1`); re-parsing sorts the terms back into canonical
    /// order.
    fn print_order(&self, terms: &[ExprId], negate: bool) -> Vec<ExprId> {
        let negative = |t: ExprId| self.is_negative_term(t) != negate;
        let mut order = terms.to_vec();
        if negative(order[0])
            && let Some(first_positive) = order.iter().position(|&t| !negative(t))
        {
            let t = order.remove(first_positive);
            order.insert(0, t);
        }
        order
    }

    fn prec(&self, e: ExprId) -> Prec {
        if let Some(q) = self.quotient(e) {
            return if q.n_num() > 1 || q.n_den() > 0 {
                Prec::Mul
            } else if q.negative {
                Prec::Neg
            } else {
                match q.num.first() {
                    Some(&Factor::Expr(f)) => self.prec(f),
                    _ => Prec::Atom,
                }
            };
        }
        match self.node(e) {
            Node::Add(_) => Prec::Add,
            Node::Pow(_, exponent) if self.as_num(*exponent).is_some_and(is_half) => Prec::Atom,
            Node::Pow(_, _) => Prec::Pow,
            _ => Prec::Atom,
        }
    }

    /// `e` in the model language's syntax; parsing the text gives back `e`.
    pub fn display(&self, e: ExprId) -> impl fmt::Display + '_ {
        Text { pool: self, e }
    }

    fn write_text(&self, out: &mut dyn Write, e: ExprId, min: Prec) -> fmt::Result {
        if self.prec(e) < min {
            out.write_char('(')?;
            self.write_text(out, e, Prec::Add)?;
            return out.write_char(')');
        }
        if let Some(q) = self.quotient(e) {
            return self.write_quotient_text(out, &q);
        }
        match self.node(e) {
            Node::Sym(s) => out.write_str(self.symbol_name(*s)),
            Node::Pi => out.write_str("pi"),
            Node::Add(terms) => self.write_sum_text(out, terms, false),
            Node::Pow(base, exponent) => {
                self.write_power_text(out, *base, Exponent::Expr(*exponent))
            }
            Node::Call(f, args) => {
                write!(out, "{}(", f.name())?;
                for (i, &a) in args.iter().enumerate() {
                    if i > 0 {
                        out.write_str(", ")?;
                    }
                    self.write_text(out, a, Prec::Add)?;
                }
                out.write_char(')')
            }
            Node::Rational(_) | Node::Float(_) | Node::Mul(_) => {
                unreachable!("numbers and products are quotients")
            }
        }
    }

    /// The terms of a sum, each negated when `negate`, joined by ` + ` and ` - `.
    fn write_sum_text(&self, out: &mut dyn Write, terms: &[ExprId], negate: bool) -> fmt::Result {
        for (i, t) in self.print_order(terms, negate).into_iter().enumerate() {
            let negative = self.is_negative_term(t) != negate;
            if i > 0 {
                out.write_str(if negative { " - " } else { " + " })?;
            } else if negative {
                out.write_char('-')?;
            }
            match self.quotient(t) {
                Some(mut q) => {
                    q.negative = false;
                    self.write_quotient_text(out, &q)?;
                }
                None => self.write_text(out, t, if negative { Prec::Neg } else { Prec::Mul })?,
            }
        }
        Ok(())
    }

    fn write_power_text(
        &self,
        out: &mut dyn Write,
        base: ExprId,
        exponent: Exponent,
    ) -> fmt::Result {
        let n = match exponent {
            Exponent::Num(n) => Some(n),
            Exponent::Expr(x) => self.as_num(x),
        };
        if n.is_some_and(is_half) {
            out.write_str("sqrt(")?;
            self.write_text(out, base, Prec::Add)?;
            return out.write_char(')');
        }
        if n.is_some_and(Num::is_one) {
            return self.write_text(out, base, Prec::Neg);
        }
        self.write_text(out, base, Prec::Atom)?;
        out.write_char('^')?;
        match exponent {
            Exponent::Expr(x) => self.write_text(out, x, Prec::Pow),
            Exponent::Num(n @ Num::Rat(r)) if !r.is_integer() => write!(out, "({})", NumText(n)),
            Exponent::Num(n) => write!(out, "{}", NumText(n)),
        }
    }

    fn write_quotient_text(&self, out: &mut dyn Write, q: &Quotient) -> fmt::Result {
        if q.negative {
            out.write_char('-')?;
        }
        let mut first = true;
        if let Some(c) = q.num_coeff {
            write!(out, "{}", NumText(c))?;
            first = false;
        }
        for &f in &q.num {
            if !first {
                out.write_char('*')?;
            }
            first = false;
            match (f, q.negated) {
                (Factor::Expr(e), Some(n)) if e == n => {
                    let Node::Add(terms) = self.node(e) else {
                        unreachable!("only sums are negated")
                    };
                    out.write_char('(')?;
                    self.write_sum_text(out, terms, true)?;
                    out.write_char(')')?;
                }
                _ => self.write_factor_text(out, f)?,
            }
        }
        if q.n_den() == 0 {
            return Ok(());
        }
        out.write_char('/')?;
        let grouped = q.n_den() > 1;
        if grouped {
            out.write_char('(')?;
        }
        let mut first = true;
        if let Some(d) = q.den_coeff {
            write!(out, "{d}")?;
            first = false;
        }
        for &f in &q.den {
            if !first {
                out.write_char('*')?;
            }
            first = false;
            self.write_factor_text(out, f)?;
        }
        if grouped {
            out.write_char(')')?;
        }
        Ok(())
    }

    fn write_factor_text(&self, out: &mut dyn Write, f: Factor) -> fmt::Result {
        match f {
            Factor::Expr(e) => self.write_text(out, e, Prec::Neg),
            Factor::Power(base, n) => self.write_power_text(out, base, Exponent::Num(n)),
        }
    }

    /// `e` as LaTeX math, with symbols named by `name` (which returns LaTeX, e.g. `\theta`).
    pub fn latex(&self, e: ExprId, name: &dyn Fn(super::SymId) -> String) -> String {
        let mut out = String::new();
        self.write_latex(&mut out, e, Prec::Add, name);
        out
    }

    fn write_latex(
        &self,
        out: &mut String,
        e: ExprId,
        min: Prec,
        name: &dyn Fn(super::SymId) -> String,
    ) {
        if self.prec(e) < min {
            out.push_str("\\left(");
            self.write_latex(out, e, Prec::Add, name);
            out.push_str("\\right)");
            return;
        }
        if let Some(q) = self.quotient(e) {
            return self.write_quotient_latex(out, &q, name);
        }
        match self.node(e) {
            Node::Sym(s) => out.push_str(&name(*s)),
            Node::Pi => out.push_str("\\pi"),
            Node::Add(terms) => self.write_sum_latex(out, terms, false, name),
            Node::Pow(base, exponent) => {
                self.write_power_latex(out, *base, Exponent::Expr(*exponent), name)
            }
            Node::Call(f, args) => {
                let (open, close) = match f {
                    Func::Abs => ("\\left|", "\\right|"),
                    _ => ("\\left(", "\\right)"),
                };
                // LaTeX's own operator names, which for the other functions are the
                // language's names.
                let command = match f {
                    Func::Abs => String::new(),
                    Func::Sign => "\\operatorname{sign}".to_string(),
                    Func::Step => "\\operatorname{step}".to_string(),
                    Func::Atan => "\\arctan".to_string(),
                    Func::Asin => "\\arcsin".to_string(),
                    Func::Acos => "\\arccos".to_string(),
                    Func::Atan2 => "\\operatorname{atan2}".to_string(),
                    Func::Sin
                    | Func::Cos
                    | Func::Tan
                    | Func::Tanh
                    | Func::Exp
                    | Func::Ln
                    | Func::Min
                    | Func::Max
                    | Func::Sinh
                    | Func::Cosh => format!("\\{}", f.name()),
                };
                out.push_str(&command);
                out.push_str(open);
                for (i, &a) in args.iter().enumerate() {
                    if i > 0 {
                        out.push_str(", ");
                    }
                    self.write_latex(out, a, Prec::Add, name);
                }
                out.push_str(close);
            }
            Node::Rational(_) | Node::Float(_) | Node::Mul(_) => {
                unreachable!("numbers and products are quotients")
            }
        }
    }

    /// The LaTeX of a sum's terms, each negated when `negate`.
    fn write_sum_latex(
        &self,
        out: &mut String,
        terms: &[ExprId],
        negate: bool,
        name: &dyn Fn(super::SymId) -> String,
    ) {
        for (i, t) in self.print_order(terms, negate).into_iter().enumerate() {
            let negative = self.is_negative_term(t) != negate;
            if i > 0 {
                out.push_str(if negative { " - " } else { " + " });
            } else if negative {
                out.push('-');
            }
            match self.quotient(t) {
                Some(mut q) => {
                    q.negative = false;
                    self.write_quotient_latex(out, &q, name);
                }
                None => {
                    let min = if negative { Prec::Neg } else { Prec::Mul };
                    self.write_latex(out, t, min, name);
                }
            }
        }
    }

    fn write_power_latex(
        &self,
        out: &mut String,
        base: ExprId,
        exponent: Exponent,
        name: &dyn Fn(super::SymId) -> String,
    ) {
        let n = match exponent {
            Exponent::Num(n) => Some(n),
            Exponent::Expr(x) => self.as_num(x),
        };
        if n.is_some_and(is_half) {
            out.push_str("\\sqrt{");
            self.write_latex(out, base, Prec::Add, name);
            out.push('}');
            return;
        }
        if n.is_some_and(Num::is_one) {
            return self.write_latex(out, base, Prec::Neg, name);
        }
        self.write_latex(out, base, Prec::Atom, name);
        out.push_str("^{");
        match exponent {
            Exponent::Expr(x) => self.write_latex(out, x, Prec::Add, name),
            Exponent::Num(n) => push_num_latex(out, n),
        }
        out.push('}');
    }

    fn write_quotient_latex(
        &self,
        out: &mut String,
        q: &Quotient,
        name: &dyn Fn(super::SymId) -> String,
    ) {
        if q.negative {
            out.push('-');
        }
        let has_den = q.n_den() > 0;
        if has_den {
            out.push_str("\\frac{");
        }
        let mut items = Vec::new();
        if let Some(c) = q.num_coeff {
            let mut s = String::new();
            push_num_latex(&mut s, c);
            items.push(s);
        }
        for &f in &q.num {
            match (f, q.negated) {
                (Factor::Expr(e), Some(n)) if e == n => {
                    let Node::Add(terms) = self.node(e) else {
                        unreachable!("only sums are negated")
                    };
                    let mut s = String::from("\\left(");
                    self.write_sum_latex(&mut s, terms, true, name);
                    s.push_str("\\right)");
                    items.push(s);
                }
                _ => items.push(self.factor_latex(f, name)),
            }
        }
        push_juxtaposed(out, &items);
        if has_den {
            out.push_str("}{");
            let mut items = Vec::new();
            if let Some(d) = q.den_coeff {
                items.push(d.to_string());
            }
            for &f in &q.den {
                items.push(self.factor_latex(f, name));
            }
            push_juxtaposed(out, &items);
            out.push('}');
        }
    }

    fn factor_latex(&self, f: Factor, name: &dyn Fn(super::SymId) -> String) -> String {
        let mut s = String::new();
        match f {
            Factor::Expr(e) => self.write_latex(&mut s, e, Prec::Neg, name),
            Factor::Power(base, n) => self.write_power_latex(&mut s, base, Exponent::Num(n), name),
        }
        s
    }
}

/// Joins factors by juxtaposition, with `\cdot` where a factor starts with a digit (so that
/// `2 \cdot 3^{x}` does not read as 23).
fn push_juxtaposed(out: &mut String, items: &[String]) {
    for (i, item) in items.iter().enumerate() {
        if i > 0 {
            if item.starts_with(|c: char| c.is_ascii_digit()) {
                out.push_str(" \\cdot ");
            } else {
                out.push(' ');
            }
        }
        out.push_str(item);
    }
}

/// A number in LaTeX: rationals as `\frac`, floats in scientific notation as `1.3 \cdot 10^{-5}`.
fn push_num_latex(out: &mut String, n: Num) {
    match n {
        Num::Rat(r) if r.is_integer() => out.push_str(&r.num().to_string()),
        Num::Rat(r) => {
            let sign = if r.is_negative() { "-" } else { "" };
            out.push_str(&format!("{sign}\\frac{{{}}}{{{}}}", r.num().abs(), r.den()));
        }
        Num::Float(x) => {
            let text = format!("{x:?}");
            match text.split_once('e') {
                Some((mantissa, exponent)) => {
                    out.push_str(&format!("{mantissa} \\cdot 10^{{{exponent}}}"));
                }
                None => out.push_str(&text),
            }
        }
    }
}

#[derive(Clone, Copy)]
enum Exponent {
    Expr(ExprId),
    Num(Num),
}

/// A number in the model language: integers, `p/q`, floats in Rust's shortest round-trip form.
struct NumText(Num);

impl fmt::Display for NumText {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Num::Rat(r) => write!(f, "{r}"),
            Num::Float(x) => write!(f, "{x:?}"),
        }
    }
}

struct Text<'a> {
    pool: &'a ExprPool,
    e: ExprId,
}

impl fmt::Display for Text<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.pool.write_text(f, self.e, Prec::Add)
    }
}
