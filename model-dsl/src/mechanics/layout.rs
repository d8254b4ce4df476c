//! The state layout of the first-order system: which states each coordinate, `state` and
//! `algebraic` becomes, in which order, with which y and y′ symbols and initial values, and
//! which equation goes with each state.
//!
//! The order of y is: positions (mechanical and modal), velocities, capacitor charges,
//! currents, coordinates without inertia, user states, algebraic unknowns (then the
//! supplied work, which `audit` adds). A coordinate with inertia contributes its position
//! with the kinematic equation r′ − ṙ = 0 and its rate with its Lagrange–Maxwell equation; a
//! cyclic charge contributes its current alone; a coordinate without inertia is one state
//! whose y′ is its rate symbol (or, when that rate appears in no equation, an algebraic
//! unknown with a fresh y′ symbol). The Lagrange–Maxwell equations are laid out as
//! placeholders (named, with zero residual) that `lagrange` fills in. This module decides the
//! layout only: it derives nothing.

use std::collections::BTreeMap;

use crate::diagnostics::{Diagnostic, Label};
use crate::expr::{ExprId, SymId};
use crate::mechanics::lagrange::{CoordinateForms, lagrange_equation, mentioned_symbols};
use crate::mechanics::lower::{CoordClass, Lowering};
use crate::mechanics::system::{EquationKind, StateRole, SysEquation, SysState};
use crate::resolve::ResolvedModel;

/// The states and equations of the system, in their order, with what the later passes need to
/// find a coordinate's states and equations.
///
/// Invariants: `equations` has one entry per state of the coordinates and of the user's
/// declarations, in the same order (the model's `equation`s standing for its `state`s and
/// `algebraic`s together); every y symbol of a state has its initial value in `init`.
pub(crate) struct Layout {
    /// The states, in the order of y.
    pub(crate) states: Vec<SysState>,
    /// The residual components, the Lagrange–Maxwell ones placeholders until filled in.
    pub(crate) equations: Vec<SysEquation>,
    /// The initial value of each state's y symbol (for E(0) of the energy audit).
    pub(crate) init: BTreeMap<SymId, ExprId>,
    /// For each coordinate, its velocity (or current) state, when it has one.
    pub(crate) velocity_state: Vec<Option<usize>>,
    /// The Lagrange–Maxwell equations as (equation index, coordinate): those of the
    /// coordinates with inertia in the order of their velocity states, then those of the
    /// coordinates without inertia.
    pub(crate) lagrange_rows: Vec<(usize, usize)>,
    /// The differential states of coordinates without inertia, with their rate symbols (the
    /// states' y′): (state index, rate symbol), in the order of the states.
    pub(crate) rate_states: Vec<(usize, SymId)>,
    /// The coordinates without inertia, in their order.
    pub(crate) first_order: Vec<usize>,
}

impl Layout {
    /// The states of the generalised coordinates and their equations (the Lagrange–Maxwell
    /// ones as placeholders), with their initial values. `equations` are the Lagrange–Maxwell
    /// and user equations, in which the rate of a coordinate without inertia must appear for it
    /// to be differential. An initial rate given to a coordinate without inertia is reported in
    /// `diagnostics`.
    pub(crate) fn coordinates(
        low: &mut Lowering<'_>,
        model: &ResolvedModel,
        forms: &CoordinateForms,
        equations: &[ExprId],
        diagnostics: &mut Vec<Diagnostic>,
    ) -> Layout {
        let n_coords = low.coords.len();
        let first_order = &forms.first_order;
        let mut layout = Layout {
            states: Vec::new(),
            equations: Vec::new(),
            init: BTreeMap::new(),
            velocity_state: vec![None; n_coords],
            lagrange_rows: Vec::new(),
            rate_states: Vec::new(),
            first_order: (0..n_coords).filter(|&c| first_order[c]).collect(),
        };
        let mechanical: Vec<usize> = (0..n_coords)
            .filter(|&c| low.coords[c].kind != CoordClass::Charge && !first_order[c])
            .collect();
        let charges: Vec<usize> = (0..n_coords)
            .filter(|&c| low.coords[c].kind == CoordClass::Charge && !first_order[c])
            .collect();

        // Initial values of declared coordinates (modal coordinates start at zero).
        let mut init_pos = vec![None; n_coords];
        let mut init_vel = vec![None; n_coords];
        for (i, decl) in model.coords.iter().enumerate() {
            let c = low.coord_of_decl[i];
            init_pos[c] = Some(low.lower(&decl.init));
            init_vel[c] = Some(low.lower(&decl.init_rate));
        }
        let zero = low.pool.zero();

        for &c in &mechanical {
            let init = init_pos[c].unwrap_or(zero);
            layout.push_kinematic(low, c, StateRole::Position, init);
        }
        for &c in &mechanical {
            let init = init_vel[c].unwrap_or(zero);
            layout.push_lagrange(low, c, StateRole::Velocity, init);
        }
        for &c in &charges {
            if !forms.cyclic[c] {
                let init = init_pos[c].unwrap_or(zero);
                layout.push_kinematic(low, c, StateRole::Charge, init);
            }
        }
        for &c in &charges {
            let init = init_vel[c].unwrap_or(zero);
            layout.push_lagrange(low, c, StateRole::Current, init);
        }

        // Coordinates without inertia: the coordinate is the state and its rate the state's y′
        // (the rate symbol itself), with the coordinate's own equation, first order in it. When
        // the rate appears in no equation at all (a capacitor divider without resistance), the
        // coordinate is an algebraic unknown instead.
        let in_equations = mentioned_symbols(&low.pool, equations);
        for k in 0..layout.first_order.len() {
            let c = layout.first_order[k];
            let coord = low.coords[c].clone();
            let init = init_pos[c].unwrap_or(zero);
            layout.init.insert(coord.pos, init);
            let differential = in_equations[coord.vel.index()];
            let yp = if differential {
                coord.vel
            } else {
                low.pool.new_symbol(&format!("{}'", coord.name))
            };
            if init_vel[c].is_some_and(|v| !low.pool.is_zero(v)) {
                diagnostics.push(initial_rate_without_inertia(&coord.name, coord.span));
            }
            layout.states.push(SysState {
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
            layout.lagrange_rows.push((layout.equations.len(), c));
            layout.equations.push(placeholder(name, kind, zero));
        }
        // The rate of a differential first-order coordinate is the y′ of its state.
        for (s, state) in layout.states.iter().enumerate() {
            if state.role == StateRole::FirstOrder && state.differential {
                layout.rate_states.push((s, state.yp));
            }
        }
        layout
    }

    /// Adds the user's `state`s and `algebraic`s, with their initial values, and the user's
    /// `equation`s (`residuals`, lowered in the order written).
    pub(crate) fn user_states(
        &mut self,
        low: &mut Lowering<'_>,
        model: &ResolvedModel,
        residuals: &[ExprId],
    ) {
        for (i, decl) in model.states.iter().enumerate() {
            let init = low.lower(&decl.init);
            let (y, yp) = low.extras[i];
            self.init.insert(y, init);
            self.states.push(SysState {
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
            self.init.insert(y, init);
            self.states.push(SysState {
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
        let zero = low.pool.zero();
        for (i, (decl, &residual)) in model.equations.iter().zip(residuals).enumerate() {
            let name = match &decl.label {
                Some(label) => format!("equation {label}"),
                None => format!("equation {}", i + 1),
            };
            self.equations.push(SysEquation {
                name,
                kind: EquationKind::User,
                residual,
                rates: Vec::new(),
                rest: residual,
                source: zero,
            });
        }
    }

    /// The position (or charge) state of coordinate `c`, with a fresh y′ symbol, and its
    /// kinematic equation y′ − ṙ = 0.
    fn push_kinematic(&mut self, low: &mut Lowering<'_>, c: usize, role: StateRole, init: ExprId) {
        let coord = low.coords[c].clone();
        self.init.insert(coord.pos, init);
        let yp = low.pool.new_symbol(&format!("{}'", coord.name));
        let yp_e = low.pool.sym(yp);
        let vel = low.pool.sym(coord.vel);
        let residual = low.pool.sub(yp_e, vel);
        self.states.push(SysState {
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
        self.equations.push(SysEquation {
            name: format!("kinematic equation of {}", coord.name),
            kind: EquationKind::Kinematic,
            residual,
            rates: vec![(self.states.len() - 1, low.pool.one())],
            rest: low.pool.neg(vel),
            source: zero,
        });
    }

    /// The velocity (or current) state of coordinate `c`, y = ṙ and y′ = r̈, and its
    /// Lagrange–Maxwell equation as a placeholder.
    fn push_lagrange(&mut self, low: &mut Lowering<'_>, c: usize, role: StateRole, init: ExprId) {
        let coord = low.coords[c].clone();
        let unit = match coord.kind {
            CoordClass::Charge => "A".to_string(),
            _ => rate_unit(&coord.unit),
        };
        self.velocity_state[c] = Some(self.states.len());
        self.init.insert(coord.vel, init);
        self.states.push(SysState {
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
        self.lagrange_rows.push((self.equations.len(), c));
        let zero = low.pool.zero();
        self.equations.push(placeholder(name, kind, zero));
    }
}

/// A Lagrange–Maxwell equation before it is filled in: its name and kind, zero elsewhere.
fn placeholder(name: String, kind: EquationKind, zero: ExprId) -> SysEquation {
    SysEquation {
        name,
        kind,
        residual: zero,
        rates: Vec::new(),
        rest: zero,
        source: zero,
    }
}

/// The error of an `initial der(NAME)` given to a coordinate without inertia.
fn initial_rate_without_inertia(name: &str, span: crate::diagnostics::Span) -> Diagnostic {
    Diagnostic {
        message: format!("`initial der({name})` is given, but `{name}` has no inertia"),
        primary: Label {
            span,
            message: "a coordinate without kinetic or magnetic energy in its rate".to_string(),
        },
        secondary: Vec::new(),
        notes: vec![format!(
            "the equation of `{name}` is first order: its initial rate follows from it (an RC loop switched on at t = 0 starts with i = U/R)"
        )],
        help: Some(format!(
            "remove `initial der({name})`, or give `{name}` an inertia (a kinetic or magnetic energy quadratic in its rate)"
        )),
    }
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
