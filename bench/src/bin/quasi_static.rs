//! Quasi-static beam modes on frms: the cost of 32 modes with all but the first K of them
//! quasi-static (`DeriveOptions::quasi_static_above`), against the full 32-mode model and the
//! K-mode model, and the speed error of each against the full 32-mode solution at a tight
//! tolerance. Every model is the interpreter's (`lmc simulate FILE.lm`'s path), so the times
//! compare like with like. Writes the section "Quasi-static modes" of BENCHMARKS.md, or with
//! `--print` only prints it.
//!
//! ```text
//! cargo run --release -p bench --bin quasi_static
//! ```

use std::fmt::Write as _;
use std::time::Instant;

use anyhow::Context;
use model_dsl::DeriveOptions;
use models::interpreted::InterpretedModel;
use runtime::{Atol, BdfConfig, DaeModel};

/// The heading of the section this program owns in BENCHMARKS.md.
const HEADING: &str = "## Quasi-static modes";
/// The end of the simulated interval, in seconds (the paper's start-up, as the cost table).
const T_END: f64 = 0.5;
/// The output grid's spacing, in seconds.
const EVERY: f64 = 1e-3;
/// The modes of the full model.
const MODES: usize = 32;

/// One measured run.
struct Run {
    label: String,
    states: usize,
    steps: usize,
    seconds: f64,
    speed: Vec<f64>,
    tip: Vec<f64>,
}

fn model(source: &str, modes: usize, quasi_static_above: Option<usize>) -> InterpretedModel {
    let options = DeriveOptions {
        modes: Some(modes),
        quasi_static_above,
        ..DeriveOptions::default()
    };
    let system = model_dsl::compile(source, &options).expect("models/frms.lm compiles");
    InterpretedModel::new(&system)
}

fn run(label: String, model: &InterpretedModel, rtol: f64) -> anyhow::Result<Run> {
    let config = BdfConfig {
        rtol,
        atol: Atol::Scalar(1e-3 * rtol),
        record_outputs: true,
        stop_time: Some(T_END),
        max_steps: 50_000_000,
        ..BdfConfig::default()
    };
    let n = (T_END / EVERY).round() as usize;
    let times: Vec<f64> = (0..=n).map(|i| i as f64 * EVERY).collect();
    let info = model.info();
    let speed = info.output_index("speed_rpm").context("speed_rpm")?;
    let tip = info
        .output_index("tip_deflection")
        .context("tip_deflection")?;
    let started = Instant::now();
    let solution = runtime::solve(model, 0.0, T_END, &times, &config)?;
    let seconds = started.elapsed().as_secs_f64();
    eprintln!(
        "[quasi_static] {label}: {} steps, {seconds:.2} s",
        solution.statistics.steps
    );
    Ok(Run {
        label,
        states: info.n_states(),
        steps: solution.statistics.steps,
        seconds,
        speed: solution.outputs.iter().map(|o| o[speed]).collect(),
        tip: solution.outputs.iter().map(|o| o[tip]).collect(),
    })
}

/// The largest absolute difference of two series on the same grid.
fn max_difference(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn main() -> anyhow::Result<()> {
    let print_only = std::env::args().any(|a| a == "--print");
    let source = bench::measure::frms_source();
    let full = model(&source, MODES, None);
    let reference = run(format!("{MODES} modes, rtol 1e-8"), &full, 1e-8)?;
    let mut runs = vec![run(format!("{MODES} modes"), &full, 1e-6)?];
    for k in [2, 4, 8, 16] {
        let reduced = model(&source, MODES, Some(k));
        runs.push(run(
            format!("{MODES} modes, quasi-static above {k}"),
            &reduced,
            1e-6,
        )?);
    }
    for k in [2, 4] {
        runs.push(run(format!("{k} modes"), &model(&source, k, None), 1e-6)?);
    }
    let peak_tip = reference.tip.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let full_time = runs[0].seconds;
    let mut section = String::new();
    writeln!(
        section,
        "{HEADING}\n\n\
         frms with {MODES} beam modes, from rest over [0, {T_END}] s, rtol 1e-6, atol 1e-9, \
         interpreted (every model on the same evaluator): the full model, the model whose \
         modes above K are quasi-static (`quasi_static above K`: their inertia and damping \
         left out, each an algebraic state), and the K-mode model. Errors are the largest \
         differences over a 1 ms grid from the full {MODES}-mode solution at rtol 1e-8 \
         ({} steps); the speed is in r/min (synchronous speed 750 r/min), the tip deflection \
         error relative to its largest value ({:.3} mm). One process, one run each, on the \
         machine above (other work was running: the times are for the ratios, not absolute). \
         Regenerate with `cargo run --release -p bench --bin quasi_static`.\n\n\
         | model | states | steps | time | time / full | speed error [r/min] | tip error |\n\
         |---|---:|---:|---:|---:|---:|---:|",
        reference.steps,
        peak_tip * 1e3
    )?;
    for r in &runs {
        writeln!(
            section,
            "| {} | {} | {} | {:.3} s | {:.3} | {:.2e} | {:.2} % |",
            r.label,
            r.states,
            r.steps,
            r.seconds,
            r.seconds / full_time,
            max_difference(&r.speed, &reference.speed),
            100.0 * max_difference(&r.tip, &reference.tip) / peak_tip,
        )?;
    }
    let per_step = |label: &str| {
        runs.iter()
            .find(|r| r.label == label)
            .map(|r| r.seconds / r.steps as f64)
    };
    let ratio = per_step(&format!("{MODES} modes, quasi-static above 4"))
        .zip(per_step("4 modes"))
        .map_or(f64::NAN, |(a, b)| a / b);
    writeln!(
        section,
        "\nThe beam is loaded only through the inertia of its moving base, so a mode without \
         inertia carries no load and stays at zero: the quasi-static modes give the K-mode \
         model's speed and deflection (the same errors, to the solver's tolerance), in about \
         the K-mode model's step count. A step costs more ({ratio:.1}× the 4-mode model's at \
         K = 4): the {MODES}-mode model keeps its algebraic states in the dense iteration \
         matrix. The cost of the full model is its step count, which follows the highest \
         resolved mode's frequency; the quasi-static modes remove exactly that."
    )?;
    bench::sections::publish(HEADING, &section, print_only)
}
