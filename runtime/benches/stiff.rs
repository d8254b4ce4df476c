//! Wall-clock benchmark of the standard stiff problems (the same models and tolerances as the
//! accuracy tests). Run with `cargo bench -p runtime --bench stiff`; it prints each problem's
//! work counters once and lets criterion time the solves with a small sample count.

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};

fn bench_stiff(c: &mut Criterion) {
    let problems = [
        common::robertson(false, false),
        common::robertson(true, false),
        common::robertson(false, true),
        common::robertson(true, true),
        common::vdpol(),
        common::hires(),
        common::chemakzo(),
    ];
    println!("| problem | rtol | steps | nre | nje | nlu | netf | error |");
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    for problem in &problems {
        for rtol in [1e-4, 1e-6, 1e-8] {
            let (stats, error) = common::run(problem, rtol);
            println!(
                "| {} | {rtol:e} | {} | {} | {} | {} | {} | {error:.2e} |",
                problem.name,
                stats.steps,
                stats.residual_evals + stats.jac_residual_evals,
                stats.jacobian_evals,
                stats.lu_factorizations,
                stats.error_test_fails
            );
        }
    }
    let mut group = c.benchmark_group("stiff");
    for problem in &problems {
        for rtol in [1e-4, 1e-8] {
            group.bench_function(format!("{}/{rtol:e}", problem.name), |b| {
                b.iter(|| common::run(black_box(problem), black_box(rtol)))
            });
        }
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    targets = bench_stiff
}
criterion_main!(benches);
