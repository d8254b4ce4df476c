//! Every built-in model: the compiled residual, Jacobians and outputs agree with the
//! interpreter on the same model source (to 1e-12 relative, 100 seeded random points) and the
//! Jacobians with central finite differences of the compiled residual (to 1e-6).

mod common;

use model_dsl::DeriveOptions;
use models::interpreted::InterpretedModel;
use models::registry;

/// The interpreter over the registry entry's own embedded source, with its mode count.
fn interpreted(entry: &registry::BuiltinModel) -> InterpretedModel {
    let options = DeriveOptions {
        modes: entry.modes,
        ..DeriveOptions::default()
    };
    let system = model_dsl::compile(entry.source, &options)
        .unwrap_or_else(|_| panic!("the built-in `{}` compiles", entry.name));
    assert_eq!(system.name, entry.name);
    InterpretedModel::new(&system)
}

#[test]
fn every_builtin_agrees_with_the_interpreter_and_finite_differences() {
    assert!(registry::builtin_names().len() >= 7);
    for (seed, entry) in registry::builtin_models().iter().enumerate() {
        let compiled = (entry.make)();
        assert_eq!(compiled.info().n_states(), entry.n_states);
        let reference = interpreted(entry);
        common::compare_with_reference(
            entry.name,
            compiled.as_ref(),
            &reference,
            100,
            seed as u64 + 1,
        );
    }
}

#[test]
fn names_and_selection() {
    let names = registry::builtin_names();
    for expected in [
        "cart_pendulum",
        "dc_motor_arm",
        "frms",
        "frms_paper",
        "pi_motor",
        "rlc",
        "solenoid",
    ] {
        assert!(
            names.contains(&expected),
            "{expected} missing from {names:?}"
        );
    }
    let frms3 = registry::select("frms", Some(3)).expect("frms has a 3-mode variant");
    assert_eq!(frms3.name, "frms_m3");
    assert_eq!(frms3.model, "frms");
    assert!(registry::builtin("frms_m3").is_some());
    assert!(registry::builtin("nope").is_none());
    let error = registry::select("nope", None).expect_err("unknown model");
    assert_eq!(
        error.to_string(),
        "unknown model `nope`; built-in models: bouncing_ball, cart_pendulum, dc_motor_arm, frms, frms_paper, pi_drive, pi_motor, rc_charging, rlc, solenoid, spring_damper_node, transducer"
    );
    let error = registry::select("frms", Some(9)).expect_err("no 9-mode variant");
    assert_eq!(
        error.to_string(),
        "model `frms` has no variant with 9 modes; valid --modes: 1, 2, 3, 4, 5, 6"
    );
    let error = registry::select("rlc", Some(2)).expect_err("rlc has no fields");
    assert!(
        error
            .to_string()
            .starts_with("model `rlc` has no variant with 2 modes; it has no `variants`")
    );
}

#[test]
fn the_comparison_detects_a_parameter_off_by_one_part_in_a_billion() {
    use runtime::DaeModel;
    let entry = registry::builtin_info("rlc").expect("rlc is built in");
    let compiled = (entry.make)();
    let mut reference = interpreted(entry);
    let resistance = reference.param(0);
    reference.set_param(0, resistance * (1.0 + 1e-9));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        common::compare_with_reference("rlc", compiled.as_ref(), &reference, 10, 1);
    }));
    assert!(result.is_err(), "a changed resistance must be noticed");
}

/// Every parameter of `compiled` and `reference` set to `scale` times its value, through
/// `DaeModel::set_param`.
fn scale_every_param(
    compiled: &mut dyn runtime::DaeModel,
    reference: &mut InterpretedModel,
    scale: f64,
) {
    use runtime::DaeModel;
    for param_idx in 0..compiled.info().n_params() {
        let value = scale * compiled.param(param_idx);
        compiled.set_param(param_idx, value);
        reference.set_param(param_idx, value);
        assert_eq!(compiled.param(param_idx), value);
    }
}

#[test]
fn after_set_param_every_builtin_still_agrees_with_the_interpreter() {
    // The compiled models cache their parameter-only subexpressions: a stale cache would keep
    // the old values and disagree with the interpreter at the new ones.
    for (seed, entry) in registry::builtin_models().iter().enumerate() {
        let mut compiled = (entry.make)();
        let mut reference = interpreted(entry);
        scale_every_param(compiled.as_mut(), &mut reference, 1.25);
        common::compare_with_reference(
            entry.name,
            compiled.as_ref(),
            &reference,
            20,
            seed as u64 + 101,
        );
    }
}

#[test]
fn frms_m2_with_a_heavier_nut_and_a_longer_beam_agrees_with_the_interpreter() {
    use runtime::DaeModel;
    let entry = registry::builtin_info("frms_m2").expect("frms_m2 is built in");
    let mut compiled = (entry.make)();
    let mut reference = interpreted(entry);
    for (name, scale) in [("m_e", 3.0), ("L", 1.5)] {
        let param_idx = compiled
            .info()
            .param_index(name)
            .unwrap_or_else(|| panic!("frms_m2 has the parameter `{name}`"));
        let value = scale * compiled.param(param_idx);
        compiled.set_param(param_idx, value);
        reference.set_param(param_idx, value);
    }
    common::compare_with_reference("frms_m2", compiled.as_ref(), &reference, 100, 7);
}

/// The compiled model and the interpreter describe a model with one value: every name, unit,
/// kind, default and description equal, for every built-in model.
#[test]
fn compiled_and_interpreted_models_describe_themselves_alike() {
    for entry in registry::builtin_models() {
        let compiled = (entry.make)();
        let reference = interpreted(entry);
        assert_eq!(
            compiled.info(),
            runtime::DaeModel::info(&reference),
            "{}",
            entry.name
        );
        assert_eq!(compiled.info().name, entry.name);
        assert_eq!(compiled.info().description, entry.description);
    }
}
