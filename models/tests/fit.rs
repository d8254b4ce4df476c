//! `lmc fit` and `models::fit`: parameters recovered from synthetic frms data (without and with
//! noise), the Table 2 target fit of frms's electrical parameters (which the targets cannot
//! determine uniquely, and the report must say so), and the errors of bad input.

#[path = "harness/mod.rs"]
mod common;

use common::lmc;

use std::path::{Path, PathBuf};

use models::cli::fit::{read_data, read_targets};
use models::fit::{self, DataSet, FitError, FitReport, FitSettings, FreeParameter, Weighting};
use models::registry;
use models::run::{self, RunSettings};

/// Short frms start-up runs: 0.1 s sampled every 0.5 ms (201 samples) cover the start-up
/// transient whose shape depends on the electrical parameters. (Over 0.2 s, a start 15 % off
/// has its speed oscillation out of phase with the data's by the end, and the fit finds a
/// local minimum far away: the misfit of a pull-in transient is not convex.)
fn run_settings(sets: &[(&str, f64)]) -> RunSettings {
    RunSettings {
        model_name: "frms".to_owned(),
        t_end: 0.1,
        rtol: 1e-7,
        atol: 1e-9,
        every: 5e-4,
        sets: sets.iter().map(|&(n, v)| (n.to_owned(), v)).collect(),
        ..RunSettings::default()
    }
}

fn free(names: &[&str]) -> Vec<FreeParameter> {
    names
        .iter()
        .map(|n| FreeParameter {
            name: (*n).to_owned(),
            bounds: None,
        })
        .collect()
}

/// A fresh directory for the test's files.
fn test_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lmc-fit-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("the temporary directory is writable");
    dir
}

/// The true values of the synthetic data and the start 15 % off.
const TRUE_R: f64 = 3.5;
// L_s must stay above −2M = 1.391e-3, where the inductance matrix stops being positive definite.
const TRUE_L_S: f64 = 1.8e-3;
const START: [(&str, f64); 2] = [("R", TRUE_R * 1.15), ("L_s", TRUE_L_S * 0.85)];

/// Simulates frms at the true values and writes `t, speed_rpm` (plus `noise` times the RMS of
/// the speed, Gaussian, seeded) to `path`.
fn write_synthetic(path: &Path, noise: f64) {
    let mut model = registry::builtin("frms").expect("frms is built in");
    let result = run::simulate(
        model.as_mut(),
        &run_settings(&[("R", TRUE_R), ("L_s", TRUE_L_S)]),
        None,
    )
    .expect("frms runs");
    let speed = result.column("speed_rpm").expect("frms has speed_rpm");
    let rms = (speed.iter().map(|v| v * v).sum::<f64>() / speed.len() as f64).sqrt();
    let mut rng = Gaussian::new(20_240_611);
    let mut text = String::from("t,speed_rpm,not_a_model_column\n");
    for (t, v) in result.t.iter().zip(&speed) {
        let noisy = v + noise * rms * rng.next();
        text.push_str(&format!("{t:?},{noisy:?},1\n"));
    }
    std::fs::write(path, text).expect("the data file is writable");
}

/// Standard normal samples: xorshift64* and Box–Muller, so that the test needs no crate and
/// its noise is the same on every machine.
struct Gaussian(u64);

impl Gaussian {
    fn new(seed: u64) -> Gaussian {
        Gaussian(seed.max(1))
    }

    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let bits = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
        (bits as f64 + 0.5) / (1_u64 << 53) as f64
    }

    fn next(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

fn fit_synthetic(noise: f64, name: &str) -> FitReport {
    let dir = test_dir(name);
    let path = dir.join("speed.csv");
    write_synthetic(&path, noise);
    let mut model = registry::builtin("frms").expect("frms is built in");
    let columns = run::column_names(model.info());
    let data = read_data(&path, &[], &columns).expect("the data file reads");
    assert_eq!(data.columns.len(), 1, "only speed_rpm is a model column");
    let settings = FitSettings {
        run: run_settings(&START),
        free: free(&["R", "L_s"]),
        weighting: Weighting::Rms,
        max_evaluations: 60,
        tolerance: 1e-8,
    };
    let report = fit::fit_data(model.as_mut(), &settings, &data, None).expect("the fit runs");
    let _ = std::fs::remove_dir_all(&dir);
    eprintln!("{}", report.text());
    report
}

fn relative(report: &FitReport, name: &str, truth: f64) -> f64 {
    let p = report.parameter(name).expect("a fitted parameter");
    (p.value - truth).abs() / truth
}

#[test]
fn resistance_and_inductance_are_recovered_from_exact_data() {
    let report = fit_synthetic(0.0, "exact");
    assert!(report.converged, "{}", report.termination);
    // The data are the solver's own at rtol 1e-7: at the truth the residuals are the solver's
    // noise, so the recovered values may miss by about that relative amount, not more.
    for (name, truth) in [("R", TRUE_R), ("L_s", TRUE_L_S)] {
        let error = relative(&report, name, truth);
        assert!(error < 1e-3, "{name} is off by {error:e}");
    }
    assert!(report.residual_norm < 1e-3 * report.start_residual_norm);
    assert!(report.iterations >= 1 && report.model_runs > report.iterations);
}

#[test]
fn resistance_and_inductance_are_recovered_from_noisy_data_within_their_standard_errors() {
    // Noise of 0.5 % and of 0.05 % of the speed's RMS on 201 samples. The seed is fixed, so
    // the outcome is deterministic; 3 standard errors hold for 99.7 % of seeds if the errors
    // are right (and the fit unbiased), which is what this checks: too small standard errors
    // would fail it. At 0.5 % the standard error of L_s is 0.35 %, so the values are checked
    // to 1 %; at 0.05 % it is ten times smaller, and the values are within the 0.1 % the
    // issue asks for (3 standard errors of L_s are then 0.1 %).
    for (noise, within, name) in [(5e-3, 1e-2, "noisy"), (5e-4, 1e-3, "slightly_noisy")] {
        let report = fit_synthetic(noise, name);
        assert!(report.converged, "{}", report.termination);
        for (param, truth) in [("R", TRUE_R), ("L_s", TRUE_L_S)] {
            let p = report.parameter(param).expect("a fitted parameter");
            assert!(
                p.std_error.is_finite() && p.std_error > 0.0,
                "{param}: {p:?}"
            );
            let deviation = (p.value - truth).abs();
            assert!(
                deviation < 3.0 * p.std_error,
                "{param} = {} is {:.2} standard errors ({:e}) from {truth} at noise {noise}",
                p.value,
                deviation / p.std_error,
                p.std_error
            );
            assert!(
                relative(&report, param, truth) < within,
                "{param} at noise {noise}: {p:?}"
            );
        }
        let c = report.correlation_of("R", "L_s").expect("two parameters");
        assert!(c.abs() < 1.0 && report.correlation_of("R", "R") == Some(1.0));
        // σ̂² estimates the noise: the scaled noise is `noise`, so σ̂ ≈ noise.
        let sigma = report.sigma2.sqrt();
        assert!(
            (0.6 * noise..1.6 * noise).contains(&sigma),
            "σ̂ = {sigma} at noise {noise}"
        );
    }
}

fn table2_settings(free_names: &[&str], max_evaluations: usize) -> FitSettings {
    FitSettings {
        run: RunSettings {
            model_name: "frms".to_owned(),
            // The speed's peak comes within the first 0.1 s at every frequency.
            t_end: 0.15,
            rtol: 1e-6,
            atol: 1e-8,
            every: 5e-4,
            ..RunSettings::default()
        },
        free: free(free_names),
        weighting: Weighting::Rms,
        max_evaluations,
        tolerance: 1e-6,
    }
}

#[test]
fn the_table2_targets_fit_reports_that_the_inductances_are_not_determined_separately() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/table2_targets.csv");
    let targets = read_targets(&path).expect("the shipped target file reads");
    assert_eq!(targets.len(), 4);
    let runs = fit::target_runs(&targets);
    assert_eq!(runs.len(), 4, "one run per frequency");
    let models = runs
        .iter()
        .map(|_| registry::builtin("frms").expect("frms is built in"))
        .collect();
    let settings = table2_settings(&["R", "L_s", "M", "psi_f"], 40);
    let report = fit::fit_targets(models, &settings, &targets, None).expect("the target fit runs");
    eprintln!("{}", report.text());
    eprintln!("{}", report.to_json());
    assert_eq!(report.parameters.len(), 4);
    assert_eq!(report.correlation.len(), 4);
    // The phase currents sum to zero, so L_s and M enter only as L_s − M: their sensitivities
    // are opposite and the report must say that the targets do not determine them separately.
    let said = report.warnings.iter().any(|w| {
        (w.contains("do not determine") && w.contains("L_s") && w.contains('M'))
            || w.contains("singular")
    });
    assert!(said, "{:?}", report.warnings);
    let c = report.correlation_of("L_s", "M").expect("both are free");
    assert!(
        c.abs() > 0.99
            || report
                .parameter("L_s")
                .is_some_and(|p| !p.std_error.is_finite()),
        "correlation of L_s and M: {c}"
    );
    // The fit moves every overshoot towards its target.
    let miss = |value: fn(&fit::TargetFit) -> f64| -> f64 {
        report
            .targets
            .iter()
            .map(|t| ((value(t) - t.target) / t.sigma).powi(2))
            .sum()
    };
    let before = miss(|t| t.start_value);
    let after = miss(|t| t.value);
    assert!(after < before, "Σ((Mp − target)/σ)² {before} → {after}");
    // The start's overshoots are frms's own (as `lmc paper` reports them, to about 0.1 pp with
    // this short, coarser run).
    assert!(
        (report.targets[0].start_value - 53.7).abs() < 1.0,
        "{:?}",
        report.targets[0]
    );
}

#[test]
fn bad_input_is_refused_with_the_models_names() {
    let mut model = registry::builtin("frms").expect("frms is built in");
    let data = DataSet {
        t: vec![0.0, 0.01, 0.02],
        columns: vec![("speed_rpm".to_owned(), vec![0.0, 1.0, 2.0])],
    };
    let mut settings = table2_settings(&["Rs"], 10);
    let error = fit::fit_data(model.as_mut(), &settings, &data, None).expect_err("no parameter Rs");
    assert!(
        matches!(error, FitError::UnknownParameter { .. }),
        "{error}"
    );
    let message = error.to_string();
    assert!(
        message.contains("`Rs`") && message.contains("R, L_s, M"),
        "{message}"
    );

    settings.free = vec![FreeParameter {
        name: "R".to_owned(),
        bounds: Some((4.0, 5.0)),
    }];
    let error = fit::fit_data(model.as_mut(), &settings, &data, None).expect_err("start outside");
    let message = error.to_string();
    assert!(
        message.contains("strictly inside the bounds") && message.contains("3.201"),
        "{message}"
    );
    settings.free[0].bounds = Some((5.0, 1.0));
    let message = fit::fit_data(model.as_mut(), &settings, &data, None)
        .expect_err("reversed bounds")
        .to_string();
    assert!(message.contains("below the upper"), "{message}");

    settings.free[0].bounds = None;
    let wrong = DataSet {
        t: data.t.clone(),
        columns: vec![("speed".to_owned(), vec![0.0, 1.0, 2.0])],
    };
    let error =
        fit::fit_data(model.as_mut(), &settings, &wrong, None).expect_err("no column speed");
    assert!(matches!(error, FitError::UnknownColumn { .. }), "{error}");
    assert!(error.to_string().contains("speed_rpm"), "{error}");

    let dir = test_dir("bad");
    let columns = run::column_names(model.info());
    let file = dir.join("data.csv");
    std::fs::write(&file, "t,speed_rpm\n0,1\n0.02,2\n0.01,3\n").expect("writable");
    let message = read_data(&file, &[], &columns)
        .expect_err("unsorted")
        .to_string();
    assert!(
        message.contains("line 4") && message.contains("increasing"),
        "{message}"
    );
    std::fs::write(&file, "t,speed_rpm\n0,1\n0.01,NaN\n").expect("writable");
    let message = read_data(&file, &[], &columns)
        .expect_err("NaN")
        .to_string();
    assert!(
        message.contains("line 3") && message.contains("finite"),
        "{message}"
    );
    std::fs::write(&file, "t,speed_rpm\n0,1\n0.01,2\n").expect("writable");
    let message = read_data(&file, &["torque".to_owned()], &columns)
        .expect_err("no column torque in the data")
        .to_string();
    assert!(message.contains("no column `torque`"), "{message}");
    std::fs::write(&file, "time,speed_rpm\n0,1\n").expect("writable");
    let message = read_data(&file, &[], &columns)
        .expect_err("no t")
        .to_string();
    assert!(message.contains("no column `t`"), "{message}");
    let targets = dir.join("targets.csv");
    std::fs::write(
        &targets,
        "sets,metric,target,sigma\nf=20,\"mean(speed_rpm)\",1,1\n",
    )
    .expect("writable");
    let message = read_targets(&targets)
        .expect_err("no metric mean")
        .to_string();
    assert!(
        message.contains("line 2") && message.contains("peak(COLUMN)"),
        "{message}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_model_with_events_is_refused_with_the_solvers_message() {
    // The ball first reaches the floor at √(2 h0/g) = 0.45 s: a state event after t = 0,
    // across which the sensitivities are not yet carried.
    let mut model = registry::builtin("bouncing_ball").expect("bouncing_ball is built in");
    let settings = RunSettings {
        model_name: "bouncing_ball".to_owned(),
        t_end: 0.6,
        every: 0.01,
        ..RunSettings::default()
    };
    let result = run::simulate(model.as_mut(), &settings, None).expect("the ball bounces");
    let data = DataSet {
        t: result.t.clone(),
        columns: vec![(
            "height".to_owned(),
            result.column("height").expect("an output"),
        )],
    };
    let settings = FitSettings {
        run: RunSettings {
            sets: vec![("e".to_owned(), 0.7)],
            ..settings
        },
        free: free(&["e"]),
        weighting: Weighting::Rms,
        max_evaluations: 10,
        tolerance: 1e-6,
    };
    let error = fit::fit_data(model.as_mut(), &settings, &data, None).expect_err("events");
    assert!(matches!(error, FitError::Events { .. }), "{error}");
    let message = error.to_string();
    assert!(
        message.contains("bouncing_ball") && message.contains("events"),
        "{message}"
    );
}

#[test]
fn lmc_fit_prints_json_writes_the_fitted_run_and_refuses_bad_arguments() {
    let dir = test_dir("cli");
    let data = dir.join("speed.csv");
    write_synthetic(&data, 0.0);
    let out = dir.join("fitted.csv");
    let (data_s, out_s) = (data.to_string_lossy(), out.to_string_lossy());
    let r = format!("R={}", START[0].1);
    let l = format!("L_s={}", START[1].1);
    let common = [
        "fit", "frms", "--data", &data_s, "--set", &r, "--set", &l, "--rtol", "1e-7", "--atol",
        "1e-9",
    ];
    let mut args = common.to_vec();
    args.extend([
        "--free", "R,L_s", "--bounds", "R=2:5", "--json", "--out", &out_s,
    ]);
    let (ok, stdout, stderr) = lmc(&args);
    assert!(ok, "{stderr}");
    let json: serde_json::Value = serde_json::from_str(&stdout).expect("the report is JSON");
    let r_fit = json["parameters"]["R"]["value"].as_f64().expect("a value");
    assert!((r_fit - TRUE_R).abs() < 1e-3 * TRUE_R, "{stdout}");
    assert!(
        json["parameters"]["L_s"]["std_error"].as_f64().is_some(),
        "{stdout}"
    );
    assert!(
        json["correlation"]["R"]["L_s"].as_f64().is_some(),
        "{stdout}"
    );
    assert!(json["residual_norm"].as_f64().is_some() && json["iterations"].as_u64() > Some(0));
    let fitted = std::fs::read_to_string(&out).expect("--out was written");
    assert!(
        fitted.starts_with("t,"),
        "{}",
        &fitted[..40.min(fitted.len())]
    );
    assert!(dir.join("fitted.json").exists());

    let mut args = common.to_vec();
    args.extend(["--free", "R,Rx"]);
    let (ok, _, stderr) = lmc(&args);
    assert!(
        !ok && stderr.contains("`Rx`") && stderr.contains("psi_f"),
        "{stderr}"
    );
    let mut args = common.to_vec();
    args.extend(["--free", "R", "--columns", "torque"]);
    let (ok, _, stderr) = lmc(&args);
    assert!(!ok && stderr.contains("no column `torque`"), "{stderr}");
    let mut args = common.to_vec();
    args.extend(["--free", "R", "--bounds", "R=1:2"]);
    let (ok, _, stderr) = lmc(&args);
    assert!(!ok && stderr.contains("strictly inside"), "{stderr}");
    // A target fit through the command line: the shipped Table 2 targets, two parameters.
    let (ok, stdout, stderr) = lmc(&[
        "fit",
        "frms",
        "--free",
        "R,psi_f",
        "--target",
        "data/table2_targets.csv",
        "--t-end",
        "0.15",
        "--every",
        "5e-4",
        "--json",
    ]);
    assert!(ok, "{stderr}");
    let json: serde_json::Value = serde_json::from_str(&stdout).expect("the report is JSON");
    assert_eq!(json["kind"], "targets", "{stdout}");
    assert_eq!(
        json["targets"].as_array().map(Vec::len),
        Some(4),
        "{stdout}"
    );
    assert!(
        json["parameters"]["psi_f"]["std_error"].as_f64().is_some(),
        "{stdout}"
    );
    // Too few evaluations to converge: the best point is printed and the status is 1.
    let mut args = common.to_vec();
    args.extend(["--free", "R,L_s", "--max-evaluations", "2"]);
    let (ok, stdout, stderr) = lmc(&args);
    assert!(!ok && stderr.contains("did not converge"), "{stderr}");
    assert!(
        stdout.contains("R ") && stdout.contains("std. error"),
        "{stdout}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
