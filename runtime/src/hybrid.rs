//! Hybrid integration: [`HybridSolver`] runs a model with switches (the switch contract of
//! [`DaeModel`]: `ModelInfo::switches`, `switching_functions`, `set_modes`, `time_switch`, `reset`)
//! as a sequence of smooth segments of the plain [`Solver`], restarting at every event.
//!
//! # Method
//!
//! Between events every switch k has a frozen *mode* m_k ∈ {−1, 0, 1} (the branch of
//! g_k < 0, g_k = 0, g_k > 0, set through [`DaeModel::set_modes`]), so the residual the BDF
//! sees is smooth and its error control never meets a discontinuity. Discontinuities are
//! handled where they are, as in DASSL/IDA-based hybrid simulators (Cellier & Kofman,
//! *Continuous System Simulation*, Springer 2006, ch. 9; Hairer, Nørsett & Wanner, *Solving
//! Ordinary Differential Equations I*, §II.6 on discontinuities; Brenan, Campbell & Petzold,
//! §5.4 on restarting a BDF code):
//!
//! - **Time events.** A switch whose function depends on time alone
//!   ([`DaeModel::time_switch`] gives t* and the slope a) is never root-found: t* becomes a
//!   stop time of the inner solver ([`BdfConfig::stop_time`], merged with the caller's
//!   [`HybridSolver::add_stop_times`] and the configured stop time), which lands on it exactly.
//!   There every switch with that t* takes the mode sign(a) together, its reset is called, and
//!   the integration restarts.
//! - **State events.** Every other switch is a root function of the inner solver
//!   ([`BdfConfig::stop_at_root`], IDA's root finding: Illinois iteration on the step's
//!   interpolant, see `roots.rs`). Its root function is not g_k itself but
//!   r_k = m_k·g_k + τ_k (and r_k = τ_k − |g_k| in mode 0), reported only when falling: a
//!   root is exactly "g_k has left the side of its mode" (or "left zero" in mode 0), so a
//!   switch that starts a segment on the wrong side within round-off can never leave it
//!   unnoticed. τ_k is 0 for a switch clearly on its side; one restarted within its noise
//!   band on the other side (see below) gets τ_k = 2|g_k|, a hysteresis at the size of the
//!   root finder's precision; mode 0 gets τ_k = 2σ_k.
//! - **Restart.** At an event time t_e the inner solver gives the interpolated y(t_e), y′(t_e).
//!   The crossing switches flip (m_k → −m_k, or sign(g_k) from mode 0), their
//!   [`DaeModel::reset`] is called, and the *event iteration* follows (Modelica's event
//!   iteration, Modelica Language Specification 3.6 §8.6; Mattsson, Otter & Elmqvist, "Modelica
//!   hybrid modeling and efficient simulation", CDC 1999): restart at t_e with consistent
//!   initial values (`ic.rs`, IDACalcIC: y′ of the differential and y of the algebraic
//!   components), order 1, then re-evaluate every g. A switch whose g_k has the opposite sign
//!   of its mode beyond its noise band flips too (with its reset), and the pass repeats, at most
//!   [`EventConfig::max_event_iterations`] times ([`SolveError::EventIterationLimit`]).
//! - **Switches at zero.** A g_k within its noise band σ_k (the change of g_k when every y_i
//!   and y′_i moves by its error tolerance κ(rtol|·| + atol_i), plus |ġ_k| times the root
//!   finder's time tolerance) has no trustworthy sign, so its mode is chosen by the direction
//!   g_k moves: ġ_k from g_k(t + δ, y + δ y′, y′) − g_k(t, y, y′), with δ the time in which y
//!   moves by half its tolerance (IDA's first-step rule, at most 10⁻³ max(|t|, 1)). If ġ_k
//!   contradicts m_k (m_k·Δg_k < −10⁻³ σ_k; a tangential ġ_k ≈ 0 does not contradict), the
//!   other branch is tried: its reset, consistent initial values, ġ_k again. If that
//!   contradicts too, both branches drive g_k back to zero: the exact (Filippov) solution
//!   slides or sticks on g_k = 0 (Coulomb friction `sign(v)` at v = 0 with a small applied
//!   force). At the initial time the mode is then 0 (the value of `sign` at 0); at a later
//!   event this is [`SolveError::Sliding`], because frozen-branch integration would chatter
//!   across g_k = 0 without end. A bouncing ball's impact is the opposite case: it falls
//!   through h = 0 (mode −1), its reset reverses the velocity, h ≈ 0 now rises, which
//!   contradicts −1 and agrees with +1, so the mode is +1 and the flight goes on without a
//!   spurious second event.
//! - **Zeno behaviour.** When the last [`EventConfig::zeno_events`] state events fall
//!   within max([`EventConfig::zeno_span`], 10⁻¹² (|t| + 1)), the run stops with
//!   [`SolveError::Chattering`], naming the switch with the most of them. So it does when
//!   one switch crosses [`EventConfig::band_events`] times in a row after segments in which
//!   its function never left its noise band (the largest |g_k| its root function saw stayed
//!   below σ_k): it dithers about zero within the tolerance, as a bouncing ball coming to
//!   rest does long before its bounces are shorter than round-off.
//! - **Initial modes.** At t₀ the modes are first the signs of g(t₀, y₀, y′₀ guess) (1 for a
//!   zero), the initial values are made consistent on them, and the same event iteration
//!   settles them (without resets for the sign-based choice).
//!
//! Statistics are summed over the segments (a restart resets the inner solver's counters) and
//! carry the event counters [`Statistics::restarts`], `time_events`, `state_events` and
//! `resets`; every mode change is recorded as a [`SwitchEvent`].
//!
//! A model without switches and without stop times runs exactly as the plain [`Solver`] (the
//! same calls, the same steps, bit for bit). Stepping between events does not allocate; events
//! do. The caller's own root functions are not supported here (use [`Solver::set_roots`]).
//!
//! **Sensitivities** ([`HybridSolver::with_sensitivities`]) are computed by every segment's
//! [`Solver`]. The initial mode decision at t₀ is supported (s(t₀) is made consistent on the
//! settled modes), and so are restarts at the caller's stop times where nothing changes (s is
//! continuous there and carried over; s′ is made consistent again). Any mode change after t₀
//! (a time event, a state event, a change in the event iteration) stops the run with
//! [`SolveError::SensitivitiesAcrossEvent`]: the jump conditions of s at an event are not
//! implemented (see `sensitivity.rs` for what they would need).

use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;

use crate::config::BdfConfig;
use crate::error::SolveError;
use crate::model::DaeModel;
use crate::roots::{RootDirection, RootFunctions};
use crate::sensitivity::SensitivityConfig;
use crate::solver::{Solver, StepOutcome, UROUND};
use crate::stats::Statistics;

/// The knobs of event handling; the defaults suit most models.
#[derive(Clone, Debug, PartialEq)]
pub struct EventConfig {
    /// The most passes of the event iteration at one event time (default 10).
    pub max_event_iterations: usize,
    /// The number of consecutive state events that, within [`EventConfig::zeno_span`], count
    /// as chattering (default 20).
    pub zeno_events: usize,
    /// The time span below which [`EventConfig::zeno_events`] state events are chattering;
    /// never less than 10⁻¹² (|t| + 1) (default 0, i.e. that bound).
    pub zeno_span: f64,
    /// The number of consecutive crossings of one switch whose function stayed within its
    /// noise band over the whole segment before each (it dithers about zero: a bouncing ball
    /// at rest within the tolerance) that count as chattering (default 3).
    pub band_events: usize,
}

impl Default for EventConfig {
    fn default() -> Self {
        Self {
            max_event_iterations: 10,
            zeno_events: 20,
            zeno_span: 0.0,
            band_events: 3,
        }
    }
}

/// What made a switch change its mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventKind {
    /// A time event: the switch's [`DaeModel::time_switch`] time was reached.
    Time,
    /// A state event: a located zero crossing of the switch's function.
    State,
    /// The event iteration (or the initial mode decision): after a restart the switch's
    /// function contradicted its mode.
    Iteration,
}

/// One mode change of one switch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwitchEvent {
    /// The time of the event.
    pub t: f64,
    /// The switch.
    pub switch_idx: usize,
    /// Its new mode (−1, 0 or 1).
    pub mode: i8,
    /// What caused it.
    pub kind: EventKind,
    /// Whether the switch's [`DaeModel::reset`] changed the state.
    pub reset: bool,
}

/// What the root functions read: the modes and the hysteresis τ of every switch, and
/// scratch space for g.
struct Shared {
    modes: Vec<i8>,
    tau: Vec<f64>,
    g: Vec<f64>,
    /// The largest |g_k| the root functions saw since the last restart.
    peak: Vec<f64>,
}

/// A time switch: its index, its time t* and its slope's sign.
#[derive(Clone, Copy, Debug)]
struct TimeSwitch {
    switch_idx: usize,
    t_star: f64,
    mode_after: i8,
}

/// The solver for models with switches: [`Solver`] restarted at every event (see the module
/// documentation). Used as the plain solver is: [`HybridSolver::new`],
/// [`HybridSolver::step_to`], [`HybridSolver::t`], [`HybridSolver::y`],
/// [`HybridSolver::yp`], [`HybridSolver::statistics`].
pub struct HybridSolver<'m, M: DaeModel + ?Sized = dyn DaeModel> {
    model: &'m M,
    inner: Solver<'m, M>,
    config: BdfConfig,
    events_config: EventConfig,
    n_switches: usize,
    /// The modes as the model has them.
    modes: Vec<i8>,
    shared: Rc<RefCell<Shared>>,
    /// The switches located by root finding; root index r is switch `state_switches[r]`.
    state_switches: Vec<usize>,
    time_switches: Vec<TimeSwitch>,
    /// Pending stop times (time events and the caller's), ascending, all ahead of the solver.
    breakpoints: Vec<f64>,
    /// The counters of finished segments and the event counters.
    finished: Statistics,
    /// `finished` plus the current segment's counters, refreshed after every call once
    /// `segmented` is set.
    total: Statistics,
    /// Whether anything was ever added to `finished` (an event, a restart): until then the
    /// statistics are the inner solver's own, read without copying (a smooth model pays
    /// nothing per output time).
    segmented: bool,
    events: Vec<SwitchEvent>,
    /// The last state events (time, switch), for the Zeno test.
    recent: VecDeque<(f64, usize)>,
    /// Every switch's noise band σ_k at the last restart.
    band: Vec<f64>,
    /// Per switch: consecutive crossings within the noise band, and the time of the first.
    in_band: Vec<(usize, f64)>,
    segment_start: f64,
}

fn sign(x: f64) -> i8 {
    if x > 0.0 {
        1
    } else if x < 0.0 {
        -1
    } else {
        0
    }
}

impl<'m, M: DaeModel + ?Sized> HybridSolver<'m, M> {
    /// A solver for `model` starting at `t0` from the model's [`DaeModel::initial_state`],
    /// with the initial modes decided as the module documentation describes.
    pub fn new(model: &'m M, t0: f64, config: &BdfConfig) -> Result<Self, SolveError> {
        if model.info().n_switches() == 0 {
            let inner = Solver::new(model, t0, config)?;
            return Ok(Self::assemble(model, inner, config, Vec::new(), Vec::new()));
        }
        let n = model.info().n_states();
        let mut y0 = vec![0.0; n];
        let mut yp0 = vec![0.0; n];
        model.initial_state(t0, &mut y0, &mut yp0);
        Self::with_initial_values(model, t0, &y0, &yp0, config)
    }

    /// [`HybridSolver::new`] computing the forward sensitivities of `sensitivities` as
    /// [`Solver::with_sensitivities`] does (read them with [`HybridSolver::sensitivities`]).
    /// A mode change after t₀ is [`SolveError::SensitivitiesAcrossEvent`] (see the module
    /// documentation for what is supported).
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
        Self::build(model, t0, &y0, &yp0, config, Some(sensitivities))
    }

    /// A solver for `model` starting at `t0` from the given y(t₀) and a guess of y′(t₀).
    pub fn with_initial_values(
        model: &'m M,
        t0: f64,
        y0: &[f64],
        yp0: &[f64],
        config: &BdfConfig,
    ) -> Result<Self, SolveError> {
        Self::build(model, t0, y0, yp0, config, None)
    }

    fn build(
        model: &'m M,
        t0: f64,
        y0: &[f64],
        yp0: &[f64],
        config: &BdfConfig,
        sensitivities: Option<&SensitivityConfig>,
    ) -> Result<Self, SolveError> {
        let n_switches = model.info().n_switches();
        if n_switches == 0 {
            let inner = Solver::create(model, t0, y0, yp0, config, sensitivities)?;
            return Ok(Self::assemble(model, inner, config, Vec::new(), Vec::new()));
        }
        let mut modes = vec![1_i8; n_switches];
        let mut time_switches = Vec::new();
        let mut state_switches = Vec::new();
        for (k, mode) in modes.iter_mut().enumerate() {
            match model.time_switch(k) {
                Some((t_star, slope))
                    if t_star.is_finite() && slope != 0.0 && slope.is_finite() =>
                {
                    let mode_after = sign(slope);
                    *mode = if t0 >= t_star {
                        mode_after
                    } else {
                        -mode_after
                    };
                    time_switches.push(TimeSwitch {
                        switch_idx: k,
                        t_star,
                        mode_after,
                    });
                }
                _ => state_switches.push(k),
            }
        }
        if y0.len() == model.info().n_states() && yp0.len() == model.info().n_states() {
            let mut g = vec![0.0; n_switches];
            model.switching_functions(t0, y0, yp0, &mut g);
            for &k in &state_switches {
                if g[k] < 0.0 {
                    modes[k] = -1;
                }
            }
        }
        model.set_modes(&modes);
        let inner = Solver::create(model, t0, y0, yp0, config, sensitivities)?;
        let mut solver = Self::assemble(model, inner, config, time_switches, state_switches);
        solver.modes = modes;
        solver.shared.borrow_mut().modes.clone_from(&solver.modes);
        if !solver.state_switches.is_empty() {
            solver.inner.config.stop_at_root = true;
            solver.inner.set_roots(solver.root_functions());
        }
        let y = solver.inner.y().to_vec();
        let yp = solver.inner.yp().to_vec();
        solver.settle(t0, y, yp, false, true)?;
        solver.refresh();
        Ok(solver)
    }

    fn assemble(
        model: &'m M,
        inner: Solver<'m, M>,
        config: &BdfConfig,
        time_switches: Vec<TimeSwitch>,
        state_switches: Vec<usize>,
    ) -> Self {
        let n_switches = model.info().n_switches();
        let t0 = inner.t();
        let mut breakpoints: Vec<f64> = time_switches
            .iter()
            .map(|ts| ts.t_star)
            .filter(|&t| t > t0)
            .collect();
        breakpoints.sort_by(f64::total_cmp);
        breakpoints.dedup();
        let events_config = EventConfig::default();
        let total = inner.statistics().clone();
        Self {
            model,
            inner,
            config: config.clone(),
            n_switches,
            modes: vec![1; n_switches],
            shared: Rc::new(RefCell::new(Shared {
                modes: vec![1; n_switches],
                tau: vec![0.0; n_switches],
                g: vec![0.0; n_switches],
                peak: vec![0.0; n_switches],
            })),
            band: vec![0.0; n_switches],
            in_band: vec![(0, 0.0); n_switches],
            state_switches,
            time_switches,
            breakpoints,
            finished: Statistics::default(),
            total,
            segmented: false,
            events: Vec::new(),
            recent: VecDeque::with_capacity(events_config.zeno_events + 1),
            events_config,
            segment_start: t0,
        }
    }

    /// The root functions r_k of the state switches (see the module documentation).
    fn root_functions(&self) -> RootFunctions<'m> {
        let shared = Rc::clone(&self.shared);
        let model = self.model;
        let index = self.state_switches.clone();
        let n_roots = index.len();
        RootFunctions::new(n_roots, move |t, y, yp, out| {
            let mut guard = shared.borrow_mut();
            let shared = &mut *guard;
            model.switching_functions(t, y, yp, &mut shared.g);
            for (r, &k) in out.iter_mut().zip(&index) {
                let g = shared.g[k];
                shared.peak[k] = shared.peak[k].max(g.abs());
                *r = match shared.modes[k] {
                    0 => shared.tau[k] - g.abs(),
                    m => f64::from(m) * g + shared.tau[k],
                };
            }
        })
        .with_directions(&vec![RootDirection::Falling; n_roots])
    }

    /// Replaces the event-handling configuration.
    pub fn set_event_config(&mut self, config: EventConfig) {
        self.recent = VecDeque::with_capacity(config.zeno_events + 1);
        self.events_config = config;
    }

    /// The event-handling configuration in use.
    pub fn event_config(&self) -> &EventConfig {
        &self.events_config
    }

    /// Adds stop times: the integration lands on each exactly and restarts there at order 1
    /// (as at a time event). Times at or before [`HybridSolver::t`] are ignored; a time
    /// between [`HybridSolver::t`] and the solver's internal time (already stepped over) is
    /// refused.
    pub fn add_stop_times(&mut self, times: &[f64]) -> Result<(), SolveError> {
        for &ts in times {
            if !ts.is_finite() || (ts > self.t() && ts < self.inner.t_internal()) {
                return Err(SolveError::InvalidOutputTime {
                    t_out: ts,
                    t: self.inner.t_internal(),
                    stop_time: self.config.stop_time,
                });
            }
        }
        let t = self.t();
        self.breakpoints
            .extend(times.iter().copied().filter(|&ts| ts > t));
        self.breakpoints.sort_by(f64::total_cmp);
        self.breakpoints.dedup();
        Ok(())
    }

    /// The pending stop times (time events and the caller's), ascending.
    pub fn pending_stop_times(&self) -> &[f64] {
        &self.breakpoints
    }

    /// The time of the last returned solution.
    pub fn t(&self) -> f64 {
        self.inner.t()
    }

    /// The solution y at [`HybridSolver::t`] (after the event, when an event is there).
    pub fn y(&self) -> &[f64] {
        self.inner.y()
    }

    /// The derivative y′ at [`HybridSolver::t`].
    pub fn yp(&self) -> &[f64] {
        self.inner.yp()
    }

    /// The order of the current segment's last step (0 right after a restart).
    pub fn order(&self) -> usize {
        self.inner.order()
    }

    /// The current modes of all switches.
    pub fn modes(&self) -> &[i8] {
        &self.modes
    }

    /// The time the current segment started at (t₀, or the last restart).
    pub fn segment_start(&self) -> f64 {
        self.segment_start
    }

    /// The inner solver of the current segment (its statistics cover this segment only).
    pub fn solver(&self) -> &Solver<'m, M> {
        &self.inner
    }

    /// The sensitivities s = ∂y/∂p at [`HybridSolver::t`] (n × k, see
    /// [`Solver::sensitivities`]); `None` without sensitivities.
    pub fn sensitivities(&self) -> Option<faer::MatRef<'_, f64>> {
        self.inner.sensitivities()
    }

    /// Their time derivatives s′ at [`HybridSolver::t`].
    pub fn sensitivity_derivatives(&self) -> Option<faer::MatRef<'_, f64>> {
        self.inner.sensitivity_derivatives()
    }

    /// The work and event counters summed over all segments.
    pub fn statistics(&self) -> &Statistics {
        if !self.segmented {
            return self.inner.statistics();
        }
        &self.total
    }

    /// Every mode change so far, in order.
    pub fn events(&self) -> &[SwitchEvent] {
        &self.events
    }

    /// Removes and returns the recorded mode changes.
    pub fn take_events(&mut self) -> Vec<SwitchEvent> {
        std::mem::take(&mut self.events)
    }

    fn refresh(&mut self) {
        if !self.segmented {
            return;
        }
        self.total.clone_from(&self.finished);
        self.total.accumulate(self.inner.statistics());
    }

    /// Sets the inner solver's stop time to the earlier of the configured one and the next
    /// breakpoint.
    fn sync_stop_time(&mut self) -> Result<(), SolveError> {
        let stop = match (self.config.stop_time, self.breakpoints.first()) {
            (Some(a), Some(&b)) => Some(a.min(b)),
            (a, b) => a.or(b.copied()),
        };
        if self.inner.config.stop_time != stop {
            self.inner.set_stop_time(stop)?;
        }
        Ok(())
    }

    /// Advances until `t_out`, handling every event before it, and returns the solution there
    /// ([`StepOutcome::Reached`]), or stops earlier at the configured stop time
    /// ([`StepOutcome::StopTime`]). An event exactly at `t_out` is handled before returning,
    /// so [`HybridSolver::y`] is then the state after it.
    pub fn step_to(&mut self, t_out: f64) -> Result<StepOutcome, SolveError> {
        let result = self.step_to_inner(t_out);
        self.refresh();
        result
    }

    fn step_to_inner(&mut self, t_out: f64) -> Result<StepOutcome, SolveError> {
        if !t_out.is_finite() || t_out < self.t() {
            return Err(SolveError::InvalidOutputTime {
                t_out,
                t: self.t(),
                stop_time: self.config.stop_time,
            });
        }
        loop {
            let t = self.t();
            if t < t_out && self.config.stop_time == Some(t) {
                return Ok(StepOutcome::StopTime { t });
            }
            self.sync_stop_time()?;
            let outcome = self.inner.step_to(t_out).map_err(|err| match err {
                SolveError::TooManySteps { t, .. } => SolveError::TooManySteps {
                    t,
                    max_steps: self.config.max_steps,
                },
                other => other,
            })?;
            match outcome {
                StepOutcome::Root { t } => self.state_event(t)?,
                StepOutcome::Reached { t } | StepOutcome::StopTime { t } => {
                    if self.breakpoints.first() == Some(&t) {
                        self.breakpoint(t)?;
                    }
                    if matches!(outcome, StepOutcome::Reached { .. }) {
                        return Ok(outcome);
                    }
                    if self.config.stop_time == Some(t) {
                        return Ok(StepOutcome::StopTime { t });
                    }
                }
                StepOutcome::InternalStep { .. } => {}
            }
        }
    }

    /// Records a mode change and calls the switch's reset (when `with_reset`: not in the
    /// initial mode decision, as a `when` clause does not fire at initialisation).
    fn change_mode(
        &mut self,
        k: usize,
        mode: i8,
        t: f64,
        y: &mut [f64],
        kind: EventKind,
        with_reset: bool,
    ) -> Result<(), SolveError> {
        // Only the initial mode decision (without resets) keeps the sensitivities right.
        if with_reset && self.inner.has_sensitivities() {
            return Err(SolveError::SensitivitiesAcrossEvent {
                t,
                switch_idx: k,
                switch: self.model.info().switches[k].clone(),
            });
        }
        self.modes[k] = mode;
        let reset = with_reset && self.model.reset(k, mode, t, y);
        if reset {
            self.segmented = true;
            self.finished.resets += 1;
        }
        self.segmented = true;
        match kind {
            EventKind::Time => self.finished.time_events += 1,
            EventKind::State => self.finished.state_events += 1,
            EventKind::Iteration => {}
        }
        self.events.push(SwitchEvent {
            t,
            switch_idx: k,
            mode,
            kind,
            reset,
        });
        Ok(())
    }

    /// Time events and the caller's stop times at `t` (the inner solver has landed there).
    fn breakpoint(&mut self, t: f64) -> Result<(), SolveError> {
        let mut y = self.inner.y().to_vec();
        let yp = self.inner.yp().to_vec();
        self.time_events_at(t, &mut y)?;
        self.settle(t, y, yp, true, false)
    }

    fn time_events_at(&mut self, t: f64, y: &mut [f64]) -> Result<(), SolveError> {
        while self.breakpoints.first().is_some_and(|&b| b <= t) {
            self.breakpoints.remove(0);
        }
        for idx in 0..self.time_switches.len() {
            let ts = self.time_switches[idx];
            if ts.t_star == t && self.modes[ts.switch_idx] != ts.mode_after {
                self.change_mode(ts.switch_idx, ts.mode_after, t, y, EventKind::Time, true)?;
            }
        }
        Ok(())
    }

    /// A located crossing at `t`: the crossing switches flip, then the event iteration.
    fn state_event(&mut self, t: f64) -> Result<(), SolveError> {
        let mut y = self.inner.y().to_vec();
        let yp = self.inner.yp().to_vec();
        let mut g = vec![0.0; self.n_switches];
        self.model.switching_functions(t, &y, &yp, &mut g);
        let crossings: Vec<usize> = self
            .inner
            .root_events()
            .iter()
            .map(|event| self.state_switches[event.root_idx])
            .collect();
        for k in crossings {
            let new_mode = match self.modes[k] {
                0 => sign(g[k]),
                m => -m,
            };
            if new_mode == 0 || new_mode == self.modes[k] {
                continue;
            }
            self.change_mode(k, new_mode, t, &mut y, EventKind::State, true)?;
            self.zeno_check(t, k)?;
            self.band_check(t, k)?;
        }
        if self.breakpoints.first() == Some(&t) {
            self.time_events_at(t, &mut y)?;
        }
        self.settle(t, y, yp, true, false)
    }

    /// The Zeno test over the last state events.
    fn zeno_check(&mut self, t: f64, k: usize) -> Result<(), SolveError> {
        let window = self.events_config.zeno_events.max(2);
        self.recent.push_back((t, k));
        while self.recent.len() > window {
            self.recent.pop_front();
        }
        if self.recent.len() < window {
            return Ok(());
        }
        let first = self.recent.front().map_or(t, |&(t0, _)| t0);
        let span = t - first;
        let limit = self.events_config.zeno_span.max(1e-12 * (t.abs() + 1.0));
        if span > limit {
            return Ok(());
        }
        let mut counts = vec![0_usize; self.n_switches];
        for &(_, switch) in &self.recent {
            counts[switch] += 1;
        }
        let worst = (0..self.n_switches).max_by_key(|&s| counts[s]).unwrap_or(k);
        Err(SolveError::Chattering {
            t,
            switch_idx: worst,
            switch: self.model.info().switches[worst].clone(),
            events: window,
            span,
        })
    }

    /// The dithering test: a crossing after a segment in which g_k never left its noise band.
    fn band_check(&mut self, t: f64, k: usize) -> Result<(), SolveError> {
        let peak = self.shared.borrow().peak[k];
        let (count, since) = &mut self.in_band[k];
        if peak > self.band[k] {
            *count = 0;
            return Ok(());
        }
        if *count == 0 {
            *since = t;
        }
        *count += 1;
        if *count < self.events_config.band_events.max(1) {
            return Ok(());
        }
        Err(SolveError::Chattering {
            t,
            switch_idx: k,
            switch: self.model.info().switches[k].clone(),
            events: *count,
            span: t - *since,
        })
    }

    /// Restarts the inner solver at `t` from (y, y′) on the current modes, with consistent
    /// initial values, counting the finished segment's work.
    fn restart(&mut self, t: f64, y: &[f64], yp: &[f64]) -> Result<(), SolveError> {
        self.segmented = true;
        self.finished.accumulate(self.inner.statistics());
        let remaining = self.config.max_steps.saturating_sub(self.finished.steps);
        if remaining == 0 {
            return Err(SolveError::TooManySteps {
                t,
                max_steps: self.config.max_steps,
            });
        }
        self.inner.config.max_steps = remaining;
        self.inner.config.calc_ic = true;
        self.model.set_modes(&self.modes);
        self.shared.borrow_mut().modes.clone_from(&self.modes);
        // The root functions are evaluated at the restart with τ = 0; `settle` sets τ and
        // evaluates them again before the next step.
        self.shared.borrow_mut().tau.fill(0.0);
        match self.inner.sensitivities() {
            // Nothing jumps at a restart that sensitivities allow: s is continuous.
            Some(s) => {
                let s = s.to_owned();
                self.inner.reinit_with_sensitivities(t, y, yp, s.as_ref())
            }
            None => self.inner.reinit(t, y, yp),
        }
    }

    /// The event iteration at `t` from (y, y′) (after the resets of the event): restarts
    /// with consistent initial values (unless `restart` is false: the inner solver already
    /// holds them), re-chooses the modes from the signs of g, and repeats until nothing
    /// changes. Switches within their noise band are decided by direction. Sets τ and
    /// re-initialises the root functions at the end.
    fn settle(
        &mut self,
        t: f64,
        mut y: Vec<f64>,
        mut yp: Vec<f64>,
        mut restart: bool,
        at_start: bool,
    ) -> Result<(), SolveError> {
        let nsw = self.n_switches;
        let mut g = vec![0.0; nsw];
        let mut dg = vec![0.0; nsw];
        let mut sigma = vec![0.0; nsw];
        let max_passes = self.events_config.max_event_iterations.max(1);
        let mut passes = 0;
        let mut restarted = false;
        loop {
            if restart {
                self.restart(t, &y, &yp)?;
                y.copy_from_slice(self.inner.y());
                yp.copy_from_slice(self.inner.yp());
                restarted = true;
            }
            passes += 1;
            self.measure(t, &y, &yp, &mut g, &mut dg, &mut sigma);
            let mut changed = Vec::new();
            for idx in 0..self.state_switches.len() {
                let k = self.state_switches[idx];
                let mode = self.modes[k];
                if g[k].abs() > sigma[k] {
                    let s = sign(g[k]);
                    if s != mode {
                        self.change_mode(k, s, t, &mut y, EventKind::Iteration, !at_start)?;
                        changed.push(k);
                    }
                    continue;
                }
                if mode == 0 || !contradicts(mode, dg[k], sigma[k]) {
                    continue;
                }
                // Within the noise band and moving against its mode: try the other branch.
                if self.branch_agrees(k, -mode, t, &y, &yp, at_start)? {
                    self.change_mode(k, -mode, t, &mut y, EventKind::Iteration, !at_start)?;
                    changed.push(k);
                } else if at_start {
                    self.change_mode(k, 0, t, &mut y, EventKind::Iteration, false)?;
                    changed.push(k);
                } else {
                    return Err(SolveError::Sliding {
                        t,
                        switch_idx: k,
                        switch: self.model.info().switches[k].clone(),
                    });
                }
            }
            if changed.is_empty() {
                break;
            }
            if passes >= max_passes {
                let names: Vec<String> = changed
                    .iter()
                    .map(|&k| format!("`{}`", self.model.info().switches[k].clone()))
                    .collect();
                return Err(SolveError::EventIterationLimit {
                    t,
                    passes,
                    switches: names.join(", "),
                });
            }
            restart = true;
        }
        if restarted {
            self.segmented = true;
            self.finished.restarts += 1;
            self.segment_start = t;
        }
        // The root functions' hysteresis, then their values at the restart.
        {
            let mut shared = self.shared.borrow_mut();
            shared.modes.clone_from(&self.modes);
            shared.peak.fill(0.0);
            self.band.copy_from_slice(&sigma);
            for &k in &self.state_switches {
                let m = self.modes[k];
                shared.tau[k] = if m == 0 {
                    (2.0 * sigma[k]).max(f64::MIN_POSITIVE)
                } else {
                    let side = f64::from(m) * g[k];
                    if side > 0.0 {
                        0.0
                    } else {
                        (-2.0 * side).max(f64::MIN_POSITIVE)
                    }
                };
            }
        }
        self.model.set_modes(&self.modes);
        if !self.state_switches.is_empty() {
            self.inner.init_roots();
        }
        Ok(())
    }

    /// Tries branch `mode` of switch `k` at `t`: applies its reset (unless `at_start`) to a
    /// copy of y, restarts on the trial modes and tests the direction of g_k. Whether the
    /// direction agrees; the modes are left as they were either way (the caller takes the
    /// branch, and restarts again, when it agrees).
    fn branch_agrees(
        &mut self,
        k: usize,
        mode: i8,
        t: f64,
        y: &[f64],
        yp: &[f64],
        at_start: bool,
    ) -> Result<bool, SolveError> {
        let old = self.modes[k];
        let mut y_trial = y.to_vec();
        if !at_start {
            let _ = self.model.reset(k, mode, t, &mut y_trial);
        }
        self.modes[k] = mode;
        let restarted = self.restart(t, &y_trial, yp);
        self.modes[k] = old;
        restarted?;
        let nsw = self.n_switches;
        let (mut g, mut dg, mut sigma) = (vec![0.0; nsw], vec![0.0; nsw], vec![0.0; nsw]);
        let (y_new, yp_new) = (self.inner.y().to_vec(), self.inner.yp().to_vec());
        self.measure(t, &y_new, &yp_new, &mut g, &mut dg, &mut sigma);
        self.model.set_modes(&self.modes);
        Ok(!contradicts(mode, dg[k], sigma[k]))
    }

    /// g at (t, y, y′), its change Δg over the direction step δ, and every switch's noise
    /// band σ.
    fn measure(
        &self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        g: &mut [f64],
        dg: &mut [f64],
        sigma: &mut [f64],
    ) {
        let n = y.len();
        let model = self.model;
        model.switching_functions(t, y, yp, g);
        let weights = &self.inner.weights;
        let tol = |i: usize, v: f64| weights.tolerance(i, v);
        // δ: the time in which y moves by half its tolerance (weighted RMS over the
        // differential components), at most 1e-3 max(|t|, 1).
        let mut sum = 0.0;
        let mut count = 0;
        for i in 0..n {
            if weights.is_differential(i) {
                let r = yp[i] / tol(i, y[i]);
                sum += r * r;
                count += 1;
            }
        }
        let ypnorm = (sum / count.max(1) as f64).sqrt();
        let cap = 1e-3 * t.abs().max(1.0);
        let delta = if ypnorm * cap > 0.5 {
            0.5 / ypnorm
        } else {
            cap
        };
        let mut y_shift: Vec<f64> = y.iter().zip(yp).map(|(a, b)| a + delta * b).collect();
        let mut g_shift = vec![0.0; g.len()];
        model.switching_functions(t + delta, &y_shift, yp, &mut g_shift);
        for ((d, a), b) in dg.iter_mut().zip(&g_shift).zip(g.iter()) {
            *d = a - b;
        }
        // The noise band: every y_i and y′_i moved by its tolerance, and t by the root
        // finder's tolerance.
        let ttol = 100.0 * UROUND * (t.abs() + self.inner.step_size().abs());
        for (s, d) in sigma.iter_mut().zip(dg.iter()) {
            *s = d.abs() * ttol / delta;
        }
        y_shift.copy_from_slice(y);
        for i in 0..n {
            y_shift[i] = y[i] + tol(i, y[i]);
            model.switching_functions(t, &y_shift, yp, &mut g_shift);
            for ((s, a), b) in sigma.iter_mut().zip(&g_shift).zip(g.iter()) {
                *s += (a - b).abs();
            }
            y_shift[i] = y[i];
        }
        let mut yp_shift = yp.to_vec();
        for i in 0..n {
            yp_shift[i] = yp[i] + tol(i, yp[i]);
            model.switching_functions(t, y, &yp_shift, &mut g_shift);
            for ((s, a), b) in sigma.iter_mut().zip(&g_shift).zip(g.iter()) {
                *s += (a - b).abs();
            }
            yp_shift[i] = yp[i];
        }
    }
}

/// Whether a change Δg over the direction step contradicts `mode`, beyond a tangential
/// 10⁻³ of the noise band.
fn contradicts(mode: i8, dg: f64, sigma: f64) -> bool {
    f64::from(mode) * dg < -1e-3 * sigma
}
