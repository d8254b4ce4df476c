//! The target against SUNDIALS IDA: at the accuracy IDA achieves on its published Test
//! Set runs, the default solver needs no more steps and residual evaluations. Same tolerance is
//! not same accuracy (the default holds each step's error to half the tolerances), so the work
//! is compared at IDA's achieved error on our work-precision line
//! (`common::work_at_ida_accuracy`). The report (`bench`'s `report`, BENCHMARKS.md) prints the
//! same rows.

mod common;

use runtime::{BdfConfig, Formula};

/// Ours/IDA at IDA's accuracy per published run, with the geometric means of steps and nre and
/// the number of runs with no more steps, as (table, steps mean, nre mean, runs, fewer).
fn compare(settings: &BdfConfig) -> (String, f64, f64, usize, usize) {
    let (mut runs, mut fewer_steps) = (0, 0);
    let (mut log_steps, mut log_nre) = (0.0_f64, 0.0_f64);
    let mut table = String::new();
    for problem in common::test_set() {
        for row in common::work_at_ida_accuracy(&problem, settings) {
            let steps = row.steps / row.ida_steps as f64;
            let nre = row.nre / row.ida_nre as f64;
            table.push_str(&format!(
                "{} rtol {:e}: steps {steps:.4}, nre {nre:.4}\n",
                problem.name, row.rtol
            ));
            runs += 1;
            fewer_steps += usize::from(steps <= 1.0);
            log_steps += steps.ln();
            log_nre += nre.ln();
        }
    }
    let n = f64::from(u32::try_from(runs).expect("a few runs"));
    let (steps, nre) = ((log_steps / n).exp(), (log_nre / n).exp());
    (table, steps, nre, runs, fewer_steps)
}

#[test]
fn default_needs_less_work_than_ida_at_its_accuracy() {
    let (table, steps, nre, runs, fewer_steps) = compare(&BdfConfig::default());
    println!("{table}geometric means: steps {steps:.3}, nre {nre:.3}");
    assert_eq!(runs, 18, "IDA publishes 18 runs of these problems");
    assert!(
        steps < 1.0 && nre < 1.0,
        "geometric means of ours/IDA at IDA's accuracy: steps {steps:.3}, nre {nre:.3}\n{table}"
    );
    assert!(
        fewer_steps >= 14,
        "no more steps than IDA on only {fewer_steps} of 18 runs\n{table}"
    );
}

/// The same comparison with IDA's own formulas and setting (BDF, κ = 1) is on par: the NDF is
/// what makes the default need less (`--nocapture` prints the rows).
#[test]
fn bdf_with_idas_setting_is_on_par_with_ida_at_its_accuracy() {
    let settings = BdfConfig {
        formula: Formula::Bdf,
        tolerance_fraction: 1.0,
        ..BdfConfig::default()
    };
    let (table, steps, nre, _, fewer_steps) = compare(&settings);
    println!(
        "{table}geometric means: steps {steps:.3}, nre {nre:.3}; no more steps on {fewer_steps}"
    );
    assert!(
        (0.9..1.1).contains(&steps) && (0.9..1.1).contains(&nre),
        "BDF, kappa 1 at IDA's accuracy: steps {steps:.3}, nre {nre:.3}\n{table}"
    );
}
