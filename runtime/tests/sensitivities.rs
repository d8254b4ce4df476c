//! Forward sensitivities ([`Solver::with_sensitivities`]) against closed forms and finite
//! differences: a decay with a parameter-dependent initial value and an input column, a damped
//! oscillator (closed form differentiated by dual numbers), an index-1 DAE whose algebraic
//! sensitivity and output sensitivity are checked against central differences of two runs,
//! a restart at stop times, and the errors for what is not supported.
//!
//! Measured (rtol 1e-8, atol 1e-10; the largest error over 101 samples relative to the largest
//! |s| of that sensitivity; printed with `--nocapture`): the decay's (s_k, s_y₀, s_u) 5.4e-8,
//! 4.2e-9, 4.3e-9 without error control (186 steps) and 1.1e-8, 9.4e-10, 9.4e-10 with it (328
//! steps); the oscillator's (s_ω, s_ζ, s_x₀) 9.9e-8, 9.7e-8, 2.8e-8 without (743 steps) and
//! 1.2e-7, 1.2e-7, 3.3e-8 with it (764 steps). So rtol 1e-8 gives 1e-6 relative without error
//! control, the default. The DAE's s and dg/dp agree with central differences (δ = 1e-4 p, runs
//! at rtol 1e-13) to 6.8e-8 and 4.2e-8; with the difference runs at rtol 1e-11 the differences
//! themselves are off by 1e-6 (ours at rtol 1e-10 and 1e-12 agree to 9 digits).
//!
//! Cost (the oscillator at rtol 1e-8, 3 sensitivities, printed by
//! `oscillator_matches_closed_form`): without error control the run takes the state's 743 steps,
//! 759 linear solves and 31 factorisations unchanged, plus 746 evaluations of ∂F/∂y, ∂F/∂y′,
//! ∂F/∂p and 2316 sensitivity linear solves (1.04 per step and sensitivity) with the same
//! factorisations: 3075 linear solves and 31 LUs in all, where the N + 1 = 4 runs of forward
//! differences take 4 × 759 = 3036 linear solves, 4 × 31 LUs and 4 × 759 residuals, and are
//! accurate to only about √rtol.

use faer::{Mat, MatMut};
use runtime::{
    Atol, BdfConfig, DaeModel, HybridSolver, Jacobian, ModelInfo, OutputSensitivities,
    ParameterJacobian, Pattern, SensitivityConfig, SolveError, Solver, StepOutcome,
};

/// A hand-written system: residual, its dense derivatives and the parameter derivatives, as
/// functions of the parameter values `p`.
trait Hand {
    fn info(&self) -> ModelInfo;
    fn y0(&self, p: &[f64], y0: &mut [f64]);
    fn dy0dp(&self, p: &[f64], out: MatMut<'_, f64>);
    fn residual(&self, p: &[f64], t: f64, y: &[f64], yp: &[f64], out: &mut [f64]);
    /// ∂F/∂y (row i, column j at `[i][j]`).
    fn dfdy(&self, p: &[f64], t: f64, y: &[f64], yp: &[f64]) -> Vec<Vec<f64>>;
    /// ∂F/∂y′.
    fn dfdyp(&self, p: &[f64], t: f64, y: &[f64], yp: &[f64]) -> Vec<Vec<f64>>;
    fn dfdp(&self, p: &[f64], t: f64, y: &[f64], yp: &[f64], out: MatMut<'_, f64>);
    fn outputs(&self, _p: &[f64], _t: f64, _y: &[f64], _yp: &[f64], _out: &mut [f64]) {}
    fn output_derivatives(
        &self,
        _p: &[f64],
        _y: &[f64],
        _yp: &[f64],
        _dgdy: MatMut<'_, f64>,
        _dgdyp: MatMut<'_, f64>,
        _dgdp: MatMut<'_, f64>,
    ) {
    }
    /// A time switch at t* (slope 1) whose mode multiplies nothing here; `None` for none.
    fn time_switch(&self) -> Option<f64> {
        None
    }
}

struct Model<H: Hand> {
    hand: H,
    info: ModelInfo,
    p: Vec<f64>,
}

impl<H: Hand> Model<H> {
    fn new(hand: H) -> Self {
        let info = hand.info();
        let p = info.parameters.iter().map(|p| p.default).collect();
        Self { hand, info, p }
    }
}

impl<H: Hand> DaeModel for Model<H> {
    fn info(&self) -> &ModelInfo {
        &self.info
    }
    fn param(&self, idx: usize) -> f64 {
        self.p[idx]
    }
    fn set_param(&mut self, idx: usize, value: f64) {
        self.p[idx] = value;
    }
    fn initial_state(&self, _t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        self.hand.y0(&self.p, y0);
        yp0.fill(0.0);
    }
    fn residual(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        self.hand.residual(&self.p, t, y, yp, out);
    }
    fn jacobian(&self) -> Option<&dyn Jacobian> {
        Some(self)
    }
    fn parameter_jacobian(&self) -> Option<&dyn ParameterJacobian> {
        Some(self)
    }
    fn outputs(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        self.hand.outputs(&self.p, t, y, yp, out);
    }
    fn time_switch(&self, _switch_idx: usize) -> Option<(f64, f64)> {
        self.hand.time_switch().map(|t| (t, 1.0))
    }
}

/// Column-major values of a dense matrix given by rows.
fn dense_values(m: &[Vec<f64>], out: &mut [f64]) {
    let n = m.len();
    for j in 0..n {
        for i in 0..n {
            out[j * n + i] = m[i][j];
        }
    }
}

impl<H: Hand> Jacobian for Model<H> {
    fn pattern(&self) -> Pattern {
        Pattern::dense(self.info.n_states())
    }
    fn values(&self, t: f64, y: &[f64], yp: &[f64], c_j: f64, values: &mut [f64]) {
        let a = self.hand.dfdy(&self.p, t, y, yp);
        let b = self.hand.dfdyp(&self.p, t, y, yp);
        let n = a.len();
        for j in 0..n {
            for i in 0..n {
                values[j * n + i] = a[i][j] + c_j * b[i][j];
            }
        }
    }
    fn parts(&self, t: f64, y: &[f64], yp: &[f64], dfdy: &mut [f64], dfdyp: &mut [f64]) {
        dense_values(&self.hand.dfdy(&self.p, t, y, yp), dfdy);
        dense_values(&self.hand.dfdyp(&self.p, t, y, yp), dfdyp);
    }
}

impl<H: Hand> ParameterJacobian for Model<H> {
    fn residual_parameter_derivatives(&self, t: f64, y: &[f64], yp: &[f64], dfdp: MatMut<'_, f64>) {
        self.hand.dfdp(&self.p, t, y, yp, dfdp);
    }
    fn initial_state_derivatives(&self, _t0: f64, dy0dp: MatMut<'_, f64>) {
        self.hand.dy0dp(&self.p, dy0dp);
    }
    fn output_derivatives(
        &self,
        _t: f64,
        y: &[f64],
        yp: &[f64],
        dgdy: MatMut<'_, f64>,
        dgdyp: MatMut<'_, f64>,
        dgdp: MatMut<'_, f64>,
    ) {
        self.hand
            .output_derivatives(&self.p, y, yp, dgdy, dgdyp, dgdp);
    }
}

/// y′ = −k y + u, y(0) = y₀ with parameters (k, y₀), one input u (u₀ = 0), and the output
/// g = k y. Sensitivities: s_k = −t y₀ e^{−kt}, s_y₀ = e^{−kt}, s_u = (1 − e^{−kt})/k.
struct Decay;

impl Hand for Decay {
    fn info(&self) -> ModelInfo {
        ModelInfo::new("decay", 1)
            .with_state_names(&["y"])
            .with_parameters(&[("k", 1.5), ("y0", 2.0)])
            .with_inputs(&["u"])
            .with_outputs(&["ky"])
    }
    fn y0(&self, p: &[f64], y0: &mut [f64]) {
        y0[0] = p[1];
    }
    fn dy0dp(&self, _p: &[f64], mut out: MatMut<'_, f64>) {
        out.fill(0.0);
        out[(0, 1)] = 1.0;
    }
    fn residual(&self, p: &[f64], _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        out[0] = yp[0] + p[0] * y[0];
    }
    fn dfdy(&self, p: &[f64], _t: f64, _y: &[f64], _yp: &[f64]) -> Vec<Vec<f64>> {
        vec![vec![p[0]]]
    }
    fn dfdyp(&self, _p: &[f64], _t: f64, _y: &[f64], _yp: &[f64]) -> Vec<Vec<f64>> {
        vec![vec![1.0]]
    }
    fn dfdp(&self, _p: &[f64], _t: f64, y: &[f64], _yp: &[f64], mut out: MatMut<'_, f64>) {
        out[(0, 0)] = y[0];
        out[(0, 1)] = 0.0;
        out[(0, 2)] = -1.0;
    }
    fn outputs(&self, p: &[f64], _t: f64, y: &[f64], _yp: &[f64], out: &mut [f64]) {
        out[0] = p[0] * y[0];
    }
    fn output_derivatives(
        &self,
        p: &[f64],
        y: &[f64],
        _yp: &[f64],
        mut dgdy: MatMut<'_, f64>,
        mut dgdyp: MatMut<'_, f64>,
        mut dgdp: MatMut<'_, f64>,
    ) {
        dgdy[(0, 0)] = p[0];
        dgdyp[(0, 0)] = 0.0;
        dgdp.fill(0.0);
        dgdp[(0, 0)] = y[0];
    }
}

fn decay_exact(t: f64) -> [f64; 3] {
    let (k, y0) = (1.5, 2.0);
    let e = (-k * t).exp();
    [-t * y0 * e, e, (1.0 - e) / k]
}

/// x′ = v, v′ = −2ζω v − ω² x, x(0) = x₀, v(0) = 0, parameters (ω, ζ, x₀).
struct Oscillator;

impl Hand for Oscillator {
    fn info(&self) -> ModelInfo {
        ModelInfo::new("oscillator", 2)
            .with_state_names(&["x", "v"])
            .with_parameters(&[("omega", 2.0), ("zeta", 0.1), ("x0", 1.0)])
    }
    fn y0(&self, p: &[f64], y0: &mut [f64]) {
        y0[0] = p[2];
        y0[1] = 0.0;
    }
    fn dy0dp(&self, _p: &[f64], mut out: MatMut<'_, f64>) {
        out.fill(0.0);
        out[(0, 2)] = 1.0;
    }
    fn residual(&self, p: &[f64], _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        let (w, z) = (p[0], p[1]);
        out[0] = yp[0] - y[1];
        out[1] = yp[1] + 2.0 * z * w * y[1] + w * w * y[0];
    }
    fn dfdy(&self, p: &[f64], _t: f64, _y: &[f64], _yp: &[f64]) -> Vec<Vec<f64>> {
        let (w, z) = (p[0], p[1]);
        vec![vec![0.0, -1.0], vec![w * w, 2.0 * z * w]]
    }
    fn dfdyp(&self, _p: &[f64], _t: f64, _y: &[f64], _yp: &[f64]) -> Vec<Vec<f64>> {
        vec![vec![1.0, 0.0], vec![0.0, 1.0]]
    }
    fn dfdp(&self, p: &[f64], _t: f64, y: &[f64], _yp: &[f64], mut out: MatMut<'_, f64>) {
        let (w, z) = (p[0], p[1]);
        out.fill(0.0);
        out[(1, 0)] = 2.0 * z * y[1] + 2.0 * w * y[0];
        out[(1, 1)] = 2.0 * w * y[1];
    }
}

/// A number with three partial derivatives (forward-mode automatic differentiation), to
/// differentiate the oscillator's closed form exactly.
#[derive(Clone, Copy)]
struct Dual {
    v: f64,
    d: [f64; 3],
}

impl Dual {
    fn var(v: f64, idx: usize) -> Self {
        let mut d = [0.0; 3];
        d[idx] = 1.0;
        Self { v, d }
    }
    fn map(self, v: f64, dv: f64) -> Self {
        Self {
            v,
            d: self.d.map(|x| x * dv),
        }
    }
    fn exp(self) -> Self {
        let e = self.v.exp();
        self.map(e, e)
    }
    fn sin(self) -> Self {
        self.map(self.v.sin(), self.v.cos())
    }
    fn cos(self) -> Self {
        self.map(self.v.cos(), -self.v.sin())
    }
    fn sqrt(self) -> Self {
        let r = self.v.sqrt();
        self.map(r, 0.5 / r)
    }
    fn scale(self, c: f64) -> Self {
        self.map(self.v * c, c)
    }
}

impl std::ops::Add for Dual {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        let mut d = self.d;
        for (a, b) in d.iter_mut().zip(o.d) {
            *a += b;
        }
        Self { v: self.v + o.v, d }
    }
}

impl std::ops::Mul for Dual {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        let mut d = [0.0; 3];
        for (i, di) in d.iter_mut().enumerate() {
            *di = self.d[i] * o.v + self.v * o.d[i];
        }
        Self { v: self.v * o.v, d }
    }
}

impl std::ops::Div for Dual {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        let mut d = [0.0; 3];
        for (i, di) in d.iter_mut().enumerate() {
            *di = (self.d[i] * o.v - self.v * o.d[i]) / (o.v * o.v);
        }
        Self { v: self.v / o.v, d }
    }
}

/// The oscillator's (x, v) at t with their derivatives by (ω, ζ, x₀).
fn oscillator_exact(t: f64) -> [Dual; 2] {
    let (w, z, x0) = (Dual::var(2.0, 0), Dual::var(0.1, 1), Dual::var(1.0, 2));
    let one = Dual {
        v: 1.0,
        d: [0.0; 3],
    };
    let sigma = z * w;
    let wd = w * (one + (z * z).scale(-1.0)).sqrt();
    let decay = sigma.scale(-t).exp();
    let (c, s) = (wd.scale(t).cos(), wd.scale(t).sin());
    let x = x0 * decay * (c + sigma / wd * s);
    let v = (x0 * w * w / wd * decay * s).scale(-1.0);
    [x, v]
}

fn config(rtol: f64, atol: f64) -> BdfConfig {
    BdfConfig {
        rtol,
        atol: Atol::Scalar(atol),
        ..BdfConfig::default()
    }
}

/// Runs `model` with sensitivities to `t_end`, returning the largest error against `exact`
/// (state i, sensitivity j at time t) relative to the largest |s_ij| over the samples, per
/// sensitivity, and the statistics.
fn max_relative_errors<M: DaeModel>(
    model: &M,
    columns: &[usize],
    error_control: bool,
    rtol: f64,
    t_end: f64,
    exact: impl Fn(f64, usize, usize) -> f64,
) -> (Vec<f64>, runtime::Statistics) {
    let sens = SensitivityConfig::new(columns).with_error_control(error_control);
    let mut solver = Solver::with_sensitivities(model, 0.0, &config(rtol, rtol * 1e-2), &sens)
        .expect("solver with sensitivities");
    let n = model.info().n_states();
    let k = columns.len();
    let mut err = vec![0.0_f64; k];
    let mut size = vec![0.0_f64; k];
    for step in 0..=100 {
        let t = t_end * step as f64 / 100.0;
        solver.step_to(t).expect("integration");
        let s = solver.sensitivities().expect("sensitivities on");
        for j in 0..k {
            for i in 0..n {
                let e = exact(t, i, j);
                err[j] = err[j].max((s[(i, j)] - e).abs());
                size[j] = size[j].max(e.abs());
            }
        }
    }
    let rel = err.iter().zip(&size).map(|(e, s)| e / s).collect();
    (rel, solver.statistics().clone())
}

fn show(v: &[f64]) -> String {
    v.iter()
        .map(|e| format!("{e:.2e}"))
        .collect::<Vec<_>>()
        .join(", ")
}

#[test]
fn decay_matches_closed_form_with_and_without_error_control() {
    let model = Model::new(Decay);
    for error_control in [false, true] {
        let (rel, stats) =
            max_relative_errors(&model, &[0, 1, 2], error_control, 1e-8, 4.0, |t, _, j| {
                decay_exact(t)[j]
            });
        println!(
            "decay, error control {error_control}: relative errors {}, steps {}",
            show(&rel),
            stats.steps
        );
        for (j, e) in rel.iter().enumerate() {
            assert!(*e < 1e-6, "decay sensitivity {j}: relative error {e:e}");
        }
    }
}

#[test]
fn oscillator_matches_closed_form() {
    let model = Model::new(Oscillator);
    let plain = {
        let mut solver = Solver::new(&model, 0.0, &config(1e-8, 1e-10)).expect("solver");
        solver.step_to(10.0).expect("integration");
        solver.statistics().clone()
    };
    for error_control in [false, true] {
        let (rel, stats) =
            max_relative_errors(&model, &[0, 1, 2], error_control, 1e-8, 10.0, |t, i, j| {
                oscillator_exact(t)[i].d[j]
            });
        println!(
            "oscillator, error control {error_control}: relative errors {}\n{stats}\n\
             without sensitivities: steps {}, linear solves {}, residuals {}, LUs {}",
            show(&rel),
            plain.steps,
            plain.newton_iters,
            plain.residual_evals,
            plain.lu_factorizations
        );
        for (j, e) in rel.iter().enumerate() {
            assert!(
                *e < 1e-6,
                "oscillator sensitivity {j}: relative error {e:e}"
            );
        }
        assert!(stats.sens_linear_solves > 0 && stats.sens_derivative_evals > stats.steps);
    }
}

#[test]
fn interpolated_sensitivities_match_closed_form_inside_steps() {
    let model = Model::new(Oscillator);
    let sens = SensitivityConfig::new(&[0, 1]);
    let mut solver =
        Solver::with_sensitivities(&model, 0.0, &config(1e-8, 1e-10), &sens).expect("solver");
    let (mut s, mut sp) = (Mat::<f64>::zeros(2, 2), Mat::<f64>::zeros(2, 2));
    let mut worst = 0.0_f64;
    while solver.t() < 5.0 {
        let StepOutcome::InternalStep { t } = solver.step(5.0).expect("step") else {
            panic!("no events here");
        };
        let t_mid = t - 0.5 * solver.statistics().last_step;
        solver
            .interpolate_sensitivities(t_mid, s.as_mut(), sp.as_mut())
            .expect("inside the last step");
        let exact = oscillator_exact(t_mid);
        for j in 0..2 {
            // s_x′ = s_v: the interpolated derivative of s against the closed form.
            worst = worst.max((s[(0, j)] - exact[0].d[j]).abs());
            worst = worst.max((sp[(0, j)] - exact[1].d[j]).abs());
        }
    }
    println!("interpolated s and s′: largest error {worst:e}");
    // |s| reaches about 5 here; s′ from the interpolant is an order less accurate.
    assert!(worst < 1e-5, "interpolated sensitivities off by {worst:e}");
    assert!(matches!(
        solver.interpolate_sensitivities(-1.0, s.as_mut(), sp.as_mut()),
        Err(SolveError::OutsideLastStep { .. })
    ));
}

/// x′ = −a x + z, 0 = z − b x² (z algebraic), x(0) = x₀, z(0) guessed 0, parameters
/// (a, b, x₀); the output g = a z + x′ reads y′ and a parameter.
struct Dae;

impl Hand for Dae {
    fn info(&self) -> ModelInfo {
        ModelInfo::new("dae", 2)
            .with_state_names(&["x", "z"])
            .with_algebraic(&[1])
            .with_parameters(&[("a", 2.0), ("b", 0.5), ("x0", 1.0)])
            .with_outputs(&["g"])
    }
    fn y0(&self, p: &[f64], y0: &mut [f64]) {
        y0[0] = p[2];
        y0[1] = 0.0;
    }
    fn dy0dp(&self, _p: &[f64], mut out: MatMut<'_, f64>) {
        // z's row is left inconsistent (zeros): the solver's linearised condition fixes it.
        out.fill(0.0);
        out[(0, 2)] = 1.0;
    }
    fn residual(&self, p: &[f64], _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        out[0] = yp[0] + p[0] * y[0] - y[1];
        out[1] = y[1] - p[1] * y[0] * y[0];
    }
    fn dfdy(&self, p: &[f64], _t: f64, y: &[f64], _yp: &[f64]) -> Vec<Vec<f64>> {
        vec![vec![p[0], -1.0], vec![-2.0 * p[1] * y[0], 1.0]]
    }
    fn dfdyp(&self, _p: &[f64], _t: f64, _y: &[f64], _yp: &[f64]) -> Vec<Vec<f64>> {
        vec![vec![1.0, 0.0], vec![0.0, 0.0]]
    }
    fn dfdp(&self, _p: &[f64], _t: f64, y: &[f64], _yp: &[f64], mut out: MatMut<'_, f64>) {
        out.fill(0.0);
        out[(0, 0)] = y[0];
        out[(1, 1)] = -y[0] * y[0];
    }
    fn outputs(&self, p: &[f64], _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        out[0] = p[0] * y[1] + yp[0];
    }
    fn output_derivatives(
        &self,
        p: &[f64],
        y: &[f64],
        _yp: &[f64],
        mut dgdy: MatMut<'_, f64>,
        mut dgdyp: MatMut<'_, f64>,
        mut dgdp: MatMut<'_, f64>,
    ) {
        dgdy[(0, 0)] = 0.0;
        dgdy[(0, 1)] = p[0];
        dgdyp[(0, 0)] = 1.0;
        dgdyp[(0, 1)] = 0.0;
        dgdp.fill(0.0);
        dgdp[(0, 0)] = y[1];
    }
}

/// (y, y′, outputs) of the DAE at `times` with parameter `idx` set to `value`.
fn dae_run(idx: usize, value: f64, times: &[f64]) -> Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let mut model = Model::new(Dae);
    model.set_param(idx, value);
    let mut solver = Solver::new(&model, 0.0, &config(1e-13, 1e-15)).expect("solver");
    times
        .iter()
        .map(|&t| {
            solver.step_to(t).expect("integration");
            let mut g = vec![0.0];
            model.outputs(t, solver.y(), solver.yp(), &mut g);
            (solver.y().to_vec(), solver.yp().to_vec(), g)
        })
        .collect()
}

#[test]
fn dae_algebraic_and_output_sensitivities_match_central_differences() {
    let model = Model::new(Dae);
    let columns = [0, 1, 2];
    let sens = SensitivityConfig::new(&columns);
    let mut solver =
        Solver::with_sensitivities(&model, 0.0, &config(1e-10, 1e-12), &sens).expect("solver");
    // The initial sensitivities of the algebraic z = b x²: ∂z₀/∂(a, b, x₀) = (0, x₀², 2 b x₀).
    let s0 = solver.sensitivities().expect("on");
    let z0 = [s0[(1, 0)], s0[(1, 1)], s0[(1, 2)]];
    assert!(
        (z0[0]).abs() < 1e-14 && (z0[1] - 1.0).abs() < 1e-12 && (z0[2] - 1.0).abs() < 1e-12,
        "consistent initial algebraic sensitivities {z0:?}"
    );
    let times = [0.5, 1.0, 2.0, 3.0];
    let mut ours = Vec::new();
    let mut output = OutputSensitivities::new(model.info(), &columns);
    for &t in &times {
        solver.step_to(t).expect("integration");
        let s = solver.sensitivities().expect("on").to_owned();
        let sp = solver.sensitivity_derivatives().expect("on").to_owned();
        let mut dg = Mat::<f64>::zeros(1, 3);
        output.evaluate(
            &model,
            t,
            solver.y(),
            solver.yp(),
            s.as_ref(),
            sp.as_ref(),
            dg.as_mut(),
        );
        ours.push((s, dg));
    }
    let mut worst_z = 0.0_f64;
    let mut worst_g = 0.0_f64;
    for (j, &c) in columns.iter().enumerate() {
        let p = model.param(c);
        let delta = 1e-4 * p;
        let hi = dae_run(c, p + delta, &times);
        let lo = dae_run(c, p - delta, &times);
        for (step, ((s, dg), (hi, lo))) in ours.iter().zip(hi.iter().zip(&lo)).enumerate() {
            let fd_z = (hi.0[1] - lo.0[1]) / (2.0 * delta);
            let fd_x = (hi.0[0] - lo.0[0]) / (2.0 * delta);
            let fd_g = (hi.2[0] - lo.2[0]) / (2.0 * delta);
            let scale = fd_z.abs().max(fd_x.abs()).max(1e-3);
            let ez = (s[(1, j)] - fd_z).abs() / scale;
            let ex = (s[(0, j)] - fd_x).abs() / scale;
            let eg = (dg[(0, j)] - fd_g).abs() / fd_g.abs().max(1e-3);
            println!(
                "column {c} at t = {}: s_z {:.8e} (FD {fd_z:.8e}), dg/dp {:.8e} (FD {fd_g:.8e})",
                times[step],
                s[(1, j)],
                dg[(0, j)]
            );
            worst_z = worst_z.max(ez).max(ex);
            worst_g = worst_g.max(eg);
        }
    }
    println!(
        "DAE: largest relative difference to central differences: s {worst_z:e}, dg/dp {worst_g:e}"
    );
    assert!(
        worst_z < 1e-6,
        "state sensitivities differ from FD by {worst_z:e}"
    );
    assert!(
        worst_g < 1e-6,
        "output sensitivities differ from FD by {worst_g:e}"
    );
}

/// A model without parameter derivatives.
struct Plain {
    info: ModelInfo,
}

impl DaeModel for Plain {
    fn info(&self) -> &ModelInfo {
        &self.info
    }
    fn residual(&self, _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        out[0] = yp[0] + y[0];
    }
}

#[test]
fn models_and_columns_that_cannot_give_sensitivities_are_refused_at_setup() {
    let plain = Plain {
        info: ModelInfo::new("plain", 1).with_parameters(&[("k", 1.0)]),
    };
    let sens = SensitivityConfig::new(&[0]);
    let err = Solver::with_sensitivities(&plain, 0.0, &BdfConfig::default(), &sens)
        .err()
        .expect("refused");
    assert!(
        matches!(err, SolveError::SensitivitiesUnsupported { .. }),
        "{err:?}"
    );
    let text = err.to_string();
    assert!(
        text.contains("parameter_jacobian") && text.contains("plain"),
        "{text}"
    );
    let err = HybridSolver::with_sensitivities(&plain, 0.0, &BdfConfig::default(), &sens)
        .err()
        .expect("refused");
    assert!(matches!(err, SolveError::SensitivitiesUnsupported { .. }));

    let decay = Model::new(Decay);
    let err = Solver::with_sensitivities(
        &decay,
        0.0,
        &BdfConfig::default(),
        &SensitivityConfig::new(&[3]),
    )
    .err()
    .expect("refused");
    assert!(
        matches!(
            err,
            SolveError::InvalidSensitivityColumn {
                column: 3,
                n_params: 2,
                n_inputs: 1,
                ..
            }
        ),
        "{err:?}"
    );
    let mut plain_solver = Solver::new(&decay, 0.0, &BdfConfig::default()).expect("solver");
    plain_solver.step_to(1.0).expect("integration");
    assert!(plain_solver.sensitivities().is_none());
    let (mut s, mut sp) = (Mat::<f64>::zeros(1, 1), Mat::<f64>::zeros(1, 1));
    assert_eq!(
        plain_solver.interpolate_sensitivities(1.0, s.as_mut(), sp.as_mut()),
        Err(SolveError::NoSensitivities)
    );
}

/// The decay with a time switch at t = 0.5 (its mode changes nothing, but the solver cannot
/// know that).
struct SwitchedDecay;

impl Hand for SwitchedDecay {
    fn info(&self) -> ModelInfo {
        Decay.info().with_switches(&["step(t - 0.5)"])
    }
    fn y0(&self, p: &[f64], y0: &mut [f64]) {
        Decay.y0(p, y0);
    }
    fn dy0dp(&self, p: &[f64], out: MatMut<'_, f64>) {
        Decay.dy0dp(p, out);
    }
    fn residual(&self, p: &[f64], t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        Decay.residual(p, t, y, yp, out);
    }
    fn dfdy(&self, p: &[f64], t: f64, y: &[f64], yp: &[f64]) -> Vec<Vec<f64>> {
        Decay.dfdy(p, t, y, yp)
    }
    fn dfdyp(&self, p: &[f64], t: f64, y: &[f64], yp: &[f64]) -> Vec<Vec<f64>> {
        Decay.dfdyp(p, t, y, yp)
    }
    fn dfdp(&self, p: &[f64], t: f64, y: &[f64], yp: &[f64], out: MatMut<'_, f64>) {
        Decay.dfdp(p, t, y, yp, out);
    }
    fn time_switch(&self) -> Option<f64> {
        Some(0.5)
    }
}

#[test]
fn hybrid_carries_sensitivities_over_stop_times_and_refuses_events() {
    let decay = Model::new(Decay);
    let sens = SensitivityConfig::new(&[0, 1, 2]);
    let mut hybrid =
        HybridSolver::with_sensitivities(&decay, 0.0, &config(1e-8, 1e-10), &sens).expect("solver");
    hybrid.add_stop_times(&[0.7, 1.3]).expect("stop times");
    hybrid.step_to(2.0).expect("integration");
    assert_eq!(
        hybrid.statistics().restarts,
        2,
        "two restarts at the stop times"
    );
    let s = hybrid.sensitivities().expect("on");
    let exact = decay_exact(2.0);
    for (j, e) in exact.iter().enumerate() {
        let rel = (s[(0, j)] - e).abs() / e.abs();
        assert!(
            rel < 1e-6,
            "sensitivity {j} after restarts: {} vs {e} ({rel:e})",
            s[(0, j)]
        );
    }

    let switched = Model::new(SwitchedDecay);
    let mut hybrid = HybridSolver::with_sensitivities(&switched, 0.0, &config(1e-8, 1e-10), &sens)
        .expect("solver");
    let err = hybrid.step_to(1.0).expect_err("refused at the event");
    assert!(
        matches!(err, SolveError::SensitivitiesAcrossEvent { t, switch_idx: 0, .. } if t == 0.5),
        "{err:?}"
    );
    // Without sensitivities the same model runs through.
    let mut hybrid = HybridSolver::new(&switched, 0.0, &config(1e-8, 1e-10)).expect("solver");
    hybrid.step_to(1.0).expect("no sensitivities, no refusal");
}
