//! The user's own model, compiled by this crate's build script, evaluated and solved with the
//! runtime.

use runtime::{Atol, BdfConfig, DaeModel, solve};
use user_models::{BUILTIN_MODELS, voice_coil};

#[test]
fn the_registry_lists_the_crate_s_own_model() {
    let names: Vec<&str> = BUILTIN_MODELS.iter().map(|m| m.name).collect();
    assert_eq!(names, ["loop", "voice_coil"]);
    let voice_coil = &BUILTIN_MODELS[1];
    assert_eq!(voice_coil.source_path, "models/voice_coil.lm");
    assert_eq!((voice_coil.make)().info().n_states(), 4);
}

#[test]
fn residual_matches_a_hand_calculation() {
    let model = voice_coil::Model::new();
    let p = model.params();
    let (t, y, yp) = (0.01, [2e-3, 0.1, 0.3, 0.0], [0.1, -4.0, 50.0, 0.0]);
    let mut out = [0.0; 4];
    model.residual(t, &y, &yp, &mut out);
    // m·x″ + c·x′ + k·x − Bl·i = 0 and L·i′ + R·i + Bl·x′ − U·sin(2πft) = 0.
    let motion = p.m * yp[1] + p.c * y[1] + p.k * y[0] - p.Bl * y[2];
    let voltage =
        p.L * yp[2] + p.R * y[2] + p.Bl * y[1] - p.U * (2.0 * std::f64::consts::PI * p.f * t).sin();
    assert_eq!(out[0], yp[0] - y[1]);
    assert!((out[1] - motion).abs() < 1e-12, "{} vs {motion}", out[1]);
    assert!((out[2] - voltage).abs() < 1e-12, "{} vs {voltage}", out[2]);
}

fn config() -> BdfConfig {
    BdfConfig {
        rtol: 1e-8,
        atol: Atol::Scalar(1e-10),
        record_outputs: true,
        ..BdfConfig::default()
    }
}

#[test]
fn without_the_coil_it_decays_like_a_damped_oscillator() {
    let p = voice_coil::Params {
        Bl: 0.0,
        U: 0.0,
        ..voice_coil::Params::default()
    };
    let model = voice_coil::Model::with_params(p.clone());
    let times: Vec<f64> = (1..=20).map(|i| f64::from(i) * 0.01).collect();
    let solution = solve(&model, 0.0, 0.2, &times, &config()).expect("the solve succeeds");
    // Global error of a BDF solve at rtol 1e-8 over ~4 periods: 1e-5 of the amplitude.
    // x(t) = x₀·e^(−ζω t)·(cos ω_d t + ζω/ω_d · sin ω_d t).
    let omega = (p.k / p.m).sqrt();
    let zeta = p.c / (2.0 * (p.k * p.m).sqrt());
    let omega_d = omega * (1.0 - zeta * zeta).sqrt();
    for (&t, y) in solution.t.iter().zip(&solution.y) {
        let exact = p.x0
            * (-zeta * omega * t).exp()
            * ((omega_d * t).cos() + zeta * omega / omega_d * (omega_d * t).sin());
        assert!(
            (y[0] - exact).abs() < 1e-5 * p.x0,
            "x({t}) = {} vs {exact}",
            y[0]
        );
    }
}

#[test]
fn driven_by_the_coil_its_energy_balance_closes() {
    let model = voice_coil::Model::new();
    let audit = model
        .info()
        .output_index("energy_audit")
        .expect("the derivation adds an energy audit");
    let solution = solve(&model, 0.0, 0.1, &[0.05, 0.1], &config()).expect("the solve succeeds");
    let energy = model.info().n_outputs() - 3;
    for out in &solution.outputs {
        // The audit E(t) − E(0) − ∫P dt stays at the solver's tolerance, far below the
        // energies involved (mJ).
        assert!(
            out[audit].abs() < 1e-6,
            "audit {} with energy {}",
            out[audit],
            out[energy]
        );
    }
    let current = solution.outputs.last().expect("outputs")[0];
    assert!(current.abs() > 1e-3, "the coil drives a current");
}
