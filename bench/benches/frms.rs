//! Criterion benchmarks of the frms model: whole runs at two tolerances, runs against the mode
//! count, single residual, Jacobian and one-pass residual-and-Jacobian calls (hand-written
//! against interpreted and generated code), the compiler, and a parallel parameter sweep. `cargo bench -p bench`; the
//! summary tables of BENCHMARKS.md come from `cargo run --release -p bench --features
//! large-modes --bin report`.

use std::hint::black_box;
use std::time::Duration;

use bench::frms::{FrmsHand, FrmsParams};
use bench::measure::{self, compile_frms, frms_config, frms_source, sample_point};
use criterion::{Criterion, criterion_group, criterion_main};
use models::interpreted::InterpretedModel;
use rayon::prelude::*;
use runtime::DaeModel;

fn runs(c: &mut Criterion) {
    let mut group = c.benchmark_group("frms_m2_run");
    let hand = FrmsHand::with_modes(2);
    let omega = 3;
    for rtol in [1e-6, 1e-8] {
        let config = frms_config(rtol);
        let run = measure::run(&hand, &config, omega);
        println!("frms_m2 hand rtol {rtol:e}:\n{}", run.stats);
        group.bench_function(format!("hand/{rtol:e}"), |b| {
            b.iter(|| measure::run(black_box(&hand), &config, omega))
        });
    }
    let interpreted = InterpretedModel::new(&compile_frms(&frms_source(), 2));
    let interpreted = measure::Started::from(&interpreted, &hand);
    let config = frms_config(1e-6);
    group.bench_function("interpreted/1e-6", |b| {
        b.iter(|| measure::run(black_box(&interpreted), &config, omega))
    });
    let generated = measure::generated_frms(2).expect("frms_m2 is built in");
    let generated = measure::Started::from(generated.as_ref(), &hand);
    for rtol in [1e-6, 1e-8] {
        let config = frms_config(rtol);
        group.bench_function(format!("generated/{rtol:e}"), |b| {
            b.iter(|| measure::run(black_box(&generated), &config, omega))
        });
    }
    group.finish();
}

fn modes(c: &mut Criterion) {
    let mut group = c.benchmark_group("frms_modes");
    for n in [1, 2, 4, 8, 16, 32, 64] {
        let hand = FrmsHand::with_modes(n);
        let t_end = measure::scaling_horizon(n);
        let config = runtime::BdfConfig {
            stop_time: Some(t_end),
            max_steps: 10_000_000,
            ..frms_config(1e-6)
        };
        group.bench_function(format!("hand/N={n}/t_end={t_end}"), |b| {
            b.iter(|| measure::run_until(black_box(&hand), &config, t_end))
        });
    }
    group.finish();
}

fn calls(c: &mut Criterion) {
    let mut group = c.benchmark_group("frms_calls");
    let source = frms_source();
    for n in [2, 8, 32] {
        let hand = FrmsHand::with_modes(n);
        let interpreted = InterpretedModel::new(&compile_frms(&source, n));
        let generated = measure::generated_frms(n);
        let (t, y, yp) = sample_point(&hand);
        let dim = hand.info().n_states();
        let mut out = vec![0.0; dim];
        let mut models: Vec<(&str, &dyn DaeModel)> =
            vec![("hand", &hand), ("interpreted", &interpreted)];
        // Generated code exists for frms_m1 … frms_m6 (models), frms_m8 (bench) and, with the
        // feature `large-modes`, frms_m16 … frms_m64.
        if let Some(g) = &generated {
            models.push(("generated", g.as_ref()));
        }
        for (name, model) in models {
            group.bench_function(format!("residual/{name}/N={n}"), |b| {
                b.iter(|| model.residual(black_box(t), black_box(&y), &yp, &mut out))
            });
            let jacobian = model.jacobian().expect("an analytic Jacobian");
            let mut values = vec![0.0; jacobian.pattern().nnz()];
            group.bench_function(format!("jacobian/{name}/N={n}"), |b| {
                b.iter(|| jacobian.values(black_box(t), black_box(&y), &yp, 1e3, &mut values))
            });
            // What the solver calls when it forms G: one pass for the generated code, the
            // residual and then G for the others.
            group.bench_function(format!("residual_and_jacobian/{name}/N={n}"), |b| {
                b.iter(|| {
                    jacobian.residual_and_values(
                        black_box(t),
                        black_box(&y),
                        &yp,
                        1e3,
                        &mut out,
                        &mut values,
                    )
                })
            });
        }
    }
    group.finish();
}

fn compiler(c: &mut Criterion) {
    let mut group = c.benchmark_group("compiler");
    let source = frms_source();
    for n in [1, 4, 16, 64] {
        group.bench_function(format!("compile/N={n}"), |b| {
            b.iter(|| compile_frms(black_box(&source), n))
        });
    }
    group.finish();
}

fn sweep(c: &mut Criterion) {
    let mut group = c.benchmark_group("sweep");
    let frequencies: Vec<f64> = (0..8).map(|i| 20.0 + 30.0 * f64::from(i) / 7.0).collect();
    let config = frms_config(1e-6);
    let one = |f: f64| {
        let model = FrmsHand::new(
            2,
            FrmsParams {
                f,
                ..FrmsParams::default()
            },
        );
        measure::run(&model, &config, 3).peak_omega
    };
    group.bench_function("sequential/8", |b| {
        b.iter(|| frequencies.iter().map(|&f| one(f)).collect::<Vec<_>>())
    });
    group.bench_function("rayon/8", |b| {
        b.iter(|| frequencies.par_iter().map(|&f| one(f)).collect::<Vec<_>>())
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    targets = runs, modes, calls, compiler, sweep
}
criterion_main!(benches);
