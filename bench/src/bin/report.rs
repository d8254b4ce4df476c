//! Runs the frms measurements with few repetitions and rewrites `BENCHMARKS.md` at the
//! workspace root: `cargo run --release -p bench --features large-modes --bin report` (about
//! two minutes after the build). Without the feature the generated columns for N = 16, 32 and
//! 64 say "not built". Progress goes to stderr. The careful per-benchmark statistics are
//! criterion's (`cargo bench -p bench`).

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use bench::build_cost::{Externs, compile_module};
use bench::frms::{FrmsHand, FrmsParams};
use bench::measure::{
    self, compile_frms, embed_point, frms_config, frms_source, generated_frms, sample_point,
};
use bench::timing::{human, median_of, per_call};
use codegen::interpret::Interpreter;
use faer::{Mat, MatRef};
use model_dsl::DeriveOptions;
use models::interpreted::InterpretedModel;
use rayon::prelude::*;
use runtime::{BdfConfig, DaeModel, DenseLu, LinearSolverKind, Statistics};

const MODES: [usize; 8] = [1, 2, 4, 6, 8, 16, 32, 64];

/// The mode counts of the build-cost table.
const BUILD_MODES: [usize; 5] = [2, 8, 16, 32, 64];

/// The cell of a generated model that is not compiled into this program.
const NOT_BUILT: &str = "not built";

fn main() -> anyhow::Result<()> {
    let started = Instant::now();
    if !cfg!(feature = "large-modes") {
        eprintln!(
            "[report] built without the feature `large-modes`: no generated frms for N = 16, 32, 64 \
             (run `cargo run --release -p bench --features large-modes --bin report`)"
        );
    }
    // First, before the compiler and the interpreter have run in this process: faer's LU
    // of n = 134 measured 3–6× slower per call after them (placement in memory, cause not
    // found), which would misstate what a solver run pays.
    let lu_times = dense_lu_table();
    let mut md = String::new();
    header(&mut md)?;
    frms_m2(&mut md)?;
    let calls = per_call_table(&mut md, &lu_times)?;
    scaling(&mut md, &calls)?;
    damped_scaling(&mut md, &calls)?;
    compiler(&mut md)?;
    build_cost(&mut md)?;
    sweep(&mut md)?;
    stiff_problems(&mut md)?;
    writeln!(
        md,
        "\n_Report generated in {:.0} s._",
        started.elapsed().as_secs_f64()
    )?;
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../BENCHMARKS.md");
    let old = std::fs::read_to_string(&path).unwrap_or_default();
    // The sections of the `chain` and `quasi_static` programs are theirs: kept verbatim.
    for mark in KEPT_SECTIONS {
        if let Some(kept) = bench::sections::section(&old, mark) {
            md.push('\n');
            md.push_str(kept);
            md.push('\n');
        }
    }
    let reading = old
        .find(READING_MARK)
        .map(|i| old[i..].to_string())
        .unwrap_or_else(|| format!("{READING_MARK}\n\n(to be written)\n"));
    md.push('\n');
    md.push_str(&reading);
    std::fs::write(&path, md).with_context(|| format!("writing {}", path.display()))?;
    eprintln!("wrote {}", path.display());
    Ok(())
}

/// The hand-written reading of the numbers starts at this heading and is kept verbatim when the
/// tables above it are regenerated.
const READING_MARK: &str = "## Reading";

/// The sections that `cargo run --release -p bench --bin chain` and `--bin quasi_static`
/// write, kept verbatim too.
const KEPT_SECTIONS: [&str; 3] = [
    "## Sparse chains",
    "## Quasi-static modes",
    "## Forward sensitivities",
];

fn progress(what: &str) {
    eprintln!("[report] {what}");
}

fn header(md: &mut String) -> anyhow::Result<()> {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|v| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into());
    let mem_gb = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("MemTotal"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<f64>().ok())
        })
        .map_or("unknown".into(), |kb| {
            format!("{:.1} GB", kb / 1024.0 / 1024.0)
        });
    let rustc = Command::new("rustc")
        .arg("-V")
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    writeln!(
        md,
        "# Benchmarks of the frms model\n\n\
         Solver work, wall-clock times, the cost of residual and Jacobian calls, the compiler's \
         cost and output size against the number of beam modes N, and a parallel parameter \
         sweep. The model is `models/frms.lm` (the physical form in \
         `docs/frms-model.md`): 50 Hz supply, from rest, over [0, 0.5] s unless noted, \
         rtol as listed and atol = 1e-3·rtol on every state, analytic iteration matrices.\n\n\
         Regenerate the tables with\n\n\
         ```\ncargo run --release -p bench --features large-modes --bin report\n```\n\n\
         (about two minutes after the build, most of it the N = 64 runs and the build-cost \
         table; it keeps the \"Reading\" section at the end verbatim; without the feature the \
         generated columns for N ≥ 16 say \"not built\"). Criterion \
         timings of the same scenarios: `cargo bench -p bench`.\n\n\
         Models compared:\n\
         - **hand**: `test-support/src/frms.rs`, the equations derived by hand from the model of \
         `docs/frms-model.md`, O(N) residual, analytic iteration matrix (checked against the \
         compiler's residual and the symbolic derivatives of it in `bench/tests/residual.rs`);\n\
         - **interpreted**: the compiler's `System` run by `codegen::interpret::Interpreter` \
         through `models::interpreted::InterpretedModel`, the path of `lmc simulate FILE.lm` \
         (the frozen system's residual and the iteration matrix of `codegen`'s symbolic \
         Jacobians, each on a `model_dsl::expr::Tape`; every evaluation allocates its scratch \
         space, which the times include);\n\
         - **generated**: `codegen` output, `frms_m1` … `frms_m6` as built into `models`, \
         `frms_m8` … `frms_m64` as built into `bench` by `bench/build.rs` \
         (`codegen::build::compile_model_at_modes`; N = 16, 32, 64 with the feature \
         `large-modes`).\n\n\
         ## Machine\n\n\
         - `nproc`: {threads} (shared with other jobs during this session: times are indicative, \
         counts are exact)\n\
         - CPU (`/proc/cpuinfo` model name): {cpu}\n\
         - Memory: {mem_gb}\n\
         - {rustc}, release profile, faer 0.24 with `Par::Seq`\n"
    )?;
    Ok(())
}

fn stats_cells(s: &Statistics) -> String {
    format!(
        "{} | {} | {} | {} | {} | {}",
        s.steps,
        s.residual_evals + s.jac_residual_evals,
        s.jacobian_evals,
        s.lu_factorizations,
        s.newton_conv_fails,
        s.error_test_fails
    )
}

fn frms_m2(md: &mut String) -> anyhow::Result<()> {
    progress("frms_m2 runs");
    writeln!(
        md,
        "## frms, N = 2, f = 50 Hz, [0, 0.5] s\n\n\
         Mp = (peak speed − 750 r/min)/750 r/min with the peak taken over the accepted steps; \
         the reference value of `docs/frms-model.md` (Radau, rtol 1e-10) is 37.383 %. Time: \
         median of 5 runs.\n\n\
         | model | rtol | time | steps | nre | nje | nlu | ncfn | netf | Mp [%] | time/step |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    )?;
    let mut ic_notes = Vec::new();
    let hand = FrmsHand::with_modes(2);
    let interpreted = InterpretedModel::new(&compile_frms(&frms_source(), 2));
    let interpreted = measure::Started::from(&interpreted, &hand);
    let generated = models::registry::builtin("frms_m2").context("frms_m2 is built in")?;
    let generated = measure::Started::from(generated.as_ref(), &hand);
    let models: [(&str, &dyn DaeModel); 3] = [
        ("hand", &hand),
        ("interpreted", &interpreted),
        ("generated", &generated),
    ];
    let bare = InterpretedModel::new(&compile_frms(&frms_source(), 2));
    for rtol in [1e-6, 1e-8] {
        let outcome = runtime::Solver::new(&bare, 0.0, &frms_config(rtol))
            .map(|_| "sets up".to_string())
            .unwrap_or_else(|e| format!("fails: {e}"));
        ic_notes.push(format!(
            "- interpreted model, y′(0) = 0 guess, rtol {rtol:e}: {outcome}"
        ));
    }
    for (name, model) in models {
        for rtol in [1e-6, 1e-8] {
            let config = frms_config(rtol);
            let (time, run) = median_of(5, || measure::run(model, &config, hand.omega_index()));
            let mp = measure::overshoot_percent(run.peak_omega, hand.synchronous_rpm());
            writeln!(
                md,
                "| {name} | {rtol:e} | {} | {} | {mp:.3} | {} |",
                human(time),
                stats_cells(&run.stats),
                human(time / run.stats.steps.max(1) as u32)
            )?;
        }
    }
    writeln!(
        md,
        "\nEvery model starts from the hand-written model's exact consistent y′(0) (see \
         `measure::Started`). From the compiled model's own zero guess the runtime's \
         initial-value computation gives:\n\n{}",
        ic_notes.join("\n")
    )?;
    Ok(())
}

/// Per-call times of one N: residual and iteration matrix of the hand-written model, and the
/// dense LU.
struct CallTimes {
    res_hand: Duration,
    jac_hand: Duration,
    lu: Duration,
    solve: Duration,
}

/// The times of one factorisation and one solve by the runtime's dense solver
/// (`runtime::DenseLu`, the solver's own: faer's blocked `lu_in_place` with partial pivoting,
/// sequential, in storage allocated once; the solve by straight-loop substitution up to
/// n = 160). The factorisation's time includes copying the matrix in (the solver forms G there
/// instead).
fn dense_lu_times(matrix: MatRef<'_, f64>) -> (Duration, Duration) {
    let n = matrix.nrows();
    let mut lu = DenseLu::new(n);
    let factor = per_call(15, || {
        lu.matrix_mut().copy_from(matrix);
        std::hint::black_box(lu.factor()).expect("the iteration matrix is regular");
    });
    let mut rhs: Vec<f64> = (0..n).map(|i| 1.0 + i as f64 / n as f64).collect();
    let solve = per_call(15, || lu.solve_in_place(std::hint::black_box(&mut rhs)));
    (factor, solve)
}

/// The runtime's dense factorisation and solve times for every N, at the per-call table's
/// state (see [`dense_lu_times`]).
fn dense_lu_table() -> Vec<(Duration, Duration)> {
    progress("dense LU times");
    let (t2, y2, yp2) = sample_point(&FrmsHand::with_modes(2));
    MODES
        .iter()
        .map(|&n| {
            let hand = FrmsHand::with_modes(n);
            let (t, y, yp) = embed_point(n, t2, &y2, &yp2);
            let dim = hand.info().n_states();
            let mut jac = Mat::<f64>::zeros(dim, dim);
            measure::dense_jacobian(&hand, t, &y, &yp, 1e3, jac.as_mut());
            dense_lu_times(jac.as_ref())
        })
        .collect()
}

fn per_call_table(
    md: &mut String,
    lu_times: &[(Duration, Duration)],
) -> anyhow::Result<Vec<(usize, CallTimes)>> {
    progress("per-call times");
    writeln!(
        md,
        "\n## One residual and one iteration-matrix call\n\n\
         At a state of the N = 2 trajectory at t = 0.05 s (higher modes at rest), c_j = 1e3. \
         Median over 15 batches of ~2 ms. \"dense LU\" and \"dense solve\" are the \
         runtime's own dense solver (`runtime::DenseLu`) on the (2N + 6)² iteration matrix: \
         faer's blocked partial-pivoting LU in place (sequential, storage allocated once; the \
         time includes copying the matrix in) and one forward and back substitution, the \
         solver's work per Newton iteration; both measured first thing in the report's \
         process (later, after the compiler and the interpreter had run, the LU of \
         n = 134 took 3–6× as long, an effect of where its storage lands in memory). gen.: the generated code \
         (`bench::measure::generated_frms`: N = 1 … 6 built into `models`, N ≥ 8 by \
         `bench/build.rs`). \"F & G gen.\" is its one-pass `Jacobian::residual_and_values`, the call \
         the solver makes whenever it forms G (the residual's and G's common subexpressions \
         computed once), against the hand-written residual plus G; the generated G alone is \
         that same call.\n\n\
         | N | states | residual hand | residual interp. | interp./hand | G hand | G interp. | interp./hand | dense LU | dense solve | residual gen. | gen./hand | F & G gen. | gen./(F + G hand) |\n\
         |---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    )?;
    let source = frms_source();
    let (t2, y2, yp2) = sample_point(&FrmsHand::with_modes(2));
    let mut all = Vec::new();
    for (&n, &(lu, solve)) in MODES.iter().zip(lu_times) {
        let hand = FrmsHand::with_modes(n);
        let interpreted = InterpretedModel::new(&compile_frms(&source, n));
        let (t, y, yp) = embed_point(n, t2, &y2, &yp2);
        let dim = hand.info().n_states();
        let mut out = vec![0.0; dim];
        let res = |m: &dyn DaeModel, out: &mut [f64]| {
            per_call(15, || m.residual(std::hint::black_box(t), &y, &yp, out))
        };
        let generated = generated_frms(n);
        let res_hand = res(&hand, &mut out);
        let res_interpreted = res(&interpreted, &mut out);
        let res_gen = generated.as_ref().map(|g| res(g.as_ref(), &mut out));
        // G's values in each model's pattern order, into storage sized once.
        let jac_time = |m: &dyn DaeModel| {
            let jacobian = m.jacobian().expect("an analytic Jacobian");
            let mut values = vec![0.0; jacobian.pattern().nnz()];
            per_call(15, || {
                jacobian.values(std::hint::black_box(t), &y, &yp, 1e3, &mut values)
            })
        };
        let jac_hand = jac_time(&hand);
        let jac_interpreted = jac_time(&interpreted);
        let both_gen = generated.as_ref().map(|g| {
            let jacobian = g.jacobian().expect("an analytic Jacobian");
            let mut values = vec![0.0; jacobian.pattern().nnz()];
            per_call(15, || {
                jacobian.residual_and_values(
                    std::hint::black_box(t),
                    &y,
                    &yp,
                    1e3,
                    &mut out,
                    &mut values,
                )
            })
        });
        let ratio = |a: Duration, b: Duration| a.as_secs_f64() / b.as_secs_f64();
        let generated_cells = match (res_gen, both_gen) {
            (Some(r), Some(both)) => format!(
                "{} | {:.2} | {} | {:.2}",
                human(r),
                ratio(r, res_hand),
                human(both),
                ratio(both, res_hand + jac_hand)
            ),
            _ => format!("{NOT_BUILT} | – | – | –"),
        };
        writeln!(
            md,
            "| {n} | {dim} | {} | {} | {:.1} | {} | {} | {:.1} | {} | {} | {generated_cells} |",
            human(res_hand),
            human(res_interpreted),
            ratio(res_interpreted, res_hand),
            human(jac_hand),
            human(jac_interpreted),
            ratio(jac_interpreted, jac_hand),
            human(lu),
            human(solve)
        )?;
        all.push((
            n,
            CallTimes {
                res_hand,
                jac_hand,
                lu,
                solve,
            },
        ));
    }
    Ok(all)
}

fn scaling(md: &mut String, calls: &[(usize, CallTimes)]) -> anyhow::Result<()> {
    writeln!(
        md,
        "\n## Cost against the number of modes (rtol 1e-6)\n\n\
         From rest over [0, t_end], the start-up transient included. f_N: the highest mode's own natural frequency \
         sqrt(K_N/ρAL)/2π. \"per sim. s\" divides by t_end. Dense LU unless noted; the sparse \
         columns force the runtime's sparse LU (from N ≥ 29, 64 states, the automatic choice \
         considers it when the model reports a pattern, as the hand-written one does, and \
         keeps the dense LU for frms: the pattern's LU fill bound is 0.79–0.80 of a triangle, \
         above the 0.4 at which the sparse LU stops paying); the low-rank columns force the \
         Sherman–Morrison–Woodbury solve of the hand-written model's split G = S + U Wᵀ \
         (`LinearSolverKind::LowRank`, rank 3). The counts and times up to \"low-rank/dense\" \
         are the hand-written model's; the gen. columns are the \
         generated model's (dense LU, started from the hand-written model's y′(0) as in the \
         N = 2 table), with its time per step against the hand-written one's.\n\n\
         | N | f_N [Hz] | t_end [s] | steps | steps/f_N/t_end | nre | nje | nlu | ncfn | netf | time per sim. s | time/step | sparse: time/step | sparse/dense | low-rank: time/step | low-rank/dense | gen.: steps | gen.: nlu | gen.: time/step | gen./hand per step |\n\
         |---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    )?;
    let mut breakdown = String::new();
    writeln!(
        breakdown,
        "\n### Where the time goes (dense, from the per-call times above)\n\n\
         nre·t_residual + nje·t_G + nlu·t_LU + nni·t_solve (one solve per Newton iteration) \
         against the measured run time; the rest is the solver's own vector work: prediction, \
         Newton updates, norms, error test, step selection, interpolation.\n\n\
         | N | run time | residuals | iteration matrices | LU | solves | rest |\n\
         |---:|---:|---:|---:|---:|---:|---:|"
    )?;
    for &(n, ref times) in calls {
        let t_end = scaling_t_end(n);
        progress(&format!("scaling N = {n}, t_end = {t_end}"));
        let hand = FrmsHand::with_modes(n);
        let config = BdfConfig {
            stop_time: Some(t_end),
            max_steps: 50_000_000,
            linear_solver: LinearSolverKind::Dense,
            ..frms_config(1e-6)
        };
        let reps = if n <= 8 { 3 } else { 1 };
        let (time, stats) = median_of(reps, || measure::run_until(&hand, &config, t_end));
        let per_step = time / stats.steps.max(1) as u32;
        // The other two linear solvers on the same run, from N = 16: faer's sparse LU, and
        // the Woodbury solve of the hand-written model's split G = S + U Wᵀ.
        let other_cells = if n >= 16 {
            let mut cells = Vec::new();
            for kind in [LinearSolverKind::Sparse, LinearSolverKind::LowRank] {
                let other = BdfConfig {
                    linear_solver: kind,
                    ..config.clone()
                };
                let (time, stats) = median_of(1, || measure::run_until(&hand, &other, t_end));
                let step = time / stats.steps.max(1) as u32;
                cells.push(format!(
                    "{} | {:.2}",
                    human(step),
                    step.as_secs_f64() / per_step.as_secs_f64()
                ));
            }
            cells.join(" | ")
        } else {
            "– | – | – | –".to_string()
        };
        let generated_cells = match generated_frms(n) {
            Some(generated) => {
                progress(&format!("scaling N = {n}, generated"));
                let started = measure::Started::from(generated.as_ref(), &hand);
                let (gtime, gstats) =
                    median_of(reps, || measure::run_until(&started, &config, t_end));
                let gstep = gtime / gstats.steps.max(1) as u32;
                format!(
                    "{} | {} | {} | {:.2}",
                    gstats.steps,
                    gstats.lu_factorizations,
                    human(gstep),
                    gstep.as_secs_f64() / per_step.as_secs_f64()
                )
            }
            None => format!("{NOT_BUILT} | – | – | –"),
        };
        let f_n = hand.highest_mode_hz();
        writeln!(
            md,
            "| {n} | {f_n:.0} | {t_end} | {} | {:.1} | {} | {} | {} | {} | {} | {} | {} | {other_cells} | {generated_cells} |",
            stats.steps,
            stats.steps as f64 / (f_n * t_end),
            stats.residual_evals + stats.jac_residual_evals,
            stats.jacobian_evals,
            stats.lu_factorizations,
            stats.newton_conv_fails,
            stats.error_test_fails,
            human(time.div_f64(t_end)),
            human(per_step),
        )?;
        let residuals = times
            .res_hand
            .mul_f64((stats.residual_evals + stats.jac_residual_evals) as f64);
        let matrices = times.jac_hand.mul_f64(stats.jacobian_evals as f64);
        let lus = times.lu.mul_f64(stats.lu_factorizations as f64);
        let solves = times.solve.mul_f64(stats.newton_iters as f64);
        let accounted = residuals + matrices + lus + solves;
        let share = |d: Duration| 100.0 * d.as_secs_f64() / time.as_secs_f64();
        writeln!(
            breakdown,
            "| {n} | {} | {:.0} % | {:.0} % | {:.0} % | {:.0} % | {:.0} % |",
            human(time),
            share(residuals),
            share(matrices),
            share(lus),
            share(solves),
            100.0 - share(accounted)
        )?;
    }
    md.push_str(&breakdown);
    Ok(())
}

/// The Kelvin–Voigt damping time of the damped scaling runs, in s.
const ETA: f64 = 1e-4;

/// The mode scaling again with the beam's Kelvin–Voigt damping η = [`ETA`] (modal damping
/// ratios ζₖ = η ωₖ / 2, so the high modes are overdamped and stop setting the step size).
fn damped_scaling(md: &mut String, calls: &[(usize, CallTimes)]) -> anyhow::Result<()> {
    let omega = |k: usize| 2.0 * std::f64::consts::PI * FrmsHand::with_modes(k).highest_mode_hz();
    writeln!(
        md,
        "\n### With the beam's Kelvin–Voigt damping (η = {ETA:e} s)\n\n\
         `models/frms.lm`'s `eta` (default 0, the undamped reference): the dissipation \
         ½ η ∫ EI (∂²ẇ/∂x²)² dx, i.e. modal damping ratios ζₖ = η ωₖ / 2 — {:.2} % for the \
         first mode, {:.1} % for the second, and overdamped from mode {} on. Hand-written model, \
         dense LU, rtol 1e-6, over [0, 0.5] s; from N = 16 also the low-rank solve of the \
         split G = S + U Wᵀ (rank 4 with the damping's work row), its Mp and time per step.\n\n\
         | N | ζ_N | steps | nre | nje | nlu | netf | Mp [%] | time per sim. s | time/step | \
         low-rank: Mp [%] | low-rank: time/step | low-rank/dense |\n\
         |---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        100.0 * ETA * omega(1) / 2.0,
        100.0 * ETA * omega(2) / 2.0,
        (1..=64)
            .find(|&k| ETA * omega(k) / 2.0 >= 1.0)
            .unwrap_or(64),
    )?;
    for &(n, _) in calls {
        progress(&format!("damped scaling N = {n}"));
        let hand = FrmsHand::new(
            n,
            FrmsParams {
                eta: ETA,
                ..FrmsParams::default()
            },
        );
        let config = BdfConfig {
            max_steps: 50_000_000,
            linear_solver: LinearSolverKind::Dense,
            ..frms_config(1e-6)
        };
        let reps = if n <= 16 { 3 } else { 1 };
        let (time, run) = median_of(reps, || measure::run(&hand, &config, hand.omega_index()));
        let stats = &run.stats;
        let mp = measure::overshoot_percent(run.peak_omega, hand.synchronous_rpm());
        let per_step = time / stats.steps.max(1) as u32;
        let low_rank_cells = if n >= 16 {
            let low_rank = BdfConfig {
                linear_solver: LinearSolverKind::LowRank,
                ..config.clone()
            };
            let (ltime, lrun) =
                median_of(reps, || measure::run(&hand, &low_rank, hand.omega_index()));
            let lstep = ltime / lrun.stats.steps.max(1) as u32;
            format!(
                "{:.3} | {} | {:.2}",
                measure::overshoot_percent(lrun.peak_omega, hand.synchronous_rpm()),
                human(lstep),
                lstep.as_secs_f64() / per_step.as_secs_f64()
            )
        } else {
            "– | – | –".to_string()
        };
        writeln!(
            md,
            "| {n} | {:.2} | {} | {} | {} | {} | {} | {mp:.3} | {} | {} | {low_rank_cells} |",
            ETA * omega(n) / 2.0,
            stats.steps,
            stats.residual_evals + stats.jac_residual_evals,
            stats.jacobian_evals,
            stats.lu_factorizations,
            stats.error_test_fails,
            human(time.div_f64(measure::T_END)),
            human(per_step),
        )?;
    }
    Ok(())
}

/// The scaling runs' interval: the whole 0.5 s while a run costs well under a second.
fn scaling_t_end(n: usize) -> f64 {
    let _ = n;
    measure::T_END
}

fn compiler(md: &mut String) -> anyhow::Result<()> {
    writeln!(
        md,
        "\n## The compiler against N\n\n\
         Parse + check (`resolve::check`) and derive (`mechanics::derive`, including the \
         assumed-mode expansion and the Lagrange–Maxwell derivation), median of 3 (1 for \
         N = 64). Pool: nodes in the `System`'s expression pool; residual tape: instructions \
         of the interpreter's residual tape (distinct nodes reachable from the residuals of the \
         frozen system); G entries: the structural non-zeros of G = ∂F/∂y + c_j ∂F/∂y′; G tape: \
         instructions of the interpreter's tape of G's values (c_j a symbol; \
         `Interpreter::tape_sizes`); prepare: `Interpreter::new` (the frozen form, the symbolic \
         Jacobians of `codegen::jacobian` and every tape); generate: `codegen::generate` (its own symbolic Jacobian, CSE \
         and formatting) with the lines and bytes of the Rust it emits.\n\n\
         | N | parse + check | derive | pool nodes | residual tape | residual ops | G entries | G tape | prepare | generate | lines | bytes |\n\
         |---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    )?;
    let source = frms_source();
    for n in MODES {
        progress(&format!("compiler N = {n}"));
        let reps = if n >= 64 { 1 } else { 3 };
        let (check, model) = median_of(reps, || {
            model_dsl::resolve::check(&source).expect("models/frms.lm checks")
        });
        let options = DeriveOptions {
            modes: Some(n),
            ..DeriveOptions::default()
        };
        let (derive, system) = median_of(reps, || {
            model_dsl::mechanics::derive(&model, &options).expect("models/frms.lm derives")
        });
        let (prepare, interpreter) = median_of(1, || Interpreter::new(&system));
        let (res_tape, jac_tape) = interpreter.tape_sizes();
        let residuals: Vec<_> = system.equations.iter().map(|e| e.residual).collect();
        let res_ops: usize = system
            .pool
            .postorder(&residuals)
            .into_iter()
            .map(|e| system.pool.node(e).children().count().saturating_sub(1))
            .sum();
        let entries = interpreter.pattern().1.len();
        let gen_options = codegen::GenerateOptions {
            source_path: "models/frms.lm".into(),
        };
        let (generate, code) = median_of(reps, || codegen::generate(&system, &gen_options));
        let code = code.context("codegen::generate on frms")?;
        writeln!(
            md,
            "| {n} | {} | {} | {} | {res_tape} | {res_ops} | {entries} | {jac_tape} | {} | {} | {} | {} |",
            human(check),
            human(derive),
            system.pool.len(),
            human(prepare),
            human(generate),
            code.lines().count(),
            code.len(),
        )?;
    }
    Ok(())
}

fn build_cost(md: &mut String) -> anyhow::Result<()> {
    progress("build cost: asking cargo for the runtime and faer libraries");
    let cargo = std::env::var_os("CARGO").map_or_else(|| PathBuf::from("cargo"), PathBuf::from);
    let rustc = std::env::var_os("RUSTC").map_or_else(|| PathBuf::from("rustc"), PathBuf::from);
    let features: &[&str] = if cfg!(feature = "large-modes") {
        &["large-modes"]
    } else {
        &[]
    };
    let externs = Externs::from_cargo(&cargo, !cfg!(debug_assertions), features)?;
    writeln!(
        md,
        "\n## Build cost of the generated code\n\n\
         The generated module of frms with N modes (`codegen::generate`, the code \
         `bench/build.rs` builds in) compiled alone as a library crate: `rustc --edition 2024 \
         --crate-type lib -C opt-level=…` against the compiled `runtime` and `faer`, no debug \
         information, rustc's default codegen units; wall time, median of 3 (1 for N ≥ 32), \
         and the peak resident memory of the opt-level 3 compilation (GNU time). Opt-level 3 is \
         the release build, 1 the test profile of this workspace (`cargo test`), 0 the debug \
         build.\n\n\
         | N | lines | bytes | opt-level 0 | opt-level 1 | opt-level 3 | peak memory (opt 3) |\n\
         |---:|---:|---:|---:|---:|---:|---:|"
    )?;
    let dir = std::env::temp_dir().join(format!("lmc-bench-build-{}", std::process::id()));
    let source = frms_source();
    let gen_options = codegen::GenerateOptions {
        source_path: "models/frms.lm".into(),
    };
    for n in BUILD_MODES {
        let code = codegen::generate(&compile_frms(&source, n), &gen_options)
            .context("codegen::generate on frms")?;
        let reps = if n >= 32 { 1 } else { 3 };
        let mut cells = Vec::new();
        let mut peak = None;
        for opt_level in [0, 1, 3] {
            progress(&format!("build cost N = {n}, opt-level {opt_level}"));
            let mut runs = Vec::new();
            for _ in 0..reps {
                runs.push(compile_module(&rustc, &code, opt_level, &externs, &dir)?);
            }
            runs.sort_by_key(|c| c.time);
            let median = runs[runs.len() / 2];
            cells.push(human(median.time));
            if opt_level == 3 {
                peak = median.peak_rss;
            }
        }
        writeln!(
            md,
            "| {n} | {} | {} | {} | {} |",
            code.lines().count(),
            code.len(),
            cells.join(" | "),
            peak.map_or("–".to_string(), |b| format!("{:.0} MB", b as f64 / 1e6))
        )?;
    }
    // The folder only holds the last module and its library.
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}

/// How many times the sweep runs each way.
const SWEEP_ROUNDS: usize = 5;

/// The machine's load averages over 1, 5 and 15 minutes, as `/proc/loadavg` gives them.
fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(", "))
        .unwrap_or_else(|| "unknown".into())
}

fn sweep(md: &mut String) -> anyhow::Result<()> {
    progress("sweep");
    let frequencies: Vec<f64> = (0..61).map(|i| 20.0 + 0.5 * f64::from(i)).collect();
    let config = frms_config(1e-6);
    let one = |f: f64| {
        let model = FrmsHand::new(
            2,
            FrmsParams {
                f,
                ..FrmsParams::default()
            },
        );
        let run = measure::run(&model, &config, model.omega_index());
        measure::overshoot_percent(run.peak_omega, model.synchronous_rpm())
    };
    // Sequential and parallel sweeps alternate, so that a change of the shared machine's load
    // falls on both; the least time of each is the one least disturbed by other jobs.
    let load = load_average();
    let (mut seq, mut par) = (Duration::MAX, Duration::MAX);
    let mut mps = Vec::new();
    for _ in 0..SWEEP_ROUNDS {
        let start = Instant::now();
        let sequential: Vec<f64> = frequencies.iter().map(|&f| one(f)).collect();
        seq = seq.min(start.elapsed());
        let start = Instant::now();
        let parallel: Vec<f64> = frequencies.par_iter().map(|&f| one(f)).collect();
        par = par.min(start.elapsed());
        anyhow::ensure!(
            sequential == parallel,
            "parallel and sequential sweeps differ"
        );
        mps = sequential;
    }
    writeln!(
        md,
        "\n## Parameter sweep (rayon)\n\n\
         {} independent frms runs (N = 2, rtol 1e-6, hand-written model), f = 20, 20.5, …, 50 Hz, \
         sequentially and with rayon ({} threads), alternating, {SWEEP_ROUNDS} times each; the \
         least time of each. Identical results sequentially and in parallel. Load average (1, 5, \
         15 min) at the start: {load}.\n\n\
         | sequential | rayon | speed-up |\n|---:|---:|---:|\n| {} | {} | {:.2} |\n\n\
         Mp at the reference frequencies of `docs/frms-model.md` (rtol 1e-6; peak over accepted \
         steps):\n\n\
         | f [Hz] | Mp here [%] | Mp reference [%] |\n|---:|---:|---:|",
        frequencies.len(),
        rayon::current_num_threads(),
        human(seq),
        human(par),
        seq.as_secs_f64() / par.as_secs_f64()
    )?;
    for (f, reference) in [
        (20.0, 53.739),
        (30.0, 48.878),
        (40.0, 44.104),
        (50.0, 37.383),
    ] {
        let idx = frequencies
            .iter()
            .position(|&x| x == f)
            .expect("the sweep contains the reference frequencies");
        writeln!(md, "| {f} | {:.3} | {reference} |", mps[idx])?;
    }
    Ok(())
}

/// The standard stiff problems with the default settings against SUNDIALS IDA's published
/// counts at the same tolerances.
fn stiff_problems(md: &mut String) -> anyhow::Result<()> {
    writeln!(
        md,
        "\n## The standard stiff problems (Bari Test Set)\n\n\
         The runtime's accuracy-test problems (the `test-support` crate: Robertson as ODE and \
         as DAE on [0, 1e5] and [0, 1e11], van der Pol ε = 1e-6, HIRES, Chemical Akzo Nobel) with \
         the default settings (NDF, `tolerance_fraction` 0.5), atol_i = rtol·s_i with the scales \
         s of `docs/reference-counts.md`, analytic iteration matrices, dense LU; \
         beside them SUNDIALS IDA 6.4.1's published counts at the same rtol and atol. error: the \
         Test Set's mixed error at t_end, as a multiple of rtol. Time: median of 21 solves. The \
         comparison at equal achieved accuracy, against IDA's work-precision line measured on \
         this machine, is `bench/ida/RESULTS.md`; the runtime's own tables, with IDA's formulas \
         as well, `runtime/BENCHMARKS.md`.\n\n\
         | problem | rtol | steps | nre | nje | nlu | netf | error/rtol | time | time/step | \
         IDA steps | IDA nre | IDA error/rtol | steps ours/IDA | nre ours/IDA |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    )?;
    let (mut steps, mut nre, mut ida_steps, mut ida_nre) = (0, 0, 0, 0);
    for problem in test_support::test_set() {
        progress(&format!("Test Set {}", problem.name));
        for (pos, rtol) in [1e-4, 1e-6, 1e-8].into_iter().enumerate() {
            let config = test_support::config_for(&problem, rtol);
            let (time, (stats, error)) = median_of(21, || test_support::run(&problem, &config));
            let evals = stats.residual_evals + stats.jac_residual_evals;
            write!(
                md,
                "| {} | {rtol:e} | {} | {evals} | {} | {} | {} | {:.2} | {} | {} |",
                problem.name,
                stats.steps,
                stats.jacobian_evals,
                stats.lu_factorizations,
                stats.error_test_fails,
                error / rtol,
                human(time),
                human(time / stats.steps.max(1) as u32),
            )?;
            match problem.ida {
                Some(ida) => {
                    let (i_steps, i_nre, _, _, _, i_error) = ida[pos];
                    writeln!(
                        md,
                        " {i_steps} | {i_nre} | {:.2} | {:.2} | {:.2} |",
                        i_error / rtol,
                        stats.steps as f64 / i_steps as f64,
                        evals as f64 / i_nre as f64
                    )?;
                    steps += stats.steps;
                    nre += evals;
                    ida_steps += i_steps;
                    ida_nre += i_nre;
                }
                None => writeln!(md, " – | – | – | – | – |")?,
            }
        }
    }
    writeln!(
        md,
        "\nOver the runs with published IDA counts: {steps} steps against IDA's {ida_steps} \
         ({:.2}), {nre} residual evaluations against {ida_nre} ({:.2}).",
        steps as f64 / ida_steps as f64,
        nre as f64 / ida_nre as f64
    )?;
    writeln!(
        md,
        "\nSame tolerance is not same accuracy: the default holds each step's error to half the \
         tolerances, and its achieved error is below IDA's on most runs above. At equal achieved \
         error: our runs at rtol = 10^-3 … 10^-9.5 in quarter decades give a line \
         log(work) = a + b log(error) per problem (`work_at_ida_accuracy`), evaluated at each of \
         IDA's published errors.\n\n\
         | problem | IDA rtol | IDA error | IDA steps | ours at that error | ratio | IDA nre | \
         ours | ratio |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|"
    )?;
    progress("Test Set at IDA's accuracy");
    let summary = test_support::at_ida_accuracy(&BdfConfig::default());
    for (name, row) in &summary.rows {
        writeln!(
            md,
            "| {name} | {:e} | {:.2e} | {} | {:.0} | {:.3} | {} | {:.0} | {:.3} |",
            row.rtol,
            row.ida_error,
            row.ida_steps,
            row.steps,
            row.steps_ratio(),
            row.ida_nre,
            row.nre,
            row.nre_ratio()
        )?;
    }
    writeln!(
        md,
        "\nAt IDA's accuracy: no more steps than IDA on {} of {} runs, no more residual \
         evaluations on {}; geometric means {:.2} (steps) and {:.2} (nre).",
        summary.fewer_steps,
        summary.rows.len(),
        summary.fewer_nre,
        summary.steps_mean,
        summary.nre_mean
    )?;
    Ok(())
}
