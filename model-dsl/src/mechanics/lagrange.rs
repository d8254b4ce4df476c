//! The Lagrange–Maxwell derivation: from a lowered model to the first-order implicit system.
//!
//! For every generalised coordinate r (mechanical, modal or charge),
//! d/dt(∂L/∂ṙ) − ∂L/∂r + ∂F/∂ṙ = Q_r, with L = T − V + W_m − W_e, F the Rayleigh dissipation
//! function and Q_r the generalised force (the source voltage for a charge). The equation is
//! affine in the second rates r̈; their coefficients form a row of the mass/inductance matrix.
//!
//! The first-order form: a mechanical or modal coordinate contributes its position and its
//! velocity (kinematic equation r′ − ṙ = 0 and the equation of motion); a charge that appears
//! only through its current (a cyclic coordinate) contributes the current alone, while a
//! charge that appears itself (a capacitor) stays a state with its kinematic equation. User
//! `state`s and `algebraic`s follow with their `equation`s, and the compiler adds the supplied
//! work W (W′ = P) so that the energy balance can be audited: E − E(0) − W = 0 along solutions,
//! with E = Σ ṙ·∂L/∂ṙ − L and P = Σ Q_r·ṙ − Σ ṙ·∂F/∂ṙ − ∂L/∂t.
//!
//! The phases, in the order `derive_model` runs them: the energies by kind and the
//! Lagrange–Maxwell equations ([`Equations`], here); the form of each coordinate
//! ([`CoordinateForms`], here); the state layout (`layout`); the rate coefficients of the
//! Lagrange–Maxwell rows (here); the user states; the energy audit (`audit`); the events
//! (`events`); the checks of outputs and counts, and the checks of the assembled system
//! (`checks`).

use std::collections::BTreeMap;

use crate::diagnostics::{Diagnostic, Label, Span};
use crate::expr::{ExprId, ExprPool, SymId};
use crate::mechanics::layout::Layout;
use crate::mechanics::lower::{CoordClass, CoordSyms, Lowering};
use crate::mechanics::system::{
    Checks, EquationKind, StateRole, SysEvent, SysOutput, SysParam, System,
};
use crate::mechanics::{audit, events, inputs};
use crate::resolve::{EnergyKind, ResolvedModel};

/// Choices made when deriving a model.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DeriveOptions {
    /// Replaces the mode count of every field (a build variant): 1 to
    /// [`crate::fields::MAX_MODES`], or the derivation fails with a diagnostic.
    pub modes: Option<usize>,
    /// Leaves out the supplied-work state and the energy-audit outputs.
    pub no_audit: bool,
    /// Parameter values that replace the model file's (`lmc simulate --set NAME=VALUE`),
    /// by parameter name. The derivation and every check (the mass matrix at the initial
    /// state, the index-1 test, field domains, …) use them, as if they were written in the
    /// file; a failure caused with them says so. An unknown name or a value that is not finite
    /// is an error.
    pub overrides: Vec<(String, f64)>,
    /// Treats the modes of every field above this mode number as quasi-static: their
    /// velocities are left out of the kinetic energy and the dissipation function, so each is
    /// a coordinate without inertia or damping whose equation ∂V/∂q = Q holds at every
    /// instant (an algebraic state: the mode follows its loads at once). For stiff modes far
    /// above the frequencies of interest, whose resolved oscillations would otherwise set the
    /// step size. `None` (the default): every mode keeps its inertia. `Some(0)`: every mode
    /// is quasi-static. Replaces every field's own `quasi_static above K`.
    pub quasi_static_above: Option<usize>,
}

/// The energies of a model and its dissipation function, each the sum of the terms of its
/// kind in the order written (0 when there are none).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Energies {
    /// T.
    pub(crate) kinetic: ExprId,
    /// V.
    pub(crate) potential: ExprId,
    /// W_m.
    pub(crate) magnetic: ExprId,
    /// W_e.
    pub(crate) electric: ExprId,
    /// The Rayleigh dissipation function F.
    pub(crate) dissipation: ExprId,
}

impl Energies {
    /// Lowers every energy term in the order written, then sums them by kind.
    fn lower(low: &mut Lowering<'_>, model: &ResolvedModel) -> Energies {
        let mut kinetic = Vec::new();
        let mut potential = Vec::new();
        let mut magnetic = Vec::new();
        let mut electric = Vec::new();
        let mut dissipation = Vec::new();
        for term in &model.energies {
            let e = low.lower(&term.expr);
            match term.kind {
                EnergyKind::Kinetic => kinetic.push(e),
                EnergyKind::Potential => potential.push(e),
                EnergyKind::Magnetic => magnetic.push(e),
                EnergyKind::Electric => electric.push(e),
                EnergyKind::Dissipation => dissipation.push(e),
            }
        }
        let pool = &mut low.pool;
        Energies {
            kinetic: pool.sum(&kinetic),
            potential: pool.sum(&potential),
            magnetic: pool.sum(&magnetic),
            electric: pool.sum(&electric),
            dissipation: pool.sum(&dissipation),
        }
    }

    /// L = T − V + W_m − W_e.
    fn lagrangian(&self, pool: &mut ExprPool) -> ExprId {
        let a = pool.sub(self.kinetic, self.potential);
        let b = pool.add(a, self.magnetic);
        pool.sub(b, self.electric)
    }
}

/// The form each coordinate takes in the first-order system, by coordinate (the input of
/// [`Layout::coordinates`]).
pub(crate) struct CoordinateForms {
    /// Without inertia (∂²L/∂ṙ² ≡ 0): the coordinate is one state, first order.
    pub(crate) first_order: Vec<bool>,
    /// A charge with inertia that appears only through its current: the current alone is a
    /// state.
    pub(crate) cyclic: Vec<bool>,
}

/// One Lagrange–Maxwell equation before it becomes a residual.
struct CoordEquation {
    equation: ExprId,
    source: ExprId,
    /// ∂L/∂ṙ.
    momentum: ExprId,
}

/// Derives the equations of motion of a resolved model.
pub fn derive(model: &ResolvedModel, options: &DeriveOptions) -> Result<System, Vec<Diagnostic>> {
    // Lowering and differentiation recurse as deep as the model's expressions nest.
    crate::stack::with_large_stack(|| derive_here(model, options))
}

/// [`derive`] on the current thread: the options checked and the overrides applied.
fn derive_here(model: &ResolvedModel, options: &DeriveOptions) -> Result<System, Vec<Diagnostic>> {
    let max = crate::fields::MAX_MODES;
    if let Some(n) = options.modes
        && !(1..=max).contains(&n)
    {
        // Located at the first field (whose `modes` it replaces), or the model's name.
        let span = model.fields.first().map_or(model.name_span, |f| f.span);
        return Err(vec![
            Diagnostic::error(
                format!("cannot derive the model with {n} modes: a field has 1 to {max} modes"),
                span,
                "the mode count asked for replaces this field's",
            )
            .with_help(format!("ask for a mode count from 1 to {max}")),
        ]);
    }
    if options.overrides.is_empty() {
        return derive_model(model, options);
    }
    let (overridden, changed) = apply_overrides(model, &options.overrides)?;
    derive_model(&overridden, options).map_err(|diagnostics| {
        // Say which values came from outside the file, on every diagnostic: any check may
        // have failed because of them.
        let with: Vec<String> = changed
            .iter()
            .map(|&(i, value)| format!("{} = {value}", model.params[i].name))
            .collect();
        let with = with.join(", ");
        diagnostics
            .into_iter()
            .map(|mut d| {
                d.message = format!("with {with} (overriding the model file): {}", d.message);
                for &(i, _) in &changed {
                    let p = &model.params[i];
                    d.secondary.push(Label {
                        span: p.span,
                        message: format!("`{}` = {} in the model file", p.name, p.value),
                    });
                }
                d
            })
            .collect()
    })
}

/// The parameters an override changed: index and new value.
type Changed = Vec<(usize, f64)>;

/// `model` with the parameter values of `overrides`, and which parameters changed (index and
/// new value), or the errors of unknown names and non-finite values.
fn apply_overrides(
    model: &ResolvedModel,
    overrides: &[(String, f64)],
) -> Result<(ResolvedModel, Changed), Vec<Diagnostic>> {
    let mut overridden = model.clone();
    let mut changed: Vec<(usize, f64)> = Vec::new();
    let mut errors = Vec::new();
    for (name, value) in overrides {
        let Some(i) = model.params.iter().position(|p| p.name == *name) else {
            let known: Vec<String> = model
                .params
                .iter()
                .map(|p| format!("`{}`", p.name))
                .collect();
            let mut d = Diagnostic::error(
                format!("cannot set `{name}`: the model has no parameter of that name"),
                model.name_span,
                "in this model",
            );
            let a_let = model.lets.iter().find(|l| l.name == *name);
            if let Some(l) = a_let {
                d = d
                    .with_secondary(l.span, format!("`{name}` is a `let`"))
                    .with_note(format!(
                        "`{name}` is a `let`, a constant of the model file: only parameters can be set (the bounds of indexed families and sums are lets, so that the model's structure cannot change with a setting)"
                    ));
            }
            d = if known.is_empty() {
                d.with_note("the model has no parameters")
            } else {
                d.with_note(format!("its parameters are {}", known.join(", ")))
            };
            if let (None, Some(best)) = (
                a_let,
                crate::resolve::suggest(name, model.params.iter().map(|p| p.name.as_str())),
            ) {
                d = d.with_help(format!("did you mean `{best}`?"));
            }
            errors.push(d);
            continue;
        };
        if !value.is_finite() {
            errors.push(
                Diagnostic::error(
                    format!("cannot set `{name}` to {value}: a parameter value must be finite"),
                    model.params[i].span,
                    "this parameter",
                )
                .with_help("give a finite number"),
            );
            continue;
        }
        overridden.params[i].value = *value;
        match changed.iter_mut().find(|(j, _)| *j == i) {
            Some(entry) => entry.1 = *value,
            None => changed.push((i, *value)),
        }
    }
    if errors.is_empty() {
        Ok((overridden, changed))
    } else {
        Err(errors)
    }
}

/// The derivation proper: the phases in order, each taking the typed outputs of earlier ones.
///
/// The order of the calls is the order in which expressions and symbols enter the pool, which
/// decides the canonical order of terms and so the printed equations and the generated code:
/// a phase may not move before one that precedes it here.
fn derive_model(model: &ResolvedModel, options: &DeriveOptions) -> Result<System, Vec<Diagnostic>> {
    let mut low = Lowering::new(model, options.modes);
    let eqs = Equations::derive(&mut low, model, options.quasi_static_above);
    // The errors of lowering the energies, forces, voltages, equations and outputs.
    let mut diagnostics = std::mem::take(&mut low.diagnostics);
    let momenta: Vec<(&str, ExprId)> = eqs
        .coords
        .iter()
        .enumerate()
        .map(|(c, e)| (low.coords[c].name.as_str(), e.momentum))
        .collect();
    inputs::check_momenta(
        &low.pool,
        model,
        &low.input_deltas,
        &momenta,
        &mut diagnostics,
    );
    let forms = CoordinateForms::classify(&mut low, model, &eqs, &mut diagnostics);
    let mut layout = Layout::coordinates(
        &mut low,
        model,
        &forms,
        &eqs.all_equations(),
        &mut diagnostics,
    );
    fill_lagrange_equations(&mut low, &mut layout, &eqs.coords);
    layout.user_states(&mut low, model, &eqs.user_equations);
    let mut outputs = user_outputs(model, &eqs.user_outputs);
    let checks = if model.energies.is_empty() || options.no_audit {
        Checks::default()
    } else {
        audit::energy_audit(&mut low, &eqs, &mut layout, &mut outputs)
    };
    let mut events = events::events(&mut low, model, &layout.states, &mut diagnostics);
    audit::work_jumps(&mut low, checks.energy, &layout.states, &mut events);
    output_rate_checks(&low, model, &eqs.user_outputs, &layout, &mut diagnostics);
    // The errors of lowering in the later phases (initial values, event conditions, resets):
    // resolution refuses what would fail there today, but none may pass unreported.
    diagnostics.append(&mut low.diagnostics);
    if diagnostics.is_empty() {
        count_check(model, &layout, &mut diagnostics);
    }
    if !diagnostics.is_empty() {
        return Err(diagnostics);
    }
    let deltas = low.input_deltas.clone();
    let values: Vec<ExprId> = model.inputs.iter().map(|&l| low.let_value(l)).collect();
    let mut system = assemble(low, model, options, layout, outputs, checks, events);
    inputs::separate(&mut system, model, &deltas, &values);
    // Resolution keeps user names apart from the automatic ones; a clash here is a bug.
    if let Err(bug) = system.verify() {
        return Err(vec![Diagnostic::error(
            format!("{bug} (a bug in `model-dsl`)"),
            model.name_span,
            "in this model",
        )]);
    }
    crate::mechanics::checks::mass_matrix_checks(&mut system, model)?;
    crate::mechanics::checks::index_one_checks(&mut system, model)?;
    crate::mechanics::checks::natural_frequencies(&mut system, eqs.energies.potential);
    Ok(system)
}

/// The Lagrange–Maxwell phase: everything of the model lowered into the pool that the layout
/// and the later passes read, and d/dt(∂L/∂ṙ) − ∂L/∂r + ∂F/∂ṙ − Q_r for every coordinate.
///
/// Invariants: `sources` and `coords` are indexed by coordinate (`Lowering::coords`);
/// `user_equations` and `user_outputs` follow `model.equations` and `model.outputs`. The user
/// equations and outputs are lowered here, before any state is laid out, because whether a
/// charge is cyclic depends on them.
pub(crate) struct Equations {
    /// The energies and the dissipation function.
    pub(crate) energies: Energies,
    /// L = T − V + W_m − W_e.
    pub(crate) lagrangian: ExprId,
    /// The generalised force (or source voltage) Q_r of each coordinate.
    pub(crate) sources: Vec<ExprId>,
    /// The residual lhs − rhs of each user `equation`.
    pub(crate) user_equations: Vec<ExprId>,
    /// The expression of each user `output`.
    pub(crate) user_outputs: Vec<ExprId>,
    /// The Lagrange–Maxwell equation of each coordinate.
    coords: Vec<CoordEquation>,
}

impl Equations {
    /// Lowers the energies, the forces and voltages, the user equations and outputs (in this
    /// order), then forms the Lagrange–Maxwell equation of every coordinate.
    fn derive(
        low: &mut Lowering<'_>,
        model: &ResolvedModel,
        quasi_static_above: Option<usize>,
    ) -> Equations {
        let mut energies = Energies::lower(low, model);
        let still = low.quasi_static_rates(quasi_static_above);
        if !still.is_empty() {
            energies.kinetic = low.pool.subst(energies.kinetic, &still);
            energies.dissipation = low.pool.subst(energies.dissipation, &still);
        }
        let lagrangian = energies.lagrangian(&mut low.pool);
        // Generalised forces and voltages, per coordinate.
        let mut sources: Vec<Vec<ExprId>> = vec![Vec::new(); low.coords.len()];
        for g in model.forces.iter().chain(model.voltages.iter()) {
            let e = low.lower(&g.expr);
            let c = low.coord_of_decl[g.coord];
            sources[c].push(e);
        }
        let sources: Vec<ExprId> = sources.iter().map(|s| low.pool.sum(s)).collect();
        let user_equations: Vec<ExprId> = model
            .equations
            .iter()
            .map(|eq| {
                let lhs = low.lower(&eq.lhs);
                let rhs = low.lower(&eq.rhs);
                low.pool.sub(lhs, rhs)
            })
            .collect();
        let user_outputs: Vec<ExprId> = model.outputs.iter().map(|o| low.lower(&o.expr)).collect();
        let mut coords = Vec::with_capacity(sources.len());
        for (c, &source) in sources.iter().enumerate() {
            let (pos, vel) = (low.coords[c].pos, low.coords[c].vel);
            let momentum = low.pool.diff(lagrangian, vel);
            let d_momentum = low.time_derivative(momentum);
            let d_pos = low.pool.diff(lagrangian, pos);
            let d_diss = low.pool.diff(energies.dissipation, vel);
            let p = &mut low.pool;
            let a = p.sub(d_momentum, d_pos);
            let b = p.add(a, d_diss);
            let equation = p.sub(b, source);
            coords.push(CoordEquation {
                equation,
                source,
                momentum,
            });
        }
        Equations {
            energies,
            lagrangian,
            sources,
            user_equations,
            user_outputs,
            coords,
        }
    }

    /// The Lagrange–Maxwell equations and the user equations: the equations in which a rate
    /// must appear for a coordinate without inertia to be differential.
    fn all_equations(&self) -> Vec<ExprId> {
        self.coords
            .iter()
            .map(|ce| ce.equation)
            .chain(self.user_equations.iter().copied())
            .collect()
    }
}

impl CoordinateForms {
    /// Decides the form of every coordinate from its Lagrange–Maxwell equation. A coordinate
    /// whose rate has no quadratic term in T + W_m (∂²L/∂ṙ² ≡ 0) has no inertia: its equation
    /// is first order in it (an RC loop, a massless node), and its row of the mass matrix must
    /// vanish too, or the matrix is indefinite (reported). A charge with inertia is cyclic when
    /// the charge itself appears nowhere. A coordinate whose equation is identically zero is
    /// reported. Adds nothing to the pool.
    fn classify(
        low: &mut Lowering<'_>,
        model: &ResolvedModel,
        eqs: &Equations,
        diagnostics: &mut Vec<Diagnostic>,
    ) -> CoordinateForms {
        let first_order = first_order_coordinates(low, model, &eqs.coords, diagnostics);
        let mut everything: Vec<ExprId> = vec![eqs.lagrangian, eqs.energies.dissipation];
        everything.extend(&eqs.sources);
        everything.extend(&eqs.user_equations);
        everything.extend(&eqs.user_outputs);
        everything.extend(eqs.coords.iter().map(|c| c.equation));
        let mentioned = mentioned_symbols(&low.pool, &everything);
        let cyclic: Vec<bool> = (0..low.coords.len())
            .map(|c| {
                low.coords[c].kind == CoordClass::Charge
                    && !first_order[c]
                    && !mentioned[low.coords[c].pos.index()]
            })
            .collect();
        for (c, ce) in eqs.coords.iter().enumerate() {
            if low.pool.is_zero(ce.equation) {
                diagnostics.push(no_equation(&low.coords[c]));
            }
        }
        CoordinateForms {
            first_order,
            cyclic,
        }
    }
}

/// The error of a coordinate that appears in nothing.
fn no_equation(coord: &CoordSyms) -> Diagnostic {
    Diagnostic {
        message: format!("coordinate `{}` has no equation", coord.name),
        primary: Label {
            span: coord.span,
            message: "its Lagrange–Maxwell equation is identically zero".to_string(),
        },
        secondary: Vec::new(),
        notes: vec![
            "the coordinate appears in no energy, dissipation function, force or voltage"
                .to_string(),
        ],
        help: Some("remove it, or give it an energy term".to_string()),
    }
}

/// The user's outputs, in the order written (the energy audit appends its own).
fn user_outputs(model: &ResolvedModel, exprs: &[ExprId]) -> Vec<SysOutput> {
    model
        .outputs
        .iter()
        .zip(exprs)
        .map(|(o, &expr)| SysOutput {
            name: o.name.clone(),
            unit: o.unit.to_string(),
            description: o.description.clone(),
            expr,
        })
        .collect()
}

/// An output may not use the rate of an algebraic coordinate (a coordinate without inertia
/// whose rate appears in no equation): the system does not have it. Reports each such use of
/// the user outputs `exprs`.
fn output_rate_checks(
    low: &Lowering<'_>,
    model: &ResolvedModel,
    exprs: &[ExprId],
    layout: &Layout,
    diagnostics: &mut Vec<Diagnostic>,
) {
    for (o, &expr) in model.outputs.iter().zip(exprs) {
        for s in layout
            .states
            .iter()
            .filter(|s| s.role == StateRole::FirstOrder && !s.differential)
        {
            let c = layout
                .first_order
                .iter()
                .copied()
                .find(|&c| low.coords[c].pos == s.y);
            if let Some(c) = c
                && low.pool.depends_on(expr, low.coords[c].vel)
            {
                diagnostics.push(Diagnostic {
                    message: format!(
                        "output `{}` uses der({}), which the system does not have",
                        o.name, s.name
                    ),
                    primary: Label {
                        span: o.span,
                        message: format!("uses der({})", s.name),
                    },
                    secondary: vec![Label {
                        span: low.coords[c].span,
                        message: "a coordinate without inertia whose rate appears in no equation: an algebraic unknown".to_string(),
                    }],
                    notes: Vec::new(),
                    help: Some(format!(
                        "output `{}` itself, or give it a rate term (a dissipation)",
                        s.name
                    )),
                });
            }
        }
    }
}

/// One equation per unknown: the user's `equation`s must match their `state`s and
/// `algebraic`s in number (the derived ones match by construction).
fn count_check(model: &ResolvedModel, layout: &Layout, diagnostics: &mut Vec<Diagnostic>) {
    let n_states = layout.states.len();
    let n_equations = layout.equations.len();
    if n_states != n_equations {
        diagnostics.push(Diagnostic {
            message: format!("the model has {n_states} unknowns but {n_equations} equations"),
            primary: Label {
                span: model.name_span,
                message: "in this model".to_string(),
            },
            secondary: Vec::new(),
            notes: Vec::new(),
            help: Some("give every `state` and `algebraic` one `equation`".to_string()),
        });
    }
}

/// The [`System`] of a derivation without errors: its name (with the variant suffix when a
/// mode count was asked for and the model has fields), the parameters, and the pool and the
/// results of the passes moved in. It has no switches (see [`System::frozen`]) and is not yet
/// verified or checked.
fn assemble(
    low: Lowering<'_>,
    model: &ResolvedModel,
    options: &DeriveOptions,
    layout: Layout,
    outputs: Vec<SysOutput>,
    checks: Checks,
    events: Vec<SysEvent>,
) -> System {
    let params = model
        .params
        .iter()
        .zip(&low.params)
        .map(|(p, &sym)| SysParam {
            name: p.name.clone(),
            value: p.value,
            unit: p.unit_text.clone().unwrap_or_else(|| p.unit.to_string()),
            description: p.description.clone(),
            sym,
        })
        .collect();
    let modes = low.modes();
    System {
        name: match options.modes {
            Some(n) if modes.is_some() => format!("{}_m{n}", model.name),
            _ => model.name.clone(),
        },
        description: model.description.clone(),
        time: low.time,
        params,
        states: layout.states,
        equations: layout.equations,
        outputs,
        inputs: Vec::new(),
        modes,
        checks,
        pool: low.pool,
        switches: Vec::new(),
        events,
    }
}

/// Fills in the Lagrange–Maxwell equations laid out as placeholders: each residual, the
/// coefficients of the rates in it (a row of the mass/inductance matrix: the second rates of
/// the coordinates with inertia, and the rates of the coordinates without inertia where the
/// equation is affine in them), the remaining terms and the source. All equations are
/// substituted in one pass, so that a subexpression they share is rebuilt once.
fn fill_lagrange_equations(
    low: &mut Lowering<'_>,
    layout: &mut Layout,
    coord_equations: &[CoordEquation],
) {
    let zero = low.pool.zero();
    let n_coords = low.coords.len();
    let accelerations: BTreeMap<SymId, ExprId> =
        (0..n_coords).map(|c| (low.coords[c].acc, zero)).collect();
    // One substitution for all equations, so that a subexpression they share (the tip
    // acceleration of a beam, in every modal equation) is substituted once.
    let dynamic_equations: Vec<ExprId> = layout
        .lagrange_rows
        .iter()
        .map(|&(_, c)| coord_equations[c].equation)
        .collect();
    let without_rates_all = low.pool.subst_all(&dynamic_equations, &accelerations);
    // The rates of first-order coordinates are collected too where an equation is affine in
    // them (a Rayleigh dissipation function is quadratic in the rates); otherwise they stay
    // in the remaining terms.
    let first_order_rates: BTreeMap<SymId, ExprId> = layout
        .rate_states
        .iter()
        .map(|&(_, yp)| (yp, zero))
        .collect();
    // The velocity state of each acceleration symbol, and the first-order state of each rate
    // symbol, so that an equation's coefficients are found from the symbols it mentions
    // (a few in a chain), not by trying every coordinate.
    let mut state_of_acceleration = vec![None; low.pool.n_symbols()];
    for (c, &state) in layout.velocity_state.iter().enumerate() {
        if let Some(state) = state {
            state_of_acceleration[low.coords[c].acc.index()] = Some((c, state));
        }
    }
    let mut rate_position = vec![None; low.pool.n_symbols()];
    for (k, &(_, yp)) in layout.rate_states.iter().enumerate() {
        rate_position[yp.index()] = Some(k);
    }
    for (&(eq_idx, c), &without_accelerations) in
        layout.lagrange_rows.iter().zip(&without_rates_all)
    {
        let ce = &coord_equations[c];
        let mut rates = Vec::new();
        // In the order of the coordinates, as the states are.
        let mut accelerations: Vec<(usize, usize)> = low
            .pool
            .symbols_in(ce.equation)
            .filter_map(|sym| state_of_acceleration[sym.index()])
            .collect();
        accelerations.sort_unstable();
        for (c, state) in accelerations {
            let coef = low.pool.diff(ce.equation, low.coords[c].acc);
            if !low.pool.is_zero(coef) {
                rates.push((state, coef));
            }
        }
        let mut without_rates = without_accelerations;
        let mut first_order_terms = Vec::new();
        let mut affine = true;
        let mut first_order_rates_in: Vec<usize> = low
            .pool
            .symbols_in(without_accelerations)
            .filter_map(|sym| rate_position[sym.index()])
            .collect();
        first_order_rates_in.sort_unstable();
        for k in first_order_rates_in {
            let (state, yp) = layout.rate_states[k];
            let coef = low.pool.diff(without_accelerations, yp);
            if low.pool.is_zero(coef) {
                continue;
            }
            if low
                .pool
                .symbols_in(coef)
                .any(|r| rate_position[r.index()].is_some())
            {
                affine = false;
            }
            first_order_terms.push((state, coef));
        }
        if affine && !first_order_terms.is_empty() {
            without_rates = low.pool.subst(without_accelerations, &first_order_rates);
            rates.extend(first_order_terms);
        }
        let rest = low.pool.add(without_rates, ce.source);
        let eq = &mut layout.equations[eq_idx];
        eq.residual = ce.equation;
        eq.rates = rates;
        eq.rest = rest;
        eq.source = ce.source;
    }
}

/// Which symbols (by index) the expressions `roots` mention, in one pass over their symbol
/// sets.
pub(crate) fn mentioned_symbols(pool: &ExprPool, roots: &[ExprId]) -> Vec<bool> {
    let mut mentioned = vec![false; pool.n_symbols()];
    for &e in roots {
        for sym in pool.symbols_in(e) {
            mentioned[sym.index()] = true;
        }
    }
    mentioned
}

/// Which coordinates have no inertia: ∂²L/∂ṙ² vanishes identically, so that T + W_m has no
/// term quadratic in ṙ. Such a coordinate's row of the mass matrix must vanish as well (a
/// positive semidefinite matrix with a zero diagonal entry has a zero row); a coupling through
/// the rate alone makes the matrix indefinite, which is reported.
fn first_order_coordinates(
    low: &mut Lowering<'_>,
    model: &ResolvedModel,
    coord_equations: &[CoordEquation],
    diagnostics: &mut Vec<Diagnostic>,
) -> Vec<bool> {
    let n = low.coords.len();
    let mut first_order = vec![false; n];
    // The test's derivatives and expansions are made in a copy of the pool, so that the
    // derivation's own nodes (and the generated code's names that follow their order) are
    // the same with and without it.
    let mut pool = low.pool.clone();
    let vanishes = |pool: &mut crate::expr::ExprPool, e: ExprId| {
        if pool.is_zero(e) {
            return true;
        }
        let expanded = pool.expand(e);
        pool.is_zero(expanded)
    };
    for c in 0..n {
        let vel = low.coords[c].vel;
        let momentum = coord_equations[c].momentum;
        if !pool.depends_on(momentum, vel) {
            first_order[c] = true;
            continue;
        }
        let diagonal = pool.diff(momentum, vel);
        first_order[c] = vanishes(&mut pool, diagonal);
    }
    let mut coordinate_of_rate = vec![None; pool.n_symbols()];
    for (c, coord) in low.coords.iter().enumerate() {
        coordinate_of_rate[coord.vel.index()] = Some(c);
    }
    for c in (0..n).filter(|&c| first_order[c]) {
        let momentum = coord_equations[c].momentum;
        // The coordinates whose rates the momentum mentions, in their order.
        let mut coupled: Vec<usize> = pool
            .symbols_in(momentum)
            .filter_map(|sym| coordinate_of_rate[sym.index()])
            .filter(|&s| s != c)
            .collect();
        coupled.sort_unstable();
        for s in coupled {
            let vel_s = low.coords[s].vel;
            let coupling = pool.diff(momentum, vel_s);
            if vanishes(&mut pool, coupling) {
                continue;
            }
            let (name, other) = (low.coords[c].name.clone(), low.coords[s].name.clone());
            let spans = CoordinateSpans::new(model);
            let span = spans.get(&name).unwrap_or(low.coords[c].span);
            let secondary = spans
                .get(&other)
                .map(|span| Label {
                    span,
                    message: "coupled through its rate".to_string(),
                })
                .into_iter()
                .collect();
            diagnostics.push(Diagnostic {
                message: format!(
                    "the mass matrix is indefinite: `{name}` has no inertia of its own but its rate is coupled to that of `{other}`"
                ),
                primary: Label {
                    span,
                    message: format!("∂²L/∂ṙ² = 0 for `{name}`"),
                },
                secondary,
                notes: vec![format!(
                    "T + W_m has a term in der({name})·der({other}) but none in der({name})^2: no kinetic or magnetic energy is like that"
                )],
                help: Some(format!(
                    "give `{name}` its own kinetic (or magnetic) energy, or remove the coupling"
                )),
            });
            break;
        }
    }
    first_order
}

/// The kind and name of a coordinate's Lagrange–Maxwell equation ("equation of motion of x",
/// "voltage equation of q"), with `suffix` appended.
pub(crate) fn lagrange_equation(coord: &CoordSyms, suffix: &str) -> (EquationKind, String) {
    let (kind, what) = match coord.kind {
        CoordClass::Mechanical => (EquationKind::Motion, "equation of motion"),
        CoordClass::Modal => (EquationKind::Modal, "modal equation"),
        CoordClass::Charge => (EquationKind::Voltage, "voltage equation"),
    };
    (kind, format!("{what} of {}{suffix}", coord.name))
}

/// Where in the source each coordinate (and each `state` and `algebraic`) is declared, by
/// name, for the diagnostics of later phases: made once, so that naming many coordinates
/// (the members of a family) costs no search each.
pub(crate) struct CoordinateSpans<'m> {
    model: &'m ResolvedModel,
    spans: BTreeMap<&'m str, Span>,
}

impl<'m> CoordinateSpans<'m> {
    pub(crate) fn new(model: &'m ResolvedModel) -> Self {
        let mut spans = BTreeMap::new();
        let declared = model
            .coords
            .iter()
            .map(|c| (c.name.as_str(), c.span))
            .chain(model.algebraics.iter().map(|a| (a.name.as_str(), a.span)))
            .chain(model.states.iter().map(|s| (s.name.as_str(), s.span)));
        for (name, span) in declared {
            spans.entry(name).or_insert(span);
        }
        CoordinateSpans { model, spans }
    }

    /// The declaration of `name`: a coordinate, a modal coordinate (its field's), a `state`
    /// or an `algebraic`.
    pub(crate) fn get(&self, name: &str) -> Option<Span> {
        self.spans.get(name).copied().or_else(|| {
            self.model
                .fields
                .iter()
                .find(|f| {
                    name.strip_prefix(f.name.as_str())
                        .is_some_and(|r| r.starts_with('_'))
                })
                .map(|f| f.span)
        })
    }
}
