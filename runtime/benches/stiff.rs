//! Wall-clock benchmark of the standard stiff problems (the same models and tolerances as the
//! accuracy tests). Run with `cargo bench -p runtime --bench stiff`; it prints each problem's
//! work counters once — with the defaults (NDF, `tolerance_fraction` 0.5), with IDA's formulas
//! and setting (BDF, 1), and SUNDIALS IDA's published counts beside them — and lets criterion time the default solves
//! with a small sample count.

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use runtime::{BdfConfig, Formula};

fn bench_stiff(c: &mut Criterion) {
    let problems = common::test_set();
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
                    ..common::config_for(problem, rtol)
                };
                let (stats, error) = common::run(problem, &config);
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
    work_precision(&problems);
    let mut group = c.benchmark_group("stiff");
    for problem in &problems {
        for rtol in [1e-4, 1e-8] {
            group.bench_function(format!("{}/{rtol:e}", problem.name), |b| {
                let config = common::config_for(problem, rtol);
                b.iter(|| common::run(black_box(problem), black_box(&config)))
            });
        }
    }
    group.finish();
}

/// Work at equal accuracy: our runs at rtol = 10^-3, 10^-3.25, …, 10^-9.5 give a work-precision
/// line log(work) = a + b log(error) (least squares; the points scatter by ±20 % about it
/// because the global error is not a smooth function of the tolerance); evaluated at each of
/// IDA's published achieved errors, it gives our steps and residual evaluations for IDA's
/// accuracy.
fn work_precision(problems: &[common::Problem]) {
    println!();
    println!(
        "| problem | IDA rtol | IDA error | IDA steps | ours at that error | ratio | IDA nre | ours | ratio |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for problem in problems {
        let Some(ida) = problem.ida else { continue };
        let mut points = Vec::new();
        for quarter in 12..=38 {
            let rtol = 10f64.powf(-f64::from(quarter) / 4.0);
            let (stats, error) = common::run(problem, &common::config_for(problem, rtol));
            let nre = stats.residual_evals + stats.jac_residual_evals;
            points.push((error.ln(), (stats.steps as f64).ln(), (nre as f64).ln()));
        }
        let steps_line = fit(points.iter().map(|p| (p.0, p.1)));
        let nre_line = fit(points.iter().map(|p| (p.0, p.2)));
        for ((steps, nre, .., error), rtol) in ida.iter().zip([1e-4, 1e-6, 1e-8]) {
            let ours_steps = (steps_line.0 + steps_line.1 * error.ln()).exp();
            let ours_nre = (nre_line.0 + nre_line.1 * error.ln()).exp();
            println!(
                "| {} | {rtol:e} | {error:.2e} | {steps} | {ours_steps:.0} | {:.2} | {nre} | {ours_nre:.0} | {:.2} |",
                problem.name,
                ours_steps / *steps as f64,
                ours_nre / *nre as f64
            );
        }
    }
}

/// The least-squares line y = a + b x through the points, as (a, b).
fn fit(points: impl Iterator<Item = (f64, f64)> + Clone) -> (f64, f64) {
    let n = points.clone().count() as f64;
    let (sx, sy, sxx, sxy) = points.fold((0.0, 0.0, 0.0, 0.0), |(sx, sy, sxx, sxy), (x, y)| {
        (sx + x, sy + y, sxx + x * x, sxy + x * y)
    });
    let b = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    ((sy - b * sx) / n, b)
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
