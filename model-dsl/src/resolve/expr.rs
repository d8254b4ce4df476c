//! Expression resolution: `ast::Expr` → [`RExpr`], names to indices and units inferred.
//!
//! An expression that contains an error resolves to `None`; the error is reported once, where
//! it is, and the enclosing expressions stay silent about it (no cascades).

use std::collections::BTreeSet;

use super::model::{BinOp, Builtin, RExpr, RExprKind};
use super::{Resolver, Symbol, suggest};
use crate::diagnostics::{Diagnostic, Span};
use crate::syntax::ast::{Expr, ExprKind};
use crate::units::{Rational, Unit};

/// Where an expression stands, which decides what it may contain.
#[derive(Clone, Copy, Debug)]
pub(super) struct Ctx {
    /// Inside `integral(..., x)` over this field.
    pub(super) integral: Option<usize>,
    /// Resolving the field term of `w(L)`: a bare field is fine here.
    pub(super) at_point: bool,
    /// Only constants allowed (parameters, numbers, constant lets); the text names the place,
    /// e.g. "an initial value".
    pub(super) constant: Option<&'static str>,
}

impl Ctx {
    pub(super) const TOP: Ctx = Ctx {
        integral: None,
        at_point: false,
        constant: None,
    };

    pub(super) fn constant(place: &'static str) -> Ctx {
        Ctx {
            integral: None,
            at_point: false,
            constant: Some(place),
        }
    }
}

/// What an expression depends on, following lets.
#[derive(Clone, Debug, Default)]
pub(super) struct Facts {
    /// Contains `der`.
    pub(super) der: bool,
    /// Contains an algebraic variable.
    pub(super) algebraic: bool,
    /// Depends on time: a coordinate, state, algebraic, field or `t`.
    pub(super) dynamic: bool,
    pub(super) coords: BTreeSet<usize>,
    pub(super) fields: BTreeSet<usize>,
    pub(super) states: BTreeSet<usize>,
    pub(super) algebraics: BTreeSet<usize>,
    /// The states under a `der`.
    pub(super) der_states: BTreeSet<usize>,
}

impl Facts {
    pub(super) fn merge(&mut self, other: &Facts) {
        self.der |= other.der;
        self.algebraic |= other.algebraic;
        self.dynamic |= other.dynamic;
        self.coords.extend(other.coords.iter().copied());
        self.fields.extend(other.fields.iter().copied());
        self.states.extend(other.states.iter().copied());
        self.algebraics.extend(other.algebraics.iter().copied());
        self.der_states.extend(other.der_states.iter().copied());
    }
}

pub(super) fn node(kind: RExprKind, span: Span, unit: Unit) -> RExpr {
    RExpr { kind, span, unit }
}

/// The built-in names that are not functions.
pub(super) const BUILTIN_NAMES: &[&str] = &["t", "pi", "der", "dx", "sum"];

/// The exact value of a constant exponent written with literals, or `None`.
fn constant_rational(e: &RExpr) -> Option<Rational> {
    match &e.kind {
        RExprKind::Num(_, text) => Rational::from_decimal(text),
        RExprKind::Neg(inner) => constant_rational(inner).map(|r| -r),
        RExprKind::Binary(BinOp::Div, a, b) => {
            constant_rational(a)?.checked_div(constant_rational(b)?)
        }
        RExprKind::Binary(BinOp::Mul, a, b) => {
            constant_rational(a)?.checked_mul(constant_rational(b)?)
        }
        RExprKind::Binary(BinOp::Add, a, b) => {
            constant_rational(a)?.checked_add(constant_rational(b)?)
        }
        RExprKind::Binary(BinOp::Sub, a, b) => {
            constant_rational(a)?.checked_sub(constant_rational(b)?)
        }
        _ => None,
    }
}

/// Whether `e` is a field term: the field, or `der`/`dx` of a field term.
pub(super) fn is_field_term(e: &RExpr) -> bool {
    match &e.kind {
        RExprKind::Field(_) => true,
        RExprKind::Der(inner) | RExprKind::Dx(inner, _) => is_field_term(inner),
        _ => false,
    }
}

/// Whether `e` depends on the position x: a field term or the space variable (a field at a
/// point does not).
fn depends_on_x(e: &RExpr) -> bool {
    match &e.kind {
        RExprKind::Field(_) | RExprKind::SpaceVar(_) => true,
        RExprKind::At(..) => false,
        _ => e.children().into_iter().any(depends_on_x),
    }
}

/// Checks that an integrand is polynomial in the field terms and x; returns the offending
/// sub-expression's span and what is wrong with it.
pub(super) fn check_polynomial(e: &RExpr) -> Result<(), (Span, String)> {
    match &e.kind {
        _ if !depends_on_x(e) => Ok(()),
        RExprKind::Field(_) | RExprKind::SpaceVar(_) => Ok(()),
        RExprKind::Der(_) | RExprKind::Dx(..) if is_field_term(e) => Ok(()),
        RExprKind::Neg(a) => check_polynomial(a),
        RExprKind::Binary(BinOp::Add | BinOp::Sub | BinOp::Mul, a, b) => {
            check_polynomial(a)?;
            check_polynomial(b)
        }
        RExprKind::Binary(BinOp::Div, a, b) => {
            if depends_on_x(b) {
                return Err((
                    b.span,
                    "a division by an expression of the field or `x`".into(),
                ));
            }
            check_polynomial(a)
        }
        RExprKind::Binary(BinOp::Pow, a, b) => {
            if depends_on_x(b) {
                return Err((
                    b.span,
                    "an exponent that depends on the field or `x`".into(),
                ));
            }
            match constant_rational(b) {
                Some(k) if k.den() == 1 && k.num() >= 0 => check_polynomial(a),
                _ => Err((
                    e.span,
                    "a power of the field or `x` that is not a whole number".into(),
                )),
            }
        }
        RExprKind::Call(builtin, _) => Err((
            e.span,
            format!("`{}` of an expression of the field or `x`", builtin.name()),
        )),
        _ => Err((e.span, "a term that is not polynomial".into())),
    }
}

impl Resolver {
    /// What `e` depends on, following lets through their recorded facts.
    pub(super) fn facts(&self, e: &RExpr) -> Facts {
        let mut facts = Facts::default();
        self.collect_facts(e, &mut facts);
        facts
    }

    fn collect_facts(&self, e: &RExpr, facts: &mut Facts) {
        match &e.kind {
            RExprKind::Let(i) => {
                if let Some(f) = self.let_facts.get(*i).and_then(Option::as_ref) {
                    facts.merge(f);
                }
            }
            RExprKind::Coord(i) => {
                facts.dynamic = true;
                facts.coords.insert(*i);
            }
            RExprKind::State(i) => {
                facts.dynamic = true;
                facts.states.insert(*i);
            }
            RExprKind::Time => facts.dynamic = true,
            RExprKind::Algebraic(i) => {
                facts.dynamic = true;
                facts.algebraic = true;
                facts.algebraics.insert(*i);
            }
            RExprKind::Field(f) => {
                facts.dynamic = true;
                facts.fields.insert(*f);
            }
            RExprKind::Der(inner) => {
                facts.der = true;
                let inner = self.facts(inner);
                facts.der_states.extend(inner.states);
            }
            _ => {}
        }
        for child in e.children() {
            self.collect_facts(child, facts);
        }
    }

    /// Units agree, where the literal zero agrees with everything.
    pub(super) fn same_unit(e: &RExpr, unit: &Unit) -> bool {
        e.is_zero_literal() || e.unit == *unit
    }

    pub(super) fn expr(&mut self, e: &Expr, ctx: Ctx) -> Option<RExpr> {
        let span = e.span;
        match &e.kind {
            ExprKind::Number(text) => match literal_value(text, span) {
                Ok(value) => Some(node(RExprKind::Num(value, text.clone()), span, Unit::ONE)),
                Err(diagnostic) => {
                    self.error(*diagnostic);
                    None
                }
            },
            ExprKind::Name(name) => self.name(name, span, ctx),
            ExprKind::Paren(inner) => self.expr(inner, ctx),
            ExprKind::Neg(inner) => {
                let inner = self.expr(inner, ctx)?;
                let unit = inner.unit;
                Some(node(RExprKind::Neg(Box::new(inner)), span, unit))
            }
            ExprKind::Binary(op, lhs, rhs) => {
                let lhs = self.expr(lhs, ctx);
                let rhs = self.expr(rhs, ctx);
                self.binary(*op, lhs?, rhs?, span)
            }
            ExprKind::Call { func, args } => self.call(func, args, span, ctx),
            ExprKind::Integral {
                integrand,
                var,
                bounds,
            } => self.integral(integrand, &var.name, var.span, bounds.as_ref(), span, ctx),
            ExprKind::Index { name, index } => self.indexed(name, index, span, ctx),
            ExprKind::Sum {
                var,
                lower,
                upper,
                body,
            } => self.sum(var, lower, upper, body, span, ctx),
        }
    }

    fn binary(&mut self, op: BinOp, lhs: RExpr, rhs: RExpr, span: Span) -> Option<RExpr> {
        let unit = match op {
            BinOp::Add | BinOp::Sub => {
                if lhs.is_zero_literal() {
                    rhs.unit
                } else if rhs.is_zero_literal() || lhs.unit == rhs.unit {
                    lhs.unit
                } else {
                    let message = if op == BinOp::Add {
                        format!("cannot add `{}` and `{}`", lhs.unit, rhs.unit)
                    } else {
                        format!("cannot subtract `{}` from `{}`", rhs.unit, lhs.unit)
                    };
                    self.error(
                        Diagnostic::error(message, lhs.span, format!("this is `{}`", lhs.unit))
                            .with_secondary(rhs.span, format!("this is `{}`", rhs.unit)),
                    );
                    return None;
                }
            }
            BinOp::Mul => lhs.unit.mul(&rhs.unit),
            BinOp::Div => lhs.unit.div(&rhs.unit),
            BinOp::Pow => {
                if !rhs.unit.is_dimensionless() {
                    self.error(Diagnostic::error(
                        format!("an exponent must be dimensionless, found `{}`", rhs.unit),
                        rhs.span,
                        format!("this is `{}`", rhs.unit),
                    ));
                    return None;
                }
                if lhs.unit.is_dimensionless() {
                    Unit::ONE
                } else {
                    let Some(power) = constant_rational(&rhs) else {
                        self.error(
                            Diagnostic::error(
                                format!(
                                    "the exponent of a quantity in `{}` must be a number",
                                    lhs.unit
                                ),
                                rhs.span,
                                "not a number",
                            )
                            .with_secondary(lhs.span, format!("this is `{}`", lhs.unit))
                            .with_note(
                                "the unit of the power would depend on the exponent's value",
                            ),
                        );
                        return None;
                    };
                    let Some(unit) = lhs.unit.pow(power) else {
                        self.error(Diagnostic::error("exponent too large", rhs.span, ""));
                        return None;
                    };
                    unit
                }
            }
        };
        Some(node(
            RExprKind::Binary(op, Box::new(lhs), Box::new(rhs)),
            span,
            unit,
        ))
    }

    pub(super) fn not_constant(&mut self, name: &str, what: &str, span: Span, place: &str) {
        self.error(
            Diagnostic::error(
                format!("{place} must be constant, but `{name}` is {what}"),
                span,
                "changes with time",
            )
            .with_note(format!(
                "{place} may use numbers, `pi`, parameters and lets of those"
            )),
        );
    }

    fn name(&mut self, name: &str, span: Span, ctx: Ctx) -> Option<RExpr> {
        if let Some(value) = self.bound_variable(name, span) {
            return Some(value);
        }
        match name {
            "t" => {
                if let Some(place) = ctx.constant {
                    self.not_constant("t", "the time", span, place);
                    return None;
                }
                return Some(node(
                    RExprKind::Time,
                    span,
                    Unit::symbol("s").expect("base unit"),
                ));
            }
            "pi" => return Some(node(RExprKind::Pi, span, Unit::ONE)),
            "der" | "dx" => {
                self.error(Diagnostic::error(
                    format!("`{name}` must be called: `{name}(...)`"),
                    span,
                    "a built-in function",
                ));
                return None;
            }
            "sum" => {
                self.error(Diagnostic::error(
                    "`sum` must be called: `sum(i in A .. B, E)`",
                    span,
                    "the sum over an index range",
                ));
                return None;
            }
            _ => {}
        }
        if Builtin::from_name(name).is_some() {
            self.error(Diagnostic::error(
                format!("`{name}` is a function and must be called: `{name}(...)`"),
                span,
                "a built-in function",
            ));
            return None;
        }
        // The space variable of a field.
        if let Some(f) = ctx
            .integral
            .filter(|f| self.field_vars.get(*f).is_some_and(|v| v == name))
        {
            let unit = self.field_var_units[f]?;
            return Some(node(RExprKind::SpaceVar(f), span, unit));
        }
        let Some(entry) = self.symbols.get(name).cloned() else {
            if let Some(f) = self.field_vars.iter().position(|v| v == name) {
                let field = self.field_names[f].clone();
                self.error(
                    Diagnostic::error(
                        format!("`{name}` is only defined inside an integral over field `{field}`"),
                        span,
                        format!("the spatial variable of `{field}`"),
                    )
                    .with_help(format!("use it inside `integral(..., {name})`")),
                );
                return None;
            }
            let candidates: Vec<String> = self
                .symbols
                .keys()
                .cloned()
                .chain(BUILTIN_NAMES.iter().map(|s| s.to_string()))
                .chain(self.field_vars.iter().cloned())
                .collect();
            let mut diagnostic =
                Diagnostic::error(format!("unknown name `{name}`"), span, "not defined");
            if let Some((output, _)) = self.output_names.get_key_value(name) {
                diagnostic = diagnostic
                    .with_note(format!(
                        "`{output}` is an output; outputs cannot be used in expressions"
                    ))
                    .with_help(format!(
                        "define it with `let {output} = ...` and output that"
                    ));
            } else if let Some(best) = suggest(name, candidates.iter().map(String::as_str)) {
                diagnostic = diagnostic.with_help(format!("did you mean `{best}`?"));
            }
            self.error(diagnostic);
            return None;
        };
        let dynamic = |what: &str, this: &mut Self| {
            if let Some(place) = ctx.constant {
                this.not_constant(name, what, span, place);
                true
            } else {
                false
            }
        };
        match entry.symbol {
            // A parameter whose unit annotation failed has no known unit: its uses stay
            // silent, so that the unit typo is the only error (not every energy it is in).
            Symbol::Param(i) if self.param_unit_unknown.contains(&i) => None,
            Symbol::Param(i) => Some(node(RExprKind::Param(i), span, self.params[i].unit)),
            Symbol::Let(i) => {
                if !self.lets_ready {
                    self.error(
                        Diagnostic::error(
                            format!("the domain of a field cannot use the let `{name}`"),
                            span,
                            "a let",
                        )
                        .with_note("field domains may use numbers, `pi` and parameters"),
                    );
                    return None;
                }
                let unit = self.let_units.get(i).copied().flatten()?;
                if let Some(place) = ctx.constant {
                    let is_dynamic = self
                        .let_facts
                        .get(i)
                        .and_then(Option::as_ref)
                        .is_none_or(|f| f.dynamic);
                    if is_dynamic {
                        self.not_constant(name, "a let that changes with time", span, place);
                        return None;
                    }
                }
                Some(node(RExprKind::Let(i), span, unit))
            }
            Symbol::Coord(i) => {
                if dynamic("a coordinate", self) {
                    return None;
                }
                Some(node(RExprKind::Coord(i), span, self.coord_units[i]?))
            }
            Symbol::State(i) => {
                if dynamic("a state", self) {
                    return None;
                }
                Some(node(RExprKind::State(i), span, self.state_units[i]?))
            }
            Symbol::Algebraic(i) => {
                if dynamic("an algebraic variable", self) {
                    return None;
                }
                Some(node(
                    RExprKind::Algebraic(i),
                    span,
                    self.algebraic_units[i]?,
                ))
            }
            Symbol::Field(f) => {
                if dynamic("a field", self) {
                    return None;
                }
                if ctx.integral == Some(f) || ctx.at_point {
                    return Some(node(RExprKind::Field(f), span, self.field_units[f]?));
                }
                let var = self.field_vars[f].clone();
                let mut diagnostic = Diagnostic::error(
                    format!("field `{name}` used outside an integral"),
                    span,
                    "a function of position",
                );
                diagnostic = match ctx.integral {
                    Some(g) => diagnostic.with_note(format!(
                        "this integral is over the domain of field `{}`",
                        self.field_names[g]
                    )),
                    None => diagnostic.with_help(format!(
                        "integrate it, `integral(..., {var})`, or evaluate it at a point, `{name}(L)`"
                    )),
                };
                self.error(diagnostic);
                None
            }
            Symbol::Modal(f) => {
                let field = self.field_names[f].clone();
                self.error(
                    Diagnostic::error(
                        format!("`{name}` is a modal coordinate of field `{field}` and cannot be used directly"),
                        span,
                        "generated by the assumed-mode expansion",
                    )
                    .with_help(format!("write the physics in terms of `{field}` itself")),
                );
                None
            }
            Symbol::Family(_) | Symbol::Element(_) => {
                let diagnostic = self.family_misuse(name, span)?;
                self.error(diagnostic);
                None
            }
            Symbol::Poisoned => None,
        }
    }

    fn call(&mut self, func: &Expr, args: &[Expr], span: Span, ctx: Ctx) -> Option<RExpr> {
        let func_name = match &func.strip_parens().kind {
            ExprKind::Name(name) => Some(name.as_str()),
            _ => None,
        };
        let arity_error = |this: &mut Self, name: &str, expected: &str| {
            this.error(Diagnostic::error(
                format!("`{name}` takes {expected}, found {}", args.len()),
                span,
                format!(
                    "called with {} argument{}",
                    args.len(),
                    if args.len() == 1 { "" } else { "s" }
                ),
            ));
            None
        };
        match func_name {
            Some("der") => {
                if args.len() != 1 {
                    return arity_error(self, "der", "1 argument");
                }
                let inner = self.expr(&args[0], ctx)?;
                let facts = self.facts(&inner);
                if facts.der {
                    self.error(
                        Diagnostic::error(
                            "second time derivatives are not supported",
                            span,
                            "a derivative of a derivative",
                        )
                        .with_note(
                            "energies depend on coordinates and their first derivatives only",
                        ),
                    );
                    return None;
                }
                if facts.algebraic {
                    self.error(Diagnostic::error(
                        "`der` of an algebraic variable",
                        args[0].span,
                        "contains an algebraic variable",
                    ).with_note("an algebraic variable has no time derivative; make it a `state` if it has one"));
                    return None;
                }
                if !facts.fields.is_empty() && !is_field_term(&inner) {
                    self.error(
                        Diagnostic::error(
                            "`der` of a field must be applied to the field term itself",
                            args[0].span,
                            "an expression of the field",
                        )
                        .with_help("write `der(w)`, `der(dx(w))`, and multiply outside"),
                    );
                    return None;
                }
                let unit = inner.unit.div(&Unit::symbol("s").expect("base unit"));
                Some(node(RExprKind::Der(Box::new(inner)), span, unit))
            }
            Some("dx") => {
                if args.is_empty() || args.len() > 2 {
                    return arity_error(self, "dx", "1 or 2 arguments");
                }
                let order = match args.get(1).map(|a| &a.strip_parens().kind) {
                    None => 1,
                    Some(ExprKind::Number(text)) => match text.parse::<u32>() {
                        Ok(n) if (1..=8).contains(&n) => n,
                        _ => {
                            self.error(Diagnostic::error(
                                format!("the order of `dx` must be a whole number from 1 to 8, found `{text}`"),
                                args[1].span,
                                "not a valid order",
                            ));
                            return None;
                        }
                    },
                    Some(_) => {
                        self.error(Diagnostic::error(
                            "the order of `dx` must be a whole number",
                            args[1].span,
                            "not a number literal",
                        ));
                        return None;
                    }
                };
                let inner = self.expr(&args[0], ctx)?;
                if !is_field_term(&inner) {
                    self.error(
                        Diagnostic::error(
                            "`dx` applies to a field",
                            args[0].span,
                            "not a field",
                        )
                        .with_note("`dx(w, n)` is the n-th derivative of field `w` along its spatial variable"),
                    );
                    return None;
                }
                let f = field_of(&inner)?;
                let var_unit = self.field_var_units[f]?;
                let unit = inner.unit.div(&var_unit.pow(Rational::from(order))?);
                Some(node(RExprKind::Dx(Box::new(inner), order), span, unit))
            }
            Some(name) if Builtin::from_name(name).is_some() => {
                let builtin = Builtin::from_name(name).expect("checked");
                if args.len() != builtin.arity() {
                    let expected = if builtin.arity() == 1 {
                        "1 argument"
                    } else {
                        "2 arguments"
                    };
                    return arity_error(self, name, expected);
                }
                let resolved: Vec<Option<RExpr>> = args.iter().map(|a| self.expr(a, ctx)).collect();
                let resolved: Vec<RExpr> = resolved.into_iter().collect::<Option<_>>()?;
                let unit = match builtin {
                    Builtin::Sqrt => resolved[0]
                        .unit
                        .pow(Rational::new(1, 2).expect("nonzero"))?,
                    Builtin::Abs => resolved[0].unit,
                    Builtin::Sign | Builtin::Step => Unit::ONE,
                    Builtin::Exp
                    | Builtin::Ln
                    | Builtin::Sin
                    | Builtin::Cos
                    | Builtin::Tan
                    | Builtin::Tanh
                    | Builtin::Atan
                    | Builtin::Asin
                    | Builtin::Acos
                    | Builtin::Sinh
                    | Builtin::Cosh => {
                        if !resolved[0].unit.is_dimensionless() {
                            self.error(Diagnostic::error(
                                format!(
                                    "the argument of `{name}` must be dimensionless, found `{}`",
                                    resolved[0].unit
                                ),
                                resolved[0].span,
                                format!("this is `{}`", resolved[0].unit),
                            ));
                            return None;
                        }
                        Unit::ONE
                    }
                    Builtin::Min | Builtin::Max | Builtin::SmoothSign | Builtin::Atan2 => {
                        let (a, b) = (&resolved[0], &resolved[1]);
                        if !(Self::same_unit(a, &b.unit) || Self::same_unit(b, &a.unit)) {
                            self.error(
                                Diagnostic::error(
                                    format!("the arguments of `{name}` must have the same unit"),
                                    a.span,
                                    format!("this is `{}`", a.unit),
                                )
                                .with_secondary(b.span, format!("this is `{}`", b.unit)),
                            );
                            return None;
                        }
                        let unit = if a.is_zero_literal() { b.unit } else { a.unit };
                        if matches!(builtin, Builtin::SmoothSign | Builtin::Atan2) {
                            Unit::ONE
                        } else {
                            unit
                        }
                    }
                };
                Some(node(RExprKind::Call(builtin, resolved), span, unit))
            }
            _ => self.at_point(func, args, span, ctx),
        }
    }

    /// `w(L)`, `der(w)(L)`, `dx(w, 2)(L)`: a field term at a point.
    fn at_point(&mut self, func: &Expr, args: &[Expr], span: Span, ctx: Ctx) -> Option<RExpr> {
        if let ExprKind::Name(name) = &func.strip_parens().kind {
            let is_field = matches!(
                self.symbols.get(name).map(|e| &e.symbol),
                Some(Symbol::Field(_))
            );
            if !is_field {
                if matches!(
                    self.symbols.get(name).map(|e| &e.symbol),
                    Some(Symbol::Poisoned)
                ) {
                    return None;
                }
                if self.symbols.contains_key(name) {
                    self.error(
                        Diagnostic::error(
                            format!("`{name}` is not a function"),
                            func.span,
                            "called here",
                        )
                        .with_note(
                            "only built-in functions and fields (at a point, `w(L)`) can be called",
                        )
                        .with_help("write `*` for a product"),
                    );
                    return None;
                }
                let candidates: Vec<&str> = Builtin::ALL
                    .iter()
                    .map(|b| b.name())
                    .chain(["der", "dx", "integral"])
                    .collect();
                let mut diagnostic = Diagnostic::error(
                    format!("unknown function `{name}`"),
                    func.span,
                    "not defined",
                );
                if let Some(best) = suggest(name, candidates.into_iter()) {
                    diagnostic = diagnostic.with_help(format!("did you mean `{best}`?"));
                }
                self.error(diagnostic);
                return None;
            }
        }
        let inner_ctx = Ctx {
            at_point: true,
            ..ctx
        };
        let term = self.expr(func, inner_ctx)?;
        if !is_field_term(&term) {
            self.error(
                Diagnostic::error(
                    "only a field can be evaluated at a point",
                    func.span,
                    "not a field",
                )
                .with_note("`w(L)`, `der(w)(L)` and `dx(w)(L)` evaluate field `w` at x = L"),
            );
            return None;
        }
        if args.len() != 1 {
            self.error(Diagnostic::error(
                format!(
                    "a field is evaluated at one point, found {} arguments",
                    args.len()
                ),
                span,
                "expected one point",
            ));
            return None;
        }
        let f = field_of(&term)?;
        let point = self.expr(&args[0], Ctx::constant("the point of a field evaluation"))?;
        let var_unit = self.field_var_units[f]?;
        if !Self::same_unit(&point, &var_unit) {
            self.error(Diagnostic::error(
                format!(
                    "the point must have the unit of `{}`, `{var_unit}`, found `{}`",
                    self.field_vars[f], point.unit
                ),
                point.span,
                format!("this is `{}`", point.unit),
            ));
            return None;
        }
        let unit = term.unit;
        Some(node(
            RExprKind::At(Box::new(term), Box::new(point)),
            span,
            unit,
        ))
    }

    fn integral(
        &mut self,
        integrand: &Expr,
        var: &str,
        var_span: Span,
        bounds: Option<&(Box<Expr>, Box<Expr>)>,
        span: Span,
        ctx: Ctx,
    ) -> Option<RExpr> {
        if ctx.integral.is_some() {
            self.error(Diagnostic::error(
                "nested integrals are not supported",
                span,
                "inside another integral",
            ));
            return None;
        }
        if let Some(place) = ctx.constant {
            self.error(Diagnostic::error(
                format!("{place} cannot contain an integral"),
                span,
                "an integral",
            ));
            return None;
        }
        let candidates: Vec<usize> = (0..self.field_vars.len())
            .filter(|f| self.field_vars[*f] == var)
            .collect();
        let f = match candidates.as_slice() {
            [] => {
                let mut diagnostic = Diagnostic::error(
                    format!("`{var}` is not the spatial variable of a field"),
                    var_span,
                    "integration variable",
                );
                if let Some(first) = self.field_vars.first() {
                    diagnostic = diagnostic.with_help(format!("integrate over `{first}`"));
                } else {
                    diagnostic = diagnostic.with_note(
                        "integrals run over the domain of a `field`, and this model has none",
                    );
                }
                self.error(diagnostic);
                return None;
            }
            [f] => *f,
            _ => {
                // Several fields share the variable's name: the integrand's field decides.
                let mut used = BTreeSet::new();
                collect_field_names(integrand, &self.field_names, &mut used);
                let in_candidates: Vec<usize> = used
                    .into_iter()
                    .filter(|f| candidates.contains(f))
                    .collect();
                match in_candidates.as_slice() {
                    [f] => *f,
                    _ => {
                        self.error(
                            Diagnostic::error(
                                format!("ambiguous integral over `{var}`: several fields use it"),
                                span,
                                "which field's domain?",
                            )
                            .with_help("give the fields different spatial variables"),
                        );
                        return None;
                    }
                }
            }
        };
        let inner = self.expr(
            integrand,
            Ctx {
                integral: Some(f),
                at_point: false,
                constant: None,
            },
        )?;
        if let Err((bad, what)) = check_polynomial(&inner) {
            self.error(
                Diagnostic::error(
                    format!("the integrand must be polynomial in field `{}` and `{var}`", self.field_names[f]),
                    bad,
                    what,
                )
                .with_secondary(span, "in this integral")
                .with_note("the assumed-mode expansion integrates products of the basis functions exactly; functions of the field are not integrable that way"),
            );
            return None;
        }
        if let Some((lower, upper)) = bounds {
            let lo = self.expr(lower, Ctx::constant("a bound of an integral"));
            let hi = self.expr(upper, Ctx::constant("a bound of an integral"));
            let (lo, hi) = (lo?, hi?);
            let (field_lo, field_hi) = self.field_bounds[f].clone()?;
            let same = same_expr(&lo, &field_lo) && same_expr(&hi, &field_hi);
            if !same {
                self.error(
                    Diagnostic::error(
                        format!(
                            "an integral over `{var}` must run over the domain of field `{}`",
                            self.field_names[f]
                        ),
                        lo.span.to(hi.span),
                        "these bounds differ from the field's",
                    )
                    .with_secondary(self.field_domain_spans[f], "the field's domain")
                    .with_help(format!(
                        "write `integral(..., {var})` to integrate over the whole domain"
                    )),
                );
                return None;
            }
        }
        let unit = inner.unit.mul(&self.field_var_units[f]?);
        Some(node(RExprKind::Integral(Box::new(inner), f), span, unit))
    }
}

/// The field of a field term.
pub(super) fn field_of(e: &RExpr) -> Option<usize> {
    match &e.kind {
        RExprKind::Der(inner) | RExprKind::Dx(inner, _) => field_of(inner),
        RExprKind::Field(f) => Some(*f),
        _ => None,
    }
}

fn collect_field_names(e: &Expr, fields: &[String], out: &mut BTreeSet<usize>) {
    match &e.kind {
        ExprKind::Name(name) => {
            if let Some(f) = fields.iter().position(|n| n == name) {
                out.insert(f);
            }
        }
        ExprKind::Number(_) => {}
        ExprKind::Neg(a) | ExprKind::Paren(a) => collect_field_names(a, fields, out),
        ExprKind::Binary(_, a, b) => {
            collect_field_names(a, fields, out);
            collect_field_names(b, fields, out);
        }
        ExprKind::Call { func, args } => {
            collect_field_names(func, fields, out);
            for a in args {
                collect_field_names(a, fields, out);
            }
        }
        ExprKind::Integral { integrand, .. } => collect_field_names(integrand, fields, out),
        ExprKind::Index { .. } => {}
        ExprKind::Sum { body, .. } => collect_field_names(body, fields, out),
    }
}

/// Structural equality ignoring spans (for comparing integral bounds with a field's domain).
pub(super) fn same_expr(a: &RExpr, b: &RExpr) -> bool {
    let same_node = match (&a.kind, &b.kind) {
        (RExprKind::Num(x, _), RExprKind::Num(y, _)) => x == y,
        (RExprKind::Dx(_, m), RExprKind::Dx(_, n)) => m == n,
        (RExprKind::Integral(_, f), RExprKind::Integral(_, g)) => f == g,
        (RExprKind::Binary(p, ..), RExprKind::Binary(q, ..)) => p == q,
        (RExprKind::Call(f, _), RExprKind::Call(g, _)) => f == g,
        (x, y) => {
            std::mem::discriminant(x) == std::mem::discriminant(y)
                && match (x, y) {
                    (RExprKind::Param(i), RExprKind::Param(j))
                    | (RExprKind::Let(i), RExprKind::Let(j))
                    | (RExprKind::Coord(i), RExprKind::Coord(j))
                    | (RExprKind::State(i), RExprKind::State(j))
                    | (RExprKind::Algebraic(i), RExprKind::Algebraic(j))
                    | (RExprKind::Field(i), RExprKind::Field(j))
                    | (RExprKind::SpaceVar(i), RExprKind::SpaceVar(j)) => i == j,
                    _ => true,
                }
        }
    };
    let (ca, cb) = (a.children(), b.children());
    same_node && ca.len() == cb.len() && ca.iter().zip(cb).all(|(x, y)| same_expr(x, y))
}

/// The value of a number literal, or an error when its 64-bit float is not the number written:
/// infinity (`1e400`), or zero for a literal that is not zero (`1e-400`). Subnormal values
/// (`1e-310`) are kept: they are not zero, only less precise.
pub(super) fn literal_value(text: &str, span: Span) -> Result<f64, Box<Diagnostic>> {
    let value: f64 = text.parse().unwrap_or(f64::NAN);
    if value.is_nan() || value.is_infinite() {
        return Err(Box::new(
            Diagnostic::error(
                format!("number `{text}` is out of range"),
                span,
                "too large for a 64-bit float (above 1.8e308)",
            )
            .with_help("write the quantity in a unit where it is smaller, or check the exponent"),
        ));
    }
    // The digits before the exponent: a literal is zero only when they all are.
    let mantissa = text.split(['e', 'E']).next().unwrap_or(text);
    if value == 0.0 && mantissa.bytes().any(|b| matches!(b, b'1'..=b'9')) {
        return Err(Box::new(
            Diagnostic::error(
                format!("number `{text}` is too small: it would be read as 0"),
                span,
                "below the smallest 64-bit float (about 4.9e-324)",
            )
            .with_help(
                "write the quantity in a unit where it is larger, or write `0` if zero is meant",
            ),
        ));
    }
    Ok(value)
}
