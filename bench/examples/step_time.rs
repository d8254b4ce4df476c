//! Times whole frms runs of the hand-written model (rtol 1e-6, dense and sparse LU) at N = 2
//! and N = 8 and prints the median wall-clock time per run and per step, for comparing the
//! runtime's linear solves before and after a change in one session:
//! `cargo run --release -p bench --example step_time [reps [N [dense|sparse]]]` (default 21
//! repetitions of all four cases; the optional N and LU kind restrict it to one case, e.g. to
//! count instructions with `valgrind --tool=callgrind`, which does not depend on the load of a
//! shared machine as wall-clock time does).
use bench::frms::FrmsHand;
use bench::measure::{frms_config, run};
use bench::timing::{human, median_of};
use runtime::{BdfConfig, LinearSolverKind};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let reps = args.first().and_then(|arg| arg.parse().ok()).unwrap_or(21);
    let modes: Vec<usize> = match args.get(1).and_then(|arg| arg.parse().ok()) {
        Some(n) => vec![n],
        None => vec![2, 8],
    };
    let kinds: Vec<LinearSolverKind> = match args.get(2).map(String::as_str) {
        Some("dense") => vec![LinearSolverKind::Dense],
        Some("sparse") => vec![LinearSolverKind::Sparse],
        _ => vec![LinearSolverKind::Dense, LinearSolverKind::Sparse],
    };
    println!("| N | LU | steps | nlu | time/run | time/step |");
    println!("|---:|---|---:|---:|---:|---:|");
    for &n in &modes {
        let model = FrmsHand::with_modes(n);
        for &kind in &kinds {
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
