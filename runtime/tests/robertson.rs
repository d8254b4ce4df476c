//! Robertson's problem as an ODE and as an index-1 DAE, on [0, 1e5] and on the Test Set's
//! [0, 1e11], at three tolerances, against references and SUNDIALS IDA's work counts.

mod common;

use common::check;
use test_support::robertson;

#[test]
fn robertson_ode_to_1e5() {
    check(&robertson(false, false));
}

#[test]
fn robertson_dae_to_1e5() {
    check(&robertson(true, false));
}

#[test]
fn robertson_ode_to_1e11() {
    check(&robertson(false, true));
}

#[test]
fn robertson_dae_to_1e11() {
    check(&robertson(true, true));
}

/// Without the model's Jacobian the iteration matrix comes from difference quotients
/// (IDA's increments); the accuracy bound holds and the step count stays within a quarter of the
/// analytic run's (the step-size controller reacts to the small Jacobian differences, so the
/// counts are close but not equal).
#[test]
fn robertson_with_difference_quotient_jacobians() {
    for dae in [false, true] {
        let analytic = robertson(dae, false);
        let dq = test_support::Problem {
            model: Box::new(test_support::NoJacobian(test_support::Robertson { dae })),
            ..robertson(dae, false)
        };
        let rtol = 1e-6;
        let (stats_a, _) = test_support::run(&analytic, &test_support::config_for(&analytic, rtol));
        let (stats_dq, error) = test_support::run(&dq, &test_support::config_for(&dq, rtol));
        assert!(error <= 10.0 * rtol, "dae {dae}: error {error:e}");
        assert_eq!(stats_dq.jac_residual_evals, 3 * stats_dq.jacobian_evals);
        let ratio = stats_dq.steps as f64 / stats_a.steps as f64;
        assert!(
            (0.75..=1.25).contains(&ratio),
            "dae {dae}: steps {} vs {}",
            stats_dq.steps,
            stats_a.steps
        );
    }
}
