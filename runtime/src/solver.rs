//! The solver and its public driver: [`Solver`] puts together the method's state, each part
//! owned by the module that keeps its invariants — [`History`] (φ, ψ and the step-history
//! arrays, order and step: `history`), [`StepControl`] (the formula's tables, start-up phase,
//! order limits and error estimates: `step`), [`NewtonState`] (c_j bookkeeping, the corrector's
//! iterates and the iteration matrix with its linear solver: `newton`) and [`Weights`]
//! (tolerances and error weights: `weights`) — with the times t₀ and t_n, the statistics, the
//! root finder's state and the last returned solution. It advances the state step by step
//! (`advance`, the loop of IDA's `IDAStep`: coefficients, predict and correct in `newton`, error
//! test, and on failure restore and retry, all in `step`), and serves output from the
//! interpolating polynomial of the history ([`History::interpolate`], IDA's `IDAGetSolution`)
//! rather than by stepping to output times. Forward integration (t increasing) only.
//!
//! This module must not know how a model is written or how Jacobians are obtained; it talks to
//! the model only through [`DaeModel`].

use crate::config::{BdfConfig, LinearSolverKind};
use crate::error::SolveError;
use crate::history::History;
use crate::linear::LinearSolver;
use crate::model::{DaeModel, StateKind};
use crate::newton::{IterationMatrix, NewtonState, StepFailure};
use crate::pattern::{Colouring, Pattern};
use crate::roots::{RootEvent, RootFunctions, RootState};
use crate::sensitivity::{SensitivityConfig, SensitivityState};
use crate::stats::Statistics;
use crate::step::StepControl;
use crate::weights::{Weights, wrms};

/// [`LinearSolverKind::Auto`] considers the sparse LU from this many states on (when the model
/// has a pattern, and its fill bound is low enough: `linear::SPARSE_MAX_FILL`): below it the
/// dense LU's lower overhead wins.
const SPARSE_AUTO_MIN_STATES: usize = 64;
/// The unit round-off of f64 (IDA's `UNIT_ROUNDOFF`).
pub(crate) const UROUND: f64 = f64::EPSILON;

/// What a call of [`Solver::step_to`] or [`Solver::step`] ended with. The solution at the
/// returned time is available from [`Solver::y`] and [`Solver::yp`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepOutcome {
    /// The requested output time was reached.
    Reached {
        /// The output time.
        t: f64,
    },
    /// One internal step was taken ([`Solver::step`]).
    InternalStep {
        /// The end of the step.
        t: f64,
    },
    /// A root was found and [`BdfConfig::stop_at_root`] is set; the events are in
    /// [`Solver::root_events`].
    Root {
        /// The root's time.
        t: f64,
    },
    /// The stop time [`BdfConfig::stop_time`] was reached before the requested time.
    StopTime {
        /// The stop time.
        t: f64,
    },
}

/// The BDF method and its state for one model: reusable ([`Solver::reinit`]) and inspectable.
///
/// All work storage is sized in [`Solver::new`]; stepping does not allocate (except to record
/// root events). The state is split by owner (see the module documentation); this type keeps
/// only what every part reads: the model, the configuration, t₀ and t_n.
pub struct Solver<'m, M: DaeModel + ?Sized = dyn DaeModel> {
    pub(crate) model: &'m M,
    pub(crate) config: BdfConfig,
    pub(crate) n: usize,
    /// The initial time t₀.
    pub(crate) t0: f64,
    /// The time the history belongs to, t_n (IDA's `tn`); during an attempt the end of the
    /// attempted step.
    pub(crate) tn: f64,
    /// Whether the first step has been chosen (`start`).
    started: bool,
    /// φ, ψ and the step-history arrays, order and step (`history`).
    pub(crate) history: History,
    /// The step and order controller (`step`).
    pub(crate) control: StepControl,
    /// The corrector's state and the iteration matrix (`newton`).
    pub(crate) newton: NewtonState<'m>,
    /// The tolerances and error weights (`weights`).
    pub(crate) weights: Weights,
    /// The work counters (IDA's `nst`, `nre`, `nni`, … ).
    pub(crate) stats: Statistics,
    /// The solution last returned.
    output: Output,
    /// The root finder's state, when root functions are installed (`roots`).
    pub(crate) roots: Option<RootState<'m>>,
    /// The forward sensitivities' state, when they are computed (`sensitivity`).
    pub(crate) sens: Option<SensitivityState<'m>>,
}

/// The solution last returned to the caller: y and y′ at t (IDA's `tretlast` and the output
/// vectors of `IDASolve`).
struct Output {
    t: f64,
    y: Vec<f64>,
    yp: Vec<f64>,
}

impl<'m, M: DaeModel + ?Sized> Solver<'m, M> {
    /// A solver for `model` starting at `t0` from the model's [`DaeModel::initial_state`]
    /// (made consistent first when [`BdfConfig::calc_ic`] is set).
    pub fn new(model: &'m M, t0: f64, config: &BdfConfig) -> Result<Self, SolveError> {
        let n = model.info().n_states();
        let mut y0 = vec![0.0; n];
        let mut yp0 = vec![0.0; n];
        model.initial_state(t0, &mut y0, &mut yp0);
        Self::with_initial_values(model, t0, &y0, &yp0, config)
    }

    /// A solver for `model` starting at `t0` from the given y(t₀) and a guess of y′(t₀).
    pub fn with_initial_values(
        model: &'m M,
        t0: f64,
        y0: &[f64],
        yp0: &[f64],
        config: &BdfConfig,
    ) -> Result<Self, SolveError> {
        Self::create(model, t0, y0, yp0, config, None)
    }

    /// A solver for `model` starting at `t0` from the model's [`DaeModel::initial_state`]
    /// that also computes the forward sensitivities s = ∂y/∂p of `sensitivities` (see
    /// [`SensitivityConfig`] and the method in `sensitivity.rs`): s(t₀) from the model's
    /// [`crate::ParameterJacobian::initial_state_derivatives`], made consistent; read them with
    /// [`Solver::sensitivities`] and [`Solver::interpolate_sensitivities`].
    ///
    /// The model must provide [`DaeModel::parameter_jacobian`] and an analytic
    /// [`DaeModel::jacobian`] ([`SolveError::SensitivitiesUnsupported`] otherwise), and every
    /// column must be one of its parameters or inputs
    /// ([`SolveError::InvalidSensitivityColumn`]).
    pub fn with_sensitivities(
        model: &'m M,
        t0: f64,
        config: &BdfConfig,
        sensitivities: &SensitivityConfig,
    ) -> Result<Self, SolveError> {
        let n = model.info().n_states();
        let mut y0 = vec![0.0; n];
        let mut yp0 = vec![0.0; n];
        model.initial_state(t0, &mut y0, &mut yp0);
        Self::create(model, t0, &y0, &yp0, config, Some(sensitivities))
    }

    /// The solver of [`Solver::with_initial_values`], with sensitivities when asked for
    /// (s(t₀) from the model then).
    pub(crate) fn create(
        model: &'m M,
        t0: f64,
        y0: &[f64],
        yp0: &[f64],
        config: &BdfConfig,
        sensitivities: Option<&SensitivityConfig>,
    ) -> Result<Self, SolveError> {
        model.info().check()?;
        let sens = sensitivities
            .map(|sens| SensitivityState::new(model, sens))
            .transpose()?;
        let n = model.info().n_states();
        let atol = config.validate(n)?;
        let differential = (0..n)
            .map(|i| model.info().states[i].kind == StateKind::Differential)
            .collect();
        let jacobian = model.jacobian();
        // An analytic Jacobian writes its values in its own pattern's order.
        let known = match jacobian {
            Some(jacobian) => Some(jacobian.pattern()),
            None => model.sparsity(),
        };
        if let Some(pattern) = &known
            && pattern.n() != n
        {
            return Err(SolveError::PatternMismatch {
                expected: n,
                found: pattern.n(),
            });
        }
        let pattern = known.clone().unwrap_or_else(|| Pattern::dense(n));
        let split = jacobian.and_then(|jacobian| jacobian.low_rank());
        let mut low_rank = None;
        let lin = match config.linear_solver {
            LinearSolverKind::Dense => None,
            LinearSolverKind::Sparse => known.as_ref().and_then(LinearSolver::sparse),
            LinearSolverKind::Auto if n >= SPARSE_AUTO_MIN_STATES => {
                known.as_ref().and_then(LinearSolver::sparse_if_it_pays)
            }
            LinearSolverKind::Auto => None,
            // The split is only formed analytically (see `newton.rs`).
            LinearSolverKind::LowRank => split.and_then(|split| {
                let lin = LinearSolver::low_rank(&pattern, &split.split())?;
                low_rank = Some(split);
                Some(lin)
            }),
        }
        .unwrap_or_else(|| LinearSolver::dense(&pattern));
        // Difference quotients: one residual per group of structurally orthogonal columns when
        // the pattern is known, one per column otherwise.
        let colouring = match (jacobian, &known) {
            (None, Some(pattern)) => Colouring::of(pattern),
            _ => Colouring::singletons(n),
        };
        let matrix = IterationMatrix::new(lin, jacobian, low_rank, pattern, colouring);
        let mut history = History::new(n);
        if let Some(sens) = &sens {
            history.enable_sensitivities(sens.len());
        }
        let mut solver = Self {
            model,
            config: config.clone(),
            n,
            t0,
            tn: t0,
            started: false,
            history,
            control: StepControl::new(config, n),
            newton: NewtonState::new(n, matrix),
            weights: Weights::new(config, atol, differential),
            stats: Statistics::default(),
            output: Output {
                t: t0,
                y: vec![0.0; n],
                yp: vec![0.0; n],
            },
            roots: None,
            sens,
        };
        solver.reinit(t0, y0, yp0)?;
        Ok(solver)
    }

    /// Restarts the integration at `t0` from new initial values, keeping the configuration,
    /// the storage and the root functions; statistics are reset. Sensitivities, when on,
    /// restart from the model's ∂y(t₀)/∂p (right when y0 is the model's initial state; see
    /// [`Solver::reinit_with_sensitivities`] otherwise).
    pub fn reinit(&mut self, t0: f64, y0: &[f64], yp0: &[f64]) -> Result<(), SolveError> {
        self.restart_from(t0, y0, yp0, None)
    }

    /// [`Solver::reinit`] with the sensitivities restarting from `s0` (n × k, as
    /// [`Solver::sensitivities`]): their s′ and algebraic components are made consistent
    /// again. [`SolveError::NoSensitivities`] for a solver without them.
    pub fn reinit_with_sensitivities(
        &mut self,
        t0: f64,
        y0: &[f64],
        yp0: &[f64],
        s0: faer::MatRef<'_, f64>,
    ) -> Result<(), SolveError> {
        let Some(k) = self.sens.as_ref().map(SensitivityState::len) else {
            return Err(SolveError::NoSensitivities);
        };
        if s0.nrows() != self.n || s0.ncols() != k {
            return Err(SolveError::LengthMismatch {
                what: "s0 (rows: states; columns: sensitivities)",
                expected: self.n * k,
                found: s0.nrows() * s0.ncols(),
            });
        }
        let mut s = vec![0.0; self.n * k];
        for j in 0..k {
            for i in 0..self.n {
                s[j * self.n + i] = s0[(i, j)];
            }
        }
        self.restart_from(t0, y0, yp0, Some(&s))
    }

    /// The restart of [`Solver::reinit`], with s(t₀) given (n·k) or from the model.
    fn restart_from(
        &mut self,
        t0: f64,
        y0: &[f64],
        yp0: &[f64],
        s0: Option<&[f64]>,
    ) -> Result<(), SolveError> {
        let n = self.n;
        for (what, v) in [("y0", y0), ("yp0", yp0)] {
            if v.len() != n {
                return Err(SolveError::LengthMismatch {
                    what,
                    expected: n,
                    found: v.len(),
                });
            }
        }
        for (state_idx, &value) in y0.iter().chain(yp0).enumerate() {
            if !value.is_finite() {
                let state_idx = state_idx % n.max(1);
                return Err(SolveError::NonFiniteInitialValue {
                    state_idx,
                    state: self.model.info().state_name(state_idx).to_owned(),
                    value,
                });
            }
        }
        if !t0.is_finite() {
            return Err(SolveError::InvalidOutputTime {
                t_out: t0,
                t: t0,
                stop_time: self.config.stop_time,
            });
        }
        self.t0 = t0;
        self.tn = t0;
        self.started = false;
        self.control.restart();
        self.stats = Statistics::default();
        self.history.reset(y0, yp0);
        self.set_weights();
        if self.config.calc_ic {
            self.calc_ic()?;
            self.set_weights();
        }
        self.init_sensitivities(s0)?;
        self.output.t = t0;
        let (y0, yp0) = self.history.initial_values();
        self.output.y.copy_from_slice(y0);
        self.output.yp.copy_from_slice(yp0);
        if self.roots.is_some() {
            self.init_roots();
        }
        Ok(())
    }

    /// Installs root functions g(t, y, y′); their zero crossings are located from now on.
    pub fn set_roots(&mut self, roots: RootFunctions<'m>) {
        self.roots = Some(RootState::new(roots, self.n));
        self.init_roots();
    }

    /// Changes the stop time (`None` removes it). A stop time behind the solver's internal
    /// time is refused.
    pub fn set_stop_time(&mut self, stop_time: Option<f64>) -> Result<(), SolveError> {
        if let Some(ts) = stop_time
            && !(ts.is_finite() && ts >= self.tn)
        {
            return Err(SolveError::InvalidOutputTime {
                t_out: ts,
                t: self.tn,
                stop_time: self.config.stop_time,
            });
        }
        self.config.stop_time = stop_time;
        Ok(())
    }

    /// The time of the last returned solution ([`Solver::y`]).
    pub fn t(&self) -> f64 {
        self.output.t
    }

    /// The solution y at [`Solver::t`].
    pub fn y(&self) -> &[f64] {
        &self.output.y
    }

    /// The derivative y′ at [`Solver::t`].
    pub fn yp(&self) -> &[f64] {
        &self.output.yp
    }

    /// The time the integration has reached internally (the end of the last step, which may
    /// lie beyond [`Solver::t`]).
    pub fn t_internal(&self) -> f64 {
        self.tn
    }

    /// The order of the last step (0 before the first step).
    pub fn order(&self) -> usize {
        self.history.order_used()
    }

    /// The step size the solver will try next.
    pub fn step_size(&self) -> f64 {
        self.history.step()
    }

    /// Whether the iteration matrix is factorised by the sparse LU.
    pub fn uses_sparse_lu(&self) -> bool {
        self.newton.matrix().linear_solver().is_sparse()
    }

    /// Whether the iteration matrix is solved as a low-rank split G = S + U Wᵀ
    /// ([`LinearSolverKind::LowRank`] with a model that provides the split).
    pub fn uses_low_rank(&self) -> bool {
        self.newton.matrix().linear_solver().is_low_rank()
    }

    /// How many factorisations of the low-rank split fell back to the dense LU of
    /// S + U Wᵀ because S or the capacitance matrix was singular (0 for the other solvers).
    pub fn low_rank_dense_fallbacks(&self) -> usize {
        self.newton.matrix().linear_solver().dense_fallbacks()
    }

    /// The work counters.
    pub fn statistics(&self) -> &Statistics {
        &self.stats
    }

    /// The configuration in use.
    pub fn config(&self) -> &BdfConfig {
        &self.config
    }

    /// The root events found at the last returned [`StepOutcome::Root`], or, when not stopping
    /// at roots, every event found so far (drain them with [`Solver::take_root_events`]).
    pub fn root_events(&self) -> &[RootEvent] {
        self.roots.as_ref().map_or(&[], |r| &r.events)
    }

    /// Removes and returns the recorded root events.
    pub fn take_root_events(&mut self) -> Vec<RootEvent> {
        self.roots
            .as_mut()
            .map(|r| std::mem::take(&mut r.events))
            .unwrap_or_default()
    }

    /// Writes y(t) and y′(t) from the interpolating polynomial of the last step; t must lie
    /// within the last step [t_n − h_used, t_n] (or equal t₀ before the first step).
    pub fn interpolate(&self, t: f64, y: &mut [f64], yp: &mut [f64]) -> Result<(), SolveError> {
        for (what, v) in [("y", &*y), ("yp", &*yp)] {
            if v.len() != self.n {
                return Err(SolveError::LengthMismatch {
                    what,
                    expected: self.n,
                    found: v.len(),
                });
            }
        }
        self.check_in_last_step(t)?;
        if self.stats.steps == 0 {
            let (y0, yp0) = self.history.initial_values();
            y.copy_from_slice(y0);
            yp.copy_from_slice(yp0);
            return Ok(());
        }
        self.history.interpolate(self.tn, t, y, yp);
        Ok(())
    }

    /// Whether t lies within the last step (within round-off), or is t₀ before the first step.
    pub(crate) fn check_in_last_step(&self, t: f64) -> Result<(), SolveError> {
        if self.stats.steps == 0 {
            if t == self.t0 {
                return Ok(());
            }
            return Err(SolveError::OutsideLastStep {
                t_out: t,
                t_lo: self.t0,
                t_hi: self.t0,
            });
        }
        let fuzz = 100.0 * UROUND * (self.tn.abs() + self.history.step().abs());
        let t_lo = self.tn - self.history.step_used();
        if !(t >= t_lo - fuzz && t <= self.tn + fuzz) {
            return Err(SolveError::OutsideLastStep {
                t_out: t,
                t_lo,
                t_hi: self.tn,
            });
        }
        Ok(())
    }

    /// Sets the returned solution to the interpolant at t.
    pub(crate) fn set_output(&mut self, t: f64) {
        let out = &mut self.output;
        out.t = t;
        if self.stats.steps == 0 {
            let (y0, yp0) = self.history.initial_values();
            out.y.copy_from_slice(y0);
            out.yp.copy_from_slice(yp0);
        } else {
            self.history
                .interpolate(self.tn, t, &mut out.y, &mut out.yp);
        }
        if let Some(sens) = self.sens.as_mut() {
            let (s, sp) = sens.output_mut();
            if self.stats.steps == 0 {
                let (s0, sp0) = self.history.initial_sensitivities();
                s.copy_from_slice(s0);
                sp.copy_from_slice(sp0);
            } else {
                self.history.interpolate_sensitivities(self.tn, t, s, sp);
            }
        }
    }

    /// Advances until `t_out` is reached and returns the interpolated solution there (no step
    /// lands on `t_out` on purpose), or stops earlier at the stop time or at a root.
    pub fn step_to(&mut self, t_out: f64) -> Result<StepOutcome, SolveError> {
        if !t_out.is_finite() || t_out < self.output.t {
            return Err(SolveError::InvalidOutputTime {
                t_out,
                t: self.output.t,
                stop_time: self.config.stop_time,
            });
        }
        if !self.started {
            if t_out == self.t0 {
                self.set_output(t_out);
                return Ok(StepOutcome::Reached { t: t_out });
            }
            self.start(t_out)?;
        }
        loop {
            let t_hi = self.tn.min(t_out);
            if let Some(outcome) = self.find_roots(t_hi)? {
                return Ok(outcome);
            }
            if self.tn >= t_out {
                self.set_output(t_out);
                return Ok(StepOutcome::Reached { t: t_out });
            }
            if self.config.stop_time == Some(self.tn) {
                self.set_output(self.tn);
                return Ok(StepOutcome::StopTime { t: self.tn });
            }
            self.advance()?;
        }
    }

    /// Takes one internal step (or returns an event that lies before its end); `t_end` is the
    /// intended end of the integration and is used only to choose the first step size.
    pub fn step(&mut self, t_end: f64) -> Result<StepOutcome, SolveError> {
        if !self.started {
            if !(t_end.is_finite() && t_end > self.t0) {
                return Err(SolveError::InvalidOutputTime {
                    t_out: t_end,
                    t: self.t0,
                    stop_time: self.config.stop_time,
                });
            }
            self.start(t_end)?;
        }
        // An interval left over from an earlier `step_to` is searched before stepping on.
        if let Some(outcome) = self.find_roots(self.tn)? {
            return Ok(outcome);
        }
        if self.config.stop_time == Some(self.tn) {
            self.set_output(self.tn);
            return Ok(StepOutcome::StopTime { t: self.tn });
        }
        self.advance()?;
        if let Some(outcome) = self.find_roots(self.tn)? {
            return Ok(outcome);
        }
        self.set_output(self.tn);
        Ok(StepOutcome::InternalStep { t: self.tn })
    }

    /// Chooses the first step as IDA does (the first call of `IDASolve`) and initialises the
    /// history and c_j for it.
    fn start(&mut self, t_out: f64) -> Result<(), SolveError> {
        let mut h = match self.config.fixed_step.or(self.config.initial_step) {
            Some(h0) => h0,
            None => {
                // IDA: h₀ = 0.001 |t_out − t₀|, then limited so that ‖h₀ y′(t₀)‖ ≤ 1/2.
                let mut h = 0.001 * (t_out - self.t0);
                let ypnorm = wrms(self.history.initial_values().1, self.weights.ewt_err())
                    .max(self.initial_sensitivity_rate_norm());
                if ypnorm > 0.5 / h {
                    h = 0.5 / ypnorm;
                }
                h
            }
        };
        let rh = h * self.control.hmax_inv();
        if rh > 1.0 {
            h /= rh;
        }
        if let Some(ts) = self.config.stop_time {
            if ts <= self.t0 {
                return Err(SolveError::InvalidOutputTime {
                    t_out,
                    t: self.t0,
                    stop_time: Some(ts),
                });
            }
            if self.t0 + h > ts {
                h = ts - self.t0;
            }
        }
        self.history.start(h);
        self.newton.start(h);
        self.control.restart();
        self.started = true;
        Ok(())
    }

    /// Sets the error weights from y = φ₀ (and the sensitivities' from s = φ^s₀).
    pub(crate) fn set_weights(&mut self) {
        self.weights.set(self.history.phi(0));
        if let Some(sens) = self.sens.as_mut() {
            sens.set_weights(&self.weights, self.history.phi_s(0));
        }
    }

    /// Takes one step from t_n, retrying with smaller steps or orders after failures.
    fn advance(&mut self) -> Result<(), SolveError> {
        if self.stats.steps >= self.config.max_steps {
            return Err(SolveError::TooManySteps {
                t: self.tn,
                max_steps: self.config.max_steps,
            });
        }
        if self.stats.steps > 0 {
            self.set_weights();
        }
        let saved_t = self.tn;
        let stop_time = self.config.stop_time;
        if let Some(ts) = stop_time
            && saved_t + self.history.step() > ts
        {
            self.history.set_step(ts - saved_t);
            if self.stats.steps == 0 {
                self.history.rescale_first_step();
            }
        }
        let mut ncf = 0;
        let mut nef = 0;
        // A residual that is not finite beyond some time (a square root of a quantity that
        // turns negative) makes every attempt across that time fail; the steps then shrink
        // towards it with error-test failures in between, and the step size reaching the
        // round-off limit must be reported as what it is: the model is not defined there.
        let mut non_finite: Option<(usize, f64)> = None;
        loop {
            let ck = self.set_coefficients();
            let hh = self.history.step();
            self.tn = saved_t + hh;
            // Land exactly on the stop time when the step was cut to it.
            if let Some(ts) = stop_time
                && (self.tn - ts).abs() <= 4.0 * UROUND * ts.abs().max(hh.abs())
            {
                self.tn = ts;
            }
            let result = self
                .nonlinear_solve()
                .and_then(|()| self.sensitivity_solve())
                .and_then(|()| self.error_test(ck));
            let Err(failure) = result else { break };
            if let StepFailure::NonFiniteResidual { component } = failure {
                non_finite = Some((component, self.tn));
            }
            self.restore(saved_t);
            self.handle_failure(failure, &mut ncf, &mut nef, saved_t)?;
            if self.stats.steps == 0 {
                self.history.rescale_first_step();
            }
            let (hh, order) = (self.history.step(), self.history.order());
            if hh.abs() <= 10.0 * UROUND * saved_t.abs().max(UROUND) {
                if let Some((component, t_failed)) = non_finite {
                    return Err(SolveError::NonFiniteResidual {
                        t: t_failed,
                        h: hh,
                        order,
                        component,
                        equation: self.model.info().equation_name(component).to_owned(),
                    });
                }
                let component = failure.component();
                return Err(SolveError::StepSizeTooSmall {
                    t: saved_t,
                    h: hh,
                    order,
                    component,
                    equation: self.model.info().equation_name(component).to_owned(),
                });
            }
        }
        self.complete_step();
        Ok(())
    }
}
