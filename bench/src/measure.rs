//! The measurements shared by the criterion benches and the `report` program.
//!
//! This module owns the benchmark scenarios (the frms model from rest over [0, 0.5] s, its
//! tolerances) and the model file's location; it must not know how results are printed.

use std::path::PathBuf;

use model_dsl::{DeriveOptions, System};
use runtime::{Atol, BdfConfig, DaeModel, Solver, Statistics};

/// The end of the simulated interval [0, 0.5] s.
pub const T_END: f64 = 0.5;

/// The path of `models/frms.lm`.
pub fn frms_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models/frms.lm")
}

/// The text of `models/frms.lm`.
pub fn frms_source() -> String {
    std::fs::read_to_string(frms_path()).expect("models/frms.lm is part of the workspace")
}

/// Compiles frms with `modes` beam modes.
pub fn compile_frms(source: &str, modes: usize) -> System {
    model_dsl::compile(
        source,
        &DeriveOptions {
            modes: Some(modes),
            ..DeriveOptions::default()
        },
    )
    .expect("models/frms.lm compiles")
}

/// The solver configuration of the frms runs: rtol as given, atol = 1e-3·rtol for every state,
/// stopping exactly at [`T_END`].
pub fn frms_config(rtol: f64) -> BdfConfig {
    BdfConfig {
        rtol,
        atol: Atol::Scalar(1e-3 * rtol),
        stop_time: Some(T_END),
        ..BdfConfig::default()
    }
}

/// The result of one frms run.
#[derive(Clone, Debug)]
pub struct Run {
    /// The solver's work counters.
    pub stats: Statistics,
    /// The peak of the speed state ω over the output grid (every internal step) [rad/s].
    pub peak_omega: f64,
}

/// Integrates `model` from rest over [0, T_END] (`config` must stop at T_END, as
/// [`frms_config`] does), recording the peak of state `omega_idx` after every internal step.
pub fn run(model: &dyn DaeModel, config: &BdfConfig, omega_idx: usize) -> Run {
    let mut solver = Solver::new(model, 0.0, config).expect("the frms model sets up");
    let mut peak = f64::NEG_INFINITY;
    loop {
        let outcome = solver.step(T_END).expect("the frms run succeeds");
        peak = peak.max(solver.y()[omega_idx]);
        if let runtime::StepOutcome::StopTime { .. } = outcome {
            break;
        }
    }
    Run {
        stats: solver.statistics().clone(),
        peak_omega: peak,
    }
}

/// A state on a real trajectory of `model` (at t = 0.05 s, accelerating), for timing single
/// residual and Jacobian calls at representative values.
pub fn sample_point(model: &dyn DaeModel) -> (f64, Vec<f64>, Vec<f64>) {
    let t = 0.05;
    let config = BdfConfig {
        stop_time: Some(t),
        max_steps: 10_000_000,
        ..frms_config(1e-6)
    };
    let mut solver = Solver::new(model, 0.0, &config).expect("the frms model sets up");
    while !matches!(
        solver.step(t).expect("the frms run succeeds"),
        runtime::StepOutcome::StopTime { .. }
    ) {}
    (t, solver.y().to_vec(), solver.yp().to_vec())
}

/// The simulated interval [0, t_end] of the mode-count scaling runs: the full 0.5 s up to
/// N = 8, shorter beyond, because the step count grows with the highest mode's frequency (see
/// BENCHMARKS.md) and a run must stay within a benchmark's budget.
pub fn scaling_horizon(n_modes: usize) -> f64 {
    match n_modes {
        0..=8 => T_END,
        9..=16 => 0.1,
        _ => 0.02,
    }
}

/// Integrates `model` from rest until the configuration's stop time `t_end`; returns the
/// statistics.
pub fn run_until(model: &dyn DaeModel, config: &BdfConfig, t_end: f64) -> Statistics {
    let mut solver = Solver::new(model, 0.0, config).expect("the frms model sets up");
    while !matches!(
        solver.step(t_end).expect("the frms run succeeds"),
        runtime::StepOutcome::StopTime { .. }
    ) {}
    solver.statistics().clone()
}
