//! Lowering a resolved model into the expression pool, with fields expanded in assumed modes.
//!
//! Every coordinate r gets three pool symbols: its position r, its rate ṙ and its second rate
//! r̈. `der(E)` is the total time derivative by the chain rule,
//! dE/dt = ∂E/∂t + Σ ∂E/∂r·ṙ + Σ ∂E/∂ṙ·r̈ + Σ ∂E/∂z·ż (z the extra states), computed node by
//! node as the derivative along the tangent t ↦ 1, r ↦ ṙ, ṙ ↦ r̈, z ↦ ż
//! ([`ExprPool::diff_along`]), so that a subexpression shared by many expressions (the tip
//! velocity v + Σₖ cₖ·q̇ₖ in every modal momentum) has one shared time derivative.
//!
//! A field w(x, t) on a ≤ x ≤ b with N modes is w = Σₖ φₖ(ξ)·qₖ(t), ξ = (x − a)/(b − a). Inside
//! the pool, φₖ⁽ᵈ⁾(ξ) and ξ are symbols of their own ("basis atoms"); ∂/∂x is
//! (1/(b − a))·∂/∂ξ with ∂φₖ⁽ᵈ⁾/∂ξ = φₖ⁽ᵈ⁺¹⁾. A point value w(x₀) substitutes the atoms by
//! their numeric values at ξ₀, and `integral(E, x)` expands E as a polynomial in the atoms and
//! replaces every monomial by its integral over [0, 1] times (b − a), computed by
//! `fields::integral_of_product` (exactly for polynomial bases). The dependence on parameters
//! (L, ρA, EI) stays symbolic. This module knows nothing of Lagrange's equations.
//!
//! Only integrands are expanded, and lazily (`ExprPool::lazy_polynomial_terms`): a coefficient
//! is built only for a monomial whose integral is not zero, so the N² products φⱼφₖ of a
//! quadratic form in orthogonal modes leave N coefficients in the pool, not N². A point value
//! stays one sum: w(L) is the node Σₖ φₖ(1)·qₖ and der(w)(L) the node Σₖ φₖ(1)·q̇ₖ, and an
//! energy such as m_e·(v + der(w)(L))²/2 keeps that sum as a factor through differentiation.

use std::collections::BTreeMap;

use crate::diagnostics::{Diagnostic, Label, Span};
use crate::expr::{ExpansionError, ExprId, ExprPool, Func, SymId, Tangent};
use crate::fields::{self, Basis};
use crate::rational::Rational;
use crate::resolve::{BinOp, Builtin, RExpr, RExprKind, ResolvedModel};

/// The most terms the expansion of one integrand may have (before like monomials are
/// collected): a quadratic form in 64 modes has 65² = 4225, a quartic one in 64 modes 65⁴ ≈ 1.8e7.
/// The expansion stops as soon as a product would pass the limit, so a refused integrand fails
/// at once; an accepted one costs at most about a quadrature per term (seconds at the limit,
/// when its monomials are not orthogonality zeros).
const MAX_INTEGRAND_TERMS: usize = 200_000;

/// From how many terms a tree of `+` and `-` is lowered as one sum (the length from which the
/// parser and the expansion of `sum` build balanced trees; shorter chains are lowered operator
/// by operator, as written).
const LONG_SUM: usize = 32;

/// The terms of the tree of `+` and `-` at `e`, from left to right, each with whether it is
/// subtracted, when there are at least [`LONG_SUM`] of them.
fn long_sum(e: &RExpr) -> Option<Vec<(bool, &RExpr)>> {
    // The walk stops at the terms, so a short chain costs its few operators (and a chain
    // inside it is walked again when that is lowered: fewer than LONG_SUM² steps).
    let mut terms = Vec::new();
    let mut pending = vec![(false, e)];
    while let Some((negated, e)) = pending.pop() {
        match &e.kind {
            RExprKind::Binary(op @ (BinOp::Add | BinOp::Sub), a, b) => {
                // Right operand first on the stack, so that the left one is taken first.
                pending.push((negated != (*op == BinOp::Sub), b));
                pending.push((negated, a));
            }
            _ => terms.push((negated, e)),
        }
    }
    (terms.len() >= LONG_SUM).then_some(terms)
}

/// The pool symbols of one generalised coordinate.
#[derive(Clone, Debug)]
pub(crate) struct CoordSyms {
    pub(crate) name: String,
    pub(crate) unit: String,
    pub(crate) kind: CoordClass,
    pub(crate) pos: SymId,
    pub(crate) vel: SymId,
    pub(crate) acc: SymId,
    /// The span of the declaration (the field's, for modal coordinates).
    pub(crate) span: Span,
}

/// The class of a generalised coordinate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum CoordClass {
    Mechanical,
    Modal,
    Charge,
}

/// The basis atoms of one field.
#[derive(Clone, Debug)]
struct FieldAtoms {
    basis: Basis,
    modes: usize,
    /// The `quasi_static above K` of the declaration.
    quasi_static_above: Option<usize>,
    /// `coords[k]` is the index (into `Lowering::coords`) of modal coordinate k + 1.
    coords: Vec<usize>,
    /// ξ.
    xi: SymId,
    /// `phi[k][d]` = φₖ₊₁⁽ᵈ⁾(ξ), created on demand.
    phi: Vec<Vec<SymId>>,
    lower: ExprId,
    upper: ExprId,
}

/// The lowering state: the pool, the symbols of everything declared, the cache of `let`s.
pub(crate) struct Lowering<'m> {
    pub(crate) model: &'m ResolvedModel,
    pub(crate) pool: ExprPool,
    pub(crate) time: SymId,
    pub(crate) params: Vec<SymId>,
    pub(crate) coords: Vec<CoordSyms>,
    /// For each declared coordinate (`model.coords[i]`), its index in `coords`.
    pub(crate) coord_of_decl: Vec<usize>,
    /// Extra states: (value, rate).
    pub(crate) extras: Vec<(SymId, SymId)>,
    pub(crate) algebraics: Vec<SymId>,
    fields: Vec<FieldAtoms>,
    lets: Vec<Option<ExprId>>,
    /// The perturbation δu of every input (`model.inputs`), a symbol added to the input's
    /// value wherever it is used; `inputs::separate` takes the derivatives with respect to it
    /// and sets it to zero.
    pub(crate) input_deltas: Vec<SymId>,
    /// For each let, the index of its input (`model.inputs`) when it is one.
    input_of_let: Vec<Option<usize>>,
    /// The total time derivative as a derivation on the pool, with its memo; made on first use,
    /// so that the rate symbols enter the pool (and the canonical order of factors, which
    /// sorts by id) where a time derivative first needs them.
    time_tangent: Option<Tangent>,
    pub(crate) diagnostics: Vec<Diagnostic>,
}

impl<'m> Lowering<'m> {
    /// Creates the symbols of a resolved model; `modes_override` replaces every field's mode count.
    pub(crate) fn new(model: &'m ResolvedModel, modes_override: Option<usize>) -> Self {
        let mut pool = ExprPool::new();
        let time = pool.new_symbol("t");
        let params = model
            .params
            .iter()
            .map(|p| pool.new_symbol(&p.name))
            .collect();
        let mut coords = Vec::new();
        let mut coord_of_decl = Vec::new();
        for c in &model.coords {
            let class = match c.kind {
                crate::resolve::CoordKind::Mechanical => CoordClass::Mechanical,
                crate::resolve::CoordKind::Charge => CoordClass::Charge,
            };
            coord_of_decl.push(coords.len());
            coords.push(new_coord(
                &mut pool,
                &c.name,
                c.unit.to_string(),
                class,
                c.span,
            ));
        }
        let zero = pool.zero();
        let mut fields_out = Vec::new();
        for f in &model.fields {
            let modes = modes_override.unwrap_or(f.modes).max(1);
            let mut idx = Vec::new();
            for k in 1..=modes {
                idx.push(coords.len());
                let name = format!("{}_{k}", f.name);
                coords.push(new_coord(
                    &mut pool,
                    &name,
                    f.unit.to_string(),
                    CoordClass::Modal,
                    f.span,
                ));
            }
            let xi = pool.new_symbol(&format!("xi_{}", f.name));
            fields_out.push(FieldAtoms {
                basis: field_basis(f),
                modes,
                quasi_static_above: f.quasi_static_above,
                coords: idx,
                xi,
                phi: vec![Vec::new(); modes],
                lower: zero,
                upper: zero,
            });
        }
        let extras: Vec<(SymId, SymId)> = model
            .states
            .iter()
            .map(|s| {
                let y = pool.new_symbol(&s.name);
                let yp = pool.new_symbol(&format!("der({})", s.name));
                (y, yp)
            })
            .collect();
        let algebraics = model
            .algebraics
            .iter()
            .map(|a| pool.new_symbol(&a.name))
            .collect();
        let input_deltas = model
            .inputs
            .iter()
            .map(|&l| pool.new_symbol(&format!("delta({})", model.lets[l].name)))
            .collect();
        let mut input_of_let = vec![None; model.lets.len()];
        for (k, &l) in model.inputs.iter().enumerate() {
            input_of_let[l] = Some(k);
        }
        let mut lowering = Lowering {
            model,
            pool,
            time,
            params,
            coords,
            coord_of_decl,
            extras,
            algebraics,
            fields: fields_out,
            lets: vec![None; model.lets.len()],
            input_deltas,
            input_of_let,
            time_tangent: None,
            diagnostics: Vec::new(),
        };
        for (i, f) in model.fields.iter().enumerate() {
            let lower = lowering.lower(&f.lower);
            let upper = lowering.lower(&f.upper);
            lowering.fields[i].lower = lower;
            lowering.fields[i].upper = upper;
        }
        lowering
    }

    /// The rate of every quasi-static modal coordinate mapped to 0: the substitution that
    /// leaves those modes' velocities out of an energy. A field's quasi-static modes are those
    /// above `above` (`DeriveOptions::quasi_static_above`) when given, else above its own
    /// `quasi_static above K`; none when neither is.
    pub(crate) fn quasi_static_rates(&mut self, above: Option<usize>) -> BTreeMap<SymId, ExprId> {
        let zero = self.pool.zero();
        self.fields
            .iter()
            .flat_map(|f| {
                let dynamic = above.or(f.quasi_static_above).unwrap_or(f.modes);
                f.coords.iter().skip(dynamic)
            })
            .map(|&c| (self.coords[c].vel, zero))
            .collect()
    }

    /// The mode count of the first field, if any.
    pub(crate) fn modes(&self) -> Option<usize> {
        self.fields.first().map(|f| f.modes)
    }

    /// The value of let `i` (`model.lets[i]`), lowered once; an input's value carries its
    /// perturbation δu.
    pub(crate) fn let_value(&mut self, i: usize) -> ExprId {
        if let Some(id) = self.lets[i] {
            return id;
        }
        // The lets are in dependency order (a let refers only to earlier ones), so lowering
        // the uncached lets this one needs in ascending order finds each reference cached: the
        // recursion stays as deep as one let's own expression, where a chain of thousands of
        // lets would otherwise exhaust the stack.
        let model = self.model;
        for j in self.uncached_lets(i) {
            let mut id = self.lower(&model.lets[j].expr);
            if let Some(k) = self.input_of_let[j] {
                let delta = self.pool.sym(self.input_deltas[k]);
                id = self.pool.add(id, delta);
            }
            self.lets[j] = Some(id);
        }
        self.lets[i].expect("the let itself is among the lets it needs")
    }

    /// Lowers a resolved expression.
    pub(crate) fn lower(&mut self, e: &RExpr) -> ExprId {
        match &e.kind {
            RExprKind::Num(value, text) => number(&mut self.pool, *value, text),
            RExprKind::Pi => self.pool.pi(),
            RExprKind::Time => self.pool.sym(self.time),
            RExprKind::Param(i) => self.pool.sym(self.params[*i]),
            RExprKind::Let(i) => self.let_value(*i),
            RExprKind::Coord(i) => {
                let c = self.coord_of_decl[*i];
                self.pool.sym(self.coords[c].pos)
            }
            RExprKind::State(i) => self.pool.sym(self.extras[*i].0),
            RExprKind::Algebraic(i) => self.pool.sym(self.algebraics[*i]),
            RExprKind::Field(f) => self.field_value(*f),
            RExprKind::SpaceVar(f) => {
                // x = a + (b − a)·ξ
                let fa = &self.fields[*f];
                let (lo, hi, xi) = (fa.lower, fa.upper, fa.xi);
                let len = self.pool.sub(hi, lo);
                let xi = self.pool.sym(xi);
                let scaled = self.pool.mul(len, xi);
                self.pool.add(lo, scaled)
            }
            RExprKind::Der(inner) => {
                let inner = self.lower(inner);
                self.time_derivative(inner)
            }
            RExprKind::Dx(inner, order) => {
                let mut value = self.lower(inner);
                for _ in 0..*order {
                    value = self.space_derivative(value, e.span);
                }
                value
            }
            RExprKind::At(inner, point) => {
                let value = self.lower(inner);
                let point_id = self.lower(point);
                self.at_point(value, point_id, point.span)
            }
            RExprKind::Integral(inner, f) => {
                let value = self.lower(inner);
                self.integrate(value, *f, e.span)
            }
            RExprKind::Neg(inner) => {
                let inner = self.lower(inner);
                self.pool.neg(inner)
            }
            RExprKind::Binary(BinOp::Add | BinOp::Sub, ..) if let Some(terms) = long_sum(e) => {
                // One canonical sum of all the terms, rather than a merge of two sums at
                // every level of the (balanced) tree.
                let terms: Vec<ExprId> = terms
                    .into_iter()
                    .map(|(negated, term)| {
                        let value = self.lower(term);
                        if negated { self.pool.neg(value) } else { value }
                    })
                    .collect();
                self.pool.sum(&terms)
            }
            RExprKind::Binary(op, a, b) => {
                let a = self.lower(a);
                let b = self.lower(b);
                match op {
                    BinOp::Add => self.pool.add(a, b),
                    BinOp::Sub => self.pool.sub(a, b),
                    BinOp::Mul => self.pool.mul(a, b),
                    BinOp::Div => self.pool.div(a, b),
                    BinOp::Pow => self.pool.pow(a, b),
                }
            }
            RExprKind::Call(builtin, args) => {
                let args: Vec<ExprId> = args.iter().map(|a| self.lower(a)).collect();
                self.call(*builtin, &args)
            }
        }
    }

    /// Let `i` and the lets it refers to, directly or through others, that are not lowered
    /// yet, in ascending (dependency) order.
    fn uncached_lets(&self, i: usize) -> Vec<usize> {
        let mut needed = std::collections::BTreeSet::new();
        let mut lets = vec![i];
        while let Some(j) = lets.pop() {
            if self.lets[j].is_some() || !needed.insert(j) {
                continue;
            }
            let mut exprs = vec![&self.model.lets[j].expr];
            while let Some(e) = exprs.pop() {
                if let RExprKind::Let(k) = e.kind {
                    lets.push(k);
                }
                exprs.extend(e.children());
            }
        }
        needed.into_iter().collect()
    }

    fn call(&mut self, builtin: Builtin, args: &[ExprId]) -> ExprId {
        let pool = &mut self.pool;
        match builtin {
            Builtin::Sqrt => pool.sqrt(args[0]),
            Builtin::Exp => pool.call(Func::Exp, args),
            Builtin::Ln => pool.call(Func::Ln, args),
            Builtin::Sin => pool.call(Func::Sin, args),
            Builtin::Cos => pool.call(Func::Cos, args),
            Builtin::Tan => pool.call(Func::Tan, args),
            Builtin::Tanh => pool.call(Func::Tanh, args),
            Builtin::Abs => pool.call(Func::Abs, args),
            Builtin::Min => pool.call(Func::Min, args),
            Builtin::Max => pool.call(Func::Max, args),
            Builtin::Sign => pool.call(Func::Sign, args),
            Builtin::Step => pool.call(Func::Step, args),
            Builtin::Atan => pool.call(Func::Atan, args),
            Builtin::Atan2 => pool.call(Func::Atan2, args),
            Builtin::Asin => pool.call(Func::Asin, args),
            Builtin::Acos => pool.call(Func::Acos, args),
            Builtin::Sinh => pool.call(Func::Sinh, args),
            Builtin::Cosh => pool.call(Func::Cosh, args),
            Builtin::SmoothSign => {
                let ratio = pool.div(args[0], args[1]);
                pool.call(Func::Tanh, &[ratio])
            }
        }
    }

    /// w = Σₖ φₖ(ξ)·qₖ.
    fn field_value(&mut self, f: usize) -> ExprId {
        let modes = self.fields[f].modes;
        let mut terms = Vec::with_capacity(modes);
        for k in 0..modes {
            let phi = self.phi(f, k, 0);
            let phi = self.pool.sym(phi);
            let q = self.pool.sym(self.coords[self.fields[f].coords[k]].pos);
            terms.push(self.pool.mul(phi, q));
        }
        self.pool.sum(&terms)
    }

    /// The atom φₖ₊₁⁽ᵈ⁾(ξ) of field `f`.
    fn phi(&mut self, f: usize, k: usize, d: usize) -> SymId {
        while self.fields[f].phi[k].len() <= d {
            let level = self.fields[f].phi[k].len();
            let name = format!("phi{}_{}_d{level}", f, k + 1);
            let s = self.pool.new_symbol(&name);
            self.fields[f].phi[k].push(s);
        }
        self.fields[f].phi[k][d]
    }

    /// The atoms of every field that occur in `e`: (field, mode index k, derivative order d, symbol).
    fn atoms_in(&self, e: ExprId) -> Vec<(usize, usize, usize, SymId)> {
        let free = self.pool.free_symbols(e);
        let mut out = Vec::new();
        for (f, fa) in self.fields.iter().enumerate() {
            for (k, levels) in fa.phi.iter().enumerate() {
                for (d, s) in levels.iter().enumerate() {
                    if free.contains(s) {
                        out.push((f, k, d, *s));
                    }
                }
            }
        }
        out
    }

    /// ∂E/∂x for a field expression: (1/(b − a))·Σ ∂E/∂φ⁽ᵈ⁾·φ⁽ᵈ⁺¹⁾ + (1/(b − a))·∂E/∂ξ.
    fn space_derivative(&mut self, e: ExprId, span: Span) -> ExprId {
        let atoms = self.atoms_in(e);
        let fields_used: std::collections::BTreeSet<usize> = atoms.iter().map(|a| a.0).collect();
        let field_ids: Vec<usize> = if fields_used.is_empty() {
            // Only ξ can make a field-free expression depend on x.
            (0..self.fields.len())
                .filter(|&f| self.pool.depends_on(e, self.fields[f].xi))
                .collect()
        } else {
            fields_used.into_iter().collect()
        };
        if field_ids.len() > 1 {
            self.diagnostics.push(Diagnostic {
                message: "a spatial derivative mixes two fields".to_string(),
                primary: Label {
                    span,
                    message: "this expression depends on more than one field's x".to_string(),
                },
                secondary: Vec::new(),
                notes: Vec::new(),
                help: Some("differentiate each field separately".to_string()),
            });
        }
        let mut terms = Vec::new();
        for &(f, k, d, s) in &atoms {
            let de = self.pool.diff(e, s);
            let next = self.phi(f, k, d + 1);
            let next = self.pool.sym(next);
            terms.push(self.pool.mul(de, next));
        }
        for &f in &field_ids {
            let dxi = self.pool.diff(e, self.fields[f].xi);
            terms.push(dxi);
        }
        let d_xi = self.pool.sum(&terms);
        match field_ids.first() {
            Some(&f) => {
                let (lo, hi) = (self.fields[f].lower, self.fields[f].upper);
                let len = self.pool.sub(hi, lo);
                self.pool.div(d_xi, len)
            }
            None => self.pool.zero(),
        }
    }

    /// E at x = point: the atoms replaced by their values at ξ₀ = (point − a)/(b − a).
    fn at_point(&mut self, e: ExprId, point: ExprId, span: Span) -> ExprId {
        let atoms = self.atoms_in(e);
        let mut fields_used: Vec<usize> = atoms.iter().map(|a| a.0).collect();
        fields_used.dedup();
        let mut map = BTreeMap::new();
        for &f in &fields_used {
            let (lo, hi) = (self.fields[f].lower, self.fields[f].upper);
            let num = self.pool.sub(point, lo);
            let len = self.pool.sub(hi, lo);
            let xi0 = self.pool.div(num, len);
            let Some(xi0_value) = self.pool.const_value(xi0) else {
                self.diagnostics.push(Diagnostic {
                    message: "a field is evaluated at a point that is not a fixed place of its domain"
                        .to_string(),
                    primary: Label {
                        span,
                        message: "this point must be a fixed fraction of the field's domain"
                            .to_string(),
                    },
                    secondary: Vec::new(),
                    notes: vec![
                        "assumed modes are functions of ξ = (x − a)/(b − a); the point must give a constant ξ"
                            .to_string(),
                    ],
                    help: Some("write the point in terms of the domain's bounds, e.g. `L` or `L/2`".to_string()),
                });
                return self.pool.zero();
            };
            map.insert(self.fields[f].xi, xi0);
            let basis = self.fields[f].basis;
            for &(ff, k, d, s) in &atoms {
                if ff == f {
                    let v = fields::basis_value(basis, k + 1, d as u32, xi0_value);
                    let value = if basis == Basis::Polynomial {
                        polynomial_point_value(&mut self.pool, k + 1, d as u32, xi0, v)
                    } else {
                        float_or_exact(&mut self.pool, v)
                    };
                    map.insert(s, value);
                }
            }
        }
        self.pool.subst(e, &map)
    }

    /// ∫ₐᵇ E dx = (b − a)·Σ coefficient·∫₀¹ Π atoms dξ.
    fn integrate(&mut self, e: ExprId, f: usize, span: Span) -> ExprId {
        let atoms: Vec<(usize, usize, usize, SymId)> =
            self.atoms_in(e).into_iter().filter(|a| a.0 == f).collect();
        let xi = self.fields[f].xi;
        let mut vars: Vec<SymId> = atoms.iter().map(|a| a.3).collect();
        vars.push(xi);
        let terms = match self
            .pool
            .lazy_polynomial_terms(e, &vars, MAX_INTEGRAND_TERMS)
        {
            Ok(terms) => terms,
            Err(ExpansionError::NotPolynomial(err)) => {
                let offending = self.pool.display(err.offending).to_string();
                self.diagnostics.push(Diagnostic {
                    message: "the integrand is not polynomial in the field".to_string(),
                    primary: Label {
                        span,
                        message: format!("`{offending}` is not a polynomial in the field terms"),
                    },
                    secondary: Vec::new(),
                    notes: vec![
                        "integrals of assumed modes are evaluated exactly term by term, which needs a polynomial integrand"
                            .to_string(),
                    ],
                    help: Some("move non-polynomial factors out of the integral or linearise them".to_string()),
                });
                return self.pool.zero();
            }
            Err(ExpansionError::TooManyTerms { limit, .. }) => {
                let modes = self.fields[f].modes;
                self.diagnostics.push(Diagnostic {
                    message: "the integrand expands into too many terms".to_string(),
                    primary: Label {
                        span,
                        message: format!(
                            "in {modes} modes this integrand expands into more than {limit} products of mode shapes"
                        ),
                    },
                    secondary: Vec::new(),
                    notes: vec![format!(
                        "integrals of assumed modes are evaluated term by term; a product of p factors of the field has about {modes}^p terms"
                    )],
                    help: Some(
                        "use fewer modes for this field, or a lower power of the field in the integrand"
                            .to_string(),
                    ),
                });
                return self.pool.zero();
            }
        };
        let basis = self.fields[f].basis;
        let mut sum = Vec::with_capacity(terms.len());
        for term in terms {
            let mut factors = Vec::new();
            let mut xi_power = 0;
            for &(i, power) in &term.exponents {
                match atoms.get(i) {
                    Some(&(_, k, d, _)) => {
                        factors.extend(std::iter::repeat_n((k + 1, d as u32), power as usize));
                    }
                    None => xi_power = power,
                }
            }
            let value = match fields::integral_of_product_exact(basis, &factors, xi_power) {
                Some(r) => self.pool.rational(r.num(), r.den()),
                None => {
                    let v = fields::integral_of_product(basis, &factors, xi_power);
                    float_or_exact(&mut self.pool, v)
                }
            };
            // The coefficient is built only for monomials whose integral is not zero: for
            // orthogonal modes that is N of the N² monomials of a quadratic form.
            if self.pool.is_zero(value) {
                continue;
            }
            let coeff = self.pool.lazy_coefficient(&term);
            sum.push(self.pool.mul(coeff, value));
        }
        let integral = self.pool.sum(&sum);
        let (lo, hi) = (self.fields[f].lower, self.fields[f].upper);
        let len = self.pool.sub(hi, lo);
        self.pool.mul(len, integral)
    }

    /// The total time derivative by the chain rule (see the module doc).
    pub(crate) fn time_derivative(&mut self, e: ExprId) -> ExprId {
        let tangent = match &mut self.time_tangent {
            Some(tangent) => tangent,
            None => self.time_tangent.insert(time_tangent(
                &mut self.pool,
                self.time,
                &self.coords,
                &self.extras,
            )),
        };
        self.pool.diff_along(e, tangent)
    }
}

/// The tangent of the total time derivative: t ↦ 1, r ↦ ṙ and ṙ ↦ r̈ for every coordinate,
/// z ↦ ż for every extra state. Second rates, algebraic unknowns, parameters and the basis
/// atoms (functions of ξ alone) have derivative zero.
fn time_tangent(
    pool: &mut ExprPool,
    time: SymId,
    coords: &[CoordSyms],
    extras: &[(SymId, SymId)],
) -> Tangent {
    let mut rates = BTreeMap::new();
    rates.insert(time, pool.one());
    for c in coords {
        let (vel, acc) = (pool.sym(c.vel), pool.sym(c.acc));
        rates.insert(c.pos, vel);
        rates.insert(c.vel, acc);
    }
    for &(y, yp) in extras {
        let rate = pool.sym(yp);
        rates.insert(y, rate);
    }
    Tangent::new(rates)
}

fn new_coord(
    pool: &mut ExprPool,
    name: &str,
    unit: String,
    kind: CoordClass,
    span: Span,
) -> CoordSyms {
    CoordSyms {
        name: name.to_string(),
        unit,
        kind,
        pos: pool.new_symbol(name),
        vel: pool.new_symbol(&format!("der({name})")),
        acc: pool.new_symbol(&format!("der(der({name}))")),
        span,
    }
}

fn field_basis(f: &crate::resolve::FieldDecl) -> Basis {
    f.basis
}

/// A float that equals a small integer to within rounding becomes that integer (the modal
/// integrals ∫φₖφₖ = 1 and the point values φₖ(1) = ±2 are exact in closed form).
fn float_or_exact(pool: &mut ExprPool, v: f64) -> ExprId {
    let r = v.round();
    if (v - r).abs() <= 1e-13 * r.abs().max(1.0) && r.abs() < 1e12 {
        pool.int(r as i64)
    } else {
        pool.float(v)
    }
}

/// The exact value of (ξ^(k+1))⁽ᵈ⁾ at ξ₀ when ξ₀ is rational; the float otherwise.
fn polynomial_point_value(pool: &mut ExprPool, k: usize, d: u32, xi0: ExprId, v: f64) -> ExprId {
    let n = k as i64 + 1;
    if (d as i64) > n {
        return pool.zero();
    }
    if pool.as_rational(xi0).is_some() {
        let mut coeff = 1i64;
        for j in 0..d as i64 {
            coeff *= n - j;
        }
        let c = pool.int(coeff);
        let p = pool.powi(xi0, n - d as i64);
        pool.mul(c, p)
    } else {
        pool.float(v)
    }
}

/// A number literal, exactly when its decimal text has an exact [`Rational`], else its
/// (already checked finite) float value.
fn number(pool: &mut ExprPool, value: f64, text: &str) -> ExprId {
    match Rational::from_decimal(text) {
        Some(r) => pool.rational(r.num(), r.den()),
        None => pool.float(value),
    }
}
