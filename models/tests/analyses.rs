//! `lmc steady`, `lmc linearize` and `lmc modes` end to end (the `lmc` binary, as a user runs
//! it), against hand-written matrices, closed forms solved here independently, and central
//! differences of `lmc residual`.

#[path = "harness/mod.rs"]
mod common;

use common::{lmc, lmc_error, lmc_json, matrix};

use std::f64::consts::PI;

use serde_json::Value;

fn numbers(value: &Value) -> Vec<f64> {
    value
        .as_array()
        .expect("an array")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

fn assert_rel(x: f64, expected: f64, tol: f64, what: &str) {
    let err = (x - expected).abs() / expected.abs();
    assert!(
        err <= tol,
        "{what}: {x} vs {expected} (relative error {err:e} > {tol:e})"
    );
}

// The RLC circuit of models/rlc.lm: R = 10 Ω, Lc = 0.1 H, C = 1e-4 F, source U sin(2πft).
const R: f64 = 10.0;
const LC: f64 = 0.1;
const C: f64 = 1e-4;

/// E and A of the RLC circuit at rest (q = i = 0, t = 0, where the source is 0), by hand.
/// States q, der(q) = i, W_supplied; rows: q′ − i = 0, Lc i′ + R i + q/C − u(t) = 0 and the
/// audit W′ + R i² − u i = 0, whose derivatives 2 R i − u and −i vanish at rest.
fn rlc_by_hand(r: f64) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let e = vec![vec![1.0, 0.0, 0.0], vec![0.0, LC, 0.0], vec![0.0, 0.0, 1.0]];
    let a = vec![
        vec![0.0, 1.0, 0.0],
        vec![-1.0 / C, -r, 0.0],
        vec![0.0, 0.0, 0.0],
    ];
    (e, a)
}

#[test]
fn the_rlc_circuit_at_rest_is_the_hand_written_descriptor_system() {
    for (r, extra) in [(R, None), (20.0, Some("R=20"))] {
        let mut args = vec!["linearize", "rlc", "--json"];
        if let Some(set) = extra {
            args.extend(["--set", set]);
        }
        let json = lmc_json(&args);
        let (e, a) = rlc_by_hand(r);
        assert_eq!(matrix(&json["E"]), e, "E with R = {r}");
        assert_eq!(matrix(&json["A"]), a, "A with R = {r}");
        let names: Vec<&str> = json["states"]
            .as_array()
            .expect("states")
            .iter()
            .map(|s| s["name"].as_str().expect("a name"))
            .collect();
        assert_eq!(names, ["q", "der(q)", "W_supplied"]);
        assert_eq!(json["states"][0]["unit"], "C");
        assert_eq!(json["states"][0]["kind"], "differential");
        assert_eq!(json["equations"].as_array().expect("equations").len(), 3);
        assert_eq!(json["point"]["kind"], "at_rest");
        assert_eq!(json["point"]["t"], 0.0);
        assert_eq!(numbers(&json["point"]["residual"]), [0.0; 3]);
    }
}

#[test]
fn the_rlc_modes_have_the_closed_form_frequency_and_damping() {
    for (r, set) in [(R, "R=10"), (20.0, "R=20"), (1.0, "R=1")] {
        let json = lmc_json(&["modes", "rlc", "--set", set, "--json"]);
        let f_n = 1.0 / (LC * C).sqrt() / (2.0 * PI);
        let zeta = r / 2.0 * (C / LC).sqrt();
        let frequencies = numbers(&json["frequencies_hz"]);
        assert_eq!(frequencies.len(), 1, "{json}");
        assert_rel(frequencies[0], f_n, 1e-9, "natural frequency");
        assert_rel(
            numbers(&json["damping_ratios"])[0],
            zeta,
            1e-9,
            "damping ratio",
        );
        assert_rel(
            numbers(&json["damped_frequencies_hz"])[0],
            f_n * (1.0 - zeta * zeta).sqrt(),
            1e-9,
            "damped frequency",
        );
        // The supplied work is a zero mode (no equation depends on it); nothing is algebraic.
        let zero = json["zero_modes"].as_array().expect("zero modes");
        assert_eq!(zero.len(), 1);
        assert_eq!(zero[0]["shape"]["W_supplied"], 1.0);
        assert_eq!(json["infinite"], 0);
        assert_eq!(json["real_modes"].as_array().expect("real modes").len(), 0);
        // The shape: q and i = λ q, scaled so that the largest component is 1.
        let shape = &json["shapes"][0];
        let (q, i) = (&shape["q"], &shape["der(q)"]);
        let lambda = json["eigenvalues"][0].clone();
        let (lr, li) = (lambda[0].as_f64().unwrap(), lambda[1].as_f64().unwrap());
        let (qr, qi) = (q[0].as_f64().unwrap(), q[1].as_f64().unwrap());
        let (ir, ii) = (i[0].as_f64().unwrap(), i[1].as_f64().unwrap());
        assert!((ir - (lr * qr - li * qi)).abs() < 1e-9 * lr.hypot(li));
        assert!((ii - (lr * qi + li * qr)).abs() < 1e-9 * lr.hypot(li));
    }
    let (ok, text, stderr) = lmc(&["modes", "rlc"]);
    assert!(ok, "{stderr}");
    assert!(text.contains("5.032921e1"), "{text}");
    assert!(text.contains("zero modes (1)"), "{text}");
    assert!(text.contains("not a vibration at 0 Hz"), "{text}");
}

#[test]
fn the_linearisation_of_frms_at_rest_equals_central_differences_of_lmc_residual() {
    let json = lmc_json(&["linearize", "frms", "--json"]);
    let (e, a) = (matrix(&json["E"]), matrix(&json["A"]));
    let y = numbers(&json["point"]["y"]);
    let yp = numbers(&json["point"]["yp"]);
    let n = y.len();
    assert!(n >= 10, "frms has {n} states");
    let join = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:e}"))
            .collect::<Vec<_>>()
            .join(",")
    };
    let residual = |y: &[f64], yp: &[f64]| -> Vec<f64> {
        let json = lmc_json(&["residual", "frms", "--y", &join(y), "--yp", &join(yp)]);
        numbers(&json["residual"])
    };
    // Column j of ∂F/∂y (by y) and of ∂F/∂y′ (by y′), by central differences.
    let mut worst: f64 = 0.0;
    for by_rate in [false, true] {
        for j in 0..n {
            let base = if by_rate { &yp } else { &y };
            let h = 1e-5 * (1.0 + base[j].abs());
            let (mut plus, mut minus) = (base.clone(), base.clone());
            plus[j] += h;
            minus[j] -= h;
            let (f_plus, f_minus) = if by_rate {
                (residual(&y, &plus), residual(&y, &minus))
            } else {
                (residual(&plus, &yp), residual(&minus, &yp))
            };
            for i in 0..n {
                let difference = (f_plus[i] - f_minus[i]) / (2.0 * h);
                // E = ∂F/∂y′, A = −∂F/∂y.
                let exact = if by_rate { e[i][j] } else { -a[i][j] };
                let row_scale = (0..n)
                    .map(|k| e[i][k].abs().max(a[i][k].abs()))
                    .fold(0.0, f64::max);
                let err = (difference - exact).abs() / exact.abs().max(1e-3 * row_scale);
                worst = worst.max(err);
                assert!(
                    err <= 1e-6,
                    "{} [{i}][{j}]: exact {exact:e}, central difference {difference:e} ({err:e})",
                    if by_rate { "∂F/∂y′" } else { "∂F/∂y" }
                );
            }
        }
    }
    eprintln!("largest relative difference: {worst:e}");
}

/// The roots β of the frequency equation of a clamped–free Euler–Bernoulli beam with a tip
/// mass M (mass ratio μ = M/(ρAL)): 1 + cos β cosh β + μ β (cos β sinh β − sin β cosh β) = 0,
/// by a scan for sign changes and bisection.
fn tip_mass_roots(mu: f64, count: usize) -> Vec<f64> {
    let f = |b: f64| 1.0 + b.cos() * b.cosh() + mu * b * (b.cos() * b.sinh() - b.sin() * b.cosh());
    let mut roots = Vec::new();
    let step = 1e-3;
    let mut lo = step;
    while roots.len() < count {
        let hi = lo + step;
        if f(lo).signum() != f(hi).signum() {
            let (mut a, mut b) = (lo, hi);
            for _ in 0..200 {
                let m = 0.5 * (a + b);
                if f(a).signum() == f(m).signum() {
                    a = m;
                } else {
                    b = m;
                }
            }
            roots.push(0.5 * (a + b));
        }
        lo = hi;
        assert!(lo < 100.0, "roots not found");
    }
    roots
}

/// The first three natural frequencies [Hz] of the beam of tests/data/cantilever_tip_mass.lm
/// from the frequency equation, ω = β²/L² √(EI/(ρA)).
fn cantilever_frequencies() -> Vec<f64> {
    let (l, b, h, e, rho, m_tip) = (0.4_f64, 0.045_f64, 0.003_f64, 25.24e9, 2030.0, 1.0);
    let (area, inertia) = (b * h, b * h.powi(3) / 12.0);
    let mu = m_tip / (rho * area * l);
    tip_mass_roots(mu, 3)
        .iter()
        .map(|beta| beta * beta / (l * l) * (e * inertia / (rho * area)).sqrt() / (2.0 * PI))
        .collect()
}

/// `lmc modes` of a model file against the frequency equation: the relative errors of the
/// first three natural frequencies (undamped, six modes).
fn cantilever_errors(file: &str) -> Vec<f64> {
    let exact = cantilever_frequencies();
    let json = lmc_json(&["modes", file, "--json", "-q"]);
    let computed = numbers(&json["frequencies_hz"]);
    assert_eq!(computed.len(), 6, "six modes: {computed:?}");
    assert!(
        numbers(&json["damping_ratios"])
            .iter()
            .all(|z| z.abs() < 1e-9)
    );
    (0..3)
        .map(|k| {
            let err = (computed[k] - exact[k]).abs() / exact[k];
            eprintln!(
                "{file} mode {}: lmc modes {:.6} Hz, frequency equation {:.6} Hz, relative error {err:.3e}",
                k + 1,
                computed[k],
                exact[k]
            );
            err
        })
        .collect()
}

#[test]
fn a_cantilever_with_a_tip_mass_in_a_polynomial_basis_has_the_closed_form_frequencies() {
    // Six `jacobi` modes: errors 1e-15, 2e-6 and 2.8e-4 for the first three.
    for (k, err) in cantilever_errors("tests/data/cantilever_tip_mass_jacobi.lm")
        .into_iter()
        .enumerate()
    {
        assert!(err < 1e-3, "mode {}: relative error {err:e}", k + 1);
    }
}

#[test]
fn a_cantilever_with_a_tip_mass_in_its_own_eigenfunctions_converges_slowly_in_mode_three() {
    // Six clamped–free eigenfunctions (`basis cantilever`) reach 0.1 % for the first two
    // frequencies (8.9e-5, 8.9e-4) but not for the third (3.1e-3): every one of them has zero
    // shear force at the free end, while the tip mass (μ = M/(ρAL) = 9.1) needs the shear
    // EI w‴(L) = −M ω² w(L) there, so the Ritz series converges slowly. The check for mode 3
    // is 0.5 %, not 0.1 %, on purpose; the polynomial basis above meets 0.1 % in all three.
    let errors = cantilever_errors("tests/data/cantilever_tip_mass.lm");
    assert!(errors[0] < 1e-3 && errors[1] < 1e-3, "{errors:?}");
    assert!(errors[2] < 5e-3, "{errors:?}");
    assert!(
        errors[2] > 1e-3,
        "mode 3 now meets 0.1 %: tighten this test ({errors:?})"
    );
    // The same frequencies as the build-time check of M and K (`lmc check`): the 0.3 % is the
    // basis's, not the linearisation's.
    let (ok, stdout, stderr) = lmc(&["check", "tests/data/cantilever_tip_mass.lm"]);
    assert!(ok, "{stderr}");
    let json = lmc_json(&["modes", "tests/data/cantilever_tip_mass.lm", "--json", "-q"]);
    let line = stdout
        .lines()
        .find(|l| l.contains("undamped mechanical frequencies"))
        .expect("the frequency line");
    let check: Vec<f64> = line
        .rsplit_once(": [")
        .expect("a list")
        .1
        .trim_end_matches(']')
        .split(", ")
        .map(|x| x.parse().expect("a number"))
        .collect();
    for (a, b) in numbers(&json["frequencies_hz"]).iter().zip(&check) {
        assert_rel(
            *a,
            *b,
            1e-6,
            "lmc modes against lmc check (printed to 7 digits)",
        );
    }
}

#[test]
fn the_dc_motor_arm_settles_where_the_stall_torque_balances_gravity() {
    // models/dc_motor_arm.lm: at rest the current is U/R_a and the torque K U/R_a holds the
    // arm at sin θ = K U / (R_a m g l/2). The charge q is cyclic (only its current der(q) is a
    // state); the supplied work's rate is solved for.
    let (m, l, g, r_a, k) = (0.3, 0.25, 9.81, 1.5, 0.05);
    for u in [6.0_f64, 3.0] {
        let set = format!("U={u}");
        let json = lmc_json(&["steady", "dc_motor_arm", "--set", &set, "--json"]);
        let current = u / r_a;
        let theta = (k * current / (m * g * l / 2.0)).asin();
        let states = &json["states"];
        assert_rel(states["theta"]["value"].as_f64().unwrap(), theta, 1e-9, "θ");
        assert_eq!(states["der(q)"]["unit"], "A");
        assert_eq!(states["theta"]["rate"], 0.0);
        assert_rel(
            states["der(q)"]["value"].as_f64().unwrap(),
            current,
            1e-9,
            "i",
        );
        // The supplied power at a standstill is all dissipated: W′ = U i − R_a i² = 0.
        assert!(states["W_supplied"]["rate"].as_f64().unwrap().abs() < 1e-9);
        let solved: Vec<&str> = json["solved_rates"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        assert_eq!(solved, ["W_supplied"]);
        assert!(json["residual_norm"].as_f64().unwrap() < 1e-9);
        assert!(json["iterations"].as_u64().unwrap() >= 1);
        assert_eq!(json["t"], 0.0);
        assert_eq!(json["model"], "dc_motor_arm");
    }
    let (ok, text, stderr) = lmc(&["steady", "dc_motor_arm"]);
    assert!(ok, "{stderr}");
    assert!(text.contains("steady state of `dc_motor_arm`"), "{text}");
    assert!(text.contains("(solved for)"), "{text}");
}

#[test]
fn a_torque_beyond_what_gravity_holds_has_no_steady_state() {
    // K U/R_a = 0.4 N·m > m g l/2 = 0.368 N·m.
    let stderr = lmc_error(&["steady", "dc_motor_arm", "--set", "U=12"]);
    assert!(
        stderr.contains("no steady state of `dc_motor_arm` at t = 0"),
        "{stderr}"
    );
    assert!(stderr.contains("`equation of motion of theta`"), "{stderr}");
    // The same for a linearisation at that steady state.
    let stderr = lmc_error(&["modes", "dc_motor_arm", "--set", "U=12", "--steady"]);
    assert!(stderr.contains("no steady state"), "{stderr}");
}

#[test]
fn the_pi_controlled_motor_settles_at_its_set_point() {
    // models/pi_motor.lm: ω = ω_ref = 100, torque K i = b ω, u = R_a i + K ω, u = K_i z.
    let (b, r_a, k, k_i, omega) = (1e-4, 1.0, 0.05, 2.0, 100.0);
    let i = b * omega / k;
    let u = r_a * i + k * omega;
    for speed in [None, Some("theta=100")] {
        let mut args = vec!["steady", "pi_motor", "--json"];
        if let Some(speed) = speed {
            args.extend(["--speed", speed]);
        }
        let json = lmc_json(&args);
        let states = &json["states"];
        assert_rel(
            states["der(theta)"]["value"].as_f64().unwrap(),
            omega,
            1e-9,
            "ω",
        );
        assert_rel(states["theta"]["rate"].as_f64().unwrap(), omega, 1e-9, "θ′");
        assert_rel(states["der(q)"]["value"].as_f64().unwrap(), i, 1e-9, "i");
        assert_rel(states["u"]["value"].as_f64().unwrap(), u, 1e-9, "u");
        assert_rel(states["z"]["value"].as_f64().unwrap(), u / k_i, 1e-9, "z");
        let solved = json["solved_rates"].to_string();
        // A given speed is imposed; without it the angle's rate is solved for.
        assert_eq!(solved.contains("\"theta\""), speed.is_none(), "{solved}");
    }
}

#[test]
fn names_in_options_are_checked_with_the_valid_choices() {
    let stderr = lmc_error(&["steady", "rlc", "--guess", "x=1"]);
    assert!(
        stderr.contains("has no state `x`; its states are: q, der(q), W_supplied"),
        "{stderr}"
    );
    let stderr = lmc_error(&["steady", "pi_motor", "--speed", "der(theta)=1"]);
    assert!(stderr.contains("--speed theta=V"), "{stderr}");
    let stderr = lmc_error(&["steady", "pi_motor", "--speed", "u=1"]);
    assert!(stderr.contains("algebraic"), "{stderr}");
    let stderr = lmc_error(&["steady", "rlc", "--guess", "q=1", "--guess", "q=2"]);
    assert!(stderr.contains("given twice"), "{stderr}");
    let stderr = lmc_error(&["steady", "rlc", "--set", "Q=1"]);
    assert!(stderr.contains("no parameter `Q`"), "{stderr}");
    let stderr = lmc_error(&["linearize", "rlc", "--guess", "q=1"]);
    assert!(stderr.contains("need --steady"), "{stderr}");
    let stderr = lmc_error(&["linearize", "rlc", "--t", "-1"]);
    assert!(stderr.contains("positive"), "{stderr}");
    let (ok, _, stderr) = lmc(&["modes", "rlc", "--at-rest", "--steady"]);
    assert!(!ok && stderr.contains("cannot be used with"), "{stderr}");
}

#[test]
fn the_modes_json_has_its_keys_and_ascending_frequencies() {
    let json = lmc_json(&["modes", "frms", "--modes", "3", "--json"]);
    for key in [
        "model",
        "point",
        "frequencies_hz",
        "damping_ratios",
        "damped_frequencies_hz",
        "eigenvalues",
        "shapes",
        "real_modes",
        "zero_modes",
        "infinite",
        "oscillatory_total",
        "real_total",
    ] {
        assert!(json.get(key).is_some(), "no key `{key}` in {json}");
    }
    let frequencies = numbers(&json["frequencies_hz"]);
    assert!(frequencies.len() >= 3, "{frequencies:?}");
    assert!(
        frequencies.windows(2).all(|w| w[0] <= w[1]),
        "{frequencies:?}"
    );
    let n = frequencies.len();
    assert_eq!(numbers(&json["damping_ratios"]).len(), n);
    assert_eq!(numbers(&json["damped_frequencies_hz"]).len(), n);
    assert_eq!(json["shapes"].as_array().unwrap().len(), n);
    assert!(json["shapes"][0]["theta_m"].is_array());
    // --count keeps the lowest.
    let two = lmc_json(&["modes", "frms", "--modes", "3", "--count", "2", "--json"]);
    assert_eq!(numbers(&two["frequencies_hz"]), frequencies[..2]);
    assert_eq!(two["oscillatory_total"], n);
}

#[test]
fn a_linearisation_at_time_t_is_taken_on_the_simulated_trajectory() {
    let t = 0.013;
    let json = lmc_json(&[
        "linearize",
        "rlc",
        "--t",
        "0.013",
        "--rtol",
        "1e-9",
        "--json",
    ]);
    assert_eq!(json["point"]["kind"], "simulation");
    assert_eq!(json["point"]["t"], t);
    let y = numbers(&json["point"]["y"]);
    assert!(y[1].abs() > 1e-3, "a current flows: {y:?}");
    // The residual at the simulated point is small, and the audit row's ∂F/∂i = 2 R i − u(t).
    let residual = numbers(&json["point"]["residual"]);
    assert!(residual.iter().all(|f| f.abs() < 1e-5), "{residual:?}");
    let a = matrix(&json["A"]);
    let u = (2.0 * PI * 50.0 * t).sin();
    assert_rel(-a[2][1], 2.0 * R * y[1] - u, 1e-12, "∂F_W/∂i");
    let (e0, a0) = rlc_by_hand(R);
    assert_eq!(matrix(&json["E"]), e0);
    assert_eq!(a[1], a0[1]);
}

#[test]
fn check_says_what_its_frequencies_are_and_prints_no_zero_frequency() {
    let (ok, stdout, stderr) = lmc(&["check", "cart_pendulum.lm"]);
    assert!(ok, "{stderr}");
    let line = stdout
        .lines()
        .find(|l| l.contains("undamped mechanical frequencies at the initial state [Hz]"))
        .expect("the frequency line");
    assert!(!line.contains("0.000000e0"), "{line}");
    assert!(stdout.contains("zero-stiffness directions: 1"), "{stdout}");
}

#[test]
fn the_arm_held_by_the_motor_swings_at_its_gravity_stiffness() {
    // Linearised at its steady state, the arm is a pendulum of stiffness (m g l/2) cos θ and
    // inertia J = J_m + m l²/3, damped by the bearing and the back-EMF; the current decays with
    // about R_a/L_a and the supplied work is a zero mode. (The steady state's speed is zero up
    // to round-off, 1e-33, which once spoiled the balancing of the pencil: every mode came out
    // as a zero mode.)
    let (j_m, m, l, g, r_a, k, u) = (2e-4, 0.3, 0.25, 9.81, 1.5, 0.05, 6.0_f64);
    let theta = (k * u / r_a / (m * g * l / 2.0)).asin();
    let inertia = j_m + m * l * l / 3.0;
    let f_n = (m * g * l / 2.0 * theta.cos() / inertia).sqrt() / (2.0 * PI);
    let json = lmc_json(&["modes", "dc_motor_arm", "--steady", "--json"]);
    assert_eq!(json["point"]["kind"], "steady");
    let frequencies = numbers(&json["frequencies_hz"]);
    assert_eq!(frequencies.len(), 1, "{json}");
    assert_rel(frequencies[0], f_n, 5e-3, "pendulum frequency");
    let zeta = numbers(&json["damping_ratios"])[0];
    assert!(zeta > 0.0 && zeta < 0.1, "ζ = {zeta}");
    let real = json["real_modes"].as_array().expect("real modes");
    assert_eq!(real.len(), 1);
    assert_rel(
        -real[0]["eigenvalue"].as_f64().unwrap(),
        r_a / 2e-3,
        0.05,
        "current decay rate",
    );
    assert_eq!(json["zero_modes"].as_array().unwrap().len(), 1);
}
