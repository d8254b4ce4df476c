//! The command-line edge of `simulate`, `paper`, `sweep`, the analyses (`steady`,
//! `linearize`, `modes`, in [`analyses`]) and `fit` (in [`fit`]): clap argument structs, progress
//! bars, terminal summaries and `anyhow` context.
//!
//! This module owns only the translation between the command line and the library
//! ([`crate::run`], [`crate::paper`], [`crate::sweep`]); it must not know how a model name is
//! resolved (the caller passes a [`ResolveModel`]: a built-in name through the registry, or a
//! `.lm` path interpreted) and holds no numerics.

pub mod analyses;
pub mod fit;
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

/// A model resolved from the command line: a fresh instance and what the commands need to know
/// about where it came from.
pub struct ResolvedModel {
    /// A fresh instance with the parameter values of its model file.
    pub model: Box<dyn DaeModel + Send>,
    /// The model's name.
    pub name: String,
    /// Whether it runs in the interpreter (the slower path).
    pub interpreted: bool,
    /// The model file it was read from, for a model given by path: no output may replace it.
    pub file: Option<PathBuf>,
    /// Its source, fingerprinted by sweeps and derived again to check parameter overrides.
    pub source: ModelSource,
}

/// A model's source text and how it is derived.
#[derive(Clone, Debug)]
pub struct ModelSource {
    /// The file name its diagnostics show (a built-in model's path in the repository).
    pub file_name: String,
    /// The source text (a built-in model's embedded file).
    pub text: String,
    /// The mode count it is derived with (`None`: the file's own).
    pub modes: Option<usize>,
}

/// Resolves a model argument (a built-in name or a `.lm` path) with an optional mode count to
/// a fresh model and where it came from.
pub type ResolveModel<'a> = dyn Fn(&str, Option<usize>) -> anyhow::Result<ResolvedModel> + 'a;

/// Checks parameter overrides against the model's own checks (the ones its file's values get),
/// before a run: given the model's source and the overrides, an error says which check a value
/// fails. `lmc` derives the model again with the values; tests may pass a no-op. Called from
/// the worker threads of a sweep, once per case.
pub type CheckOverrides<'a> =
    dyn Fn(&ModelSource, &[(String, f64)]) -> anyhow::Result<()> + Sync + 'a;

/// Standard output was closed by its reader (`lmc list | head -1`): `lmc` stops quietly with
/// status 0, since the reader has all it asked for.
#[derive(Debug, thiserror::Error)]
#[error("standard output is closed")]
pub struct StdoutClosed;

/// Whether `-q` was given: no progress bars and no summaries, only errors and warnings.
static QUIET: AtomicBool = AtomicBool::new(false);

/// Sets `-q` for the whole process.
pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, std::sync::atomic::Ordering::Relaxed);
}

/// Whether `-q` was given.
pub fn quiet() -> bool {
    QUIET.load(std::sync::atomic::Ordering::Relaxed)
}

/// Writes `text` to standard output. A closed pipe is [`StdoutClosed`]; any other error (a full
/// disk behind `> file`) is reported with what failed, never a panic.
pub fn print_out(text: &str) -> anyhow::Result<()> {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(error) if error.kind() == std::io::ErrorKind::BrokenPipe => Err(StdoutClosed.into()),
        Err(error) => Err(anyhow::anyhow!("cannot write to standard output: {error}")),
    }
}

/// Writes a line to standard error, ignoring failure (there is nowhere left to report it).
/// Hidden characters (ESC, other controls, text-direction controls) that a path or value from
/// the user may carry are escaped line by line, so that a message cannot drive the terminal.
pub fn print_err(text: &str) {
    use std::io::Write as _;
    let _ = writeln!(std::io::stderr().lock(), "{}", visible(text));
}

/// `text` with the hidden characters of each line escaped (see [`model_dsl::escape_hidden`]);
/// the line breaks stay.
fn visible(text: &str) -> String {
    let lines: Vec<std::borrow::Cow<'_, str>> =
        text.split('\n').map(model_dsl::escape_hidden).collect();
    lines.join("\n")
}

/// The summary printer of a command: standard output, or standard error when standard output
/// carries the data (`--out -`); nothing with `-q`.
fn say(to_stderr: bool, text: &str) -> anyhow::Result<()> {
    if quiet() {
        return Ok(());
    }
    if to_stderr {
        print_err(text.trim_end_matches('\n'));
        Ok(())
    } else {
        print_out(&visible(text))
    }
}

/// Turns a report error that is a closed standard output into [`StdoutClosed`].
fn report_error(error: report::ReportError) -> anyhow::Error {
    if error.is_broken_pipe() {
        StdoutClosed.into()
    } else {
        error.into()
    }
}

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
#[derive(Args, Clone, Debug, PartialEq)]
pub struct Tolerances {
    /// The solver's relative tolerance.
    #[arg(
        long,
        value_name = "R",
        allow_hyphen_values = true,
        default_value_t = 1e-6
    )]
    pub rtol: f64,
    /// The solver's absolute tolerance: `A` for every state (default 1e-8), or `NAME=A` for one
    /// state (repeatable, e.g. `--atol 1e-8 --atol theta=1e-10`).
    #[arg(
        long,
        value_name = "A|NAME=A",
        allow_hyphen_values = true,
        value_parser = parse_atol
    )]
    pub atol: Vec<AtolArg>,
}

/// One `--atol` argument.
#[derive(Clone, Debug, PartialEq)]
pub enum AtolArg {
    /// For every state without its own.
    All(f64),
    /// For the state of this name.
    State(String, f64),
}

/// Reads `A` or `NAME=A` for `--atol`.
pub fn parse_atol(arg: &str) -> Result<AtolArg, String> {
    if arg.contains('=') {
        return parse_set(arg).map(|(name, value)| AtolArg::State(name, value));
    }
    arg.trim()
        .parse()
        .map(AtolArg::All)
        .map_err(|_| format!("`{arg}`: expected a number or `name=value`"))
}

impl Tolerances {
    /// The absolute tolerance for every state without its own: the last `--atol A`, or 1e-8.
    pub fn atol_all(&self) -> f64 {
        self.atol
            .iter()
            .rev()
            .find_map(|a| match a {
                AtolArg::All(value) => Some(*value),
                AtolArg::State(..) => None,
            })
            .unwrap_or(1e-8)
    }

    /// The per-state absolute tolerances, in the order given.
    pub fn atol_states(&self) -> Vec<(String, f64)> {
        self.atol
            .iter()
            .filter_map(|a| match a {
                AtolArg::State(name, value) => Some((name.clone(), *value)),
                AtolArg::All(_) => None,
            })
            .collect()
    }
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
    /// The solver's limit on internal steps; a run that reaches it fails, and the part computed
    /// until then is written to `NAME.partial.csv`.
    #[arg(long, value_name = "N", default_value_t = 1_000_000)]
    pub max_steps: usize,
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
            atol: self.tolerances.atol_all(),
            atol_states: self.tolerances.atol_states(),
            max_steps: self.max_steps,
            every: self.every,
            sets: self.sets.clone(),
            max_order: usize::from(self.max_order),
            tolerance_fraction: self.tolerance_fraction,
            formula: self.formula.into(),
            stop_at: self.stop_at.clone(),
            suppress_algebraic: self.suppress_algebraic,
        }
    }
}

/// `lmc simulate`: one run of one model, written as CSV (and JSON beside it).
#[derive(Args, Clone, Debug, PartialEq)]
#[command(
    allow_hyphen_values = true,
    after_help = "Example:\n  lmc simulate frms --set f=20 --t-end 0.5 --out out/f20.csv --plot out/f20.svg --plot-outputs speed_rpm\n  lmc simulate models/rlc.lm --set R=2 --t-end 0.01 --every 1e-5\n  lmc simulate frms --t-end 0.5 --sensitivity R,L_s --out out/frms_sens.csv"
)]
pub struct SimulateArgs {
    /// A built-in model (e.g. `frms`, `frms_m3`) or a model file `FILE.lm` (interpreted).
    pub model: String,
    #[command(flatten)]
    pub run: RunOptions,
    /// The CSV file (default `out/<model>.csv`); the JSON with statistics goes beside it.
    /// `-` writes the CSV to standard output (and the summary to standard error).
    #[arg(long, value_name = "FILE.csv")]
    pub out: Option<PathBuf>,
    /// Also draw an SVG plot of `--plot-outputs` over time.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
    /// The states or outputs to plot, comma-separated (default: the first output).
    #[arg(long, value_name = "A,B", value_delimiter = ',', requires = "plot")]
    pub plot_outputs: Vec<String>,
    /// Also compute the forward sensitivities with respect to these parameters (or inputs),
    /// comma-separated: columns `d(NAME)/d(P)` for every state and output, solved with the
    /// states (a staggered corrector, as SUNDIALS IDAS).
    #[arg(long, value_name = "P,Q", value_delimiter = ',')]
    pub sensitivity: Vec<String>,
}

/// `lmc paper`: the paper reproduction (Fig. 3, Fig. 4, Table 2).
#[derive(Args, Clone, Debug, PartialEq)]
#[command(
    after_help = "Example:\n  lmc paper --out out/paper\n  lmc paper --model frms_m3 --rtol 1e-8 --out out/paper-m3"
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
    if interpreted && !quiet() {
        print_err(&format!(
            "note: `{name}` is interpreted from its model file (the slower path; built-in models are compiled)"
        ));
    }
}

/// The model file as an input that no output may replace.
/// Checks that a plot path names an SVG file: plots are written as SVG, and a `.png` name
/// must not receive SVG text.
pub(crate) fn check_svg_path(path: &std::path::Path) -> anyhow::Result<()> {
    let is_svg = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("svg"));
    if !is_svg {
        anyhow::bail!(
            "--plot {}: plots are written as SVG; give a file name ending in .svg",
            path.display()
        );
    }
    Ok(())
}

fn inputs(resolved: &ResolvedModel) -> Vec<(&'static str, &std::path::Path)> {
    resolved
        .file
        .as_deref()
        .map(|file| ("the model file", file))
        .into_iter()
        .collect()
}

/// Removes a file that an earlier run left at `path`, so that it cannot pass for this run's;
/// returns whether there was one. Only regular files are removed (never a device or a link's
/// destination of another kind).
fn remove_earlier(path: &std::path::Path) -> anyhow::Result<bool> {
    match std::fs::symlink_metadata(path) {
        Ok(meta) if meta.is_file() => {
            std::fs::remove_file(path)
                .with_context(|| format!("cannot remove the earlier `{}`", path.display()))?;
            Ok(true)
        }
        _ => Ok(false),
    }
}

/// After a failed run: the computed part goes to `NAME.partial.csv` (its JSON says
/// `"complete": false` and why), and the results of an earlier run at the requested paths are
/// removed, so that neither can pass for a complete result of this run. Returns what the error
/// message should add.
fn keep_partial(
    partial: &run::RunResult,
    out: &std::path::Path,
    json: Option<&std::path::Path>,
) -> String {
    let mut notes = Vec::new();
    if report::OutputTarget::of(out).is_ok_and(|t| t.is_regular()) {
        let partial_csv = run::partial_path(out);
        match partial.write_csv(&partial_csv) {
            Ok(_) if !partial.t.is_empty() => notes.push(format!(
                "the {} samples computed up to t = {} are in `{}` (marked incomplete in `{}`)",
                partial.t.len(),
                partial.t.last().copied().unwrap_or(0.0),
                partial_csv.display(),
                run::json_path_beside(&partial_csv).display()
            )),
            Ok(_) => {}
            Err(error) => notes.push(format!("the computed part was not saved: {error}")),
        }
    }
    let mut removed = Vec::new();
    for path in std::iter::once(out).chain(json) {
        match remove_earlier(path) {
            Ok(true) => removed.push(format!("`{}`", path.display())),
            Ok(false) => {}
            Err(error) => notes.push(format!("{error:#}")),
        }
    }
    if !removed.is_empty() {
        let (what, verb) = if removed.len() == 1 {
            ("result", "was")
        } else {
            ("results", "were")
        };
        notes.push(format!(
            "the earlier {what} {} (of another run) {verb} removed, so that nothing at the requested path can pass for this run's",
            removed.join(" and ")
        ));
    }
    notes.iter().map(|n| format!("\nnote: {n}")).collect()
}

/// Checks `--set` values: their names against the model's parameters (a one-line error, as
/// for every command-line mistake), then the values with the model file's checks.
fn check_sets(
    resolved: &ResolvedModel,
    sets: &[(String, f64)],
    check_overrides: &CheckOverrides<'_>,
) -> anyhow::Result<()> {
    if sets.is_empty() {
        return Ok(());
    }
    for (name, value) in sets {
        run::find_param(resolved.model.as_ref(), &resolved.name, name)?;
        if !value.is_finite() {
            return Err(run::RunError::NonFiniteParameter {
                model: resolved.name.clone(),
                name: name.clone(),
                value: *value,
            }
            .into());
        }
    }
    check_overrides(&resolved.source, sets)
}

/// The hint for a run that failed at the step limit.
fn step_limit_hint(error: &run::RunError) -> &'static str {
    match error {
        run::RunError::Solve {
            source: runtime::SolveError::TooManySteps { .. },
            ..
        } => "\nhint: raise the limit with --max-steps N",
        _ => "",
    }
}

/// Runs `lmc simulate`.
pub fn run_simulate(
    args: &SimulateArgs,
    resolve_model: &ResolveModel<'_>,
    check_overrides: &CheckOverrides<'_>,
) -> anyhow::Result<()> {
    let mut resolved = resolve_model(&args.model, args.run.modes)?;
    let name = resolved.name.clone();
    note_interpreted(&name, resolved.interpreted);
    let model = &mut resolved.model;
    // Plot names are checked before the run, so that a typo costs no simulation.
    let columns = run::column_names(model.info());
    let plot_names: Vec<String> = if args.plot_outputs.is_empty() {
        match model.info().outputs.first() {
            Some(first) => vec![first.name.clone()],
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
    check_sets(&resolved, &settings.sets, check_overrides)?;
    // Every output path is checked before the run: no two the same file, none the model file,
    // each writable.
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(format!("{name}.csv")));
    let to_stdout = out.as_os_str() == "-";
    let json = report::OutputTarget::of(&out)?
        .is_regular()
        .then(|| run::json_path_beside(&out));
    let mut outputs: Vec<(&str, &std::path::Path)> = vec![("--out", &out)];
    if let Some(json) = &json {
        outputs.push(("the JSON beside --out", json));
    }
    if let Some(plot) = &args.plot {
        outputs.push(("--plot", plot));
    }
    report::check_outputs(&outputs, &inputs(&resolved))?;
    if let Some(plot) = &args.plot {
        check_svg_path(plot)?;
    }
    for (_, path) in &outputs {
        report::preflight(path)?;
    }
    let model = &mut resolved.model;
    let bar = progress::fraction_bar(&name);
    if quiet() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let report_progress = |fraction: f64| progress::set_fraction(&bar, fraction);
    let result = run::simulate_with_sensitivities(
        model.as_mut(),
        &settings,
        &args.sensitivity,
        Some(&report_progress),
    );
    bar.finish_and_clear();
    let result = match result {
        Ok(result) => result,
        Err(error) => {
            let notes = match &error {
                run::RunError::Solve { partial, .. }
                | run::RunError::NonFiniteSample { partial, .. } => {
                    keep_partial(partial, &out, json.as_deref())
                }
                _ => String::new(),
            };
            let hint = step_limit_hint(&error);
            let message = format!("{:#}", anyhow::Error::new(error));
            bail!("{message}{notes}{hint}");
        }
    };
    // Every file is written before anything is printed, so that a closed standard output
    // cannot cost a file; with the CSV on standard output, the plot goes first.
    let write_plot = || -> anyhow::Result<()> {
        let Some(plot) = &args.plot else {
            return Ok(());
        };
        let series: Vec<Series> = plot_names
            .iter()
            .map(|n| {
                let y = result.column(n).expect("plot names were checked");
                Series::new(n.clone(), result.t.clone(), y)
            })
            .collect();
        let y_label = plot_names.join(", ");
        report::plot_lines(plot, &name, "time t [s]", &y_label, &series, &[])
            .with_context(|| format!("plotting `{name}`"))
    };
    if to_stdout {
        write_plot()?;
    }
    let written_json = result.write_csv(&out).map_err(|error| match error {
        run::RunError::Report(error) => report_error(error),
        other => other.into(),
    })?;
    if !to_stdout {
        // A complete result replaces what a failed run left beside it.
        let partial = run::partial_path(&out);
        remove_earlier(&partial)?;
        remove_earlier(&run::json_path_beside(&partial))?;
        write_plot()?;
    }
    if quiet() {
        for warning in &result.warnings {
            print_err(&format!("warning: {warning}"));
        }
    }
    let mut text = run::summary_text(&result);
    if !to_stdout {
        text.push_str(&format!("wrote {}\n", out.display()));
    }
    if let Some(json) = &written_json {
        text.push_str(&format!("wrote {}\n", json.display()));
    }
    if let Some(plot) = &args.plot {
        text.push_str(&format!("wrote {}\n", plot.display()));
    }
    say(to_stdout, &text)
}

/// Runs `lmc paper`.
pub fn run_paper(args: &PaperArgs, resolve_model: &ResolveModel<'_>) -> anyhow::Result<()> {
    if !args.tolerances.atol_states().is_empty() {
        bail!(
            "lmc paper takes one --atol for every state; per-state tolerances are for `lmc simulate` and `lmc sweep`"
        );
    }
    let mut models = Vec::with_capacity(PAPER_TABLE2.len());
    let mut name = String::new();
    for _ in &PAPER_TABLE2 {
        let resolved = resolve_model(&args.model, args.modes)?;
        if models.is_empty() {
            note_interpreted(&resolved.name, resolved.interpreted);
            if let Some(file) = &resolved.file {
                report::check_outputs(&[("--out", &args.out)], &[("the model file", file)])?;
            }
        }
        name = resolved.name;
        models.push(resolved.model);
    }
    let settings = PaperSettings {
        rtol: args.tolerances.rtol,
        atol: args.tolerances.atol_all(),
        ..PaperSettings::default()
    };
    let bars = progress::PaperBars::new(&PAPER_TABLE2.map(|r| r.f_hz));
    if quiet() {
        bars.hide();
    }
    let report_progress = |run_idx: usize, fraction: f64| bars.set(run_idx, fraction);
    let result =
        paper::reproduce_paper_with(models, &name, &settings, &args.out, Some(&report_progress));
    bars.finish();
    let result = match result {
        Ok(result) => result,
        Err(error) => {
            // Nothing of this reproduction was written (the files are written once every run
            // has succeeded); an earlier one's files must not pass for it.
            let mut removed = Vec::new();
            for file in paper::output_files(&args.out) {
                if remove_earlier(&file)? {
                    removed.push(file);
                }
            }
            let note = if removed.is_empty() {
                String::new()
            } else {
                format!(
                    "\nnote: removed the {} files of an earlier reproduction in `{}`, so that they cannot pass for this one's",
                    removed.len(),
                    args.out.display()
                )
            };
            let message = format!("{:#}", anyhow::Error::new(error));
            bail!("reproducing the paper with `{name}`: {message}{note}");
        }
    };
    say(false, &paper::summary_text(&result))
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

/// A sweep some of whose cases failed: the table is written (failed rows are marked), and
/// `lmc` exits with status 1 so that a script notices.
#[derive(Debug, thiserror::Error)]
#[error(
    "{failed} of {total} cases failed (their rows in `{}` say why); the others are complete",
    table.display()
)]
pub struct CasesFailed {
    /// The failed cases.
    pub failed: usize,
    /// The cases of the grid.
    pub total: usize,
    /// The results table.
    pub table: PathBuf,
}

/// Runs `lmc sweep`.
pub fn run_sweep(
    args: &SweepArgs,
    resolve_model: &ResolveModel<'_>,
    check_overrides: &CheckOverrides<'_>,
) -> anyhow::Result<()> {
    let resolved = resolve_model(&args.model, args.run.modes)?;
    let name = resolved.name.clone();
    note_interpreted(&name, resolved.interpreted);
    let mut settings = args.run.settings(&name);
    // A varied parameter takes its grid values, whatever `--set` says.
    settings.sets.retain(|(set, value)| {
        let varied = args.vary.iter().any(|v| v.name == *set);
        if varied {
            print_err(&format!(
                "warning: --set {set}={value} is overridden by --vary {set}"
            ));
        }
        !varied
    });
    check_sets(&resolved, &settings.sets, check_overrides)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/sweep").join(format!("{name}.csv")));
    if !report::OutputTarget::of(&out)?.is_regular() {
        bail!(
            "--out `{}`: a sweep's table must be a regular file (its journal and JSON go beside it)",
            out.display()
        );
    }
    let json = run::json_path_beside(&out);
    let journal = sweep::journal_path(&out);
    report::check_outputs(
        &[
            ("--out", &out),
            ("the JSON beside --out", &json),
            ("the journal beside --out", &journal),
        ],
        &inputs(&resolved),
    )?;
    let spec = SweepSpec {
        vary: args.vary.clone(),
        metric: args.metric.clone(),
        target: args.target,
        band: args.band,
        settings,
        model_digest: sweep::source_digest(&resolved.source.text, resolved.source.modes),
    };
    let source = resolved.source.clone();
    drop(resolved);
    // Every case's values get the model file's checks too (a derivation, some milliseconds).
    let check_case = |sets: &[(String, f64)]| {
        check_overrides(&source, sets).map_err(|error| one_line(&format!("{error:#}")))
    };
    let make_model = || resolve_model(&args.model, args.run.modes).map(|r| r.model);
    let bar = progress::case_bar();
    if quiet() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let on_start = |total: usize, resumed: usize| {
        bar.set_length(total as u64);
        bar.set_position(resumed as u64);
        if resumed > 0 && !quiet() {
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
        check_case: Some(&check_case),
    };
    let outcome = sweep::run_sweep(&make_model, &spec, &out, control);
    bar.finish_and_clear();
    let outcome = outcome.with_context(|| format!("sweeping `{name}`"))?;
    for removed in &outcome.removed {
        print_err(&format!(
            "note: removed `{}`: it held the results of an earlier sweep, not of this one",
            removed.display()
        ));
    }
    if !outcome.complete {
        return Err(Interrupted {
            done: outcome.records.len(),
            total: outcome.total,
            journal: outcome.journal,
        }
        .into());
    }
    let failed = outcome
        .records
        .iter()
        .filter(|r| r.status == CaseStatus::Failed)
        .count();
    let mut text = format!(
        "{} cases of `{name}` ({} run now, {} from the journal), metric `{}`:\n",
        outcome.total, outcome.computed, outcome.resumed, outcome.metric
    );
    text.push_str(&sweep_table_text(&spec.vary, &outcome.records));
    text.push_str(&format!("wrote {}\n", outcome.csv.display()));
    text.push_str(&format!("wrote {}\n", outcome.json.display()));
    text.push_str(&format!("journal {}\n", outcome.journal.display()));
    say(false, &text)?;
    if failed > 0 {
        return Err(CasesFailed {
            failed,
            total: outcome.total,
            table: outcome.csv,
        }
        .into());
    }
    Ok(())
}

/// A rendered diagnostic on one line, for a table cell: its `Error:` heads joined (the source
/// excerpts are left out).
fn one_line(rendered: &str) -> String {
    let heads: Vec<&str> = rendered
        .lines()
        .filter_map(|line| line.strip_prefix("Error: "))
        .collect();
    if heads.is_empty() {
        rendered.lines().next().unwrap_or_default().to_string()
    } else {
        heads.join("; ")
    }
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
