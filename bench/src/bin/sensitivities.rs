//! The cost of forward sensitivities on frms: one run with k sensitivities
//! (`models::run::simulate_with_sensitivities`, the staggered corrector of `runtime`) against
//! the k + 1 runs that forward differences need (and the 2k + 1 of central differences), with
//! the solver's counters of each. Writes the section "Forward sensitivities" of BENCHMARKS.md,
//! or with `--print` only prints it.
//!
//! ```text
//! cargo run --release -p bench --bin sensitivities
//! ```

use std::fmt::Write as _;
use std::time::Instant;

use models::registry;
use models::run::{RunResult, RunSettings, simulate_with_sensitivities};

/// The heading of the section this program owns in BENCHMARKS.md.
const HEADING: &str = "## Forward sensitivities";
/// The parameters, in the order they are added.
const PARAMETERS: [&str; 4] = ["R", "L_s", "U_ref", "J_R"];
/// Repetitions of every measurement; the fastest counts (the machine is shared).
const REPEAT: usize = 7;

fn settings() -> RunSettings {
    RunSettings {
        model_name: "frms".to_owned(),
        t_end: 0.5,
        rtol: 1e-8,
        atol: 1e-10,
        every: 1e-3,
        ..RunSettings::default()
    }
}

/// The fastest of [`REPEAT`] runs of frms with the sensitivities of `names`, and its result.
fn timed(names: &[&str]) -> anyhow::Result<(f64, RunResult)> {
    let names: Vec<String> = names.iter().map(|&n| n.to_owned()).collect();
    let mut best: Option<(f64, RunResult)> = None;
    for _ in 0..REPEAT {
        let mut model = registry::builtin("frms").ok_or_else(|| anyhow::anyhow!("no frms"))?;
        let started = Instant::now();
        let result = simulate_with_sensitivities(model.as_mut(), &settings(), &names, None)?;
        let seconds = started.elapsed().as_secs_f64();
        if best.as_ref().is_none_or(|(b, _)| seconds < *b) {
            best = Some((seconds, result));
        }
    }
    best.ok_or_else(|| anyhow::anyhow!("no run"))
}

fn main() -> anyhow::Result<()> {
    let print_only = std::env::args().any(|a| a == "--print");
    let (plain_time, plain) = timed(&[])?;
    eprintln!(
        "[sensitivities] plain: {} steps, {plain_time:.3} s",
        plain.statistics.steps
    );
    let mut section = String::new();
    writeln!(
        section,
        "{HEADING}\n\n\
         frms (4 beam modes, compiled) from rest over [0, 0.5] s at rtol 1e-8, atol 1e-10, \
         through `lmc simulate --sensitivity`'s path: one run with the sensitivities of k \
         parameters against the k + 1 runs of forward differences (accurate to about √rtol at \
         best; central differences need 2k + 1 runs for about rtol^(2/3)). Fastest of {REPEAT} runs each, one process, on the machine \
         above (other work was running: the ratios matter, not the times). The plain run: {} \
         steps, {} Newton iterations (one linear solve each), {} factorisations, {:.2} ms. Regenerate with \
         `cargo run --release -p bench --bin sensitivities`.\n\n\
         | k | parameters | steps | sensitivity solves | factorisations | time | time / plain run | time / (k + 1) plain runs |\n\
         |---:|---|---:|---:|---:|---:|---:|---:|",
        plain.statistics.steps,
        plain.statistics.newton_iters,
        plain.statistics.lu_factorizations,
        plain_time * 1e3,
    )?;
    for k in [1, 2, 4] {
        let names = &PARAMETERS[..k];
        let (seconds, result) = timed(names)?;
        eprintln!(
            "[sensitivities] k = {k}: {} steps, {seconds:.3} s",
            result.statistics.steps
        );
        writeln!(
            section,
            "| {k} | {} | {} | {} | {} | {:.2} ms | {:.2} | {:.2} |",
            names.join(", "),
            result.statistics.steps,
            result.statistics.sens_linear_solves,
            result.statistics.lu_factorizations,
            seconds * 1e3,
            seconds / plain_time,
            seconds / ((k + 1) as f64 * plain_time),
        )?;
    }
    writeln!(
        section,
        "\nThe sensitivities reuse the state's step sizes, orders and factorised iteration \
         matrices; each costs about one linear solve per step and the products ∂F/∂y s and \
         ∂F/∂y′ s′ of its corrector, and one evaluation of ∂F/∂p per step serves all of them. \
         The step counts differ from the plain run's because the sensitivities' corrector \
         re-forms G at the converged point when its iteration with the old G stalls, and \
         retries the step smaller when that fails too: the factorisations above the plain \
         run's are those, and the state then follows a slightly different step sequence (at \
         the same tolerance). Where the time goes (valgrind's cachegrind over \
         this whole program, 2.76 billion instructions, 2026-12-25): the dense triangular \
         solves 29 % (each sensitivity adds about one per step to the state's one or two), the \
         solver's step 13 %, the sensitivity corrector's residual products ∂F/∂y s + ∂F/∂y′ s′ \
         11 %, the history's prediction and update, which carry n·k more values, 11 %, the \
         model's ∂F/∂p 4 % and its residual 2 %: the cost is the solver's per-sensitivity \
         vector work, not the model. That is why one run with k sensitivities costs about as much as \
         the k + 1 runs of forward differences on this small model (the last column), not \
         much less; a check of every ∂F/∂p column for non-finite values (now only the columns in \
         use, in one branch-free pass) took a further 10 % before. What it buys is accuracy: forward differences at this \
         tolerance are good to about 1e-4, the sensitivities to the solution's own accuracy. \
         Their accuracy: 1e-6 relative against central differences of two \
         runs at rtol 1e-12 (`models/tests/sensitivities.rs`)."
    )?;
    bench::sections::publish(HEADING, &section, print_only)
}
