//! Generated loops end to end: the code generated for `codegen/tests/data/loops.lm` (a chain
//! of 24 masses whose interior equations and Jacobian entries the generator writes as loops;
//! committed by the codegen tests as `codegen/tests/generated/loops.rs`) compiles and agrees
//! with the interpreter, which evaluates every equation on its own, and with finite
//! differences; its split G = S + U Wᵀ is its G; both run to the same solution. The same for
//! `codegen/tests/data/window.lm`, whose looped equations each hold a sum over a window of
//! 17 masses.

mod common;

mod generated {
    include!("../../codegen/tests/generated/loops.rs");
    include!("../../codegen/tests/generated/window.rs");
}

use generated::{loops, window};
use models::interpreted::InterpretedModel;
use models::run::RunSettings;
use runtime::DaeModel;

const SOURCE: &str = include_str!("../../codegen/tests/data/loops.lm");

fn interpreted() -> InterpretedModel {
    common::interpreted(SOURCE)
}

#[test]
fn compiled_loops_agree_with_the_interpreter() {
    let compiled = loops::Model::new();
    let reference = interpreted();
    common::compare_with_reference("loops", &compiled, &reference, 20, 3);
}

#[test]
fn the_split_of_the_looped_code_is_its_jacobian() {
    let compiled = loops::Model::new();
    common::assert_split_is_g("loops", &compiled, 10, 5);
}

/// A changed parameter reaches the loops (they read the cached parameter-only values, here
/// the damping coefficient 2ζ√(km)) as it reaches the interpreter.
#[test]
fn changed_parameters_reach_the_loops() {
    let mut compiled = loops::Model::new();
    let mut reference = interpreted();
    for (name, value) in [("zeta", 0.3), ("k3", 1e3), ("m", 0.25)] {
        let index = compiled
            .info()
            .param_index(name)
            .expect("a parameter of the model");
        compiled.set_param(index, value);
        reference.set_param(index, value);
    }
    common::compare_with_reference("loops with other parameters", &compiled, &reference, 5, 9);
}

#[test]
fn compiled_and_interpreted_runs_agree() {
    let settings = RunSettings {
        model_name: "loops".to_string(),
        t_end: 1.0,
        every: 0.05,
        ..RunSettings::default()
    };
    let mut compiled = loops::Model::new();
    let mut reference = interpreted();
    let a = common::assert_runs_agree(&mut compiled, &mut reference, &settings);
    // The chain moves: the first mass starts at 0.3 m/s.
    let tip = a.column("tip").expect("the output tip");
    assert!(tip.iter().any(|&x| x.abs() > 1e-6), "{tip:?}");
}

/// Each looped equation of motion of the window chain has sums over the 17 masses before and
/// after its own: they are evaluated for every row of the loop, not for its first.
#[test]
fn looped_equations_with_sums_agree_with_the_interpreter() {
    let reference = common::interpreted(include_str!("../../codegen/tests/data/window.lm"));
    let compiled = window::Model::new();
    common::compare_with_reference("window", &compiled, &reference, 3, 13);
}
