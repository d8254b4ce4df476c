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

use std::collections::BTreeMap;

use crate::diagnostics::{Diagnostic, Label, Span};
use crate::expr::{ExprId, ExprPool, SymId};
use crate::mechanics::lower::{CoordClass, CoordSyms, Lowering};
use crate::mechanics::system::{
    Checks, EquationKind, StateRole, SysEquation, SysEvent, SysOutput, SysParam, SysState, System,
};
use crate::resolve::{EnergyKind, ResetTarget, ResolvedModel};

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
}

/// The energies of a model and its dissipation function, each the sum of the terms of its
/// kind in the order written (0 when there are none).
#[derive(Clone, Copy, Debug)]
struct Energies {
    /// T.
    kinetic: ExprId,
    /// V.
    potential: ExprId,
    /// W_m.
    magnetic: ExprId,
    /// W_e.
    electric: ExprId,
    /// The Rayleigh dissipation function F.
    dissipation: ExprId,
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

/// The derivation proper.
fn derive_model(model: &ResolvedModel, options: &DeriveOptions) -> Result<System, Vec<Diagnostic>> {
    let mut low = Lowering::new(model, options.modes);

    let energies = Energies::lower(&mut low, model);
    let Energies {
        potential,
        dissipation,
        ..
    } = energies;
    let lagrangian = energies.lagrangian(&mut low.pool);
    let has_lagrangian = !model.energies.is_empty();

    // Generalised forces and voltages, per coordinate.
    let n_coords = low.coords.len();
    let mut sources: Vec<Vec<ExprId>> = vec![Vec::new(); n_coords];
    for g in model.forces.iter().chain(model.voltages.iter()) {
        let e = low.lower(&g.expr);
        let c = low.coord_of_decl[g.coord];
        sources[c].push(e);
    }
    let sources: Vec<ExprId> = sources.iter().map(|s| low.pool.sum(s)).collect();

    // User equations and outputs are lowered before the cyclic test, which must see them.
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

    // The Lagrange–Maxwell equation of every coordinate.
    let mut coord_equations = Vec::with_capacity(n_coords);
    for (c, &source) in sources.iter().enumerate() {
        let (pos, vel) = (low.coords[c].pos, low.coords[c].vel);
        let momentum = low.pool.diff(lagrangian, vel);
        let d_momentum = low.time_derivative(momentum);
        let d_pos = low.pool.diff(lagrangian, pos);
        let d_diss = low.pool.diff(dissipation, vel);
        let p = &mut low.pool;
        let a = p.sub(d_momentum, d_pos);
        let b = p.add(a, d_diss);
        let equation = p.sub(b, source);
        coord_equations.push(CoordEquation {
            equation,
            source,
            momentum,
        });
    }

    // A coordinate whose rate has no quadratic term in T + W_m (∂²L/∂ṙ² ≡ 0) has no inertia:
    // its Lagrange–Maxwell equation is first order in it (an RC loop, a massless node). Its
    // row of the mass matrix must then vanish too, or the matrix is indefinite.
    let mut diagnostics = std::mem::take(&mut low.diagnostics);
    let first_order = first_order_coordinates(&mut low, model, &coord_equations, &mut diagnostics);

    // A charge is cyclic when the charge itself appears nowhere.
    let mut everything: Vec<ExprId> = vec![lagrangian, dissipation];
    everything.extend(&sources);
    everything.extend(&user_equations);
    everything.extend(&user_outputs);
    everything.extend(coord_equations.iter().map(|c| c.equation));
    let mentioned = mentioned_symbols(&low.pool, &everything);
    let cyclic: Vec<bool> = (0..n_coords)
        .map(|c| {
            low.coords[c].kind == CoordClass::Charge
                && !first_order[c]
                && !mentioned[low.coords[c].pos.index()]
        })
        .collect();

    // Diagnose coordinates whose equation is empty (they appear in nothing).
    for (c, ce) in coord_equations.iter().enumerate() {
        if low.pool.is_zero(ce.equation) {
            let coord = &low.coords[c];
            diagnostics.push(Diagnostic {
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
            });
        }
    }

    // The states, in the order: positions, velocities, capacitor charges, currents, user
    // states, algebraic unknowns, supplied work.
    let mut states: Vec<SysState> = Vec::new();
    let mut equations: Vec<SysEquation> = Vec::new();
    let mut init_map: BTreeMap<SymId, ExprId> = BTreeMap::new();
    let mechanical: Vec<usize> = (0..n_coords)
        .filter(|&c| low.coords[c].kind != CoordClass::Charge && !first_order[c])
        .collect();
    let charges: Vec<usize> = (0..n_coords)
        .filter(|&c| low.coords[c].kind == CoordClass::Charge && !first_order[c])
        .collect();
    let first_order_coords: Vec<usize> = (0..n_coords).filter(|&c| first_order[c]).collect();
    let mut velocity_state = vec![usize::MAX; n_coords];

    // Initial values of declared coordinates (modal coordinates start at zero).
    let mut init_pos = vec![None; n_coords];
    let mut init_vel = vec![None; n_coords];
    for (i, decl) in model.coords.iter().enumerate() {
        let c = low.coord_of_decl[i];
        init_pos[c] = Some(low.lower(&decl.init));
        init_vel[c] = Some(low.lower(&decl.init_rate));
    }
    let zero = low.pool.zero();

    let kinematic = |low: &mut Lowering<'_>,
                     c: usize,
                     role: StateRole,
                     states: &mut Vec<SysState>,
                     equations: &mut Vec<SysEquation>,
                     init: ExprId| {
        let coord = low.coords[c].clone();
        let yp = low.pool.new_symbol(&format!("{}'", coord.name));
        let yp_e = low.pool.sym(yp);
        let vel = low.pool.sym(coord.vel);
        let residual = low.pool.sub(yp_e, vel);
        states.push(SysState {
            name: coord.name.clone(),
            coordinate: coord.name.clone(),
            role,
            unit: coord.unit.clone(),
            differential: true,
            y: coord.pos,
            yp,
            init,
        });
        let zero = low.pool.zero();
        equations.push(SysEquation {
            name: format!("kinematic equation of {}", coord.name),
            kind: EquationKind::Kinematic,
            residual,
            rates: vec![(states.len() - 1, low.pool.one())],
            rest: low.pool.neg(vel),
            source: zero,
        });
    };

    for &c in &mechanical {
        let init = init_pos[c].unwrap_or(zero);
        init_map.insert(low.coords[c].pos, init);
        kinematic(
            &mut low,
            c,
            StateRole::Position,
            &mut states,
            &mut equations,
            init,
        );
    }
    let mut dynamic_rows: Vec<(usize, usize)> = Vec::new(); // (equation index, coordinate)
    let mut push_dynamic = |low: &mut Lowering<'_>,
                            c: usize,
                            role: StateRole,
                            states: &mut Vec<SysState>,
                            equations: &mut Vec<SysEquation>,
                            init_map: &mut BTreeMap<SymId, ExprId>,
                            velocity_state: &mut Vec<usize>,
                            init: ExprId| {
        let coord = low.coords[c].clone();
        let unit = match coord.kind {
            CoordClass::Charge => "A".to_string(),
            _ => rate_unit(&coord.unit),
        };
        velocity_state[c] = states.len();
        init_map.insert(coord.vel, init);
        states.push(SysState {
            name: format!("der({})", coord.name),
            coordinate: coord.name.clone(),
            role,
            unit,
            differential: true,
            y: coord.vel,
            yp: coord.acc,
            init,
        });
        let (kind, name) = lagrange_equation(&coord, "");
        dynamic_rows.push((equations.len(), c));
        let zero = low.pool.zero();
        equations.push(SysEquation {
            name,
            kind,
            residual: zero,
            rates: Vec::new(),
            rest: zero,
            source: zero,
        });
    };
    for &c in &mechanical {
        let init = init_vel[c].unwrap_or(zero);
        push_dynamic(
            &mut low,
            c,
            StateRole::Velocity,
            &mut states,
            &mut equations,
            &mut init_map,
            &mut velocity_state,
            init,
        );
    }
    for &c in &charges {
        if !cyclic[c] {
            let init = init_pos[c].unwrap_or(zero);
            init_map.insert(low.coords[c].pos, init);
            kinematic(
                &mut low,
                c,
                StateRole::Charge,
                &mut states,
                &mut equations,
                init,
            );
        }
    }
    for &c in &charges {
        let init = init_vel[c].unwrap_or(zero);
        push_dynamic(
            &mut low,
            c,
            StateRole::Current,
            &mut states,
            &mut equations,
            &mut init_map,
            &mut velocity_state,
            init,
        );
    }

    // Coordinates without inertia: the coordinate is the state and its rate the state's y′
    // (the rate symbol itself), with the coordinate's own equation, first order in it. When
    // the rate appears in no equation at all (a capacitor divider without resistance), the
    // coordinate is an algebraic unknown instead.
    let in_equations: Vec<ExprId> = coord_equations
        .iter()
        .map(|ce| ce.equation)
        .chain(user_equations.iter().copied())
        .collect();
    let in_equations = mentioned_symbols(&low.pool, &in_equations);
    let rate_appears = |low: &Lowering<'_>, c: usize| in_equations[low.coords[c].vel.index()];
    let mut first_order_rows: Vec<(usize, usize)> = Vec::new();
    for &c in &first_order_coords {
        let coord = low.coords[c].clone();
        let init = init_pos[c].unwrap_or(zero);
        init_map.insert(coord.pos, init);
        let differential = rate_appears(&low, c);
        let yp = if differential {
            coord.vel
        } else {
            low.pool.new_symbol(&format!("{}'", coord.name))
        };
        if init_vel[c].is_some_and(|v| !low.pool.is_zero(v)) {
            diagnostics.push(Diagnostic {
                message: format!("`initial der({})` is given, but `{}` has no inertia", coord.name, coord.name),
                primary: Label {
                    span: coord.span,
                    message: "a coordinate without kinetic or magnetic energy in its rate".to_string(),
                },
                secondary: Vec::new(),
                notes: vec![format!(
                    "the equation of `{}` is first order: its initial rate follows from it (an RC loop switched on at t = 0 starts with i = U/R)",
                    coord.name
                )],
                help: Some(format!(
                    "remove `initial der({})`, or give `{}` an inertia (a kinetic or magnetic energy quadratic in its rate)",
                    coord.name, coord.name
                )),
            });
        }
        states.push(SysState {
            name: coord.name.clone(),
            coordinate: coord.name.clone(),
            role: StateRole::FirstOrder,
            unit: match coord.kind {
                CoordClass::Charge => "C".to_string(),
                _ => coord.unit.clone(),
            },
            differential,
            y: coord.pos,
            yp,
            init,
        });
        let (kind, name) = lagrange_equation(&coord, " (first order)");
        first_order_rows.push((equations.len(), c));
        equations.push(SysEquation {
            name,
            kind,
            residual: zero,
            rates: Vec::new(),
            rest: zero,
            source: zero,
        });
    }
    // The rate of a differential first-order coordinate is the y′ of its state.
    let mut rate_state: Vec<(usize, SymId)> = Vec::new(); // (state index, rate symbol)
    for (s, state) in states.iter().enumerate() {
        if state.role == StateRole::FirstOrder && state.differential {
            rate_state.push((s, state.yp));
        }
    }

    // Fill in the dynamic equations: residual, rate coefficients, remaining terms.
    let accelerations: BTreeMap<SymId, ExprId> =
        (0..n_coords).map(|c| (low.coords[c].acc, zero)).collect();
    // One substitution for all equations, so that a subexpression they share (the tip
    // acceleration of a beam, in every modal equation) is substituted once.
    dynamic_rows.extend(&first_order_rows);
    let dynamic_equations: Vec<ExprId> = dynamic_rows
        .iter()
        .map(|&(_, c)| coord_equations[c].equation)
        .collect();
    let without_rates_all = low.pool.subst_all(&dynamic_equations, &accelerations);
    // The rates of first-order coordinates are collected too where an equation is affine in
    // them (a Rayleigh dissipation function is quadratic in the rates); otherwise they stay
    // in the remaining terms.
    let first_order_rates: BTreeMap<SymId, ExprId> =
        rate_state.iter().map(|&(_, yp)| (yp, zero)).collect();
    // The velocity state of each acceleration symbol, and the first-order state of each rate
    // symbol, so that an equation's coefficients are found from the symbols it mentions
    // (a few in a chain), not by trying every coordinate.
    let mut state_of_acceleration = vec![None; low.pool.n_symbols()];
    for (c, &state) in velocity_state.iter().enumerate() {
        if state != usize::MAX {
            state_of_acceleration[low.coords[c].acc.index()] = Some((c, state));
        }
    }
    let mut rate_position = vec![None; low.pool.n_symbols()];
    for (k, &(_, yp)) in rate_state.iter().enumerate() {
        rate_position[yp.index()] = Some(k);
    }
    for (&(eq_idx, c), &without_accelerations) in dynamic_rows.iter().zip(&without_rates_all) {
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
            let (state, yp) = rate_state[k];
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
        let eq = &mut equations[eq_idx];
        eq.residual = ce.equation;
        eq.rates = rates;
        eq.rest = rest;
        eq.source = ce.source;
    }

    // User states, algebraic unknowns and their equations.
    for (i, decl) in model.states.iter().enumerate() {
        let init = low.lower(&decl.init);
        let (y, yp) = low.extras[i];
        init_map.insert(y, init);
        states.push(SysState {
            name: decl.name.clone(),
            coordinate: decl.name.clone(),
            role: StateRole::Extra,
            unit: decl.unit.to_string(),
            differential: true,
            y,
            yp,
            init,
        });
    }
    for (i, decl) in model.algebraics.iter().enumerate() {
        let init = low.lower(&decl.init);
        let y = low.algebraics[i];
        let yp = low.pool.new_symbol(&format!("{}'", decl.name));
        init_map.insert(y, init);
        states.push(SysState {
            name: decl.name.clone(),
            coordinate: decl.name.clone(),
            role: StateRole::Algebraic,
            unit: decl.unit.to_string(),
            differential: false,
            y,
            yp,
            init,
        });
    }
    for (i, (decl, &residual)) in model.equations.iter().zip(&user_equations).enumerate() {
        let name = match &decl.label {
            Some(label) => format!("equation {label}"),
            None => format!("equation {}", i + 1),
        };
        equations.push(SysEquation {
            name,
            kind: EquationKind::User,
            residual,
            rates: Vec::new(),
            rest: residual,
            source: zero,
        });
    }

    // The energy function, the supplied power, and the work state.
    let mut outputs: Vec<SysOutput> = model
        .outputs
        .iter()
        .zip(&user_outputs)
        .map(|(o, &expr)| SysOutput {
            name: o.name.clone(),
            unit: o.unit.to_string(),
            description: o.description.clone(),
            expr,
        })
        .collect();
    let mut checks = Checks::default();
    if has_lagrangian && !options.no_audit {
        let mut energy_terms = Vec::new();
        let mut power_terms = Vec::new();
        for (c, &source) in sources.iter().enumerate() {
            let vel = low.coords[c].vel;
            let v = low.pool.sym(vel);
            let momentum = low.pool.diff(lagrangian, vel);
            energy_terms.push(low.pool.mul(v, momentum));
            power_terms.push(low.pool.mul(source, v));
            let d_diss = low.pool.diff(dissipation, vel);
            let loss = low.pool.mul(v, d_diss);
            power_terms.push(low.pool.neg(loss));
        }
        let explicit_time = low.pool.diff(lagrangian, low.time);
        power_terms.push(low.pool.neg(explicit_time));
        // A user state inside an energy changes E along its own equation, as an input would:
        // dE/dt gains −∂L/∂s·s′, which the supplied power counts.
        for &(y, yp) in &low.extras {
            if low.pool.depends_on(lagrangian, y) {
                let d = low.pool.diff(lagrangian, y);
                let rate = low.pool.sym(yp);
                let term = low.pool.mul(d, rate);
                power_terms.push(low.pool.neg(term));
            }
        }
        let sum_vp = low.pool.sum(&energy_terms);
        let energy = low.pool.sub(sum_vp, lagrangian);
        let power = low.pool.sum(&power_terms);
        match audit_obstacle(&low, &states, lagrangian, energy, power) {
            Some(note) => checks.audit_note = Some(note),
            None => {
                let energy0 = low.pool.subst(energy, &init_map);

                let work = low.pool.new_symbol("W_supplied");
                let work_rate = low.pool.new_symbol("W_supplied'");
                let w = low.pool.sym(work);
                let wp = low.pool.sym(work_rate);
                let residual = low.pool.sub(wp, power);
                states.push(SysState {
                    name: "W_supplied".to_string(),
                    coordinate: "energy audit".to_string(),
                    role: StateRole::Work,
                    unit: "J".to_string(),
                    differential: true,
                    y: work,
                    yp: work_rate,
                    init: zero,
                });
                let one = low.pool.one();
                equations.push(SysEquation {
                    name: "supplied work".to_string(),
                    kind: EquationKind::Work,
                    residual,
                    rates: vec![(states.len() - 1, one)],
                    rest: low.pool.neg(power),
                    source: zero,
                });
                let drift = {
                    let p = &mut low.pool;
                    let a = p.sub(energy, energy0);
                    p.sub(a, w)
                };
                outputs.push(SysOutput {
                    name: "energy".to_string(),
                    unit: "J".to_string(),
                    description: Some("E = Σ ṙ·∂L/∂ṙ − L".to_string()),
                    expr: energy,
                });
                outputs.push(SysOutput {
                    name: "power".to_string(),
                    unit: "W".to_string(),
                    description: Some(
                        "P = Σ Q·ṙ + Σ u·i − Σ ṙ·∂F/∂ṙ − ∂L/∂t, so that dE/dt = P".to_string(),
                    ),
                    expr: power,
                });
                outputs.push(SysOutput {
                    name: "energy_audit".to_string(),
                    unit: "J".to_string(),
                    description: Some(
                        "E(t) − E(0) − ∫ P dt, zero along exact solutions".to_string(),
                    ),
                    expr: drift,
                });
                checks.energy = Some(energy);
                checks.power = Some(power);
            }
        }
    }

    // Events: the condition as a function that becomes positive when it fires, and the states
    // it resets.
    let mut events = Vec::new();
    for w in &model.events {
        let (l, r) = (low.lower(&w.lhs), low.lower(&w.rhs));
        let function = if w.greater {
            low.pool.sub(l, r)
        } else {
            low.pool.sub(r, l)
        };
        let mut resets = Vec::new();
        for reset in &w.resets {
            let (sym, what) = match reset.target {
                ResetTarget::Coord(i) => {
                    let c = low.coord_of_decl[i];
                    (low.coords[c].pos, low.coords[c].name.clone())
                }
                ResetTarget::Rate(i) => {
                    let c = low.coord_of_decl[i];
                    (low.coords[c].vel, format!("der({})", low.coords[c].name))
                }
                ResetTarget::State(i) => (low.extras[i].0, model.states[i].name.clone()),
            };
            let value = low.lower(&reset.value);
            match states.iter().position(|s| s.y == sym) {
                Some(state) => resets.push((state, value)),
                None => diagnostics.push(Diagnostic {
                    message: format!("`{what}` is not a state of the derived system"),
                    primary: Label {
                        span: reset.span,
                        message: "cannot be reset".to_string(),
                    },
                    secondary: Vec::new(),
                    notes: vec![format!(
                        "the equations decide `{what}`: the rate of a coordinate without inertia, or a charge that appears only through its current"
                    )],
                    help: Some("reset a coordinate with inertia, its velocity, or a `state`".to_string()),
                }),
            }
            let rates: Vec<SymId> = states.iter().map(|s| s.yp).collect();
            if rates.iter().any(|&yp| low.pool.depends_on(value, yp)) {
                diagnostics.push(Diagnostic {
                    message: "a reset value uses a rate that is not a state".to_string(),
                    primary: Label {
                        span: reset.span,
                        message: "uses the rate of a coordinate without inertia or of a `state`"
                            .to_string(),
                    },
                    secondary: Vec::new(),
                    notes: vec![
                        "a reset is evaluated from the states just before the event".to_string(),
                    ],
                    help: Some(
                        "write the new value in terms of coordinates, velocities and states"
                            .to_string(),
                    ),
                });
            }
        }
        let condition = format!(
            "when {} {} {}",
            low.pool.display(l),
            if w.greater { ">" } else { "<" },
            low.pool.display(r)
        );
        events.push(SysEvent {
            name: condition,
            function,
            resets,
        });
    }

    // A reset changes the energy at an instant (an impact with restitution e keeps e² of the
    // kinetic energy): the supplied-work state takes the jump, so that the audit E − E(0) − W
    // stays zero across events.
    if let (Some(energy), Some(work)) = (
        checks.energy,
        states.iter().position(|s| s.role == StateRole::Work),
    ) {
        for event in &mut events {
            let map: BTreeMap<SymId, ExprId> = event
                .resets
                .iter()
                .map(|&(state, value)| (states[state].y, value))
                .collect();
            let after = low.pool.subst(energy, &map);
            let jump = low.pool.sub(after, energy);
            let w = low.pool.sym(states[work].y);
            let value = low.pool.add(w, jump);
            event.resets.push((work, value));
        }
    }

    // An output may not use the rate of an algebraic coordinate: the system does not have it.
    for (o, &expr) in model.outputs.iter().zip(&user_outputs) {
        for s in states
            .iter()
            .filter(|s| s.role == StateRole::FirstOrder && !s.differential)
        {
            let c = first_order_coords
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

    if diagnostics.is_empty() {
        let n_states = states.len();
        let n_equations = equations.len();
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
    if !diagnostics.is_empty() {
        return Err(diagnostics);
    }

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
    let mut system = System {
        name: match options.modes {
            Some(n) if modes.is_some() => format!("{}_m{n}", model.name),
            _ => model.name.clone(),
        },
        description: model.description.clone(),
        time: low.time,
        params,
        states,
        equations,
        outputs,
        modes,
        checks,
        pool: low.pool,
        switches: Vec::new(),
        events,
    };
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
    crate::mechanics::checks::natural_frequencies(&mut system, potential);
    Ok(system)
}

/// Which symbols (by index) the expressions `roots` mention, in one pass over their symbol
/// sets.
fn mentioned_symbols(pool: &ExprPool, roots: &[ExprId]) -> Vec<bool> {
    let mut mentioned = vec![false; pool.n_symbols()];
    for &e in roots {
        for sym in pool.symbols_in(e) {
            mentioned[sym.index()] = true;
        }
    }
    mentioned
}

/// Why the energy audit E(t) − E(0) − ∫P dt cannot be formed for this model, if it cannot:
/// E or P would need a rate the system does not have (that of an algebraic unknown, of an
/// algebraic coordinate, or the second rate of a user state). The audit is then left out, with
/// the reason, rather than silently wrong.
fn audit_obstacle(
    low: &Lowering<'_>,
    states: &[SysState],
    lagrangian: ExprId,
    energy: ExprId,
    power: ExprId,
) -> Option<String> {
    for a in states.iter().filter(|s| s.role == StateRole::Algebraic) {
        if low.pool.depends_on(lagrangian, a.y) {
            return Some(format!(
                "an energy depends on the algebraic unknown `{}`, whose rate the system does not have, so dE/dt cannot be formed; the energy audit is left out",
                a.name
            ));
        }
    }
    for s in states.iter().filter(|s| s.role == StateRole::Extra) {
        if low.pool.depends_on(lagrangian, s.yp) {
            return Some(format!(
                "an energy depends on der({}) of a user state, so dE/dt would need its second rate; the energy audit is left out",
                s.name
            ));
        }
    }
    let mut allowed = vec![false; low.pool.n_symbols()];
    allowed[low.time.index()] = true;
    for sym in low
        .params
        .iter()
        .copied()
        .chain(states.iter().flat_map(|s| [s.y, s.yp]))
    {
        allowed[sym.index()] = true;
    }
    for e in [energy, power] {
        if let Some(stray) = low.pool.symbols_in(e).find(|s| !allowed[s.index()]) {
            let name = low.pool.symbol_name(stray);
            return Some(format!(
                "the energy balance needs {name}, the rate of a coordinate whose rate appears in no equation (an algebraic coordinate); the energy audit is left out"
            ));
        }
    }
    if states
        .iter()
        .filter(|s| s.role == StateRole::FirstOrder)
        .any(|s| low.pool.depends_on(energy, s.yp))
    {
        return Some(
            "the energy function depends on the rate of a coordinate without inertia, whose initial value is known only once the run starts; the energy audit is left out"
                .to_string(),
        );
    }
    None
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
fn lagrange_equation(coord: &CoordSyms, suffix: &str) -> (EquationKind, String) {
    let (kind, what) = match coord.kind {
        CoordClass::Mechanical => (EquationKind::Motion, "equation of motion"),
        CoordClass::Modal => (EquationKind::Modal, "modal equation"),
        CoordClass::Charge => (EquationKind::Voltage, "voltage equation"),
    };
    (kind, format!("{what} of {}{suffix}", coord.name))
}

/// The unit of a rate: `rad` → `rad/s`, `m` → `m/s`.
fn rate_unit(unit: &str) -> String {
    if unit.is_empty() || unit == "1" {
        "1/s".to_string()
    } else if unit.contains('/') || unit.contains(' ') {
        format!("({unit})/s")
    } else {
        format!("{unit}/s")
    }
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
