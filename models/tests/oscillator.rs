//! The code generated for a hand-built oscillator (committed by the codegen tests as
//! `codegen/tests/generated/oscillator.rs`) compiles, agrees with the interpreter and with
//! finite differences, and matches a hand calculation.

mod common;

#[path = "../../codegen/tests/common/mod.rs"]
mod systems;

mod generated {
    include!("../../codegen/tests/generated/oscillator.rs");
}

use generated::oscillator;
use models::interpreted::InterpretedModel;
use runtime::DaeModel;

#[test]
fn compiled_oscillator_agrees_with_the_interpreter() {
    let compiled = oscillator::Model::new();
    let reference = InterpretedModel::new(&systems::oscillator());
    common::compare_with_reference("oscillator", &compiled, &reference, 100, 1);
}

#[test]
fn compiled_oscillator_matches_a_hand_calculation() {
    let model = oscillator::Model::new();
    let (t, y, yp) = (0.7, [0.1, -0.4], [0.2, 1.5]);
    let mut out = [0.0; 2];
    model.residual(t, &y, &yp, &mut out);
    let (m, c, k, f, w) = (2.0, 0.3, 50.0, 1.5, 3.0);
    assert_eq!(out[0], yp[0] - y[1]);
    let expected = m * yp[1] + c * y[1] + k * y[0] - f * (w * t).sin();
    assert!(
        (out[1] - expected).abs() < 1e-13,
        "{} vs {expected}",
        out[1]
    );
    let mut y0 = [0.0; 2];
    let mut yp0 = [1.0; 2];
    model.initial_state(0.0, &mut y0, &mut yp0);
    assert_eq!(y0, [f / k, 0.0]);
    assert_eq!(yp0, [0.0, 0.0]);
}

#[test]
fn wrong_lengths_give_nan_not_a_panic() {
    let model = oscillator::Model::new();
    let mut out = [0.0; 2];
    model.residual(0.0, &[1.0], &[0.0, 0.0], &mut out);
    assert!(out.iter().all(|v| v.is_nan()));
    let mut values = [0.0; 5];
    let jacobian = model.jacobian().expect("an analytic Jacobian");
    jacobian.values(0.0, &[0.0; 2], &[0.0; 2], 1.0, &mut values);
    assert!(values.iter().all(|v| v.is_nan()));
}

#[test]
fn parameters_by_index() {
    let mut model = oscillator::Model::new();
    assert_eq!(model.info().n_params(), 5);
    let info = model.info();
    assert_eq!(info.parameters[3].name, "F");
    assert_eq!(
        (info.parameters[2].unit.as_str(), info.parameters[2].default),
        ("N/m", 50.0)
    );
    assert_eq!(info.parameters[2].description, "stiffness");
    assert_eq!(info.state_name(1), "der(x)");
    assert_eq!(info.states[1].unit, "m/s");
    assert_eq!(info.states.len(), 2, "no state beyond the model's");
    assert_eq!(
        (info.outputs[0].name.as_str(), info.outputs[0].unit.as_str()),
        ("energy", "J")
    );
    assert_eq!(model.param(2), 50.0);
    model.set_param(2, 60.0);
    assert_eq!(model.params().k, 60.0);
    assert_eq!(
        model.info().parameters[2].default,
        50.0,
        "the default is the model file's"
    );
    assert!(model.param(9).is_nan());
}

#[test]
fn new_parameter_values_reach_every_evaluation() {
    // `k^(1/3)` is parameter-only and cached by the compiled model, so `set_params` and
    // `with_params` must refresh it.
    let mut reference = InterpretedModel::new(&systems::oscillator());
    reference.set_param(2, 60.0);
    let params = oscillator::Params {
        k: 60.0,
        ..oscillator::Params::default()
    };
    let mut compiled = oscillator::Model::new();
    compiled.set_params(params.clone());
    assert_eq!(compiled.params(), &params);
    common::compare_with_reference("oscillator", &compiled, &reference, 20, 2);
    let compiled = oscillator::Model::with_params(params);
    common::compare_with_reference("oscillator", &compiled, &reference, 20, 3);
}
