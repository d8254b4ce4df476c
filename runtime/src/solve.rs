//! The convenience driver [`solve`] and its result [`Solution`].
//!
//! This module only drives [`Solver`] and copies its output into vectors; it owns no numerics.

use crate::config::BdfConfig;
use crate::error::SolveError;
use crate::model::DaeModel;
use crate::roots::{RootEvent, RootFunctions};
use crate::solver::{Solver, StepOutcome};
use crate::stats::Statistics;

/// The recorded result of an integration.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Solution {
    /// The times of the recorded points, increasing.
    pub t: Vec<f64>,
    /// y at each recorded time.
    pub y: Vec<Vec<f64>>,
    /// y′ at each recorded time (empty unless [`BdfConfig::record_yp`]).
    pub yp: Vec<Vec<f64>>,
    /// The model's outputs at each recorded time (empty unless [`BdfConfig::record_outputs`]).
    pub outputs: Vec<Vec<f64>>,
    /// The root events found, in time order.
    pub roots: Vec<RootEvent>,
    /// The solver's work counters at the end.
    pub statistics: Statistics,
}

impl Solution {
    fn record<M: DaeModel + ?Sized>(
        &mut self,
        model: &M,
        config: &BdfConfig,
        t: f64,
        y: &[f64],
        yp: &[f64],
    ) {
        if self.t.last() == Some(&t) {
            return;
        }
        self.t.push(t);
        self.y.push(y.to_vec());
        if config.record_yp {
            self.yp.push(yp.to_vec());
        }
        if config.record_outputs {
            let mut out = vec![0.0; model.info().n_outputs()];
            model.outputs(t, y, yp, &mut out);
            self.outputs.push(out);
        }
    }
}

/// Integrates `model` from its initial state at `t0` to `t_end` and records the solution at
/// t0, at every time of `output_times` (increasing, within [t0, t_end]) and at `t_end` (and at
/// every internal step when [`BdfConfig::record_every_step`] is set). Output times are served
/// by interpolation, not by stepping to them.
pub fn solve(
    model: &dyn DaeModel,
    t0: f64,
    t_end: f64,
    output_times: &[f64],
    config: &BdfConfig,
) -> Result<Solution, SolveError> {
    run(model, t0, t_end, output_times, config, None)
}

/// [`solve`] with root functions; the events are in [`Solution::roots`], and with
/// [`BdfConfig::stop_at_root`] the integration ends at the first root.
pub fn solve_with_roots<'m>(
    model: &'m dyn DaeModel,
    t0: f64,
    t_end: f64,
    output_times: &[f64],
    config: &BdfConfig,
    roots: RootFunctions<'m>,
) -> Result<Solution, SolveError> {
    run(model, t0, t_end, output_times, config, Some(roots))
}

fn run<'m>(
    model: &'m dyn DaeModel,
    t0: f64,
    t_end: f64,
    output_times: &[f64],
    config: &BdfConfig,
    roots: Option<RootFunctions<'m>>,
) -> Result<Solution, SolveError> {
    if !(t_end.is_finite() && t_end > t0) {
        return Err(SolveError::InvalidOutputTime {
            t_out: t_end,
            t: t0,
            stop_time: config.stop_time,
        });
    }
    let mut last = t0;
    for &t in output_times {
        if !(t.is_finite() && t >= last && t <= t_end) {
            return Err(SolveError::InvalidOutputTime {
                t_out: t,
                t: last,
                stop_time: config.stop_time,
            });
        }
        last = t;
    }
    let mut config = config.clone();
    if config.record_every_step {
        // Recorded steps must not pass the end of the interval.
        config.stop_time = Some(config.stop_time.map_or(t_end, |s| s.min(t_end)));
    }
    let mut solver = Solver::new(model, t0, &config)?;
    if let Some(roots) = roots {
        solver.set_roots(roots);
    }
    let mut solution = Solution::default();
    solution.record(model, &config, t0, solver.y(), solver.yp());
    let targets = output_times.iter().copied().chain(std::iter::once(t_end));
    if config.record_every_step {
        let mut targets = targets.peekable();
        let n = model.info().n_states();
        let (mut y, mut yp) = (vec![0.0; n], vec![0.0; n]);
        loop {
            let outcome = solver.step(t_end)?;
            let t_now = solver.t();
            while let Some(&t_out) = targets.peek() {
                if t_out > t_now {
                    break;
                }
                solver.interpolate(t_out, &mut y, &mut yp)?;
                solution.record(model, &config, t_out, &y, &yp);
                targets.next();
            }
            solution.record(model, &config, t_now, solver.y(), solver.yp());
            let stopped = matches!(
                outcome,
                StepOutcome::Root { .. } | StepOutcome::StopTime { .. }
            );
            if stopped || t_now >= t_end {
                break;
            }
        }
    } else {
        for t_out in targets {
            let outcome = solver.step_to(t_out)?;
            solution.record(model, &config, solver.t(), solver.y(), solver.yp());
            if matches!(
                outcome,
                StepOutcome::Root { .. } | StepOutcome::StopTime { .. }
            ) {
                break;
            }
        }
    }
    solution.roots = solver.take_root_events();
    solution.statistics = solver.statistics().clone();
    Ok(solution)
}
