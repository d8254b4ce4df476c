//! Why the default `tolerance_fraction` is 0.5 and not IDA's 1: the same 21 Test Set runs
//! with κ = 1 and κ = 0.5, their worst global error relative to rtol and their work.
//!
//! With κ = 1 the solver is IDA's controller (it takes IDA's step counts on the published runs,
//! in total to within a few per cent), and so it inherits IDA's global errors of up to 13× rtol;
//! κ = 0.5 holds every run within 10× rtol. Run with `--nocapture` to see the table that
//! `BdfConfig::tolerance_fraction`'s documentation quotes.

mod common;

use common::{Problem, config_for, run, test_set};
use runtime::BdfConfig;

/// One κ over every problem and tolerance.
struct Sweep {
    /// The largest error/rtol.
    worst: f64,
    /// Steps and residual evaluations summed over the runs.
    steps: usize,
    nre: usize,
    /// Per run: problem, rtol, steps.
    runs: Vec<(String, f64, usize)>,
}

fn sweep(problems: &[Problem], kappa: f64) -> Sweep {
    let mut worst: f64 = 0.0;
    let (mut steps, mut nre) = (0, 0);
    let mut runs = Vec::new();
    for problem in problems {
        for rtol in [1e-4, 1e-6, 1e-8] {
            let config = BdfConfig {
                tolerance_fraction: kappa,
                ..config_for(problem, rtol)
            };
            let (stats, error) = run(problem, &config);
            worst = worst.max(error / rtol);
            steps += stats.steps;
            nre += stats.residual_evals + stats.jac_residual_evals;
            runs.push((problem.name.to_string(), rtol, stats.steps));
        }
    }
    Sweep {
        worst,
        steps,
        nre,
        runs,
    }
}

#[test]
fn half_the_tolerance_keeps_every_global_error_within_ten_rtol_and_one_is_ida() {
    let problems = test_set();
    let Sweep {
        worst: worst_ida,
        steps: steps_ida,
        nre: nre_ida,
        runs: runs_ida,
    } = sweep(&problems, 1.0);
    let Sweep {
        worst: worst_half,
        steps: steps_half,
        nre: nre_half,
        ..
    } = sweep(&problems, 0.5);
    println!(
        "kappa 1:   worst error/rtol {worst_ida:.2}, steps {steps_ida}, nre {nre_ida}\n\
         kappa 0.5: worst error/rtol {worst_half:.2}, steps {steps_half}, nre {nre_half} \
         ({:+.1} % steps, {:+.1} % nre)",
        100.0 * (steps_half as f64 / steps_ida as f64 - 1.0),
        100.0 * (nre_half as f64 / nre_ida as f64 - 1.0),
    );
    // κ = 1 is IDA's controller: its step counts on the published runs are IDA's, in total to
    // within 5 %. A single run may differ by up to a quarter: at tight tolerances the step
    // sequence is sensitive to rounding (Robertson at rtol 1e-8 moves from 1098 to 1430 steps
    // when the triangular solves round differently; IDA's own count is 1205).
    let (mut ours_total, mut ida_total) = (0, 0);
    for (problem, runs) in problems.iter().zip(runs_ida.chunks(3)) {
        let Some(ida) = problem.ida else { continue };
        for (published, (name, rtol, steps)) in ida.iter().zip(runs) {
            let ratio = *steps as f64 / published.0 as f64;
            println!(
                "{name} at {rtol:e}: {steps} steps with kappa 1, IDA {}",
                published.0
            );
            assert!(
                (0.8..=1.25).contains(&ratio),
                "{name} at {rtol:e}: {steps} steps with kappa 1 against IDA's {}",
                published.0
            );
            ours_total += steps;
            ida_total += published.0;
        }
    }
    let total_ratio = ours_total as f64 / ida_total as f64;
    println!("kappa 1 against IDA, all published runs: {ours_total} / {ida_total} steps");
    assert!(
        (0.95..=1.05).contains(&total_ratio),
        "{ours_total} steps with kappa 1 against IDA's {ida_total}"
    );
    assert!(worst_ida > 10.0, "kappa 1 worst error/rtol {worst_ida}");
    assert!(
        worst_half <= 10.0,
        "kappa 0.5 worst error/rtol {worst_half}"
    );
}
