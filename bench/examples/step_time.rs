//! Times whole frms runs of the hand-written model (rtol 1e-6, dense and sparse LU) at N = 2
//! and N = 8 and prints the median wall-clock time per run and per step, for comparing the
//! runtime's linear solves before and after a change in one session:
//! `cargo run --release -p bench --example step_time [reps]` (default 21 repetitions).
use bench::frms::FrmsHand;
use bench::measure::{frms_config, run};
use bench::timing::{human, median_of};
use runtime::{BdfConfig, LinearSolverKind};

fn main() {
    let reps = std::env::args()
        .nth(1)
        .and_then(|arg| arg.parse().ok())
        .unwrap_or(21);
    println!("| N | LU | steps | nlu | time/run | time/step |");
    println!("|---:|---|---:|---:|---:|---:|");
    for n in [2, 8] {
        let model = FrmsHand::with_modes(n);
        for kind in [LinearSolverKind::Dense, LinearSolverKind::Sparse] {
            let config = BdfConfig {
                linear_solver: kind,
                ..frms_config(1e-6)
            };
            let (time, result) = median_of(reps, || run(&model, &config, model.omega_index()));
            let steps = result.stats.steps;
            println!(
                "| {n} | {kind:?} | {steps} | {} | {} | {} |",
                result.stats.lu_factorizations,
                human(time),
                human(time / steps as u32),
            );
        }
    }
}
