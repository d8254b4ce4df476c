//! Wall-clock benchmark of the standard stiff problems (the same models and tolerances as the
//! accuracy tests). Run with `cargo bench -p runtime --bench stiff`; it prints each problem's
//! work counters once — with the defaults (NDF, `tolerance_fraction` 0.5), with IDA's formulas
//! and setting (BDF, 1), and SUNDIALS IDA's published counts beside them — and lets criterion time the default solves
//! with a small sample count.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use runtime::{BdfConfig, Formula};

fn bench_stiff(c: &mut Criterion) {
    let problems = test_support::test_set();
    println!("| problem | rtol | solver | steps | nre | nje | nlu | netf | error | error/rtol |");
    println!("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|");
    for problem in &problems {
        for (pos, rtol) in [1e-4, 1e-6, 1e-8].into_iter().enumerate() {
            for (label, formula, kappa) in [
                ("ours", Formula::Ndf, 0.5),
                ("ours, BDF κ = 1", Formula::Bdf, 1.0),
            ] {
                let config = BdfConfig {
                    formula,
                    tolerance_fraction: kappa,
                    ..test_support::config_for(problem, rtol)
                };
                let (stats, error) = test_support::run(problem, &config);
                println!(
                    "| {} | {rtol:e} | {label} | {} | {} | {} | {} | {} | {error:.2e} | {:.2} |",
                    problem.name,
                    stats.steps,
                    stats.residual_evals + stats.jac_residual_evals,
                    stats.jacobian_evals,
                    stats.lu_factorizations,
                    stats.error_test_fails,
                    error / rtol
                );
            }
            if let Some(ida) = problem.ida {
                let (steps, nre, nje, nlu, netf, error) = ida[pos];
                println!(
                    "| {} | {rtol:e} | IDA | {steps} | {nre} | {nje} | {nlu} | {netf} | {error:.2e} | {:.2} |",
                    problem.name,
                    error / rtol
                );
            }
        }
    }
    work_precision();
    let mut group = c.benchmark_group("stiff");
    for problem in &problems {
        for rtol in [1e-4, 1e-8] {
            group.bench_function(format!("{}/{rtol:e}", problem.name), |b| {
                let config = test_support::config_for(problem, rtol);
                b.iter(|| test_support::run(black_box(problem), black_box(&config)))
            });
        }
    }
    group.finish();
}

/// Work at equal accuracy (`test_support::work_at_ida_accuracy`), a row per published IDA run.
fn work_precision() {
    println!();
    println!(
        "| problem | IDA rtol | IDA error | IDA steps | ours at that error | ratio | IDA nre | ours | ratio |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for (name, row) in test_support::at_ida_accuracy(&BdfConfig::default()).rows {
        println!(
            "| {name} | {:e} | {:.2e} | {} | {:.0} | {:.2} | {} | {:.0} | {:.2} |",
            row.rtol,
            row.ida_error,
            row.ida_steps,
            row.steps,
            row.steps_ratio(),
            row.ida_nre,
            row.nre,
            row.nre_ratio()
        );
    }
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
