//! Forward sensitivities of whole runs (`run::simulate_with_sensitivities`, `lmc simulate
//! --sensitivity`) against central differences of two runs with the parameter moved.

use std::process::Command;

use models::registry;
use models::run::{RunError, RunResult, RunSettings, simulate, simulate_with_sensitivities};

/// The frms start-up transient, as the acceptance asks: rtol 1e-8.
fn settings(rtol: f64) -> RunSettings {
    RunSettings {
        model_name: "frms".to_owned(),
        t_end: 0.3,
        rtol,
        atol: rtol.min(1e-10),
        every: 2e-3,
        ..RunSettings::default()
    }
}

fn run_frms(rtol: f64, sets: &[(&str, f64)]) -> RunResult {
    let mut model = registry::builtin("frms").expect("frms is built in");
    let mut settings = settings(rtol);
    settings.sets = sets.iter().map(|&(n, v)| (n.to_owned(), v)).collect();
    simulate(model.as_mut(), &settings, None).expect("frms runs")
}

/// max over the samples of |a − b|, relative to max |b|.
fn relative_error(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let diff = a
        .iter()
        .zip(b)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
    diff / scale
}

#[test]
fn frms_sensitivities_to_resistance_and_inductance_equal_central_differences() {
    let mut model = registry::builtin("frms").expect("frms is built in");
    let names = ["R".to_owned(), "L_s".to_owned()];
    let result = simulate_with_sensitivities(model.as_mut(), &settings(1e-8), &names, None)
        .expect("frms runs with sensitivities");
    assert_eq!(result.sensitivity_params, names);
    let header = result.header();
    assert!(
        header.contains(&"d(speed_rpm)/d(R)".to_owned()),
        "{header:?}"
    );
    assert!(header.contains(&"d(i_u)/d(L_s)".to_owned()), "{header:?}");
    assert!(header.contains(&"d(theta_m)/d(R)".to_owned()), "{header:?}");
    for (name, default) in [("R", 3.201), ("L_s", 1.5455e-3)] {
        // Central differences of two tight runs. The start-up is strongly nonlinear in the
        // parameters: a step of 1e-3 relative has a truncation error of 7e-3 of the largest
        // sensitivity, 1e-4 relative one of 7e-5; 1e-5 relative leaves ~1e-6, with the solver's
        // noise at rtol 1e-12 about 1e-7.
        let h = 1e-5 * default;
        let plus = run_frms(1e-12, &[(name, default + h)]);
        let minus = run_frms(1e-12, &[(name, default - h)]);
        for column in ["speed_rpm", "tip_deflection", "torque", "i_u", "theta_m"] {
            let (p, m) = (plus.column(column).unwrap(), minus.column(column).unwrap());
            let fd: Vec<f64> = p.iter().zip(&m).map(|(a, b)| (a - b) / (2.0 * h)).collect();
            let sensitivity = result
                .column(&format!("d({column})/d({name})"))
                .expect("a sensitivity column");
            let err = relative_error(&sensitivity, &fd);
            eprintln!("d({column})/d({name}): relative error {err:.2e}");
            assert!(
                err < 1e-4,
                "d({column})/d({name}): relative error {err:e} against central differences"
            );
        }
    }
    // The solver did the work: one sensitivity solve or more per step and sensitivity.
    assert!(result.statistics.sens_linear_solves >= 2 * result.statistics.steps);
}

#[test]
fn an_interpreted_model_has_sensitivities_too_and_the_cli_writes_their_columns() {
    let dir = std::env::temp_dir().join(format!("lmc-test-sens-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("rlc.csv");
    let output = Command::new(env!("CARGO_BIN_EXE_lmc"))
        .args([
            "simulate",
            "rlc.lm",
            "--t-end",
            "0.02",
            "--every",
            "1e-3",
            "--rtol",
            "1e-9",
            "--atol",
            "1e-14",
            "--sensitivity",
            "C,u_s",
            "--out",
        ])
        .arg(&csv)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("lmc runs");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let mut reader = csv::Reader::from_path(&csv).expect("the CSV opens");
    let header: Vec<String> = reader
        .headers()
        .unwrap()
        .iter()
        .map(str::to_owned)
        .collect();
    let col = |name: &str| header.iter().position(|h| h == name).expect(name);
    let (t, u_c, du_dc, du_du) = (
        col("t"),
        col("u_C"),
        col("d(u_C)/d(C)"),
        col("d(u_C)/d(u_s)"),
    );
    assert!(header.contains(&"d(q)/d(C)".to_owned()));
    // A constant step δu in the source charges the capacitor as a step response: at t = 20 ms
    // (two periods of the 50 Hz resonance, ζ = R/2·√(C/L) = 0.158) it is near 1 (d(u_C)/d(u)).
    let rows: Vec<Vec<f64>> = reader
        .records()
        .map(|r| r.unwrap().iter().map(|x| x.parse().unwrap()).collect())
        .collect();
    let (r, l, c) = (10.0_f64, 0.1_f64, 1e-4_f64);
    let omega0 = 1.0 / (l * c).sqrt();
    let zeta = r / 2.0 * (c / l).sqrt();
    let omega_d = omega0 * (1.0 - zeta * zeta).sqrt();
    for row in &rows {
        // The step response of the series RLC, closed form.
        let tt = row[t];
        let step = 1.0
            - (-zeta * omega0 * tt).exp()
                * ((omega_d * tt).cos() + zeta * omega0 / omega_d * (omega_d * tt).sin());
        assert!(
            (row[du_du] - step).abs() < 1e-6,
            "d(u_C)/d(u_s) at t = {tt}: {} vs {step}",
            row[du_du]
        );
        assert!(row[u_c].is_finite() && row[du_dc].is_finite());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn unknown_and_repeated_sensitivity_names_are_refused() {
    let mut model = registry::builtin("rlc").expect("rlc is built in");
    let settings = RunSettings {
        model_name: "rlc".to_owned(),
        t_end: 0.01,
        ..RunSettings::default()
    };
    let err = simulate_with_sensitivities(model.as_mut(), &settings, &["Q".to_owned()], None)
        .unwrap_err();
    assert!(matches!(err, RunError::UnknownSensitivity { .. }));
    assert_eq!(
        err.to_string(),
        "--sensitivity Q: model `rlc` has no parameter or input `Q`; its parameters and inputs are: R, Lc, C, U, f, u_s"
    );
    let err = simulate_with_sensitivities(
        model.as_mut(),
        &settings,
        &["R".to_owned(), "R".to_owned()],
        None,
    )
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "--sensitivity names `R` twice; give it once"
    );
}
