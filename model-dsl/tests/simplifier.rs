//! What the simplifier assumes (`docs/language.md`), through the whole front end: a rewrite
//! that holds only on part of the domain is not made, and one that extends the domain is.

use model_dsl::mechanics::EquationKind;
use model_dsl::{DeriveOptions, System, compile};

/// A mass on a line with the potential `potential` (in J, of `x` in m).
fn model(potential: &str) -> System {
    let source = format!(
        "model m\nparam k = 3 [N]\nparam c = 5 [N/m^2]\nparam mass = 2 [kg]\n\
         coord x [m] = 0.25\n\
         kinetic = 1/2*mass*der(x)^2\npotential = {potential}\n"
    );
    compile(&source, &DeriveOptions::default()).unwrap_or_else(|d| panic!("{potential}: {d:?}"))
}

/// The residual of the equation of motion of `x` at rest at position `x`:
/// mass·ẍ + ∂V/∂x with ẍ = 0, that is ∂V/∂x.
fn force_at(system: &System, x: f64) -> f64 {
    let mut values = vec![0.0; system.pool.n_symbols()];
    for p in &system.params {
        values[p.sym.index()] = p.value;
    }
    let position = system
        .states
        .iter()
        .find(|s| s.name == "x")
        .expect("the position state");
    values[position.y.index()] = x;
    let motion = system
        .equations
        .iter()
        .find(|e| e.kind == EquationKind::Motion)
        .expect("an equation of motion");
    system.pool.eval(motion.residual, &values)
}

#[test]
fn the_square_root_of_a_square_is_the_absolute_value() {
    // V = k·sqrt(x²) = k·|x|: the force ∂V/∂x is k·sign(x), not k (as it would be were
    // sqrt(x²) simplified to x).
    let system = model("k*sqrt(x^2)");
    assert_eq!(force_at(&system, 0.5), 3.0);
    assert_eq!(force_at(&system, -0.5), -3.0);
    // V = c·(x²)^(3/2) = c·|x|³: the force is 3c·x·|x|, not 3c·x².
    let system = model("c*(x^2)^(3/2)");
    assert!((force_at(&system, 0.5) - 3.0 * 5.0 * 0.25).abs() < 1e-12);
    assert!((force_at(&system, -0.5) + 3.0 * 5.0 * 0.25).abs() < 1e-12);
}

#[test]
fn a_whole_power_of_a_square_root_extends_the_domain() {
    // V = k/2·sqrt(x)² is derived as k/2·x: the force is k/2 at every x, also at x < 0 where
    // sqrt(x) is undefined (the documented domain extension).
    let system = model("k/2*sqrt(x)^2");
    assert_eq!(force_at(&system, 0.5), 1.5);
    assert_eq!(force_at(&system, -0.5), 1.5);
}
