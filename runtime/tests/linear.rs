//! Linear problems with closed-form solutions: accuracy of a stiff 10-state system, the
//! observed convergence order of every BDF and NDF order, the NDF's error constants, and the
//! interpolated output.

// Dense matrix arithmetic reads more clearly with explicit indices.
#![allow(clippy::needless_range_loop)]

use test_support::dense_jacobian;

use faer::MatMut;
use std::sync::LazyLock;

use runtime::{
    Atol, BdfConfig, DaeModel, Formula, Jacobian, LinearSolverKind, ModelInfo, Solver, solve,
};

/// z′ = S A S⁻¹ z with A block diagonal of five damped rotations [[−a, w], [−w, −a]] and
/// S = I + ½ (superdiagonal): a coupled, stiff (a up to 1000) 10-state system whose solution
/// is z(t) = S y(t) with y_k(t) = e^{−a t} (c cos wt + s sin wt, −c sin wt + s cos wt).
struct Linear10 {
    m: [[f64; 10]; 10],
    s: [[f64; 10]; 10],
}

const DECAY: [f64; 5] = [0.1, 1.0, 10.0, 100.0, 1000.0];
const FREQ: [f64; 5] = [1.0, 2.0, 3.0, 0.5, 5.0];

impl Linear10 {
    fn new() -> Self {
        let mut a = [[0.0; 10]; 10];
        for k in 0..5 {
            let (i, j) = (2 * k, 2 * k + 1);
            a[i][i] = -DECAY[k];
            a[j][j] = -DECAY[k];
            a[i][j] = FREQ[k];
            a[j][i] = -FREQ[k];
        }
        let mut s = [[0.0; 10]; 10];
        let mut s_inv = [[0.0; 10]; 10];
        for i in 0..10 {
            s[i][i] = 1.0;
            if i + 1 < 10 {
                s[i][i + 1] = 0.5;
            }
            // (I + ½N)⁻¹ = Σ_k (−½)^k N^k.
            for j in i..10 {
                s_inv[i][j] = (-0.5_f64).powi((j - i) as i32);
            }
        }
        let mut m = [[0.0; 10]; 10];
        for i in 0..10 {
            for j in 0..10 {
                let mut sum = 0.0;
                for k in 0..10 {
                    for l in 0..10 {
                        sum += s[i][k] * a[k][l] * s_inv[l][j];
                    }
                }
                m[i][j] = sum;
            }
        }
        Self { m, s }
    }

    fn exact(&self, t: f64) -> [f64; 10] {
        let mut y = [0.0; 10];
        for k in 0..5 {
            let e = (-DECAY[k] * t).exp();
            let (c, s) = ((FREQ[k] * t).cos(), (FREQ[k] * t).sin());
            // y_k(0) = (1, 0).
            y[2 * k] = e * c;
            y[2 * k + 1] = -e * s;
        }
        let mut z = [0.0; 10];
        for i in 0..10 {
            z[i] = (0..10).map(|j| self.s[i][j] * y[j]).sum();
        }
        z
    }
}

impl DaeModel for Linear10 {
    fn info(&self) -> &ModelInfo {
        static INFO: LazyLock<ModelInfo> = LazyLock::new(|| ModelInfo::new("linear10", 10));
        &INFO
    }
    fn initial_state(&self, _t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        y0.copy_from_slice(&self.exact(0.0));
        yp0.fill(0.0);
    }
    fn residual(&self, _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        for i in 0..10 {
            out[i] = yp[i] - (0..10).map(|j| self.m[i][j] * y[j]).sum::<f64>();
        }
    }
    fn jacobian(&self) -> Option<&dyn Jacobian> {
        Some(self)
    }
}

impl Linear10 {
    fn dense_jacobian(&self, _t: f64, _y: &[f64], _yp: &[f64], c_j: f64, mut jac: MatMut<'_, f64>) {
        for i in 0..10 {
            for j in 0..10 {
                jac[(i, j)] = -self.m[i][j] + if i == j { c_j } else { 0.0 };
            }
        }
    }
}

dense_jacobian!(Linear10);

fn max_abs_error(y: &[f64], exact: &[f64]) -> f64 {
    y.iter()
        .zip(exact)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

#[test]
fn stiff_linear_system_matches_the_closed_form_at_output_times() {
    let model = Linear10::new();
    let outputs: Vec<f64> = (1..=20).map(|i| 0.5 * i as f64).collect();
    for rtol in [1e-5, 1e-8] {
        let config = BdfConfig {
            rtol,
            atol: Atol::Scalar(rtol * 1e-2),
            ..BdfConfig::default()
        };
        let solution = solve(&model, 0.0, 10.0, &outputs, &config).expect("solves");
        assert_eq!(solution.t.len(), 21, "t0 and the 20 output times");
        let mut worst = 0.0_f64;
        for (t, y) in solution.t.iter().zip(&solution.y) {
            worst = worst.max(max_abs_error(y, &model.exact(*t)));
        }
        // The solution is O(1): the global error stays within a small multiple of rtol.
        assert!(worst < 20.0 * rtol, "rtol {rtol:e}: max error {worst:e}");
        // Output times come from interpolation, not from steps landing on them.
        assert!(solution.statistics.steps > 20);
    }
}

#[test]
fn the_same_problem_without_a_jacobian_uses_difference_quotients() {
    let model = test_support::NoJacobian(Linear10::new());
    let config = BdfConfig {
        rtol: 1e-7,
        atol: Atol::Scalar(1e-9),
        ..BdfConfig::default()
    };
    let solution = solve(&model, 0.0, 5.0, &[], &config).expect("solves");
    let y = solution.y.last().expect("end point");
    assert!(max_abs_error(y, &model.0.exact(5.0)) < 2e-6);
    let stats = &solution.statistics;
    assert_eq!(stats.jac_residual_evals, 10 * stats.jacobian_evals);
}

/// y′ = −10 (y − sin t) + cos t, y(0) = 0, exact y = sin t.
struct Forced;

impl DaeModel for Forced {
    fn info(&self) -> &ModelInfo {
        static INFO: LazyLock<ModelInfo> = LazyLock::new(|| ModelInfo::new("forced", 1));
        &INFO
    }
    fn residual(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        out[0] = yp[0] + 10.0 * (y[0] - t.sin()) - t.cos();
    }
    fn jacobian(&self) -> Option<&dyn Jacobian> {
        Some(self)
    }
}

impl Forced {
    fn dense_jacobian(&self, _t: f64, _y: &[f64], _yp: &[f64], c_j: f64, mut jac: MatMut<'_, f64>) {
        jac[(0, 0)] = 10.0 + c_j;
    }
}

dense_jacobian!(Forced);

/// The end of the [`Forced`] runs.
const FORCED_T_END: f64 = 5.0;

/// Step sizes per order for [`Forced`]: small enough to be asymptotic, large enough that the
/// error stays far above round-off.
const FORCED_STEPS: [f64; 5] = [0.01, 0.02, 0.04, 0.025, 0.05];

/// The signed global error at t = 5 of [`Forced`] with a fixed step h and a pinned order.
fn forced_error(formula: Formula, order: usize, h: f64) -> f64 {
    let config = BdfConfig {
        // Tight weights so that the Newton iteration's own error is negligible.
        rtol: 1e-13,
        atol: Atol::Scalar(1e-13),
        formula,
        fixed_order: Some(order),
        fixed_step: Some(h),
        // Land on t_end: interpolating back would add the interpolant's own O(h^(k+1))
        // error, of comparable size here.
        stop_time: Some(FORCED_T_END),
        ..BdfConfig::default()
    };
    let solution = solve(&Forced, 0.0, FORCED_T_END, &[], &config).expect("solves");
    let stats = &solution.statistics;
    assert_eq!(stats.order_histogram[order..].iter().sum::<usize>(), 0);
    // The order rises by one per step from the second step on.
    assert!(stats.order_histogram[order - 1] + order >= stats.steps);
    solution.y.last().expect("end")[0] - FORCED_T_END.sin()
}

/// [`Forced`] with a fixed step and a pinned order k: the global error at t = 5 must fall like
/// h^k, for the BDF and the NDF alike. The start-up steps (orders 1..k) make errors of lower
/// order, but the problem damps them by e^(−10 t), so at t = 5 only the order-k error remains.
/// The observed order log₂(e(h)/e(h/2)) must be within ±0.3 of k.
#[test]
fn fixed_order_runs_converge_at_their_order() {
    let mut report = String::new();
    for formula in [Formula::Bdf, Formula::Ndf] {
        for order in 1..=5 {
            let h = FORCED_STEPS[order - 1];
            let (e1, e2) = (
                forced_error(formula, order, h).abs(),
                forced_error(formula, order, h / 2.0).abs(),
            );
            let observed = (e1 / e2).log2();
            report.push_str(&format!(
                "{formula:?} order {order}: h {h} e {e1:.3e} -> {e2:.3e}, observed {observed:.2}\n"
            ));
            assert!(
                (observed - order as f64).abs() <= 0.3,
                "{formula:?} order {order}: observed {observed:.3}\n{report}"
            );
        }
    }
}

/// The NDF's point: at the same fixed step its global error is its error constant
/// 1/(k + 1) + κ_k γ_k over BDF's 1/(k + 1), i.e. 1 + (k + 1) κ_k γ_k (Shampine & Reichelt
/// 1997, Table 1: 0.63, 0.50, 0.40, 0.57, 1), with the same sign. [`Forced`]'s error at t = 5
/// is the response to the local truncation errors, so the measured ratio tends to the
/// constants' ratio as h → 0, its deviation falling like h (at orders 2 and 4: 4.1 % and 4.7 %
/// at the steps of the order test halved, 2.0 % and 2.2 % at a quarter). Asserted: within 3 %
/// at a quarter of the order test's steps, and the deviation at least 1.3× smaller than at
/// half of them. At order 5 the NDF is the BDF, to the last bit.
#[test]
fn ndf_errors_are_bdf_errors_times_the_error_constant_ratio() {
    let kappa = [-0.1850, -1.0 / 9.0, -0.0823, -0.0415, 0.0];
    let mut report = String::new();
    for order in 1..=5 {
        let harmonic: f64 = (1..=order).map(|j| 1.0 / j as f64).sum();
        let expected = 1.0 + (order + 1) as f64 * kappa[order - 1] * harmonic;
        let mut deviation = |divisor: f64| {
            let h = FORCED_STEPS[order - 1] / divisor;
            let bdf = forced_error(Formula::Bdf, order, h);
            let ndf = forced_error(Formula::Ndf, order, h);
            let ratio = ndf / bdf;
            report.push_str(&format!(
                "order {order}, h {h}: BDF {bdf:.3e}, NDF {ndf:.3e}, ratio {ratio:.4}, \
                 expected {expected:.4}\n"
            ));
            if order == 5 {
                assert_eq!(ndf.to_bits(), bdf.to_bits(), "order 5 NDF is BDF");
            }
            (ratio / expected - 1.0).abs()
        };
        let (coarse, fine) = (deviation(2.0), deviation(4.0));
        assert!(fine <= 0.03, "order {order}: {fine:.4}\n{report}");
        assert!(
            order == 5 || fine * 1.3 <= coarse,
            "order {order}: deviation {coarse:.4} -> {fine:.4} does not fall like h\n{report}"
        );
    }
    println!("{report}");
}

#[test]
fn step_to_returns_interpolated_values_and_keeps_going() {
    let model = Linear10::new();
    let config = BdfConfig {
        rtol: 1e-8,
        atol: Atol::Scalar(1e-10),
        ..BdfConfig::default()
    };
    let mut solver = Solver::new(&model, 0.0, &config).expect("set up");
    let mut y = vec![0.0; 10];
    let mut yp = vec![0.0; 10];
    for i in 1..=10 {
        let t = 0.3 * i as f64;
        solver.step_to(t).expect("steps");
        assert_eq!(solver.t(), t);
        assert!(solver.t_internal() >= t);
        assert!(max_abs_error(solver.y(), &model.exact(t)) < 1e-6);
        // The interpolant's derivative satisfies the ODE to the same accuracy.
        solver
            .interpolate(t, &mut y, &mut yp)
            .expect("inside the last step");
        let mut res = vec![0.0; 10];
        model.residual(t, &y, &yp, &mut res);
        assert!(res.iter().all(|r| r.abs() < 1e-4), "residual {res:?}");
    }
    // Interpolating far behind the last step is refused.
    let err = solver
        .interpolate(0.1, &mut y, &mut yp)
        .expect_err("outside");
    assert!(
        err.to_string().starts_with("cannot interpolate at t = 0.1"),
        "{err}"
    );
}

#[test]
fn the_sparse_lu_matches_the_dense_lu_on_the_heat_equation() {
    let model = test_support::Heat::new(100);
    let run = |kind: LinearSolverKind| {
        let config = BdfConfig {
            rtol: 1e-7,
            atol: Atol::Scalar(1e-9),
            linear_solver: kind,
            ..BdfConfig::default()
        };
        let solver = Solver::new(&model, 0.0, &config).expect("set up");
        let sparse = solver.uses_sparse_lu();
        let solution = solve(&model, 0.0, 0.1, &[0.05], &config).expect("solves");
        (sparse, solution)
    };
    let (dense_used_sparse, dense) = run(LinearSolverKind::Dense);
    let (auto_used_sparse, sparse) = run(LinearSolverKind::Auto);
    assert!(
        !dense_used_sparse && auto_used_sparse,
        "n = 100 with a pattern picks sparse"
    );
    for (t, (yd, ys)) in dense.t.iter().zip(dense.y.iter().zip(&sparse.y)) {
        let exact = model.exact(*t);
        assert!(max_abs_error(ys, &exact) < 1e-5, "t = {t}");
        // Same method, different pivoting: the two runs agree far below the tolerance.
        assert!(max_abs_error(ys, yd) < 1e-9, "t = {t}");
    }
    let (sd, ss) = (&dense.statistics, &sparse.statistics);
    assert_eq!(
        (sd.steps, sd.lu_factorizations),
        (ss.steps, ss.lu_factorizations)
    );
}

/// Difference quotients on a known pattern: the heat equation's tridiagonal G is coloured into
/// three groups of columns, so every matrix costs three residuals instead of n (Curtis, Powell &
/// Reid), and the run matches the analytic-Jacobian run closely (the quotients of a linear
/// residual are exact up to round-off) and the closed form.
#[test]
fn coloured_difference_quotients_cost_three_residuals_per_matrix_on_a_tridiagonal_pattern() {
    let n = 200;
    let heat = test_support::Heat::new(n);
    let coloured = test_support::PatternOnly(test_support::Heat::new(n));
    let config = BdfConfig {
        rtol: 1e-8,
        atol: Atol::Scalar(1e-10),
        linear_solver: LinearSolverKind::Sparse,
        ..BdfConfig::default()
    };
    let times = [0.02, 0.05];
    let analytic = solve(&heat, 0.0, 0.05, &times, &config).expect("solves");
    let dq = solve(&coloured, 0.0, 0.05, &times, &config).expect("solves");
    let stats = &dq.statistics;
    assert!(stats.jacobian_evals > 0);
    assert_eq!(
        stats.jac_residual_evals,
        3 * stats.jacobian_evals,
        "{stats}"
    );
    assert_eq!(analytic.statistics.jac_residual_evals, 0);
    for (k, &t) in times.iter().enumerate() {
        let exact = heat.exact(t);
        let scale = exact.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        assert!(
            max_abs_error(&dq.y[k + 1], &exact) < 1e-6 * scale,
            "t = {t}"
        );
        assert!(
            max_abs_error(&dq.y[k + 1], &analytic.y[k + 1]) < 1e-8 * scale,
            "t = {t}"
        );
    }
}

/// The heat equation with a full pattern reported (every entry "structurally non-zero"): the
/// LU factors of such a pattern fill the whole triangle, so the automatic choice must keep
/// the dense LU; asking for the sparse one still gets it.
#[test]
fn auto_keeps_the_dense_lu_when_the_factors_would_fill() {
    struct FullPattern(test_support::Heat);
    impl DaeModel for FullPattern {
        fn info(&self) -> &ModelInfo {
            self.0.info()
        }
        fn initial_state(&self, t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
            self.0.initial_state(t0, y0, yp0);
        }
        fn residual(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
            self.0.residual(t, y, yp, out);
        }
        fn jacobian(&self) -> Option<&dyn Jacobian> {
            Some(self)
        }
    }

    impl FullPattern {
        fn dense_jacobian(
            &self,
            t: f64,
            y: &[f64],
            yp: &[f64],
            c_j: f64,
            mut jac: MatMut<'_, f64>,
        ) {
            let pattern = self.0.pattern();
            let mut values = vec![0.0; pattern.nnz()];
            self.0.values(t, y, yp, c_j, &mut values);
            jac.fill(0.0);
            for ((i, j), v) in pattern.entries().zip(values) {
                jac[(i, j)] = v;
            }
        }
    }

    dense_jacobian!(FullPattern);
    let model = FullPattern(test_support::Heat::new(100));
    let uses_sparse = |kind: LinearSolverKind| {
        let config = BdfConfig {
            linear_solver: kind,
            ..BdfConfig::default()
        };
        Solver::new(&model, 0.0, &config)
            .expect("set up")
            .uses_sparse_lu()
    };
    assert!(!uses_sparse(LinearSolverKind::Auto));
    assert!(uses_sparse(LinearSolverKind::Sparse));
    // The same equations with their true (tridiagonal) pattern go sparse.
    let config = BdfConfig::default();
    let heat = test_support::Heat::new(100);
    assert!(
        Solver::new(&heat, 0.0, &config)
            .expect("set up")
            .uses_sparse_lu()
    );
}
