//! A simulation that cannot succeed explains itself in the model's terms: the solution of
//! m·ẍ = 4a·x³ (the potential −a·x⁴) escapes to infinity in finite time, and the error names
//! the time, the step, the order and the model's equation that failed.

use model_dsl::DeriveOptions;
use models::interpreted::InterpretedModel;
use models::run::{RunSettings, simulate};

const BLOW_UP: &str = r#"
model blow_up "a particle pushed out by an unbounded quartic potential"
param m = 1 [kg] "mass"
param a = 1 [N/m^3] "strength of the quartic potential"
coord x [m] = 1 "position"
kinetic = 1/2*m*der(x)^2
potential = -a*x^4
"#;

#[test]
fn a_finite_time_blow_up_names_the_equation_of_motion() {
    let system = model_dsl::compile(BLOW_UP, &DeriveOptions::default()).expect("the model derives");
    let mut model = InterpretedModel::new(&system);
    let settings = RunSettings {
        model_name: "blow_up".to_string(),
        t_end: 10.0,
        ..RunSettings::default()
    };
    let error = match simulate(&mut model, &settings, None) {
        Ok(_) => panic!("the solution escapes before t = 10 s; the run must fail"),
        Err(error) => error,
    };
    let t_reached = match &error {
        models::run::RunError::Solve { t_reached, .. } => *t_reached,
        other => panic!("expected a solver failure, got {other}"),
    };
    let chain = {
        let mut text = error.to_string();
        let mut source = std::error::Error::source(&error);
        while let Some(s) = source {
            text.push_str(&format!(": {s}"));
            source = s.source();
        }
        text
    };
    assert!(chain.contains("blow_up"), "names the model: {chain}");
    assert!(
        chain.contains("of x") || chain.contains("`x`") || chain.contains("der(x)"),
        "names the equation or state involved: {chain}"
    );
    // The attempts past the escape time overflow: reported as a residual that is not finite
    // there (the solution grows without bound), with the time.
    assert!(
        chain.contains("is not finite at t =") && chain.contains("grows without bound"),
        "gives the time and the reason: {chain}"
    );
    assert!(chain.contains("(order "), "gives the order: {chain}");
    // Energy conservation gives ½ẋ² = x⁴ − 1, so the escape time is
    // ∫₁^∞ dx/√(2(x⁴ − 1)) = K(1/√2)/2 = 0.927037…; the solver follows the solution up to it.
    assert!(
        (t_reached - 0.927037).abs() < 1e-3,
        "fails at the escape time, not before: {t_reached}"
    );
    assert_eq!(
        chain.matches("equation of motion of x").count(),
        1,
        "each cause is told once: {chain}"
    );
}
