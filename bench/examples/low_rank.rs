//! Times frms runs of the hand-written model with the dense LU against the low-rank
//! (Sherman–Morrison–Woodbury) solve of G = S + U Wᵀ, undamped for N = 8, 16, 32, 64 and with
//! beam damping η = 1e-4 s for N = 32, 64, at rtol 1e-6: the median wall-clock time per step,
//! steps and LU factorisations, and the ratio LowRank/Dense per step:
//! `cargo run --release -p bench --example low_rank [reps]` (default 5 repetitions).
//! The horizon is [0, 0.5] s up to N = 16 and [0, 0.05] s beyond (undamped runs of N ≥ 32 take
//! seconds per 0.05 s).
use bench::frms::{FrmsHand, FrmsParams};
use bench::measure::{frms_config, run_until};
use bench::timing::{human, median_of};
use runtime::{BdfConfig, LinearSolverKind, Solver, StepOutcome};

fn main() {
    let reps = std::env::args()
        .nth(1)
        .and_then(|arg| arg.parse().ok())
        .unwrap_or(5);
    let cases: [(usize, f64); 6] = [
        (8, 0.0),
        (16, 0.0),
        (32, 0.0),
        (64, 0.0),
        (32, 1e-4),
        (64, 1e-4),
    ];
    println!(
        "| N | η | t_end | LU | steps | nlu | nlu/steps | time/run | time/step | LowRank/Dense per step | dense fallbacks |"
    );
    println!("|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|");
    for (n, eta) in cases {
        let model = FrmsHand::new(
            n,
            FrmsParams {
                eta,
                ..FrmsParams::default()
            },
        );
        let t_end = if n <= 16 { 0.5 } else { 0.05 };
        let mut dense_per_step = None;
        for kind in [LinearSolverKind::Dense, LinearSolverKind::LowRank] {
            let config = BdfConfig {
                linear_solver: kind,
                stop_time: Some(t_end),
                ..frms_config(1e-6)
            };
            let (time, stats) = median_of(reps, || run_until(&model, &config, t_end));
            let per_step = time / stats.steps as u32;
            let fallbacks = dense_fallbacks(&model, &config, t_end);
            let ratio = match dense_per_step {
                None => {
                    dense_per_step = Some(per_step);
                    String::from("1")
                }
                Some(dense) => format!("{:.2}", per_step.as_secs_f64() / dense.as_secs_f64()),
            };
            println!(
                "| {n} | {eta:e} | {t_end} | {kind:?} | {} | {} | {:.3} | {} | {} | {ratio} | {fallbacks} |",
                stats.steps,
                stats.lu_factorizations,
                stats.lu_factorizations as f64 / stats.steps as f64,
                human(time),
                human(per_step),
            );
        }
    }
}

/// The number of factorisations in which the low-rank solver fell back to the dense LU (S or
/// the capacitance matrix singular) over one run.
fn dense_fallbacks(model: &FrmsHand, config: &BdfConfig, t_end: f64) -> usize {
    let mut solver = Solver::new(model, 0.0, config).expect("the frms model sets up");
    while !matches!(
        solver.step(t_end).expect("the frms run succeeds"),
        StepOutcome::StopTime { .. }
    ) {}
    solver.low_rank_dense_fallbacks()
}
