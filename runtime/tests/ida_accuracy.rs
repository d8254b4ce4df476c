//! The target against SUNDIALS IDA: at the accuracy IDA achieves on its published Test
//! Set runs, the default solver needs no more steps and residual evaluations. Same tolerance is
//! not same accuracy (the default holds each step's error to half the tolerances), so the work
//! is compared at IDA's achieved error on our work-precision line
//! (`test_support::work_at_ida_accuracy`). The report (`bench`'s `report`, BENCHMARKS.md) prints the
//! same rows.

use runtime::{BdfConfig, Formula};

/// The comparison's rows, one line per published run.
fn table(summary: &test_support::AtIdaSummary) -> String {
    summary
        .rows
        .iter()
        .map(|(name, row)| {
            format!(
                "{name} rtol {:e}: steps {:.4}, nre {:.4}\n",
                row.rtol,
                row.steps_ratio(),
                row.nre_ratio()
            )
        })
        .collect()
}

#[test]
fn default_needs_less_work_than_ida_at_its_accuracy() {
    let summary = test_support::at_ida_accuracy(&BdfConfig::default());
    let (steps, nre) = (summary.steps_mean, summary.nre_mean);
    let table = table(&summary);
    println!("{table}geometric means: steps {steps:.3}, nre {nre:.3}");
    assert_eq!(
        summary.rows.len(),
        18,
        "IDA publishes 18 runs of these problems"
    );
    assert!(
        steps < 1.0 && nre < 1.0,
        "geometric means of ours/IDA at IDA's accuracy: steps {steps:.3}, nre {nre:.3}\n{table}"
    );
    assert!(
        summary.fewer_steps >= 14,
        "no more steps than IDA on only {} of 18 runs\n{table}",
        summary.fewer_steps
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
    let summary = test_support::at_ida_accuracy(&settings);
    let (steps, nre) = (summary.steps_mean, summary.nre_mean);
    let table = table(&summary);
    println!(
        "{table}geometric means: steps {steps:.3}, nre {nre:.3}; no more steps on {}",
        summary.fewer_steps
    );
    assert!(
        (0.9..1.1).contains(&steps) && (0.9..1.1).contains(&nre),
        "BDF, kappa 1 at IDA's accuracy: steps {steps:.3}, nre {nre:.3}\n{table}"
    );
}
