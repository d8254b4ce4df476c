//! The driver of resolution (`Resolver::run`) and its statement-level passes: declarations,
//! parameters, the dependency order of lets and the physics statements' unit rules.

use crate::expr::Func;
use std::collections::BTreeSet;

use super::expr::{BUILTIN_NAMES, Ctx, Facts};
use super::model::*;
use super::{Entry, Resolver, Symbol, suggest};
use crate::diagnostics::{Diagnostic, Span};
use crate::syntax::ast::{self, Expr, ExprKind, Ident, Stmt, StmtKind, UnitAnn};
use crate::units::Unit;

pub(super) fn zero(span: Span, unit: Unit) -> RExpr {
    RExpr {
        kind: RExprKind::Num(0.0, "0".into()),
        span,
        unit,
    }
}

pub(super) fn text(s: &Option<ast::StrLit>) -> Option<String> {
    s.as_ref().map(|s| s.value.clone())
}

pub(super) fn reason(a: &Option<ast::AllowUnits>) -> Option<String> {
    a.as_ref().map(|a| a.reason.value.clone())
}

pub(super) fn unit_c() -> Unit {
    Unit::symbol("C").expect("known unit")
}

/// Whether `e` is a number as written, possibly negated: as an initial value it is in the
/// declared unit, like a parameter's value.
pub(super) fn is_number_literal(e: &RExpr) -> bool {
    match &e.kind {
        RExprKind::Num(..) => true,
        RExprKind::Neg(inner) => is_number_literal(inner),
        _ => false,
    }
}

pub(super) fn set_unit(e: &mut RExpr, unit: Unit) {
    e.unit = unit;
    for child in e.children_mut() {
        set_unit(child, unit);
    }
}

/// The value of a parameter: a constant expression of literals, `pi` and functions.
fn evaluate(e: &Expr) -> Result<f64, Span> {
    Ok(match &e.kind {
        ExprKind::Number(text) => text.parse().map_err(|_| e.span)?,
        ExprKind::Name(name) if name == "pi" => std::f64::consts::PI,
        ExprKind::Name(_)
        | ExprKind::Integral { .. }
        | ExprKind::Index { .. }
        | ExprKind::Sum { .. } => return Err(e.span),
        ExprKind::Paren(inner) => evaluate(inner)?,
        ExprKind::Neg(inner) => -evaluate(inner)?,
        ExprKind::Binary(op, a, b) => {
            let (a, b) = (evaluate(a)?, evaluate(b)?);
            op.apply(a, b)
        }
        ExprKind::Call { func, args } => {
            let ExprKind::Name(name) = &func.strip_parens().kind else {
                return Err(e.span);
            };
            let Some(builtin) = Builtin::from_name(name) else {
                return Err(e.span);
            };
            if args.len() != builtin.arity() {
                return Err(e.span);
            }
            let x = evaluate(&args[0])?;
            let y = if args.len() > 1 {
                evaluate(&args[1])?
            } else {
                0.0
            };
            match builtin {
                Builtin::Sqrt => x.sqrt(),
                Builtin::Exp => x.exp(),
                Builtin::Ln => x.ln(),
                Builtin::Sin => x.sin(),
                Builtin::Cos => x.cos(),
                Builtin::Tan => x.tan(),
                Builtin::Tanh => x.tanh(),
                Builtin::Abs => x.abs(),
                Builtin::Min => x.min(y),
                Builtin::Max => x.max(y),
                Builtin::SmoothSign => (x / y).tanh(),
                Builtin::Sign => Func::Sign.apply(&[x]),
                Builtin::Step => Func::Step.apply(&[x]),
                Builtin::Atan => x.atan(),
                Builtin::Atan2 => x.atan2(y),
                Builtin::Asin => x.asin(),
                Builtin::Acos => x.acos(),
                Builtin::Sinh => x.sinh(),
                Builtin::Cosh => x.cosh(),
            }
        }
    })
}

/// The outputs every model may get from the energy audit (`mechanics::lagrange`): user outputs
/// may not have these names, so that every output column is named once.
pub(crate) const RESERVED_OUTPUTS: &[&str] = &["energy", "power", "energy_audit"];

/// The states the derivation adds: user declarations may not have these names.
pub(crate) const RESERVED_STATES: &[&str] = &["W_supplied"];

/// The first number literal of `e` that no 64-bit float represents (see
/// [`super::expr::literal_value`]), as its diagnostic.
fn bad_literals(e: &Expr, out: &mut Option<Box<Diagnostic>>) {
    if out.is_some() {
        return;
    }
    match &e.kind {
        ExprKind::Number(text) => *out = super::expr::literal_value(text, e.span).err(),
        ExprKind::Name(_) => {}
        ExprKind::Neg(a) | ExprKind::Paren(a) => bad_literals(a, out),
        ExprKind::Binary(_, a, b) => {
            bad_literals(a, out);
            bad_literals(b, out);
        }
        ExprKind::Call { func, args } => {
            bad_literals(func, out);
            args.iter().for_each(|a| bad_literals(a, out));
        }
        ExprKind::Integral {
            integrand, bounds, ..
        } => {
            bad_literals(integrand, out);
            if let Some((a, b)) = bounds {
                bad_literals(a, out);
                bad_literals(b, out);
            }
        }
        ExprKind::Index { index, .. } => bad_literals(index, out),
        ExprKind::Sum {
            lower, upper, body, ..
        } => {
            bad_literals(lower, out);
            bad_literals(upper, out);
            bad_literals(body, out);
        }
    }
}

/// The let names an expression refers to.
fn let_refs(e: &Expr, resolver: &Resolver, out: &mut BTreeSet<usize>) {
    match &e.kind {
        ExprKind::Name(name) => {
            if let Some(Entry {
                symbol: Symbol::Let(i),
                ..
            }) = resolver.symbols.get(name)
            {
                out.insert(*i);
            }
        }
        ExprKind::Number(_) => {}
        ExprKind::Neg(a) | ExprKind::Paren(a) => let_refs(a, resolver, out),
        ExprKind::Binary(_, a, b) => {
            let_refs(a, resolver, out);
            let_refs(b, resolver, out);
        }
        ExprKind::Call { func, args } => {
            let_refs(func, resolver, out);
            args.iter().for_each(|a| let_refs(a, resolver, out));
        }
        ExprKind::Integral {
            integrand, bounds, ..
        } => {
            let_refs(integrand, resolver, out);
            if let Some((a, b)) = bounds {
                let_refs(a, resolver, out);
                let_refs(b, resolver, out);
            }
        }
        // Whole numbers in bounds and indices are evaluated from the lets' text, not from
        // their resolved forms: they add no dependency.
        ExprKind::Index { .. } => {}
        ExprKind::Sum { body, .. } => let_refs(body, resolver, out),
    }
}

/// Renumbers `Let` references from source order to dependency order.
fn remap_lets(e: &mut RExpr, map: &[usize]) {
    if let RExprKind::Let(i) = &mut e.kind {
        *i = map[*i];
    }
    for child in e.children_mut() {
        remap_lets(child, map);
    }
}

/// The statements of one kind, with their AST pieces, collected in the declaration pass.
struct LetStmt<'s> {
    stmt: &'s Stmt,
    /// The `input` keyword, for an input.
    input: Option<Span>,
    name: &'s Ident,
    unit: &'s Option<UnitAnn>,
    expr: &'s Expr,
    description: &'s Option<ast::StrLit>,
    allow: &'s Option<ast::AllowUnits>,
}

impl Resolver {
    fn declare(&mut self, name: &Ident, symbol: Symbol) {
        if RESERVED_STATES.contains(&name.name.as_str()) {
            self.error(
                Diagnostic::error(
                    format!("the name `{}` is reserved", name.name),
                    name.span,
                    "an automatic state has this name",
                )
                .with_note("the energy audit adds the state `W_supplied` (the supplied work)")
                .with_help(format!("choose another name, such as `{}_user`", name.name)),
            );
            // Poisoned, so that its uses add no "unknown name" errors.
            self.symbols.entry(name.name.clone()).or_insert(Entry {
                symbol: Symbol::Poisoned,
                span: name.span,
            });
            return;
        }
        if BUILTIN_NAMES.contains(&name.name.as_str()) || Builtin::from_name(&name.name).is_some() {
            let what = match name.name.as_str() {
                "t" => "the time",
                "pi" => "the constant π",
                "sum" => "the sum over an index range",
                _ => "a built-in function",
            };
            self.error(Diagnostic::error(
                format!("`{}` is built in and cannot be redefined", name.name),
                name.span,
                format!("`{}` is {what}", name.name),
            ));
            // Still record it as poisoned so that uses do not add errors.
            return;
        }
        if let Some(previous) = self.symbols.get_mut(&name.name) {
            if previous.symbol != Symbol::Poisoned && symbol != Symbol::Poisoned {
                let previous_span = previous.span;
                // Which definition a use means is unknown: the name is poisoned, so that its
                // uses add no errors (a unit error against the wrong definition, "has no
                // equation" for the one that lost its uses) and the duplicate is the error.
                previous.symbol = Symbol::Poisoned;
                self.duplicates = true;
                self.error(
                    Diagnostic::error(
                        format!("`{}` is defined twice", name.name),
                        name.span,
                        "defined again here",
                    )
                    .with_secondary(previous_span, "first defined here")
                    .with_help("rename one of them: parameters, lets, coordinates, charges, fields, states and algebraics share one namespace"),
                );
            }
            return;
        }
        self.symbols.insert(
            name.name.clone(),
            Entry {
                symbol,
                span: name.span,
            },
        );
    }

    fn unit(&mut self, ann: &Option<UnitAnn>, default: Unit) -> Option<Unit> {
        let Some(ann) = ann else { return Some(default) };
        match Unit::parse(&ann.text) {
            Ok(unit) => Some(unit),
            Err(error) => {
                let span = Span::new(
                    ann.span.start + error.range.0,
                    ann.span.start + error.range.1,
                );
                let mut diagnostic = Diagnostic::error(error.message.clone(), span, "in this unit");
                if let Some(name) = error
                    .message
                    .strip_prefix("unknown unit `")
                    .and_then(|s| s.strip_suffix('`'))
                {
                    let prefixed = ["k", "M", "G", "m", "u", "µ", "n", "p", "c", "d"]
                        .iter()
                        .find_map(|p| {
                            name.strip_prefix(p)
                                .filter(|rest| Unit::symbol(rest).is_some())
                        });
                    if let Some(base) = prefixed {
                        self.error(diagnostic.with_help(format!(
                            "unit prefixes are not supported: write the value in `{base}` (`0.4 [m]`, not `400 [mm]`)"
                        )));
                        return None;
                    }
                    if let Some(best) = suggest(name, Unit::symbols()) {
                        diagnostic = diagnostic.with_help(format!("did you mean `{best}`?"));
                    }
                    diagnostic = diagnostic.with_note(
                        "units are products of `kg m s A K mol cd rad N J W Pa V C Ohm Ω H Wb T Hz`, without prefixes: write `0.4 [m]`, not `400 [mm]`",
                    );
                }
                self.error(diagnostic);
                None
            }
        }
    }

    /// Checks an expression against a required unit; `None` when it failed (reported).
    pub(super) fn expect_unit(&mut self, e: &RExpr, unit: &Unit, what: &str) -> bool {
        if Self::same_unit(e, unit) {
            return true;
        }
        self.error(Diagnostic::error(
            format!("{what} must have unit `{unit}`, found `{}`", e.unit),
            e.span,
            format!("this is `{}`", e.unit),
        ));
        false
    }

    pub(super) fn run(&mut self, model: &ast::Model, syntax_errors: bool) -> Option<ResolvedModel> {
        let statements = &model.statements;
        // The `model` statement.
        let mut header: Option<(&Ident, Option<String>, Span)> = None;
        for (position, stmt) in statements.iter().enumerate() {
            if let StmtKind::Model { name, description } = &stmt.kind {
                if let Some((_, _, first)) = header {
                    self.error(
                        Diagnostic::error("`model` is given twice", stmt.span, "second `model`")
                            .with_secondary(first, "first `model`"),
                    );
                    continue;
                }
                if position > 0 {
                    self.error(
                        Diagnostic::error("`model` must be the first statement", stmt.span, "here")
                            .with_secondary(statements[0].span, "the file starts here"),
                    );
                }
                header = Some((name, text(description), stmt.span));
            }
        }
        let model_failed = statements.iter().any(
            |s| matches!(&s.kind, StmtKind::Error { keyword: Some(k), .. } if k.name == "model"),
        );
        if header.is_none() && !model_failed {
            self.error(
                Diagnostic::error(
                    "missing `model` statement",
                    Span::new(0, 0),
                    "expected here",
                )
                .with_help("start the file with `model NAME \"description\"`"),
            );
        }

        // Declarations, in source order.
        let mut lets: Vec<LetStmt> = Vec::new();
        let mut coord_stmts = Vec::new();
        let mut field_stmts = Vec::new();
        let mut state_stmts = Vec::new();
        let mut algebraic_stmts = Vec::new();
        let mut param_stmts = Vec::new();
        for stmt in statements {
            match &stmt.kind {
                StmtKind::Param { name, .. } => {
                    self.declare(name, Symbol::Param(param_stmts.len()));
                    param_stmts.push(stmt);
                }
                StmtKind::Let {
                    input,
                    name,
                    unit,
                    expr,
                    description,
                    allow,
                } => {
                    self.declare(name, Symbol::Let(lets.len()));
                    self.let_asts
                        .push((expr.clone(), unit.as_ref().map(|u| u.text.clone())));
                    self.let_wholes.push(super::index::LetWhole::Unknown);
                    lets.push(LetStmt {
                        stmt,
                        input: *input,
                        name,
                        unit,
                        expr,
                        description,
                        allow,
                    });
                }
                StmtKind::Coord { name, .. } | StmtKind::Charge { name, .. } => {
                    self.declare(name, Symbol::Coord(coord_stmts.len()));
                    coord_stmts.push(stmt);
                }
                StmtKind::Field { name, .. } => {
                    self.declare(name, Symbol::Field(field_stmts.len()));
                    field_stmts.push(stmt);
                }
                StmtKind::State { name, .. } => {
                    self.declare(name, Symbol::State(state_stmts.len()));
                    state_stmts.push(stmt);
                }
                StmtKind::Algebraic { name, .. } => {
                    self.declare(name, Symbol::Algebraic(algebraic_stmts.len()));
                    algebraic_stmts.push(stmt);
                }
                StmtKind::Error {
                    declares: Some(name),
                    ..
                } => self.declare(name, Symbol::Poisoned),
                StmtKind::Output { name, .. } if RESERVED_OUTPUTS.contains(&name.name.as_str()) => {
                    self.error(
                        Diagnostic::error(
                            format!("the output name `{}` is reserved", name.name),
                            name.span,
                            "an automatic output has this name",
                        )
                        .with_note(
                            "the energy audit adds the outputs `energy` (E), `power` (P) and \
                             `energy_audit` (E − E(0) − ∫P dt) to every model",
                        )
                        .with_help(format!("choose another name, such as `{}_out`", name.name)),
                    );
                }
                StmtKind::Output { name, .. } => {
                    // A map from name to first definition: a linear scan per output would be
                    // quadratic in the number of outputs.
                    if let Some(&first) = self.output_names.get(&name.name) {
                        self.error(
                            Diagnostic::error(
                                format!("output `{}` is defined twice", name.name),
                                name.span,
                                "defined again here",
                            )
                            .with_secondary(first, "first defined here"),
                        );
                    } else {
                        self.output_names.insert(name.name.clone(), name.span);
                    }
                }
                _ => {}
            }
        }

        // The coordinates, with the members of indexed families.
        let slots = self.declare_coordinates(&coord_stmts);

        // An output named like a state would give a table of results two columns of that
        // name (states and outputs are recorded side by side).
        let clashes: Vec<(String, Span, Span)> = self
            .output_names
            .iter()
            .filter_map(|(name, &span)| match self.symbols.get(name) {
                Some(Entry {
                    symbol:
                        Symbol::Coord(_)
                        | Symbol::Element(_)
                        | Symbol::State(_)
                        | Symbol::Algebraic(_)
                        | Symbol::Modal(_),
                    span: declared,
                }) => Some((name.clone(), span, *declared)),
                _ => None,
            })
            .collect();
        for (name, span, declared) in clashes {
            self.error(
                Diagnostic::error(
                    format!("the output `{name}` has the name of a state"),
                    span,
                    "this output",
                )
                .with_secondary(declared, "the state")
                .with_note("every state is recorded under its name, beside the outputs")
                .with_help(format!("the state is recorded already; to record an expression of it, name the output differently, such as `{name}_out`")),
            );
        }

        // Parameters.
        for stmt in &param_stmts {
            let StmtKind::Param {
                name,
                value,
                unit,
                description,
            } = &stmt.kind
            else {
                continue;
            };
            let unit_text = unit.as_ref().map(|ann| ann.text.trim().to_string());
            let unit = self.unit(unit, Unit::ONE);
            if unit.is_none() {
                self.param_unit_unknown.insert(self.params.len());
            }
            // A literal that no 64-bit float represents is reported as such, not evaluated
            // into infinity or a silent zero.
            let mut bad_literal = None;
            bad_literals(value, &mut bad_literal);
            let evaluated = match bad_literal {
                Some(diagnostic) => {
                    self.error(*diagnostic);
                    Ok(None)
                }
                None => evaluate(value).map(Some),
            };
            let value = match evaluated {
                Ok(None) => f64::NAN,
                Ok(Some(v)) if v.is_finite() => v,
                Ok(Some(_)) => {
                    self.error(Diagnostic::error(
                        format!("the value of `{}` is not a finite number", name.name),
                        value.span,
                        "evaluates to infinity or NaN",
                    ));
                    f64::NAN
                }
                Err(bad) => {
                    self.error(
                        Diagnostic::error(
                            format!("the value of parameter `{}` must be a number", name.name),
                            bad,
                            "not a number",
                        )
                        .with_note(
                            "a parameter's value may use numbers, `pi`, operators and functions",
                        )
                        .with_help(format!(
                            "to derive `{}` from other quantities, write `let {} = ...`",
                            name.name, name.name
                        )),
                    );
                    f64::NAN
                }
            };
            self.params.push(ParamDecl {
                name: name.name.clone(),
                value,
                unit: unit.unwrap_or(Unit::ONE),
                unit_text,
                description: text(description),
                span: stmt.span,
            });
        }

        // Units of coordinates, states, algebraics and fields.
        let mut stmt_units = Vec::with_capacity(coord_stmts.len());
        for stmt in &coord_stmts {
            let unit = match &stmt.kind {
                StmtKind::Coord { unit, .. } => self.unit(unit, Unit::ONE),
                StmtKind::Charge { unit, name, .. } => {
                    let parsed = self.unit(unit, unit_c());
                    if parsed.is_some_and(|u| u != unit_c()) {
                        let span = unit.as_ref().map_or(name.span, |u| u.span);
                        self.error(
                            Diagnostic::error(
                                format!(
                                    "a charge is in `C`, found `{}`",
                                    parsed.unwrap_or(Unit::ONE)
                                ),
                                span,
                                "not `C`",
                            )
                            .with_help("leave out the unit: a charge is always in coulomb"),
                        );
                    }
                    Some(unit_c())
                }
                _ => None,
            };
            stmt_units.push(unit);
        }
        self.coord_units = slots.iter().map(|s| stmt_units[s.stmt_index]).collect();
        for stmt in &state_stmts {
            let StmtKind::State { unit, .. } = &stmt.kind else {
                continue;
            };
            let unit = self.unit(unit, Unit::ONE);
            self.state_units.push(unit);
        }
        for stmt in &algebraic_stmts {
            let StmtKind::Algebraic { unit, .. } = &stmt.kind else {
                continue;
            };
            let unit = self.unit(unit, Unit::ONE);
            self.algebraic_units.push(unit);
        }
        for stmt in &field_stmts {
            let StmtKind::Field {
                name, var, unit, ..
            } = &stmt.kind
            else {
                continue;
            };
            self.field_names.push(name.name.clone());
            self.field_vars.push(var.name.clone());
            let unit = self.unit(unit, Unit::ONE);
            self.field_units.push(unit);
            if let Some(entry) = self
                .symbols
                .get(&var.name)
                .filter(|e| e.symbol != Symbol::Poisoned)
            {
                let span = entry.span;
                self.error(
                    Diagnostic::error(
                        format!(
                            "the spatial variable `{}` of field `{}` is already a name",
                            var.name, name.name
                        ),
                        var.span,
                        "spatial variable",
                    )
                    .with_secondary(span, "defined here")
                    .with_help("rename one of them"),
                );
            } else if BUILTIN_NAMES.contains(&var.name.as_str()) {
                self.error(Diagnostic::error(
                    format!(
                        "`{}` is built in and cannot be a spatial variable",
                        var.name
                    ),
                    var.span,
                    "spatial variable",
                ));
            }
        }
        let fields = self.fields(&field_stmts);

        // Lets, in dependency order.
        self.let_units = vec![None; lets.len()];
        self.let_facts = vec![None; lets.len()];
        self.lets_ready = true;
        let order = self.let_order(&lets);
        let mut resolved_lets: Vec<(usize, LetDecl)> = Vec::new();
        for &i in &order {
            let l = &lets[i];
            let expr = self.expr(l.expr, Ctx::TOP);
            let declared = match l.unit {
                Some(_) => self.unit(l.unit, Unit::ONE),
                None => None,
            };
            let Some(expr) = expr else { continue };
            if let (Some(declared), None) = (declared, l.allow) {
                let what = format!("`{}`", l.name.name);
                self.expect_unit(&expr, &declared, &what);
            }
            let unit = declared.unwrap_or(expr.unit);
            self.let_units[i] = Some(unit);
            let facts = self.facts(&expr);
            if let Some(keyword) = l.input {
                self.check_input_value(l, keyword, &facts);
            }
            self.let_facts[i] = Some(facts);
            resolved_lets.push((
                i,
                LetDecl {
                    name: l.name.name.clone(),
                    expr,
                    unit,
                    description: text(l.description),
                    allow_units: reason(l.allow),
                    span: l.stmt.span,
                },
            ));
        }

        let coords = self.coords(&slots, statements);
        let states = self.extras(&state_stmts, "state");
        let algebraics = self.extras(&algebraic_stmts, "algebraic");

        // The physics statements.
        let mut energies = Vec::new();
        let mut forces = Vec::new();
        let mut voltages = Vec::new();
        let mut equations = Vec::new();
        let mut outputs = Vec::new();
        let mut events = Vec::new();
        let mut variants: Option<((usize, usize), Span)> = None;
        let mut variants_seen: Option<Span> = None;
        for stmt in statements {
            match &stmt.kind {
                StmtKind::Energy {
                    kind, expr, allow, ..
                } => {
                    let Some(expr) = self.expr(expr, Ctx::TOP) else {
                        continue;
                    };
                    if allow.is_none() {
                        let (what, unit) = match kind {
                            EnergyKind::Kinetic => ("a kinetic energy", "J"),
                            EnergyKind::Potential => ("a potential energy", "J"),
                            EnergyKind::Magnetic => ("a magnetic co-energy", "J"),
                            EnergyKind::Electric => ("an electric energy", "J"),
                            EnergyKind::Dissipation => ("a dissipation function", "W"),
                        };
                        self.expect_unit(&expr, &Unit::symbol(unit).expect("known unit"), what);
                    }
                    energies.push(EnergyTerm {
                        kind: *kind,
                        expr,
                        allow_units: reason(allow),
                        span: stmt.span,
                    });
                }
                StmtKind::Force {
                    coord,
                    index,
                    expr,
                    allow,
                } => {
                    if let Some(g) = self.generalised(
                        coord,
                        index.as_ref(),
                        expr,
                        allow,
                        CoordKind::Mechanical,
                        &coords,
                        stmt.span,
                    ) {
                        forces.push(g);
                    }
                }
                StmtKind::Voltage {
                    charge,
                    index,
                    expr,
                    allow,
                } => {
                    if let Some(g) = self.generalised(
                        charge,
                        index.as_ref(),
                        expr,
                        allow,
                        CoordKind::Charge,
                        &coords,
                        stmt.span,
                    ) {
                        voltages.push(g);
                    }
                }
                StmtKind::Equation {
                    label,
                    lhs,
                    rhs,
                    allow,
                } => {
                    let (l, r) = (self.expr(lhs, Ctx::TOP), self.expr(rhs, Ctx::TOP));
                    let (Some(l), Some(r)) = (l, r) else { continue };
                    if allow.is_none()
                        && !(Self::same_unit(&l, &r.unit) || Self::same_unit(&r, &l.unit))
                    {
                        self.error(
                            Diagnostic::error(
                                format!("the sides of an equation must have the same unit, found `{}` and `{}`", l.unit, r.unit),
                                l.span,
                                format!("this is `{}`", l.unit),
                            )
                            .with_secondary(r.span, format!("this is `{}`", r.unit)),
                        );
                    }
                    equations.push(EquationDecl {
                        label: label.as_ref().map(|l| l.name.clone()),
                        lhs: l,
                        rhs: r,
                        allow_units: reason(allow),
                        span: stmt.span,
                    });
                }
                StmtKind::When {
                    lhs,
                    greater,
                    rhs,
                    resets,
                } => {
                    if let Some(event) = self.when(lhs, *greater, rhs, resets, stmt.span) {
                        events.push(event);
                    }
                }
                StmtKind::Output {
                    name,
                    expr,
                    description,
                    ..
                } => {
                    let Some(expr) = self.expr(expr, Ctx::TOP) else {
                        continue;
                    };
                    outputs.push(OutputDecl {
                        name: name.name.clone(),
                        unit: expr.unit,
                        expr,
                        description: text(description),
                        span: stmt.span,
                    });
                }
                StmtKind::Variants { key, lower, upper } => {
                    if let Some(first) = variants_seen {
                        self.error(
                            Diagnostic::error(
                                "`variants` is given twice",
                                stmt.span,
                                "second `variants`",
                            )
                            .with_secondary(first, "first `variants`"),
                        );
                        continue;
                    }
                    variants_seen = Some(stmt.span);
                    if let Some(range) =
                        self.variants(key, lower, upper, stmt.span, field_stmts.is_empty())
                    {
                        variants = Some((range, stmt.span));
                    }
                }
                _ => {}
            }
        }

        // Modal coordinate names `w_1 … w_N` are reserved.
        let max_modes = fields
            .iter()
            .flatten()
            .map(|f| f.modes)
            .chain(variants.map(|((_, hi), _)| hi))
            .max()
            .unwrap_or(0);
        for (f, stmt) in field_stmts.iter().enumerate() {
            let StmtKind::Field { name, .. } = &stmt.kind else {
                continue;
            };
            for k in 1..=max_modes {
                let modal = format!("{}_{k}", name.name);
                match self.symbols.get(&modal) {
                    Some(entry) if entry.symbol != Symbol::Poisoned => {
                        let span = entry.span;
                        self.error(
                            Diagnostic::error(
                                format!(
                                    "`{modal}` is the name of a modal coordinate of field `{}`",
                                    name.name
                                ),
                                span,
                                "defined here",
                            )
                            .with_secondary(name.span, "the field")
                            .with_note(format!(
                                "the modal coordinates of `{}` are `{}_1`, `{}_2`, ...",
                                name.name, name.name, name.name
                            )),
                        );
                    }
                    Some(_) => {}
                    None => {
                        self.symbols.insert(
                            modal,
                            Entry {
                                symbol: Symbol::Modal(f),
                                span: name.span,
                            },
                        );
                    }
                }
            }
        }

        if !syntax_errors {
            self.structure(
                &coords,
                &fields,
                &energies,
                &states,
                &algebraics,
                &equations,
                &state_stmts,
                &algebraic_stmts,
                statements,
            );
        }

        if !self.diagnostics.is_empty() || syntax_errors {
            return None;
        }
        let (name, description, _) = header?;
        // Renumber lets to dependency order.
        let mut map = vec![0; lets.len()];
        for (position, (source_index, _)) in resolved_lets.iter().enumerate() {
            map[*source_index] = position;
        }
        let inputs = lets
            .iter()
            .enumerate()
            .filter(|(_, l)| l.input.is_some())
            .map(|(i, _)| map[i])
            .collect();
        let mut model = ResolvedModel {
            name: name.name.clone(),
            description,
            name_span: name.span,
            params: std::mem::take(&mut self.params),
            lets: resolved_lets.into_iter().map(|(_, l)| l).collect(),
            inputs,
            coords: coords.into_iter().collect::<Option<_>>()?,
            fields: fields.into_iter().collect::<Option<_>>()?,
            states: states.into_iter().collect::<Option<_>>()?,
            algebraics: algebraics.into_iter().collect::<Option<_>>()?,
            equations,
            energies,
            forces,
            voltages,
            outputs,
            events,
            variants: variants.map(|(range, _)| range),
            variants_span: variants.map(|(_, span)| span),
        };
        model.for_each_expr_mut(|e| remap_lets(e, &map));
        Some(model)
    }

    /// Reports an input whose value depends on anything but time and the parameters: an
    /// input comes from outside the model, so it cannot follow the model's own state.
    fn check_input_value(&mut self, l: &LetStmt<'_>, keyword: Span, facts: &Facts) {
        let follows_state = facts.der
            || facts.algebraic
            || !facts.coords.is_empty()
            || !facts.fields.is_empty()
            || !facts.states.is_empty();
        if follows_state {
            self.error(
                Diagnostic::error(
                    format!(
                        "the input `{}` depends on the model's state: an input's value may depend on time and the parameters only",
                        l.name.name
                    ),
                    l.expr.span,
                    "this value depends on a coordinate, state or rate",
                )
                .with_secondary(keyword, "declared as an input here")
                .with_help(format!(
                    "give the input its value from outside the state (`input {} = U*sin(2*pi*f*t)`), or make it a `let`",
                    l.name.name
                )),
            );
        }
    }

    /// The lets in an order where each refers only to earlier ones; lets on a cycle are
    /// reported (once per cycle, at every member) and left out.
    fn let_order(&mut self, lets: &[LetStmt]) -> Vec<usize> {
        let deps: Vec<BTreeSet<usize>> = lets
            .iter()
            .map(|l| {
                let mut out = BTreeSet::new();
                let_refs(l.expr, self, &mut out);
                out
            })
            .collect();
        // Depth-first search in source order; 0 = new, 1 = on the stack, 2 = done, 3 = cyclic.
        let mut state = vec![0u8; lets.len()];
        let mut order = Vec::new();
        let mut cycles: Vec<Vec<usize>> = Vec::new();
        // The search keeps its own stack of (let, index of the next dependency to visit), so
        // that a chain of thousands of lets written in reverse order cannot exhaust the
        // call stack.
        let deps_list: Vec<Vec<usize>> = deps.iter().map(|d| d.iter().copied().collect()).collect();
        for root in 0..lets.len() {
            if state[root] != 0 {
                continue;
            }
            state[root] = 1;
            let mut stack: Vec<(usize, usize)> = vec![(root, 0)];
            while let Some(&(i, next)) = stack.last() {
                let Some(&j) = deps_list[i].get(next) else {
                    stack.pop();
                    state[i] = 2;
                    order.push(i);
                    continue;
                };
                if let Some(top) = stack.last_mut() {
                    top.1 += 1;
                }
                match state[j] {
                    0 => {
                        state[j] = 1;
                        stack.push((j, 0));
                    }
                    1 => {
                        let start = stack
                            .iter()
                            .position(|&(k, _)| k == j)
                            .expect("on the stack");
                        cycles.push(stack[start..].iter().map(|&(k, _)| k).collect());
                    }
                    _ => {}
                }
            }
        }
        // Everything that depends on a cycle is cyclic too (and reported only via the cycle):
        // a search along the reversed dependencies, linear in their number (repeated passes
        // over all lets took one pass per link of a long chain leading into a cycle).
        let mut dependents: Vec<Vec<usize>> = vec![Vec::new(); deps.len()];
        for (i, d) in deps.iter().enumerate() {
            for &j in d {
                dependents[j].push(i);
            }
        }
        let mut cyclic: BTreeSet<usize> = cycles.iter().flatten().copied().collect();
        let mut pending: Vec<usize> = cyclic.iter().copied().collect();
        while let Some(j) = pending.pop() {
            for &i in &dependents[j] {
                if cyclic.insert(i) {
                    pending.push(i);
                }
            }
        }
        for cycle in cycles {
            let names: Vec<String> = cycle
                .iter()
                .map(|&i| format!("`{}`", lets[i].name.name))
                .collect();
            let first = &lets[cycle[0]];
            let path = format!("{} → {}", names.join(" → "), names[0]);
            let message = if cycle.len() == 1 {
                format!("`{}` is defined in terms of itself", first.name.name)
            } else {
                format!("cyclic definition: {path}")
            };
            let mut diagnostic = Diagnostic::error(
                message,
                first.name.span,
                format!(
                    "`{}` uses `{}`",
                    first.name.name,
                    lets[cycle[(1) % cycle.len()]].name.name
                ),
            );
            for (k, &i) in cycle.iter().enumerate().skip(1) {
                let next = cycle[(k + 1) % cycle.len()];
                diagnostic = diagnostic.with_secondary(
                    lets[i].name.span,
                    format!("`{}` uses `{}`", lets[i].name.name, lets[next].name.name),
                );
            }
            self.error(
                diagnostic.with_note(
                    "a `let` may use other lets in any order, but not itself through them",
                ),
            );
        }
        order.into_iter().filter(|i| !cyclic.contains(i)).collect()
    }
}

impl ResolvedModel {
    /// Applies `f` to every top-level expression of the model.
    pub(crate) fn for_each_expr_mut(&mut self, mut f: impl FnMut(&mut RExpr)) {
        for l in &mut self.lets {
            f(&mut l.expr);
        }
        for c in &mut self.coords {
            f(&mut c.init);
            f(&mut c.init_rate);
        }
        for field in &mut self.fields {
            f(&mut field.lower);
            f(&mut field.upper);
        }
        for e in self.states.iter_mut().chain(&mut self.algebraics) {
            f(&mut e.init);
        }
        for e in &mut self.equations {
            f(&mut e.lhs);
            f(&mut e.rhs);
        }
        for e in &mut self.energies {
            f(&mut e.expr);
        }
        for g in self.forces.iter_mut().chain(&mut self.voltages) {
            f(&mut g.expr);
        }
        for o in &mut self.outputs {
            f(&mut o.expr);
        }
        for w in &mut self.events {
            f(&mut w.lhs);
            f(&mut w.rhs);
            for r in &mut w.resets {
                f(&mut r.value);
            }
        }
    }
}
