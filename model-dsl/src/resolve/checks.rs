//! The per-statement checks of resolution: field declarations, coordinates and their initial
//! values, extra unknowns, generalised forces and voltages, `variants`, and the structural
//! rules that need the whole model (every coordinate in an energy, one equation per unknown).

use super::decls::{is_number_literal, reason, set_unit, text, unit_c, zero};
use super::expr::{Ctx, Facts};
use super::index::{CoordSlot, is_numeric, range_of};
use super::model::*;
use super::{Resolver, Symbol, suggest};
use crate::diagnostics::{Diagnostic, Span};
use crate::syntax::ast::{self, Expr, ExprKind, Ident, Stmt, StmtKind};
use crate::units::Unit;

impl Resolver {
    /// The value of a constant expression of numbers, `pi`, parameters and arithmetic, or
    /// `None` for anything else (functions are not evaluated here).
    fn constant_value(&self, e: &RExpr) -> Option<f64> {
        Some(match &e.kind {
            RExprKind::Num(value, _) => *value,
            RExprKind::Pi => std::f64::consts::PI,
            RExprKind::Param(i) => self.params.get(*i)?.value,
            RExprKind::Neg(a) => -self.constant_value(a)?,
            RExprKind::Binary(op, a, b) => {
                let (a, b) = (self.constant_value(a)?, self.constant_value(b)?);
                op.apply(a, b)
            }
            _ => return None,
        })
    }

    pub(super) fn fields(&mut self, field_stmts: &[&Stmt]) -> Vec<Option<FieldDecl>> {
        let mut out = Vec::new();
        for (f, stmt) in field_stmts.iter().enumerate() {
            let StmtKind::Field {
                name,
                var,
                lower,
                upper,
                basis,
                description,
                ..
            } = &stmt.kind
            else {
                continue;
            };
            self.field_domain_spans.push(lower.span.to(upper.span));
            self.lets_ready = false;
            let lo = self.expr(lower, Ctx::constant("the domain of a field"));
            let hi = self.expr(upper, Ctx::constant("the domain of a field"));
            self.lets_ready = true;
            let var_unit = match (&lo, &hi) {
                (Some(lo), Some(hi)) => {
                    if Self::same_unit(lo, &hi.unit) || Self::same_unit(hi, &lo.unit) {
                        Some(if lo.is_zero_literal() {
                            hi.unit
                        } else {
                            lo.unit
                        })
                    } else {
                        self.error(
                            Diagnostic::error(
                                format!("the bounds of field `{}` have different units", name.name),
                                lo.span,
                                format!("this is `{}`", lo.unit),
                            )
                            .with_secondary(hi.span, format!("this is `{}`", hi.unit)),
                        );
                        None
                    }
                }
                _ => None,
            };
            // An empty or reversed domain is the error; the uses of the spatial variable stay
            // silent (its unit, taken from `0 .. 0`, would be wrong and cascade).
            let mut var_unit = var_unit;
            if let (Some(lo), Some(hi)) = (&lo, &hi)
                && let (Some(a), Some(b)) = (self.constant_value(lo), self.constant_value(hi))
                && a.partial_cmp(&b) != Some(std::cmp::Ordering::Less)
            {
                let what = if a == b { "empty" } else { "reversed" };
                self.error(
                    Diagnostic::error(
                        format!("the domain of field `{}` is {what}", name.name),
                        lower.span.to(upper.span),
                        format!("from {a} to {b}"),
                    )
                    .with_help(format!(
                        "write the domain from its smaller bound to its larger one: `{}({} in 0 .. L)` with L > 0",
                        name.name, var.name
                    )),
                );
                var_unit = None;
            }
            self.field_var_units.push(var_unit);
            self.field_bounds.push(lo.clone().zip(hi.clone()));
            let basis_modes = match basis {
                None => {
                    self.error(
                        Diagnostic::error(
                            format!("field `{}` has no basis", name.name),
                            name.span,
                            "needs a basis for the assumed-mode expansion",
                        )
                        .with_help(
                            "add `basis cantilever modes 2` (or `basis polynomial modes N`)",
                        ),
                    );
                    None
                }
                Some(clause) => {
                    let basis = match Basis::from_name(clause.basis.name.as_str()) {
                        Some(basis) => Some(basis),
                        None => {
                            let other = clause.basis.name.as_str();
                            let mut d = Diagnostic::error(
                                format!("unknown basis `{other}`"),
                                clause.basis.span,
                                "not a basis",
                            )
                            .with_note("the bases are `cantilever`, `polynomial` and `jacobi`");
                            if let Some(best) = suggest(other, Basis::ALL.iter().map(|b| b.name()))
                            {
                                d = d.with_help(format!("did you mean `{best}`?"));
                            }
                            self.error(d);
                            None
                        }
                    };
                    let modes = self.mode_count(&clause.modes, "the number of modes");
                    let above = match &clause.quasi_static_above {
                        None => Some(None),
                        Some(e) => self.quasi_static_above(e).map(Some),
                    };
                    basis.zip(modes).zip(above).map(|((b, m), a)| (b, m, a))
                }
            };
            let _ = f;
            out.push(match (lo, hi, var_unit, basis_modes, self.field_units[f]) {
                (
                    Some(lower),
                    Some(upper),
                    Some(var_unit),
                    Some((basis, modes, quasi_static_above)),
                    Some(unit),
                ) => Some(FieldDecl {
                    name: name.name.clone(),
                    var: var.name.clone(),
                    lower,
                    upper,
                    unit,
                    var_unit,
                    basis,
                    modes,
                    quasi_static_above,
                    description: text(description),
                    span: stmt.span,
                }),
                _ => None,
            });
        }
        out
    }

    /// The K of `quasi_static above K`: a whole number from 0 (every mode quasi-static) to
    /// the most modes a field may have, written as a literal.
    fn quasi_static_above(&mut self, e: &Expr) -> Option<usize> {
        let text = match &e.strip_parens().kind {
            ExprKind::Number(text) => text.clone(),
            _ => String::new(),
        };
        match text.parse::<usize>() {
            Ok(n) if n <= crate::fields::MAX_MODES => Some(n),
            _ => {
                self.error(
                    Diagnostic::error(
                        format!(
                            "`quasi_static above` takes a mode number from 0 to {}, found `{}`",
                            crate::fields::MAX_MODES,
                            if text.is_empty() { "an expression" } else { text.as_str() }
                        ),
                        e.span,
                        "not a mode number",
                    )
                    .with_help(
                        "write the number of modes that keep their inertia, as in `modes 32 quasi_static above 4`",
                    ),
                );
                None
            }
        }
    }

    /// A positive whole number written as a literal.
    fn mode_count(&mut self, e: &Expr, what: &str) -> Option<usize> {
        match &e.strip_parens().kind {
            ExprKind::Number(text) => match text.parse::<usize>() {
                Ok(n) if (1..=crate::fields::MAX_MODES).contains(&n) => Some(n),
                _ => {
                    self.error(Diagnostic::error(
                        format!(
                            "{what} must be a whole number from 1 to {}, found `{text}`",
                            crate::fields::MAX_MODES
                        ),
                        e.span,
                        "not a valid count",
                    ));
                    None
                }
            },
            _ => {
                self.error(Diagnostic::error(
                    format!("{what} must be a whole number"),
                    e.span,
                    "not a number literal",
                ));
                None
            }
        }
    }

    pub(super) fn variants(
        &mut self,
        key: &Ident,
        lower: &Expr,
        upper: &Expr,
        span: Span,
        no_fields: bool,
    ) -> Option<(usize, usize)> {
        if key.name != "modes" {
            let mut d = Diagnostic::error(
                format!("unknown variant key `{}`", key.name),
                key.span,
                "cannot vary",
            )
            .with_note("only the number of modes can vary: `variants modes = 1 .. 6`");
            if let Some(best) = suggest(&key.name, ["modes"].into_iter()) {
                d = d.with_help(format!("did you mean `{best}`?"));
            }
            self.error(d);
            return None;
        }
        let lo = self.mode_count(lower, "the lowest mode count");
        let hi = self.mode_count(upper, "the highest mode count");
        let (lo, hi) = (lo?, hi?);
        if lo > hi {
            self.error(
                Diagnostic::error(
                    format!("empty range of variants: {lo} .. {hi}"),
                    lower.span.to(upper.span),
                    "the lower bound exceeds the upper",
                )
                .with_help(format!("write `{hi} .. {lo}`")),
            );
            return None;
        }
        if no_fields {
            self.error(
                Diagnostic::error("`variants modes` needs a field", span, "no field to vary")
                    .with_note("the variants differ in the number of modes of the model's fields"),
            );
            return None;
        }
        Some((lo, hi))
    }

    pub(super) fn coords(
        &mut self,
        slots: &[CoordSlot],
        statements: &[Stmt],
    ) -> Vec<Option<CoordDecl>> {
        let mut rates: Vec<Option<(RExpr, Span)>> = vec![None; slots.len()];
        for stmt in statements {
            let StmtKind::Initial { target, value } = &stmt.kind else {
                continue;
            };
            let coord = match &target.strip_parens().kind {
                ExprKind::Call { func, args }
                    if matches!(&func.kind, ExprKind::Name(n) if n == "der") && args.len() == 1 =>
                {
                    match &args[0].strip_parens().kind {
                        ExprKind::Name(n) => Some((n.clone(), None)),
                        ExprKind::Index { name, index } => {
                            Some((name.name.clone(), Some((name, index))))
                        }
                        _ => None,
                    }
                }
                _ => None,
            };
            let Some((coord, member)) = coord else {
                self.error(
                    Diagnostic::error("`initial` sets the initial rate of a coordinate", target.span, "expected `der(NAME)`")
                        .with_help(match &target.strip_parens().kind {
                            ExprKind::Name(n) => format!("write `initial der({n}) = ...` for its rate; its initial value goes in its declaration, `coord {n} = ...`"),
                            _ => "write `initial der(NAME) = ...`; initial values go in the declaration, `coord NAME = ...`".to_string(),
                        }),
                );
                continue;
            };
            let symbol = match member {
                Some((name, index)) => match self.member(name, index) {
                    Some(slot) => Some(Symbol::Coord(slot)),
                    None => continue,
                },
                None => self.symbols.get(&coord).map(|e| e.symbol),
            };
            let i = match symbol {
                Some(Symbol::Coord(i)) => i,
                Some(Symbol::Poisoned) => continue,
                Some(Symbol::Family(_) | Symbol::Element(_)) => {
                    if let Some(d) = self.family_misuse(&coord, target.span) {
                        self.error(d);
                    }
                    continue;
                }
                Some(_) => {
                    self.error(Diagnostic::error(
                        format!("`initial der({coord})`: `{coord}` is not a coordinate or charge"),
                        target.span,
                        "not a coordinate",
                    ).with_note("initial rates are given for `coord` and `charge` only; a `state` has its initial value in its declaration"));
                    continue;
                }
                None => {
                    let candidates: Vec<String> = self.symbols.keys().cloned().collect();
                    let mut d = Diagnostic::error(
                        format!("unknown name `{coord}`"),
                        target.span,
                        "not defined",
                    );
                    if let Some(best) = suggest(&coord, candidates.iter().map(String::as_str)) {
                        d = d.with_help(format!("did you mean `{best}`?"));
                    }
                    self.error(d);
                    continue;
                }
            };
            let coord = self.written(i, &coord);
            let Some(mut value) = self.expr(value, Ctx::constant("an initial value")) else {
                continue;
            };
            if let Some(unit) = self.coord_units[i] {
                let rate = unit.div(&Unit::symbol("s").expect("base unit"));
                if is_number_literal(&value) {
                    set_unit(&mut value, rate);
                } else if !self.expect_unit(
                    &value,
                    &rate,
                    &format!("the initial rate of `{coord}`"),
                ) {
                    continue;
                }
            }
            if let Some((_, first)) = &rates[i] {
                let first = *first;
                self.error(
                    Diagnostic::error(
                        format!("the initial rate of `{coord}` is given twice"),
                        stmt.span,
                        "again here",
                    )
                    .with_secondary(first, "first given here"),
                );
                continue;
            }
            rates[i] = Some((value, stmt.span));
        }
        let mut out = Vec::new();
        // Whether the initial value of the family being declared checked (for every index).
        let mut family_checked: Option<(usize, bool)> = None;
        for (i, slot) in slots.iter().enumerate() {
            let (name, init, description, kind) = match &slot.stmt.kind {
                StmtKind::Coord {
                    name,
                    init,
                    description,
                    ..
                } => (name, init, description, CoordKind::Mechanical),
                StmtKind::Charge {
                    name,
                    init,
                    description,
                    ..
                } => (name, init, description, CoordKind::Charge),
                _ => continue,
            };
            let Some(unit) = self.coord_units[i] else {
                out.push(None);
                continue;
            };
            let (coord_name, init) = match slot.member {
                None => (
                    name.name.clone(),
                    self.initial(init, unit, &name.name, name.span),
                ),
                Some(k) => {
                    let var = range_of(slot.stmt)
                        .and_then(|r| r.var.as_ref())
                        .map(|v| v.name.clone());
                    let written = format!("{}[{k}]", name.name);
                    // The initial value is checked once for the whole family, then evaluated
                    // with each member's index.
                    let checked = match family_checked {
                        Some((stmt, ok)) if stmt == slot.stmt_index => ok,
                        _ => {
                            self.symbolic += 1;
                            let ok = self
                                .with_index(var.as_deref(), None, |this| {
                                    this.family_initial(init, unit, &name.name, name.span)
                                })
                                .is_some();
                            self.symbolic -= 1;
                            family_checked = Some((slot.stmt_index, ok));
                            ok
                        }
                    };
                    let init = if checked {
                        self.expanding += 1;
                        let init = self.with_index(var.as_deref(), Some(k), |this| {
                            this.family_initial(init, unit, &written, name.span)
                        });
                        self.expanding -= 1;
                        init
                    } else {
                        None
                    };
                    (format!("{}_{k}", name.name), init)
                }
            };
            let rate_unit = unit.div(&Unit::symbol("s").expect("base unit"));
            let init_rate = rates[i]
                .take()
                .map_or_else(|| zero(name.span, rate_unit), |(e, _)| e);
            out.push(init.map(|init| CoordDecl {
                name: coord_name,
                kind,
                unit,
                init,
                init_rate,
                description: text(description),
                span: slot.stmt.span,
            }));
        }
        out
    }

    /// The initial value of a member of a family: as [`Self::initial`], except that a value
    /// written with numbers and the index alone (`0.01*i`) is in the declared unit, as a bare
    /// number is.
    fn family_initial(
        &mut self,
        init: &Option<Expr>,
        unit: Unit,
        name: &str,
        span: Span,
    ) -> Option<RExpr> {
        let Some(e) = init else {
            return Some(zero(span, unit));
        };
        let mut value = self.expr(e, Ctx::constant("an initial value"))?;
        if is_numeric(&value) {
            set_unit(&mut value, unit);
            return Some(value);
        }
        self.expect_unit(&value, &unit, &format!("the initial value of `{name}`"))
            .then_some(value)
    }

    fn initial(
        &mut self,
        init: &Option<Expr>,
        unit: Unit,
        name: &str,
        span: Span,
    ) -> Option<RExpr> {
        match init {
            None => Some(zero(span, unit)),
            Some(e) => {
                let mut value = self.expr(e, Ctx::constant("an initial value"))?;
                if is_number_literal(&value) {
                    set_unit(&mut value, unit);
                    return Some(value);
                }
                self.expect_unit(&value, &unit, &format!("the initial value of `{name}`"))
                    .then_some(value)
            }
        }
    }

    pub(super) fn extras(&mut self, stmts: &[&Stmt], which: &str) -> Vec<Option<ExtraDecl>> {
        let mut out = Vec::new();
        for (i, stmt) in stmts.iter().enumerate() {
            let (StmtKind::State {
                name,
                init,
                description,
                ..
            }
            | StmtKind::Algebraic {
                name,
                init,
                description,
                ..
            }) = &stmt.kind
            else {
                continue;
            };
            let unit = if which == "state" {
                self.state_units[i]
            } else {
                self.algebraic_units[i]
            };
            let Some(unit) = unit else {
                out.push(None);
                continue;
            };
            let init = self.initial(init, unit, &name.name, name.span);
            out.push(init.map(|init| ExtraDecl {
                name: name.name.clone(),
                unit,
                init,
                description: text(description),
                span: stmt.span,
            }));
        }
        out
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn generalised(
        &mut self,
        target: &Ident,
        index: Option<&Expr>,
        expr: &Expr,
        allow: &Option<ast::AllowUnits>,
        kind: CoordKind,
        coords: &[Option<CoordDecl>],
        span: Span,
    ) -> Option<Generalised> {
        let (statement, wanted) = match kind {
            CoordKind::Mechanical => ("force", "a mechanical coordinate (`coord`)"),
            CoordKind::Charge => ("voltage", "a charge"),
        };
        let resolved = self.expr(expr, Ctx::TOP);
        let symbol = match index {
            Some(index) => Some(Symbol::Coord(self.member(target, index)?)),
            None => self.symbols.get(&target.name).map(|e| e.symbol),
        };
        let i = match symbol {
            Some(Symbol::Coord(i)) => i,
            Some(Symbol::Poisoned) => return None,
            Some(Symbol::Family(_) | Symbol::Element(_)) => {
                let d = self.family_misuse(&target.name, target.span)?;
                self.error(d.with_note(format!("`{statement}` acts on one coordinate")));
                return None;
            }
            Some(symbol) => {
                let what = match symbol {
                    Symbol::Param(_) => "a parameter",
                    Symbol::Let(_) => "a let",
                    Symbol::State(_) => "a state",
                    Symbol::Algebraic(_) => "an algebraic variable",
                    Symbol::Field(_) => "a field",
                    Symbol::Modal(_) => "a modal coordinate",
                    _ => "not a coordinate",
                };
                let mut d = Diagnostic::error(
                    format!(
                        "`{statement}` acts on {wanted}, but `{}` is {what}",
                        target.name
                    ),
                    target.span,
                    what,
                );
                if matches!(symbol, Symbol::Field(_) | Symbol::Modal(_)) {
                    d = d.with_note("distributed forces on a field are not supported; write their work or dissipation with `integral`");
                }
                self.error(d);
                return None;
            }
            None => {
                let candidates: Vec<String> = self
                    .symbols
                    .iter()
                    .filter(|(_, e)| matches!(e.symbol, Symbol::Coord(_) | Symbol::Family(_)))
                    .map(|(n, _)| n.clone())
                    .collect();
                let mut d = Diagnostic::error(
                    format!("unknown coordinate `{}`", target.name),
                    target.span,
                    "not defined",
                );
                if let Some(best) = suggest(&target.name, candidates.iter().map(String::as_str)) {
                    d = d.with_help(format!("did you mean `{best}`?"));
                }
                self.error(d);
                return None;
            }
        };
        let written = self.written(i, &target.name);
        let actual_kind = coords.get(i).and_then(Option::as_ref).map(|c| c.kind);
        let declared_charge = self.coord_units[i] == Some(unit_c()) && actual_kind.is_none();
        let actual_kind = actual_kind.unwrap_or(if declared_charge {
            CoordKind::Charge
        } else {
            CoordKind::Mechanical
        });
        if actual_kind != kind {
            let d = match kind {
                CoordKind::Mechanical => Diagnostic::error(
                    format!(
                        "`force` acts on a mechanical coordinate, but `{}` is a charge",
                        written
                    ),
                    target.span,
                    "a charge",
                )
                .with_help(format!(
                    "a source in the circuit of `{}` is written `voltage {} = ...`",
                    written, written
                )),
                CoordKind::Charge => Diagnostic::error(
                    format!(
                        "`voltage` acts on a charge, but `{}` is a mechanical coordinate",
                        written
                    ),
                    target.span,
                    "a mechanical coordinate",
                )
                .with_help(format!(
                    "a generalised force on `{}` is written `force {} = ...`",
                    written, written
                )),
            };
            self.error(d);
            return None;
        }
        let resolved = resolved?;
        if allow.is_none() {
            let coord_unit = self.coord_units[i]?;
            let (wanted, what) = match kind {
                CoordKind::Mechanical => (
                    Unit::symbol("J").expect("known unit").div(&coord_unit),
                    format!("a force on `{}`", written),
                ),
                CoordKind::Charge => (
                    Unit::symbol("V").expect("known unit"),
                    format!("a voltage on `{}`", written),
                ),
            };
            if !Self::same_unit(&resolved, &wanted) {
                let mut d = Diagnostic::error(
                    format!(
                        "{what} must have unit `{wanted}`, found `{}`",
                        resolved.unit
                    ),
                    resolved.span,
                    format!("this is `{}`", resolved.unit),
                );
                if kind == CoordKind::Mechanical {
                    d = d.with_note(if coord_unit.is_dimensionless() {
                        format!("`{}` is dimensionless (an angle), so its generalised force is a torque, in `J` = `N*m`", written)
                    } else {
                        format!("the generalised force on a coordinate in `{coord_unit}` is in `J` per `{coord_unit}`")
                    });
                    d = d.with_help("convert it (a force through a lever arm or a screw is the force times the arm), or waive the check with `allow units \"reason\"`");
                }
                self.error(d);
                return None;
            }
        }
        Some(Generalised {
            coord: i,
            expr: resolved,
            allow_units: reason(allow),
            span,
        })
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn structure(
        &mut self,
        coords: &[Option<CoordDecl>],
        fields: &[Option<FieldDecl>],
        energies: &[EnergyTerm],
        states: &[Option<ExtraDecl>],
        algebraics: &[Option<ExtraDecl>],
        equations: &[EquationDecl],
        state_stmts: &[&Stmt],
        algebraic_stmts: &[&Stmt],
        statements: &[Stmt],
    ) {
        // Every coordinate and field must appear in an energy or the dissipation function,
        // otherwise its Lagrange equation is empty. The check is skipped when an energy
        // statement failed, to avoid a cascade.
        let energy_count = statements
            .iter()
            .filter(|s| matches!(s.kind, StmtKind::Energy { .. }))
            .count();
        if energy_count == energies.len() && !self.duplicates {
            let mut facts = Facts::default();
            for term in energies {
                let f = self.facts(&term.expr);
                facts.coords.extend(f.coords);
                facts.fields.extend(f.fields);
            }
            for (i, coord) in coords.iter().enumerate() {
                let Some(coord) = coord else { continue };
                if facts.coords.contains(&i) {
                    continue;
                }
                let what = if coord.kind == CoordKind::Charge {
                    "charge"
                } else {
                    "coordinate"
                };
                let name = &self.written(i, &coord.name);
                self.error(
                    Diagnostic::error(format!("{what} `{name}` has no equation"), coord.span, format!("`{name}` is declared here"))
                        .with_note(format!("`{name}` appears in no energy and no dissipation function, so its Lagrange equation is empty"))
                        .with_help(format!("add a term with `{name}` or `der({name})` to `kinetic`, `potential`, `magnetic`, `electric` or `dissipation`, or remove it")),
                );
            }
            for (f, field) in fields.iter().enumerate() {
                let Some(field) = field else { continue };
                if !facts.fields.contains(&f) {
                    let name = &field.name;
                    self.error(
                        Diagnostic::error(format!("field `{name}` has no equation"), field.span, format!("`{name}` is declared here"))
                            .with_note(format!("`{name}` appears in no energy and no dissipation function"))
                            .with_help(format!("add its kinetic energy, e.g. `kinetic = 1/2*integral(rho*A*der({name})^2, {})`", field.var)),
                    );
                }
            }
        }
        // Every state needs its rate and every algebraic its value from the equations; the
        // check is skipped when an equation failed, to avoid a cascade.
        let equation_count = statements
            .iter()
            .filter(|s| matches!(s.kind, StmtKind::Equation { .. }))
            .count();
        if equation_count == equations.len() && !self.duplicates {
            let mut facts = Facts::default();
            for e in equations {
                let (l, r) = (self.facts(&e.lhs), self.facts(&e.rhs));
                facts.merge(&l);
                facts.merge(&r);
            }
            for (i, state) in states.iter().enumerate() {
                let Some(state) = state else { continue };
                if !facts.der_states.contains(&i) {
                    let name = &state.name;
                    self.error(
                        Diagnostic::error(
                            format!("state `{name}` has no `der({name})` in any equation"),
                            state.span,
                            format!("`{name}` is declared here"),
                        )
                        .with_note("the equations must determine the rate of a state; a variable without a rate is algebraic")
                        .with_help(format!("write its equation with `der({name})`, or declare it `algebraic`")),
                    );
                }
            }
            for (i, algebraic) in algebraics.iter().enumerate() {
                let Some(algebraic) = algebraic else { continue };
                if !facts.algebraics.contains(&i) {
                    let name = &algebraic.name;
                    self.error(
                        Diagnostic::error(
                            format!("algebraic `{name}` appears in no equation"),
                            algebraic.span,
                            format!("`{name}` is declared here"),
                        )
                        .with_help(format!("add an `equation` that determines `{name}`")),
                    );
                }
            }
        }
        let unknowns = states.len() + algebraics.len();
        if equations.len() != unknowns
            && equations.len()
                == statements
                    .iter()
                    .filter(|s| matches!(s.kind, StmtKind::Equation { .. }))
                    .count()
        {
            let plural =
                |n: usize, word: &str| format!("{n} {word}{}", if n == 1 { "" } else { "s" });
            let mut d = Diagnostic::error(
                format!(
                    "{} for {} (`state` and `algebraic`)",
                    plural(equations.len(), "`equation`"),
                    plural(unknowns, "extra unknown"),
                ),
                equations.last().map_or_else(
                    || {
                        state_stmts
                            .iter()
                            .chain(algebraic_stmts)
                            .next()
                            .map_or(Span::default(), |s| s.span)
                    },
                    |e| e.span,
                ),
                if equations.len() > unknowns {
                    "one equation too many"
                } else {
                    "more unknowns than equations"
                },
            );
            for s in state_stmts.iter().chain(algebraic_stmts) {
                d = d.with_secondary(s.span, "an unknown");
            }
            for e in equations.iter().rev().skip(1) {
                d = d.with_secondary(e.span, "an equation");
            }
            if equations.len() > unknowns {
                d.primary.message = "an equation without its unknown".into();
            }
            self.error(
                d.with_note("each `state` and each `algebraic` needs exactly one `equation`"),
            );
        }
    }
}

impl Resolver {
    /// Resolves `when LHS < RHS: reinit TARGET = VALUE, ...`: the condition's sides share a
    /// unit, every target is a coordinate, its rate or a user state, given a value of its unit
    /// once.
    pub(super) fn when(
        &mut self,
        lhs: &Expr,
        greater: bool,
        rhs: &Expr,
        resets: &[ast::Reinit],
        span: Span,
    ) -> Option<WhenDecl> {
        let (l, r) = (self.expr(lhs, Ctx::TOP), self.expr(rhs, Ctx::TOP));
        let (Some(l), Some(r)) = (l, r) else {
            return None;
        };
        if !(Self::same_unit(&l, &r.unit) || Self::same_unit(&r, &l.unit)) {
            self.error(
                Diagnostic::error(
                    format!(
                        "the sides of a `when` condition must have the same unit, found `{}` and `{}`",
                        l.unit, r.unit
                    ),
                    l.span,
                    format!("this is `{}`", l.unit),
                )
                .with_secondary(r.span, format!("this is `{}`", r.unit)),
            );
            return None;
        }
        let mut out = Vec::new();
        let mut ok = true;
        for reset in resets {
            let Some((target, unit, name)) = self.reset_target(&reset.target) else {
                ok = false;
                continue;
            };
            let span = reset.target.span.to(reset.value.span);
            if let Some(first) = out.iter().find(|d: &&ResetDecl| d.target == target) {
                self.error(
                    Diagnostic::error(
                        format!("`{name}` is reset twice by one event"),
                        span,
                        "again here",
                    )
                    .with_secondary(first.span, "first here"),
                );
                ok = false;
                continue;
            }
            let Some(mut value) = self.expr(&reset.value, Ctx::TOP) else {
                ok = false;
                continue;
            };
            if let Some(unit) = unit {
                if is_number_literal(&value) {
                    set_unit(&mut value, unit);
                } else if !self.expect_unit(&value, &unit, &format!("the new value of `{name}`")) {
                    ok = false;
                    continue;
                }
            }
            out.push(ResetDecl {
                target,
                value,
                span,
            });
        }
        ok.then_some(WhenDecl {
            lhs: l,
            rhs: r,
            greater,
            resets: out,
            span,
        })
    }

    /// The state a `reinit` sets, its unit (when known) and its name as written.
    fn reset_target(&mut self, target: &Expr) -> Option<(ResetTarget, Option<Unit>, String)> {
        let (inner, rate) = match &target.strip_parens().kind {
            ExprKind::Call { func, args }
                if matches!(&func.kind, ExprKind::Name(n) if n == "der") && args.len() == 1 =>
            {
                (args[0].strip_parens(), true)
            }
            _ => (target.strip_parens(), false),
        };
        let (name, member) = match &inner.kind {
            ExprKind::Name(n) => (n.clone(), None),
            ExprKind::Index { name, index } => (name.name.clone(), Some((name, index))),
            _ => (String::new(), None),
        };
        let invalid = |this: &mut Self, message: String, label: &str| {
            this.error(
                Diagnostic::error(message, target.span, label.to_string()).with_help(
                    "`reinit` sets a coordinate (`x`), its rate (`der(x)`) or a `state`",
                ),
            );
            None
        };
        if name.is_empty() {
            return invalid(
                self,
                "`reinit` needs a state to set".to_string(),
                "expected `NAME` or `der(NAME)`",
            );
        }
        let symbol = match member {
            Some((family, index)) => Some(Symbol::Coord(self.member(family, index)?)),
            None => self.symbols.get(&name).map(|e| e.symbol),
        };
        let coord = match symbol {
            Some(Symbol::Coord(i)) => self.written(i, &name),
            _ => name.clone(),
        };
        let written = if rate { format!("der({coord})") } else { coord };
        match symbol {
            Some(Symbol::Family(_) | Symbol::Element(_)) => {
                let d = self.family_misuse(&name, inner.span)?;
                self.error(d);
                None
            }
            Some(Symbol::Coord(i)) => {
                let unit = self.coord_units[i];
                if rate {
                    let per_second = Unit::symbol("s").expect("base unit");
                    Some((
                        ResetTarget::Rate(i),
                        unit.map(|u| u.div(&per_second)),
                        written,
                    ))
                } else {
                    Some((ResetTarget::Coord(i), unit, written))
                }
            }
            Some(Symbol::State(i)) if !rate => {
                Some((ResetTarget::State(i), self.state_units[i], written))
            }
            Some(Symbol::Poisoned) => None,
            Some(Symbol::Algebraic(_)) => invalid(
                self,
                format!("`{name}` is an algebraic unknown: its equation decides its value"),
                "cannot be reset",
            ),
            Some(_) => invalid(
                self,
                format!("`{written}` is not a state that an event can reset"),
                "not a coordinate, rate or state",
            ),
            None => {
                let candidates: Vec<String> = self.symbols.keys().cloned().collect();
                let mut d =
                    Diagnostic::error(format!("unknown name `{name}`"), target.span, "not defined");
                if let Some(best) = suggest(&name, candidates.iter().map(String::as_str)) {
                    d = d.with_help(format!("did you mean `{best}`?"));
                }
                self.error(d);
                None
            }
        }
    }
}
