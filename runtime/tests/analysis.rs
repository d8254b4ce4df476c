//! The linear analyses (`runtime::analysis`) against closed forms written independently:
//! steady states of nonlinear models, linearisations against central differences of the
//! residual, and the modes of mass–spring systems, circuits and a motor.
//!
//! The models are written by hand here, each as its residual and its dense ∂F/∂y and ∂F/∂y′
//! ([`Spec`]); one adapter ([`Hand`]) implements the model contract for all of them.

use std::f64::consts::{PI, TAU};
use std::sync::LazyLock;

use faer::Mat;
use runtime::analysis::{
    AnalysisError, ModeOptions, Modes, SteadyOptions, linearize, modes, pencil_modes, steady_state,
};
use runtime::{DaeModel, Jacobian, ModelInfo, Pattern};

/// A hand-written model: its residual and its dense partial derivatives (rows are equations).
trait Spec {
    /// The number of states.
    fn n(&self) -> usize;
    /// F(t, y, y′).
    fn residual(&self, y: &[f64], yp: &[f64], out: &mut [f64]);
    /// ∂F/∂y and ∂F/∂y′ at (y, y′), each as rows.
    fn parts(&self, y: &[f64], yp: &[f64]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>);
}

/// The model contract for a [`Spec`], with a dense pattern.
struct Hand<S>(S, ModelInfo);

impl<S: Spec> Hand<S> {
    /// The model of `spec`.
    fn new(spec: S) -> Hand<S> {
        let n = spec.n();
        Hand(spec, ModelInfo::new("hand", n))
    }
}

impl<S: Spec> DaeModel for Hand<S> {
    fn info(&self) -> &ModelInfo {
        &self.1
    }

    fn residual(&self, _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        self.0.residual(y, yp, out);
    }

    fn jacobian(&self) -> Option<&dyn Jacobian> {
        Some(self)
    }
}

impl<S: Spec> Jacobian for Hand<S> {
    fn pattern(&self) -> Pattern {
        Pattern::dense(self.0.n())
    }

    fn values(&self, _t: f64, y: &[f64], yp: &[f64], c_j: f64, values: &mut [f64]) {
        let (dfdy, dfdyp) = self.0.parts(y, yp);
        let n = self.0.n();
        for col in 0..n {
            for row in 0..n {
                values[col * n + row] = dfdy[row][col] + c_j * dfdyp[row][col];
            }
        }
    }

    fn parts(&self, _t: f64, y: &[f64], yp: &[f64], dfdy: &mut [f64], dfdyp: &mut [f64]) {
        let (a, e) = self.0.parts(y, yp);
        let n = self.0.n();
        for col in 0..n {
            for row in 0..n {
                dfdy[col * n + row] = a[row][col];
                dfdyp[col * n + row] = e[row][col];
            }
        }
    }
}

/// m ẍ + c ẋ + k x = 0 as y = [x, v]: F₀ = x′ − v, F₁ = m v′ + c v + k x.
struct MassSpring {
    m: f64,
    c: f64,
    k: f64,
}

impl Spec for MassSpring {
    fn n(&self) -> usize {
        2
    }
    fn residual(&self, y: &[f64], yp: &[f64], out: &mut [f64]) {
        out[0] = yp[0] - y[1];
        out[1] = self.m * yp[1] + self.c * y[1] + self.k * y[0];
    }
    fn parts(&self, _y: &[f64], _yp: &[f64]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        (
            vec![vec![0.0, -1.0], vec![self.k, self.c]],
            vec![vec![1.0, 0.0], vec![0.0, self.m]],
        )
    }
}

/// The mass–spring with an algebraic output z = x: y = [x, v, z], F₂ = z − x.
struct MassSpringWithOutput(MassSpring);

impl Spec for MassSpringWithOutput {
    fn n(&self) -> usize {
        3
    }
    fn residual(&self, y: &[f64], yp: &[f64], out: &mut [f64]) {
        self.0.residual(&y[..2], &yp[..2], &mut out[..2]);
        out[2] = y[2] - y[0];
    }
    fn parts(&self, y: &[f64], yp: &[f64]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        let (a, e) = self.0.parts(&y[..2], &yp[..2]);
        let widen = |m: Vec<Vec<f64>>| {
            let mut rows: Vec<Vec<f64>> = m.into_iter().map(|r| vec![r[0], r[1], 0.0]).collect();
            rows.push(vec![0.0; 3]);
            rows
        };
        let (mut a, e) = (widen(a), widen(e));
        a[2] = vec![-1.0, 0.0, 1.0];
        (a, e)
    }
}

/// Two equal masses between three equal springs (wall–k–m–k–m–k–wall), or with `free` only
/// the middle spring (free–free): y = [x₁, x₂, v₁, v₂].
struct TwoMasses {
    m: f64,
    k: f64,
    free: bool,
}

impl TwoMasses {
    /// The stiffness matrix.
    fn stiffness(&self) -> [[f64; 2]; 2] {
        let d = if self.free { self.k } else { 2.0 * self.k };
        [[d, -self.k], [-self.k, d]]
    }
}

impl Spec for TwoMasses {
    fn n(&self) -> usize {
        4
    }
    fn residual(&self, y: &[f64], yp: &[f64], out: &mut [f64]) {
        let s = self.stiffness();
        out[0] = yp[0] - y[2];
        out[1] = yp[1] - y[3];
        out[2] = self.m * yp[2] + s[0][0] * y[0] + s[0][1] * y[1];
        out[3] = self.m * yp[3] + s[1][0] * y[0] + s[1][1] * y[1];
    }
    fn parts(&self, _y: &[f64], _yp: &[f64]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        let s = self.stiffness();
        let m = self.m;
        (
            vec![
                vec![0.0, 0.0, -1.0, 0.0],
                vec![0.0, 0.0, 0.0, -1.0],
                vec![s[0][0], s[0][1], 0.0, 0.0],
                vec![s[1][0], s[1][1], 0.0, 0.0],
            ],
            vec![
                vec![1.0, 0.0, 0.0, 0.0],
                vec![0.0, 1.0, 0.0, 0.0],
                vec![0.0, 0.0, m, 0.0],
                vec![0.0, 0.0, 0.0, m],
            ],
        )
    }
}

/// An inductor L whose current i splits into two parallel resistors R₁, R₂:
/// y = [i, i₁, i₂], F₀ = L i′ + R₁ i₁, F₁ = R₁ i₁ − R₂ i₂, F₂ = i − i₁ − i₂.
struct SplitRl {
    l: f64,
    r1: f64,
    r2: f64,
}

impl Spec for SplitRl {
    fn n(&self) -> usize {
        3
    }
    fn residual(&self, y: &[f64], yp: &[f64], out: &mut [f64]) {
        out[0] = self.l * yp[0] + self.r1 * y[1];
        out[1] = self.r1 * y[1] - self.r2 * y[2];
        out[2] = y[0] - y[1] - y[2];
    }
    fn parts(&self, _y: &[f64], _yp: &[f64]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        (
            vec![
                vec![0.0, self.r1, 0.0],
                vec![0.0, self.r1, -self.r2],
                vec![1.0, -1.0, -1.0],
            ],
            vec![vec![self.l, 0.0, 0.0], vec![0.0; 3], vec![0.0; 3]],
        )
    }
}

/// A pendulum under a constant torque τ: y = [θ, ω], F₀ = θ′ − ω,
/// F₁ = m l² ω′ + c ω + m g l sin θ − τ.
struct Pendulum {
    m: f64,
    l: f64,
    g: f64,
    c: f64,
    tau: f64,
}

impl Spec for Pendulum {
    fn n(&self) -> usize {
        2
    }
    fn residual(&self, y: &[f64], yp: &[f64], out: &mut [f64]) {
        let (m, l, g) = (self.m, self.l, self.g);
        out[0] = yp[0] - y[1];
        out[1] = m * l * l * yp[1] + self.c * y[1] + m * g * l * y[0].sin() - self.tau;
    }
    fn parts(&self, y: &[f64], _yp: &[f64]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        let (m, l, g) = (self.m, self.l, self.g);
        (
            vec![vec![0.0, -1.0], vec![m * g * l * y[0].cos(), self.c]],
            vec![vec![1.0, 0.0], vec![0.0, m * l * l]],
        )
    }
}

/// A pendulum driven by a DC motor: y = [θ, ω, i], F₀ = θ′ − ω,
/// F₁ = J(θ) ω′ + c ω + m g l sin θ − k i with J(θ) = J₀ + m l² sin²θ (an inertia that
/// depends on the state, so that E does too), F₂ = L i′ + R i + k ω − V.
struct MotorPendulum {
    j0: f64,
    m: f64,
    l: f64,
    g: f64,
    c: f64,
    k: f64,
    ind: f64,
    r: f64,
    v: f64,
}

impl MotorPendulum {
    fn example() -> Self {
        Self {
            j0: 0.02,
            m: 1.5,
            l: 0.4,
            g: 9.81,
            c: 0.05,
            k: 0.8,
            ind: 2e-3,
            r: 1.2,
            v: 3.0,
        }
    }
    fn inertia(&self, theta: f64) -> f64 {
        self.j0 + self.m * self.l * self.l * theta.sin().powi(2)
    }
}

impl Spec for MotorPendulum {
    fn n(&self) -> usize {
        3
    }
    fn residual(&self, y: &[f64], yp: &[f64], out: &mut [f64]) {
        out[0] = yp[0] - y[1];
        out[1] = self.inertia(y[0]) * yp[1] + self.c * y[1] + self.m * self.g * self.l * y[0].sin()
            - self.k * y[2];
        out[2] = self.ind * yp[2] + self.r * y[2] + self.k * y[1] - self.v;
    }
    fn parts(&self, y: &[f64], yp: &[f64]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        let (th, ml2) = (y[0], self.m * self.l * self.l);
        let d_inertia = 2.0 * ml2 * th.sin() * th.cos();
        (
            vec![
                vec![0.0, -1.0, 0.0],
                vec![
                    d_inertia * yp[1] + self.m * self.g * self.l * th.cos(),
                    self.c,
                    -self.k,
                ],
                vec![0.0, self.k, self.r],
            ],
            vec![
                vec![1.0, 0.0, 0.0],
                vec![0.0, self.inertia(th), 0.0],
                vec![0.0, 0.0, self.ind],
            ],
        )
    }
}

/// A DC motor with a free rotor angle (a cyclic coordinate): y = [θ, ω, i], F₀ = θ′ − ω,
/// F₁ = J ω′ + b ω − k i, F₂ = L i′ + R i + k ω − V.
struct DcMotor {
    j: f64,
    b: f64,
    k: f64,
    ind: f64,
    r: f64,
    v: f64,
}

impl DcMotor {
    fn example() -> Self {
        Self {
            j: 0.01,
            b: 0.1,
            k: 0.05,
            ind: 0.5,
            r: 1.0,
            v: 12.0,
        }
    }
    /// The steady speed k V / (R b + k²).
    fn speed(&self) -> f64 {
        self.k * self.v / (self.r * self.b + self.k * self.k)
    }
}

impl Spec for DcMotor {
    fn n(&self) -> usize {
        3
    }
    fn residual(&self, y: &[f64], yp: &[f64], out: &mut [f64]) {
        out[0] = yp[0] - y[1];
        out[1] = self.j * yp[1] + self.b * y[1] - self.k * y[2];
        out[2] = self.ind * yp[2] + self.r * y[2] + self.k * y[1] - self.v;
    }
    fn parts(&self, _y: &[f64], _yp: &[f64]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        (
            vec![
                vec![0.0, -1.0, 0.0],
                vec![0.0, self.b, -self.k],
                vec![0.0, self.k, self.r],
            ],
            vec![
                vec![1.0, 0.0, 0.0],
                vec![0.0, self.j, 0.0],
                vec![0.0, 0.0, self.ind],
            ],
        )
    }
}

/// A model with a state on which nothing depends: y = [x, w], F₀ = x′ + x, F₁ = 0.
struct Dangling;

impl Spec for Dangling {
    fn n(&self) -> usize {
        2
    }
    fn residual(&self, y: &[f64], yp: &[f64], out: &mut [f64]) {
        out[0] = yp[0] + y[0];
        out[1] = 0.0;
    }
    fn parts(&self, _y: &[f64], _yp: &[f64]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        (
            vec![vec![1.0, 0.0], vec![0.0, 0.0]],
            vec![vec![1.0, 0.0], vec![0.0, 0.0]],
        )
    }
}

/// A model with a residual and nothing else.
struct ResidualOnly;

impl DaeModel for ResidualOnly {
    fn info(&self) -> &ModelInfo {
        static INFO: LazyLock<ModelInfo> = LazyLock::new(|| ModelInfo::new("residual_only", 1));
        &INFO
    }
    fn residual(&self, _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        out[0] = yp[0] + y[0];
    }
}

/// |x − y| ≤ tol · |y|.
fn assert_rel(x: f64, y: f64, tol: f64, what: &str) {
    assert!(
        (x - y).abs() <= tol * y.abs(),
        "{what}: {x:.16e} against {y:.16e} (relative error {:.2e})",
        ((x - y) / y).abs()
    );
}

/// The modes of `model` linearised at rest (y = 0, y′ = 0).
fn modes_at_rest<S: Spec>(model: &Hand<S>) -> Modes {
    let n = model.0.n();
    let lin = linearize(model, 0.0, &vec![0.0; n], &vec![0.0; n]).expect("linearisation");
    modes(&lin, &ModeOptions::default()).expect("modes")
}

/// ‖A v − λ E v‖ / (‖A‖ + |λ| ‖E‖) for a complex shape v.
fn eigen_residual(a: &Mat<f64>, e: &Mat<f64>, lambda: faer::c64, v: &[faer::c64]) -> f64 {
    let n = v.len();
    let norm = |m: &Mat<f64>| {
        (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .map(|(i, j)| m[(i, j)].powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let mut worst = 0.0_f64;
    for i in 0..n {
        let mut r = faer::c64::new(0.0, 0.0);
        for j in 0..n {
            r += v[j] * a[(i, j)] - lambda * v[j] * e[(i, j)];
        }
        worst = worst.max(r.norm());
    }
    worst / (norm(a) + lambda.norm() * norm(e))
}

#[test]
fn damped_mass_spring_has_the_closed_form_frequency_and_damping() {
    let (m, c, k) = (2.5, 0.7, 160.0);
    let model = Hand::new(MassSpring { m, c, k });
    let lin = linearize(&model, 0.0, &[0.0, 0.0], &[0.0, 0.0]).unwrap();
    // E = ∂F/∂y′ and A = −∂F/∂y exactly.
    assert_eq!(
        (lin.e[(0, 0)], lin.e[(0, 1)], lin.e[(1, 0)], lin.e[(1, 1)]),
        (1.0, 0.0, 0.0, m)
    );
    assert_eq!(
        (lin.a[(0, 0)], lin.a[(0, 1)], lin.a[(1, 0)], lin.a[(1, 1)]),
        (0.0, 1.0, -k, -c)
    );
    let modes = modes(&lin, &ModeOptions::default()).unwrap();
    assert_eq!(modes.oscillatory.len(), 1, "{modes:?}");
    assert!(modes.real.is_empty() && modes.zero.is_empty() && modes.infinite == 0);
    let mode = &modes.oscillatory[0];
    let omega_n = (k / m).sqrt();
    let zeta = c / (2.0 * (k * m).sqrt());
    assert_rel(
        mode.natural_frequency_hz,
        omega_n / TAU,
        1e-12,
        "natural frequency",
    );
    assert_rel(mode.damping_ratio, zeta, 1e-12, "damping ratio");
    assert_rel(
        mode.damped_frequency_hz,
        omega_n * (1.0 - zeta * zeta).sqrt() / TAU,
        1e-12,
        "damped frequency",
    );
    assert_rel(mode.eigenvalue.re, -zeta * omega_n, 1e-12, "σ");
    // The shape [x, v] = [1/λ, 1] (|λ| = 8 > 1, so the velocity is the largest component).
    assert_eq!(mode.shape[1], faer::c64::new(1.0, 0.0));
    let expected = faer::c64::new(1.0, 0.0) / mode.eigenvalue;
    assert!(
        (mode.shape[0] - expected).norm() < 1e-14,
        "{:?}",
        mode.shape
    );
    assert!(eigen_residual(&lin.a, &lin.e, mode.eigenvalue, &mode.shape) < 1e-14);
}

#[test]
fn two_masses_between_three_springs_have_frequencies_sqrt_k_m_and_sqrt_3k_m() {
    let (m, k) = (0.3, 1.7);
    let model = Hand::new(TwoMasses { m, k, free: false });
    let modes = modes_at_rest(&model);
    assert_eq!(modes.oscillatory.len(), 2, "{modes:?}");
    assert!(modes.real.is_empty() && modes.zero.is_empty() && modes.infinite == 0);
    let (slow, fast) = (&modes.oscillatory[0], &modes.oscillatory[1]);
    assert_rel(
        slow.natural_frequency_hz,
        (k / m).sqrt() / TAU,
        1e-12,
        "in phase",
    );
    assert_rel(
        fast.natural_frequency_hz,
        (3.0 * k / m).sqrt() / TAU,
        1e-12,
        "anti-phase",
    );
    for mode in [slow, fast] {
        assert!(
            mode.damping_ratio.abs() < 1e-12,
            "undamped: ζ = {}",
            mode.damping_ratio
        );
        assert!(mode.eigenvalue.re.abs() < 1e-12 * mode.eigenvalue.im);
    }
    // In phase x₂ = x₁, anti-phase x₂ = −x₁ (and v = λ x).
    let ratio = |mode: &runtime::analysis::OscillatoryMode| mode.shape[1] / mode.shape[0];
    assert!((ratio(slow) - 1.0).norm() < 1e-12, "{:?}", slow.shape);
    assert!((ratio(fast) + 1.0).norm() < 1e-12, "{:?}", fast.shape);
    for mode in [slow, fast] {
        let v_over_x = mode.shape[2] / mode.shape[0];
        assert!((v_over_x - mode.eigenvalue).norm() < 1e-12 * mode.eigenvalue.norm());
        let largest = mode.shape.iter().map(|x| x.norm()).fold(0.0, f64::max);
        assert!((largest - 1.0).abs() < 1e-12);
    }
}

#[test]
fn free_free_masses_have_a_double_zero_eigenvalue_and_one_frequency() {
    let (m, k) = (2.0, 50.0);
    let model = Hand::new(TwoMasses { m, k, free: true });
    let modes = modes_at_rest(&model);
    assert_eq!(modes.zero.len(), 2, "rigid-body translation: {modes:?}");
    assert_eq!(modes.oscillatory.len(), 1, "{modes:?}");
    assert!(modes.real.is_empty() && modes.infinite == 0);
    assert_rel(
        modes.oscillatory[0].natural_frequency_hz,
        (2.0 * k / m).sqrt() / TAU,
        1e-12,
        "ω² = 2k/m",
    );
    // The rigid-body shape moves both masses together, at zero velocity.
    for zero in &modes.zero {
        assert!(zero.eigenvalue.norm() < 1e-6 * modes.scale);
        assert!((zero.shape[0] - 1.0).abs() < 1e-6 && (zero.shape[1] - 1.0).abs() < 1e-6);
        assert!(zero.shape[2].abs() < 1e-6 && zero.shape[3].abs() < 1e-6);
    }
}

#[test]
fn an_algebraic_output_adds_an_infinite_eigenvalue_that_is_dropped() {
    let (m, c, k) = (1.2, 0.3, 40.0);
    let model = Hand::new(MassSpringWithOutput(MassSpring { m, c, k }));
    let modes = modes_at_rest(&model);
    assert_eq!(modes.infinite, 1, "{modes:?}");
    assert_eq!(modes.finite(), 2);
    assert_eq!(modes.oscillatory.len(), 1);
    let mode = &modes.oscillatory[0];
    assert_rel(
        mode.natural_frequency_hz,
        (k / m).sqrt() / TAU,
        1e-12,
        "natural frequency",
    );
    assert_rel(
        mode.damping_ratio,
        c / (2.0 * (k * m).sqrt()),
        1e-12,
        "damping ratio",
    );
    // The output follows the position: z = x in the shape.
    assert!(
        (mode.shape[2] - mode.shape[0]).norm() < 1e-12,
        "{:?}",
        mode.shape
    );
}

#[test]
fn a_current_split_between_resistors_gives_one_time_constant() {
    let (l, r1, r2) = (3e-3, 4.0, 12.0);
    let model = Hand::new(SplitRl { l, r1, r2 });
    let modes = modes_at_rest(&model);
    assert_eq!(modes.infinite, 2, "two algebraic currents: {modes:?}");
    assert!(modes.oscillatory.is_empty() && modes.zero.is_empty());
    assert_eq!(modes.real.len(), 1);
    let mode = &modes.real[0];
    let r_parallel = r1 * r2 / (r1 + r2);
    assert_rel(mode.eigenvalue, -r_parallel / l, 1e-12, "rate −R∥/L");
    assert_rel(
        mode.time_constant,
        l / r_parallel,
        1e-12,
        "time constant L/R∥",
    );
    assert!(mode.is_stable());
    // The current divides as the conductances: i₁ = i R₂/(R₁ + R₂), i₂ = i R₁/(R₁ + R₂).
    assert_eq!(mode.shape[0], 1.0);
    assert_rel(mode.shape[1], r2 / (r1 + r2), 1e-12, "i₁ / i");
    assert_rel(mode.shape[2], r1 / (r1 + r2), 1e-12, "i₂ / i");
}

#[test]
fn the_pendulum_under_a_torque_settles_at_asin_tau_over_mgl() {
    let (m, l, g) = (0.8, 0.5, 9.81);
    let tau = 0.6 * m * g * l;
    let model = Hand::new(Pendulum {
        m,
        l,
        g,
        c: 0.1,
        tau,
    });
    let steady = steady_state(
        &model,
        0.0,
        &[0.0, 0.3],
        &[0.0, 0.0],
        &SteadyOptions::default(),
    )
    .unwrap();
    assert_rel(steady.y[0], (tau / (m * g * l)).asin(), 1e-12, "θ*");
    assert!(steady.y[1].abs() < 1e-14, "ω* = {}", steady.y[1]);
    assert!(steady.undetermined.is_empty());
    assert!(steady.residual_norm < 1e-13, "{steady:?}");
    assert!(steady.iterations <= 8, "{} iterations", steady.iterations);

    // From a guess beyond the top the iteration still converges, to an equilibrium: sin θ is
    // 0.6 there (θ* or π − θ*, the unstable one).
    let far = steady_state(
        &model,
        0.0,
        &[2.0, 0.0],
        &[0.0, 0.0],
        &SteadyOptions::default(),
    )
    .unwrap();
    assert_rel(far.y[0].sin(), 0.6, 1e-12, "sin θ");

    // The linearisation there: a stable oscillation about θ* with ω² = g cos θ* / l.
    let lin = linearize(&model, 0.0, &steady.y, &[0.0, 0.0]).unwrap();
    let modes = modes(&lin, &ModeOptions::default()).unwrap();
    assert_eq!(modes.oscillatory.len(), 1, "{modes:?}");
    let omega_n = (g * steady.y[0].cos() / l).sqrt();
    assert_rel(
        modes.oscillatory[0].natural_frequency_hz,
        omega_n / TAU,
        1e-12,
        "ω_n",
    );
}

#[test]
fn a_torque_beyond_mgl_has_no_equilibrium() {
    let (m, l, g) = (0.8, 0.5, 9.81);
    let model = Hand::new(Pendulum {
        m,
        l,
        g,
        c: 0.1,
        tau: 1.5 * m * g * l,
    });
    let err = steady_state(
        &model,
        0.0,
        &[0.0, 0.0],
        &[0.0, 0.0],
        &SteadyOptions::default(),
    )
    .unwrap_err();
    let AnalysisError::NoSteadyState {
        residual_norm,
        eqn_idx,
        rank,
        dependent_state,
        ..
    } = &err
    else {
        panic!("expected NoSteadyState, got {err:?}");
    };
    // The best the pendulum can do is θ = π/2, where the torque exceeds m g l by 0.5 m g l
    // (less the little that a speed ω ≠ 0 in the damping term trades against F₀ = −ω in the
    // least-squares compromise), and where ∂F/∂θ = m g l cos θ vanishes.
    assert_eq!(*eqn_idx, 1);
    assert_rel(*residual_norm, 0.5 * m * g * l, 1e-2, "unbalanced torque");
    assert_eq!((*rank, *dependent_state), (1, Some(0)));
    let message = err.to_string();
    assert!(message.contains("no steady state"), "{message}");
}

#[test]
fn the_linearisation_at_a_steady_state_matches_central_differences() {
    let spec = MotorPendulum::example();
    // At rest: ω = 0, i = V/R, m g l sin θ = k V / R.
    let theta = (spec.k * spec.v / (spec.r * spec.m * spec.g * spec.l)).asin();
    let model = Hand::new(spec);
    let steady = steady_state(
        &model,
        0.0,
        &[0.1, 0.5, 0.0],
        &[0.0; 3],
        &SteadyOptions::default(),
    )
    .unwrap();
    assert_rel(steady.y[0], theta, 1e-12, "θ*");
    assert!(steady.y[1].abs() < 1e-14);
    assert_rel(steady.y[2], model.0.v / model.0.r, 1e-12, "i* = V/R");

    // The linearisation at the steady state and at a point off it (where y′ ≠ 0 makes
    // ∂F₁/∂θ depend on J′(θ) ω′).
    let off = ([0.7, -0.4, 1.1], [0.2, 3.0, -5.0]);
    for (y, yp) in [
        (steady.y.clone(), vec![0.0; 3]),
        (off.0.to_vec(), off.1.to_vec()),
    ] {
        let lin = linearize(&model, 0.0, &y, &yp).unwrap();
        let n = y.len();
        let residual = |y: &[f64], yp: &[f64]| {
            let mut out = vec![0.0; n];
            model.residual(0.0, y, yp, &mut out);
            out
        };
        for j in 0..n {
            let h = 1e-6 * (1.0 + y[j].abs());
            let (mut up, mut down) = (y.clone(), y.clone());
            up[j] += h;
            down[j] -= h;
            let (fu, fd) = (residual(&up, &yp), residual(&down, &yp));
            let h_p = 1e-6 * (1.0 + yp[j].abs());
            let (mut up_p, mut down_p) = (yp.clone(), yp.clone());
            up_p[j] += h_p;
            down_p[j] -= h_p;
            let (gu, gd) = (residual(&y, &up_p), residual(&y, &down_p));
            for i in 0..n {
                let dfdy = (fu[i] - fd[i]) / (2.0 * h);
                let dfdyp = (gu[i] - gd[i]) / (2.0 * h_p);
                assert!(
                    (-lin.a[(i, j)] - dfdy).abs() <= 1e-6 * (1.0 + dfdy.abs()),
                    "∂F{i}/∂y{j}: {} against {dfdy}",
                    -lin.a[(i, j)]
                );
                assert!(
                    (lin.e[(i, j)] - dfdyp).abs() <= 1e-6 * (1.0 + dfdyp.abs()),
                    "∂F{i}/∂y′{j}: {} against {dfdyp}",
                    lin.e[(i, j)]
                );
            }
        }
    }
}

#[test]
fn a_motor_spinning_at_its_steady_speed_keeps_its_angle_free() {
    let spec = DcMotor::example();
    let speed = spec.speed();
    let (b, k) = (spec.b, spec.k);
    let model = Hand::new(spec);
    let yp = [speed, 0.0, 0.0];
    let steady = steady_state(
        &model,
        0.0,
        &[1.25, 0.0, 0.0],
        &yp,
        &SteadyOptions::default(),
    )
    .unwrap();
    assert_eq!(steady.undetermined, [0], "the angle is free: {steady:?}");
    assert_eq!(steady.y[0], 1.25, "the angle keeps its guess");
    assert_rel(steady.y[1], speed, 1e-12, "ω = Ω");
    assert_rel(steady.y[2], b * speed / k, 1e-12, "i = b Ω / k");

    // Its modes: the angle's zero eigenvalue and the roots of (J s + b)(L s + R) + k² = 0.
    let lin = linearize(&model, 0.0, &steady.y, &yp).unwrap();
    let modes = modes(&lin, &ModeOptions::default()).unwrap();
    assert_eq!(modes.zero.len(), 1, "{modes:?}");
    let shape = &modes.zero[0].shape;
    assert_eq!(shape[0], 1.0);
    assert!(
        shape[1].abs() < 1e-12 && shape[2].abs() < 1e-12,
        "{shape:?}"
    );
    let m = &model.0;
    let (qa, qb, qc) = (m.j * m.ind, m.j * m.r + b * m.ind, b * m.r + k * k);
    let disc = qb * qb - 4.0 * qa * qc;
    assert!(disc > 0.0, "this motor is overdamped");
    let roots = [
        (-qb + disc.sqrt()) / (2.0 * qa),
        (-qb - disc.sqrt()) / (2.0 * qa),
    ];
    assert_eq!(modes.real.len(), 2, "{modes:?}");
    assert_rel(modes.real[0].eigenvalue, roots[0], 1e-12, "slow root");
    assert_rel(modes.real[1].eigenvalue, roots[1], 1e-12, "fast root");

    // At a speed its voltage cannot hold there is no steady state.
    let err = steady_state(
        &model,
        0.0,
        &[0.0; 3],
        &[1.1 * speed, 0.0, 0.0],
        &SteadyOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(err, AnalysisError::NoSteadyState { rank: 2, n: 3, .. }),
        "{err:?}"
    );
}

#[test]
fn a_guess_that_is_already_a_solution_takes_one_iteration() {
    let model = Hand::new(MassSpring {
        m: 1.0,
        c: 0.0,
        k: 4.0,
    });
    let steady = steady_state(
        &model,
        0.0,
        &[0.0, 0.0],
        &[0.0, 0.0],
        &SteadyOptions::default(),
    )
    .unwrap();
    assert_eq!(steady.iterations, 1);
    assert_eq!(steady.y, [0.0, 0.0]);
    assert_eq!(steady.residual_norm, 0.0);
}

#[test]
fn errors_name_what_is_wrong() {
    // No analytic Jacobian.
    let err = linearize(&ResidualOnly, 0.0, &[0.0], &[0.0]).unwrap_err();
    assert_eq!(err, AnalysisError::NoJacobian);
    let err = steady_state(
        &ResidualOnly,
        0.0,
        &[0.0],
        &[0.0],
        &SteadyOptions::default(),
    );
    assert_eq!(err.unwrap_err(), AnalysisError::NoJacobian);

    // Lengths and values.
    let model = Hand::new(MassSpring {
        m: 1.0,
        c: 0.0,
        k: 1.0,
    });
    let err = linearize(&model, 0.0, &[0.0, 0.0], &[0.0]).unwrap_err();
    assert!(matches!(
        err,
        AnalysisError::LengthMismatch {
            what: "yp",
            expected: 2,
            found: 1
        }
    ));
    let err = linearize(&model, 0.0, &[0.0], &[0.0]).unwrap_err();
    assert!(matches!(
        err,
        AnalysisError::PatternMismatch {
            expected: 1,
            found: 2
        }
    ));
    let err = linearize(&model, 0.0, &[f64::NAN, 0.0], &[0.0, 0.0]).unwrap_err();
    assert!(matches!(
        err,
        AnalysisError::NonFiniteInput {
            what: "y",
            index: 0,
            ..
        }
    ));
    let options = SteadyOptions {
        rtol: -1.0,
        ..SteadyOptions::default()
    };
    let err = steady_state(&model, 0.0, &[0.0, 0.0], &[0.0, 0.0], &options).unwrap_err();
    assert!(matches!(
        err,
        AnalysisError::InvalidOption { what: "rtol", .. }
    ));

    // A state on which nothing depends: the pencil is singular, and the state is named.
    let dangling = Hand::new(Dangling);
    let lin = linearize(&dangling, 0.0, &[0.0, 0.0], &[0.0, 0.0]).unwrap();
    let err = modes(&lin, &ModeOptions::default()).unwrap_err();
    assert_eq!(
        err,
        AnalysisError::SingularPencil {
            state: Some(1),
            equation: None
        }
    );
    assert!(err.to_string().contains("y[1]"), "{err}");

    // Mismatched matrices.
    let a = Mat::<f64>::zeros(2, 2);
    let e = Mat::<f64>::zeros(3, 3);
    let err = pencil_modes(a.as_ref(), e.as_ref(), &ModeOptions::default()).unwrap_err();
    assert!(matches!(
        err,
        AnalysisError::LengthMismatch { what: "E", .. }
    ));
}

#[test]
fn badly_scaled_units_keep_their_modes() {
    // An electrical time constant of 10 µs next to a 1 Hz mechanical mode, in units that put
    // 12 orders of magnitude between the entries (L = 1e-8, R = 1e-3; m = 1e4, k = 4π² 1e4).
    struct Mixed;
    impl Spec for Mixed {
        fn n(&self) -> usize {
            3
        }
        fn residual(&self, y: &[f64], yp: &[f64], out: &mut [f64]) {
            let (a, e) = self.parts(y, yp);
            for i in 0..3 {
                out[i] = (0..3).map(|j| a[i][j] * y[j] + e[i][j] * yp[j]).sum();
            }
        }
        fn parts(&self, _y: &[f64], _yp: &[f64]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
            let k = 4.0 * PI * PI * 1e4;
            (
                vec![
                    vec![0.0, -1.0, 0.0],
                    vec![k, 0.0, 0.0],
                    vec![0.0, 0.0, 1e-3],
                ],
                vec![
                    vec![1.0, 0.0, 0.0],
                    vec![0.0, 1e4, 0.0],
                    vec![0.0, 0.0, 1e-8],
                ],
            )
        }
    }
    let modes = modes_at_rest(&Hand::new(Mixed));
    assert_eq!(modes.oscillatory.len(), 1, "{modes:?}");
    assert_rel(
        modes.oscillatory[0].natural_frequency_hz,
        1.0,
        1e-12,
        "1 Hz",
    );
    assert_eq!(modes.real.len(), 1);
    assert_rel(modes.real[0].time_constant, 1e-5, 1e-12, "10 µs");
}

/// A fixed–fixed chain of N equal masses between N + 1 equal springs, as the pencil of
/// y = [x₁ … x_N, v₁ … v_N].
fn chain_pencil(n_masses: usize, m: f64, k: f64) -> (Mat<f64>, Mat<f64>) {
    let n = 2 * n_masses;
    let a = Mat::from_fn(n, n, |i, j| {
        if i < n_masses {
            // x′ = v
            f64::from(u8::from(j == i + n_masses))
        } else {
            // m v′ = −k (2 x_i − x_{i−1} − x_{i+1})
            let row = i - n_masses;
            if j == row {
                -2.0 * k
            } else if j < n_masses && j.abs_diff(row) == 1 {
                k
            } else {
                0.0
            }
        }
    });
    let e = Mat::from_fn(n, n, |i, j| {
        if i != j {
            0.0
        } else if i < n_masses {
            1.0
        } else {
            m
        }
    });
    (a, e)
}

#[test]
fn a_chain_of_masses_has_the_closed_form_spectrum() {
    // ω_j = 2 √(k/m) sin(j π / (2 (N + 1))), j = 1 … N.
    // 80 states: beyond the size (75) where faer would switch to its blocked QZ.
    let (n_masses, m, k) = (40, 0.2, 500.0);
    let (a, e) = chain_pencil(n_masses, m, k);
    let modes = pencil_modes(a.as_ref(), e.as_ref(), &ModeOptions::default()).unwrap();
    assert_eq!(modes.oscillatory.len(), n_masses, "{modes:?}");
    assert!(modes.real.is_empty() && modes.zero.is_empty() && modes.infinite == 0);
    for (j, mode) in modes.oscillatory.iter().enumerate() {
        let angle = (j + 1) as f64 * PI / (2.0 * (n_masses + 1) as f64);
        let omega = 2.0 * (k / m).sqrt() * angle.sin();
        assert_rel(
            mode.natural_frequency_hz,
            omega / TAU,
            1e-11,
            "chain frequency",
        );
        assert!(mode.damping_ratio.abs() < 1e-10);
        assert!(eigen_residual(&a, &e, mode.eigenvalue, &mode.shape) < 1e-13);
        // The shape of mode j is sin(i j π / (N + 1)) in the positions.
        let x0 = mode.shape[0];
        for i in 0..n_masses {
            let expected = ((i + 1) as f64 * 2.0 * angle).sin() / (2.0 * angle).sin();
            assert!(
                (mode.shape[i] / x0 - expected).norm() < 1e-9,
                "mode {j}, mass {i}: {} against {expected}",
                mode.shape[i] / x0
            );
        }
    }
    // Without balancing the (here well-scaled) pencil gives the same frequencies.
    let plain = ModeOptions {
        balance: false,
        ..ModeOptions::default()
    };
    let unbalanced = pencil_modes(a.as_ref(), e.as_ref(), &plain).unwrap();
    for (p, q) in unbalanced.oscillatory.iter().zip(&modes.oscillatory) {
        assert_rel(
            p.natural_frequency_hz,
            q.natural_frequency_hz,
            1e-11,
            "unbalanced",
        );
    }
}

#[test]
fn the_inverted_equilibrium_is_unstable() {
    let (m, l, g, c) = (0.8, 0.5, 9.81, 0.1);
    let tau = 0.6 * m * g * l;
    let model = Hand::new(Pendulum { m, l, g, c, tau });
    // Above the horizontal: the equilibrium π − θ*.
    let steady = steady_state(
        &model,
        0.0,
        &[2.6, 0.0],
        &[0.0, 0.0],
        &SteadyOptions::default(),
    )
    .unwrap();
    assert_rel(steady.y[0], PI - 0.6_f64.asin(), 1e-12, "π − θ*");
    let lin = linearize(&model, 0.0, &steady.y, &[0.0, 0.0]).unwrap();
    let modes = modes(&lin, &ModeOptions::default()).unwrap();
    assert_eq!(modes.real.len(), 2, "{modes:?}");
    // m l² λ² + c λ + m g l cos θ = 0 with cos θ < 0: one root of each sign.
    let (qa, qb, qc) = (m * l * l, c, m * g * l * steady.y[0].cos());
    let disc = (qb * qb - 4.0 * qa * qc).sqrt();
    let (grow, decay) = ((-qb + disc) / (2.0 * qa), (-qb - disc) / (2.0 * qa));
    let (slow, fast) = (&modes.real[0], &modes.real[1]);
    assert_rel(slow.eigenvalue, grow, 1e-12, "growing root");
    assert_rel(fast.eigenvalue, decay, 1e-12, "decaying root");
    assert!(!slow.is_stable() && fast.is_stable());
}

#[test]
fn small_pencils() {
    // 1 × 1: RC decay, C u′ = −u / R.
    let a = Mat::from_fn(1, 1, |_, _| -1.0 / 50.0);
    let e = Mat::from_fn(1, 1, |_, _| 2e-6);
    let modes = pencil_modes(a.as_ref(), e.as_ref(), &ModeOptions::default()).unwrap();
    assert_eq!(modes.real.len(), 1);
    assert_rel(modes.real[0].time_constant, 1e-4, 1e-14, "RC");
    assert_eq!(modes.real[0].shape, [1.0]);
    // 1 × 1 algebraic: only an infinite eigenvalue.
    let e = Mat::<f64>::zeros(1, 1);
    let modes = pencil_modes(a.as_ref(), e.as_ref(), &ModeOptions::default()).unwrap();
    assert_eq!((modes.infinite, modes.finite()), (1, 0));
    // 0 × 0.
    let empty = Mat::<f64>::zeros(0, 0);
    let modes = pencil_modes(empty.as_ref(), empty.as_ref(), &ModeOptions::default()).unwrap();
    assert_eq!((modes.infinite, modes.finite()), (0, 0));
}

#[test]
fn a_critically_damped_oscillator_has_a_double_real_eigenvalue_with_finite_shapes() {
    // c = 2 √(k m): λ = −√(k/m) twice, a defective pair (one eigenvector).
    let (m, k) = (1.0, 4.0);
    let model = Hand::new(MassSpring {
        m,
        c: 2.0 * (k * m).sqrt(),
        k,
    });
    let modes = modes_at_rest(&model);
    let omega_n = (k / m).sqrt();
    let rates: Vec<f64> = modes
        .real
        .iter()
        .map(|r| r.eigenvalue)
        .chain(modes.oscillatory.iter().map(|o| -o.damping_ratio * omega_n))
        .collect();
    assert!(!rates.is_empty(), "{modes:?}");
    for rate in rates {
        assert_rel(rate, -omega_n, 1e-7, "the double root −ω_n");
    }
    // Every shape is the one eigenvector [x, v] = [1, −ω_n], normalised on v.
    for mode in &modes.real {
        assert!(
            (mode.shape[0] + 1.0 / omega_n).abs() < 1e-7,
            "{:?}",
            mode.shape
        );
        assert_eq!(mode.shape[1], 1.0);
    }
}
