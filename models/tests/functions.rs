//! The inverse and hyperbolic functions end to end: the code generated for
//! `model-dsl/tests/data/functions.lm` (committed by the codegen tests as
//! `codegen/tests/generated/functions.rs`) compiles and agrees with the interpreter and with
//! finite differences, both run to the same solution, and a model that leaves the domain of
//! `asin` fails with the solver's errors (a non-finite initial residual; at the edge of the
//! domain while stepping, a step size too small) instead of panicking.

mod common;

mod generated {
    include!("../../codegen/tests/generated/functions.rs");
}

use generated::functions;
use model_dsl::DeriveOptions;
use models::interpreted::InterpretedModel;
use models::run::{RunError, RunSettings, simulate};
use runtime::SolveError;

const SOURCE: &str = include_str!("../../model-dsl/tests/data/functions.lm");

fn interpreted() -> InterpretedModel {
    common::interpreted(SOURCE)
}

#[test]
fn compiled_functions_agree_with_the_interpreter() {
    let compiled = functions::Model::new();
    let reference = interpreted();
    common::compare_with_reference("functions", &compiled, &reference, 100, 7);
}

#[test]
fn compiled_and_interpreted_runs_agree() {
    let settings = RunSettings {
        model_name: "functions".to_string(),
        t_end: 2.0,
        every: 0.1,
        ..RunSettings::default()
    };
    let mut compiled = functions::Model::new();
    let mut reference = interpreted();
    let a = common::assert_runs_agree(&mut compiled, &mut reference, &settings);
    // The outputs are what they say: the bob's angle seen from the pivot is φ itself while
    // |φ| < π, and a·sinh(x/a) is the cart's hyperbolic stretch.
    let (phi, angle) = (a.column("phi").unwrap(), a.column("bob_angle").unwrap());
    let (x, stretch) = (a.column("x").unwrap(), a.column("spring_stretch").unwrap());
    for i in 0..phi.len() {
        assert!(phi[i].abs() < 3.0);
        assert!(
            (angle[i] - phi[i]).abs() < 1e-12,
            "{} vs {}",
            angle[i],
            phi[i]
        );
        assert!((stretch[i] - 0.3 * (x[i] / 0.3).sinh()).abs() < 1e-12);
    }
}

/// A spring law through `asin(x/a)` ends at |x| = a; the pushed particle reaches it.
const LEAVES_ASIN: &str = r#"
model leaves_asin "a particle pushed against a spring law asin(x/a) that ends at |x| = a"
param m = 1 [kg] "mass"
param k = 1 [N] "spring force scale"
param F = 2 [N] "push, more than the spring can ever hold (k*pi/2)"
param a = 0.5 [m] "the end of the spring law"
coord x [m] = X0 "position"
kinetic = 1/2*m*der(x)^2
force x = F - k*asin(x/a)
"#;

fn run_leaves_asin(x0: &str) -> RunError {
    let source = LEAVES_ASIN.replace("X0", x0);
    let system = model_dsl::compile(&source, &DeriveOptions::default()).expect("the model derives");
    let mut model = InterpretedModel::new(&system);
    let settings = RunSettings {
        model_name: "leaves_asin".to_string(),
        t_end: 5.0,
        every: 0.01,
        ..RunSettings::default()
    };
    match simulate(&mut model, &settings, None) {
        Ok(_) => panic!("x passes a = 0.5 m before t = 5 s (x0 = {x0}); the run must fail"),
        Err(error) => error,
    }
}

#[test]
fn starting_outside_the_domain_of_asin_is_a_non_finite_initial_residual() {
    let error = run_leaves_asin("1");
    let RunError::Solve { source, .. } = &error else {
        panic!("expected a solver failure, got {error}");
    };
    assert!(
        matches!(source, SolveError::NonFiniteInitialResidual { t, value, .. } if *t == 0.0 && value.is_nan()),
        "{source}"
    );
    assert!(
        source.to_string().contains("equation of motion of x"),
        "{source}"
    );
}

#[test]
fn leaving_the_domain_of_asin_while_stepping_fails_where_it_leaves() {
    let error = run_leaves_asin("0");
    let RunError::Solve {
        source, t_reached, ..
    } = &error
    else {
        panic!("expected a solver failure, got {error}");
    };
    // m·ẍ = F − k·asin(x/a) ≥ F − k·π/2 > 0 pushes x from 0 to a = 0.5 m within
    // √(2·0.5/(2 − π/2)) ≈ 1.53 s at the latest and √(2·0.5/2) ≈ 0.71 s at the earliest.
    assert!(
        (0.6..1.6).contains(t_reached),
        "fails where x reaches a: t = {t_reached} ({source})"
    );
    assert!(
        source.to_string().contains("equation of motion of x"),
        "names the equation: {source}"
    );
    // The trial steps past x = a are NaN and rejected; as asin's slope grows without bound at
    // the edge, the step shrinks to nothing there (the non-finite trials would otherwise end
    // the run as a non-finite residual).
    assert!(
        matches!(
            source,
            SolveError::StepSizeTooSmall { .. } | SolveError::NonFiniteResidual { .. }
        ),
        "{source:?}"
    );
}
