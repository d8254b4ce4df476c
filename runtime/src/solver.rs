//! The solver's state and its public driver: [`Solver`] holds the method's state (history
//! array, order, step size, weights, work storage), advances it step by step (`advance`, the
//! loop of IDA's `IDAStep`: coefficients, predict and correct in `newton`, error test, and on
//! failure restore and retry, all in `step`), and serves output from the interpolating
//! polynomial of the history (`interpolate_history`, IDA's `IDAGetSolution`) rather than by
//! stepping to output times. Forward integration (t increasing) only.
//!
//! This module must not know how a model is written or how Jacobians are obtained; it talks to
//! the model only through [`DaeModel`].

use crate::config::{BdfConfig, LinearSolverKind};
use crate::error::SolveError;
use crate::linear::LinearSolver;
use crate::model::{DaeModel, Jacobian, LowRankJacobian, StateKind};
use crate::newton::StepFailure;
use crate::pattern::{Colouring, Pattern};
use crate::roots::{RootEvent, RootFunctions, RootState};
use crate::stats::Statistics;

/// The highest BDF order.
pub(crate) const MAX_ORDER: usize = 5;
/// The number of history vectors φ₀ … φ₅.
const N_PHI: usize = MAX_ORDER + 1;
/// [`LinearSolverKind::Auto`] considers the sparse LU from this many states on (when the model
/// has a pattern, and its fill bound is low enough: `linear::SPARSE_MAX_FILL`): below it the
/// dense LU's lower overhead wins.
const SPARSE_AUTO_MIN_STATES: usize = 64;
/// The unit round-off of f64.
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
/// root events).
pub struct Solver<'m, M: DaeModel + ?Sized = dyn DaeModel> {
    pub(crate) model: &'m M,
    pub(crate) config: BdfConfig,
    pub(crate) n: usize,
    pub(crate) atol: Vec<f64>,
    pub(crate) differential: Vec<bool>,
    /// Error weights w_i = 1/(rtol |y_i| + atol_i).
    pub(crate) ewt: Vec<f64>,
    /// The weights of the local error test: `ewt`, with zeros for suppressed algebraic
    /// components.
    pub(crate) ewt_err: Vec<f64>,
    /// The modified divided differences φ_j, j = 0..=5, each of length n, one after another.
    pub(crate) phi: Vec<f64>,
    pub(crate) psi: [f64; N_PHI],
    pub(crate) alpha: [f64; N_PHI],
    pub(crate) beta: [f64; N_PHI],
    pub(crate) sigma: [f64; N_PHI],
    pub(crate) gamma: [f64; N_PHI],
    /// The formula's κ_k by order k (index 0 unused): c_j = (1 − κ_k) γ_k / h.
    pub(crate) kappa: [f64; N_PHI],
    /// The formula's local error constant relative to BDF's by order q (index 0 unused):
    /// 1 + (q + 1) κ_q γ_q, multiplying every error estimate at order q.
    pub(crate) error_scale: [f64; N_PHI],
    pub(crate) t0: f64,
    pub(crate) tn: f64,
    pub(crate) hh: f64,
    pub(crate) hused: f64,
    pub(crate) kk: usize,
    pub(crate) kused: usize,
    pub(crate) knew: usize,
    pub(crate) ns: usize,
    pub(crate) phase_one: bool,
    pub(crate) max_order: usize,
    pub(crate) order_locked: bool,
    pub(crate) cj: f64,
    pub(crate) cjlast: f64,
    pub(crate) cjold: f64,
    pub(crate) cjratio: f64,
    /// The convergence-rate factor s = ρ/(1 − ρ) of the Newton test.
    pub(crate) ss: f64,
    pub(crate) oldnrm: f64,
    pub(crate) force_setup: bool,
    pub(crate) hmax_inv: f64,
    started: bool,
    /// y′(t₀), until the first step turns it into φ₁ = h y′(t₀).
    pub(crate) yp_init: Vec<f64>,
    pub(crate) err_k: f64,
    pub(crate) err_km1: f64,
    pub(crate) yy: Vec<f64>,
    pub(crate) yp: Vec<f64>,
    pub(crate) yy_pred: Vec<f64>,
    pub(crate) yp_pred: Vec<f64>,
    /// The accumulated corrector correction y_n − y⁽⁰⁾.
    pub(crate) ee: Vec<f64>,
    /// The residual at the current iterate.
    pub(crate) delta: Vec<f64>,
    pub(crate) work: Vec<f64>,
    pub(crate) lin: LinearSolver,
    /// The model's analytic iteration matrix, if it has one.
    pub(crate) jacobian: Option<&'m dyn Jacobian>,
    /// Its split G = S + U Wᵀ, when the low-rank linear solver uses it.
    pub(crate) low_rank: Option<&'m dyn LowRankJacobian>,
    /// The order in which G's values are written: the model's pattern, or every entry.
    pub(crate) pattern: Pattern,
    /// The groups of structurally orthogonal columns of `pattern`, for difference quotients
    /// (only formed for a model without an analytic Jacobian).
    pub(crate) colouring: Colouring,
    /// The increment of every column of the last difference quotients.
    pub(crate) dq_inc: Vec<f64>,
    pub(crate) stats: Statistics,
    t_out: f64,
    y_out: Vec<f64>,
    yp_out: Vec<f64>,
    pub(crate) roots: Option<RootState<'m>>,
}

/// The weighted root-mean-square norm sqrt(Σ (w_i v_i)² / n).
pub(crate) fn wrms(v: &[f64], w: &[f64]) -> f64 {
    let sum: f64 = v.iter().zip(w).map(|(vi, wi)| (vi * wi) * (vi * wi)).sum();
    (sum / v.len().max(1) as f64).sqrt()
}

/// The index of the largest |w_i v_i|.
pub(crate) fn worst_component(v: &[f64], w: &[f64]) -> usize {
    let mut best = 0;
    let mut best_val = -1.0;
    for (idx, (vi, wi)) in v.iter().zip(w).enumerate() {
        let val = (vi * wi).abs();
        if val > best_val || val.is_nan() {
            best = idx;
            best_val = if val.is_nan() { f64::INFINITY } else { val };
        }
    }
    best
}

/// Evaluates the interpolating polynomial of the history at t (IDA's `IDAGetSolution`): with
/// Δ = t − t_n, y(t) = Σ_j c_j φ_j and y′(t) = Σ_j d_j φ_j, where c and d follow the product
/// recurrence over the ψ of the last `kused` steps.
#[allow(clippy::too_many_arguments)]
pub(crate) fn interpolate_history(
    phi: &[f64],
    psi: &[f64; N_PHI],
    n: usize,
    kused: usize,
    tn: f64,
    t: f64,
    y: &mut [f64],
    yp: &mut [f64],
) {
    let order = kused.max(1);
    let delt = t - tn;
    let mut c = 1.0;
    let mut d = 0.0;
    let mut gam = delt / psi[0];
    y.copy_from_slice(&phi[..n]);
    yp.fill(0.0);
    for j in 1..=order {
        d = d * gam + c / psi[j - 1];
        c *= gam;
        gam = (delt + psi[j - 1]) / psi[j];
        let phi_j = &phi[j * n..(j + 1) * n];
        for ((yi, ypi), p) in y.iter_mut().zip(yp.iter_mut()).zip(phi_j) {
            *yi += c * p;
            *ypi += d * p;
        }
    }
}

impl<'m, M: DaeModel + ?Sized> Solver<'m, M> {
    /// A solver for `model` starting at `t0` from the model's [`DaeModel::initial_state`]
    /// (made consistent first when [`BdfConfig::calc_ic`] is set).
    pub fn new(model: &'m M, t0: f64, config: &BdfConfig) -> Result<Self, SolveError> {
        let n = model.n_states();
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
        let n = model.n_states();
        let atol = config.validate(n)?;
        let differential = (0..n)
            .map(|i| model.state_kind(i) == StateKind::Differential)
            .collect();
        let max_order = config.fixed_order.unwrap_or(config.max_order);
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
        let mut kappa = [0.0; N_PHI];
        let mut error_scale = [1.0; N_PHI];
        for order in 1..=MAX_ORDER {
            let harmonic: f64 = (1..=order).map(|j| 1.0 / j as f64).sum();
            kappa[order] = config.formula.kappa(order);
            error_scale[order] = 1.0 + (order + 1) as f64 * kappa[order] * harmonic;
        }
        let mut solver = Self {
            model,
            config: config.clone(),
            n,
            atol,
            differential,
            ewt: vec![0.0; n],
            ewt_err: vec![0.0; n],
            phi: vec![0.0; N_PHI * n],
            psi: [0.0; N_PHI],
            alpha: [0.0; N_PHI],
            beta: [0.0; N_PHI],
            sigma: [0.0; N_PHI],
            gamma: [0.0; N_PHI],
            kappa,
            error_scale,
            t0,
            tn: t0,
            hh: 0.0,
            hused: 0.0,
            kk: 1,
            kused: 0,
            knew: 1,
            ns: 0,
            phase_one: false,
            max_order,
            order_locked: config.fixed_order.is_some(),
            cj: 0.0,
            cjlast: 0.0,
            cjold: 0.0,
            cjratio: 1.0,
            ss: 20.0,
            oldnrm: 0.0,
            force_setup: false,
            hmax_inv: 1.0 / config.max_step,
            started: false,
            yp_init: vec![0.0; n],
            err_k: 0.0,
            err_km1: 0.0,
            yy: vec![0.0; n],
            yp: vec![0.0; n],
            yy_pred: vec![0.0; n],
            yp_pred: vec![0.0; n],
            ee: vec![0.0; n],
            delta: vec![0.0; n],
            work: vec![0.0; n],
            lin,
            jacobian,
            low_rank,
            pattern,
            colouring,
            dq_inc: vec![0.0; n],
            stats: Statistics::default(),
            t_out: t0,
            y_out: vec![0.0; n],
            yp_out: vec![0.0; n],
            roots: None,
        };
        solver.reinit(t0, y0, yp0)?;
        Ok(solver)
    }

    /// Restarts the integration at `t0` from new initial values, keeping the configuration,
    /// the storage and the root functions; statistics are reset.
    pub fn reinit(&mut self, t0: f64, y0: &[f64], yp0: &[f64]) -> Result<(), SolveError> {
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
                    state: self.model.state_name(state_idx),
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
        self.hused = 0.0;
        self.kused = 0;
        self.kk = 1;
        self.started = false;
        self.phase_one = false;
        self.stats = Statistics::default();
        self.phi.fill(0.0);
        self.phi[..n].copy_from_slice(y0);
        self.yp_init.copy_from_slice(yp0);
        self.set_weights();
        if self.config.calc_ic {
            self.calc_ic()?;
            self.set_weights();
        }
        self.t_out = t0;
        self.y_out.copy_from_slice(&self.phi[..n]);
        self.yp_out.copy_from_slice(&self.yp_init);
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
        self.t_out
    }

    /// The solution y at [`Solver::t`].
    #[allow(clippy::misnamed_getters)] // `yy` is the Newton iterate; the output is `y_out`.
    pub fn y(&self) -> &[f64] {
        &self.y_out
    }

    /// The derivative y′ at [`Solver::t`].
    #[allow(clippy::misnamed_getters)] // `yp` is the Newton iterate; the output is `yp_out`.
    pub fn yp(&self) -> &[f64] {
        &self.yp_out
    }

    /// The time the integration has reached internally (the end of the last step, which may
    /// lie beyond [`Solver::t`]).
    pub fn t_internal(&self) -> f64 {
        self.tn
    }

    /// The order of the last step (0 before the first step).
    pub fn order(&self) -> usize {
        self.kused
    }

    /// The step size the solver will try next.
    pub fn step_size(&self) -> f64 {
        self.hh
    }

    /// Whether the iteration matrix is factorised by the sparse LU.
    pub fn uses_sparse_lu(&self) -> bool {
        self.lin.is_sparse()
    }

    /// Whether the iteration matrix is solved as a low-rank split G = S + U Wᵀ
    /// ([`LinearSolverKind::LowRank`] with a model that provides the split).
    pub fn uses_low_rank(&self) -> bool {
        self.lin.is_low_rank()
    }

    /// How many factorisations of the low-rank split fell back to the dense LU of
    /// S + U Wᵀ because S or the capacitance matrix was singular (0 for the other solvers).
    pub fn low_rank_dense_fallbacks(&self) -> usize {
        self.lin.dense_fallbacks()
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
        if self.stats.steps == 0 {
            if t == self.t0 {
                y.copy_from_slice(&self.phi[..self.n]);
                yp.copy_from_slice(&self.yp_init);
                return Ok(());
            }
            return Err(SolveError::OutsideLastStep {
                t_out: t,
                t_lo: self.t0,
                t_hi: self.t0,
            });
        }
        let fuzz = 100.0 * UROUND * (self.tn.abs() + self.hh.abs());
        let t_lo = self.tn - self.hused;
        if !(t >= t_lo - fuzz && t <= self.tn + fuzz) {
            return Err(SolveError::OutsideLastStep {
                t_out: t,
                t_lo,
                t_hi: self.tn,
            });
        }
        self.interpolate_unchecked(t, y, yp);
        Ok(())
    }

    pub(crate) fn interpolate_unchecked(&self, t: f64, y: &mut [f64], yp: &mut [f64]) {
        interpolate_history(&self.phi, &self.psi, self.n, self.kused, self.tn, t, y, yp);
    }

    /// Sets the returned solution to the interpolant at t.
    pub(crate) fn set_output(&mut self, t: f64) {
        self.t_out = t;
        if self.stats.steps == 0 {
            self.y_out.copy_from_slice(&self.phi[..self.n]);
            self.yp_out.copy_from_slice(&self.yp_init);
        } else {
            interpolate_history(
                &self.phi,
                &self.psi,
                self.n,
                self.kused,
                self.tn,
                t,
                &mut self.y_out,
                &mut self.yp_out,
            );
        }
    }

    /// Advances until `t_out` is reached and returns the interpolated solution there (no step
    /// lands on `t_out` on purpose), or stops earlier at the stop time or at a root.
    pub fn step_to(&mut self, t_out: f64) -> Result<StepOutcome, SolveError> {
        if !t_out.is_finite() || t_out < self.t_out {
            return Err(SolveError::InvalidOutputTime {
                t_out,
                t: self.t_out,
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

    /// Chooses the first step as IDA does and initialises the history for it.
    fn start(&mut self, t_out: f64) -> Result<(), SolveError> {
        let mut h = match self.config.fixed_step.or(self.config.initial_step) {
            Some(h0) => h0,
            None => {
                // IDA: h₀ = 0.001 |t_out − t₀|, then limited so that ‖h₀ y′(t₀)‖ ≤ 1/2.
                let mut h = 0.001 * (t_out - self.t0);
                let ypnorm = wrms(&self.yp_init, &self.ewt_err);
                if ypnorm > 0.5 / h {
                    h = 0.5 / ypnorm;
                }
                h
            }
        };
        let rh = h * self.hmax_inv;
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
        self.hh = h;
        let n = self.n;
        for (p, yp) in self.phi[n..2 * n].iter_mut().zip(&self.yp_init) {
            *p = h * yp;
        }
        self.kk = 1;
        self.kused = 0;
        self.hused = 0.0;
        self.psi[0] = h;
        self.cj = 1.0 / h;
        self.phase_one = false;
        self.ns = 0;
        self.started = true;
        Ok(())
    }

    /// The weight 1/(κ (rtol |v| + atol_i)) of component i at the value v, with κ the
    /// configuration's `tolerance_fraction`.
    pub(crate) fn weight(&self, i: usize, v: f64) -> f64 {
        1.0 / (self.config.tolerance_fraction * (self.config.rtol * v.abs() + self.atol[i]))
    }

    /// Sets the error weights from y = φ₀.
    pub(crate) fn set_weights(&mut self) {
        for i in 0..self.n {
            let w = self.weight(i, self.phi[i]);
            self.ewt[i] = w;
            self.ewt_err[i] = if self.config.suppress_algebraic && !self.differential[i] {
                0.0
            } else {
                w
            };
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
            && saved_t + self.hh > ts
        {
            self.hh = ts - saved_t;
            if self.stats.steps == 0 {
                self.rescale_first_step();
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
            self.tn = saved_t + self.hh;
            // Land exactly on the stop time when the step was cut to it.
            if let Some(ts) = stop_time
                && (self.tn - ts).abs() <= 4.0 * UROUND * ts.abs().max(self.hh.abs())
            {
                self.tn = ts;
            }
            let result = self.nonlinear_solve().and_then(|()| self.error_test(ck));
            let Err(failure) = result else { break };
            if let StepFailure::NonFiniteResidual { component } = failure {
                non_finite = Some((component, self.tn));
            }
            self.restore(saved_t);
            self.handle_failure(failure, &mut ncf, &mut nef, saved_t)?;
            if self.stats.steps == 0 {
                self.rescale_first_step();
            }
            if self.hh.abs() <= 10.0 * UROUND * saved_t.abs().max(UROUND) {
                if let Some((component, t_failed)) = non_finite {
                    return Err(SolveError::NonFiniteResidual {
                        t: t_failed,
                        h: self.hh,
                        order: self.kk,
                        component,
                        equation: self.model.equation_name(component),
                    });
                }
                let component = failure.component();
                return Err(SolveError::StepSizeTooSmall {
                    t: saved_t,
                    h: self.hh,
                    order: self.kk,
                    component,
                    equation: self.model.equation_name(component),
                });
            }
        }
        self.complete_step();
        Ok(())
    }

    /// Before the first step φ₁ = h y′(t₀): a new h rescales it (IDA does the same).
    fn rescale_first_step(&mut self) {
        let n = self.n;
        self.psi[0] = self.hh;
        for (p, yp) in self.phi[n..2 * n].iter_mut().zip(&self.yp_init) {
            *p = self.hh * yp;
        }
    }
}
