//! The derivation checked against equations written by hand.
//!
//! Each test transcribes a model's equations of motion independently (from the paper, or by
//! hand from the model's Lagrangian) and checks that the compiler's residual is the same
//! expression: symbolically (the expanded difference is zero in the pool) and numerically at
//! 100 random points. Every model's derived equations are also snapshotted as text and LaTeX.

use std::collections::BTreeMap;

use model_dsl::expr::ExprId;
use model_dsl::fields::{self, Basis};
use model_dsl::mechanics;
use model_dsl::{DeriveOptions, System};

fn compile(name: &str) -> System {
    let path = format!("{}/../models/{name}.lm", env!("CARGO_MANIFEST_DIR"));
    let source = std::fs::read_to_string(&path).expect("model file");
    match model_dsl::compile(&source, &DeriveOptions::default()) {
        Ok(system) => system,
        Err(d) => panic!("{}", model_dsl::diagnostics::render(&d, &path, &source)),
    }
}

/// Lowers hand-written text against the system's names plus named numeric constants.
fn hand(system: &mut System, text: &str, constants: &BTreeMap<&str, f64>) -> ExprId {
    let constants: Vec<(&str, f64)> = constants.iter().map(|(&n, &v)| (n, v)).collect();
    mechanics::expr_from_text_with(system, text, &constants)
        .unwrap_or_else(|e| panic!("{e} in `{text}`"))
}

/// A deterministic generator (SplitMix64), so that failures reproduce.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// Symbol values at a random point: parameters within ±50 % of their defaults, states and
/// rates in [−1, 1], time in [0, 1].
fn random_point(system: &System, rng: &mut Rng) -> Vec<f64> {
    let mut values = vec![0.0; system.pool.n_symbols()];
    values[system.time.index()] = rng.uniform(0.0, 1.0);
    for p in &system.params {
        values[p.sym.index()] = p.value * rng.uniform(0.5, 1.5);
    }
    for s in &system.states {
        values[s.y.index()] = rng.uniform(-1.0, 1.0);
        values[s.yp.index()] = rng.uniform(-1.0, 1.0);
    }
    values
}

/// The residual of the equation named `name` equals `expected`: symbolically, and at 100
/// random points.
fn assert_same(system: &mut System, name: &str, expected: ExprId) {
    let eq = system
        .equations
        .iter()
        .find(|e| e.name == name)
        .unwrap_or_else(|| panic!("no equation `{name}`"))
        .residual;
    let difference = system.pool.sub(eq, expected);
    let expanded = system.pool.expand(difference);
    assert!(
        system.pool.is_zero(expanded),
        "{name}: the derived and the hand-written equation differ by {}",
        system.pool.display(expanded)
    );
    assert_numerically_same(system, name, eq, expected, 1e-12);
}

fn assert_numerically_same(system: &System, name: &str, a: ExprId, b: ExprId, tol: f64) {
    let mut rng = Rng(0x5EED);
    for _ in 0..100 {
        let values = random_point(system, &mut rng);
        let (va, vb) = (system.pool.eval(a, &values), system.pool.eval(b, &values));
        let scale = va.abs().max(vb.abs()).max(1e-300);
        assert!(
            (va - vb).abs() <= tol * scale,
            "{name}: {va} (derived) vs {vb} (by hand)"
        );
    }
}

/// The paper's voltage equations (17)–(19) and mechanical equation (20), transcribed with
/// the residual convention "left side − right side", plus the beam's modal equations.
fn paper_equations() -> Vec<(&'static str, String)> {
    let eq17 = "L_u*der(der(e_u)) + M*der(der(e_v)) + M*der(der(e_w)) \
                - der(theta)*psi_f*sin(theta) + R_u*der(e_u) - U*sin(2*pi*f*t)";
    let eq18 = "L_v*der(der(e_v)) + M*der(der(e_u)) + M*der(der(e_w)) \
                - der(theta)*psi_f*sin(theta - 2*pi/3) + R_v*der(e_v) - U*sin(2*pi*f*t - 2*pi/3)";
    let eq19 = "L_w*der(der(e_w)) + M*der(der(e_v)) + M*der(der(e_u)) \
                - der(theta)*psi_f*sin(theta + 2*pi/3) + R_w*der(e_w) - U*sin(2*pi*f*t - 4*pi/3)";
    // Eq. (20) with ∫ρA ∂²w/∂t² dx = ρ·A·L·Σ I_k q̈_k and ∂²w/∂t²|_L = Σ P_k q̈_k.
    let eq20 = "(J_R + pi*rho_b*D^4*L_b/32 + 1/4*D^2*m_s + 1/4*D^2*rho*b*h*L + 1/4*D^2*m_e)*der(der(theta)) \
                + D/2*rho*b*h*L*(I_1*der(der(w_1)) + I_2*der(der(w_2))) \
                + D/2*m_e*(P_1*der(der(w_1)) + P_2*der(der(w_2))) \
                + der(e_u)*psi_f*sin(theta) + der(e_v)*psi_f*sin(theta - 2/3*pi) \
                + der(e_w)*psi_f*sin(theta + 2/3*pi) + (B_1 + B_e)*der(theta) + mu*m_s*g";
    // The modal equations: Σⱼ (ρAL·δₖⱼ + m_e·Pₖ·Pⱼ) q̈ⱼ + (D/2)(ρAL·Iₖ + m_e·Pₖ) θ̈ + (EI/L³)·Kₖ·qₖ = 0.
    let modal = |k: usize| {
        let j = 3 - k;
        format!(
            "(rho*b*h*L + m_e*P_{k}*P_{k})*der(der(w_{k})) + m_e*P_{k}*P_{j}*der(der(w_{j})) \
             + D/2*(rho*b*h*L*I_{k} + m_e*P_{k})*der(der(theta)) + E*b*h^3/12/L^3*K_{k}*w_{k}"
        )
    };
    vec![
        ("voltage equation of e_u", eq17.to_string()),
        ("voltage equation of e_v", eq18.to_string()),
        ("voltage equation of e_w", eq19.to_string()),
        ("equation of motion of theta", eq20.to_string()),
        ("modal equation of w_1", modal(1)),
        ("modal equation of w_2", modal(2)),
    ]
}

#[test]
fn frms_paper_gives_the_papers_equations_17_to_20() {
    let mut system = compile("frms_paper");
    // Symbolically: the modal integrals as the compiler computes them.
    let mut computed = BTreeMap::new();
    let names = [("I_1", "P_1", "K_1"), ("I_2", "P_2", "K_2")];
    for (k, (i, p, kk)) in names.iter().enumerate() {
        let k = k + 1;
        computed.insert(
            *i,
            fields::integral_of_product(Basis::Cantilever, &[(k, 0)], 0),
        );
        computed.insert(
            *p,
            fields::basis_value(Basis::Cantilever, k, 0, 1.0).round(),
        );
        computed.insert(
            *kk,
            fields::integral_of_product(Basis::Cantilever, &[(k, 2), (k, 2)], 0),
        );
    }
    for (name, text) in paper_equations() {
        let expected = hand(&mut system, &text, &computed);
        assert_same(&mut system, name, expected);
    }
    // Numerically: the closed forms ∫φₖ = 2σₖ/βₖ, φₖ(1) = 2(−1)^(k+1), ∫φₖ''² = βₖ⁴.
    let mut closed = BTreeMap::new();
    for (k, (i, p, kk)) in names.iter().enumerate() {
        let k = k + 1;
        let beta = fields::cantilever_beta(k);
        closed.insert(*i, 2.0 * fields::cantilever_sigma(k) / beta);
        closed.insert(*p, if k % 2 == 1 { 2.0 } else { -2.0 });
        closed.insert(*kk, beta.powi(4));
    }
    for (name, text) in paper_equations() {
        let expected = hand(&mut system, &text, &closed);
        let derived = system
            .equations
            .iter()
            .find(|e| e.name == name)
            .expect("equation")
            .residual;
        assert_numerically_same(&system, name, derived, expected, 1e-11);
    }
}

#[test]
fn cart_pendulum_has_a_configuration_dependent_mass_matrix() {
    let mut system = compile("cart_pendulum");
    let none = BTreeMap::new();
    let x = hand(
        &mut system,
        "(M + m)*der(der(x)) + m*l*cos(phi)*der(der(phi)) - m*l*sin(phi)*der(phi)^2 \
         + c*der(x) - F0*sin(2*pi*f*t)",
        &none,
    );
    assert_same(&mut system, "equation of motion of x", x);
    let phi = hand(
        &mut system,
        "m*l^2*der(der(phi)) + m*l*cos(phi)*der(der(x)) + m*g*l*sin(phi) + d*der(phi)",
        &none,
    );
    assert_same(&mut system, "equation of motion of phi", phi);
}

#[test]
fn solenoid_force_comes_from_the_position_dependent_inductance() {
    let mut system = compile("solenoid");
    let none = BTreeMap::new();
    // L(x) = L0/(1 + x/a): d/dt(L i) = L i' + L'(x) ẋ i, and the force −½ L'(x) i².
    let x = hand(
        &mut system,
        "m*der(der(x)) + k*(x - x0) - m*g + 1/2*L0/(a*(1 + x/a)^2)*der(q)^2 + c*der(x)",
        &none,
    );
    assert_same(&mut system, "equation of motion of x", x);
    let q = hand(
        &mut system,
        "L0/(1 + x/a)*der(der(q)) - L0/(a*(1 + x/a)^2)*der(x)*der(q) + R*der(q) - U0",
        &none,
    );
    assert_same(&mut system, "voltage equation of q", q);
}

#[test]
fn rlc_keeps_the_capacitor_charge_as_a_state() {
    let mut system = compile("rlc");
    assert!(system.state_index("q").is_some(), "the charge is a state");
    let none = BTreeMap::new();
    let q = hand(
        &mut system,
        "Lc*der(der(q)) + R*der(q) + q/C - U*sin(2*pi*f*t)",
        &none,
    );
    assert_same(&mut system, "voltage equation of q", q);
}

#[test]
fn dc_motor_arm_couples_through_the_co_energy() {
    let mut system = compile("dc_motor_arm");
    assert!(
        system.state_index("q").is_none(),
        "the armature charge is cyclic: only its current is a state"
    );
    let none = BTreeMap::new();
    let theta = hand(
        &mut system,
        "(J_m + m*l^2/3)*der(der(theta)) + m*g*l/2*sin(theta) + b*der(theta) - K*der(q)",
        &none,
    );
    assert_same(&mut system, "equation of motion of theta", theta);
    let q = hand(
        &mut system,
        "L_a*der(der(q)) + K*der(theta) + R_a*der(q) - U",
        &none,
    );
    assert_same(&mut system, "voltage equation of q", q);
}

/// dE/dt = P along solutions: with the rates solved from the equations of motion at random
/// states, the chain-rule derivative of E equals the supplied power.
#[test]
fn energy_balance_holds_along_the_equations_of_motion() {
    for name in [
        "frms_paper",
        "frms",
        "cart_pendulum",
        "solenoid",
        "rlc",
        "dc_motor_arm",
        "rc_charging",
        "transducer",
        "spring_damper_node",
        "bouncing_ball",
    ] {
        energy_balance_holds(compile(name), name);
    }
    // A user state inside an energy: the power counts its change, −∂L/∂q·q′.
    let source =
        "model state_energy \"a plate on a spring attracted by a charge that a user state carries\"
param m = 1 [kg]
param k = 100 [N/m]
param c = 1 [N*s/m]
param C0 = 1e-3 [F]
param d = 0.1 [m]
param R = 10 [Ohm]
param I0 = 0.1 [A]
coord x [m] = 0.01
state q [C] = 1e-3 \"the charge, fed by a current source through a leak\"
kinetic = 1/2*m*der(x)^2
potential = 1/2*k*x^2
electric = q^2*(1 + x/d)/(2*C0)
dissipation = 1/2*c*der(x)^2
equation feed: der(q) = I0 - q*(1 + x/d)/(R*C0)
";
    let system = model_dsl::compile(source, &DeriveOptions::default()).unwrap_or_else(|d| {
        panic!(
            "{}",
            model_dsl::diagnostics::render(&d, "state_energy.lm", source)
        )
    });
    let power = system.checks.power.expect("power");
    let q = system
        .states
        .iter()
        .find(|s| s.name == "q")
        .expect("state q");
    assert!(
        system.pool.depends_on(power, q.yp),
        "the power counts der(q): {}",
        system.pool.display(power)
    );
    energy_balance_holds(system, "state_energy");
}

/// An energy that depends on an algebraic unknown has no rate for dE/dt: the audit is left
/// out, with the reason, rather than wrong.
#[test]
fn an_energy_of_an_algebraic_unknown_leaves_the_audit_out_and_says_why() {
    let source = "model algebraic_energy \"a spring whose rest length is an algebraic unknown\"
param m = 1 [kg]
param k = 100 [N/m]
param l = 0.1 [m]
coord x [m] = 0.01
algebraic s [m] = 0 \"the rest length\"
kinetic = 1/2*m*der(x)^2
potential = 1/2*k*(x - s)^2
equation rest: s = l*x/(x + l)
";
    let system = model_dsl::compile(source, &DeriveOptions::default())
        .unwrap_or_else(|d| panic!("{}", model_dsl::diagnostics::render(&d, "a.lm", source)));
    let note = system.checks.audit_note.as_deref().expect("a note");
    assert!(note.contains("algebraic unknown `s`"), "{note}");
    assert!(system.checks.power.is_none() && system.checks.energy.is_none());
    assert!(
        !system.outputs.iter().any(|o| o.name == "energy_audit"),
        "no audit output"
    );
}

fn energy_balance_holds(mut system: System, name: &str) {
    {
        let energy = system.checks.energy.expect("energy");
        let power = system.checks.power.expect("power");
        // dE/dt = Σ ∂E/∂yᵢ·y′ᵢ + ∂E/∂t.
        let mut terms = vec![system.pool.diff(energy, system.time)];
        for s in system.states.clone() {
            let d = system.pool.diff(energy, s.y);
            let r = system.pool.sym(s.yp);
            terms.push(system.pool.mul(d, r));
        }
        let de_dt = system.pool.sum(&terms);
        let mut rng = Rng(7);
        let n = system.states.len();
        let residuals: Vec<ExprId> = system.equations.iter().map(|e| e.residual).collect();
        for _ in 0..20 {
            let mut values = random_point(&system, &mut rng);
            // Solve F(t, y, y′) = 0 for y′ (F is affine in y′ for these models).
            let yp_syms: Vec<_> = system.states.iter().map(|s| s.yp).collect();
            for s in &yp_syms {
                values[s.index()] = 0.0;
            }
            let f0: Vec<f64> = system
                .equations
                .iter()
                .map(|e| system.pool.eval(e.residual, &values))
                .collect();
            // ∂F/∂y′ symbolically: a difference F(y′ = e_j) − F(0) loses the small entries
            // next to large residuals (the transducer's charge force at random states).
            let mut jac = nalgebra::DMatrix::<f64>::zeros(n, n);
            for (i, residual) in residuals.iter().enumerate() {
                for (j, &yp) in yp_syms.iter().enumerate() {
                    let d = system.pool.diff(*residual, yp);
                    jac[(i, j)] = system.pool.eval(d, &values);
                }
            }
            let rhs = -nalgebra::DVector::from_vec(f0);
            let yp = jac
                .lu()
                .solve(&rhs)
                .unwrap_or_else(|| panic!("{name}: ∂F/∂y′ is singular"));
            for j in 0..n {
                values[yp_syms[j].index()] = yp[j];
            }
            let (lhs, rhs) = (
                system.pool.eval(de_dt, &values),
                system.pool.eval(power, &values),
            );
            // The terms of dE/dt cancel (the stiff beam's Σ K q q̇ against the inertia terms),
            // so the rounding scale is the sum of their magnitudes.
            let scale: f64 = terms
                .iter()
                .map(|&t| system.pool.eval(t, &values).abs())
                .sum::<f64>()
                .max(1e-12);
            assert!(
                (lhs - rhs).abs() <= 1e-8 * scale,
                "{name}: dE/dt = {lhs} but P = {rhs}"
            );
        }
    }
}

/// The RC circuit's equation is first order in its charge: the charge is the state, its rate
/// the state's y′, and the equation R·q′ + q/C = U; `lmc check`'s facts are recorded.
#[test]
fn a_charge_without_inductance_is_a_first_order_coordinate() {
    let mut system = compile("rc_charging");
    let names: Vec<&str> = system.states.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["q", "W_supplied"]);
    assert_eq!(system.states[0].role, mechanics::StateRole::FirstOrder);
    assert!(system.states[0].differential);
    let expected = hand(&mut system, "R*der(q) + q/C - U", &BTreeMap::new());
    assert_same(&mut system, "voltage equation of q (first order)", expected);
    assert_eq!(system.checks.first_order_coordinates, ["q"]);
    assert!(system.checks.first_order_block.is_some_and(|r| r > 0.1));
    assert!(system.checks.index_one.is_some_and(|r| r > 0.1));
}

/// Rejections with the coordinates named: a first-order coordinate with no rate term (its
/// block is singular), and a rate coupled to another without an inertia of its own.
#[test]
fn singular_first_order_blocks_and_indefinite_couplings_are_reported() {
    let shared = "model shared_resistor \"two capacitors whose currents meet in one resistor\"
param C = 1e-6 [F]
param R = 10 [Ohm]
param U = 1 [V]
charge q = 0
charge p = 0
electric = q^2/(2*C) + p^2/(2*C)
dissipation = 1/2*R*(der(q) + der(p))^2
voltage q = U
";
    let err = model_dsl::compile(shared, &DeriveOptions::default()).expect_err("refused");
    let text = model_dsl::diagnostics::render(&err, "shared.lm", shared);
    assert!(text.contains("first-order block"), "{text}");
    assert!(text.contains("`q`") && text.contains("`p`"), "{text}");

    let coupled = "model coupled \"a rate coupling without an inertia\"
param m = 1 [kg]
param b = 1 [kg]
param k = 1 [N/m]
coord x [m] = 0
coord y [m] = 0
kinetic = 1/2*m*der(x)^2 + b*der(x)*der(y)
potential = 1/2*k*(x^2 + y^2)
";
    let err = model_dsl::compile(coupled, &DeriveOptions::default()).expect_err("refused");
    let text = model_dsl::diagnostics::render(&err, "coupled.lm", coupled);
    assert!(
        text.contains("indefinite") && text.contains("`y`"),
        "{text}"
    );
}

#[test]
fn mass_matrices_are_symmetric_and_positive_definite() {
    for name in [
        "frms_paper",
        "frms",
        "cart_pendulum",
        "solenoid",
        "rlc",
        "dc_motor_arm",
        "pi_motor",
    ] {
        let system = compile(name);
        assert!(system.checks.asymmetric_pairs.is_empty(), "{name}");
        let all = system
            .checks
            .mechanical_eigenvalues
            .iter()
            .chain(&system.checks.electrical_eigenvalues);
        for &v in all {
            assert!(v > 0.0, "{name}: eigenvalue {v}");
        }
        system.verify().expect("system invariants");
    }
}

#[test]
fn derived_equations_snapshots() {
    insta::glob!("../../models", "*.lm", |path| {
        let source = std::fs::read_to_string(path).expect("model file");
        let system =
            model_dsl::compile(&source, &DeriveOptions::default()).expect("shipped models derive");
        let text = format!(
            "{}\n{}",
            mechanics::equations_text(&system),
            mechanics::equations_latex(&system)
        );
        insta::assert_snapshot!(text);
    });
}

/// `sign` and `step`, which derivatives of `abs`, `min` and `max` print as, are functions of
/// the language too: a printed equation that contains them parses back.
#[test]
fn sign_and_step_are_functions_of_the_language() {
    let source = r#"
model dry_friction "a block with Coulomb friction and a one-sided spring"
param m = 1 [kg] "mass"
param k = 10 [N/m] "spring stiffness"
param F_c = 0.5 [N] "friction force"
coord x [m] = 0.2 "position"
kinetic = 1/2*m*der(x)^2
potential = 1/2*k*max(x, 0)^2
force x = -F_c*sign(der(x))
"#;
    let mut system = model_dsl::compile(source, &DeriveOptions::default()).expect("derives");
    let eq = system
        .equations
        .iter()
        .find(|e| e.name == "equation of motion of x")
        .expect("equation")
        .residual;
    let printed = system.pool.display(eq).to_string();
    assert!(printed.contains("sign(der(x))"), "{printed}");
    assert!(
        printed.contains("step("),
        "the derivative of max prints as step: {printed}"
    );
    let reparsed = mechanics::expr_from_text(&mut system, &printed).expect("parses back");
    assert_eq!(reparsed, eq, "{printed}");
}

/// A high power of a many-mode field is refused with a diagnostic at the integral, instead of
/// expanding into 64⁴ products of mode shapes and a quadrature for each; the same integrand in
/// a few modes derives.
#[test]
fn an_integrand_too_large_to_expand_is_refused() {
    let source = |modes: usize| {
        format!(
            r#"
model nonlinear_beam "a beam with a quartic bending term"
param L = 0.4 [m]
param rho_A = 0.2 [kg/m]
param EI = 2.5 [N*m^2]
param k_4 = 1e3 [N]
field w(x in 0 .. L) [m] basis cantilever modes {modes}
kinetic = 1/2*integral(rho_A*der(w)^2, x)
potential = 1/2*integral(EI*dx(w, 2)^2, x) + 1/4*integral(k_4*dx(w)^4, x)
"#
        )
    };
    let few = source(4);
    let system = model_dsl::compile(&few, &DeriveOptions::default())
        .unwrap_or_else(|d| panic!("{}", model_dsl::diagnostics::render(&d, "few", &few)));
    assert_eq!(system.modes, Some(4));
    let many = source(64);
    let Err(diagnostics) = model_dsl::compile(&many, &DeriveOptions::default()) else {
        panic!("a quartic integrand in 64 modes should be refused");
    };
    insta::assert_snapshot!(model_dsl::diagnostics::render(
        &diagnostics,
        "nonlinear_beam.lm",
        &many
    ));
}

/// The value of a parameter at its default.
fn param(system: &System, name: &str) -> f64 {
    system.params[system.param_index(name).expect("a parameter")].value
}

/// The cart pendulum linearised at its initial angle φ₀: K has the one entry m·g·l·cos φ₀, so
/// besides the cart's rigid mode (0 Hz) ω² = K_φφ·(M⁻¹)_φφ = g·cos φ₀·(M + m)/(l·(M + m·sin²φ₀)).
#[test]
fn natural_frequencies_of_the_cart_pendulum_at_its_initial_angle() {
    let system = compile("cart_pendulum");
    let (big_m, m, l, g) = (
        param(&system, "M"),
        param(&system, "m"),
        param(&system, "l"),
        param(&system, "g"),
    );
    let phi0: f64 = 0.3;
    let omega2 = g * phi0.cos() * (big_m + m) / (l * (big_m + m * phi0.sin().powi(2)));
    let expected = omega2.sqrt() / std::f64::consts::TAU;
    let got = &system.checks.natural_frequencies_hz;
    assert_eq!(got.len(), 2, "{got:?}");
    assert_eq!(got[0], 0.0, "the cart's rigid mode");
    assert!(
        (got[1] - expected).abs() < 1e-12 * expected,
        "{got:?} vs {expected}"
    );
}

/// A bare cantilever in its own modes has the textbook frequencies βₖ²·√(EI/(ρA·L⁴))/2π.
#[test]
fn natural_frequencies_of_a_cantilever_are_the_textbook_ones() {
    let source = r#"
model cantilever "an Euler-Bernoulli cantilever"
param L = 0.4 [m]
param rho_A = 0.2 [kg/m]
param EI = 2.5 [N*m^2]
field w(x in 0 .. L) [m] basis cantilever modes 4
kinetic = 1/2*integral(rho_A*der(w)^2, x)
potential = 1/2*integral(EI*dx(w, 2)^2, x)
"#;
    let system = model_dsl::compile(source, &DeriveOptions::default()).expect("derives");
    let scale = (2.5f64 / (0.2 * 0.4f64.powi(4))).sqrt() / std::f64::consts::TAU;
    let got = &system.checks.natural_frequencies_hz;
    assert_eq!(got.len(), 4, "{got:?}");
    for (k, &f) in got.iter().enumerate() {
        let expected = fields::cantilever_beta(k + 1).powi(2) * scale;
        assert!(
            (f - expected).abs() < 1e-10 * expected,
            "mode {}: {f} vs {expected}",
            k + 1
        );
    }
}

/// The FRMS beam clamped at a fixed base, with its tip mass, in three assumed modes:
/// `docs/frms-model.md` gives 1.7210, 47.471 and 156.02 Hz for this truncation (and
/// 1.7198, 47.144, 152.10 Hz from the exact frequency equation).
#[test]
fn natural_frequencies_of_the_frms_beam_with_its_tip_mass() {
    let source = r#"
model tip_mass_beam "the FRMS beam on a fixed base"
param L = 0.400 [m]
param b = 0.045 [m]
param h = 0.003 [m]
param E = 25.24e9 [Pa]
param rho = 2030 [kg/m^3]
param m_e = 1.0 [kg]
let A = b*h
let I = b*h^3/12
field w(x in 0 .. L) [m] basis cantilever modes 3
kinetic = 1/2*integral(rho*A*der(w)^2, x) + 1/2*m_e*der(w)(L)^2
potential = 1/2*integral(E*I*dx(w, 2)^2, x)
"#;
    let system = model_dsl::compile(source, &DeriveOptions::default()).expect("derives");
    let got = &system.checks.natural_frequencies_hz;
    let reference = [1.7210, 47.471, 156.02];
    assert_eq!(got.len(), 3, "{got:?}");
    for (f, r) in got.iter().zip(reference) {
        assert!((f - r).abs() < 0.6e-4 * r, "{got:?} vs {reference:?}");
    }
}

/// Two capacitors in series on a source, no resistance: the charge's rate appears in no
/// equation, so the charge is an algebraic unknown (q = U·C₁C₂/(C₁ + C₂)); the power U·q′
/// would need its rate, so the audit is left out with the reason, and an output of its rate
/// is an error.
#[test]
fn a_charge_whose_rate_appears_nowhere_is_algebraic() {
    let source = "model divider \"two capacitors in series on a source\"
param C1 = 1e-6 [F]
param C2 = 2e-6 [F]
param U = 3 [V]
charge q = 0
electric = q^2/(2*C1) + q^2/(2*C2)
voltage q = U
";
    let system = model_dsl::compile(source, &DeriveOptions::default())
        .unwrap_or_else(|d| panic!("{}", model_dsl::diagnostics::render(&d, "d.lm", source)));
    let q = &system.states[0];
    assert_eq!((q.name.as_str(), q.differential), ("q", false));
    assert_eq!(system.checks.algebraic_coordinates, ["q"]);
    let note = system.checks.audit_note.as_deref().expect("a note");
    assert!(note.contains("der(q)"), "{note}");

    let with_output = format!("{source}output i = der(q)\n");
    let err = model_dsl::compile(&with_output, &DeriveOptions::default()).expect_err("refused");
    let text = model_dsl::diagnostics::render(&err, "d.lm", &with_output);
    assert!(text.contains("output `i` uses der(q)"), "{text}");
}

/// A small model whose derivation, printed plainly, would show `sin²φ + cos²φ`, terms that
/// cancel (the energy p·q̇ − L), quadrature floats that are really fractions and lines far
/// longer than a page: its printed forms (text, LaTeX, energy and power as `lmc check` shows
/// them) are snapshotted, and each printed expression reads back to the derived one.
#[test]
fn printed_forms_of_a_small_model_are_simplified() {
    let source = r#"
model readable "a pendulum on a sprung cart in Cartesian coordinates, with a flexible rod"
param M = 1 [kg] "cart mass"
param m = 0.2 [kg] "bob mass"
param l = 0.5 [m] "rod length"
param g = 9.81 [m/s^2] "gravity"
param k = 20 [N/m] "cart spring"
param c = 0.1 [N*s/m] "cart damper"
param rhoA = 0.05 [kg/m] "rod mass per length"
param EI = 2 [N*m^2] "rod bending stiffness"
param F0 = 1 [N] "drive amplitude"
param f = 2 [Hz] "drive frequency"
coord x [m] "cart position"
coord phi [rad] = 0.2 "rod angle from the downward vertical"
field w(s in 0 .. l) [m] basis polynomial modes 2 "rod deflection"
let x_b = x + l*sin(phi) "bob position, horizontal"
let y_b = -l*cos(phi) "bob position, vertical"
let v_x = der(x) + l*cos(phi)*der(phi)
let v_y = l*sin(phi)*der(phi)
kinetic = 1/2*M*der(x)^2 + 1/2*m*(v_x^2 + v_y^2)
        + 1/2*integral(rhoA*(der(x) + der(w))^2, s)
potential = 1/2*k*x^2 + m*g*y_b + 1/2*integral(EI*dx(w, 2)^2, s)
dissipation = 1/2*c*der(x)^2
force x = F0*sin(2*pi*f*t)
"#;
    let mut system =
        model_dsl::compile(source, &DeriveOptions::default()).unwrap_or_else(|d| panic!("{d:?}"));
    let show = |system: &System, label: &str, e: Option<ExprId>| {
        let prefix = format!("  {label} = ");
        let text = e.map_or_else(
            || "-".to_string(),
            |e| mechanics::expr_text(system, e, prefix.chars().count(), 6),
        );
        format!("{prefix}{text}\n")
    };
    let text = format!(
        "{}\n{}\n{}{}",
        mechanics::equations_text(&system),
        mechanics::equations_latex(&system),
        show(&system, "energy E", system.checks.energy),
        show(&system, "power dE/dt", system.checks.power),
    );
    insta::assert_snapshot!(text);
    let mut roots: Vec<ExprId> = system.checks.energy.into_iter().collect();
    roots.extend(system.checks.power);
    reads_back_numerically(&mut system, "readable", &roots);
}

/// Every printed part of `system`'s equations (coefficients, remaining terms, sources,
/// residuals) and `extra`, in their simplified, broken display form, read back with
/// `expr_from_text` to expressions numerically equal to the derived ones. Expressions naming a
/// first-order rate `x'` (not a name of the language) are skipped.
fn reads_back_numerically(system: &mut System, model: &str, extra: &[ExprId]) {
    let mut roots: Vec<ExprId> = extra.to_vec();
    for eq in &system.equations {
        roots.extend(eq.rates.iter().map(|&(_, c)| c));
        roots.extend([eq.rest, eq.source, eq.residual]);
    }
    let mut checked = 0;
    for e in roots {
        let text = mechanics::expr_text(system, e, 0, 4);
        if text.contains('\'') {
            continue;
        }
        let back = mechanics::expr_from_text(system, &text)
            .unwrap_or_else(|err| panic!("{model}: `{text}` does not read back: {err}"));
        assert_numerically_same(system, &format!("{model}: `{text}`"), e, back, 1e-11);
        checked += 1;
    }
    assert!(checked > 0, "{model}: nothing read back");
}

/// The simplified display forms of every shipped model's equations and energy read back to
/// the derived expressions (numerically).
#[test]
fn printed_equations_of_every_model_read_back() {
    for name in [
        "cart_pendulum",
        "dc_motor_arm",
        "frms",
        "frms_paper",
        "pi_motor",
        "rlc",
        "solenoid",
    ] {
        let mut system = compile(name);
        let mut extra: Vec<ExprId> = system.checks.energy.into_iter().collect();
        extra.extend(system.checks.power);
        reads_back_numerically(&mut system, name, &extra);
    }
}

/// `initial der(q)` of a coordinate without inertia is refused with its location: the rate
/// follows from the first-order equation.
#[test]
fn an_initial_rate_of_a_coordinate_without_inertia_is_refused() {
    let source = "model rc \"an RC circuit given an initial current\"
param R = 1000 [Ohm]
param C = 1e-6 [F]
param U = 5 [V]
charge q = 0
initial der(q) = 0.01
electric = q^2/(2*C)
dissipation = 1/2*R*der(q)^2
voltage q = U
";
    let err = model_dsl::compile(source, &DeriveOptions::default()).expect_err("refused");
    let text = model_dsl::diagnostics::render(&err, "rc.lm", source);
    assert!(
        text.contains("`initial der(q)` is given, but `q` has no inertia")
            && text.contains("rc.lm:5")
            && text.contains("remove `initial der(q)`"),
        "{text}"
    );
}

/// `examples/chain.lm`, the chain of N masses written with an indexed family and sums, with
/// `N` set to `n`.
fn chain_indexed(n: usize) -> String {
    let path = format!("{}/../examples/chain.lm", env!("CARGO_MANIFEST_DIR"));
    let source = std::fs::read_to_string(path).expect("the example chain");
    assert!(source.contains("let N = 400\n"), "the example's size");
    source.replace("let N = 400\n", &format!("let N = {n}\n"))
}

/// The same chain written out, coordinate by coordinate and term by term, with parentheses
/// where the example has a sum.
fn chain_flat(n: usize) -> String {
    let mut s = String::from(
        "model chain \"a chain of N masses between two walls, joined by springs and dampers\"\n\
         param m = 0.1 [kg] \"mass of each body\"\n\
         param k = 1000 [N/m] \"stiffness of each spring\"\n\
         param c = 0.05 [N*s/m] \"damping of each spring\"\n",
    );
    for i in 1..=n {
        s.push_str(&format!("coord x_{i} [m] = 0 \"displacement of a mass\"\n"));
    }
    s.push_str("initial der(x_1) = 1\n");
    let kinetic: Vec<String> = (1..=n).map(|i| format!("m/2*der(x_{i})^2")).collect();
    s.push_str(&format!("kinetic = {}\n", kinetic.join(" + ")));
    let springs: Vec<String> = (1..n)
        .map(|i| format!("k/2*(x_{} - x_{i})^2", i + 1))
        .collect();
    s.push_str(&format!(
        "potential = k/2*x_1^2 + ({}) + k/2*x_{n}^2\n",
        springs.join(" + ")
    ));
    let dampers: Vec<String> = (1..n)
        .map(|i| format!("c/2*(der(x_{}) - der(x_{i}))^2", i + 1))
        .collect();
    s.push_str(&format!(
        "dissipation = c/2*der(x_1)^2 + ({}) + c/2*der(x_{n})^2\n",
        dampers.join(" + ")
    ));
    s.push_str(&format!(
        "output tip = x_{n} \"displacement of the last mass\"\n"
    ));
    s
}

fn compile_text(source: &str) -> System {
    match model_dsl::compile(source, &DeriveOptions::default()) {
        Ok(system) => system,
        Err(d) => panic!("{}", model_dsl::diagnostics::render(&d, "chain.lm", source)),
    }
}

/// A chain written with `coord x[1 .. N]` and `sum` derives the very system of the chain
/// written out: the same states, equations and checks, and the same pool node for node (its
/// `Debug` form holds them all), for a short sum and for one long enough to be lowered as a
/// balanced tree.
#[test]
fn an_indexed_chain_is_the_chain_written_out() {
    for n in [5, 40] {
        let indexed = compile_text(&chain_indexed(n));
        let flat = compile_text(&chain_flat(n));
        assert_eq!(indexed.states.len(), 2 * n + 1);
        assert_eq!(
            mechanics::equations_text(&indexed),
            mechanics::equations_text(&flat),
            "N = {n}"
        );
        assert_eq!(format!("{indexed:?}"), format!("{flat:?}"), "N = {n}");
    }
}

/// The chain's natural frequencies are those of the textbook chain fixed at both ends,
/// fⱼ = (1/π)·√(k/m)·sin(jπ/(2(N + 1))), j = 1 … N (the example's 400 masses, one coupled
/// block of the size that is still decomposed).
#[test]
fn the_example_chain_has_the_textbook_frequencies() {
    let system = compile_text(&chain_indexed(400));
    let (m, k) = (param(&system, "m"), param(&system, "k"));
    let got = &system.checks.natural_frequencies_hz;
    assert_eq!(got.len(), 400);
    for (j, &f) in got.iter().enumerate() {
        let expected = (k / m).sqrt() / std::f64::consts::PI
            * (((j + 1) as f64) * std::f64::consts::PI / 802.0).sin();
        assert!(
            (f - expected).abs() < 1e-9 * expected,
            "mode {}: {f} vs {expected}",
            j + 1
        );
    }
    assert_eq!(system.checks.mechanical_eigenvalues, vec![0.1; 400]);
    assert!(system.checks.natural_frequencies_note.is_none());
}

/// 6 400 masses derive (the limit of the expansion and the derivation's cost are far away):
/// every coordinate has its equation of motion with one mass-matrix entry, and the coupled
/// block being larger than the one decomposed for frequencies, they are left out with a note.
#[test]
fn a_chain_of_6400_masses_derives() {
    let system = compile_text(&chain_indexed(6400));
    assert_eq!(system.states.len(), 2 * 6400 + 1);
    let motion: Vec<_> = system
        .equations
        .iter()
        .filter(|e| e.kind == mechanics::EquationKind::Motion)
        .collect();
    assert_eq!(motion.len(), 6400);
    assert!(motion.iter().all(|e| e.rates.len() == 1));
    assert_eq!(system.checks.mechanical_eigenvalues.len(), 6400);
    assert!(system.checks.natural_frequencies_hz.is_empty());
    let note = system.checks.natural_frequencies_note.as_deref();
    assert!(
        note.is_some_and(|n| n.contains("6400 coordinates are coupled")),
        "{note:?}"
    );
    system.verify().expect("system invariants");
}

/// A singular mass matrix inside a long chain is still found, and named: the kinetic energy of
/// two neighbours is that of their sum alone (m·(ẋ₃ + ẋ₄)²/2 − ...), which no other term fixes.
#[test]
fn a_singular_mass_matrix_in_a_long_chain_is_reported() {
    let source = chain_indexed(2000).replace(
        "kinetic = sum(i in 1 .. N, m/2*der(x[i])^2)",
        "kinetic = sum(i in 1 .. N, m/2*der(x[i])^2) + m*der(x[3])*der(x[4])",
    );
    let errors = match model_dsl::compile(&source, &DeriveOptions::default()) {
        Ok(_) => panic!("a singular mass matrix must be reported"),
        Err(errors) => errors,
    };
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert_eq!(
        errors[0].message,
        "the mass matrix is singular at the initial state"
    );
    assert_eq!(errors[0].primary.message, "involves `x_3`, `x_4`");
}

/// The number of members is a `let`, a constant of the file: `--set N=...` is refused and
/// says so.
#[test]
fn the_size_of_a_family_cannot_be_set() {
    let model = model_dsl::resolve::check(&chain_indexed(5)).expect("checks");
    let options = DeriveOptions {
        overrides: vec![("N".to_string(), 6.0)],
        ..DeriveOptions::default()
    };
    let errors = mechanics::derive(&model, &options).expect_err("N is not a parameter");
    assert_eq!(
        errors[0].message,
        "cannot set `N`: the model has no parameter of that name"
    );
    assert!(
        errors[0].notes[0].starts_with("`N` is a `let`, a constant of the model file"),
        "{:?}",
        errors[0].notes
    );
    assert_eq!(errors[0].help, None, "no parameter is suggested for a let");
}

#[test]
fn an_input_is_its_value_in_the_equations_and_keeps_its_derivatives() {
    // dc_motor_arm: u_a = U drives the voltage equation, tau_load = 0 the arm's equation.
    let mut system = compile("dc_motor_arm");
    let names: Vec<&str> = system.inputs.iter().map(|u| u.name.as_str()).collect();
    assert_eq!(names, ["u_a", "tau_load"]);
    assert_eq!(system.inputs[0].unit, "V");
    assert_eq!(
        system.inputs[0].description.as_deref(),
        Some("armature voltage")
    );
    // The value as written, no perturbation left anywhere (verify() refuses stray symbols).
    system.verify().expect("no perturbation symbol survives");
    let u = hand(&mut system, "U", &BTreeMap::new());
    assert_eq!(system.pool.expand(system.inputs[0].value), u);
    assert!(system.pool.is_zero(system.inputs[1].value));
    let voltage = hand(
        &mut system,
        "L_a*der(der(q)) + K*der(theta) + R_a*der(q) - U",
        &BTreeMap::new(),
    );
    assert_same(&mut system, "voltage equation of q", voltage);
    // ∂F/∂u: −1 in the equation each input drives; the audit's −u i and −τ ω; nothing else.
    for (k, (driven, other)) in [
        ("voltage equation of q", "equation of motion of theta"),
        ("equation of motion of theta", "voltage equation of q"),
    ]
    .into_iter()
    .enumerate()
    {
        let equations: Vec<String> = system.equations.iter().map(|e| e.name.clone()).collect();
        let row = |name: &str| equations.iter().position(|e| e == name).unwrap();
        let derivatives = system.inputs[k].residual_derivatives.clone();
        assert_eq!(derivatives.len(), system.equations.len());
        let minus_one = system.pool.float(-1.0);
        assert_eq!(system.pool.expand(derivatives[row(driven)]), minus_one);
        assert!(system.pool.is_zero(derivatives[row(other)]));
        let rate = if k == 0 { "-der(q)" } else { "-der(theta)" };
        let audit = hand(&mut system, rate, &BTreeMap::new());
        let audit_derivative = derivatives[row("supplied work")];
        assert_numerically_same(&system, "∂(audit)/∂u", audit_derivative, audit, 1e-14);
    }
    // Outputs that do not read an input have zero derivatives.
    assert!(
        system.inputs[0]
            .output_derivatives
            .iter()
            .take(2)
            .all(|&d| system.pool.is_zero(d))
    );
}

#[test]
fn an_input_inside_a_momentum_is_refused() {
    let source = r#"
model bad_input "an input inside a momentum"
param m = 1 [kg]
param k = 100 [N/m]
coord z [m]
# d/dt of ∂T/∂der(z) would need the input's rate.
input m_extra [kg] = 0 "an added mass"
kinetic = 1/2*(m + m_extra)*der(z)^2
potential = 1/2*k*z^2
"#;
    let Err(diagnostics) = model_dsl::compile(source, &DeriveOptions::default()) else {
        panic!("an input in the kinetic energy's momentum should be refused");
    };
    let text = model_dsl::diagnostics::render(&diagnostics, "bad_input.lm", source);
    assert!(
        text.contains("the input `m_extra` appears in the momentum of `z`"),
        "{text}"
    );
    assert!(text.contains("bad_input.lm:7:1"), "{text}");
    assert!(text.contains("a `force`, a `voltage`"), "{text}");
}
