//! Why the default `tolerance_fraction` is 0.5 and not IDA's 1: the same 21 Test Set runs
//! with κ = 1 and κ = 0.5, their worst global error relative to rtol and their work.
//!
//! With κ = 1 and the plain BDF the solver is IDA's controller (it takes IDA's step counts on
//! the published runs, in total to within a few per cent), and so it inherits IDA's global
//! errors of up to 13× rtol; κ = 0.5 holds every run within 10× rtol, with either formula. Run
//! with `--nocapture` to see the table that `BdfConfig::tolerance_fraction`'s documentation
//! quotes.

use runtime::{BdfConfig, Formula};
use test_support::{Problem, config_for, run, test_set};

/// One κ over every problem and tolerance.
struct Sweep {
    /// The largest error/rtol.
    worst: f64,
    /// The geometric mean of error/rtol.
    typical: f64,
    /// Steps and residual evaluations summed over the runs.
    steps: usize,
    nre: usize,
    /// Per run: problem, rtol, steps.
    runs: Vec<(String, f64, usize)>,
}

fn sweep(problems: &[Problem], kappa: f64, formula: Formula) -> Sweep {
    let mut worst: f64 = 0.0;
    let (mut steps, mut nre) = (0, 0);
    let mut runs = Vec::new();
    let mut log_sum = 0.0;
    for problem in problems {
        for rtol in [1e-4, 1e-6, 1e-8] {
            let config = BdfConfig {
                tolerance_fraction: kappa,
                formula,
                ..config_for(problem, rtol)
            };
            let (stats, error) = run(problem, &config);
            worst = worst.max(error / rtol);
            log_sum += (error / rtol).ln();
            steps += stats.steps;
            nre += stats.residual_evals + stats.jac_residual_evals;
            runs.push((problem.name.to_string(), rtol, stats.steps));
        }
    }
    Sweep {
        worst,
        typical: (log_sum / runs.len() as f64).exp(),
        steps,
        nre,
        runs,
    }
}

#[test]
fn half_the_tolerance_keeps_every_global_error_within_ten_rtol_and_bdf_at_one_is_ida() {
    let problems = test_set();
    let mut worst_half = 0.0_f64;
    let mut runs_ida = Vec::new();
    let mut worst_ida = 0.0;
    for formula in [Formula::Bdf, Formula::Ndf] {
        let one = sweep(&problems, 1.0, formula);
        let half = sweep(&problems, 0.5, formula);
        println!(
            "{formula:?}, kappa 1:   error/rtol worst {:.2}, typical {:.2}, steps {}, nre {}\n\
             {formula:?}, kappa 0.5: error/rtol worst {:.2}, typical {:.2}, steps {}, nre {} \
             ({:+.1} % steps, {:+.1} % nre)",
            one.worst,
            one.typical,
            one.steps,
            one.nre,
            half.worst,
            half.typical,
            half.steps,
            half.nre,
            100.0 * (half.steps as f64 / one.steps as f64 - 1.0),
            100.0 * (half.nre as f64 / one.nre as f64 - 1.0),
        );
        worst_half = worst_half.max(half.worst);
        if formula == Formula::Bdf {
            worst_ida = one.worst;
            runs_ida = one.runs;
        }
    }
    // κ = 1 with the plain BDF is IDA's controller: its step counts on the published runs are IDA's, in total to
    // within 5 %. A single run may differ by up to a quarter: at tight tolerances the step
    // sequence is sensitive to rounding (Robertson at rtol 1e-8 moves from 1098 to 1430 steps
    // when the triangular solves round differently; IDA's own count is 1205).
    let (mut ours_total, mut ida_total) = (0, 0);
    for (problem, runs) in problems.iter().zip(runs_ida.chunks(3)) {
        let Some(ida) = problem.ida else { continue };
        for (published, (name, rtol, steps)) in ida.iter().zip(runs) {
            let ratio = *steps as f64 / published.0 as f64;
            println!(
                "{name} at {rtol:e}: {steps} steps with BDF and kappa 1, IDA {}",
                published.0
            );
            assert!(
                (0.8..=1.25).contains(&ratio),
                "{name} at {rtol:e}: {steps} steps with BDF and kappa 1 against IDA's {}",
                published.0
            );
            ours_total += steps;
            ida_total += published.0;
        }
    }
    let total_ratio = ours_total as f64 / ida_total as f64;
    println!("BDF, kappa 1 against IDA, all published runs: {ours_total} / {ida_total} steps");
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
