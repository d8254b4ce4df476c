//! Switched models through `models::run::simulate`: the event-driven integration restarts at
//! every time event, located state event and `when` reset, so that a set-point step, a
//! saturated drive voltage, Coulomb friction and impacts run at any tolerance — against
//! closed forms where the physics has them, and against a tighter run of itself where not.

use model_dsl::DeriveOptions;
use models::interpreted::InterpretedModel;
use models::run::{RunResult, RunSettings, simulate};
use runtime::DaeModel;

/// The compiled and the interpreted form of the built-in model `name`.
fn both_forms(name: &str) -> Vec<(&'static str, Box<dyn DaeModel + Send>)> {
    let entry = models::registry::builtin_info(name).expect("a built-in model");
    let system = model_dsl::compile(entry.source, &DeriveOptions::default())
        .unwrap_or_else(|_| panic!("`{name}` compiles"));
    vec![
        ("compiled", (entry.make)()),
        ("interpreted", Box::new(InterpretedModel::new(&system))),
    ]
}

fn run(model: &mut dyn DaeModel, name: &str, t_end: f64, rtol: f64, every: f64) -> RunResult {
    let settings = RunSettings {
        model_name: name.to_string(),
        t_end,
        rtol,
        atol: rtol * 1e-2,
        every,
        ..RunSettings::default()
    };
    simulate(model, &settings, None).unwrap_or_else(|e| panic!("{name} at rtol {rtol:e}: {e}"))
}

fn last(result: &RunResult, column: &str) -> f64 {
    *result
        .column(column)
        .unwrap_or_else(|| panic!("a column `{column}`"))
        .last()
        .expect("samples")
}

/// The switched PI drive of `models/pi_drive.lm` (set-point step at t_on, drive voltage
/// saturated by min/max, Coulomb friction by sign) over 1 s at rtol 1e-6 and 1e-9: both runs
/// finish, agree to 1e-5 at t = 1 s, reverse the rotor, stop at the step exactly, and count
/// their events and restarts.
#[test]
fn switched_pi_drive_runs_at_loose_and_tight_tolerances_and_agrees() {
    for (form, mut model) in both_forms("pi_drive") {
        let loose = run(model.as_mut(), "pi_drive", 1.0, 1e-6, 1e-3);
        let tight = run(model.as_mut(), "pi_drive", 1.0, 1e-9, 1e-3);
        for column in ["speed", "der(q)", "z", "drive_voltage"] {
            let (a, b) = (last(&loose, column), last(&tight, column));
            let scale = b.abs().max(1e-3);
            assert!(
                (a - b).abs() <= 1e-5 * scale,
                "pi_drive ({form}): {column}(1 s) = {a:e} at rtol 1e-6, {b:e} at 1e-9"
            );
        }
        // The rotor reverses: it passes through zero speed after the step, towards the new set
        // point (the integrator, wound up while the voltage saturated, overshoots it).
        let speed = tight.column("speed").expect("speed");
        let lowest = speed.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(
            lowest < -45.0 && speed[speed.len() - 1] < -40.0,
            "pi_drive ({form}): the speed reverses towards -50 rad/s (lowest {lowest})"
        );
        for result in [&loose, &tight] {
            let s = &result.statistics;
            assert!(
                s.time_events >= 1,
                "{form}: the set-point step is a time event: {s}"
            );
            assert!(
                s.state_events >= 2,
                "{form}: the speed reversal and the end of the saturation: {s}"
            );
            assert!(s.restarts >= s.time_events, "{form}: {s}");
            let step = result
                .events
                .iter()
                .find(|e| e.kind == runtime::EventKind::Time)
                .expect("a time event");
            assert_eq!(step.t, 0.3, "{form}: the solver stops at t_on exactly");
        }
    }
}

/// `models/bouncing_ball.lm`: dropped from h0 it reaches the floor at t₁ = √(2h0/g) with speed
/// v₁ = g t₁, and each flight after the k-th impact lasts 2 eᵏ v₁/g. The first five impacts
/// (the `when` resets) against those times, and the energy audit, which books each impact's
/// loss into the supplied work, stays at round-off.
#[test]
fn bouncing_ball_impacts_follow_the_closed_form() {
    let (g, e, h0): (f64, f64, f64) = (9.81, 0.8, 1.0);
    let t1 = (2.0 * h0 / g).sqrt();
    let v1 = g * t1;
    let mut expected = vec![t1];
    for k in 1..5 {
        let previous = expected[k - 1];
        expected.push(previous + 2.0 * e.powi(k as i32) * v1 / g);
    }
    for (form, mut model) in both_forms("bouncing_ball") {
        let result = run(model.as_mut(), "bouncing_ball", 3.0, 1e-10, 1e-3);
        let impacts: Vec<f64> = result
            .events
            .iter()
            .filter(|event| event.reset)
            .map(|event| event.t)
            .collect();
        assert!(impacts.len() >= 5, "{form}: impacts at {impacts:?}");
        for (k, (&t, &exact)) in impacts.iter().zip(&expected).enumerate() {
            assert!(
                (t - exact).abs() <= 1e-7 * exact,
                "{form}: impact {} at {t}, exact {exact}",
                k + 1
            );
        }
        let heights = result.column("height").expect("height");
        let lowest = heights.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(
            lowest > -1e-6,
            "{form}: the ball stays above the floor ({lowest})"
        );
        let energy0 = 0.1 * g * h0;
        let audit = result.column("energy_audit").expect("audit");
        let drift = audit.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(
            drift <= 1e-6 * energy0,
            "{form}: energy audit {drift:e} of {energy0}"
        );
    }
}

/// `--stop-at`: a user breakpoint restarts the solver there without changing the solution
/// (the series RLC circuit, smooth, at rtol 1e-8).
#[test]
fn a_user_stop_time_restarts_without_changing_the_solution() {
    let mut model = models::registry::builtin("rlc").expect("rlc");
    let mut settings = RunSettings {
        model_name: "rlc".to_string(),
        t_end: 0.05,
        rtol: 1e-8,
        atol: 1e-12,
        every: 1e-3,
        ..RunSettings::default()
    };
    let plain = simulate(model.as_mut(), &settings, None).expect("rlc");
    settings.stop_at = vec![0.0123, 0.031];
    let stopped = simulate(model.as_mut(), &settings, None).expect("rlc with stops");
    assert_eq!(plain.statistics.restarts, 0);
    assert_eq!(stopped.statistics.restarts, 2, "{}", stopped.statistics);
    let (a, b) = (
        plain.column("q").expect("q"),
        stopped.column("q").expect("q"),
    );
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() <= 1e-6 * scale, "{x} against {y}");
    }
}
