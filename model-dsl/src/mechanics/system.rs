//! The derived system: the output of the derivation and the input of code generation.
//!
//! A [`System`] is a first-order implicit system F(t, y, y′; p) = 0 whose residual components
//! are expressions in one [`ExprPool`]. Every state owns two pool symbols, `y` (its value) and
//! `yp` (its time derivative); every parameter owns one symbol; time is `time`. Nothing else
//! may appear free in a residual, an output or an initial value (checked by [`System::verify`]).
//!
//! The structure of the Lagrange–Maxwell equations is kept visible: each dynamic equation
//! records the coefficients of the rates it contains (a row of the mass/inductance matrix) and
//! the remaining terms, so that printing can group the equations the way papers write them.
//! This module knows nothing of the source syntax.

use crate::expr::{ExprId, ExprPool, SymId};
pub use crate::mechanics::switches::{Switch, SwitchReset};

/// A derived system of equations, ready for code generation or interpretation.
#[derive(Clone, Debug)]
pub struct System {
    /// The model's name (from `model NAME`), with the variant suffix when one was asked for.
    pub name: String,
    /// The model's description.
    pub description: Option<String>,
    /// The expression pool holding every expression of the system.
    pub pool: ExprPool,
    /// The symbol of time t.
    pub time: SymId,
    /// The parameters, in declaration order.
    pub params: Vec<SysParam>,
    /// The states, in the order of y.
    pub states: Vec<SysState>,
    /// The residual components, one per state, in the same order.
    pub equations: Vec<SysEquation>,
    /// The named outputs, user outputs first, then the energy audit.
    pub outputs: Vec<SysOutput>,
    /// The inputs (`input` declarations), in source order.
    pub inputs: Vec<SysInput>,
    /// The mode count of each field, when the model has fields (for variant names).
    pub modes: Option<usize>,
    /// The physical consistency checks made on the derived equations.
    pub checks: Checks,
    /// The switches of the frozen form ([`System::frozen`]); empty in a system as derived.
    pub switches: Vec<Switch>,
    /// The `when` events of the model.
    pub events: Vec<SysEvent>,
}

/// A `when` event: it fires at the instant `function` becomes positive (crosses zero upward),
/// and sets each reset state to its value computed from the states just before.
#[derive(Clone, Debug)]
pub struct SysEvent {
    /// Where it is written, for messages.
    pub name: String,
    /// The condition as a function that is positive where the condition holds.
    pub function: ExprId,
    /// (state index, new value), all computed before any is set.
    pub resets: Vec<(usize, ExprId)>,
}

/// The physical consistency checks of a derived model (see `mechanics::checks`).
#[derive(Clone, Debug, Default)]
pub struct Checks {
    /// The coordinates (by dynamic state name) of the mass/inductance matrix, in its order.
    pub mass_coordinates: Vec<String>,
    /// Pairs (r, s) whose coefficients M_rs and M_sr differ symbolically (empty when symmetric).
    pub asymmetric_pairs: Vec<(String, String)>,
    /// The eigenvalues of the mechanical block of M at the initial state, ascending.
    pub mechanical_eigenvalues: Vec<f64>,
    /// The eigenvalues of the electrical block (the inductance matrix) at the initial state.
    pub electrical_eigenvalues: Vec<f64>,
    /// The coordinates without inertia (first-order equations), by state name.
    pub first_order_coordinates: Vec<String>,
    /// Those of them whose rate appears in no equation: algebraic unknowns.
    pub algebraic_coordinates: Vec<String>,
    /// The smallest singular value relative to the largest of the first-order block ∂F/∂ṙ
    /// (equilibrated) at the initial state, when the model has differential first-order
    /// coordinates.
    pub first_order_block: Option<f64>,
    /// The same ratio for the index-1 matrix [∂F/∂y′ differential | ∂F/∂y algebraic] of the
    /// whole system, when the model has first-order coordinates or algebraic unknowns (a
    /// derived system always passed: a singular one is an error).
    pub index_one: Option<f64>,
    /// Why the energy audit was left out, when it was (a quantity whose rate the system does
    /// not have); the audit is then absent rather than wrong.
    pub audit_note: Option<String>,
    /// The energy function E = Σ ṙ·∂L/∂ṙ − L, when the model has a Lagrangian.
    pub energy: Option<ExprId>,
    /// The supplied power P with dE/dt = P along solutions.
    pub power: Option<ExprId>,
    /// The natural frequencies (Hz) of the mechanical subsystem linearised at the initial
    /// state, from M and K = ∂²V/∂q∂q, ascending, a rigid-body mode as 0 (empty when there is
    /// no potential energy, or when the pair has no real frequencies: M singular or the initial
    /// state an unstable equilibrium).
    pub natural_frequencies_hz: Vec<f64>,
    /// Why the natural frequencies were left out although the model has a potential energy,
    /// when the reason is the model's size (a coupled block of M and K larger than
    /// `mechanics::MAX_MODAL_BLOCK` coordinates).
    pub natural_frequencies_note: Option<String>,
}

/// A parameter of the system.
#[derive(Clone, Debug)]
pub struct SysParam {
    /// The name as written in the model file.
    pub name: String,
    /// The default value (SI).
    pub value: f64,
    /// The unit as written in the model file (`Hz`, `rad/s`), or rendered from its dimension
    /// when none was written.
    pub unit: String,
    /// The description from the model file.
    pub description: Option<String>,
    /// The symbol standing for the parameter in the pool.
    pub sym: SymId,
}

/// What a state stands for.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum StateRole {
    /// The position of a mechanical (or modal) coordinate.
    Position,
    /// The velocity of a mechanical (or modal) coordinate.
    Velocity,
    /// An electrical charge that appears itself (a capacitor), so it stays a state.
    Charge,
    /// The current (rate of a charge coordinate).
    Current,
    /// A coordinate without inertia (no kinetic or magnetic energy in its rate): the
    /// coordinate is the state, its rate the state's y′, and its Lagrange–Maxwell equation is
    /// first order in it. Algebraic (`differential` false) when its rate appears in no
    /// equation.
    FirstOrder,
    /// A user-declared first-order state.
    Extra,
    /// A user-declared algebraic unknown.
    Algebraic,
    /// The supplied-work integral added by the compiler for the energy audit.
    Work,
}

/// One component of y.
#[derive(Clone, Debug)]
pub struct SysState {
    /// The state's name (`theta`, `der(theta)`, `w_1`, `der(e_u)`, ...).
    pub name: String,
    /// The coordinate or declaration it belongs to.
    pub coordinate: String,
    /// What it stands for.
    pub role: StateRole,
    /// The unit, rendered.
    pub unit: String,
    /// Whether y′ of this state appears in the residual (false for algebraic unknowns).
    pub differential: bool,
    /// The symbol of the state's value yᵢ.
    pub y: SymId,
    /// The symbol of the state's rate y′ᵢ.
    pub yp: SymId,
    /// The initial value y(t₀), an expression of the parameters.
    pub init: ExprId,
}

/// Which kind of equation a residual component is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EquationKind {
    /// r′ − ṙ = 0 for a coordinate's position (or a capacitor's charge).
    Kinematic,
    /// A Lagrange–Maxwell equation of a mechanical coordinate.
    Motion,
    /// A Lagrange–Maxwell equation of a modal coordinate of a field.
    Modal,
    /// A Lagrange–Maxwell equation of a charge coordinate (a voltage equation).
    Voltage,
    /// A user `equation` for an extra state or algebraic unknown.
    User,
    /// W′ − P = 0 for the supplied-work integral.
    Work,
}

/// One residual component Fᵢ(t, y, y′) = 0.
#[derive(Clone, Debug)]
pub struct SysEquation {
    /// A name in the model's terms, e.g. "voltage equation of e_u".
    pub name: String,
    /// What kind of equation it is.
    pub kind: EquationKind,
    /// The residual expression.
    pub residual: ExprId,
    /// For Lagrange–Maxwell equations: the coefficients of the rates, as (state index, coefficient),
    /// so that `residual = Σ coefficient·y′[state] + rest − source`. Empty for other kinds.
    pub rates: Vec<(usize, ExprId)>,
    /// The remaining terms (without the rates and without the source).
    pub rest: ExprId,
    /// The generalised force or source voltage (right-hand side as printed).
    pub source: ExprId,
}

/// A named output.
#[derive(Clone, Debug)]
pub struct SysOutput {
    /// The output's name.
    pub name: String,
    /// The unit, rendered.
    pub unit: String,
    /// The description.
    pub description: Option<String>,
    /// The expression (of t, y, y′ and the parameters).
    pub expr: ExprId,
}

/// An input u: a quantity the model file declares with `input NAME = VALUE`, whose value
/// u₀(t, p) is inlined wherever the input is used, and with respect to which the system keeps
/// its derivatives, so that an analysis can perturb it (u = u₀ + δu) without the derivation
/// being repeated. No expression of the system refers to δu.
#[derive(Clone, Debug)]
pub struct SysInput {
    /// The input's name.
    pub name: String,
    /// The unit, rendered (or as written).
    pub unit: String,
    /// The description.
    pub description: Option<String>,
    /// Its value u₀(t, p): an expression of time and the parameters.
    pub value: ExprId,
    /// ∂Fᵢ/∂u for every equation i, in equation order (the zero expression where Fᵢ does not
    /// depend on u).
    pub residual_derivatives: Vec<ExprId>,
    /// ∂gₖ/∂u for every output k, in output order.
    pub output_derivatives: Vec<ExprId>,
}

/// A broken invariant of a [`System`]: always a bug in the compiler, never the model's fault.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SystemBug {
    /// The number of equations differs from the number of states.
    #[error("internal error: {states} states but {equations} equations")]
    NotSquare {
        /// The number of states.
        states: usize,
        /// The number of equations.
        equations: usize,
    },
    /// Two states, or two outputs, or a state and an output, have the same name (a table of
    /// results would have two columns of that name).
    #[error("internal error: the name `{name}` is used by two states or outputs")]
    DuplicateName {
        /// The name.
        name: String,
    },
    /// An expression refers to a symbol that is not a state, parameter or time.
    #[error("internal error: {what} refers to the stray symbol `{symbol}` ({id:?})")]
    StraySymbol {
        /// Which expression.
        what: String,
        /// The symbol's name.
        symbol: String,
        /// The symbol.
        id: SymId,
    },
}

impl System {
    /// The index of the state with this name.
    pub fn state_index(&self, name: &str) -> Option<usize> {
        self.states.iter().position(|s| s.name == name)
    }

    /// The index of the parameter with this name.
    pub fn param_index(&self, name: &str) -> Option<usize> {
        self.params.iter().position(|p| p.name == name)
    }

    /// Checks the invariants stated in the module documentation:
    /// one residual per state, and no free symbol other than states, rates, parameters and time
    /// (initial values: parameters only).
    pub fn verify(&self) -> Result<(), SystemBug> {
        if self.states.len() != self.equations.len() {
            return Err(SystemBug::NotSquare {
                states: self.states.len(),
                equations: self.equations.len(),
            });
        }
        let mut names = std::collections::HashSet::new();
        for name in self
            .states
            .iter()
            .map(|s| &s.name)
            .chain(self.outputs.iter().map(|o| &o.name))
        {
            if !names.insert(name.as_str()) {
                return Err(SystemBug::DuplicateName { name: name.clone() });
            }
        }
        let mut allowed = vec![false; self.pool.n_symbols()];
        let mut param_only = vec![false; self.pool.n_symbols()];
        allowed[self.time.index()] = true;
        for p in &self.params {
            allowed[p.sym.index()] = true;
            param_only[p.sym.index()] = true;
        }
        for s in &self.states {
            allowed[s.y.index()] = true;
            allowed[s.yp.index()] = true;
        }
        for s in &self.switches {
            allowed[s.mode.index()] = true;
        }
        let check = |what: String, e: ExprId, ok: &[bool]| -> Result<(), SystemBug> {
            match self
                .pool
                .free_symbols(e)
                .into_iter()
                .find(|s| !ok[s.index()])
            {
                Some(id) => Err(SystemBug::StraySymbol {
                    what,
                    symbol: self.pool.symbol_name(id).to_string(),
                    id,
                }),
                None => Ok(()),
            }
        };
        for eq in &self.equations {
            check(eq.name.clone(), eq.residual, &allowed)?;
        }
        for o in &self.outputs {
            check(format!("output `{}`", o.name), o.expr, &allowed)?;
        }
        for e in &self.events {
            check(e.name.clone(), e.function, &allowed)?;
            for &(_, value) in &e.resets {
                check(e.name.clone(), value, &allowed)?;
            }
        }
        for s in &self.states {
            check(
                format!("initial value of `{}`", s.name),
                s.init,
                &param_only,
            )?;
        }
        Ok(())
    }
}
