//! Indexed families of coordinates (`coord x[1 .. N]`), their members (`x[k]`) and sums
//! (`sum(i in A .. B, E)`).
//!
//! Bounds and indices are whole numbers known when the model is compiled: literals, lets of
//! them and the variables of enclosing sums, combined by `+ - *` and exact `/`. A parameter
//! is refused, since `--set` could change it and the model's structure (how many coordinates,
//! how many terms) must not change with a parameter value.
//!
//! A sum is checked once with its index unknown, so that an error in its summand is reported
//! once and not once per term; it is then expanded term by term with the index's values, where
//! an index outside its family's range is the only new error. The resolved model has no sums
//! and no families left: its trees are those of the same model written out, member `x[k]`
//! being the coordinate `x_k`.

use super::decls::zero;
use super::expr::{BUILTIN_NAMES, Ctx, node};
use super::model::{Builtin, RExpr, RExprKind};
use super::{Entry, Resolver, Symbol, suggest};
use crate::diagnostics::{Diagnostic, Span};
use crate::syntax::ast::{BinOp, Expr, ExprKind, Ident, IndexRange, Stmt, StmtKind};
use crate::units::Unit;

/// The most coordinates that the indexed families of one model may have together.
pub const MAX_FAMILY_MEMBERS: usize = 100_000;

/// The most syntax nodes that expanding the sums of one model may produce (a chain of
/// 6 400 masses needs about 300 000, one of 40 000 masses about this many): a bound on the
/// memory (a few hundred MB) and time of sums whose ranges are far larger than any model
/// needs.
pub const MAX_EXPANSION: usize = 2_000_000;

/// A chain of `+` of fewer terms than this is built left-leaning, like the same sum written
/// out; a longer one as a balanced tree (as the parser builds long written chains).
const BALANCE_FROM: usize = 32;

/// An indexed family of coordinates: `coord x[lower .. upper]`.
#[derive(Clone, Debug)]
pub(super) struct Family {
    pub(super) name: String,
    pub(super) lower: i64,
    pub(super) upper: i64,
    /// The coordinate of the first member.
    pub(super) first: usize,
    /// The family's name in its declaration.
    pub(super) span: Span,
}

/// The variable of an enclosing sum (or of a family's initial value) and its current value:
/// `None` while the summand is checked for every index at once.
#[derive(Clone, Debug)]
pub(super) struct Binding {
    pub(super) name: String,
    pub(super) value: Option<i64>,
}

/// A let as a whole number, evaluated on demand.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(super) enum LetWhole {
    Unknown,
    /// Being evaluated (a cycle reaches it again).
    Busy,
    Whole(i64),
    /// Not a whole number, with the reason.
    Not(String),
}

/// One coordinate of the model: a `coord` or `charge` statement, or one member of a family.
#[derive(Clone, Copy, Debug)]
pub(super) struct CoordSlot<'s> {
    pub(super) stmt: &'s Stmt,
    /// The statement's position among the `coord` and `charge` statements.
    pub(super) stmt_index: usize,
    /// The member's index, for a member of a family.
    pub(super) member: Option<i64>,
}

/// The result of evaluating a whole number: `Ok(None)` when it depends on a sum variable
/// whose value is not fixed (the summand's check), `Err(None)` for an error reported already.
type Whole = Result<Option<i64>, Option<Box<Diagnostic>>>;

/// The note shared by the errors of bounds and indices.
const WHOLE_NOTE: &str = "bounds and indices are whole numbers known when the model is compiled: \
                          numbers, lets of them and the variables of enclosing sums, with `+ - *` \
                          and exact `/`";

/// The index range of a `coord` or `charge` statement.
pub(super) fn range_of(stmt: &Stmt) -> Option<&IndexRange> {
    match &stmt.kind {
        StmtKind::Coord { range, .. } | StmtKind::Charge { range, .. } => range.as_ref(),
        _ => None,
    }
}

/// The number of syntax nodes of `e` (what expanding it once costs).
fn ast_size(e: &Expr) -> usize {
    1 + match &e.kind {
        ExprKind::Number(_) | ExprKind::Name(_) => 0,
        ExprKind::Neg(a) | ExprKind::Paren(a) => ast_size(a),
        ExprKind::Binary(_, a, b) => ast_size(a) + ast_size(b),
        ExprKind::Call { func, args } => ast_size(func) + args.iter().map(ast_size).sum::<usize>(),
        ExprKind::Integral {
            integrand, bounds, ..
        } => {
            ast_size(integrand)
                + bounds
                    .as_ref()
                    .map_or(0, |(a, b)| ast_size(a) + ast_size(b))
        }
        ExprKind::Index { index, .. } => ast_size(index),
        ExprKind::Sum {
            lower, upper, body, ..
        } => ast_size(lower) + ast_size(upper) + ast_size(body),
    }
}

/// `terms` added up, left-leaning for short sums and balanced for long ones; each node spans
/// `span` and has `unit`.
fn sum_tree(terms: Vec<RExpr>, span: Span, unit: Unit) -> RExpr {
    let add = |a: RExpr, b: RExpr| {
        node(
            RExprKind::Binary(BinOp::Add, Box::new(a), Box::new(b)),
            span,
            unit,
        )
    };
    fn balanced(mut terms: Vec<RExpr>, add: &impl Fn(RExpr, RExpr) -> RExpr) -> RExpr {
        if terms.len() == 1 {
            return terms.pop().expect("one term");
        }
        let right = terms.split_off(terms.len() / 2);
        add(balanced(terms, add), balanced(right, add))
    }
    if terms.len() >= BALANCE_FROM {
        return balanced(terms, &add);
    }
    let mut terms = terms.into_iter();
    let first = terms.next().expect("a sum tree has a term");
    terms.fold(first, add)
}

/// Whether `e` is written with numbers alone (and the index of a family, which is one):
/// `0.01*i`, `-(2 + 3)/4`.
pub(super) fn is_numeric(e: &RExpr) -> bool {
    match &e.kind {
        RExprKind::Num(..) => true,
        RExprKind::Neg(a) => is_numeric(a),
        RExprKind::Binary(_, a, b) => is_numeric(a) && is_numeric(b),
        _ => false,
    }
}

/// Whether a bracket's content that reads as a unit (`m`, `N*m`), for the hint that
/// units belong to declarations.
fn looks_like_unit(index: &Expr) -> bool {
    match &index.kind {
        ExprKind::Name(name) => Unit::symbol(name).is_some(),
        ExprKind::Binary(BinOp::Mul | BinOp::Div | BinOp::Pow, a, b) => {
            looks_like_unit(a) && (looks_like_unit(b) || matches!(b.kind, ExprKind::Number(_)))
        }
        ExprKind::Paren(inner) => looks_like_unit(inner),
        _ => false,
    }
}

impl Resolver {
    /// The current value of the sum variable `name`, if one is bound.
    fn binding(&self, name: &str) -> Option<Option<i64>> {
        self.bindings
            .iter()
            .rev()
            .find(|b| b.name == name)
            .map(|b| b.value)
    }

    /// A sum variable as an expression: its value, or a dimensionless stand-in (not a zero
    /// literal, which would take any unit) while the summand is checked.
    pub(super) fn bound_variable(&self, name: &str, span: Span) -> Option<RExpr> {
        let value = self.binding(name)?;
        Some(match value {
            Some(k) => node(RExprKind::Num(k as f64, k.to_string()), span, Unit::ONE),
            None => node(RExprKind::Num(1.0, name.to_string()), span, Unit::ONE),
        })
    }

    /// Runs `f` with the index variable `var`, if there is one, bound to `value`.
    pub(super) fn with_index<T>(
        &mut self,
        var: Option<&str>,
        value: Option<i64>,
        f: impl FnOnce(&mut Self) -> T,
    ) -> T {
        match var {
            Some(var) => self.with_binding(var, value, f),
            None => f(self),
        }
    }

    /// Runs `f` with `name` bound to `value`.
    fn with_binding<T>(
        &mut self,
        name: &str,
        value: Option<i64>,
        f: impl FnOnce(&mut Self) -> T,
    ) -> T {
        self.bindings.push(Binding {
            name: name.to_string(),
            value,
        });
        let out = f(self);
        self.bindings.pop();
        out
    }

    /// Evaluates a bound or an index; `what` names it in messages ("the first index of a
    /// sum"). `None` when it failed (reported), `Some(None)` when it depends on a sum variable
    /// without a value.
    pub(super) fn whole(&mut self, e: &Expr, what: &str) -> Option<Option<i64>> {
        match self.whole_value(e, what) {
            Ok(value) => Some(value),
            Err(Some(diagnostic)) => {
                self.error(*diagnostic);
                None
            }
            Err(None) => None,
        }
    }

    fn whole_value(&mut self, e: &Expr, what: &str) -> Whole {
        let err = |d: Diagnostic| Err(Some(Box::new(d)));
        match &e.kind {
            ExprKind::Number(text) => {
                let value: f64 = text.parse().unwrap_or(f64::NAN);
                if value.fract() == 0.0 && value.abs() <= 9.0e15 {
                    Ok(Some(value as i64))
                } else {
                    err(Diagnostic::error(
                        format!("{what} must be a whole number, found `{text}`"),
                        e.span,
                        "not a whole number",
                    ))
                }
            }
            ExprKind::Name(name) => self.whole_name(name, e.span, what),
            ExprKind::Paren(inner) => self.whole_value(inner, what),
            ExprKind::Neg(inner) => Ok(self.whole_value(inner, what)?.map(|v| -v)),
            ExprKind::Binary(op @ (BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div), a, b) => {
                let a = self.whole_value(a, what);
                let b = self.whole_value(b, what);
                let (Some(a), Some(b)) = (a?, b?) else {
                    return Ok(None);
                };
                let value = match op {
                    BinOp::Add => a.checked_add(b),
                    BinOp::Sub => a.checked_sub(b),
                    BinOp::Mul => a.checked_mul(b),
                    _ => {
                        if b == 0 {
                            return err(Diagnostic::error(
                                format!("{what} divides by zero"),
                                e.span,
                                "a division by zero",
                            ));
                        }
                        if a % b != 0 {
                            return err(Diagnostic::error(
                                format!("{what} must be a whole number, but this is {a}/{b}"),
                                e.span,
                                "not a whole number",
                            )
                            .with_note(WHOLE_NOTE));
                        }
                        Some(a / b)
                    }
                };
                match value {
                    Some(v) if v.abs() <= 9_000_000_000_000_000 => Ok(Some(v)),
                    _ => err(Diagnostic::error(
                        format!("{what} is too large"),
                        e.span,
                        "beyond 64-bit integers",
                    )),
                }
            }
            _ => err(Diagnostic::error(
                format!("{what} must be a whole number known when the model is compiled"),
                e.span,
                "not allowed in a bound or index",
            )
            .with_note(WHOLE_NOTE)),
        }
    }

    fn whole_name(&mut self, name: &str, span: Span, what: &str) -> Whole {
        let err = |d: Diagnostic| Err(Some(Box::new(d)));
        if let Some(value) = self.binding(name) {
            return Ok(value);
        }
        let Some(entry) = self.symbols.get(name).cloned() else {
            let candidates: Vec<String> = self
                .bindings
                .iter()
                .map(|b| b.name.clone())
                .chain(self.symbols.keys().cloned())
                .collect();
            let mut d = Diagnostic::error(format!("unknown name `{name}`"), span, "not defined");
            if let Some(best) = suggest(name, candidates.iter().map(String::as_str)) {
                d = d.with_help(format!("did you mean `{best}`?"));
            }
            if self.bindings.is_empty() {
                d = d.with_note(format!(
                    "an index variable is introduced by a sum, `sum({name} in 1 .. N, ...)`"
                ));
            }
            return err(d);
        };
        let what_it_is = match entry.symbol {
            Symbol::Let(i) => match self.let_whole(i) {
                Ok(value) => return Ok(Some(value)),
                Err(reason) => {
                    return err(Diagnostic::error(
                        format!("{what} must be a whole number, but the let `{name}` is not one"),
                        span,
                        "not a whole-number constant",
                    )
                    .with_secondary(entry.span, format!("defined here: {reason}"))
                    .with_note(WHOLE_NOTE));
                }
            },
            Symbol::Param(_) => {
                return err(Diagnostic::error(
                    format!("{what} must be known when the model is compiled, but `{name}` is a parameter"),
                    span,
                    "a parameter",
                )
                .with_secondary(entry.span, "defined here")
                .with_note("`--set` can change a parameter, and the number of coordinates and terms of a model cannot change with a parameter value")
                .with_help(format!("make it a constant of the model file: `let {name} = ...`")));
            }
            Symbol::Poisoned => return Err(None),
            Symbol::Coord(_) | Symbol::Element(_) | Symbol::Family(_) | Symbol::Modal(_) => {
                "a coordinate"
            }
            Symbol::State(_) => "a state",
            Symbol::Algebraic(_) => "an algebraic variable",
            Symbol::Field(_) => "a field",
        };
        err(Diagnostic::error(
            format!("{what} must be a whole number known when the model is compiled, but `{name}` is {what_it_is}"),
            span,
            what_it_is,
        )
        .with_note(WHOLE_NOTE))
    }

    /// The value of let `i` as a whole number, if it is one written with numbers (and other
    /// such lets), or why not. Sum variables are not visible in a let.
    fn let_whole(&mut self, i: usize) -> Result<i64, String> {
        match self.let_wholes.get(i).cloned() {
            Some(LetWhole::Whole(v)) => return Ok(v),
            Some(LetWhole::Not(reason)) => return Err(reason),
            Some(LetWhole::Busy) => return Err("it is defined in terms of itself".into()),
            Some(LetWhole::Unknown) => {}
            None => return Err("it did not resolve".into()),
        }
        self.let_wholes[i] = LetWhole::Busy;
        let (expr, unit) = self.let_asts[i].clone();
        let dimensionless = unit
            .as_deref()
            .is_none_or(|u| Unit::parse(u).is_ok_and(|u| u.is_dimensionless()));
        let bindings = std::mem::take(&mut self.bindings);
        let value = self.whole_value(&expr, "its value");
        self.bindings = bindings;
        let value = match value {
            Ok(Some(v)) if dimensionless => Ok(v),
            Ok(_) => Err("it has a unit".to_string()),
            Err(Some(d)) => Err(d.message),
            Err(None) => Err("it did not resolve".to_string()),
        };
        self.let_wholes[i] = match &value {
            Ok(v) => LetWhole::Whole(*v),
            Err(reason) => LetWhole::Not(reason.clone()),
        };
        value
    }

    /// Whether `var` may name the index of a sum or family: it must not be a name of the
    /// model, a built-in name, a spatial variable or the index of an enclosing sum. A clash is
    /// reported.
    pub(super) fn index_variable_ok(&mut self, var: &Ident) -> bool {
        let name = var.name.as_str();
        let known = self.symbols.contains_key(name) || self.binding(name).is_some();
        if !known
            && !BUILTIN_NAMES.contains(&name)
            && Builtin::from_name(name).is_none()
            && !self.field_vars.iter().any(|v| v == name)
        {
            return true;
        }
        let free = ["i", "j", "k", "l", "n"]
            .into_iter()
            .find(|c| !self.symbols.contains_key(*c) && self.binding(c).is_none())
            .map_or_else(String::new, |c| format!(", such as `{c}`"));
        if let Some(entry) = self.symbols.get(name) {
            if entry.symbol == Symbol::Poisoned {
                return false;
            }
            let span = entry.span;
            self.error(
                Diagnostic::error(
                    format!("the index variable `{name}` is already a name of the model"),
                    var.span,
                    "index variable",
                )
                .with_secondary(span, "defined here")
                .with_note("an index variable may not hide a name of the model")
                .with_help(format!("choose another name for the index{free}")),
            );
            return false;
        }
        if self.binding(name).is_some() {
            self.error(
                Diagnostic::error(
                    format!("`{name}` is already the index of an enclosing sum"),
                    var.span,
                    "index variable",
                )
                .with_help(format!("give the inner sum another index{free}")),
            );
            return false;
        }
        if BUILTIN_NAMES.contains(&name) || Builtin::from_name(name).is_some() {
            self.error(
                Diagnostic::error(
                    format!("`{name}` is built in and cannot be an index variable"),
                    var.span,
                    "index variable",
                )
                .with_help(format!("choose another name for the index{free}")),
            );
            return false;
        }
        if let Some(f) = self.field_vars.iter().position(|v| v == name) {
            let field = self.field_names[f].clone();
            self.error(
                Diagnostic::error(
                    format!(
                        "the index variable `{name}` is the spatial variable of field `{field}`"
                    ),
                    var.span,
                    "index variable",
                )
                .with_help(format!("choose another name for the index{free}")),
            );
            return false;
        }
        true
    }

    /// The coordinate of `name[index]`, reporting a name that is not a family and an index
    /// out of the family's range. While a summand is checked for every index at once, the
    /// family's first member stands for all.
    pub(super) fn member(&mut self, name: &Ident, index: &Expr) -> Option<usize> {
        let f = match self.symbols.get(&name.name).map(|e| (e.symbol, e.span)) {
            Some((Symbol::Family(f), _)) => f,
            Some((Symbol::Poisoned, _)) => return None,
            Some((_, declared)) => {
                let mut d = Diagnostic::error(
                    format!("`{}` is not an indexed family of coordinates", name.name),
                    name.span,
                    "indexed here",
                )
                .with_secondary(declared, "defined here")
                .with_note("only a family declared as `coord x[1 .. N]` or `charge q[1 .. N]` has members `x[k]`");
                if looks_like_unit(index) {
                    d = d.with_help("units in brackets belong to declarations: an initial value that is a bare number is in the declared unit, and a quantity with a unit is a `param`");
                }
                self.error(d);
                return None;
            }
            None => {
                let candidates: Vec<&str> = self.families.iter().map(|f| f.name.as_str()).collect();
                let mut d = Diagnostic::error(
                    format!("unknown family `{}`", name.name),
                    name.span,
                    "not defined",
                );
                if let Some(best) = suggest(&name.name, candidates.into_iter()) {
                    d = d.with_help(format!("did you mean `{best}`?"));
                }
                self.error(d);
                return None;
            }
        };
        let what = format!("an index of `{}`", name.name);
        let k = self.whole(index, &what)?;
        let (lower, upper, first) = {
            let family = &self.families[f];
            (family.lower, family.upper, family.first)
        };
        let Some(k) = k else {
            return Some(first);
        };
        if !(lower..=upper).contains(&k) {
            let family = self.families[f].clone();
            let (lo, hi) = (family.lower, family.upper);
            let mut d = Diagnostic::error(
                format!(
                    "index {k} is out of range for `{}[{lo} .. {hi}]`",
                    family.name
                ),
                index.span,
                format!("{k} is not in {lo} .. {hi}"),
            )
            .with_secondary(family.span, "the family is declared here");
            let values: Vec<String> = self
                .bindings
                .iter()
                .filter_map(|b| b.value.map(|v| format!("{} = {v}", b.name)))
                .collect();
            d = if values.is_empty() {
                d.with_help(format!(
                    "the members of `{}` are `{}[{lo}]` … `{}[{hi}]`",
                    family.name, family.name, family.name
                ))
            } else {
                d.with_note(format!("in the term with {}", values.join(", ")))
                    .with_help(format!(
                        "choose the range of the sum so that `{}[{index}]` stays in {lo} .. {hi} in every term",
                        family.name
                    ))
            };
            self.error(d);
            return None;
        }
        Some(first + usize::try_from(k - lower).ok()?)
    }

    /// `name[index]` in an expression: the member's coordinate.
    pub(super) fn indexed(
        &mut self,
        name: &Ident,
        index: &Expr,
        span: Span,
        ctx: Ctx,
    ) -> Option<RExpr> {
        let slot = self.member(name, index)?;
        if let Some(place) = ctx.constant {
            self.not_constant(
                &format!("{}[{index}]", name.name),
                "a coordinate",
                span,
                place,
            );
            return None;
        }
        Some(node(RExprKind::Coord(slot), span, self.coord_units[slot]?))
    }

    /// `sum(var in lower .. upper, body)`: checked once with the index unknown, then expanded
    /// term by term (unless this is that check, or a bound is not known yet).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn sum(
        &mut self,
        var: &Ident,
        lower: &Expr,
        upper: &Expr,
        body: &Expr,
        span: Span,
        ctx: Ctx,
    ) -> Option<RExpr> {
        let ok = self.index_variable_ok(var);
        let lo = self.whole(lower, "the first index of a sum");
        let hi = self.whole(upper, "the last index of a sum");
        let (lo, hi) = (lo?, hi?);
        if !ok {
            return None;
        }
        let name = var.name.as_str();
        let (Some(lo), Some(hi), 0) = (lo, hi, self.symbolic) else {
            // Within a summand's check: check this summand too, for every index at once.
            return self.with_binding(name, None, |this| this.expr(body, ctx));
        };
        // The summand is checked once (unless an enclosing sum's check did), so that its
        // errors are reported once and not once per term.
        let mut unit = None;
        if self.expanding == 0 {
            self.symbolic += 1;
            let checked = self.with_binding(name, None, |this| this.expr(body, ctx));
            self.symbolic -= 1;
            let checked = checked?;
            if checked.is_zero_literal() {
                return Some(zero(span, checked.unit));
            }
            unit = Some(checked.unit);
        }
        if hi < lo {
            return Some(zero(span, unit.unwrap_or(Unit::ONE)));
        }
        let count = usize::try_from(hi - lo).ok()?.saturating_add(1);
        let cost = count.saturating_mul(ast_size(body));
        if self.expanded.saturating_add(cost) > MAX_EXPANSION {
            if !self.expansion_reported {
                self.expansion_reported = true;
                self.error(
                    Diagnostic::error(
                        format!("sums too large: the model's sums would expand to more than {MAX_EXPANSION} operations"),
                        span,
                        format!("{count} terms of {} operations each", ast_size(body)),
                    )
                    .with_help("a model's sums may have a few hundred thousand terms in all"),
                );
            }
            return None;
        }
        self.expanded += cost;
        let mut terms = Vec::with_capacity(count);
        self.expanding += 1;
        let mut failed = false;
        for k in lo..=hi {
            match self.with_binding(name, Some(k), |this| this.expr(body, ctx)) {
                Some(term) => terms.push(term),
                None => {
                    failed = true;
                    break;
                }
            }
        }
        self.expanding -= 1;
        if failed {
            return None;
        }
        let unit = unit
            .or_else(|| terms.iter().find(|t| !t.is_zero_literal()).map(|t| t.unit))
            .unwrap_or(Unit::ONE);
        if terms.iter().all(RExpr::is_zero_literal) {
            return Some(zero(span, unit));
        }
        Some(sum_tree(terms, span, unit))
    }

    /// The coordinates of the model in order, one per `coord` or `charge` statement and one
    /// per member of a family; every name is bound to its coordinate (`Symbol::Coord` by
    /// position in the list), every family's name to the family and its members' names
    /// `x_k` to their coordinates as `Symbol::Element`.
    pub(super) fn declare_coordinates<'s>(
        &mut self,
        coord_stmts: &[&'s Stmt],
    ) -> Vec<CoordSlot<'s>> {
        let mut slots: Vec<CoordSlot<'s>> = Vec::new();
        let mut members = 0usize;
        for (j, stmt) in coord_stmts.iter().enumerate() {
            let (StmtKind::Coord { name, range, .. } | StmtKind::Charge { name, range, .. }) =
                &stmt.kind
            else {
                continue;
            };
            // The entry of this statement, unless the name is poisoned (defined twice).
            let own = self
                .symbols
                .get(&name.name)
                .is_some_and(|e| e.symbol == Symbol::Coord(j) && e.span == name.span);
            let Some(range) = range else {
                if own {
                    self.set_symbol(&name.name, Symbol::Coord(slots.len()));
                }
                slots.push(CoordSlot {
                    stmt,
                    stmt_index: j,
                    member: None,
                });
                continue;
            };
            let what = format!("the first index of `{}`", name.name);
            let lo = self.whole(&range.lower, &what).flatten();
            let what = format!("the last index of `{}`", name.name);
            let hi = self.whole(&range.upper, &what).flatten();
            let var_ok = range.var.as_ref().is_none_or(|v| self.index_variable_ok(v));
            let (Some(lo), Some(hi)) = (lo, hi) else {
                if own {
                    self.set_symbol(&name.name, Symbol::Poisoned);
                }
                continue;
            };
            let size = if hi >= lo {
                usize::try_from(hi - lo).ok().and_then(|s| s.checked_add(1))
            } else {
                Some(0)
            };
            let problem = if lo < 0 {
                Some((
                    format!("the indices of `{}` start at {lo}", name.name),
                    format!(
                        "its coordinates are named `{}_0`, `{}_1`, …: an index starts at 0 or more",
                        name.name, name.name
                    ),
                ))
            } else if size == Some(0) {
                Some((
                    format!("the family `{}` is empty: {lo} .. {hi}", name.name),
                    "a family has at least one member: its last index is at least its first"
                        .to_string(),
                ))
            } else if size.is_none_or(|s| members.saturating_add(s) > MAX_FAMILY_MEMBERS) {
                Some((
                    format!("the family `{}` is too large: {lo} .. {hi}", name.name),
                    format!(
                        "the families of a model have at most {MAX_FAMILY_MEMBERS} coordinates in all"
                    ),
                ))
            } else {
                None
            };
            if let Some((message, note)) = problem {
                self.error(Diagnostic::error(message, range.span, "this range").with_note(note));
                if own {
                    self.set_symbol(&name.name, Symbol::Poisoned);
                }
                continue;
            }
            if !own || !var_ok {
                continue;
            }
            let size = size.unwrap_or(0);
            members += size;
            let family = self.families.len();
            self.set_symbol(&name.name, Symbol::Family(family));
            self.families.push(Family {
                name: name.name.clone(),
                lower: lo,
                upper: hi,
                first: slots.len(),
                span: name.span,
            });
            for k in lo..=hi {
                let member = format!("{}_{k}", name.name);
                match self.symbols.get(&member) {
                    Some(entry) if entry.symbol != Symbol::Poisoned => {
                        let span = entry.span;
                        self.error(
                            Diagnostic::error(
                                format!("`{member}` is the name of the coordinate `{}[{k}]` of the family `{}`", name.name, name.name),
                                span,
                                "defined here",
                            )
                            .with_secondary(name.span, format!("the family `{}[{lo} .. {hi}]`", name.name))
                            .with_note(format!(
                                "the coordinates of the family are named `{}_{lo}` … `{}_{hi}` in results and equations",
                                name.name, name.name
                            ))
                            .with_help(format!("rename `{member}` or the family")),
                        );
                        self.duplicates = true;
                    }
                    Some(_) => {}
                    None => {
                        self.symbols.insert(
                            member,
                            Entry {
                                symbol: Symbol::Element(slots.len()),
                                span: name.span,
                            },
                        );
                    }
                }
                slots.push(CoordSlot {
                    stmt,
                    stmt_index: j,
                    member: Some(k),
                });
            }
        }
        slots
    }

    fn set_symbol(&mut self, name: &str, symbol: Symbol) {
        if let Some(entry) = self.symbols.get_mut(name) {
            entry.symbol = symbol;
        }
    }

    /// The error for a family's name used without an index, or a member's name `x_k` used
    /// where `x[k]` is meant; `None` for other symbols.
    pub(super) fn family_misuse(&self, name: &str, span: Span) -> Option<Diagnostic> {
        match self.symbols.get(name)?.symbol {
            Symbol::Family(f) => {
                let family = &self.families[f];
                Some(
                    Diagnostic::error(
                        format!(
                            "`{name}` is an indexed family of coordinates, `{name}[{} .. {}]`",
                            family.lower, family.upper
                        ),
                        span,
                        "a family",
                    )
                    .with_secondary(family.span, "declared here")
                    .with_help(format!(
                        "write one member, `{name}[{}]`, or a sum over them, `sum(i in {} .. {}, {name}[i])`",
                        family.lower, family.lower, family.upper
                    )),
                )
            }
            Symbol::Element(slot) => {
                let (family, k) = self.member_of(slot)?;
                Some(
                    Diagnostic::error(
                        format!("`{name}` is the member `{}[{k}]` of a family", family.name),
                        span,
                        "a member's name",
                    )
                    .with_secondary(family.span, "the family is declared here")
                    .with_note(format!(
                        "`{name}` is how results and equations name it; the model file writes `{}[{k}]`",
                        family.name
                    ))
                    .with_help(format!("write `{}[{k}]`", family.name)),
                )
            }
            _ => None,
        }
    }

    /// The family and index of a member's coordinate.
    fn member_of(&self, slot: usize) -> Option<(&Family, i64)> {
        let f = self
            .families
            .partition_point(|f| f.first <= slot)
            .checked_sub(1)?;
        let family = &self.families[f];
        let k = family.lower + i64::try_from(slot - family.first).ok()?;
        (k <= family.upper).then_some((family, k))
    }

    /// How coordinate `slot`, named `name`, is written in the model file: `x[3]` for a
    /// member of the family `x`, else its name.
    pub(super) fn written(&self, slot: usize, name: &str) -> String {
        match self.member_of(slot) {
            Some((family, k)) => format!("{}[{k}]", family.name),
            None => name.to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{ResetTarget, ResolvedModel, check};
    use super::*;

    fn ok(source: &str) -> ResolvedModel {
        match check(source) {
            Ok(model) => model,
            Err(d) => panic!("{}", crate::diagnostics::render(&d, "test.lm", source)),
        }
    }

    fn errors(source: &str) -> Vec<String> {
        match check(source) {
            Ok(model) => panic!("should fail:\n{}", model.summary()),
            Err(d) => d.into_iter().map(|d| d.message).collect(),
        }
    }

    const HEAD: &str = "model m\nlet N = 4\nparam k = 2 [N/m]\nparam mass = 1 [kg]\n";

    /// A chain of N masses: the family, its kinetic energy and the springs between them.
    fn chain(extra: &str) -> String {
        format!(
            "{HEAD}coord x[i in 1 .. N] [m] = 0.01*i\n\
             kinetic = sum(i in 1 .. N, mass/2*der(x[i])^2)\n\
             potential = sum(i in 1 .. N - 1, k/2*(x[i+1] - x[i])^2)\n{extra}"
        )
    }

    /// The number of terms of a tree of `+`.
    fn terms(e: &RExpr) -> usize {
        match &e.kind {
            RExprKind::Binary(BinOp::Add, a, b) => terms(a) + terms(b),
            _ => 1,
        }
    }

    fn depth(e: &RExpr) -> usize {
        1 + e.children().into_iter().map(depth).max().unwrap_or(0)
    }

    #[test]
    fn a_family_is_coordinates_named_with_their_index() {
        let model = ok(&chain(
            "initial der(x[2]) = 0.5\nforce x[N] = k*x[1]\nwhen x[1] > 0: reinit der(x[1]) = 0\n",
        ));
        let names: Vec<&str> = model.coords.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["x_1", "x_2", "x_3", "x_4"]);
        let m = Unit::symbol("m").expect("known");
        assert!(model.coords.iter().all(|c| c.unit == m));
        // The initial value depends on the index and is in the declared unit.
        assert_eq!(model.expr_to_string(&model.coords[2].init), "0.01 * 3");
        assert_eq!(model.coords[2].init.unit, m);
        assert_eq!(model.expr_to_string(&model.coords[1].init_rate), "0.5");
        assert_eq!(model.expr_to_string(&model.coords[0].init_rate), "0");
        assert_eq!(model.forces[0].coord, 3);
        assert_eq!(model.expr_to_string(&model.forces[0].expr), "k * x_1");
        assert_eq!(model.events[0].resets[0].target, ResetTarget::Rate(0));
    }

    #[test]
    fn sums_expand_to_the_model_written_out() {
        let indexed = ok(&chain(""));
        let mut flat = String::from(HEAD);
        for i in 1..=4 {
            flat.push_str(&format!("coord x_{i} [m]\n"));
        }
        flat.push_str(
            "kinetic = mass/2*der(x_1)^2 + mass/2*der(x_2)^2 + mass/2*der(x_3)^2 \
             + mass/2*der(x_4)^2\n\
             potential = k/2*(x_2 - x_1)^2 + k/2*(x_3 - x_2)^2 + k/2*(x_4 - x_3)^2\n",
        );
        let flat = ok(&flat);
        for (a, b) in indexed.energies.iter().zip(&flat.energies) {
            assert_eq!(
                indexed.expr_to_string(&a.expr),
                flat.expr_to_string(&b.expr)
            );
            assert!(super::super::expr::same_expr(&a.expr, &b.expr));
        }
        assert_eq!(indexed.coords.len(), flat.coords.len());
    }

    #[test]
    fn nested_sums_empty_ranges_and_long_sums() {
        let model = ok(&chain(
            "potential = sum(i in 1 .. N, sum(j in i .. N, k*x[i]*x[j]))\n\
             potential = sum(i in N + 1 .. N, k*x[i]^2)\n\
             potential = sum(i in 1 .. 1000, k*x[1]^2)\n",
        ));
        let nested = &model.energies[2].expr;
        assert_eq!(terms(nested), 10, "{}", model.expr_to_string(nested));
        assert!(
            model
                .expr_to_string(nested)
                .starts_with("k * x_1 * x_1 + k * x_1 * x_2")
        );
        // An empty range is zero (and its summand, whose index would be out of range, is
        // never formed).
        assert!(model.energies[3].expr.is_zero_literal());
        let long = &model.energies[4].expr;
        assert_eq!(terms(long), 1000);
        assert!(
            depth(long) < 20,
            "a long sum is a balanced tree: depth {}",
            depth(long)
        );
    }

    #[test]
    fn bad_bounds_indices_and_names_are_errors() {
        let cases = [
            (
                "potential = sum(i in 1 .. N, k/2*(x[i+1] - x[i])^2)\n",
                "index 5 is out of range for `x[1 .. 4]`",
            ),
            (
                "param P = 3\ncoord y[1 .. P]\n",
                "the last index of `y` must be known when the model is compiled, but `P` is a parameter",
            ),
            (
                "coord y[1 .. 2.5]\n",
                "the last index of `y` must be a whole number, found `2.5`",
            ),
            (
                "let H = N/3\noutput o = x[H]\n",
                "an index of `x` must be a whole number, but the let `H` is not one",
            ),
            (
                "potential = sum(k in 1 .. N, x[k]^2)\n",
                "the index variable `k` is already a name of the model",
            ),
            (
                "coord x_2 [m]\n",
                "`x_2` is the name of the coordinate `x[2]` of the family `x`",
            ),
            ("output o = x_2\n", "`x_2` is the member `x[2]` of a family"),
            (
                "output o = x\n",
                "`x` is an indexed family of coordinates, `x[1 .. 4]`",
            ),
            (
                "force x = 1\n",
                "`x` is an indexed family of coordinates, `x[1 .. 4]`",
            ),
            ("output o = x[i]\n", "unknown name `i`"),
            (
                "output o = k[1]\n",
                "`k` is not an indexed family of coordinates",
            ),
            ("coord y[-1 .. 2]\n", "the indices of `y` start at -1"),
            ("coord y[3 .. 2]\n", "the family `y` is empty: 3 .. 2"),
            (
                "initial der(x[0]) = 1\n",
                "index 0 is out of range for `x[1 .. 4]`",
            ),
            (
                "potential = sum(i in 1 .. 2, sum(i in 1 .. 2, k*x[i]^2))\n",
                "`i` is already the index of an enclosing sum",
            ),
            (
                "output o = x[1]*sum\n",
                "`sum` must be called: `sum(i in A .. B, E)`",
            ),
            ("let sum = 1\n", "`sum` is built in and cannot be redefined"),
        ];
        for (extra, expected) in cases {
            let source = chain(extra);
            let messages = errors(&source);
            assert!(
                messages.iter().any(|m| m == expected),
                "{extra}: expected `{expected}`, got {messages:?}"
            );
        }
        // An error in a summand is reported once, not once per term.
        let messages = errors(&chain("potential = sum(i in 1 .. N, k*x[i]^2 + mass)\n"));
        assert_eq!(messages, ["cannot add `J` and `kg`"]);
    }

    #[test]
    fn sums_beyond_the_expansion_limit_are_refused() {
        let messages = errors(&chain("potential = sum(i in 1 .. 100000000, k*x[1]^2)\n"));
        assert_eq!(messages.len(), 1);
        assert!(messages[0].starts_with("sums too large"), "{messages:?}");
        let messages = errors(&format!("{HEAD}coord y[1 .. 1000000000]\n"));
        assert_eq!(messages, ["the family `y` is too large: 1 .. 1000000000"]);
    }
}
