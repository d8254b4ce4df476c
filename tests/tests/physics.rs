//! The whole pipeline against physics it does not share code with: a shipped model file is
//! parsed, checked and derived by `model-dsl`, compiled to Rust by `codegen` (the built-in
//! model of `models`) or interpreted (`models::interpreted`, the path of `lmc simulate FILE.lm`),
//! and integrated by `runtime`; its trajectory must match the exact solution of the same
//! physics written here by hand as a linear ODE z′ = A z and solved by the matrix exponential
//! (nalgebra's Padé approximant, z(t) = e^{At} z(0)), with either multistep formula.
//!
//! The models are linear (the RLC circuit) or linear once gravity is switched off (the DC motor
//! and arm), so the exponential is exact up to round-off, and a sinusoidal or constant source is
//! carried as extra states of A (s′ = ω c, c′ = −ω s; u′ = 0).

use model_dsl::DeriveOptions;
use models::interpreted::InterpretedModel;
use nalgebra::{DMatrix, DVector};
use runtime::{Atol, BdfConfig, DaeModel, Formula};

/// The relative tolerance of every run, and the error allowed against the exact solution,
/// relative to each compared state's largest magnitude along the exact trajectory. The solver
/// holds the global error to a few rtol (`runtime/tests`); 100 rtol leaves room for the worst
/// transient without letting a wrong equation (an error of order 1) through.
const RTOL: f64 = 1e-8;
const ALLOWED: f64 = 100.0 * RTOL;

/// The compiled and the interpreted form of the built-in model `name`, with parameters set.
fn both_forms(name: &str, params: &[(&str, f64)]) -> Vec<(&'static str, Box<dyn DaeModel>)> {
    let entry = models::registry::builtin_info(name).expect("a built-in model");
    let compiled: Box<dyn DaeModel> = (entry.make)();
    let system = model_dsl::compile(entry.source, &DeriveOptions::default())
        .unwrap_or_else(|_| panic!("`{name}` compiles"));
    let interpreted: Box<dyn DaeModel> = Box::new(InterpretedModel::new(&system));
    let mut forms = vec![("compiled", compiled), ("interpreted", interpreted)];
    for (_, model) in &mut forms {
        for &(param, value) in params {
            let idx = model
                .info()
                .param_index(param)
                .unwrap_or_else(|| panic!("`{name}` has a parameter `{param}`"));
            model.set_param(idx, value);
        }
    }
    forms
}

/// The index of the state called `state`.
fn state_index(model: &dyn DaeModel, state: &str) -> usize {
    model
        .info()
        .state_index(state)
        .unwrap_or_else(|| panic!("no state `{state}`"))
}

/// e^{A t} z₀ at each of `times`.
fn exact(a: &DMatrix<f64>, z0: &DVector<f64>, times: &[f64]) -> Vec<DVector<f64>> {
    times.iter().map(|&t| (a * t).exp() * z0).collect()
}

/// Runs `model` from its own initial state over `times` with each formula and compares the
/// named states with the exact trajectory's rows (`compared`: state name, row of z).
fn check(
    label: &str,
    model: &dyn DaeModel,
    times: &[f64],
    reference: &[DVector<f64>],
    compared: &[(&str, usize)],
) {
    for formula in [Formula::Ndf, Formula::Bdf] {
        let config = BdfConfig {
            rtol: RTOL,
            atol: Atol::Scalar(1e-14),
            formula,
            max_steps: 1_000_000,
            ..BdfConfig::default()
        };
        let t_end = *times.last().expect("times");
        let solution = runtime::solve(model, 0.0, t_end, times, &config)
            .unwrap_or_else(|e| panic!("{label} ({formula:?}): {e}"));
        for &(state, row) in compared {
            let idx = state_index(model, state);
            let scale = reference.iter().map(|z| z[row].abs()).fold(0.0, f64::max);
            assert!(scale > 0.0, "{label}: `{state}` stays zero");
            for (t, (y, z)) in solution.t.iter().zip(solution.y.iter().zip(reference)) {
                let error = (y[idx] - z[row]).abs() / scale;
                assert!(
                    error <= ALLOWED,
                    "{label} ({formula:?}): `{state}` at t = {t}: {:e} against the exact {:e} \
                     (error {error:.2e} of its largest magnitude {scale:e})",
                    y[idx],
                    z[row]
                );
            }
        }
    }
}

/// Output times: `count` equal intervals of [0, t_end], t = 0 included.
fn grid(t_end: f64, count: usize) -> Vec<f64> {
    (0..=count)
        .map(|k| t_end * k as f64 / count as f64)
        .collect()
}

/// `models/rlc.lm`: L q″ + R q′ + q/C = U sin(2π f t) from rest, in three regimes (lightly
/// damped, the shipped values, and overdamped), over five periods of the source.
#[test]
fn rlc_charge_and_current_follow_the_matrix_exponential() {
    let (lc, c, u, f) = (0.1, 1e-4, 1.0, 50.0);
    for r in [2.0, 10.0, 200.0] {
        let omega = 2.0 * std::f64::consts::PI * f;
        // z = (q, i, sin ωt, cos ωt)
        #[rustfmt::skip]
        let a = DMatrix::from_row_slice(4, 4, &[
            0.0,            1.0,     0.0,      0.0,
            -1.0 / (lc * c), -r / lc, u / lc,   0.0,
            0.0,            0.0,     0.0,      omega,
            0.0,            0.0,     -omega,   0.0,
        ]);
        let z0 = DVector::from_row_slice(&[0.0, 0.0, 0.0, 1.0]);
        let times = grid(5.0 / f, 50);
        let reference = exact(&a, &z0, &times);
        for (form, model) in both_forms("rlc", &[("R", r)]) {
            check(
                &format!("rlc, R = {r} Ohm, {form}"),
                model.as_ref(),
                &times,
                &reference,
                &[("q", 0), ("der(q)", 1)],
            );
        }
    }
}

/// `models/dc_motor_arm.lm` with gravity off: J θ″ = K i − b θ′ and L_a i′ + R_a i + K θ′ = U,
/// J = J_m + m l²/3, from rest: the electrical time constant L_a/R_a = 1.3 ms and the
/// mechanical one J R_a/K² ≈ 0.9 s, followed for 2 s.
#[test]
fn dc_motor_without_gravity_follows_the_matrix_exponential() {
    let (j_m, m, l, b) = (2e-4, 0.3, 0.25, 1e-3);
    let (l_a, r_a, k, u) = (2e-3, 1.5, 0.05, 6.0);
    let j = j_m + m * l * l / 3.0;
    // z = (θ, ω, i, 1)
    #[rustfmt::skip]
    let a = DMatrix::from_row_slice(4, 4, &[
        0.0, 1.0,        0.0,         0.0,
        0.0, -b / j,     k / j,       0.0,
        0.0, -k / l_a,   -r_a / l_a,  u / l_a,
        0.0, 0.0,        0.0,         0.0,
    ]);
    let z0 = DVector::from_row_slice(&[0.0, 0.0, 0.0, 1.0]);
    let times = grid(2.0, 40);
    let reference = exact(&a, &z0, &times);
    for (form, model) in both_forms("dc_motor_arm", &[("g", 0.0)]) {
        check(
            &format!("dc_motor_arm, g = 0, {form}"),
            model.as_ref(),
            &times,
            &reference,
            &[("theta", 0), ("der(theta)", 1), ("der(q)", 2)],
        );
    }
}

/// `models/rc_charging.lm`, a charge without inductance (a first-order coordinate): from
/// q(0) = 0 its charge is C·U·(1 − e^(−t/RC)) and its current, the state's rate and the output
/// `i`, (U/R)·e^(−t/RC) — i(0) = U/R from the consistent initial values. Compared to 1e-6 of
/// their largest magnitudes at rtol 1e-8, over five time constants.
#[test]
fn rc_circuit_without_inductance_follows_its_closed_form() {
    let (r, c, u) = (1000.0, 1e-6, 5.0);
    let tau = r * c;
    let times = grid(5.0 * tau, 50);
    for (form, model) in both_forms("rc_charging", &[]) {
        for formula in [Formula::Ndf, Formula::Bdf] {
            let config = BdfConfig {
                rtol: RTOL,
                atol: Atol::Scalar(1e-16),
                formula,
                record_outputs: true,
                ..BdfConfig::default()
            };
            let solution = runtime::solve(model.as_ref(), 0.0, 5.0 * tau, &times, &config)
                .unwrap_or_else(|e| panic!("rc_charging ({form}, {formula:?}): {e}"));
            let q = state_index(model.as_ref(), "q");
            let i_out = model.info().output_index("i").expect("an output `i`");
            for ((&t, y), out) in solution.t.iter().zip(&solution.y).zip(&solution.outputs) {
                let decay = (-t / tau).exp();
                let q_exact = c * u * (1.0 - decay);
                let i_exact = u / r * decay;
                let q_error = (y[q] - q_exact).abs() / (c * u);
                assert!(
                    q_error <= 1e-6,
                    "rc_charging ({form}, {formula:?}): q({t:e}) = {:e}, exact {q_exact:e}",
                    y[q]
                );
                let i_error = (out[i_out] - i_exact).abs() / (u / r);
                assert!(
                    i_error <= 1e-6,
                    "rc_charging ({form}, {formula:?}): i({t:e}) = {:e}, exact {i_exact:e}",
                    out[i_out]
                );
            }
        }
    }
}

/// `models/spring_damper_node.lm`: a mass on a spring whose far end, a massless node, is held
/// by a damper. With z = (x, v, n): x′ = v, m v′ = −k (x − n), c n′ = −k (n − x), solved by the
/// matrix exponential, from x(0) = 0.01 m.
#[test]
fn massless_node_between_spring_and_damper_follows_the_matrix_exponential() {
    let (m, k, c) = (1.0, 100.0, 5.0);
    #[rustfmt::skip]
    let a = DMatrix::from_row_slice(3, 3, &[
        0.0,     1.0, 0.0,
        -k / m,  0.0, k / m,
        k / c,   0.0, -k / c,
    ]);
    let z0 = DVector::from_row_slice(&[0.01, 0.0, 0.0]);
    let times = grid(2.0, 40);
    let reference = exact(&a, &z0, &times);
    for (form, model) in both_forms("spring_damper_node", &[]) {
        check(
            &format!("spring_damper_node, {form}"),
            model.as_ref(),
            &times,
            &reference,
            &[("x", 0), ("der(x)", 1), ("n", 2)],
        );
    }
}

/// The parallel-plate transducer of `models/transducer.lm` written by hand as an explicit ODE
/// in (x, v, q): x′ = v, m v′ = q²/(2εA) − k x − c v, R q′ = U − q (d0 − x)/(εA); classical
/// fourth-order Runge–Kutta with a step far below the electrical time constant
/// R·εA/d0 ≈ 8.9 µs. Returns the states at each of `times` (multiples of `h`).
fn transducer_by_hand(times: &[f64], h: f64) -> Vec<[f64; 3]> {
    let (m, k, c) = (1e-3, 100.0, 0.05);
    let (eps, area, d0, r, u) = (8.854e-12, 0.01, 1e-3, 1e5, 100.0);
    let f = |z: [f64; 3]| {
        let [x, v, q] = z;
        [
            v,
            (q * q / (2.0 * eps * area) - k * x - c * v) / m,
            (u - q * (d0 - x) / (eps * area)) / r,
        ]
    };
    let axpy =
        |z: [f64; 3], a: f64, d: [f64; 3]| [z[0] + a * d[0], z[1] + a * d[1], z[2] + a * d[2]];
    let mut z = [0.0; 3];
    let mut t = 0.0;
    let mut out = Vec::with_capacity(times.len());
    for &t_out in times {
        while t < t_out - 0.5 * h {
            let k1 = f(z);
            let k2 = f(axpy(z, h / 2.0, k1));
            let k3 = f(axpy(z, h / 2.0, k2));
            let k4 = f(axpy(z, h, k3));
            for i in 0..3 {
                z[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            t += h;
        }
        out.push(z);
    }
    out
}

/// The transducer (a charge without inductance coupled to a plate with inertia) against the
/// hand-written Runge–Kutta solution, to 1e-6 of each state's largest magnitude at rtol 1e-8,
/// and its energy audit below 1e-6 of the largest stored energy.
#[test]
fn electrostatic_transducer_matches_an_independent_solution_and_keeps_its_energy_balance() {
    let t_end = 0.05;
    let times = grid(t_end, 50);
    let reference = transducer_by_hand(&times, 1e-7);
    for (form, model) in both_forms("transducer", &[]) {
        let config = BdfConfig {
            rtol: RTOL,
            atol: Atol::Scalar(1e-20),
            max_steps: 1_000_000,
            record_outputs: true,
            ..BdfConfig::default()
        };
        let solution = runtime::solve(model.as_ref(), 0.0, t_end, &times, &config)
            .unwrap_or_else(|e| panic!("transducer ({form}): {e}"));
        let idx = [
            state_index(model.as_ref(), "x"),
            state_index(model.as_ref(), "der(x)"),
            state_index(model.as_ref(), "q"),
        ];
        for (row, &i) in idx.iter().enumerate() {
            let scale = reference.iter().map(|z| z[row].abs()).fold(0.0, f64::max);
            for ((t, y), z) in solution.t.iter().zip(&solution.y).zip(&reference) {
                let error = (y[i] - z[row]).abs() / scale;
                assert!(
                    error <= 1e-6,
                    "transducer ({form}): state {row} at t = {t}: {:e}, by hand {:e} ({error:.1e})",
                    y[i],
                    z[row]
                );
            }
        }
        let output = |name: &str| {
            model
                .info()
                .output_index(name)
                .unwrap_or_else(|| panic!("an output `{name}`"))
        };
        let (energy, audit) = (output("energy"), output("energy_audit"));
        let (mut largest, mut drift) = (0.0f64, 0.0f64);
        for out in &solution.outputs {
            largest = largest.max(out[energy].abs());
            drift = drift.max(out[audit].abs());
        }
        assert!(largest > 0.0, "the transducer stores energy");
        assert!(
            drift <= 1e-6 * largest,
            "transducer ({form}): energy audit {drift:e} against the energy {largest:e}"
        );
    }
}
