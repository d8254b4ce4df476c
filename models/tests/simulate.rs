//! `models::run::simulate` on a hand-written model with an exact solution: the CSV's header and
//! values, the JSON beside it, and the refusal of bad settings with messages in the model's
//! terms.

#[path = "harness/mod.rs"]
mod common;

use common::{Lag, TestDir};
use models::run::{RunError, RunSettings, simulate};

fn settings() -> RunSettings {
    RunSettings {
        model_name: "lag".to_string(),
        t_end: 0.5,
        rtol: 1e-8,
        atol: 1e-10,
        every: 0.01,
        ..RunSettings::default()
    }
}

#[test]
fn csv_header_and_samples_match_the_closed_form() {
    let dir = TestDir::new("simulate-csv");
    let mut model = Lag::default();
    let mut settings = settings();
    settings.sets = vec![("tau".to_string(), 0.05), ("K".to_string(), 3.0)];
    let result = simulate(&mut model, &settings, None).expect("the lag integrates");
    let path = dir.path().join("lag.csv");
    let json_path = result
        .write_csv(&path)
        .expect("the files are written")
        .expect("a regular file has a JSON beside it");
    assert_eq!(json_path, dir.path().join("lag.json"));

    let mut reader = csv::Reader::from_path(&path).expect("the CSV opens");
    let header: Vec<String> = reader
        .headers()
        .expect("a header")
        .iter()
        .map(String::from)
        .collect();
    assert_eq!(header, ["t", "y", "integral", "twice", "gap"]);
    let exact = Lag {
        tau: 0.05,
        gain: 3.0,
        fail: 0.0,
    };
    let mut rows = 0;
    for (k, record) in reader.records().enumerate() {
        let row: Vec<f64> = record
            .expect("a row")
            .iter()
            .map(|cell| cell.parse().expect("a number"))
            .collect();
        let t = row[0];
        assert!((t - k as f64 * 0.01).abs() < 1e-12, "sample {k} at t = {t}");
        let [y, integral] = exact.exact(t);
        // rtol 1e-8 keeps the global error of this stable problem within ~1e-6 of the scale 3.
        assert!((row[1] - y).abs() < 1e-6, "y({t}) = {} vs {y}", row[1]);
        assert!(
            (row[2] - integral).abs() < 1e-6,
            "∫y({t}) = {} vs {integral}",
            row[2]
        );
        assert_eq!(row[3], 2.0 * row[1]);
        assert_eq!(row[4], 3.0 - row[1]);
        rows += 1;
    }
    assert_eq!(rows, 51);

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json_path).expect("the JSON exists"))
            .expect("the JSON parses");
    assert_eq!(json["model"], "lag");
    assert_eq!(json["parameters"]["tau"], 0.05);
    assert_eq!(json["parameters"]["K"], 3.0);
    assert_eq!(json["rtol"], 1e-8);
    assert_eq!(json["t_end"], 0.5);
    assert_eq!(json["every"], 0.01);
    assert_eq!(json["samples"], 51);
    let steps = json["statistics"]["steps"].as_u64().expect("a step count");
    assert_eq!(steps as usize, result.statistics.steps);
    assert!(steps > 10);
    // Output times are served by interpolation: far fewer steps than samples would be
    // impossible otherwise; here the check is that residual evaluations were counted.
    assert!(
        json["statistics"]["residual_evals"]
            .as_u64()
            .expect("a count")
            >= steps
    );
    assert!(json["wall_time_s"].as_f64().expect("a time") >= 0.0);
}

#[test]
fn an_unknown_parameter_lists_the_valid_names() {
    let mut model = Lag::default();
    let mut settings = settings();
    settings.sets = vec![("tau".to_string(), 0.2), ("gain".to_string(), 1.0)];
    let err = simulate(&mut model, &settings, None).expect_err("`gain` is not a parameter");
    assert_eq!(
        err.to_string(),
        "model `lag` has no parameter `gain`; its parameters are: tau, K, fail"
    );
    // Nothing was applied: the valid `tau` before the bad name is not set either.
    assert_eq!(model.tau, 0.1);
}

#[test]
fn non_finite_parameter_values_are_rejected() {
    let mut model = Lag::default();
    let mut settings = settings();
    settings.sets = vec![("K".to_string(), f64::NAN)];
    let err = simulate(&mut model, &settings, None).expect_err("NaN");
    assert_eq!(
        err.to_string(),
        "parameter `K` of model `lag` must be finite, got NaN"
    );
}

#[test]
fn non_positive_tolerances_and_end_times_are_rejected() {
    for (what, change) in [
        (
            "rtol",
            Box::new(|s: &mut RunSettings| s.rtol = 0.0) as Box<dyn Fn(&mut RunSettings)>,
        ),
        ("rtol", Box::new(|s: &mut RunSettings| s.rtol = -1e-6)),
        ("t_end", Box::new(|s: &mut RunSettings| s.t_end = 0.0)),
        (
            "t_end",
            Box::new(|s: &mut RunSettings| s.t_end = f64::INFINITY),
        ),
        ("atol", Box::new(|s: &mut RunSettings| s.atol = -1.0)),
        ("every", Box::new(|s: &mut RunSettings| s.every = 0.0)),
    ] {
        let mut settings = settings();
        change(&mut settings);
        let err = simulate(&mut Lag::default(), &settings, None).expect_err(what);
        match &err {
            RunError::InvalidSetting { what: found, .. } => assert_eq!(found, what),
            other => panic!("expected an invalid {what}, got {other}"),
        }
        assert!(
            err.to_string().ends_with("(must be positive and finite)"),
            "{err}"
        );
    }
    let mut settings = settings();
    settings.rtol = -1e-6;
    let err = simulate(&mut Lag::default(), &settings, None).expect_err("negative rtol");
    assert_eq!(
        err.to_string(),
        "invalid rtol: -1e-6 (must be positive and finite)"
    );
}

#[test]
fn a_failing_model_reports_the_equation() {
    let mut model = Lag::default();
    let mut settings = settings();
    settings.sets = vec![("fail".to_string(), 1.0)];
    let err = simulate(&mut model, &settings, None).expect_err("NaN residuals");
    // The run's error says where; its source (as anyhow's `{:#}` prints it) says why.
    let message = format!("{:#}", anyhow::Error::from(err));
    assert!(
        message.starts_with("simulation of `lag` failed (reached t = 0)"),
        "{message}"
    );
    assert!(message.contains("`lag equation`"), "{message}");
}

#[test]
fn progress_ends_at_one() {
    let seen = std::cell::RefCell::new(Vec::new());
    let record = |fraction: f64| seen.borrow_mut().push(fraction);
    simulate(&mut Lag::default(), &settings(), Some(&record)).expect("the lag integrates");
    let seen = seen.into_inner();
    assert_eq!(seen.first(), Some(&0.0));
    assert_eq!(seen.last(), Some(&1.0));
    assert!(seen.windows(2).all(|w| w[1] >= w[0]));
}
