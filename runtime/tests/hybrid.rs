//! Hybrid integration ([`HybridSolver`]): time events, state events with resets, the event
//! iteration, algebraic states across a limiter, sliding and Zeno detection, and the
//! bit-for-bit equivalence with the plain solver for models without switches — all against
//! closed forms or independently located event times.

use std::cell::RefCell;

use std::sync::LazyLock;

use runtime::{
    Atol, BdfConfig, DaeModel, EventConfig, EventKind, HybridSolver, ModelInfo, SolveError, Solver,
    StepOutcome,
};

type Residual = Box<dyn Fn(f64, &[f64], &[f64], &[i8], &mut [f64])>;
type Switching = Box<dyn Fn(f64, &[f64], &[f64], &mut [f64])>;
type Reset = Box<dyn Fn(usize, i8, f64, &mut [f64]) -> bool>;

/// A hand-written model with switches: the residual sees the frozen modes.
struct Switched {
    y0: Vec<f64>,
    info: ModelInfo,
    modes: RefCell<Vec<i8>>,
    residual: Residual,
    switching: Switching,
    time_switches: Vec<Option<(f64, f64)>>,
    reset: Reset,
}

impl Switched {
    fn new(y0: &[f64], names: &[&'static str], residual: Residual, switching: Switching) -> Self {
        Self {
            y0: y0.to_vec(),
            info: ModelInfo::new("switched", y0.len()).with_switches(names),
            modes: RefCell::new(vec![1; names.len()]),
            residual,
            switching,
            time_switches: vec![None; names.len()],
            reset: Box::new(|_, _, _, _| false),
        }
    }
}

impl DaeModel for Switched {
    fn info(&self) -> &ModelInfo {
        &self.info
    }
    fn initial_state(&self, _t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        y0.copy_from_slice(&self.y0);
        yp0.fill(0.0);
    }
    fn residual(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        (self.residual)(t, y, yp, &self.modes.borrow(), out)
    }
    fn switching_functions(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        (self.switching)(t, y, yp, out)
    }
    fn set_modes(&self, modes: &[i8]) {
        self.modes.borrow_mut().copy_from_slice(modes);
    }
    fn time_switch(&self, switch_idx: usize) -> Option<(f64, f64)> {
        self.time_switches[switch_idx]
    }
    fn reset(&self, switch_idx: usize, mode: i8, t: f64, y: &mut [f64]) -> bool {
        (self.reset)(switch_idx, mode, t, y)
    }
}

fn tight() -> BdfConfig {
    BdfConfig {
        rtol: 1e-8,
        atol: Atol::Scalar(1e-10),
        ..BdfConfig::default()
    }
}

fn step_value(mode: i8) -> f64 {
    if mode > 0 { 1.0 } else { 0.0 }
}

/// y′ = −y + step(t − 1), y(0) = 0.5, with step(t − 1) a time switch.
fn step_input() -> Switched {
    let mut model = Switched::new(
        &[0.5],
        &["step(t - 1)"],
        Box::new(|_t, y, yp, modes, out| out[0] = yp[0] + y[0] - step_value(modes[0])),
        Box::new(|t, _y, _yp, out| out[0] = t - 1.0),
    );
    model.time_switches[0] = Some((1.0, 1.0));
    model
}

fn step_input_exact(t: f64) -> f64 {
    if t < 1.0 {
        0.5 * (-t).exp()
    } else {
        1.0 + (0.5 * (-1.0_f64).exp() - 1.0) * (-(t - 1.0)).exp()
    }
}

#[test]
fn time_event_restarts_exactly_at_the_switch_time() {
    let model = step_input();
    let mut solver = HybridSolver::new(&model, 0.0, &tight()).unwrap();
    assert_eq!(solver.modes(), [-1], "step(t - 1) is off before t = 1");
    assert_eq!(solver.pending_stop_times(), [1.0]);
    for i in 1..=9 {
        let t = 0.1 * f64::from(i) + 0.05;
        assert_eq!(solver.step_to(t).unwrap(), StepOutcome::Reached { t });
        assert!(
            (solver.y()[0] - step_input_exact(t)).abs() < 1e-7,
            "t = {t}"
        );
    }
    let order_before = solver.order();
    assert!(order_before >= 2, "the order rose before the event");
    assert_eq!(
        solver.step_to(1.0).unwrap(),
        StepOutcome::Reached { t: 1.0 }
    );
    // Right after the event: a fresh segment at exactly t = 1, consistent y′ = −y + 1.
    assert_eq!(solver.segment_start(), 1.0);
    assert_eq!(solver.solver().statistics().steps, 0);
    assert_eq!(solver.order(), 0);
    assert_eq!(solver.modes(), [1]);
    let y1 = solver.y()[0];
    assert!((y1 - step_input_exact(1.0)).abs() < 1e-8);
    assert!((solver.yp()[0] - (1.0 - y1)).abs() < 1e-9);
    let events = solver.events().to_vec();
    assert_eq!(events.len(), 1);
    assert_eq!(events[0].t, 1.0);
    assert_eq!(events[0].switch_idx, 0);
    assert_eq!(events[0].mode, 1);
    assert_eq!(events[0].kind, EventKind::Time);
    assert!(!events[0].reset);
    // The first step after the restart is of order 1.
    solver.step_to(1.0 + 1e-9).unwrap();
    let segment = solver.solver().statistics();
    assert!(segment.order_histogram[0] >= 1, "{segment}");
    assert!(segment.steps < 40, "a fresh segment: {segment}");
    for i in 1..=40 {
        let t = 1.0 + 0.1 * f64::from(i);
        solver.step_to(t).unwrap();
        assert!(
            (solver.y()[0] - step_input_exact(t)).abs() < 1e-7,
            "t = {t}: {} vs {}",
            solver.y()[0],
            step_input_exact(t)
        );
    }
    let stats = solver.statistics();
    assert_eq!(stats.restarts, 1);
    assert_eq!(stats.time_events, 1);
    assert_eq!(stats.state_events, 0);
    assert!(
        stats.steps > solver.solver().statistics().steps,
        "summed over segments"
    );
    let text = stats.to_string();
    assert!(text.contains("time events                1"), "{text}");
}

#[test]
fn user_stop_times_are_landed_on_and_restart() {
    let model = step_input();
    let mut solver = HybridSolver::new(&model, 0.0, &tight()).unwrap();
    solver.add_stop_times(&[0.5, 1.5, 7.0]).unwrap();
    assert_eq!(solver.pending_stop_times(), [0.5, 1.0, 1.5, 7.0]);
    let mut restarts_at = Vec::new();
    for i in 1..=30 {
        let t = 0.1 * f64::from(i);
        solver.step_to(t).unwrap();
        if solver.segment_start() != restarts_at.last().copied().unwrap_or(0.0) {
            restarts_at.push(solver.segment_start());
        }
        assert!(
            (solver.y()[0] - step_input_exact(t)).abs() < 1e-7,
            "t = {t}"
        );
    }
    assert_eq!(restarts_at, [0.5, 1.0, 1.5]);
    assert_eq!(solver.statistics().restarts, 3);
    assert_eq!(solver.statistics().time_events, 1);
    assert_eq!(solver.events().len(), 1, "stop times change no mode");
    assert_eq!(solver.pending_stop_times(), [7.0]);
    // The configured stop time still ends the run.
    let config = BdfConfig {
        stop_time: Some(2.0),
        ..tight()
    };
    let mut solver = HybridSolver::new(&model, 0.0, &config).unwrap();
    assert_eq!(
        solver.step_to(3.0).unwrap(),
        StepOutcome::StopTime { t: 2.0 }
    );
    assert_eq!(solver.t(), 2.0);
    assert!((solver.y()[0] - step_input_exact(2.0)).abs() < 1e-7);
    // A stop time already stepped over is refused.
    let mut solver = HybridSolver::new(&model, 0.0, &tight()).unwrap();
    solver.step_to(0.3).unwrap();
    let t_internal = solver.solver().t_internal();
    assert!(t_internal > 0.3);
    assert!(matches!(
        solver.add_stop_times(&[0.5 * (0.3 + t_internal)]),
        Err(SolveError::InvalidOutputTime { .. })
    ));
}

const GRAVITY: f64 = 9.81;

/// A ball dropped from h0: h″ = −g; when h falls through 0, v → −e·v.
fn ball(h0: f64, e: f64) -> Switched {
    let mut model = Switched::new(
        &[h0, 0.0],
        &["h < 0 (impact)"],
        Box::new(|_t, y, yp, _modes, out| {
            out[0] = yp[0] - y[1];
            out[1] = yp[1] + GRAVITY;
        }),
        Box::new(|_t, y, _yp, out| out[0] = y[0]),
    );
    model.reset = Box::new(move |_k, mode, _t, y| {
        if mode < 0 {
            y[1] *= -e;
            true
        } else {
            false
        }
    });
    model
}

#[test]
fn bouncing_ball_bounce_times_and_flights() {
    let (h0, e) = (1.0, 0.8);
    let model = ball(h0, e);
    // Closed form: impacts t_1 = sqrt(2 h0/g), then flights of 2 e^k v1/g.
    let t1 = (2.0 * h0 / GRAVITY).sqrt();
    let v1 = GRAVITY * t1;
    let mut bounces = vec![t1];
    for k in 1..6 {
        let last = bounces[k - 1];
        bounces.push(last + 2.0 * e.powi(k as i32) * v1 / GRAVITY);
    }
    let exact = |t: f64| -> (f64, f64) {
        if t < t1 {
            return (h0 - 0.5 * GRAVITY * t * t, -GRAVITY * t);
        }
        let k = bounces.iter().rposition(|&tb| tb <= t).unwrap();
        let (tk, uk) = (bounces[k], e.powi(k as i32 + 1) * v1);
        let s = t - tk;
        (uk * s - 0.5 * GRAVITY * s * s, uk - GRAVITY * s)
    };
    let mut solver = HybridSolver::new(&model, 0.0, &tight()).unwrap();
    let t_end = bounces[4] + 0.4 * (bounces[5] - bounces[4]);
    let n_out = 400;
    for i in 1..=n_out {
        let t = t_end * f64::from(i) / f64::from(n_out);
        solver.step_to(t).unwrap();
        let (h, v) = exact(t);
        assert!((solver.y()[0] - h).abs() < 1e-6, "h at t = {t}");
        assert!((solver.y()[1] - v).abs() < 1e-6, "v at t = {t}");
    }
    let impacts: Vec<f64> = solver
        .events()
        .iter()
        .filter(|ev| ev.kind == EventKind::State)
        .map(|ev| ev.t)
        .collect();
    assert_eq!(impacts.len(), 5, "{:#?}", solver.events());
    for (found, want) in impacts.iter().zip(&bounces) {
        assert!(
            ((found - want) / want).abs() < 1e-7,
            "bounce at {found}, closed form {want}"
        );
    }
    // Every impact: the fall through 0 (mode −1, velocity reversed), then the direction
    // decision (h ≈ 0 rises: mode +1), without a spurious event.
    for pair in solver.events().chunks(2) {
        assert_eq!(pair[0].mode, -1);
        assert!(pair[0].reset);
        assert_eq!(pair[1].kind, EventKind::Iteration);
        assert_eq!(pair[1].mode, 1);
        assert_eq!(pair[1].t, pair[0].t);
    }
    let stats = solver.statistics();
    assert_eq!(stats.state_events, 5);
    assert_eq!(stats.resets, 5);
    assert_eq!(stats.restarts, 5);
}

/// Coulomb friction m v′ = F0 sin(ωt) − Fc sign(v), sign on the frozen mode.
fn friction(v0: f64, f0: f64, fc: f64) -> Switched {
    Switched::new(
        &[v0],
        &["sign(v) in the friction force"],
        Box::new(move |t, _y, yp, modes, out| {
            out[0] = yp[0] - f0 * t.sin() + fc * f64::from(modes[0]);
        }),
        Box::new(|_t, y, _yp, out| out[0] = y[0]),
    )
}

/// A root of `f` in [a, b] by bisection to the last bit.
fn bisect(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let fa = f(a);
    assert!(fa * f(b) < 0.0, "no bracket");
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        if f(m) * fa > 0.0 {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

#[test]
fn coulomb_friction_reversals_against_the_piecewise_closed_form() {
    let (v0, f0, fc) = (0.5, 3.0, 1.0);
    // Piecewise: on mode s from (t_a, v_a), v = v_a + F0 (cos t_a − cos t) − s Fc (t − t_a).
    let piece =
        |ta: f64, va: f64, s: f64| move |t: f64| va + f0 * (ta.cos() - t.cos()) - s * fc * (t - ta);
    let first = piece(0.0, v0, 1.0);
    let t_a = bisect(first, 3.5, 5.0);
    let second = piece(t_a, 0.0, -1.0);
    let t_b = bisect(second, 6.7, 9.0);
    let third = piece(t_b, 0.0, 1.0);
    // Both reversals are genuine (|F| > Fc there), not sticking.
    assert!(f0 * t_a.sin() < -fc && f0 * t_b.sin() > fc);
    let exact = |t: f64| {
        if t < t_a {
            first(t)
        } else if t < t_b {
            second(t)
        } else {
            third(t)
        }
    };
    let model = friction(v0, f0, fc);
    let mut solver = HybridSolver::new(&model, 0.0, &tight()).unwrap();
    for i in 1..=90 {
        let t = 0.1 * f64::from(i);
        solver.step_to(t).unwrap();
        assert!(
            (solver.y()[0] - exact(t)).abs() < 1e-6,
            "t = {t}: {} vs {}",
            solver.y()[0],
            exact(t)
        );
    }
    let crossings: Vec<(f64, i8)> = solver
        .events()
        .iter()
        .filter(|ev| ev.kind == EventKind::State)
        .map(|ev| (ev.t, ev.mode))
        .collect();
    assert_eq!(crossings.len(), 2, "{:?}", solver.events());
    assert!(
        (crossings[0].0 - t_a).abs() < 1e-7 * t_a,
        "{} vs {t_a}",
        crossings[0].0
    );
    assert!(
        (crossings[1].0 - t_b).abs() < 1e-7 * t_b,
        "{} vs {t_b}",
        crossings[1].0
    );
    assert_eq!((crossings[0].1, crossings[1].1), (-1, 1));
    assert!((solver.y()[0] - third(9.0)).abs() < 1e-6);
    assert_eq!(solver.events().len(), 2, "no iteration flips");
}

#[test]
fn coulomb_friction_at_rest_is_reported_as_sliding() {
    // F0 < Fc: the mass sticks. From rest (both branches push v back to 0 at t = 0: mode 0)
    // and from a small slip (it stops, then sticks), the frozen-branch integration would
    // chatter: a clear error naming the switch, not a hang.
    for v0 in [0.0, 1e-3] {
        let model = friction(v0, 0.5, 1.0);
        let mut solver = HybridSolver::new(&model, 0.0, &tight()).unwrap();
        if v0 == 0.0 {
            assert_eq!(solver.modes(), [0], "stuck at t0: the value of sign at 0");
        }
        let err = solver.step_to(5.0).unwrap_err();
        let SolveError::Sliding {
            t,
            switch_idx,
            ref switch,
        } = err
        else {
            panic!("expected Sliding, got {err}");
        };
        assert_eq!(switch_idx, 0);
        assert_eq!(switch, "sign(v) in the friction force");
        if v0 > 0.0 {
            // The slip stops where v0 + F0 (1 − cos t) − Fc t = 0.
            let t_stop = bisect(|t| v0 + 0.5 * (1.0 - t.cos()) - t, 1e-4, 0.1);
            assert!((t - t_stop).abs() < 1e-6, "{t} vs {t_stop}");
        } else {
            assert!(t < 1e-3, "at once: {t}");
        }
        let text = err.to_string();
        assert!(text.contains("smooth_sign(v, w)"), "{text}");
        assert!(text.contains("chatters at t = "), "{text}");
    }
}

#[test]
fn zeno_ball_is_reported_as_chattering() {
    // e = 0.5: bounces accumulate at t∞ = t1 (1 + 2e/(1 − e)) = 3 t1.
    let model = ball(1.0, 0.5);
    let t1 = (2.0 / GRAVITY).sqrt();
    let mut solver = HybridSolver::new(&model, 0.0, &tight()).unwrap();
    solver.set_event_config(EventConfig {
        zeno_events: 5,
        zeno_span: 0.5,
        ..EventConfig::default()
    });
    let err = solver.step_to(10.0).unwrap_err();
    let SolveError::Chattering {
        t, events, span, ..
    } = err
    else {
        panic!("expected Chattering, got {err}");
    };
    // Flights 2 e^k v1/g = 2 e^k t1: impacts 1..5 span 2 t1 (e + e² + e³ + e⁴) = 1.875 t1
    // = 0.85 > 0.5, impacts 2..6 span 0.9375 t1 = 0.42 < 0.5: the error is at impact 6.
    let impact_6 = t1 * (1.0 + 2.0 * (0.5 + 0.25 + 0.125 + 0.0625 + 0.03125));
    assert!((t - impact_6).abs() < 1e-6, "{t} vs {impact_6}");
    assert_eq!(events, 5);
    assert!(span < 0.5);
    // With the default window the run ends with an error too (never a hang, never a ball
    // below the floor).
    let mut solver = HybridSolver::new(&model, 0.0, &tight()).unwrap();
    let mut result = Ok(StepOutcome::Reached { t: 0.0 });
    for i in 1..=100 {
        result = solver.step_to(0.1 * f64::from(i));
        if result.is_err() {
            break;
        }
        assert!(
            solver.y()[0] > -1e-6,
            "below the floor at t = {}",
            solver.t()
        );
    }
    let err = result.unwrap_err();
    assert!(solver.t() < 3.0 * t1 + 1e-3, "{err} at {}", solver.t());
    assert!(
        matches!(err, SolveError::Chattering { switch_idx: 0, .. }),
        "{err}"
    );
}

#[test]
fn event_iteration_that_does_not_settle_is_an_error() {
    // At the time event t = 1 the reset sets a = −1; the state switch on a then flips, and its
    // reset negates a, which flips it back, and so on.
    let mut model = Switched::new(
        &[1.0],
        &["a < 0", "step(t - 1)"],
        Box::new(|_t, _y, yp, _modes, out| out[0] = yp[0]),
        Box::new(|t, y, _yp, out| {
            out[0] = y[0];
            out[1] = t - 1.0;
        }),
    );
    model.time_switches[1] = Some((1.0, 1.0));
    model.reset = Box::new(|k, _mode, _t, y| {
        y[0] = if k == 1 { -1.0 } else { -y[0] };
        true
    });
    let mut solver = HybridSolver::new(&model, 0.0, &tight()).unwrap();
    let err = solver.step_to(2.0).unwrap_err();
    assert_eq!(
        err,
        SolveError::EventIterationLimit {
            t: 1.0,
            passes: 10,
            switches: "`a < 0`".to_string()
        }
    );
    assert!(err.to_string().contains("did not settle after 10 passes"));
}

/// x = sin t (x′ = cos t), u = min(U_max, k x) algebraic, z′ = u; the switch
/// g = U_max − k x selects k x (g > 0) or U_max (g < 0).
fn limiter(k: f64, u_max: f64) -> Switched {
    let mut model = Switched::new(
        &[0.0, 0.0, 0.0],
        &["min(U_max, k x)"],
        Box::new(move |t, y, yp, modes, out| {
            out[0] = yp[0] - t.cos();
            let u = if modes[0] >= 0 { k * y[0] } else { u_max };
            out[1] = y[1] - u;
            out[2] = yp[2] - y[1];
        }),
        Box::new(move |_t, y, _yp, out| out[0] = u_max - k * y[0]),
    );
    model.info = model.info.with_algebraic(&[1]);
    model
}

#[test]
fn limiter_with_an_algebraic_state_is_consistent_after_each_crossing() {
    let (k, u_max) = (1.0, 0.5);
    let model = limiter(k, u_max);
    let (t_on, t_off) = (std::f64::consts::PI / 6.0, 5.0 * std::f64::consts::PI / 6.0);
    let z_on = 1.0 - t_on.cos();
    let z_off = z_on + u_max * (t_off - t_on);
    let exact_z = |t: f64| {
        if t < t_on {
            1.0 - t.cos()
        } else if t < t_off {
            z_on + u_max * (t - t_on)
        } else {
            z_off + t_off.cos() - t.cos()
        }
    };
    let mut solver = HybridSolver::new(&model, 0.0, &tight()).unwrap();
    let mut t = 0.0;
    while t < 3.0 {
        t += 0.01;
        solver.step_to(t).unwrap();
        let y = solver.y();
        assert!((y[0] - t.sin()).abs() < 1e-7, "x at {t}");
        assert!((y[1] - (k * y[0]).min(u_max)).abs() < 1e-7, "u at {t}");
        assert!(
            (y[2] - exact_z(t)).abs() < 1e-6,
            "z at {t}: {} vs {}",
            y[2],
            exact_z(t)
        );
    }
    let crossings: Vec<(f64, i8)> = solver.events().iter().map(|ev| (ev.t, ev.mode)).collect();
    assert_eq!(crossings.len(), 2, "{crossings:?}");
    assert!((crossings[0].0 - t_on).abs() < 1e-7, "{crossings:?}");
    assert!((crossings[1].0 - t_off).abs() < 1e-7, "{crossings:?}");
    assert_eq!((crossings[0].1, crossings[1].1), (-1, 1));
    // Just after the first crossing the restart made u consistent with its new branch (the
    // old one, k x, is 8.7e-7 above U_max there).
    let mut solver = HybridSolver::new(&model, 0.0, &tight()).unwrap();
    assert!(solver.events().is_empty());
    solver.step_to(t_on + 1e-6).unwrap();
    assert_eq!(solver.modes(), [-1]);
    assert!((solver.segment_start() - t_on).abs() < 1e-8);
    assert!(
        (solver.y()[1] - u_max).abs() <= 1e-9,
        "u = {}",
        solver.y()[1]
    );
}

/// Van der Pol (μ = 100) as a DAE-free stiff test without switches.
struct VanDerPol;

impl DaeModel for VanDerPol {
    fn info(&self) -> &ModelInfo {
        static INFO: LazyLock<ModelInfo> = LazyLock::new(|| ModelInfo::new("van_der_pol", 2));
        &INFO
    }
    fn initial_state(&self, _t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        y0.copy_from_slice(&[2.0, 0.0]);
        yp0.fill(0.0);
    }
    fn residual(&self, _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        out[0] = yp[0] - y[1];
        out[1] = yp[1] - 100.0 * ((1.0 - y[0] * y[0]) * y[1] - y[0]);
    }
}

#[test]
fn without_switches_it_is_the_plain_solver_bit_for_bit() {
    for config in [tight(), BdfConfig::default()] {
        let mut plain = Solver::new(&VanDerPol, 0.0, &config).unwrap();
        let mut hybrid = HybridSolver::new(&VanDerPol, 0.0, &config).unwrap();
        assert_eq!(plain.y(), hybrid.y());
        assert_eq!(plain.yp(), hybrid.yp());
        for i in 1..=100 {
            let t = 0.2 * f64::from(i);
            assert_eq!(plain.step_to(t).unwrap(), hybrid.step_to(t).unwrap());
            assert_eq!(plain.t(), hybrid.t());
            assert_eq!(plain.y(), hybrid.y(), "t = {t}");
            assert_eq!(plain.yp(), hybrid.yp(), "t = {t}");
        }
        assert_eq!(plain.statistics(), hybrid.statistics());
        assert!(plain.statistics().steps > 500);
        assert_eq!(
            plain.statistics().to_string(),
            hybrid.statistics().to_string()
        );
        assert!(!hybrid.statistics().to_string().contains("restarts"));
        assert!(hybrid.events().is_empty());
    }
}

#[test]
fn a_switch_that_never_fires_changes_no_result() {
    // y′ = −y with a switch that never crosses: the same values as the plain solver at the
    // same accuracy (root finding only adds function evaluations on the interpolant).
    let model = Switched::new(
        &[1.0],
        &["y > -1"],
        Box::new(|_t, y, yp, _modes, out| out[0] = yp[0] + y[0]),
        Box::new(|_t, y, _yp, out| out[0] = y[0] + 1.0),
    );
    let mut plain = Solver::new(&model, 0.0, &tight()).unwrap();
    let mut hybrid = HybridSolver::new(&model, 0.0, &tight()).unwrap();
    for i in 1..=50 {
        let t = 0.2 * f64::from(i);
        plain.step_to(t).unwrap();
        hybrid.step_to(t).unwrap();
        assert_eq!(plain.y(), hybrid.y());
    }
    assert_eq!(hybrid.statistics().restarts, 0);
}
