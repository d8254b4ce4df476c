//! `models::sweep::run_sweep` on the hand-written lag: the grid's rows, recorded failures, and
//! an interrupted sweep that resumes from its journal without recomputing finished cases.

#[path = "harness/mod.rs"]
mod common;

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use common::{Lag, TestDir};
use models::run::RunSettings;
use models::sweep::{CaseRecord, CaseStatus, SweepControl, SweepError, SweepSpec, run_sweep};
use runtime::DaeModel;

fn spec(vary: &[&str]) -> SweepSpec {
    SweepSpec {
        vary: vary
            .iter()
            .map(|v| v.parse().expect("a valid --vary"))
            .collect(),
        metric: Some("y".to_string()),
        target: None,
        band: 0.02,
        settings: RunSettings {
            model_name: "lag".to_string(),
            t_end: 1.0,
            rtol: 1e-8,
            atol: 1e-10,
            every: 1e-3,
            ..RunSettings::default()
        },
        model_digest: models::sweep::source_digest("the lag test model", None),
    }
}

fn make_lag() -> Result<Box<dyn DaeModel + Send>, String> {
    Ok(Box::new(Lag::default()))
}

#[test]
fn a_two_by_two_grid_gives_four_measured_rows() {
    let dir = TestDir::new("sweep-grid");
    let out = dir.path().join("grid.csv");
    let spec = spec(&["tau=0.05,0.1", "K=1,2"]);
    let outcome =
        run_sweep(&make_lag, &spec, &out, SweepControl::default()).expect("the sweep runs");
    assert!(outcome.complete);
    assert_eq!(
        (outcome.total, outcome.computed, outcome.resumed),
        (4, 4, 0)
    );

    let mut reader = csv::Reader::from_path(&out).expect("the table exists");
    let header: Vec<String> = reader
        .headers()
        .expect("a header")
        .iter()
        .map(String::from)
        .collect();
    assert_eq!(&header[..4], ["case", "tau", "K", "status"]);
    let rows: Vec<csv::StringRecord> = reader.records().map(|r| r.expect("a row")).collect();
    assert_eq!(rows.len(), 4);
    let expected = [(0.05, 1.0), (0.05, 2.0), (0.1, 1.0), (0.1, 2.0)];
    let col = |name: &str| header.iter().position(|h| h == name).expect(name);
    for (row, (tau, gain)) in rows.iter().zip(expected) {
        assert_eq!(row[1].parse::<f64>().expect("tau"), tau);
        assert_eq!(row[2].parse::<f64>().expect("K"), gain);
        assert_eq!(&row[3], "ok");
        // The lag rises monotonically: its peak is its final value K(1 − e^{−1/τ}) and the
        // overshoot against the final value is zero.
        let exact_final = gain * (1.0 - (-1.0 / tau).exp());
        let final_value: f64 = row[col("final_value")].parse().expect("a final value");
        assert!(
            (final_value - exact_final).abs() < 1e-6,
            "{final_value} vs {exact_final}"
        );
        let peak: f64 = row[col("peak")].parse().expect("a peak");
        assert!((peak - exact_final).abs() < 1e-6);
        let overshoot: f64 = row[col("overshoot_percent")].parse().expect("an overshoot");
        assert!(overshoot.abs() < 1e-4);
        // Settling into ±2 % of the final value: K(1 − e^{−t/τ}) = 0.98·final, t ≈ τ ln 50.
        let settling: f64 = row[col("settling_time")].parse().expect("a settling time");
        let exact_settling = -tau * (1.0 - 0.98 * (1.0 - (-1.0 / tau).exp())).ln();
        assert!(
            (settling - exact_settling).abs() < 2e-3,
            "{settling} vs {exact_settling}"
        );
        assert!(row[col("steps")].parse::<usize>().expect("steps") > 0);
        assert_eq!(&row[col("error")], "");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(outcome.json).expect("the JSON exists"))
            .expect("the JSON parses");
    assert_eq!(json["cases"].as_array().expect("cases").len(), 4);
    assert_eq!(json["metric"], "y");
}

#[test]
fn a_failing_case_is_recorded_and_the_sweep_goes_on() {
    let dir = TestDir::new("sweep-fail");
    let out = dir.path().join("fail.csv");
    let spec = spec(&["fail=0,1", "K=1,2"]);
    let outcome =
        run_sweep(&make_lag, &spec, &out, SweepControl::default()).expect("the sweep runs");
    assert!(outcome.complete);
    let status: Vec<CaseStatus> = outcome.records.iter().map(|r| r.status).collect();
    assert_eq!(
        status,
        [
            CaseStatus::Ok,
            CaseStatus::Ok,
            CaseStatus::Failed,
            CaseStatus::Failed
        ]
    );
    let error = outcome.records[2]
        .error
        .as_deref()
        .expect("an error message");
    assert!(error.starts_with("simulation of `lag` failed"), "{error}");
    assert!(error.contains("`lag equation`"), "{error}");
    let table = std::fs::read_to_string(&out).expect("the table exists");
    assert_eq!(table.lines().filter(|l| l.contains(",failed,")).count(), 2);
}

#[test]
fn an_interrupted_sweep_resumes_without_recomputing() {
    let dir = TestDir::new("sweep-resume");
    let out = dir.path().join("resume.csv");
    let spec = spec(&["tau=0.05,0.1", "K=1,2"]);
    let constructions = AtomicUsize::new(0);
    let counting = || {
        constructions.fetch_add(1, Ordering::SeqCst);
        make_lag()
    };

    // One worker, and a cancellation after the second finished case: exactly two cases are
    // journaled, the other two are never started.
    let cancel = AtomicBool::new(false);
    let finished = AtomicUsize::new(0);
    let on_case = |_: &CaseRecord| {
        if finished.fetch_add(1, Ordering::SeqCst) + 1 == 2 {
            cancel.store(true, Ordering::SeqCst);
        }
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a pool");
    let control = SweepControl {
        cancel: Some(&cancel),
        on_case: Some(&on_case),
        ..SweepControl::default()
    };
    let first = pool
        .install(|| run_sweep(&counting, &spec, &out, control))
        .expect("the sweep runs");
    assert!(!first.complete);
    assert_eq!(first.computed, 2);
    assert_eq!(
        first.records.iter().map(|r| r.case).collect::<Vec<_>>(),
        [0, 1]
    );
    assert!(!out.exists(), "no table is written for an unfinished sweep");
    let journal = std::fs::read_to_string(&first.journal).expect("the journal exists");
    assert_eq!(
        journal.lines().count(),
        3,
        "a header and two cases:\n{journal}"
    );

    // The resume runs the two missing cases only (one probe plus two models).
    constructions.store(0, Ordering::SeqCst);
    let second = run_sweep(&counting, &spec, &out, SweepControl::default()).expect("the resume");
    assert!(second.complete);
    assert_eq!((second.resumed, second.computed), (2, 2));
    assert_eq!(constructions.load(Ordering::SeqCst), 3);
    assert_eq!(
        second.records.iter().map(|r| r.case).collect::<Vec<_>>(),
        [0, 1, 2, 3]
    );
    // The resumed cases are the journal's records, unchanged.
    assert_eq!(second.records[..2], first.records[..]);
    let table = std::fs::read_to_string(&out).expect("the table exists");
    assert_eq!(table.lines().count(), 5);

    // A third run has nothing left to compute.
    constructions.store(0, Ordering::SeqCst);
    let third = run_sweep(&counting, &spec, &out, SweepControl::default()).expect("a no-op");
    assert_eq!((third.resumed, third.computed), (4, 0));
    assert_eq!(constructions.load(Ordering::SeqCst), 1);
}

#[test]
fn a_journal_of_other_arguments_is_refused_and_a_cut_line_is_dropped() {
    let dir = TestDir::new("sweep-foreign");
    let out = dir.path().join("s.csv");
    let spec_a = spec(&["tau=0.05,0.1"]);
    let first = run_sweep(&make_lag, &spec_a, &out, SweepControl::default()).expect("runs");
    // A process killed while writing leaves half a line: it is dropped and recomputed.
    let journal = first.journal.clone();
    let text = std::fs::read_to_string(&journal).expect("journal");
    let mut lines: Vec<&str> = text.lines().collect();
    let last = lines.pop().expect("a case line");
    let cut = format!("{}\n{}", lines.join("\n"), &last[..last.len() / 2]);
    std::fs::write(&journal, cut).expect("rewrite");
    let again = run_sweep(&make_lag, &spec_a, &out, SweepControl::default()).expect("resumes");
    assert_eq!((again.resumed, again.computed), (1, 1));
    assert_eq!(
        std::fs::read_to_string(&journal)
            .expect("journal")
            .lines()
            .count(),
        3
    );

    let spec_b = spec(&["tau=0.05,0.2"]);
    let err = run_sweep(&make_lag, &spec_b, &out, SweepControl::default()).expect_err("foreign");
    assert!(matches!(err, SweepError::ForeignJournal { .. }), "{err}");
    assert!(
        err.to_string()
            .ends_with("delete it or choose another --out"),
        "{err}"
    );
}

#[test]
fn unknown_names_are_refused_before_running() {
    let dir = TestDir::new("sweep-names");
    let out = dir.path().join("n.csv");
    let err = run_sweep(
        &make_lag,
        &spec(&["gain=1,2"]),
        &out,
        SweepControl::default(),
    )
    .expect_err("unknown parameter");
    assert_eq!(
        err.to_string(),
        "model `lag` has no parameter `gain`; its parameters are: tau, K, fail"
    );
    let mut bad_metric = spec(&["K=1,2"]);
    bad_metric.metric = Some("speed".to_string());
    let err = run_sweep(&make_lag, &bad_metric, &out, SweepControl::default()).expect_err("metric");
    assert_eq!(
        err.to_string(),
        "model `lag` has no state or output `speed`; it has: y, integral, twice, gap"
    );
    assert!(!models::sweep::journal_path(&out).exists());
}
