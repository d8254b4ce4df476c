//! Times our BDF solver on the Bari Test Set problems of `runtime/tests/common/mod.rs`, with
//! the same setup as `bench/ida/ida_stiff.c` runs SUNDIALS IDA, so that the two tables can be
//! put side by side (`bench/ida/run.sh` does).
//!
//! This example owns only the timing loop and the printing; the problems, references and
//! scales are the tests' own (`tests/common/mod.rs`). The setup mirrors the C program: the
//! consistent y′(0) is given (y′ᵢ = fᵢ(0, y₀) for the differential components, 0 for the
//! algebraic ones) and the solver's own initial-value computation is off, atol_i = rtol · s_i,
//! the integration stops exactly at t_end (IDA: `IDASetStopTime`), and each timed run is one
//! complete `runtime::solve`, which creates the solver, sizes its storage and integrates. Three
//! variants are printed: κ = 1 (IDA's tolerance semantics), κ = 0.5 (our default), and κ = 1
//! with the initial-value computation on (what a user running `solve` with defaults pays).
//!
//! Usage: `cargo run --release -p runtime --example vs_ida -- [R]` prints one Markdown row per
//! problem, rtol and variant; the time is the median of R (default 21) repetitions.

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use common::{Problem, chemakzo, config_for, hires, mixed_error, robertson, vdpol};
use faer::MatMut;
use runtime::{BdfConfig, DaeModel, StateKind, Statistics};

/// A problem's model started from a given consistent y′(t₀).
struct Given<'m> {
    inner: &'m dyn DaeModel,
    yp0: Vec<f64>,
}

impl<'m> Given<'m> {
    /// y′ᵢ(0) = −Fᵢ(0, y₀, 0) for the differential components (every differential row of these
    /// problems is y′ᵢ − fᵢ), 0 for the algebraic ones, exactly as `ida_stiff.c` computes it.
    fn new(inner: &'m dyn DaeModel) -> Self {
        let n = inner.n_states();
        let (mut y0, mut yp0, mut res) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        inner.initial_state(0.0, &mut y0, &mut yp0);
        yp0.fill(0.0);
        inner.residual(0.0, &y0, &yp0, &mut res);
        for i in 0..n {
            yp0[i] = match inner.state_kind(i) {
                StateKind::Differential => -res[i],
                StateKind::Algebraic => 0.0,
            };
        }
        Self { inner, yp0 }
    }
}

impl DaeModel for Given<'_> {
    fn n_states(&self) -> usize {
        self.inner.n_states()
    }
    fn state_kind(&self, state_idx: usize) -> StateKind {
        self.inner.state_kind(state_idx)
    }
    fn initial_state(&self, t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        self.inner.initial_state(t0, y0, yp0);
        yp0.copy_from_slice(&self.yp0);
    }
    fn residual(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        self.inner.residual(t, y, yp, out);
    }
    fn provides_jacobian(&self) -> bool {
        self.inner.provides_jacobian()
    }
    fn jacobian(&self, t: f64, y: &[f64], yp: &[f64], c_j: f64, jac: MatMut<'_, f64>) {
        self.inner.jacobian(t, y, yp, c_j, jac);
    }
}

/// One variant of our configuration.
struct Variant {
    label: &'static str,
    kappa: f64,
    calc_ic: bool,
}

const VARIANTS: [Variant; 3] = [
    Variant {
        label: "ours k=1",
        kappa: 1.0,
        calc_ic: false,
    },
    Variant {
        label: "ours k=0.5",
        kappa: 0.5,
        calc_ic: false,
    },
    Variant {
        label: "ours k=1 +IC",
        kappa: 1.0,
        calc_ic: true,
    },
];

/// One complete solve: its statistics and the mixed error at t_end.
fn solve_once(problem: &Problem, model: &dyn DaeModel, config: &BdfConfig) -> (Statistics, f64) {
    let solution = runtime::solve(model, 0.0, problem.t_end, &[], config)
        .unwrap_or_else(|e| panic!("{} at rtol {:e}: {e}", problem.name, config.rtol));
    let y_end = solution.y.last().expect("t_end is recorded");
    let error = mixed_error(y_end, &problem.reference, &problem.scale);
    (solution.statistics, error)
}

fn main() {
    let reps: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(21)
        .max(1);
    let problems = [
        robertson(false, false),
        robertson(true, false),
        robertson(false, true),
        robertson(true, true),
        vdpol(),
        hires(),
        chemakzo(),
    ];
    println!(
        "| problem | rtol | solver | steps | nre | nje | nlu | nni | ncfn | netf | error | median us | min us |"
    );
    println!("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    let mut times = vec![0.0; reps];
    for problem in &problems {
        let given = Given::new(problem.model.as_ref());
        for rtol in [1e-4, 1e-6, 1e-8] {
            for variant in &VARIANTS {
                let config = BdfConfig {
                    tolerance_fraction: variant.kappa,
                    calc_ic: variant.calc_ic,
                    stop_time: Some(problem.t_end),
                    ..config_for(problem, rtol)
                };
                // The first run warms the caches and gives the statistics.
                let (stats, error) = solve_once(problem, &given, &config);
                for time in &mut times {
                    let start = Instant::now();
                    let (again, _) = solve_once(problem, &given, &config);
                    *time = start.elapsed().as_secs_f64();
                    assert_eq!(again.steps, stats.steps, "the solver is deterministic");
                }
                times.sort_by(f64::total_cmp);
                let median = if reps % 2 == 1 {
                    times[reps / 2]
                } else {
                    0.5 * (times[reps / 2 - 1] + times[reps / 2])
                };
                println!(
                    "| {} | {rtol:.0e} | {} | {} | {} | {} | {} | {} | {} | {} | {error:.2e} | {:.1} | {:.1} |",
                    problem.name,
                    variant.label,
                    stats.steps,
                    stats.residual_evals + stats.jac_residual_evals,
                    stats.jacobian_evals,
                    stats.lu_factorizations,
                    stats.newton_iters,
                    stats.newton_conv_fails,
                    stats.error_test_fails,
                    1e6 * median,
                    1e6 * times[0],
                );
            }
        }
    }
}
