//! The command-line edge of `simulate`, `paper` and `sweep`: clap argument structs, progress
//! bars, terminal summaries and `anyhow` context.
//!
//! This module owns only the translation between the command line and the library
//! ([`crate::run`], [`crate::paper`], [`crate::sweep`]); it must not know how a model name is
//! resolved (the caller passes a [`ResolveModel`]: a built-in name through the registry, or a
//! `.lm` path interpreted) and holds no numerics.

mod progress;

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use anyhow::{Context as _, bail};
use clap::{Args, ValueEnum};
use runtime::DaeModel;

use crate::paper::{self, PaperSettings};
use crate::report::{self, PAPER_TABLE2, Series};
use crate::run::{self, RunSettings};
use crate::sweep::{self, CaseStatus, SweepControl, SweepSpec, Vary};

/// Resolves a model argument (a built-in name or a `.lm` path) with an optional mode count to
/// a fresh model, its name, and whether it is interpreted (the slower path).
pub type ResolveModel<'a> =
    dyn Fn(&str, Option<usize>) -> anyhow::Result<(Box<dyn DaeModel + Send>, String, bool)> + 'a;

/// Reads `name=value` for `--set`.
pub fn parse_set(arg: &str) -> Result<(String, f64), String> {
    let Some((name, value)) = arg.split_once('=') else {
        return Err(format!("`{arg}`: expected `name=value`"));
    };
    let name = name.trim();
    if name.is_empty() {
        return Err(format!("`{arg}`: expected `name=value`"));
    }
    let value: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("`{arg}`: `{}` is not a number", value.trim()))?;
    Ok((name.to_string(), value))
}

/// Reads a `--vary` argument (see [`Vary`]).
pub fn parse_vary(arg: &str) -> Result<Vary, String> {
    arg.parse::<Vary>().map_err(|e| e.to_string())
}

/// The solver's tolerances, shared by every command that runs a model.
#[derive(Args, Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// The solver's relative tolerance.
    #[arg(
        long,
        value_name = "R",
        allow_hyphen_values = true,
        default_value_t = 1e-6
    )]
    pub rtol: f64,
    /// The solver's absolute tolerance.
    #[arg(
        long,
        value_name = "A",
        allow_hyphen_values = true,
        default_value_t = 1e-8
    )]
    pub atol: f64,
}

/// The options every run shares (`simulate` and each case of `sweep`): parameter overrides, the
/// variant, the interval, the sampling and the solver's settings.
#[derive(Args, Clone, Debug, PartialEq)]
pub struct RunOptions {
    /// Overrides a parameter, e.g. `--set f=20`; may be repeated.
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_set)]
    pub sets: Vec<(String, f64)>,
    /// The number of assumed modes of every field (a model variant).
    #[arg(long, value_name = "N")]
    pub modes: Option<usize>,
    /// The end of the simulated interval [0, T] in seconds.
    #[arg(
        long,
        value_name = "T",
        allow_hyphen_values = true,
        default_value_t = 1.0
    )]
    pub t_end: f64,
    #[command(flatten)]
    pub tolerances: Tolerances,
    /// The output sampling interval in seconds (a sweep measures its metric on it).
    #[arg(
        long,
        value_name = "DT",
        allow_hyphen_values = true,
        default_value_t = 1e-4
    )]
    pub every: f64,
    /// The highest BDF order, 1 to 5. Orders 1 and 2 are A-stable: with undamped stiff
    /// oscillations (many beam modes) `--max-order 2` can be the faster choice.
    #[arg(long, value_name = "K", default_value_t = 5, value_parser = clap::value_parser!(u8).range(1..=5))]
    pub max_order: u8,
    /// The fraction of the tolerances each step's local error is held to, in (0, 1]; 1 is
    /// SUNDIALS IDA's setting.
    #[arg(
        long,
        value_name = "KAPPA",
        allow_hyphen_values = true,
        default_value_t = 0.5
    )]
    pub tolerance_fraction: f64,
    /// The multistep formulas: `ndf` (the numerical differentiation formulas of MATLAB's
    /// ode15s, up to 26 % longer steps for the same error) or `bdf` (SUNDIALS IDA's).
    #[arg(long, value_enum, default_value_t = FormulaArg::Ndf)]
    pub formula: FormulaArg,
    /// Times (s) where the solver stops exactly and restarts at order 1, e.g. `--stop-at
    /// 0.1,0.25`: user breakpoints, such as the corners of an input the model cannot see. The
    /// model's own discontinuities (`step(t - t_on)`, limiters, `when`) are found without them.
    #[arg(
        long = "stop-at",
        value_name = "T,...",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    pub stop_at: Vec<f64>,
    /// Leaves the algebraic states (`algebraic` unknowns, coordinates without inertia whose
    /// rate appears nowhere) out of the local error test, as IDA's `IDASetSuppressAlg`: for a
    /// model whose algebraic parts are far less smooth than the rest (a limiter's output), at
    /// the price of not controlling their error.
    #[arg(long)]
    pub suppress_algebraic: bool,
}

/// The choices of `--formula`.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum FormulaArg {
    /// Numerical differentiation formulas (Klopfenstein–Shampine).
    Ndf,
    /// Backward differentiation formulas, as SUNDIALS IDA.
    Bdf,
}

impl From<FormulaArg> for runtime::Formula {
    fn from(arg: FormulaArg) -> Self {
        match arg {
            FormulaArg::Ndf => runtime::Formula::Ndf,
            FormulaArg::Bdf => runtime::Formula::Bdf,
        }
    }
}

impl RunOptions {
    /// The library's settings for a run of `model_name`.
    pub fn settings(&self, model_name: &str) -> RunSettings {
        RunSettings {
            model_name: model_name.to_string(),
            t_end: self.t_end,
            rtol: self.tolerances.rtol,
            atol: self.tolerances.atol,
            every: self.every,
            sets: self.sets.clone(),
            max_order: usize::from(self.max_order),
            tolerance_fraction: self.tolerance_fraction,
            formula: self.formula.into(),
            stop_at: self.stop_at.clone(),
            suppress_algebraic: self.suppress_algebraic,
            ..RunSettings::default()
        }
    }
}

/// `lmc simulate`: one run of one model, written as CSV (and JSON beside it).
#[derive(Args, Clone, Debug, PartialEq)]
#[command(
    allow_hyphen_values = true,
    after_help = "Example:\n  lmc simulate frms --set f=20 --t-end 0.5 --out out/f20.csv --plot out/f20.svg --plot-outputs speed_rpm\n  lmc simulate models/rlc.lm --set R=2 --t-end 0.01 --every 1e-5"
)]
pub struct SimulateArgs {
    /// A built-in model (e.g. `frms`, `frms_m3`) or a model file `FILE.lm` (interpreted).
    pub model: String,
    #[command(flatten)]
    pub run: RunOptions,
    /// The CSV file (default `out/<model>.csv`); the JSON with statistics goes beside it.
    #[arg(long, value_name = "FILE.csv")]
    pub out: Option<PathBuf>,
    /// Also draw an SVG plot of `--plot-outputs` over time.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
    /// The states or outputs to plot, comma-separated (default: the first output).
    #[arg(long, value_name = "A,B", value_delimiter = ',', requires = "plot")]
    pub plot_outputs: Vec<String>,
}

/// `lmc paper`: the paper reproduction (Fig. 3, Fig. 4, Table 2).
#[derive(Args, Clone, Debug, PartialEq)]
#[command(
    after_help = "Example:\n  lmc paper --out out/paper\n  lmc paper --model frms_m3 --rtol 1e-8"
)]
pub struct PaperArgs {
    /// The directory for the figures, tables and CSVs.
    #[arg(long, value_name = "DIR", default_value = "out/paper")]
    pub out: PathBuf,
    /// The model: the built-in `frms`, a variant, or a model file `FILE.lm`.
    #[arg(long, default_value = "frms")]
    pub model: String,
    /// The number of beam modes (default: the model's own, 2 for `frms`).
    #[arg(long, value_name = "N")]
    pub modes: Option<usize>,
    #[command(flatten)]
    pub tolerances: Tolerances,
}

/// `lmc sweep`: a grid of runs over parameter values, measured on one output.
#[derive(Args, Clone, Debug, PartialEq)]
#[command(
    allow_hyphen_values = true,
    after_help = "Example:\n  lmc sweep frms --vary f=20,30,40,50 --vary m_e=0.5:1.5:3 --metric speed_rpm --t-end 0.5\n\nThe grid is the cartesian product of the --vary values. Finished cases are appended to\n<out>.journal.jsonl; running the same command again resumes and skips them."
)]
pub struct SweepArgs {
    /// A built-in model or a model file `FILE.lm`.
    pub model: String,
    /// A varied parameter: `name=v1,v2,...` or `name=start:stop:count`; may be repeated.
    #[arg(long, required = true, value_name = "NAME=VALUES", value_parser = parse_vary)]
    pub vary: Vec<Vary>,
    /// The state or output measured (default: the model's first output).
    #[arg(long, value_name = "OUTPUT")]
    pub metric: Option<String>,
    /// The value overshoot and settling are measured against (default: each case's final
    /// value).
    #[arg(long, value_name = "VALUE", allow_hyphen_values = true)]
    pub target: Option<f64>,
    /// The settling band relative to |target|.
    #[arg(long, default_value_t = 0.02)]
    pub band: f64,
    #[command(flatten)]
    pub run: RunOptions,
    /// The results table (default `out/sweep/<model>.csv`); JSON and journal go beside it.
    #[arg(long, value_name = "FILE.csv")]
    pub out: Option<PathBuf>,
}

fn note_interpreted(name: &str, interpreted: bool) {
    if interpreted {
        eprintln!(
            "note: `{name}` is interpreted from its model file (the slower path; built-in models are compiled)"
        );
    }
}

/// Runs `lmc simulate`.
pub fn run_simulate(args: &SimulateArgs, resolve_model: &ResolveModel<'_>) -> anyhow::Result<()> {
    let (mut model, name, interpreted) = resolve_model(&args.model, args.run.modes)?;
    note_interpreted(&name, interpreted);
    // Plot names are checked before the run, so that a typo costs no simulation.
    let columns: Vec<String> = (0..model.n_states())
        .map(|i| model.state_name(i))
        .chain((0..model.n_outputs()).map(|i| model.output_name(i)))
        .collect();
    let plot_names: Vec<String> = if args.plot_outputs.is_empty() {
        match (0..model.n_outputs()).next() {
            Some(idx) => vec![model.output_name(idx)],
            None => columns.first().cloned().into_iter().collect(),
        }
    } else {
        args.plot_outputs.clone()
    };
    if args.plot.is_some() {
        for plot_name in &plot_names {
            if !columns.contains(plot_name) {
                bail!(
                    "model `{name}` has no state or output `{plot_name}` to plot; it has: {}",
                    columns.join(", ")
                );
            }
        }
    }
    let settings = args.run.settings(&name);
    let bar = progress::fraction_bar(&name);
    let report_progress = |fraction: f64| progress::set_fraction(&bar, fraction);
    let result = run::simulate(model.as_mut(), &settings, Some(&report_progress));
    bar.finish_and_clear();
    let result = result?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(format!("{name}.csv")));
    let json = result.write_csv(&out)?;
    print!("{}", run::summary_text(&result));
    println!("wrote {}", out.display());
    println!("wrote {}", json.display());
    if let Some(plot) = &args.plot {
        let series: Vec<Series> = plot_names
            .iter()
            .map(|n| {
                let y = result.column(n).expect("plot names were checked");
                Series::new(n.clone(), result.t.clone(), y)
            })
            .collect();
        let y_label = plot_names.join(", ");
        report::plot_lines(plot, &name, "time t [s]", &y_label, &series, &[])
            .with_context(|| format!("plotting `{name}`"))?;
        println!("wrote {}", plot.display());
    }
    Ok(())
}

/// Runs `lmc paper`.
pub fn run_paper(args: &PaperArgs, resolve_model: &ResolveModel<'_>) -> anyhow::Result<()> {
    let mut models = Vec::with_capacity(PAPER_TABLE2.len());
    let mut name = String::new();
    for _ in &PAPER_TABLE2 {
        let (model, model_name, interpreted) = resolve_model(&args.model, args.modes)?;
        if models.is_empty() {
            note_interpreted(&model_name, interpreted);
        }
        name = model_name;
        models.push(model);
    }
    let settings = PaperSettings {
        rtol: args.tolerances.rtol,
        atol: args.tolerances.atol,
        ..PaperSettings::default()
    };
    let bars = progress::PaperBars::new(&PAPER_TABLE2.map(|r| r.f_hz));
    let report_progress = |run_idx: usize, fraction: f64| bars.set(run_idx, fraction);
    let result =
        paper::reproduce_paper_with(models, &name, &settings, &args.out, Some(&report_progress));
    bars.finish();
    let result = result.with_context(|| format!("reproducing the paper with `{name}`"))?;
    print!("{}", paper::summary_text(&result));
    Ok(())
}

/// Set by `lmc`'s Ctrl-C handler: a running sweep starts no further case, finishes (and
/// journals) the ones running and stops with [`Interrupted`].
pub static INTERRUPT: AtomicBool = AtomicBool::new(false);

/// A sweep stopped by Ctrl-C; `lmc` exits with status 130.
#[derive(Debug, thiserror::Error)]
#[error(
    "interrupted: {done} of {total} cases are in the journal `{}`; run the same command again to \
     resume",
    journal.display()
)]
pub struct Interrupted {
    /// The cases finished (now and before).
    pub done: usize,
    /// The cases of the grid.
    pub total: usize,
    /// The journal holding them.
    pub journal: PathBuf,
}

/// Runs `lmc sweep`.
pub fn run_sweep(args: &SweepArgs, resolve_model: &ResolveModel<'_>) -> anyhow::Result<()> {
    let (_, name, interpreted) = resolve_model(&args.model, args.run.modes)?;
    note_interpreted(&name, interpreted);
    let make_model = || resolve_model(&args.model, args.run.modes).map(|(model, _, _)| model);
    let spec = SweepSpec {
        vary: args.vary.clone(),
        metric: args.metric.clone(),
        target: args.target,
        band: args.band,
        settings: args.run.settings(&name),
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/sweep").join(format!("{name}.csv")));
    let bar = progress::case_bar();
    let on_start = |total: usize, resumed: usize| {
        bar.set_length(total as u64);
        bar.set_position(resumed as u64);
        if resumed > 0 {
            bar.println(format!(
                "resuming: {resumed} of {total} cases are in the journal"
            ));
        }
    };
    let on_case = |record: &sweep::CaseRecord| {
        bar.inc(1);
        if let Some(error) = &record.error {
            bar.println(format!("case {} failed: {error}", record.case));
        }
    };
    let control = SweepControl {
        cancel: Some(&INTERRUPT),
        on_start: Some(&on_start),
        on_case: Some(&on_case),
    };
    let outcome = sweep::run_sweep(&make_model, &spec, &out, control);
    bar.finish_and_clear();
    let outcome = outcome.with_context(|| format!("sweeping `{name}`"))?;
    if !outcome.complete {
        return Err(Interrupted {
            done: outcome.records.len(),
            total: outcome.total,
            journal: outcome.journal,
        }
        .into());
    }
    println!(
        "{} cases of `{name}` ({} run now, {} from the journal), metric `{}`:",
        outcome.total, outcome.computed, outcome.resumed, outcome.metric
    );
    print!("{}", sweep_table_text(&spec.vary, &outcome.records));
    let failed = outcome
        .records
        .iter()
        .filter(|r| r.status == CaseStatus::Failed)
        .count();
    if failed > 0 {
        eprintln!(
            "warning: {failed} of {} cases failed (see the `error` column)",
            outcome.total
        );
    }
    println!("wrote {}", outcome.csv.display());
    println!("wrote {}", outcome.json.display());
    println!("journal {}", outcome.journal.display());
    Ok(())
}

/// The terminal form of the results: one line per case.
fn sweep_table_text(vary: &[Vary], records: &[sweep::CaseRecord]) -> String {
    let number = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.6}"));
    let mut header = vec!["case".to_string()];
    header.extend(vary.iter().map(|v| v.name.clone()));
    header.extend(
        [
            "status",
            "peak",
            "overshoot %",
            "settling [s]",
            "final",
            "steps",
        ]
        .map(String::from),
    );
    let mut rows = vec![header];
    for r in records {
        let mut row = vec![r.case.to_string()];
        row.extend(r.values.iter().map(|v| format!("{v}")));
        row.push(
            match r.status {
                CaseStatus::Ok => "ok",
                CaseStatus::Failed => "failed",
            }
            .to_string(),
        );
        row.push(number(r.peak));
        row.push(number(r.overshoot_percent));
        row.push(number(r.settling_time));
        row.push(number(r.final_value));
        row.push(
            r.statistics
                .as_ref()
                .map_or_else(|| "-".to_string(), |s| s.steps.to_string()),
        );
        rows.push(row);
    }
    let n_cols = rows[0].len();
    let widths: Vec<usize> = (0..n_cols)
        .map(|c| rows.iter().map(|r| r[c].chars().count()).max().unwrap_or(0))
        .collect();
    let mut text = String::new();
    for row in &rows {
        let cells: Vec<String> = row
            .iter()
            .zip(&widths)
            .map(|(cell, &w)| format!("{cell:>w$}"))
            .collect();
        text.push_str(&cells.join("  "));
        text.push('\n');
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_arguments_parse_with_one_line_errors() {
        assert_eq!(parse_set("f=20"), Ok(("f".to_string(), 20.0)));
        assert_eq!(parse_set(" m_e = -0.5 "), Ok(("m_e".to_string(), -0.5)));
        assert_eq!(
            parse_set("f"),
            Err("`f`: expected `name=value`".to_string())
        );
        assert_eq!(
            parse_set("=2"),
            Err("`=2`: expected `name=value`".to_string())
        );
        assert_eq!(
            parse_set("f=twenty"),
            Err("`f=twenty`: `twenty` is not a number".to_string())
        );
    }
}
