//! `lmc`: the command-line program of the model compiler.
//!
//! A thin edge: argument parsing (clap), file IO, and error reporting (anyhow) live here and
//! nowhere else; each subcommand is one function that takes its parsed arguments and returns
//! `anyhow::Result<()>`. Built-in models (compiled by `build.rs`, found in
//! `models::registry`) are selected by name; a path to a `.lm` file runs through the
//! interpreter (`models::interpreted`), which is slower and says so.
//! To add a subcommand: a variant of `Command` with its `Args` struct, and one function.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use model_dsl::mechanics::{System, equations_latex, equations_text, expr_text};
use model_dsl::{DeriveOptions, diagnostics};
use models::cli::{ModelSource, ResolvedModel};
use models::interpreted::InterpretedModel;
use models::registry::{self, BuiltinModel};
use runtime::{DaeModel, StateKind};

/// The Lagrange–Maxwell model compiler: derive, check, inspect and evaluate models.
#[derive(Parser, Debug)]
#[command(
    name = "lmc",
    version,
    about = "The Lagrange–Maxwell model compiler: derive, check, inspect and evaluate models",
    after_help = "Examples:\n  lmc list\n  lmc equations frms_paper --latex\n  lmc check models/rlc.lm\n  \
                  lmc residual rlc --t 0.1 --y 0,0.5,0 --yp 0.5,0,0 --set R=20\n  lmc states frms --modes 2\n  \
                  lmc simulate frms --set f=30 --modes 3 --out out/frms.csv\n  lmc paper --out out/paper\n  \
                  lmc sweep frms --vary f=20:50:4 --metric speed_rpm\n  \
                  lmc steady dc_motor_arm\n  lmc linearize rlc --json\n  lmc modes frms --modes 3 --count 3\n  \
                  lmc fit frms --free R,L_s --data measured.csv"
)]
struct Cli {
    /// What to do; without a subcommand, `lmc` reproduces the paper (`lmc paper`).
    #[command(subcommand)]
    command: Option<Command>,
    /// Quiet: no progress bars and no summaries; errors and warnings still go to standard
    /// error.
    #[arg(short, long, global = true)]
    quiet: bool,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// List the built-in models with their description and state count.
    #[command(after_help = "Example:\n  lmc list")]
    List,
    /// Print the derived equations of a model.
    #[command(
        after_help = "Examples:\n  lmc equations frms_paper\n  lmc equations frms --modes 3 \
                            --latex\n  lmc equations my_model.lm"
    )]
    Equations(EquationsArgs),
    /// Parse, unit-check and derive a model file; print its equations and consistency checks.
    #[command(after_help = "Example:\n  lmc check models/rlc.lm")]
    Check(CheckArgs),
    /// Evaluate the residual F(t, y, y′) and its Jacobians at a point, as JSON.
    #[command(
        after_help = "Examples:\n  lmc residual rlc --t 0.1 --y 0,0.5,0 --yp 0.5,0,0 --set R=20\n  \
                      lmc residual my_model.lm --t 0 --y -1,0 --yp 0,0"
    )]
    Residual(ResidualArgs),
    /// List the states of a model with their kind and initial value.
    #[command(after_help = "Examples:\n  lmc states cart_pendulum\n  lmc states frms --modes 2")]
    States(StatesArgs),
    /// Simulate a model and write its solution as CSV (and the run's settings and solver
    /// statistics as JSON beside it).
    Simulate(models::cli::SimulateArgs),
    /// Reproduce the paper's §3: Fig. 3, Fig. 4 and Table 2 for f = 20, 30, 40, 50 Hz (the
    /// default when `lmc` is run without a subcommand).
    Paper(models::cli::PaperArgs),
    /// Run a parameter sweep over a grid in parallel, resumably.
    Sweep(models::cli::SweepArgs),
    /// Find an operating point: the state with all rates zero (or given speeds), printed with
    /// units.
    Steady(models::cli::analyses::SteadyArgs),
    /// Linearise a model at a point: the descriptor system E ẋ = A x + B u, z = C x + D u
    /// (E = ∂F/∂y′, A = −∂F/∂y, B = −∂F/∂u for the declared inputs u, C and D for the
    /// outputs z) at rest, at a steady state or at time T of a simulation.
    Linearize(models::cli::analyses::LinearizeArgs),
    /// The modes of that linearisation: natural frequencies, damping ratios, mode shapes, time
    /// constants, zero and infinite eigenvalues.
    Modes(models::cli::analyses::ModesArgs),
    /// The frequency response from an input to an output of that linearisation: magnitude and
    /// phase as CSV, and a Bode plot (SVG, logarithmic frequency axis).
    Bode(models::cli::analyses::BodeArgs),
    /// Fit free parameters to measured data or to scalar targets of several runs
    /// (Levenberg–Marquardt with the forward sensitivities as the Jacobian): fitted values,
    /// standard errors, correlations.
    Fit(models::cli::fit::FitArgs),
}

/// Which model: a built-in name or a path to a `.lm` file.
#[derive(Args, Debug)]
struct ModelArg {
    /// A built-in model name (see `lmc list`) or the path of a `.lm` file.
    model: String,
    /// The number of modes of each field (a built-in variant `<model>_m<N>`, or a file derived
    /// with that many modes).
    #[arg(long)]
    modes: Option<usize>,
}

#[derive(Args, Debug)]
struct EquationsArgs {
    #[command(flatten)]
    model: ModelArg,
    /// Print LaTeX (an `align*` environment) instead of text.
    #[arg(long)]
    latex: bool,
}

#[derive(Args, Debug)]
struct CheckArgs {
    /// The model file.
    file: PathBuf,
}

#[derive(Args, Debug)]
struct ResidualArgs {
    #[command(flatten)]
    model: ModelArg,
    /// The time t.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    t: f64,
    /// The state y, comma-separated, in the order of `lmc states`.
    #[arg(long, allow_hyphen_values = true)]
    y: String,
    /// The rates y′, comma-separated.
    #[arg(long, allow_hyphen_values = true)]
    yp: String,
    /// Set a parameter, `name=value` (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
}

#[derive(Args, Debug)]
struct StatesArgs {
    #[command(flatten)]
    model: ModelArg,
}

/// The exit status after Ctrl-C, SIGTERM or SIGHUP (128 + SIGINT, as shells report Ctrl-C).
const INTERRUPTED_STATUS: u8 = 130;

/// Ctrl-C, SIGTERM and SIGHUP (ctrlc's `termination` feature): a sweep (`graceful`) finishes
/// the cases already running, journals them and stops (a second signal stops at once); anything
/// else stops at once. Stopping at once removes the temporaries of files being written, so no
/// output is left behind half-written, not even as a hidden temporary.
fn install_interrupt_handler(graceful: bool) {
    let installed = ctrlc::set_handler(move || {
        if graceful && !models::cli::INTERRUPT.swap(true, std::sync::atomic::Ordering::SeqCst) {
            models::cli::print_err(
                "\ninterrupted: finishing the running cases (interrupt again to stop now)",
            );
            return;
        }
        models::report::remove_temporaries();
        models::cli::print_err("\ninterrupted");
        std::process::exit(i32::from(INTERRUPTED_STATUS));
    });
    if let Err(error) = installed {
        models::cli::print_err(&format!(
            "warning: no interrupt handler ({error}); an interrupt may leave temporaries"
        ));
    }
}

/// A model file's diagnostics, rendered with their source lines: printed as they are (they
/// carry their own `Error:` heads).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
struct Diagnostics(String);

fn main() -> ExitCode {
    let cli = Cli::parse();
    models::cli::set_quiet(cli.quiet);
    // Without a subcommand, `lmc` is `lmc paper` with its defaults.
    let command = match cli.command {
        Some(command) => command,
        None => match Cli::parse_from(["lmc", "paper"]).command {
            Some(command) => command,
            None => unreachable!("`lmc paper` parses to a command"),
        },
    };
    install_interrupt_handler(matches!(command, Command::Sweep(_)));
    let result = match command {
        Command::Simulate(args) => {
            models::cli::run_simulate(&args, &resolve_runnable, &check_overrides)
        }
        Command::Paper(args) => models::cli::run_paper(&args, &resolve_runnable),
        Command::Sweep(args) => models::cli::run_sweep(&args, &resolve_runnable, &check_overrides),
        Command::Steady(args) => {
            models::cli::analyses::run_steady(&args, &resolve_runnable, &check_overrides)
        }
        Command::Linearize(args) => {
            models::cli::analyses::run_linearize(&args, &resolve_runnable, &check_overrides)
        }
        Command::Modes(args) => {
            models::cli::analyses::run_modes(&args, &resolve_runnable, &check_overrides)
        }
        Command::Bode(args) => {
            models::cli::analyses::run_bode(&args, &resolve_runnable, &check_overrides)
        }
        Command::Fit(args) => models::cli::fit::run_fit(&args, &resolve_runnable, &check_overrides),
        Command::List => list(),
        Command::Equations(args) => equations(&args),
        Command::Check(args) => check(&args),
        Command::Residual(args) => residual(&args),
        Command::States(args) => states(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        // The reader of standard output has closed it (`lmc list | head -1`): it has what it
        // wanted, and every file was written before anything was printed.
        Err(error) if error.downcast_ref::<models::cli::StdoutClosed>().is_some() => {
            ExitCode::SUCCESS
        }
        Err(error) if error.downcast_ref::<models::cli::Interrupted>().is_some() => {
            models::cli::print_err(&error.to_string());
            ExitCode::from(INTERRUPTED_STATUS)
        }
        Err(error) => {
            match error.downcast_ref::<Diagnostics>() {
                Some(Diagnostics(text)) => models::cli::print_err(text.trim_end()),
                None => {
                    let message = format!("{error:#}");
                    models::cli::print_err(&format!("error: {}", message.trim_end()));
                }
            }
            ExitCode::FAILURE
        }
    }
}

/// `println!` that reports a closed or full standard output instead of panicking.
macro_rules! out {
    ($($arg:tt)*) => {
        models::cli::print_out(&format!("{}\n", format_args!($($arg)*)))
    };
}

/// Where a model comes from.
enum Source {
    /// A built-in model (compiled code).
    Builtin(&'static BuiltinModel),
    /// A model file (interpreted).
    File { path: PathBuf, text: String },
}

/// Whether `arg` names a file rather than a built-in model.
fn is_path(arg: &str) -> bool {
    arg.ends_with(".lm") || arg.contains('/') || arg.contains('\\')
}

fn find(model: &ModelArg) -> Result<Source> {
    if is_path(&model.model) {
        let path = PathBuf::from(&model.model);
        let text = model_dsl::read_model_file(&path)?;
        return Ok(Source::File { path, text });
    }
    Ok(Source::Builtin(registry::select(
        &model.model,
        model.modes,
    )?))
}

/// Derives a model's system: a built-in from its embedded source (with its variant's mode
/// count), a file with the `--modes` asked for.
fn derive(source: &Source, modes: Option<usize>) -> Result<System> {
    let (name, text, modes) = match source {
        Source::Builtin(entry) => (entry.source_path.to_owned(), entry.source, entry.modes),
        Source::File { path, text } => (path.display().to_string(), text.as_str(), modes),
    };
    compile(&name, text, modes)
}

fn compile(file_name: &str, text: &str, modes: Option<usize>) -> Result<System> {
    let options = DeriveOptions {
        modes,
        ..DeriveOptions::default()
    };
    model_dsl::compile(text, &options)
        .map_err(|d| Diagnostics(diagnostics::render(&d, file_name, text)).into())
}

/// `--set` values get the checks that the same values get in the model file: the model is
/// derived again with them (which also checks them against the model's parameter list).
fn check_overrides(source: &ModelSource, sets: &[(String, f64)]) -> Result<()> {
    let options = DeriveOptions {
        modes: source.modes,
        overrides: sets.to_vec(),
        ..DeriveOptions::default()
    };
    model_dsl::compile(&source.text, &options)
        .map(drop)
        .map_err(|d| Diagnostics(diagnostics::render(&d, &source.file_name, &source.text)).into())
}

/// The resolver of `simulate`, `paper` and `sweep`: a runnable model and where it came from.
fn resolve_runnable(name: &str, modes: Option<usize>) -> Result<ResolvedModel> {
    let arg = ModelArg {
        model: name.to_owned(),
        modes,
    };
    match find(&arg)? {
        Source::Builtin(entry) => Ok(ResolvedModel {
            model: (entry.make)(),
            name: entry.name.to_owned(),
            interpreted: false,
            file: None,
            source: ModelSource {
                file_name: entry.source_path.to_owned(),
                text: entry.source.to_owned(),
                modes: entry.modes,
            },
        }),
        source @ Source::File { .. } => {
            let system = derive(&source, modes)?;
            let Source::File { path, text } = source else {
                unreachable!("matched a file")
            };
            Ok(ResolvedModel {
                model: Box::new(InterpretedModel::new(&system)),
                name: system.name.clone(),
                interpreted: true,
                source: ModelSource {
                    file_name: path.display().to_string(),
                    text,
                    modes,
                },
                file: Some(path),
            })
        }
    }
}

/// A runnable model: compiled code for a built-in, the interpreter for a file.
fn instantiate(source: &Source, modes: Option<usize>) -> Result<Box<dyn DaeModel + Send>> {
    match source {
        Source::Builtin(entry) => Ok((entry.make)()),
        Source::File { path, .. } => {
            let system = derive(source, modes)?;
            if !models::cli::quiet() {
                models::cli::print_err(&format!(
                    "note: `{}` runs in the interpreter, the slower path (built-in models run compiled code)",
                    path.display()
                ));
            }
            Ok(Box::new(InterpretedModel::new(&system)))
        }
    }
}

fn list() -> Result<()> {
    let models = registry::builtin_models();
    let width = models.iter().map(|m| m.name.len()).max().unwrap_or(0);
    let mut text = String::new();
    for m in models.iter().filter(|m| m.modes.is_none()) {
        let variants: Vec<usize> = models
            .iter()
            .filter(|v| v.model == m.name)
            .filter_map(|v| v.modes)
            .collect();
        let note = match (variants.first(), variants.last()) {
            (Some(lo), Some(hi)) => format!(" (--modes {lo}..{hi})"),
            _ => String::new(),
        };
        text.push_str(&format!(
            "{:width$}  {:>3} states  {}{note}\n",
            m.name, m.n_states, m.description
        ));
    }
    models::cli::print_out(&text)
}

fn equations(args: &EquationsArgs) -> Result<()> {
    let source = find(&args.model)?;
    let system = derive(&source, args.model.modes)?;
    if args.latex {
        models::cli::print_out(&equations_latex(&system))
    } else {
        models::cli::print_out(&equations_text(&system))
    }
}

fn check(args: &CheckArgs) -> Result<()> {
    let text = model_dsl::read_model_file(&args.file)?;
    let system = compile(&args.file.display().to_string(), &text, None)?;
    models::cli::print_out(&format!(
        "{}\n{}",
        equations_text(&system),
        checks_text(&system)
    ))
}

/// Up to how many items a list of `lmc check` is printed whole; a longer one (the members of a
/// large family) shows its first and last items and its length.
const LIST_ITEMS: usize = 12;

/// `items` joined by commas, or for more than [`LIST_ITEMS`] the first and the last ones
/// around `…`, with the count.
fn abbreviated(items: &[String]) -> String {
    if items.len() <= LIST_ITEMS {
        return items.join(", ");
    }
    format!(
        "{}, …, {} ({} in all)",
        items[..LIST_ITEMS - 3].join(", "),
        items[items.len() - 2..].join(", "),
        items.len()
    )
}

/// The consistency checks of a derived system, one per line.
fn checks_text(system: &System) -> String {
    let checks = &system.checks;
    let list = |v: &[f64]| {
        let items: Vec<String> = v.iter().map(|x| format!("{x:.6e}")).collect();
        format!("[{}]", abbreviated(&items))
    };
    let mut out = String::from("checks:\n");
    out.push_str(&format!(
        "  mass matrix coordinates: {}\n",
        abbreviated(&checks.mass_coordinates)
    ));
    if checks.asymmetric_pairs.is_empty() {
        out.push_str("  mass matrix symmetric: yes\n");
    } else {
        let pairs: Vec<String> = checks
            .asymmetric_pairs
            .iter()
            .map(|(r, s)| format!("({r}, {s})"))
            .collect();
        out.push_str(&format!(
            "  mass matrix symmetric: NO, differs at {}\n",
            abbreviated(&pairs)
        ));
    }
    let positive = |v: &[f64]| v.iter().all(|&x| x > 0.0);
    for (name, values) in [
        ("mechanical", &checks.mechanical_eigenvalues),
        ("electrical", &checks.electrical_eigenvalues),
    ] {
        if !values.is_empty() {
            let verdict = if positive(values) {
                "positive definite"
            } else {
                "NOT positive definite"
            };
            out.push_str(&format!(
                "  {name} block eigenvalues: {} ({verdict})\n",
                list(values)
            ));
        }
    }
    if !checks.first_order_coordinates.is_empty() {
        out.push_str(&format!(
            "  first-order coordinates (no inertia): {}\n",
            abbreviated(&checks.first_order_coordinates)
        ));
        if !checks.algebraic_coordinates.is_empty() {
            out.push_str(&format!(
                "    algebraic (rate in no equation): {}\n",
                abbreviated(&checks.algebraic_coordinates)
            ));
        }
    }
    if let Some(ratio) = checks.first_order_block {
        out.push_str(&format!(
            "  first-order block dF/d(rate): nonsingular (smallest/largest singular value {ratio:.3e})\n"
        ));
    }
    if let Some(ratio) = checks.index_one {
        out.push_str(&format!(
            "  index 1 at the initial state: yes ([dF/dy' differential | dF/dy algebraic] nonsingular, smallest/largest singular value {ratio:.3e})\n"
        ));
    }
    let frozen = system.frozen();
    if !frozen.switches.is_empty() {
        out.push_str(&format!(
            "  switches (the solver stops where each changes sign): {}\n",
            frozen.switches.len()
        ));
        for (k, switch) in frozen.switches.iter().enumerate() {
            let kind = if switch.time_affine.is_some() {
                "time event"
            } else if switch.resets.is_empty() {
                "state event"
            } else {
                "state event with reset"
            };
            out.push_str(&format!("    {}. {} ({kind})\n", k + 1, switch.name));
        }
    }
    if let Some(note) = &checks.audit_note {
        out.push_str(&format!("  energy audit: none: {note}\n"));
    }
    // The build-time check: √(eig(K, M))/2π of the mechanical and modal coordinates, with M
    // the mass matrix and K = ∂²V/∂q∂q of the potential energy alone, at the initial state. A
    // zero is a direction V does not restore, not a vibration, so it is counted apart.
    const UNDAMPED: &str = "undamped mechanical frequencies at the initial state [Hz]";
    if !checks.natural_frequencies_hz.is_empty() {
        // ω² within round-off (10⁻¹⁰ of the largest) of zero is a zero.
        let largest = checks
            .natural_frequencies_hz
            .iter()
            .fold(0.0_f64, |m, &f| m.max(f));
        let (zero, vibrating): (Vec<f64>, Vec<f64>) = checks
            .natural_frequencies_hz
            .iter()
            .partition(|&&f| f <= 1e-5 * largest);
        if vibrating.is_empty() {
            out.push_str(&format!("  {UNDAMPED}: none\n"));
        } else {
            out.push_str(&format!("  {UNDAMPED}: {}\n", list(&vibrating)));
        }
        out.push_str(
            "    (√(eig(K, M))/2π with M the mass matrix and K = ∂²V/∂q∂q of the potential energy \
             only: no damping, electrical coupling, magnetic or applied forces; `lmc modes` \
             gives the modes of the whole linearisation)\n",
        );
        if !zero.is_empty() {
            out.push_str(&format!(
                "    zero-stiffness directions: {} (the potential does not restore them: a \
                 rigid-body or cyclic coordinate, or one held only by magnetic or applied \
                 forces; not a vibration at 0 Hz)\n",
                zero.len()
            ));
        }
    } else if let Some(note) = &checks.natural_frequencies_note {
        out.push_str(&format!("  {UNDAMPED}: {note}\n"));
    }
    // Simplified for reading and broken into lines; continuation lines start with the operator.
    let show = |label: &str, e: Option<model_dsl::expr::ExprId>| {
        let prefix = format!("  {label} = ");
        let text = e.map_or_else(
            || "-".to_owned(),
            |e| expr_text(system, e, prefix.chars().count(), 6),
        );
        format!("{prefix}{text}\n")
    };
    out.push_str(&show("energy E", checks.energy));
    out.push_str(&show("power dE/dt", checks.power));
    out
}

/// The JSON printed by `lmc residual`.
#[derive(serde::Serialize)]
struct ResidualJson {
    states: Vec<String>,
    residual: Vec<f64>,
    #[serde(rename = "dF_dy")]
    df_dy: Vec<Vec<f64>>,
    #[serde(rename = "dF_dyp")]
    df_dyp: Vec<Vec<f64>>,
}

fn residual(args: &ResidualArgs) -> Result<()> {
    let source = find(&args.model)?;
    let mut model = instantiate(&source, args.model.modes)?;
    let n = model.info().n_states();
    let states: Vec<String> = model.info().state_names().map(str::to_owned).collect();
    let y = parse_vector("--y", &args.y, &states)?;
    let yp = parse_vector("--yp", &args.yp, &states)?;
    for assignment in &args.set {
        set_param(model.as_mut(), assignment)?;
    }
    let mut f = vec![0.0; n];
    // A switched model is evaluated on the branches that the given point lies on, as the
    // solver would after locating them (the true residual there, not a frozen branch).
    models::analyses::settle_modes(model.as_ref(), args.t, &y, &yp);
    model.residual(args.t, &y, &yp, &mut f);
    let Some(jacobian) = model.jacobian() else {
        bail!("the model does not provide its Jacobians");
    };
    let pattern = jacobian.pattern();
    let (mut dfdy, mut dfdyp) = (vec![0.0; pattern.nnz()], vec![0.0; pattern.nnz()]);
    jacobian.parts(args.t, &y, &yp, &mut dfdy, &mut dfdyp);
    // Dense rows for the JSON, zeros outside the pattern.
    let rows = |values: &[f64]| -> Vec<Vec<f64>> {
        let mut dense = vec![vec![0.0; n]; n];
        for ((i, j), &v) in pattern.entries().zip(values) {
            dense[i][j] = v;
        }
        dense
    };
    let json = ResidualJson {
        states,
        residual: f,
        df_dy: rows(&dfdy),
        df_dyp: rows(&dfdyp),
    };
    out!("{}", serde_json::to_string_pretty(&json)?)
}

/// Parses `v1,v2,…` with exactly one value per state.
fn parse_vector(flag: &str, text: &str, states: &[String]) -> Result<Vec<f64>> {
    let values: Vec<f64> = if text.trim().is_empty() {
        Vec::new()
    } else {
        text.split(',')
            .map(|v| {
                v.trim()
                    .parse::<f64>()
                    .with_context(|| format!("{flag}: `{}` is not a number", v.trim()))
            })
            .collect::<Result<_>>()?
    };
    if values.len() != states.len() {
        bail!(
            "{flag} needs {} values (states: {}), got {}",
            states.len(),
            states.join(", "),
            values.len()
        );
    }
    Ok(values)
}

/// Applies `name=value` to the model's parameter of that name.
fn set_param(model: &mut dyn DaeModel, assignment: &str) -> Result<()> {
    let Some((name, value)) = assignment.split_once('=') else {
        bail!("--set needs NAME=VALUE, got `{assignment}`");
    };
    let (name, value) = (name.trim(), value.trim());
    let value: f64 = value
        .parse()
        .with_context(|| format!("--set {name}: `{value}` is not a number"))?;
    let Some(idx) = model.info().param_index(name) else {
        let names: Vec<&str> = model.info().param_names().collect();
        bail!(
            "unknown parameter `{name}`; parameters: {}",
            names.join(", ")
        );
    };
    model.set_param(idx, value);
    Ok(())
}

fn states(args: &StatesArgs) -> Result<()> {
    let source = find(&args.model)?;
    let model = instantiate(&source, args.model.modes)?;
    let n = model.info().n_states();
    let (mut y0, mut yp0) = (vec![0.0; n], vec![0.0; n]);
    model.initial_state(0.0, &mut y0, &mut yp0);
    let states = &model.info().states;
    let width = states
        .iter()
        .map(|s| s.name.chars().count())
        .max()
        .unwrap_or(0);
    let units: Vec<String> = states.iter().map(|s| format!("[{}]", s.unit)).collect();
    let unit_width = units.iter().map(|u| u.chars().count()).max().unwrap_or(0);
    let mut text = String::new();
    for (i, (state, unit)) in states.iter().zip(&units).enumerate() {
        let kind = match state.kind {
            StateKind::Differential => "differential",
            StateKind::Algebraic => "algebraic",
        };
        text.push_str(&format!(
            "{i:>3}  {:width$}  {unit:unit_width$}  {kind:12}  y0 = {}\n",
            state.name, y0[i]
        ));
    }
    models::cli::print_out(&text)
}
