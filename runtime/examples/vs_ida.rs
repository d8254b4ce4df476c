//! Times our BDF solver on the Bari Test Set problems of the `test-support` crate, with
//! the same setup as `bench/ida/ida_stiff.c` runs SUNDIALS IDA, so that the two tables can be
//! put side by side (`bench/ida/run.sh` does).
//!
//! This example owns only the timing loop and the printing; the problems, references and
//! scales are the tests' own (`test_support`). The setup mirrors the C program: the
//! consistent y′(0) is given (y′ᵢ = fᵢ(0, y₀) for the differential components, 0 for the
//! algebraic ones) and the solver's own initial-value computation is off, atol_i = rtol · s_i,
//! the integration stops exactly at t_end (IDA: `IDASetStopTime`), and each timed run is one
//! complete `runtime::solve`, which creates the solver, sizes its storage and integrates. Three
//! variants are printed: κ = 1 with the plain BDF (IDA's formulas and tolerance semantics),
//! κ = 0.5 with the NDF (our defaults), and the first with the initial-value computation on
//! (what the start costs).
//!
//! The `frms` mode times the hand-written frms baseline (`test-support/src/frms.rs`, N = 2 modes) as
//! `bench::measure::run` integrates it, against `bench/ida/ida_frms.c`, its C transliteration
//! under IDA; `frms-check` prints the residual and iteration matrix at fixed states for the
//! comparison with `ida_frms check`.
//!
//! Usage: `cargo run --release -p runtime --example vs_ida -- [R]` prints one Markdown row per
//! problem, rtol and variant; the time is the median of R (default 21) repetitions.
//! `vs_ida frms [R] [N]` and `vs_ida frms-check [N]` as described above. `vs_ida wp [ndf|bdf]`
//! prints work-precision rows of the Test Set, `vs_ida frms-wp N η [ndf|bdf]` those of frms
//! (see the functions).

use std::time::Instant;

use runtime::{
    Atol, BdfConfig, DaeModel, Formula, Jacobian, ModelInfo, Solver, StateKind, Statistics,
    StepOutcome,
};
use test_support::frms;
use test_support::{Problem, config_for, mixed_error};

/// A problem's model started from a given consistent y′(t₀).
struct Given<'m> {
    inner: &'m dyn DaeModel,
    yp0: Vec<f64>,
}

impl<'m> Given<'m> {
    /// y′ᵢ(0) = −Fᵢ(0, y₀, 0) for the differential components (every differential row of these
    /// problems is y′ᵢ − fᵢ), 0 for the algebraic ones, exactly as `ida_stiff.c` computes it.
    fn new(inner: &'m dyn DaeModel) -> Self {
        let n = inner.info().n_states();
        let (mut y0, mut yp0, mut res) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        inner.initial_state(0.0, &mut y0, &mut yp0);
        yp0.fill(0.0);
        inner.residual(0.0, &y0, &yp0, &mut res);
        for i in 0..n {
            yp0[i] = match inner.info().states[i].kind {
                StateKind::Differential => -res[i],
                StateKind::Algebraic => 0.0,
            };
        }
        Self { inner, yp0 }
    }
}

impl DaeModel for Given<'_> {
    fn info(&self) -> &ModelInfo {
        self.inner.info()
    }
    fn initial_state(&self, t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        self.inner.initial_state(t0, y0, yp0);
        yp0.copy_from_slice(&self.yp0);
    }
    fn residual(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        self.inner.residual(t, y, yp, out);
    }
    fn jacobian(&self) -> Option<&dyn Jacobian> {
        self.inner.jacobian()
    }
}

/// One variant of our configuration.
struct Variant {
    label: &'static str,
    formula: Formula,
    kappa: f64,
    calc_ic: bool,
}

/// IDA's formulas and tolerance semantics (BDF, κ = 1), our defaults (NDF, κ = 0.5), and IDA's
/// with our initial-value computation on.
const VARIANTS: [Variant; 3] = [
    Variant {
        label: "ours k=1",
        formula: Formula::Bdf,
        kappa: 1.0,
        calc_ic: false,
    },
    Variant {
        label: "ours k=0.5",
        formula: Formula::Ndf,
        kappa: 0.5,
        calc_ic: false,
    },
    Variant {
        label: "ours k=1 +IC",
        formula: Formula::Bdf,
        kappa: 1.0,
        calc_ic: true,
    },
];

/// One complete solve: its statistics and the mixed error at t_end.
fn solve_once(problem: &Problem, model: &dyn DaeModel, config: &BdfConfig) -> (Statistics, f64) {
    let solution = runtime::solve(model, 0.0, problem.t_end, &[], config)
        .unwrap_or_else(|e| panic!("{} at rtol {:e}: {e}", problem.name, config.rtol));
    let y_end = solution.y.last().expect("t_end is recorded");
    let error = mixed_error(y_end, &problem.reference, &problem.scale);
    (solution.statistics, error)
}

/// The work-precision data: every problem at rtol = 10^(−q/4), q = 12 … 38, once, with the
/// default configuration (κ = 0.5) and the given formula, from the same consistent y′(0) as
/// IDA; rows `problem | rtol | steps | nre | error` (bench/ida/wp.py fits and compares the
/// lines).
fn work_precision(formula: Formula) {
    for problem in &test_support::test_set() {
        let given = Given::new(problem.model.as_ref());
        for quarter in 12..=38 {
            let rtol = 10f64.powf(-f64::from(quarter) / 4.0);
            let config = BdfConfig {
                formula,
                calc_ic: false,
                stop_time: Some(problem.t_end),
                ..config_for(problem, rtol)
            };
            let (stats, error) = solve_once(problem, &given, &config);
            println!(
                "| {} | {rtol:.3e} | {} | {} | {error:.3e} |",
                problem.name,
                stats.steps,
                stats.residual_evals + stats.jac_residual_evals
            );
        }
    }
}

/// `ndf` (or nothing) or `bdf`.
fn formula_arg(arg: Option<&String>) -> Formula {
    match arg.map(String::as_str) {
        None | Some("ndf") => Formula::Ndf,
        Some("bdf") => Formula::Bdf,
        Some(other) => panic!("unknown formula {other:?} (ndf or bdf)"),
    }
}

/// The median of sorted times.
fn median(sorted: &[f64]) -> f64 {
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    }
}

/// The end of the frms interval, as `bench::measure::T_END`.
const FRMS_T_END: f64 = 0.5;

/// One frms run as `bench::measure::run` does it: internal steps to the stop time, each step's
/// y handed to `visit`; returns the statistics.
fn frms_steps(
    model: &frms::FrmsHand,
    config: &BdfConfig,
    mut visit: impl FnMut(&[f64]),
) -> Statistics {
    let mut solver = Solver::new(model, 0.0, config).expect("the frms model sets up");
    loop {
        let outcome = solver.step(FRMS_T_END).expect("the frms run succeeds");
        visit(solver.y());
        if let StepOutcome::StopTime { .. } = outcome {
            break;
        }
    }
    solver.statistics().clone()
}

/// One frms run recording the peak of ω; returns the statistics and the peak.
fn frms_once(model: &frms::FrmsHand, config: &BdfConfig) -> (Statistics, f64) {
    let omega = model.omega_index();
    let mut peak = f64::NEG_INFINITY;
    let stats = frms_steps(model, config, |y| peak = peak.max(y[omega]));
    (stats, peak)
}

/// `vs_ida frms [R] [N]`: the hand-written frms model in three configurations.
fn frms_table(reps: usize, n_modes: usize) {
    let model = frms::FrmsHand::with_modes(n_modes);
    let rtol = 1e-6;
    // `bench::measure::frms_config`: scalar atol 1e-3 rtol, stopping exactly at t_end.
    let base = BdfConfig {
        rtol,
        atol: Atol::Scalar(1e-3 * rtol),
        stop_time: Some(FRMS_T_END),
        ..BdfConfig::default()
    };
    let variants = [
        ("ours k=0.5 (frms_config)", Formula::Ndf, 0.5, true),
        ("ours k=1", Formula::Bdf, 1.0, true),
        ("ours k=1 no IC", Formula::Bdf, 1.0, false),
    ];
    println!(
        "| solver | N | rtol | steps | nre | nje | nlu | nni | ncfn | netf | peak omega | median us | min us |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    let mut times = vec![0.0; reps];
    for (label, formula, kappa, calc_ic) in variants {
        let config = BdfConfig {
            formula,
            tolerance_fraction: kappa,
            calc_ic,
            ..base.clone()
        };
        let (stats, peak) = frms_once(&model, &config);
        for time in &mut times {
            let start = Instant::now();
            let (again, _) = frms_once(&model, &config);
            *time = start.elapsed().as_secs_f64();
            assert_eq!(again.steps, stats.steps, "the solver is deterministic");
        }
        times.sort_by(f64::total_cmp);
        println!(
            "| {label} | {n_modes} | {rtol:.0e} | {} | {peak:.6} | {:.1} | {:.1} |",
            test_support::count_cells(&stats),
            1e6 * median(&times),
            1e6 * times[0],
        );
    }
}

/// `vs_ida frms-check [N]`: y′(0), and F and G (c_j = 1234.5) at three fixed states, in the
/// format of `ida_frms check`. The states are the C program's formula.
fn frms_check(n_modes: usize) {
    let model = frms::FrmsHand::with_modes(n_modes);
    let dim = model.info().n_states();
    let (mut y, mut yp, mut out) = (vec![0.0; dim], vec![0.0; dim], vec![0.0; dim]);
    model.initial_state(0.0, &mut y, &mut yp);
    for (i, v) in yp.iter().enumerate() {
        println!("yp0 {i} {v:.17e}");
    }
    let mut jac = faer::Mat::<f64>::zeros(dim, dim);
    for which in 0..3 {
        let t = 0.013 * (which + 1) as f64;
        for i in 0..dim {
            y[i] = (1.3 * (i + 1) as f64 + 0.7 * which as f64).sin();
            yp[i] = (0.9 * (i + 1) as f64 - 0.4 * which as f64).cos();
        }
        model.residual(t, &y, &yp, &mut out);
        for (i, v) in out.iter().enumerate() {
            println!("F {which} {i} {v:.17e}");
        }
        let jacobian = model.jacobian().expect("an analytic Jacobian");
        let pattern = jacobian.pattern();
        let mut values = vec![0.0; pattern.nnz()];
        jacobian.values(t, &y, &yp, 1234.5, &mut values);
        jac.fill(0.0);
        for ((r, c), v) in pattern.entries().zip(values) {
            jac[(r, c)] = v;
        }
        for c in 0..dim {
            for r in 0..dim {
                println!("G {which} {r} {c} {:.17e}", jac[(r, c)]);
            }
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let number = |pos: usize, default: usize| {
        args.get(pos)
            .and_then(|a| a.parse().ok())
            .unwrap_or(default)
            .max(1)
    };
    match args.first().map(String::as_str) {
        Some("frms") => return frms_table(number(1, 21), number(2, 2)),
        Some("frms-check") => return frms_check(number(1, 2)),
        Some("wp") => return work_precision(formula_arg(args.get(1))),
        Some("frms-wp") => {
            let eta = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(0.0);
            return frms_work_precision(number(1, 2), eta, formula_arg(args.get(3)));
        }
        _ => {}
    }
    let reps = number(0, 21);
    let problems = test_support::test_set();
    println!(
        "| problem | rtol | solver | steps | nre | nje | nlu | nni | ncfn | netf | error | median us | min us |"
    );
    println!("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    let mut times = vec![0.0; reps];
    for problem in &problems {
        let given = Given::new(problem.model.as_ref());
        for rtol in [1e-4, 1e-6, 1e-8] {
            for variant in &VARIANTS {
                let config = BdfConfig {
                    formula: variant.formula,
                    tolerance_fraction: variant.kappa,
                    calc_ic: variant.calc_ic,
                    stop_time: Some(problem.t_end),
                    ..config_for(problem, rtol)
                };
                // The first run warms the caches and gives the statistics.
                let (stats, error) = solve_once(problem, &given, &config);
                for time in &mut times {
                    let start = Instant::now();
                    let (again, _) = solve_once(problem, &given, &config);
                    *time = start.elapsed().as_secs_f64();
                    assert_eq!(again.steps, stats.steps, "the solver is deterministic");
                }
                times.sort_by(f64::total_cmp);
                println!(
                    "| {} | {rtol:.0e} | {} | {} | {error:.2e} | {:.1} | {:.1} |",
                    problem.name,
                    variant.label,
                    test_support::count_cells(&stats),
                    1e6 * median(&times),
                    1e6 * times[0],
                );
            }
        }
    }
}

/// One frms run; returns the statistics and y(t_end), and raises `scale` to the largest |yᵢ|
/// seen.
fn frms_to_end(
    model: &frms::FrmsHand,
    config: &BdfConfig,
    scale: &mut [f64],
) -> (Statistics, Vec<f64>) {
    let mut last = Vec::new();
    let stats = frms_steps(model, config, |y| {
        for (s, v) in scale.iter_mut().zip(y) {
            *s = s.max(v.abs());
        }
        last.clear();
        last.extend_from_slice(y);
    });
    (stats, last)
}

/// `vs_ida frms-wp N η formula`: work-precision rows of the hand-written frms model with N modes
/// and beam damping η, `frms<N>_<η> | rtol | steps | nre | error` at rtol = 10^(−q/4),
/// q = 16 … 32 (atol = 1e-3 rtol, as `frms_config`). The error is the largest deviation of a
/// state at t_end from a run at rtol 1e-11 (BDF, κ = 0.5), relative to that state's largest
/// magnitude along the reference run.
fn frms_work_precision(n_modes: usize, eta: f64, formula: Formula) {
    let params = frms::FrmsParams {
        eta,
        ..frms::FrmsParams::default()
    };
    let model = frms::FrmsHand::new(n_modes, params);
    let config = |rtol: f64, formula: Formula| BdfConfig {
        rtol,
        atol: Atol::Scalar(1e-3 * rtol),
        formula,
        stop_time: Some(FRMS_T_END),
        max_steps: 10_000_000,
        ..BdfConfig::default()
    };
    let mut scale = vec![0.0; model.info().n_states()];
    let (_, reference) = frms_to_end(&model, &config(1e-11, Formula::Bdf), &mut scale);
    for quarter in 16..=32 {
        let rtol = 10f64.powf(-f64::from(quarter) / 4.0);
        let mut unused = vec![0.0; model.info().n_states()];
        let (stats, y) = frms_to_end(&model, &config(rtol, formula), &mut unused);
        let error = y
            .iter()
            .zip(&reference)
            .zip(&scale)
            .map(|((a, b), s)| (a - b).abs() / s.max(f64::MIN_POSITIVE))
            .fold(0.0, f64::max);
        println!(
            "| frms{n_modes}_eta{eta:e} | {rtol:.3e} | {} | {} | {error:.3e} |",
            stats.steps, stats.residual_evals
        );
    }
}
