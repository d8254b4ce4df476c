//! `lmc` end to end: `lmc equations` of every model (snapshots), the JSON of `lmc residual`
//! against the compiled model, and one-line errors listing the valid choices.

#[path = "harness/mod.rs"]
mod common;

use common::lmc;

#[test]
fn equations_of_every_model() {
    for entry in models::registry::builtin_models() {
        let (ok, stdout, stderr) = lmc(&["equations", entry.name]);
        assert!(ok, "{}: {stderr}", entry.name);
        insta::assert_snapshot!(format!("equations_{}", entry.name), stdout);
    }
}

#[test]
fn equations_latex_of_the_paper_model() {
    let (ok, stdout, stderr) = lmc(&["equations", "frms_paper", "--latex"]);
    assert!(ok, "{stderr}");
    insta::assert_snapshot!(stdout);
}

#[test]
fn modes_select_a_variant() {
    let (ok, by_modes, _) = lmc(&["equations", "frms", "--modes", "3"]);
    assert!(ok);
    let (_, by_name, _) = lmc(&["equations", "frms_m3"]);
    assert_eq!(by_modes, by_name);
    assert!(by_modes.starts_with("model frms_m3\n"));
}

#[test]
fn residual_json_matches_the_compiled_model() {
    let (ok, stdout, stderr) = lmc(&[
        "residual",
        "rlc",
        "--t",
        "0.1",
        "--y",
        "-1e-4,0.5,0",
        "--yp",
        "0.5,0,0",
        "--set",
        "R=20",
    ]);
    assert!(ok, "{stderr}");
    let json: serde_json::Value = serde_json::from_str(&stdout).expect("valid JSON");
    assert_eq!(
        json["states"],
        serde_json::json!(["q", "der(q)", "W_supplied"])
    );
    // F₁ = Lc·q″ + q/C + R·q′ − U·sin(2πft) with Lc = 0.1, C = 1e-4, U = 1, f = 50 and R = 20.
    let expected = -1e-4 / 1e-4 + 20.0 * 0.5 - (2.0 * std::f64::consts::PI * 50.0 * 0.1_f64).sin();
    let f1 = json["residual"][1].as_f64().expect("a number");
    assert!((f1 - expected).abs() < 1e-12, "{f1} vs {expected}");
    assert_eq!(json["dF_dy"][1][0], 10000.0);
    assert_eq!(json["dF_dy"][1][1], 20.0);
    assert_eq!(json["dF_dyp"][1][1], 0.1);
    // The file path takes the interpreter and says so, with the same numbers.
    let (ok, from_file, stderr) = lmc(&[
        "residual",
        "rlc.lm",
        "--t",
        "0.1",
        "--y",
        "-1e-4,0.5,0",
        "--yp",
        "0.5,0,0",
        "--set",
        "R=20",
    ]);
    assert!(ok, "{stderr}");
    assert!(stderr.contains("interpreter"), "{stderr}");
    let from_file: serde_json::Value = serde_json::from_str(&from_file).expect("valid JSON");
    let f1_file = from_file["residual"][1].as_f64().expect("a number");
    assert!((f1_file - f1).abs() <= 1e-12 * f1.abs().max(1.0));
}

#[test]
fn check_prints_equations_and_checks() {
    let (ok, stdout, stderr) = lmc(&["check", "cart_pendulum.lm"]);
    assert!(ok, "{stderr}");
    insta::assert_snapshot!(stdout);
}

#[test]
fn errors_are_one_line_with_the_choices() {
    let cases: [(&[&str], &str); 5] = [
        (
            &["states", "nope"],
            "error: unknown model `nope`; built-in models: bouncing_ball, cart_pendulum, dc_motor_arm, frms, frms_paper, pi_drive, pi_motor, rc_charging, rlc, solenoid, spring_damper_node, transducer\n",
        ),
        (
            &["states", "frms", "--modes", "9"],
            "error: model `frms` has no variant with 9 modes; valid --modes: 1, 2, 3, 4, 5, 6\n",
        ),
        (
            &["residual", "rlc", "--y", "1,2", "--yp", "0,0,0"],
            "error: --y needs 3 values (states: q, der(q), W_supplied), got 2\n",
        ),
        (
            &[
                "residual", "rlc", "--y", "0,0,0", "--yp", "0,0,0", "--set", "Q=1",
            ],
            "error: unknown parameter `Q`; parameters: R, Lc, C, U, f\n",
        ),
        (
            &["residual", "rlc", "--y", "0,x,0", "--yp", "0,0,0"],
            "error: --y: `x` is not a number: invalid float literal\n",
        ),
    ];
    for (args, expected) in cases {
        let (ok, stdout, stderr) = lmc(args);
        assert!(!ok, "{args:?} should fail");
        assert_eq!(stdout, "");
        assert_eq!(stderr, expected, "{args:?}");
    }
}

#[test]
fn a_model_error_is_rendered() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let path = dir.join("broken.lm");
    std::fs::write(&path, "model broken\nparam a = 1 [kg]\ncoord x [m] = b\n").expect("write");
    let (ok, _, stderr) = lmc(&["check", path.to_str().expect("utf-8 path")]);
    assert!(!ok);
    // The rendered diagnostic carries its own head: no `error: Error:`.
    assert!(stderr.starts_with("Error: unknown name `b`"), "{stderr}");
    assert!(!stderr.contains("error: Error:"), "{stderr}");
    assert!(!stderr.contains("panicked"));
}

#[test]
fn list_shows_every_model_with_its_state_count() {
    let (ok, stdout, _) = lmc(&["list"]);
    assert!(ok);
    insta::assert_snapshot!(stdout);
}
