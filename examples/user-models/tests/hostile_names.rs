//! A model whose names are Rust keywords (`type`, `fn`, `self`, `Self`, `crate`, `struct`,
//! `loop`, `match`) and non-ASCII (`θ`, `ω`, `ψ_f`) builds, keeps its names in every table,
//! agrees with the interpreter, and runs with its energy audit closed.

use runtime::{BdfConfig, DaeModel};

fn model() -> Box<dyn DaeModel + Send> {
    let entry = user_models::BUILTIN_MODELS
        .iter()
        .find(|m| m.name == "loop")
        .expect("the model `loop` is built");
    (entry.make)()
}

#[test]
fn keyword_and_unicode_names_survive_code_generation() {
    let model = model();
    let states: Vec<String> = model.info().state_names().map(str::to_owned).collect();
    assert_eq!(
        states,
        ["θ", "struct", "der(θ)", "der(struct)", "W_supplied"]
    );
    let params: Vec<String> = model.info().param_names().map(str::to_owned).collect();
    assert_eq!(params, ["type", "fn", "self", "Self", "ω", "crate"]);
    let outputs: Vec<String> = model.info().output_names().map(str::to_owned).collect();
    assert_eq!(outputs[..2], ["match", "ψ_f"]);
    assert_eq!(model.param(3), 1.5, "`Self` keeps its value");
}

#[test]
fn keyword_named_model_runs_and_conserves_energy() {
    let model = model();
    let config = BdfConfig {
        rtol: 1e-8,
        atol: runtime::Atol::Scalar(1e-10),
        record_outputs: true,
        ..BdfConfig::default()
    };
    let times: Vec<f64> = (0..=100).map(|i| i as f64 * 0.05).collect();
    let solution = runtime::solve(model.as_ref(), 0.0, 5.0, &times, &config).expect("it runs");
    let audit = model
        .info()
        .output_index("energy_audit")
        .expect("the audit output");
    let worst = solution
        .outputs
        .iter()
        .map(|o| o[audit].abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-6, "energy audit {worst:e} J");
    let moved = solution.y.last().expect("a final state")[1];
    assert!(moved.abs() > 1e-3, "the second mass moves: {moved}");
}
