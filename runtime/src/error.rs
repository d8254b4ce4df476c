//! [`SolveError`]: every way an integration can fail, as a value.
//!
//! Each variant carries the numbers a user needs to understand the failure (time, step size,
//! order, the worst component and the name of its equation from the model). This module must
//! not know how the solver detects the failures.

use std::fmt::Write as _;

/// An equation of the model and its residual at the point where a failure was detected.
#[derive(Clone, Debug, PartialEq)]
pub struct EquationResidual {
    /// The equation (residual component) index.
    pub eqn_idx: usize,
    /// The model's name for it ([`crate::ModelInfo::equations`]).
    pub equation: String,
    /// The residual value.
    pub residual: f64,
}

/// Renders a list of equations for an error message.
fn list_equations(equations: &[EquationResidual]) -> String {
    let mut text = String::new();
    for (pos, eqn) in equations.iter().enumerate() {
        if pos > 0 {
            text.push_str(", ");
        }
        let _ = write!(
            text,
            "`{}` (F[{}] = {:.3e})",
            eqn.equation, eqn.eqn_idx, eqn.residual
        );
    }
    text
}

/// A failed integration.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// A tolerance is not positive and finite.
    #[error("invalid {what}{}: {value:?} (must be positive and finite)", index.map(|i| format!("[{i}]")).unwrap_or_default())]
    InvalidTolerance {
        /// "rtol" or "atol".
        what: &'static str,
        /// The component, for a vector atol.
        index: Option<usize>,
        /// The offending value.
        value: f64,
    },
    /// [`crate::BdfConfig::tolerance_fraction`] is outside (0, 1].
    #[error("invalid tolerance_fraction: {value:?} (must lie in (0, 1]; 1 is IDA's setting)")]
    InvalidToleranceFraction {
        /// The offending value.
        value: f64,
    },
    /// The model's [`crate::ModelInfo`] does not describe a system.
    #[error(transparent)]
    Info(#[from] crate::InfoError),
    /// The model's pattern is not that of an n × n matrix.
    #[error("the model's Jacobian pattern is {found} × {found}, the model has {expected} states")]
    PatternMismatch {
        /// The model's `n_states`.
        expected: usize,
        /// The dimension of its pattern.
        found: usize,
    },
    /// A vector has the wrong length.
    #[error("{what} has length {found}, the model has {expected} states")]
    LengthMismatch {
        /// Which vector.
        what: &'static str,
        /// The model's `n_states`.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// An order or count setting is out of range.
    #[error("invalid {what}: {value} (orders must be in 1..=5, counts positive)")]
    InvalidOrder {
        /// Which setting.
        what: &'static str,
        /// The offending value.
        value: usize,
    },
    /// A step size setting is invalid.
    #[error("invalid {what}: {value:?}")]
    InvalidStep {
        /// Which setting.
        what: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A requested time is not ahead of the current one, lies beyond the stop time, or is not
    /// finite.
    #[error("invalid output time {t_out} (the solver is at t = {t}{})", stop_time.map(|s| format!(", stop time {s}")).unwrap_or_default())]
    InvalidOutputTime {
        /// The requested time.
        t_out: f64,
        /// The solver's current time.
        t: f64,
        /// The stop time, if set.
        stop_time: Option<f64>,
    },
    /// Interpolation was asked for a time outside the last step.
    #[error("cannot interpolate at t = {t_out}: the last step covers [{t_lo}, {t_hi}]")]
    OutsideLastStep {
        /// The requested time.
        t_out: f64,
        /// The start of the last step.
        t_lo: f64,
        /// The end of the last step.
        t_hi: f64,
    },
    /// The initial values are not finite.
    #[error("initial value of state {state_idx} (`{state}`) is not finite: {value}")]
    NonFiniteInitialValue {
        /// The component.
        state_idx: usize,
        /// Its name.
        state: String,
        /// The value.
        value: f64,
    },
    /// The residual at the initial values is not finite.
    #[error("the residual of equation {eqn_idx} (`{equation}`) is not finite at t = {t}: {value}")]
    NonFiniteInitialResidual {
        /// The time.
        t: f64,
        /// The equation.
        eqn_idx: usize,
        /// Its name.
        equation: String,
        /// The value.
        value: f64,
    },
    /// The initial-value iteration matrix is singular: the equations cannot determine y′ of the
    /// differential and y of the algebraic components.
    #[error(
        "cannot make the initial values consistent at t = {t}: the matrix of ∂F/∂y′ (differential columns) and ∂F/∂y (algebraic columns) is singular at column {state_idx} (`{state}`), pivot row {eqn_idx} (`{equation}`)"
    )]
    SingularInitialMatrix {
        /// The time.
        t: f64,
        /// The column (state) with the zero pivot.
        state_idx: usize,
        /// Its name.
        state: String,
        /// The row (equation) at the pivot position.
        eqn_idx: usize,
        /// Its name.
        equation: String,
    },
    /// The consistent-initial-value iteration did not converge.
    #[error(
        "cannot make the initial values consistent at t = {t} after {iterations} iterations; inconsistent equations: {}",
        list_equations(equations)
    )]
    InconsistentInitialValues {
        /// The time.
        t: f64,
        /// The Newton iterations used.
        iterations: usize,
        /// The equations whose residual stayed large, largest first.
        equations: Vec<EquationResidual>,
    },
    /// The step size fell below the round-off limit of t.
    #[error(
        "step size {h:e} too small at t = {t} (order {order}); worst component {component} (`{equation}`)"
    )]
    StepSizeTooSmall {
        /// The time.
        t: f64,
        /// The step size.
        h: f64,
        /// The order.
        order: usize,
        /// The component with the largest weighted error or correction.
        component: usize,
        /// The name of the equation with the same index.
        equation: String,
    },
    /// The Newton iteration failed to converge repeatedly within one step.
    #[error(
        "Newton iteration did not converge at t = {t} ({failures} failed attempts, last h = {h:e}, order {order}); worst component {component} (`{equation}`)"
    )]
    ConvergenceFailures {
        /// The time.
        t: f64,
        /// The last step size tried.
        h: f64,
        /// The order.
        order: usize,
        /// The number of failures.
        failures: usize,
        /// The component with the largest weighted Newton correction.
        component: usize,
        /// The name of the equation with the same index.
        equation: String,
    },
    /// The local error test failed repeatedly within one step.
    #[error(
        "local error test failed at t = {t} ({failures} failed attempts, last h = {h:e}, order {order}); worst component {component} (`{equation}`)"
    )]
    ErrorTestFailures {
        /// The time.
        t: f64,
        /// The last step size tried.
        h: f64,
        /// The order.
        order: usize,
        /// The number of failures.
        failures: usize,
        /// The component with the largest weighted error estimate.
        component: usize,
        /// The name of the equation with the same index.
        equation: String,
    },
    /// The residual was repeatedly not finite.
    #[error(
        "residual of equation {component} (`{equation}`) is not finite at t = {t}, h = {h:e} (order {order}): the model is not defined there or its solution grows without bound (a square root or logarithm of a negative value, a division by zero, an overflow?)"
    )]
    NonFiniteResidual {
        /// The time of the failed evaluation.
        t: f64,
        /// The step size.
        h: f64,
        /// The order.
        order: usize,
        /// The first non-finite residual component.
        component: usize,
        /// Its equation name.
        equation: String,
    },
    /// The iteration matrix was repeatedly singular.
    #[error(
        "iteration matrix singular at t = {t}, h = {h:e} (order {order}): zero pivot in column {component} (`{state}`), pivot row `{equation}`"
    )]
    SingularMatrix {
        /// The time.
        t: f64,
        /// The step size.
        h: f64,
        /// The order.
        order: usize,
        /// The column (state index) with the zero pivot.
        component: usize,
        /// The state's name.
        state: String,
        /// The name of the equation at the pivot position.
        equation: String,
    },
    /// The configured maximum number of steps was reached.
    #[error("maximum number of steps ({max_steps}) reached at t = {t}")]
    TooManySteps {
        /// The time reached.
        t: f64,
        /// The limit.
        max_steps: usize,
    },
    /// A switch's function sits on g = 0 with both branches driving it back there: the exact
    /// solution slides or sticks on the switching surface (Filippov), which integration on
    /// frozen branches cannot follow; it would chatter without end.
    #[error(
        "switch {switch_idx} (`{switch}`) chatters at t = {t}: g = 0 there and both of its branches drive g back to zero, so the solution slides or sticks on g = 0 (e.g. sign(v) at v = 0: Coulomb friction at rest), which integration on frozen branches cannot follow; use a smooth approximation such as smooth_sign(v, w) or a stick-slip model"
    )]
    Sliding {
        /// The time.
        t: f64,
        /// The switch.
        switch_idx: usize,
        /// Its name ([`crate::ModelInfo::switches`]).
        switch: String,
    },
    /// Too many state events in too short a time (a Zeno accumulation or chattering).
    #[error(
        "switch {switch_idx} (`{switch}`) chatters at t = {t}: {events} events within {span:e} s (Zeno behaviour: e.g. a ball coming to rest by ever shorter bounces, or sign(v) dithering at v = 0 where the model sticks); use a smooth approximation such as smooth_sign(v, w), a stick-slip or resting-contact model, or stop the run there"
    )]
    Chattering {
        /// The time of the last event.
        t: f64,
        /// The switch with the most events in the window.
        switch_idx: usize,
        /// Its name.
        switch: String,
        /// The events in the window.
        events: usize,
        /// The time they spanned.
        span: f64,
    },
    /// The event iteration (modes re-chosen from the signs of the switching functions after
    /// each restart) did not settle.
    #[error(
        "the event iteration at t = {t} did not settle after {passes} passes; still changing: {switches}"
    )]
    EventIterationLimit {
        /// The time of the event.
        t: f64,
        /// The passes made.
        passes: usize,
        /// The switches that changed in the last pass, by name.
        switches: String,
    },
    /// Forward sensitivities were asked of a model that lacks a capability they need.
    #[error(
        "forward sensitivities need the model's {missing}, and model `{model}` does not provide it ({hint})"
    )]
    SensitivitiesUnsupported {
        /// The model's name ([`crate::ModelInfo::name`]).
        model: String,
        /// What is missing: "parameter derivatives ∂F/∂p" or "analytic Jacobian".
        missing: &'static str,
        /// Which method returned `None`.
        hint: &'static str,
    },
    /// A sensitivity column is not one of the model's parameters or inputs.
    #[error(
        "sensitivity column {column} does not exist: model `{model}` has {n_params} parameters and {n_inputs} inputs (columns 0..{n_params} are parameters, the next {n_inputs} inputs)"
    )]
    InvalidSensitivityColumn {
        /// The model's name.
        model: String,
        /// The column asked for.
        column: usize,
        /// The model's number of parameters.
        n_params: usize,
        /// The model's number of inputs.
        n_inputs: usize,
    },
    /// A sensitivity scale p̄ is not positive and finite.
    #[error("invalid sensitivity scale {value:?} of column {column} (must be positive and finite)")]
    InvalidSensitivityScale {
        /// The column (as given in [`crate::SensitivityConfig::columns`]).
        column: usize,
        /// The offending value.
        value: f64,
    },
    /// Sensitivities were read or interpolated from a solver that does not compute them.
    #[error("this solver computes no sensitivities (create it with `Solver::with_sensitivities`)")]
    NoSensitivities,
    /// A switch changed its mode while forward sensitivities are computed: the jump
    /// conditions of s at an event are not implemented, and continuing would give wrong
    /// sensitivities after it.
    #[error(
        "forward sensitivities across events are not supported yet: switch {switch_idx} (`{switch}`) changed its mode at t = {t}; the sensitivities jump there (by the event time's own sensitivity and the reset's), which is not implemented; integrate up to the event only, or run without sensitivities (finite differences of two runs)"
    )]
    SensitivitiesAcrossEvent {
        /// The time of the event.
        t: f64,
        /// The switch.
        switch_idx: usize,
        /// Its name ([`crate::ModelInfo::switches`]).
        switch: String,
    },
}
