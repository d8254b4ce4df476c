//! Times the generated frms models with the dense LU against the low-rank solve of the split
//! the compiler emits (`codegen/src/low_rank.rs`), undamped, rtol 1e-6, over [0, 0.5] s, from
//! the hand-written model's consistent y′(0): steps, LUs and the median time per step of five
//! runs. N = 16, 32, 64 need the feature:
//! `cargo run --release -p bench --features large-modes --example gen_low_rank`.
use bench::frms::FrmsHand;
use bench::measure::{Started, frms_config, generated_frms, run_until};
use bench::timing::{human, median_of};
use runtime::{BdfConfig, LinearSolverKind};

fn main() {
    println!("| N | split rank | LU | steps | nlu | time/step | LowRank/Dense per step |");
    println!("|---:|---:|---|---:|---:|---:|---:|");
    for n in [8, 16, 32, 64] {
        let hand = FrmsHand::with_modes(n);
        let Some(generated) = generated_frms(n) else {
            continue;
        };
        let started = Started::from(generated.as_ref(), &hand);
        let rank = generated
            .jacobian()
            .and_then(|jacobian| jacobian.low_rank())
            .map_or(0, |split| split.split().rank);
        let mut dense_per_step = None;
        for kind in [LinearSolverKind::Dense, LinearSolverKind::LowRank] {
            let config = BdfConfig {
                linear_solver: kind,
                max_steps: 50_000_000,
                ..frms_config(1e-6)
            };
            let (time, stats) = median_of(5, || run_until(&started, &config, 0.5));
            let per_step = time / stats.steps.max(1) as u32;
            let ratio = dense_per_step.map_or(1.0, |d: std::time::Duration| {
                per_step.as_secs_f64() / d.as_secs_f64()
            });
            dense_per_step.get_or_insert(per_step);
            println!(
                "| {n} | {rank} | {kind:?} | {} | {} | {} | {ratio:.2} |",
                stats.steps,
                stats.lu_factorizations,
                human(per_step)
            );
        }
    }
}
