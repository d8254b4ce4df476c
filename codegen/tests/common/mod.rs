//! Hand-built systems for the codegen tests, independent of the model-language front end.

use model_dsl::expr::ExprPool;
use model_dsl::mechanics::{
    Checks, EquationKind, StateRole, SysEquation, SysOutput, SysParam, SysState, System,
};

/// A damped, driven oscillator m·x″ + c·x′ + k·x = F·sin(ω·t) in first-order form with states
/// x and v = x′, and outputs for the energy and the supplied power.
pub(crate) fn oscillator() -> System {
    let mut pool = ExprPool::new();
    let time = pool.new_symbol("t");
    let names = [
        ("m", 2.0, "kg", "mass"),
        ("c", 0.3, "N*s/m", "damping"),
        ("k", 50.0, "N/m", "stiffness"),
        ("F", 1.5, "N", "force amplitude"),
        ("omega", 3.0, "rad/s", "drive frequency"),
    ];
    let params: Vec<SysParam> = names
        .iter()
        .map(|(name, value, unit, description)| SysParam {
            name: (*name).to_owned(),
            value: *value,
            unit: (*unit).to_owned(),
            description: Some((*description).to_owned()),
            sym: pool.new_symbol(name),
        })
        .collect();
    let [m, c, k, f, omega] = [0, 1, 2, 3, 4].map(|i| pool.sym(params[i].sym));
    let (x_y, x_yp) = (pool.new_symbol("x"), pool.new_symbol("x'"));
    let (v_y, v_yp) = (pool.new_symbol("der(x)"), pool.new_symbol("der(x)'"));
    let [x, xp, v, vp] = [x_y, x_yp, v_y, v_yp].map(|s| pool.sym(s));
    let t = pool.sym(time);
    // F₀ = x′ − v
    let kinematic = pool.sub(xp, v);
    // F₁ = m·v′ + c·v + k·x − F·sin(ω·t)
    let mvp = pool.mul(m, vp);
    let cv = pool.mul(c, v);
    let kx = pool.mul(k, x);
    let wt = pool.mul(omega, t);
    let sin = pool.sin(wt);
    let source = pool.mul(f, sin);
    let rest = pool.add(cv, kx);
    let lhs = pool.add(mvp, rest);
    let motion = pool.sub(lhs, source);
    // E = m·v²/2 + k·x²/2, P = F·sin(ω·t)·v − c·v².
    let half = pool.rational(1, 2);
    let v2 = pool.powi(v, 2);
    let x2 = pool.powi(x, 2);
    let kin = pool.product(&[half, m, v2]);
    let pot = pool.product(&[half, k, x2]);
    let energy = pool.add(kin, pot);
    let supplied = pool.mul(source, v);
    let cv2 = pool.mul(c, v2);
    let power = pool.sub(supplied, cv2);
    // Initial values: x(0) = F/k, v(0) = 0.
    let x0 = pool.div(f, k);
    let zero = pool.zero();
    let mut omega_inv_sqrt = pool.sqrt(omega);
    omega_inv_sqrt = pool.div(zero, omega_inv_sqrt);
    let _ = omega_inv_sqrt;
    let third = pool.rational(1, 3);
    let cube_root = pool.pow(k, third);
    let stiff = pool.mul(cube_root, x);
    System {
        name: "oscillator".to_owned(),
        description: Some("a damped oscillator driven by a sine force".to_owned()),
        pool,
        time,
        params,
        states: vec![
            SysState {
                name: "x".to_owned(),
                coordinate: "x".to_owned(),
                role: StateRole::Position,
                unit: "m".to_owned(),
                differential: true,
                y: x_y,
                yp: x_yp,
                init: x0,
            },
            SysState {
                name: "der(x)".to_owned(),
                coordinate: "x".to_owned(),
                role: StateRole::Velocity,
                unit: "m/s".to_owned(),
                differential: true,
                y: v_y,
                yp: v_yp,
                init: zero,
            },
        ],
        equations: vec![
            SysEquation {
                name: "kinematic equation of x".to_owned(),
                kind: EquationKind::Kinematic,
                residual: kinematic,
                rates: vec![],
                rest: kinematic,
                source: zero,
            },
            SysEquation {
                name: "equation of motion of x".to_owned(),
                kind: EquationKind::Motion,
                residual: motion,
                rates: vec![(1, m)],
                rest,
                source,
            },
        ],
        inputs: Vec::new(),
        outputs: vec![
            SysOutput {
                name: "energy".to_owned(),
                unit: "J".to_owned(),
                description: Some("stored energy".to_owned()),
                expr: energy,
            },
            SysOutput {
                name: "power".to_owned(),
                unit: "W".to_owned(),
                description: Some("supplied minus dissipated power".to_owned()),
                expr: power,
            },
            SysOutput {
                name: "stiff_x".to_owned(),
                unit: String::new(),
                description: None,
                expr: stiff,
            },
        ],
        modes: None,
        checks: Checks::default(),
        switches: Vec::new(),
        events: Vec::new(),
    }
}
