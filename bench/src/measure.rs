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

/// A model started from given initial values (y(t₀) and the guess of y′(t₀)) instead of its
/// own [`DaeModel::initial_state`]; everything else is delegated.
///
/// The compiled models start from the guess y′(t₀) = 0, which the runtime makes consistent; the
/// benchmarks nevertheless give every model the hand-written model's exact consistent y′(t₀),
/// so that all of them start from the same values and do comparable work
/// (`tests/start.rs` checks that both starts set up).
pub struct Started<'m> {
    /// The model.
    pub inner: &'m dyn DaeModel,
    /// y(t₀).
    pub y0: Vec<f64>,
    /// y′(t₀).
    pub yp0: Vec<f64>,
}

impl<'m> Started<'m> {
    /// `inner` started from `start`'s initial values (which must have the same layout).
    pub fn from(inner: &'m dyn DaeModel, start: &dyn DaeModel) -> Self {
        let n = start.info().n_states();
        let mut y0 = vec![0.0; n];
        let mut yp0 = vec![0.0; n];
        start.initial_state(0.0, &mut y0, &mut yp0);
        Self { inner, y0, yp0 }
    }
}

impl DaeModel for Started<'_> {
    fn info(&self) -> &runtime::ModelInfo {
        self.inner.info()
    }
    fn initial_state(&self, _t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        y0.copy_from_slice(&self.y0);
        yp0.copy_from_slice(&self.yp0);
    }
    fn residual(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        self.inner.residual(t, y, yp, out);
    }
    fn jacobian(&self) -> Option<&dyn runtime::Jacobian> {
        self.inner.jacobian()
    }
}

/// G = ∂F/∂y + c_j·∂F/∂y′ of `model` at (t, y, y′) written densely into `jac` (zeros outside
/// the model's pattern): for tests and tables that compare matrices entry by entry.
///
/// # Panics
/// When the model has no analytic Jacobian.
pub fn dense_jacobian(
    model: &dyn DaeModel,
    t: f64,
    y: &[f64],
    yp: &[f64],
    c_j: f64,
    mut jac: faer::MatMut<'_, f64>,
) {
    let jacobian = model.jacobian().expect("an analytic Jacobian");
    let pattern = jacobian.pattern();
    let mut values = vec![0.0; pattern.nnz()];
    jacobian.values(t, y, yp, c_j, &mut values);
    jac.fill(0.0);
    for ((row, col), v) in pattern.entries().zip(values) {
        jac[(row, col)] = v;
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

/// The overshoot Mp [%] = (peak speed − 60f/p)/(60f/p) of a run's peak ω [rad/s].
pub fn overshoot_percent(peak_omega: f64, synchronous_rpm: f64) -> f64 {
    let peak_rpm = peak_omega * 60.0 / (2.0 * std::f64::consts::PI);
    100.0 * (peak_rpm - synchronous_rpm) / synchronous_rpm
}

/// A state of the N-mode model for timing single calls: the N = 2 trajectory's state at
/// t = 0.05 s (from [`sample_point`]), with the modes beyond the second at rest. The values only
/// need to be representative; no evaluation cost depends on them.
pub fn embed_point(n_modes: usize, t: f64, y2: &[f64], yp2: &[f64]) -> (f64, Vec<f64>, Vec<f64>) {
    let dim = 2 * n_modes + 6;
    let map = |src: &[f64]| {
        let mut out = vec![0.0; dim];
        out[0] = src[0];
        for k in 0..n_modes.min(2) {
            out[1 + k] = src[1 + k];
            out[n_modes + 2 + k] = src[4 + k];
        }
        out[n_modes + 1] = src[3];
        out[2 * n_modes + 2..].copy_from_slice(&src[6..10]);
        out
    };
    (t, map(y2), map(yp2))
}

/// The generated frms with `n_modes` modes: `models`' built-in variant (N = 1 … 6) or this
/// crate's ([`crate::generated`]: N = 8, and 16, 32, 64 with the feature `large-modes`); `None`
/// when neither builds it.
pub fn generated_frms(n_modes: usize) -> Option<Box<dyn DaeModel + Send>> {
    let name = format!("frms_m{n_modes}");
    models::registry::builtin(&name).or_else(|| {
        crate::generated::BUILTIN_MODELS
            .iter()
            .find(|m| m.name == name)
            .map(|m| (m.make)())
    })
}
