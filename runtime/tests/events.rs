//! Root finding, consistent initial values, stop times, step limits and every error the solver
//! reports (with their exact messages).

use test_support::dense_jacobian;

use faer::MatMut;
use std::sync::LazyLock;

use runtime::{
    Atol, BdfConfig, DaeModel, Jacobian, ModelInfo, RootDirection, RootFunctions, SolveError,
    Solver, StepOutcome, solve, solve_with_roots,
};

/// A model from a residual closure, with optional algebraic components and a Jacobian.
struct Closure<F> {
    info: ModelInfo,
    residual: F,
    y0: Vec<f64>,
    yp0: Vec<f64>,
}

impl<F: Fn(f64, &[f64], &[f64], &mut [f64])> Closure<F> {
    fn new(y0: &[f64], residual: F) -> Self {
        Self {
            info: ModelInfo::new("closure", y0.len()),
            residual,
            y0: y0.to_vec(),
            yp0: vec![0.0; y0.len()],
        }
    }
}

impl<F: Fn(f64, &[f64], &[f64], &mut [f64])> DaeModel for Closure<F> {
    fn info(&self) -> &ModelInfo {
        &self.info
    }
    fn initial_state(&self, _t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        y0.copy_from_slice(&self.y0);
        yp0.copy_from_slice(&self.yp0);
    }
    fn residual(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        (self.residual)(t, y, yp, out)
    }
}

fn tight() -> BdfConfig {
    BdfConfig {
        rtol: 1e-10,
        atol: Atol::Scalar(1e-10),
        ..BdfConfig::default()
    }
}

#[test]
fn a_linear_decay_crosses_one_half_at_t_one_half() {
    // y′ = −1, y(0) = 1, g = y − 0.5: the crossing is at t = 0.5, falling.
    let model = Closure::new(&[1.0], |_t, _y, yp, out| out[0] = yp[0] + 1.0);
    let roots = RootFunctions::new(1, |_t, y, _yp, g| g[0] = y[0] - 0.5);
    let solution =
        solve_with_roots(&model, 0.0, 2.0, &[], &BdfConfig::default(), roots).expect("solves");
    assert_eq!(solution.roots.len(), 1);
    let event = solution.roots[0];
    assert!((event.t - 0.5).abs() < 1e-10, "root at {}", event.t);
    assert_eq!(event.root_idx, 0);
    assert_eq!(event.direction, RootDirection::Falling);
    // Recording only: the integration went on to t_end.
    assert_eq!(solution.t.last(), Some(&2.0));
}

#[test]
fn a_falling_ball_hits_the_ground_at_the_exact_time() {
    // h′ = v, v′ = −g from h = 10 at rest: h = 0 at t = sqrt(2 · 10 / g).
    const G: f64 = 9.81;
    let model = Closure::new(&[10.0, 0.0], |_t, y, yp, out| {
        out[0] = yp[0] - y[1];
        out[1] = yp[1] + G;
    });
    let roots = RootFunctions::new(1, |_t, y, _yp, g| g[0] = y[0]);
    let config = BdfConfig {
        stop_at_root: true,
        ..tight()
    };
    let solution = solve_with_roots(&model, 0.0, 5.0, &[], &config, roots).expect("solves");
    let t_hit = (2.0 * 10.0 / G).sqrt();
    let event = solution.roots[0];
    assert!((event.t - t_hit).abs() < 1e-10, "{} vs {t_hit}", event.t);
    assert_eq!(event.direction, RootDirection::Falling);
    // Stopping at the root: the last recorded point is the root, with h ≈ 0 and v = −g t.
    assert_eq!(solution.t.last(), Some(&event.t));
    let y = solution.y.last().expect("root point");
    assert!(
        y[0].abs() < 1e-8 && (y[1] + G * t_hit).abs() < 1e-8,
        "{y:?}"
    );
}

#[test]
fn directions_filter_crossings_and_several_functions_are_tracked() {
    // y = sin t: g0 = y crosses zero at π (falling) and 2π (rising); g1 = t − 1 rises at 1.
    let model = Closure::new(&[0.0], |t, _y, yp, out| out[0] = yp[0] - t.cos());
    let roots = RootFunctions::new(2, |t, y, _yp, g| {
        g[0] = y[0];
        g[1] = t - 1.0;
    })
    .with_directions(&[RootDirection::Rising, RootDirection::Both]);
    let config = BdfConfig {
        rtol: 1e-9,
        atol: Atol::Scalar(1e-9),
        ..BdfConfig::default()
    };
    let solution = solve_with_roots(&model, 0.0, 7.0, &[], &config, roots).expect("solves");
    let found: Vec<(usize, RootDirection)> = solution
        .roots
        .iter()
        .map(|e| (e.root_idx, e.direction))
        .collect();
    assert_eq!(
        found,
        [(1, RootDirection::Rising), (0, RootDirection::Rising)],
        "{:?}",
        solution.roots
    );
    assert!((solution.roots[0].t - 1.0).abs() < 1e-10);
    assert!((solution.roots[1].t - 2.0 * std::f64::consts::PI).abs() < 1e-7);
}

#[test]
fn step_to_stops_at_roots_and_continues_past_them() {
    let model = Closure::new(&[0.0], |t, _y, yp, out| out[0] = yp[0] - t.cos());
    let config = BdfConfig {
        stop_at_root: true,
        ..tight()
    };
    let mut solver = Solver::new(&model, 0.0, &config).expect("set up");
    solver.set_roots(RootFunctions::new(1, |_t, y, _yp, g| g[0] = y[0]));
    let mut hits = Vec::new();
    loop {
        match solver.step_to(10.0).expect("steps") {
            StepOutcome::Root { t } => hits.push(t),
            StepOutcome::Reached { .. } => break,
            other => panic!("unexpected {other:?}"),
        }
    }
    // sin t = 0 at π, 2π and 3π inside (0, 10].
    assert_eq!(hits.len(), 3, "{hits:?}");
    for (k, t) in hits.iter().enumerate() {
        assert!(
            (t - (k + 1) as f64 * std::f64::consts::PI).abs() < 1e-8,
            "{t}"
        );
    }
}

/// Robertson as a DAE whose algebraic y3(0) guess (0.5) violates y1 + y2 + y3 = 1.
#[test]
fn inconsistent_algebraic_initial_values_are_corrected() {
    let mut model = Closure::new(
        &[1.0, 0.0, 0.5],
        |_t, y: &[f64], yp: &[f64], out: &mut [f64]| {
            out[0] = yp[0] + 0.04 * y[0] - 1e4 * y[1] * y[2];
            out[1] = yp[1] - 0.04 * y[0] + 1e4 * y[1] * y[2] + 3e7 * y[1] * y[1];
            out[2] = y[0] + y[1] + y[2] - 1.0;
        },
    );
    model.info = model.info.clone().with_algebraic(&[2]);
    let solver = Solver::new(&model, 0.0, &BdfConfig::default()).expect("consistent");
    let (y, yp) = (solver.y(), solver.yp());
    assert_eq!(&y[..2], &[1.0, 0.0], "differential components are kept");
    assert!(y[2].abs() < 1e-12, "y3 = {}", y[2]);
    assert!(
        (yp[0] + 0.04).abs() < 1e-12 && (yp[1] - 0.04).abs() < 1e-12,
        "{yp:?}"
    );
    assert!(solver.statistics().ic_residual_evals > 0);
}

#[test]
fn a_nonlinear_algebraic_guess_is_corrected_without_a_jacobian() {
    // y1 = exp(y0) must hold; the guess y1 = 0 is far off.
    let mut model = Closure::new(&[0.5, 0.0], |_t, y: &[f64], yp: &[f64], out: &mut [f64]| {
        out[0] = yp[0] - y[1];
        out[1] = y[1] - y[0].exp();
    });
    model.info = model.info.clone().with_algebraic(&[1]);
    let solver = Solver::new(&model, 0.0, &BdfConfig::default()).expect("consistent");
    let e = 0.5_f64.exp();
    assert!((solver.y()[1] - e).abs() < 1e-9 && (solver.yp()[0] - e).abs() < 1e-9);
}

#[test]
fn impossible_initial_values_name_the_equation() {
    // y1² + 1 = 0 has no real solution.
    let mut model = Closure::new(&[0.0, 1.0], |_t, y: &[f64], yp: &[f64], out: &mut [f64]| {
        out[0] = yp[0] - y[1];
        out[1] = y[1] * y[1] + 1.0;
    });
    model.info = model.info.clone().with_algebraic(&[1]);
    model.info = model
        .info
        .clone()
        .with_equation_names(&["velocity", "impossible constraint"]);
    let err = Solver::new(&model, 0.0, &BdfConfig::default())
        .err()
        .expect("no consistent values exist");
    let SolveError::InconsistentInitialValues { ref equations, .. } = err else {
        panic!("{err:?}");
    };
    // The impossible equation leads the list (largest residual first); the other equation's
    // residual is a by-product of the damped iteration and may be listed after it.
    assert_eq!(equations[0].eqn_idx, 1, "{err}");
    assert!(equations[0].residual >= 1.0, "y1² + 1 ≥ 1");
    let message = err.to_string();
    assert!(
        message.starts_with("cannot make the initial values consistent at t = 0 after ")
            && message.contains("; inconsistent equations: `impossible constraint` (F[1] = "),
        "{message}"
    );
}

#[test]
fn an_undetermined_algebraic_state_is_reported() {
    // y1 is algebraic but appears in no equation.
    let mut model = Closure::new(&[1.0, 0.0], |_t, y: &[f64], yp: &[f64], out: &mut [f64]| {
        out[0] = yp[0] + y[0];
        out[1] = y[0] - 1.0;
    });
    model.info = model.info.clone().with_algebraic(&[1]);
    model.info = model.info.clone().with_equation_names(&["decay", "pin"]);
    let err = Solver::new(&model, 0.0, &BdfConfig::default())
        .err()
        .expect("singular");
    assert_eq!(
        err.to_string(),
        "cannot make the initial values consistent at t = 0: the matrix of ∂F/∂y′ (differential \
         columns) and ∂F/∂y (algebraic columns) is singular at column 1 (`y[1]`), pivot row 1 \
         (`pin`)"
    );
}

#[test]
fn a_non_finite_residual_is_reported_with_time_step_order_and_equation() {
    let mut model = Closure::new(&[1.0, 1.0], |t, y: &[f64], yp: &[f64], out: &mut [f64]| {
        out[0] = yp[0] + y[0];
        out[1] = if t > 0.0 { f64::NAN } else { yp[1] + y[1] };
    });
    model.info = model.info.clone().with_equation_names(&["first", "second"]);
    let config = BdfConfig {
        initial_step: Some(0.1),
        ..BdfConfig::default()
    };
    let err = solve(&model, 0.0, 1.0, &[], &config).expect_err("fails");
    // Ten attempts, each with a quarter of the previous step: h = 0.1 · 0.25⁹.
    assert_eq!(
        err,
        SolveError::NonFiniteResidual {
            t: 0.1 * 0.25f64.powi(9),
            h: 0.1 * 0.25f64.powi(9),
            order: 1,
            component: 1,
            equation: "second".to_string(),
        }
    );
    assert_eq!(
        err.to_string(),
        "residual of equation 1 (`second`) is not finite at t = 0.0000003814697265625, \
         h = 3.814697265625e-7 (order 1): the model is not defined there or its solution grows \
         without bound (a square root or logarithm of a negative value, a division by zero, an \
         overflow?)"
    );
}

/// A residual that is NaN only beyond t = 0.5 (a square root of 0.5 − t): the steps shrink
/// towards 0.5 with error-test failures between the non-finite attempts, until the step size
/// reaches the round-off limit. That is still reported as a non-finite residual at a time past
/// 0.5, not as "step size too small".
#[test]
fn a_residual_undefined_beyond_a_time_is_reported_as_not_finite() {
    let model = Closure::new(&[0.0], |t, _y: &[f64], yp: &[f64], out: &mut [f64]| {
        out[0] = yp[0] - (0.5 - t).sqrt();
    });
    let err = solve(&model, 0.0, 1.0, &[], &BdfConfig::default()).expect_err("fails at 0.5");
    let SolveError::NonFiniteResidual { t, component, .. } = err else {
        panic!("expected a non-finite residual, got {err:?}: {err}");
    };
    assert_eq!(component, 0);
    assert!(t > 0.5 && t < 0.5 + 1e-6, "{t}");
    assert!(
        err.to_string().contains("the model is not defined there"),
        "{err}"
    );
}

#[test]
fn a_singular_iteration_matrix_is_reported_with_the_pivot() {
    struct Degenerate;
    impl DaeModel for Degenerate {
        fn info(&self) -> &ModelInfo {
            static INFO: LazyLock<ModelInfo> = LazyLock::new(|| {
                ModelInfo::new("degenerate", 2).with_equation_names(&["decay", "cube"])
            });
            &INFO
        }
        fn initial_state(&self, _t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
            y0.copy_from_slice(&[1.0, 0.0]);
            yp0.copy_from_slice(&[-1.0, 0.0]);
        }
        fn residual(&self, _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
            out[0] = yp[0] + y[0];
            out[1] = y[1] * y[1] * y[1];
        }
        fn jacobian(&self) -> Option<&dyn Jacobian> {
            Some(self)
        }
    }

    impl Degenerate {
        fn dense_jacobian(
            &self,
            _t: f64,
            y: &[f64],
            _yp: &[f64],
            c_j: f64,
            mut jac: MatMut<'_, f64>,
        ) {
            jac[(0, 0)] = c_j + 1.0;
            jac[(0, 1)] = 0.0;
            jac[(1, 0)] = 0.0;
            jac[(1, 1)] = 3.0 * y[1] * y[1];
        }
    }

    dense_jacobian!(Degenerate);
    let config = BdfConfig {
        calc_ic: false,
        initial_step: Some(0.1),
        ..BdfConfig::default()
    };
    let err = solve(&Degenerate, 0.0, 1.0, &[], &config).expect_err("singular");
    assert_eq!(
        err.to_string(),
        "iteration matrix singular at t = 0, h = 3.814697265625e-7 (order 1): zero pivot in \
         column 1 (`y[1]`), pivot row `cube`"
    );
}

#[test]
fn bad_input_is_rejected_before_stepping() {
    let model = test_support::Robertson { dae: false };
    let with = |f: &dyn Fn(&mut BdfConfig)| {
        let mut config = BdfConfig::default();
        f(&mut config);
        Solver::new(&model, 0.0, &config)
            .err()
            .expect("rejected")
            .to_string()
    };
    assert_eq!(
        with(&|c| c.rtol = -1.0),
        "invalid rtol: -1.0 (must be positive and finite)"
    );
    assert_eq!(
        with(&|c| c.atol = Atol::Vector(vec![1e-6, 0.0, 1e-6])),
        "invalid atol[1]: 0.0 (must be positive and finite)"
    );
    assert_eq!(
        with(&|c| c.atol = Atol::Vector(vec![1e-6; 2])),
        "atol has length 2, the model has 3 states"
    );
    assert_eq!(
        with(&|c| c.tolerance_fraction = 1.5),
        "invalid tolerance_fraction: 1.5 (must lie in (0, 1]; 1 is IDA's setting)"
    );
    assert_eq!(
        with(&|c| c.max_order = 6),
        "invalid max_order: 6 (orders must be in 1..=5, counts positive)"
    );
    let err =
        Solver::with_initial_values(&model, 0.0, &[1.0, 0.0], &[0.0; 3], &BdfConfig::default())
            .err()
            .expect("rejected");
    assert_eq!(err.to_string(), "y0 has length 2, the model has 3 states");
    let err = solve(&model, 0.0, 1.0, &[0.5, 0.25], &BdfConfig::default()).expect_err("unordered");
    assert_eq!(
        err.to_string(),
        "invalid output time 0.25 (the solver is at t = 0.5)"
    );
}

#[test]
fn the_step_limit_is_an_error() {
    let model = test_support::Robertson { dae: false };
    let config = BdfConfig {
        max_steps: 10,
        ..BdfConfig::default()
    };
    let err = solve(&model, 0.0, 1e5, &[], &config).expect_err("too many steps");
    let SolveError::TooManySteps { t, max_steps: 10 } = err else {
        panic!("{err:?}");
    };
    assert!(t > 0.0 && t < 1e5);
    assert!(
        err.to_string()
            .starts_with("maximum number of steps (10) reached at t = ")
    );
}

#[test]
fn the_stop_time_is_never_passed_and_the_maximum_step_is_respected() {
    let model = Closure::new(&[1.0], |_t, y, yp, out| out[0] = yp[0] + y[0]);
    let config = BdfConfig {
        stop_time: Some(0.75),
        max_step: 0.01,
        record_every_step: true,
        ..BdfConfig::default()
    };
    let solution = solve(&model, 0.0, 2.0, &[0.5], &config).expect("solves");
    assert_eq!(solution.t.last(), Some(&0.75), "ends at the stop time");
    assert!(solution.t.contains(&0.5), "the output time is recorded");
    for pair in solution.t.windows(2) {
        assert!(
            pair[1] > pair[0] && pair[1] - pair[0] <= 0.01 + 1e-15,
            "{pair:?}"
        );
    }
    let last = solution.y.last().expect("end")[0];
    assert!((last - (-0.75_f64).exp()).abs() < 1e-5);
    // Every internal step is recorded, plus t0 and the output time.
    assert_eq!(solution.t.len(), solution.statistics.steps + 2);
}

#[test]
fn step_to_reports_the_stop_time() {
    let model = Closure::new(&[1.0], |_t, y, yp, out| out[0] = yp[0] + y[0]);
    let config = BdfConfig {
        stop_time: Some(0.3),
        ..BdfConfig::default()
    };
    let mut solver = Solver::new(&model, 0.0, &config).expect("set up");
    assert_eq!(
        solver.step_to(0.2).expect("steps"),
        StepOutcome::Reached { t: 0.2 }
    );
    assert!(solver.t_internal() <= 0.3);
    assert_eq!(
        solver.step_to(1.0).expect("steps"),
        StepOutcome::StopTime { t: 0.3 }
    );
    assert_eq!(solver.t_internal(), 0.3);
    assert!((solver.y()[0] - (-0.3_f64).exp()).abs() < 1e-5);
    // A later stop time lets the integration continue.
    solver.set_stop_time(Some(0.8)).expect("ahead");
    assert_eq!(
        solver.step_to(1.0).expect("steps"),
        StepOutcome::StopTime { t: 0.8 }
    );
    assert!(
        solver.set_stop_time(Some(0.5)).is_err(),
        "behind the solver"
    );
    solver.set_stop_time(None).expect("removed");
    assert_eq!(
        solver.step_to(1.0).expect("steps"),
        StepOutcome::Reached { t: 1.0 }
    );
}

#[test]
fn suppressing_algebraic_components_in_the_error_test_keeps_the_dae_accurate() {
    let problem = test_support::robertson(true, false);
    let mut config = test_support::config_for(&problem, 1e-6);
    config.suppress_algebraic = true;
    let solution = solve(problem.model.as_ref(), 0.0, problem.t_end, &[], &config).expect("solves");
    let error = test_support::mixed_error(
        solution.y.last().expect("end"),
        &problem.reference,
        &problem.scale,
    );
    assert!(error < 1e-5, "error {error:e}");
    // The algebraic y3 still satisfies the constraint.
    let y = solution.y.last().expect("end");
    assert!((y[0] + y[1] + y[2] - 1.0).abs() < 1e-12);
}

#[test]
fn outputs_and_derivatives_are_recorded_when_asked() {
    struct WithOutput;
    impl DaeModel for WithOutput {
        fn info(&self) -> &ModelInfo {
            static INFO: LazyLock<ModelInfo> =
                LazyLock::new(|| ModelInfo::new("with_output", 1).with_outputs(&["y + der(y)"]));
            &INFO
        }
        fn initial_state(&self, _t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
            y0[0] = 1.0;
            yp0[0] = 0.0;
        }
        fn residual(&self, _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
            out[0] = yp[0] + y[0];
        }
        fn outputs(&self, _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
            out[0] = y[0] + yp[0];
        }
    }
    let config = BdfConfig {
        record_yp: true,
        record_outputs: true,
        rtol: 1e-8,
        atol: Atol::Scalar(1e-10),
        ..BdfConfig::default()
    };
    let solution = solve(&WithOutput, 0.0, 1.0, &[0.25, 0.5], &config).expect("solves");
    assert_eq!(solution.t, [0.0, 0.25, 0.5, 1.0]);
    assert_eq!(solution.yp.len(), 4);
    for ((y, yp), out) in solution.y.iter().zip(&solution.yp).zip(&solution.outputs) {
        // y′ = −y, so the output y + y′ vanishes up to the interpolation error.
        assert!((y[0] + yp[0]).abs() < 1e-6 && (out[0] - (y[0] + yp[0])).abs() < 1e-15);
    }
}

#[test]
fn repeated_error_test_failures_are_reported() {
    // A first step of 1 on y′ = −y at rtol 1e-10 cannot pass the error test.
    let model = Closure::new(&[1.0], |_t, y, yp, out| out[0] = yp[0] + y[0]);
    let config = BdfConfig {
        initial_step: Some(1.0),
        max_error_test_failures: 1,
        ..tight()
    };
    let err = solve(&model, 0.0, 10.0, &[], &config).expect_err("fails");
    assert_eq!(
        err.to_string(),
        "local error test failed at t = 0 (1 failed attempts, last h = 1e0, order 1); worst component \
         0 (`F[0]`)"
    );
}

#[test]
fn repeated_newton_failures_are_reported() {
    // One Newton iteration per attempt cannot converge on y′ = −y³ from y = 10 with h = 1.
    let model = Closure::new(&[10.0], |_t, y, yp, out| {
        out[0] = yp[0] + y[0] * y[0] * y[0]
    });
    let config = BdfConfig {
        initial_step: Some(1.0),
        max_newton_iters: 1,
        max_convergence_failures: 1,
        calc_ic: true,
        ..tight()
    };
    let err = solve(&model, 0.0, 10.0, &[], &config).expect_err("fails");
    let SolveError::ConvergenceFailures {
        t,
        h,
        order,
        failures,
        component,
        ref equation,
    } = err
    else {
        panic!("{err:?}");
    };
    assert_eq!((t, order, failures, component), (0.0, 1, 1, 0));
    assert_eq!(equation, "F[0]");
    assert!(h > 0.0 && h <= 1.0);
    assert!(
        err.to_string().starts_with(
            "Newton iteration did not converge at t = 0 (1 failed attempts, last h = "
        )
    );
}

#[test]
fn a_step_below_the_round_off_of_t_is_reported() {
    // At t = 1e10 a step can shrink only to about 1e-5 before t + h rounds to t; the rate
    // jumps by 1e20 past t0, so every step across fails the error test and is cut until that
    // limit. (A residual that is not finite past t0 is reported as such instead: see
    // `a_residual_undefined_beyond_a_time_is_reported_as_not_finite`.)
    let t0 = 1e10;
    let model = Closure::new(&[1.0], move |t, y, yp, out| {
        out[0] = yp[0] + y[0] - if t > t0 { 1e20 } else { 0.0 };
    });
    let config = BdfConfig {
        initial_step: Some(1e-3),
        ..BdfConfig::default()
    };
    let err = solve(&model, t0, t0 + 1.0, &[], &config).expect_err("fails");
    let SolveError::StepSizeTooSmall { t, h, order, .. } = err else {
        panic!("{err:?}");
    };
    assert_eq!((t, order), (t0, 1));
    assert!(h <= 10.0 * f64::EPSILON * t0, "h = {h:e}");
    assert!(
        err.to_string().starts_with("step size ")
            && err
                .to_string()
                .contains(" too small at t = 10000000000 (order 1)"),
        "{err}"
    );
}

#[test]
fn a_model_info_without_an_equation_name_per_state_is_refused() {
    let mut model = Closure::new(&[1.0], |_t, y: &[f64], yp: &[f64], out: &mut [f64]| {
        out[0] = yp[0] + y[0]
    });
    model.info.equations.clear();
    let err = Solver::new(&model, 0.0, &BdfConfig::default())
        .err()
        .expect("refused");
    assert_eq!(
        err.to_string(),
        "model `closure` names 0 equations for 1 states"
    );
}
