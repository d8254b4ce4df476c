//! Quasi-static modes (`DeriveOptions::quasi_static_above`): the modes above a mode number
//! lose their inertia and follow their loads at once.
//!
//! Checked against independent facts: a clamped beam under a constant tip load whose modes are
//! all quasi-static deflects by the closed form F L³/(3 EI) from the first instant; the frms
//! beam, excited only through the inertia of its moving base, keeps no deflection in its
//! quasi-static modes, so its speed is that of the model with the dynamic modes alone.

use model_dsl::DeriveOptions;
use models::interpreted::InterpretedModel;
use runtime::{Atol, BdfConfig, DaeModel, StateKind};

fn derive(
    source: &str,
    modes: Option<usize>,
    quasi_static_above: Option<usize>,
) -> InterpretedModel {
    let options = DeriveOptions {
        modes,
        quasi_static_above,
        ..DeriveOptions::default()
    };
    let system = model_dsl::compile(source, &options).unwrap_or_else(|d| panic!("{d:?}"));
    InterpretedModel::new(&system)
}

fn config() -> BdfConfig {
    BdfConfig {
        rtol: 1e-8,
        atol: Atol::Scalar(1e-10),
        record_outputs: true,
        ..BdfConfig::default()
    }
}

const TIP_LOAD: &str = "model tip_load \"a clamped beam under a constant tip load\"
param L = 0.4 [m] \"beam length\"
param EI = 2 [N*m^2] \"bending stiffness\"
param rhoA = 0.5 [kg/m] \"mass per length\"
param F = 1.5 [N] \"tip load\"
field w(x in 0 .. L) [m] basis cantilever modes 6 \"deflection\"
kinetic = 1/2*integral(rhoA*der(w)^2, x)
potential = 1/2*integral(EI*dx(w, 2)^2, x) - F*w(L)
output tip = w(L) \"tip deflection\"
";

/// With every mode quasi-static the beam has no inertia: each modal coordinate is algebraic
/// and the tip deflection is the static one, F L³/(3 EI), from t = 0 on (6 cantilever modes
/// reach it to 0.05 %: the series Σ φₖ(1)²/βₖ⁴ converges like k⁻⁴).
#[test]
fn quasi_static_modes_take_their_static_deflection_at_once() {
    let model = derive(TIP_LOAD, None, Some(0));
    let info = model.info();
    for state in info.states.iter().filter(|s| s.name.starts_with("w_")) {
        assert_eq!(state.kind, StateKind::Algebraic, "{}", state.name);
    }
    assert!(
        info.state_index("der(w_1)").is_none(),
        "no velocity state: {:?}",
        info.state_names().collect::<Vec<_>>()
    );
    let solution = runtime::solve(&model, 0.0, 0.1, &[0.0, 0.05, 0.1], &config()).expect("runs");
    let tip = info.output_index("tip").expect("the tip output");
    let exact = 1.5 * 0.4_f64.powi(3) / (3.0 * 2.0);
    for (t, outputs) in solution.t.iter().zip(&solution.outputs) {
        let relative = (outputs[tip] - exact).abs() / exact;
        assert!(relative < 5e-4, "t = {t}: {} vs {exact}", outputs[tip]);
    }
}

/// The same beam with its inertia oscillates about that deflection instead (the quasi-static
/// option changes the model, not only the solver's work).
#[test]
fn with_inertia_the_same_beam_starts_from_rest() {
    let model = derive(TIP_LOAD, None, None);
    let info = model.info();
    assert_eq!(
        info.states[info.state_index("w_1").expect("w_1")].kind,
        StateKind::Differential
    );
    let solution = runtime::solve(&model, 0.0, 1e-3, &[0.0, 1e-3], &config()).expect("runs");
    let tip = info.output_index("tip").expect("the tip output");
    assert!(solution.outputs[0][tip].abs() < 1e-12, "at rest at t = 0");
}

/// frms with 6 modes, 2 of them dynamic: the beam is loaded only through the inertia of its
/// base, so the 4 quasi-static modes stay at zero and the speed is the 2-mode model's.
#[test]
fn frms_quasi_static_modes_carry_no_load_and_keep_the_dynamic_speed() {
    let source = include_str!("../frms.lm");
    let reduced = derive(source, Some(6), Some(2));
    let dynamic = derive(source, Some(2), None);
    let info = reduced.info();
    let algebraic: Vec<&str> = info
        .states
        .iter()
        .filter(|s| s.kind == StateKind::Algebraic)
        .map(|s| s.name.as_str())
        .collect();
    assert_eq!(algebraic, ["w_3", "w_4", "w_5", "w_6"]);
    let times: Vec<f64> = (0..=10).map(|i| 0.01 * f64::from(i)).collect();
    let a = runtime::solve(&reduced, 0.0, 0.1, &times, &config()).expect("runs");
    let b = runtime::solve(&dynamic, 0.0, 0.1, &times, &config()).expect("runs");
    let speed_a = info.output_index("speed_rpm").expect("speed");
    let speed_b = dynamic.info().output_index("speed_rpm").expect("speed");
    let w6 = info.state_index("w_6").expect("w_6");
    for (k, t) in times.iter().enumerate() {
        let (va, vb) = (a.outputs[k][speed_a], b.outputs[k][speed_b]);
        assert!(
            (va - vb).abs() <= 1e-6 * (1.0 + vb.abs()),
            "t = {t}: {va} vs {vb}"
        );
        assert!(a.y[k][w6].abs() < 1e-12, "w_6 = {} at t = {t}", a.y[k][w6]);
    }
}

/// The model file says the same with `quasi_static above K` on the field's basis clause.
#[test]
fn the_field_clause_equals_the_option() {
    let written = TIP_LOAD.replace("modes 6", "modes 6 quasi_static above 0");
    let from_file = derive(&written, None, None);
    let from_option = derive(TIP_LOAD, None, Some(0));
    assert_eq!(from_file.info(), from_option.info());
    let frms = include_str!("../frms.lm").replace("modes 2", "modes 6 quasi_static above 2");
    let kinds = |m: &InterpretedModel| {
        m.info()
            .states
            .iter()
            .map(|s| (s.name.clone(), s.kind))
            .collect::<Vec<_>>()
    };
    assert_eq!(
        kinds(&derive(&frms, None, None)),
        kinds(&derive(include_str!("../frms.lm"), Some(6), Some(2)))
    );
}

/// A mode number that is not one is refused where it is written.
#[test]
fn a_bad_mode_number_is_refused_with_its_place() {
    for (clause, found) in [
        ("modes 6 quasi_static above 65", "found `65`"),
        ("modes 6 quasi_static above L", "found `an expression`"),
    ] {
        let source = TIP_LOAD.replace("modes 6", clause);
        let errors = model_dsl::compile(&source, &DeriveOptions::default()).expect_err("refused");
        let message = &errors[0].message;
        assert!(
            message.starts_with("`quasi_static above` takes a mode number from 0 to 64")
                && message.contains(found),
            "{message}"
        );
        let at = &source[errors[0].primary.span.start..errors[0].primary.span.end];
        assert!(clause.ends_with(at), "{at:?}");
    }
    let source = TIP_LOAD.replace("modes 6", "modes 6 quasi_static 2");
    let errors = model_dsl::compile(&source, &DeriveOptions::default()).expect_err("refused");
    assert!(
        errors[0].message.contains("`above`"),
        "{}",
        errors[0].message
    );
}
