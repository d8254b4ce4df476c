//! The command-line edge of `lmc steady`, `lmc linearize` and `lmc modes`: their arguments,
//! text and JSON, on top of [`crate::analyses`] (which chooses the point and names the
//! failures) and `runtime::analysis` (the numerics).

use std::fmt::Write as _;

use anyhow::bail;
use clap::Args;
use faer::c64;
use runtime::analysis::{self, Linearization, ModeOptions, Modes};
use runtime::{ModelInfo, StateKind};
use serde::{Serialize, Serializer};

use super::{CheckOverrides, ResolveModel, ResolvedModel, Tolerances, parse_set, print_out};
use crate::analyses::{self, OperatingPoint, Point, PointKind};
use crate::run::{self, RunSettings};

/// Up to how many states `lmc linearize` prints E and A.
pub const PRINT_MATRICES_UP_TO: usize = 12;

/// The dominant states shown per mode.
const DOMINANT_STATES: usize = 4;

/// The model, its variant and parameter overrides: what every analysis starts from.
#[derive(Args, Clone, Debug, PartialEq)]
pub struct AnalysisModel {
    /// A built-in model name (see `lmc list`) or the path of a `.lm` file.
    pub model: String,
    /// The number of assumed modes of every field (a model variant).
    #[arg(long, value_name = "N")]
    pub modes: Option<usize>,
    /// Overrides a parameter, e.g. `--set R=20`; may be repeated.
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_set)]
    pub sets: Vec<(String, f64)>,
}

/// The starting point and rates of a steady state.
#[derive(Args, Clone, Debug, PartialEq)]
pub struct SteadyPointArgs {
    /// The guess of a state's value, e.g. `--guess theta=0.5` (repeatable; the others start at
    /// the model's initial state).
    #[arg(long = "guess", value_name = "NAME=VALUE", value_parser = parse_set, allow_hyphen_values = true)]
    pub guess: Vec<(String, f64)>,
    /// A constant rate of a coordinate, e.g. `--speed theta=100`: y′(theta) = 100 and its
    /// velocity der(theta) = 100 at rate 0 (repeatable; `--speed NAME=0` holds a coordinate
    /// whose rate would otherwise be solved for).
    #[arg(long = "speed", value_name = "NAME=VALUE", value_parser = parse_set, allow_hyphen_values = true)]
    pub speed: Vec<(String, f64)>,
}

/// `lmc steady`: an operating point.
#[derive(Args, Clone, Debug, PartialEq)]
#[command(
    after_help = "Rates: zero, except `--speed` coordinates and the states whose value no \
    equation depends on and whose rate is in one equation only (the supplied work W_supplied, a \
    driven charge's current, a cyclic coordinate's speed): their rate is solved for and their \
    value keeps the guess.\n\nExamples:\n  lmc steady dc_motor_arm\n  lmc steady pi_motor --json\n  \
    lmc steady dc_motor_arm --set U=3 --guess theta=0.2\n  lmc steady pi_motor --speed theta=100"
)]
pub struct SteadyArgs {
    #[command(flatten)]
    pub model: AnalysisModel,
    #[command(flatten)]
    pub point: SteadyPointArgs,
    /// The time of the steady state (time-dependent sources are frozen at their value then).
    #[arg(
        long,
        value_name = "T",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    pub t: f64,
    /// Print JSON: {"model", "t", "states": {NAME: {"value", "unit", "rate"}}, "solved_rates",
    /// "undetermined", "iterations", "residual_norm", "worst_equation"}.
    #[arg(long)]
    pub json: bool,
}

/// Where `linearize` and `modes` linearise.
#[derive(Args, Clone, Debug, PartialEq)]
pub struct PointArgs {
    /// At the model's initial state with all rates zero, at t = 0 (the default).
    #[arg(long, conflicts_with_all = ["steady", "t"])]
    pub at_rest: bool,
    /// At the steady state of `lmc steady` (at t = 0, with --guess and --speed).
    #[arg(long, conflicts_with = "t")]
    pub steady: bool,
    /// At (T, y(T), y′(T)) of a simulation from the initial state to T > 0 (as `lmc simulate
    /// --t-end T`, with --rtol and --atol).
    #[arg(long, value_name = "T", allow_hyphen_values = true)]
    pub t: Option<f64>,
    #[command(flatten)]
    pub steady_point: SteadyPointArgs,
    #[command(flatten)]
    pub tolerances: Tolerances,
}

/// `lmc linearize`: the descriptor system E ẋ = A x at a point.
#[derive(Args, Clone, Debug, PartialEq)]
#[command(
    after_help = "E = ∂F/∂y′ and A = −∂F/∂y, exact (from the model's analytic Jacobian), \
    rows the equations and columns the states in the order of `lmc states`.\n\nExamples:\n  \
    lmc linearize rlc\n  lmc linearize rlc --json\n  lmc linearize dc_motor_arm --steady\n  \
    lmc linearize frms --modes 2 --t 0.5 --json"
)]
pub struct LinearizeArgs {
    #[command(flatten)]
    pub model: AnalysisModel,
    #[command(flatten)]
    pub point: PointArgs,
    /// The inputs u of B and D, by name, comma-separated (default: all the model declares).
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    pub inputs: Vec<String>,
    /// The outputs z of C and D, by name, comma-separated (default: all).
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    pub outputs: Vec<String>,
    /// Print JSON: {"model", "states": [{"name", "unit", "kind"}], "equations", "inputs" and
    /// "outputs" ([{"name", "unit"}]), "E", "A", "B", "C", "D", "point": {"kind", "t", "y",
    /// "yp", "residual"}}, matrices as rows (E, A, B: one per equation; C, D: one per output).
    #[arg(long)]
    pub json: bool,
}

/// `lmc bode`: the frequency response from one input to one output.
#[derive(Args, Clone, Debug, PartialEq)]
#[command(
    after_help = "H(jω) = C (jωE − A)⁻¹ B + D of the linearisation (as `lmc linearize`, at     rest by default), from the declared input to the output, at --points frequencies evenly     spaced in log f. Writes CSV (frequency_hz, magnitude, magnitude_db, phase_deg, real, imag;     the magnitude in output unit per input unit, the phase unwrapped) and, with --plot, an SVG     Bode plot with logarithmic frequency axis. Without --from/--to the band spans a decade     below the slowest to a decade above the fastest eigenvalue.

Examples:
      lmc bode rlc --input u_s --output i --out rlc_bode.csv --plot rlc_bode.svg
      lmc bode dc_motor_arm --steady --input u_a --output speed --from 0.1 --to 1000"
)]
pub struct BodeArgs {
    #[command(flatten)]
    pub model: AnalysisModel,
    #[command(flatten)]
    pub point: PointArgs,
    /// The input (an `input` of the model file).
    #[arg(long, value_name = "NAME")]
    pub input: String,
    /// The output.
    #[arg(long, value_name = "NAME")]
    pub output: String,
    /// The lowest frequency, Hz.
    #[arg(long, value_name = "HZ")]
    pub from: Option<f64>,
    /// The highest frequency, Hz.
    #[arg(long, value_name = "HZ")]
    pub to: Option<f64>,
    /// The number of frequencies (at least 2).
    #[arg(long, value_name = "N", default_value_t = 200)]
    pub points: usize,
    /// Where to write the CSV (default, or `-`: standard output, with the summary on standard
    /// error).
    #[arg(long, value_name = "FILE")]
    pub out: Option<std::path::PathBuf>,
    /// Where to write the Bode plot (SVG).
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<std::path::PathBuf>,
}

/// `lmc modes`: the modes of that linearisation.
#[derive(Args, Clone, Debug, PartialEq)]
#[command(
    after_help = "The finite eigenvalues λ of A v = λ E v: oscillatory pairs σ ± iω with \
    natural frequency |λ|/2π, damping ratio −σ/|λ| and damped frequency ω/2π; real modes with \
    time constant 1/|λ|; zero modes (rigid-body motion, cyclic coordinates, accumulated \
    quantities); infinite eigenvalues (one per algebraic state) are counted and dropped. Mode \
    shapes are eigenvectors scaled so that their largest component is 1; the dominant states \
    leave out velocities der(X) (λ times X's component) and W_supplied.\n\nExamples:\n  \
    lmc modes rlc\n  lmc modes frms --modes 3 --count 3\n  lmc modes dc_motor_arm --steady --json"
)]
pub struct ModesArgs {
    #[command(flatten)]
    pub model: AnalysisModel,
    #[command(flatten)]
    pub point: PointArgs,
    /// List only the K lowest oscillatory modes and the K slowest real modes.
    #[arg(long, value_name = "K")]
    pub count: Option<usize>,
    /// Print JSON: {"model", "point", "frequencies_hz" (ascending), "damping_ratios",
    /// "damped_frequencies_hz", "eigenvalues" ([re, im]), "shapes" ({NAME: [re, im]} per
    /// mode), "real_modes", "zero_modes", "infinite", "oscillatory_total", "real_total"}.
    #[arg(long)]
    pub json: bool,
}

/// Resolves the model, checks and applies `--set`.
fn resolve(
    args: &AnalysisModel,
    resolve_model: &ResolveModel<'_>,
    check_overrides: &CheckOverrides<'_>,
) -> anyhow::Result<ResolvedModel> {
    let mut resolved = resolve_model(&args.model, args.modes)?;
    super::note_interpreted(&resolved.name, resolved.interpreted);
    super::check_sets(&resolved, &args.sets, check_overrides)?;
    run::apply_sets(resolved.model.as_mut(), &resolved.name, &args.sets)?;
    Ok(resolved)
}

/// A number with ten significant digits, without trailing zeros (`0`, `1.5`, `3.1e-7`).
pub fn num(x: f64) -> String {
    if x == 0.0 {
        return "0".to_owned();
    }
    if !x.is_finite() {
        return format!("{x}");
    }
    let exponent = x.abs().log10().floor();
    if (-4.0..7.0).contains(&exponent) {
        let decimals = (9.0 - exponent).clamp(0.0, 15.0) as usize;
        let text = format!("{x:.decimals$}");
        if text.contains('.') {
            text.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            text
        }
    } else {
        let text = format!("{x:.9e}");
        let (mantissa, exp) = text.split_once('e').unwrap_or((&text, "0"));
        let mantissa = if mantissa.contains('.') {
            mantissa.trim_end_matches('0').trim_end_matches('.')
        } else {
            mantissa
        };
        format!("{mantissa}e{exp}")
    }
}

/// Name–value pairs serialised as a JSON object in their given order.
struct Ordered<V>(Vec<(String, V)>);

impl<V: Serialize> Serialize for Ordered<V> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_map(self.0.iter().map(|(k, v)| (k, v)))
    }
}

/// Columns padded to their widest entry, two spaces apart.
fn table(rows: &[Vec<String>]) -> String {
    let columns = rows.iter().map(Vec::len).max().unwrap_or(0);
    let widths: Vec<usize> = (0..columns)
        .map(|c| {
            rows.iter()
                .filter_map(|r| r.get(c))
                .map(|s| s.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = String::new();
    for row in rows {
        let mut line = String::from(" ");
        for (c, cell) in row.iter().enumerate() {
            let pad = widths[c] - cell.chars().count();
            line.push_str("  ");
            line.push_str(cell);
            line.push_str(&" ".repeat(pad));
        }
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

fn kind_name(kind: StateKind) -> &'static str {
    match kind {
        StateKind::Differential => "differential",
        StateKind::Algebraic => "algebraic",
    }
}

/// Runs `lmc steady`.
pub fn run_steady(
    args: &SteadyArgs,
    resolve_model: &ResolveModel<'_>,
    check_overrides: &CheckOverrides<'_>,
) -> anyhow::Result<()> {
    let resolved = resolve(&args.model, resolve_model, check_overrides)?;
    let model = resolved.model.as_ref();
    let point = analyses::steady(model, args.t, &args.point.guess, &args.point.speed)?;
    let info = model.info();
    if args.json {
        return print_out(&format!(
            "{}\n",
            serde_json::to_string_pretty(&steady_json(&resolved.name, info, &point))?
        ));
    }
    print_out(&steady_text(&resolved.name, info, &point))
}

/// One state of `lmc steady --json`.
#[derive(Serialize)]
struct SteadyStateJson<'a> {
    value: f64,
    unit: &'a str,
    rate: f64,
}

/// The JSON of `lmc steady`.
#[derive(Serialize)]
struct SteadyJson<'a> {
    model: &'a str,
    t: f64,
    states: Ordered<SteadyStateJson<'a>>,
    solved_rates: Vec<&'a str>,
    undetermined: &'a [String],
    iterations: usize,
    residual_norm: f64,
    worst_equation: &'a str,
}

fn steady_json<'a>(
    name: &'a str,
    info: &'a ModelInfo,
    point: &'a OperatingPoint,
) -> SteadyJson<'a> {
    SteadyJson {
        model: name,
        t: point.t,
        states: Ordered(
            info.states
                .iter()
                .enumerate()
                .map(|(i, s)| {
                    (
                        s.name.clone(),
                        SteadyStateJson {
                            value: point.y[i],
                            unit: &s.unit,
                            rate: point.yp[i],
                        },
                    )
                })
                .collect(),
        ),
        solved_rates: point
            .solved_rates
            .iter()
            .map(|&k| info.state_name(k))
            .collect(),
        undetermined: &point.undetermined,
        iterations: point.iterations,
        residual_norm: point.residual_norm,
        worst_equation: info.equation_name(point.worst_equation),
    }
}

fn steady_text(name: &str, info: &ModelInfo, point: &OperatingPoint) -> String {
    let mut text = format!(
        "steady state of `{name}` at t = {} s: {} iteration{}, max |F| = {:.3e} (in `{}`)\n",
        num(point.t),
        point.iterations,
        if point.iterations == 1 { "" } else { "s" },
        point.residual_norm,
        info.equation_name(point.worst_equation)
    );
    let mut rows = vec![vec![
        "state".to_owned(),
        "value".to_owned(),
        "unit".to_owned(),
        "rate".to_owned(),
    ]];
    for (i, s) in info.states.iter().enumerate() {
        let mut rate = num(point.yp[i]);
        if point.solved_rates.contains(&i) {
            rate.push_str("  (solved for)");
        }
        rows.push(vec![s.name.clone(), num(point.y[i]), s.unit.clone(), rate]);
    }
    text.push_str(&table(&rows));
    if !point.solved_rates.is_empty() {
        let names: Vec<&str> = point
            .solved_rates
            .iter()
            .map(|&k| info.state_name(k))
            .collect();
        let _ = writeln!(
            text,
            "solved for their rates (no equation depends on their values, which keep the guess): {}",
            names.join(", ")
        );
    }
    if !point.undetermined.is_empty() {
        let _ = writeln!(
            text,
            "undetermined (the equations do not fix them here; they keep the guess): {}",
            point.undetermined.join(", ")
        );
    }
    text
}

/// The point of `linearize` and `modes`.
fn choose_point(resolved: &mut ResolvedModel, args: &PointArgs) -> anyhow::Result<Point> {
    let steady_options =
        !(args.steady_point.guess.is_empty() && args.steady_point.speed.is_empty());
    if steady_options && !args.steady {
        bail!("--guess and --speed choose a steady state: they need --steady");
    }
    if let Some(t) = args.t {
        if !(t.is_finite() && t > 0.0) {
            bail!(
                "--t {t}: the time of the simulation to linearise at must be positive and finite \
                 (--at-rest linearises at the initial state)"
            );
        }
        let settings = RunSettings {
            model_name: resolved.name.clone(),
            t_end: t,
            rtol: args.tolerances.rtol,
            atol: args.tolerances.atol_all(),
            atol_states: args.tolerances.atol_states(),
            ..RunSettings::default()
        };
        return Ok(Point::simulated(resolved.model.as_mut(), &settings)?);
    }
    let model = resolved.model.as_ref();
    if args.steady {
        return Ok(Point::steady(
            model,
            0.0,
            &args.steady_point.guess,
            &args.steady_point.speed,
        )?);
    }
    Ok(Point::at_rest(model)?)
}

fn point_description(point: &Point) -> String {
    match &point.kind {
        PointKind::AtRest => format!(
            "at rest (the initial state with all rates zero, t = {} s)",
            num(point.t)
        ),
        PointKind::Steady(_) => format!("at the steady state of t = {} s", num(point.t)),
        PointKind::Simulation => format!(
            "at t = {} s of a simulation from the initial state",
            num(point.t)
        ),
    }
}

/// The point of a linearisation in the JSON.
#[derive(Serialize)]
struct PointJson<'a> {
    kind: &'static str,
    t: f64,
    y: &'a [f64],
    yp: &'a [f64],
    residual: &'a [f64],
}

fn point_json<'a>(point: &'a Point, lin: &'a Linearization) -> PointJson<'a> {
    PointJson {
        kind: point.kind.name(),
        t: point.t,
        y: &point.y,
        yp: &point.yp,
        residual: &lin.residual,
    }
}

/// One state in the JSON of `lmc linearize`.
#[derive(Serialize)]
struct StateJson<'a> {
    name: &'a str,
    unit: &'a str,
    kind: &'static str,
}

/// The JSON of `lmc linearize`: inputs and outputs (B, C, D) are for later, as further keys.
#[derive(Serialize)]
struct LinearizeJson<'a> {
    model: &'a str,
    states: Vec<StateJson<'a>>,
    equations: &'a [String],
    #[serde(rename = "E")]
    e: Vec<Vec<f64>>,
    #[serde(rename = "A")]
    a: Vec<Vec<f64>>,
    inputs: Vec<NamedUnit<'a>>,
    outputs: Vec<NamedUnit<'a>>,
    #[serde(rename = "B")]
    b: Vec<Vec<f64>>,
    #[serde(rename = "C")]
    c: Vec<Vec<f64>>,
    #[serde(rename = "D")]
    d: Vec<Vec<f64>>,
    point: PointJson<'a>,
}

/// An input or output in the JSON of `lmc linearize`.
#[derive(Serialize)]
struct NamedUnit<'a> {
    name: &'a str,
    unit: &'a str,
}

/// The largest |Fᵢ| and its equation.
fn worst(residual: &[f64]) -> (f64, usize) {
    residual.iter().enumerate().fold(
        (0.0, 0),
        |(m, k), (i, v)| if v.abs() > m { (v.abs(), i) } else { (m, k) },
    )
}

/// A note on a point that is not an equilibrium.
fn residual_note(info: &ModelInfo, lin: &Linearization) -> String {
    let (norm, eq) = worst(&lin.residual);
    if norm == 0.0 {
        "F = 0 at the point\n".to_owned()
    } else {
        format!(
            "max |F| at the point = {norm:.3e} (in `{}`){}\n",
            info.equation_name(eq),
            if norm > 1e-9 {
                ": not an equilibrium; E ẋ = A x describes small deviations from it and leaves \
                 that residual out (a constant forcing)"
            } else {
                ""
            }
        )
    }
}

/// Runs `lmc linearize`.
pub fn run_linearize(
    args: &LinearizeArgs,
    resolve_model: &ResolveModel<'_>,
    check_overrides: &CheckOverrides<'_>,
) -> anyhow::Result<()> {
    let mut resolved = resolve(&args.model, resolve_model, check_overrides)?;
    let point = choose_point(&mut resolved, &args.point)?;
    let model = resolved.model.as_ref();
    let lin = analyses::linearize_at(model, &point)?;
    let info = model.info();
    let selection =
        analyses::select_io(info, &args.inputs, &args.outputs, ("--inputs", "--outputs"))?;
    let analyses::SelectedIo { b, c, d } = analyses::selected_io(&lin, &selection, &resolved.name)?;
    let input_names: Vec<&str> = selection
        .inputs
        .iter()
        .map(|&k| info.inputs[k].name.as_str())
        .collect();
    let output_names: Vec<&str> = selection
        .outputs
        .iter()
        .map(|&k| info.outputs[k].name.as_str())
        .collect();
    if args.json {
        let value = LinearizeJson {
            model: &resolved.name,
            states: info
                .states
                .iter()
                .map(|s| StateJson {
                    name: &s.name,
                    unit: &s.unit,
                    kind: kind_name(s.kind),
                })
                .collect(),
            equations: &info.equations,
            e: analyses::rows(&lin.e),
            a: analyses::rows(&lin.a),
            inputs: selection
                .inputs
                .iter()
                .map(|&k| NamedUnit {
                    name: &info.inputs[k].name,
                    unit: &info.inputs[k].unit,
                })
                .collect(),
            outputs: selection
                .outputs
                .iter()
                .map(|&k| NamedUnit {
                    name: &info.outputs[k].name,
                    unit: &info.outputs[k].unit,
                })
                .collect(),
            b: analyses::rows(&b),
            c: analyses::rows(&c),
            d: analyses::rows(&d),
            point: point_json(&point, &lin),
        };
        return print_out(&format!("{}\n", serde_json::to_string_pretty(&value)?));
    }
    let n = lin.n();
    let algebraic = info
        .states
        .iter()
        .filter(|s| s.kind == StateKind::Algebraic)
        .count();
    let nonzeros = |m: &faer::Mat<f64>| {
        (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .filter(|&(i, j)| m[(i, j)] != 0.0)
            .count()
    };
    let mut text = format!(
        "linearisation of `{}` {}\n  E ẋ = A x + B u, z = C x + D u, E = ∂F/∂y′, A = −∂F/∂y, \
         B = −∂F/∂u: {n} states ({} differential, {algebraic} algebraic), {n} equations, {} \
         inputs u ({}), {} outputs z; nonzeros: E {}, A {}\n  {}",
        resolved.name,
        point_description(&point),
        n - algebraic,
        input_names.len(),
        if input_names.is_empty() {
            "none declared".to_owned()
        } else {
            input_names.join(", ")
        },
        output_names.len(),
        nonzeros(&lin.e),
        nonzeros(&lin.a),
        residual_note(info, &lin)
    );
    let mut rows = vec![vec![
        "column".to_owned(),
        "state".to_owned(),
        "unit".to_owned(),
        "kind".to_owned(),
        "y".to_owned(),
        "y′".to_owned(),
    ]];
    for (i, s) in info.states.iter().enumerate() {
        rows.push(vec![
            i.to_string(),
            s.name.clone(),
            s.unit.clone(),
            kind_name(s.kind).to_owned(),
            num(point.y[i]),
            num(point.yp[i]),
        ]);
    }
    text.push_str(&table(&rows));
    let mut rows = vec![vec!["row".to_owned(), "equation".to_owned()]];
    for (i, e) in info.equations.iter().enumerate() {
        rows.push(vec![i.to_string(), e.clone()]);
    }
    text.push_str(&table(&rows));
    if n <= PRINT_MATRICES_UP_TO {
        for (label, m) in [("E", &lin.e), ("A", &lin.a)] {
            let _ = writeln!(text, "{label} =");
            let mut rows = vec![
                std::iter::once(String::new())
                    .chain(info.state_names().map(str::to_owned))
                    .collect::<Vec<_>>(),
            ];
            for i in 0..n {
                rows.push(
                    std::iter::once(i.to_string())
                        .chain((0..n).map(|j| num(m[(i, j)])))
                        .collect(),
                );
            }
            text.push_str(&table(&rows));
        }
        let states: Vec<&str> = info.state_names().collect();
        let rows_of = |i: usize| i.to_string();
        for (label, m, row_names, col_names) in [
            ("B", &b, None, &input_names),
            ("C", &c, Some(&output_names), &states),
            ("D", &d, Some(&output_names), &input_names),
        ] {
            if m.nrows() == 0 || m.ncols() == 0 {
                continue;
            }
            let _ = writeln!(text, "{label} =");
            let mut rows = vec![
                std::iter::once(String::new())
                    .chain(col_names.iter().map(|&s| s.to_owned()))
                    .collect::<Vec<_>>(),
            ];
            for i in 0..m.nrows() {
                let name = row_names.map_or_else(|| rows_of(i), |names| names[i].to_owned());
                rows.push(
                    std::iter::once(name)
                        .chain((0..m.ncols()).map(|j| num(m[(i, j)])))
                        .collect(),
                );
            }
            text.push_str(&table(&rows));
        }
    } else {
        let _ = writeln!(
            text,
            "(E, A, B, C and D are not printed for more than {PRINT_MATRICES_UP_TO} states; --json prints them)"
        );
    }
    print_out(&text)
}

/// The dominant states of a shape as `name 1.00∠0°` (phases when complex).
fn dominant_text(info: &ModelInfo, shape: &[c64], counted: &[bool]) -> String {
    let magnitudes: Vec<f64> = shape.iter().map(|c| c.norm()).collect();
    let complex = shape.iter().any(|c| c.im != 0.0);
    analyses::dominant(&magnitudes, counted, DOMINANT_STATES)
        .iter()
        .map(|&(i, m)| {
            if complex {
                let phase = shape[i].im.atan2(shape[i].re).to_degrees();
                format!("{} {m:.2}∠{phase:.0}°", info.state_name(i))
            } else {
                format!("{} {:+.2}", info.state_name(i), shape[i].re.signum() * m)
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn real_shape(v: &[f64]) -> Vec<c64> {
    v.iter().map(|&x| c64::new(x, 0.0)).collect()
}

const ZERO_MODE_SENTENCE: &str = "λ = 0: a motion that the linearisation neither restores nor \
    damps, not a vibration at 0 Hz: a rigid-body motion, a cyclic coordinate (no force depends \
    on its position) or an accumulated quantity (W_supplied, a charge); its shape is the \
    direction";

/// Runs `lmc modes`.
pub fn run_modes(
    args: &ModesArgs,
    resolve_model: &ResolveModel<'_>,
    check_overrides: &CheckOverrides<'_>,
) -> anyhow::Result<()> {
    let mut resolved = resolve(&args.model, resolve_model, check_overrides)?;
    let point = choose_point(&mut resolved, &args.point)?;
    let model = resolved.model.as_ref();
    let lin = analyses::linearize_at(model, &point)?;
    let info = model.info();
    let modes = analysis::modes(&lin, &ModeOptions::default())
        .map_err(|e| anyhow::anyhow!(analyses::named_error(&e, info, &[], false)))?;
    let count = args.count.unwrap_or(usize::MAX);
    if args.json {
        let value = modes_json(&resolved.name, info, &point, &lin, &modes, count);
        return print_out(&format!("{}\n", serde_json::to_string_pretty(&value)?));
    }
    print_out(&modes_text(
        &resolved.name,
        info,
        &point,
        &lin,
        &modes,
        count,
    ))
}

/// A real mode in the JSON of `lmc modes`.
#[derive(Serialize)]
struct RealModeJson {
    eigenvalue: f64,
    time_constant_s: f64,
    stable: bool,
    shape: Ordered<f64>,
}

/// A zero mode in the JSON of `lmc modes`.
#[derive(Serialize)]
struct ZeroModeJson {
    eigenvalue: [f64; 2],
    shape: Ordered<f64>,
}

/// The JSON of `lmc modes`: oscillatory modes as parallel lists, ascending by natural
/// frequency; shapes as {state: [re, im]}, scaled so that the largest component is 1.
#[derive(Serialize)]
struct ModesJson<'a> {
    model: &'a str,
    point: PointJson<'a>,
    frequencies_hz: Vec<f64>,
    damping_ratios: Vec<f64>,
    damped_frequencies_hz: Vec<f64>,
    eigenvalues: Vec<[f64; 2]>,
    shapes: Vec<Ordered<[f64; 2]>>,
    oscillatory_total: usize,
    real_modes: Vec<RealModeJson>,
    real_total: usize,
    zero_modes: Vec<ZeroModeJson>,
    infinite: usize,
}

fn modes_json<'a>(
    name: &'a str,
    info: &ModelInfo,
    point: &'a Point,
    lin: &'a Linearization,
    modes: &Modes,
    count: usize,
) -> ModesJson<'a> {
    let names: Vec<String> = info.state_names().map(str::to_owned).collect();
    let oscillatory = &modes.oscillatory[..modes.oscillatory.len().min(count)];
    let real = &modes.real[..modes.real.len().min(count)];
    let real_shape = |v: &[f64]| Ordered(names.iter().cloned().zip(v.iter().copied()).collect());
    ModesJson {
        model: name,
        point: point_json(point, lin),
        frequencies_hz: oscillatory.iter().map(|m| m.natural_frequency_hz).collect(),
        damping_ratios: oscillatory.iter().map(|m| m.damping_ratio).collect(),
        damped_frequencies_hz: oscillatory.iter().map(|m| m.damped_frequency_hz).collect(),
        eigenvalues: oscillatory
            .iter()
            .map(|m| [m.eigenvalue.re, m.eigenvalue.im])
            .collect(),
        shapes: oscillatory
            .iter()
            .map(|m| {
                Ordered(
                    names
                        .iter()
                        .cloned()
                        .zip(m.shape.iter().map(|c| [c.re, c.im]))
                        .collect(),
                )
            })
            .collect(),
        oscillatory_total: modes.oscillatory.len(),
        real_modes: real
            .iter()
            .map(|m| RealModeJson {
                eigenvalue: m.eigenvalue,
                time_constant_s: m.time_constant,
                stable: m.is_stable(),
                shape: real_shape(&m.shape),
            })
            .collect(),
        real_total: modes.real.len(),
        zero_modes: modes
            .zero
            .iter()
            .map(|m| ZeroModeJson {
                eigenvalue: [m.eigenvalue.re, m.eigenvalue.im],
                shape: real_shape(&m.shape),
            })
            .collect(),
        infinite: modes.infinite,
    }
}

fn modes_text(
    name: &str,
    info: &ModelInfo,
    point: &Point,
    lin: &Linearization,
    modes: &Modes,
    count: usize,
) -> String {
    let counted = analyses::shape_states(info);
    let mut text = format!(
        "modes of `{name}` {}: {} states, {} finite eigenvalues\n  {}",
        point_description(point),
        lin.n(),
        modes.finite(),
        residual_note(info, lin)
    );
    if modes.oscillatory.is_empty() {
        text.push_str("oscillatory modes: none\n");
    } else {
        let shown = modes.oscillatory.len().min(count);
        let _ = writeln!(
            text,
            "oscillatory modes ({}), ascending natural frequency:",
            if shown < modes.oscillatory.len() {
                format!("{shown} lowest of {}", modes.oscillatory.len())
            } else {
                shown.to_string()
            }
        );
        let mut rows = vec![vec![
            "#".to_owned(),
            "f_n [Hz]".to_owned(),
            "damping ζ".to_owned(),
            "f_d [Hz]".to_owned(),
            "dominant states (|v| relative, phase)".to_owned(),
        ]];
        for (k, m) in modes.oscillatory.iter().take(count).enumerate() {
            rows.push(vec![
                (k + 1).to_string(),
                format!("{:.6e}", m.natural_frequency_hz),
                // −0 prints as 0.
                format!("{:.6e}", m.damping_ratio + 0.0),
                format!("{:.6e}", m.damped_frequency_hz),
                dominant_text(info, &m.shape, &counted),
            ]);
        }
        text.push_str(&table(&rows));
        // Round-off leaves an undamped mode's ζ at ±1e-16.
        if modes.oscillatory.iter().any(|m| m.damping_ratio < -1e-9) {
            text.push_str(
                "  a negative damping ratio is a growing oscillation: the point is unstable\n",
            );
        }
    }
    if !modes.real.is_empty() {
        let shown = modes.real.len().min(count);
        let _ = writeln!(
            text,
            "real modes ({}), slowest first: e^(λt), time constant τ = 1/|λ|",
            if shown < modes.real.len() {
                format!("{shown} slowest of {}", modes.real.len())
            } else {
                shown.to_string()
            }
        );
        let mut rows = vec![vec![
            "#".to_owned(),
            "λ [1/s]".to_owned(),
            "τ [s]".to_owned(),
            "".to_owned(),
            "dominant states".to_owned(),
        ]];
        for (k, m) in modes.real.iter().take(count).enumerate() {
            rows.push(vec![
                (k + 1).to_string(),
                format!("{:.6e}", m.eigenvalue),
                format!("{:.6e}", m.time_constant),
                if m.is_stable() {
                    "decays"
                } else {
                    "GROWS (unstable)"
                }
                .to_owned(),
                dominant_text(info, &real_shape(&m.shape), &counted),
            ]);
        }
        text.push_str(&table(&rows));
    }
    if !modes.zero.is_empty() {
        let _ = writeln!(
            text,
            "zero modes ({}): {ZERO_MODE_SENTENCE}:",
            modes.zero.len()
        );
        for (k, m) in modes.zero.iter().enumerate() {
            let _ = writeln!(
                text,
                "    {}  {}",
                k + 1,
                dominant_text(info, &real_shape(&m.shape), &vec![true; info.n_states()])
            );
        }
    }
    let _ = writeln!(
        text,
        "infinite eigenvalues: {} (algebraic states and constraints; dropped)",
        modes.infinite
    );
    text
}

/// `unit` as a factor of a quotient: in parentheses when it is itself a product or quotient.
fn unit_factor(unit: &str) -> String {
    if unit.contains(['/', '*', ' ']) {
        format!("({unit})")
    } else {
        unit.to_owned()
    }
}

/// The unit of |H| from an input in `input` to an output in `output`.
fn transfer_unit(output: &str, input: &str) -> String {
    match (output.is_empty(), input.is_empty()) {
        (true, true) => String::new(),
        (false, true) => output.to_owned(),
        (true, false) => format!("1/{}", unit_factor(input)),
        (false, false) => format!("{}/{}", unit_factor(output), unit_factor(input)),
    }
}

/// Runs `lmc bode`.
pub fn run_bode(
    args: &BodeArgs,
    resolve_model: &ResolveModel<'_>,
    check_overrides: &CheckOverrides<'_>,
) -> anyhow::Result<()> {
    if args.points < 2 {
        bail!(
            "--points {}: a frequency response needs at least 2 frequencies",
            args.points
        );
    }
    for (flag, value) in [("--from", args.from), ("--to", args.to)] {
        if let Some(f) = value
            && !(f.is_finite() && f > 0.0)
        {
            bail!("{flag} {f}: a frequency must be positive and finite (in Hz)");
        }
    }
    if let (Some(from), Some(to)) = (args.from, args.to)
        && from >= to
    {
        bail!("--from {from} --to {to}: the band must go from a lower to a higher frequency");
    }
    if let Some(path) = &args.plot {
        super::check_svg_path(path)?;
    }
    let mut resolved = resolve(&args.model, resolve_model, check_overrides)?;
    // Every output path is checked before the work starts: each one writable, no two the same
    // file, none the model file.
    let mut outputs: Vec<(&str, &std::path::Path)> = Vec::new();
    if let Some(path) = args.out.as_deref().filter(|p| p.as_os_str() != "-") {
        outputs.push(("--out", path));
    }
    if let Some(path) = &args.plot {
        outputs.push(("--plot", path));
    }
    for (_, path) in &outputs {
        crate::report::OutputTarget::of(path)?;
    }
    crate::report::check_outputs(&outputs, &super::inputs(&resolved))?;
    let info = resolved.model.info().clone();
    let selection = analyses::select_io(
        &info,
        std::slice::from_ref(&args.input),
        std::slice::from_ref(&args.output),
        ("--input", "--output"),
    )?;
    let (input, output) = (selection.inputs[0], selection.outputs[0]);
    let point = choose_point(&mut resolved, &args.point)?;
    let model = resolved.model.as_ref();
    let lin = analyses::linearize_at(model, &point)?;
    let (default_from, default_to) = analyses::default_band(&lin);
    let from = args.from.unwrap_or(match args.to {
        Some(to) => default_from.min(to / 1e3),
        None => default_from,
    });
    let to = args.to.unwrap_or(if from < default_to {
        default_to
    } else {
        from * 1e3
    });
    let frequencies = analyses::log_frequencies(from, to, args.points);
    let response = analyses::frequency_response(&lin, input, output, &frequencies, &resolved.name)?;
    let magnitude: Vec<f64> = response.iter().map(|h| h.norm()).collect();
    let magnitude_db: Vec<f64> = magnitude.iter().map(|m| 20.0 * m.log10()).collect();
    let phase = analyses::unwrapped_phase_deg(&response);
    let (in_info, out_info) = (&info.inputs[input], &info.outputs[output]);
    let unit = transfer_unit(&out_info.unit, &in_info.unit);
    let header: Vec<String> = [
        "frequency_hz",
        "magnitude",
        "magnitude_db",
        "phase_deg",
        "real",
        "imag",
    ]
    .map(str::to_owned)
    .to_vec();
    let rows = (0..frequencies.len()).map(|k| {
        vec![
            frequencies[k],
            magnitude[k],
            magnitude_db[k],
            phase[k],
            response[k].re,
            response[k].im,
        ]
    });
    let title = format!(
        "{}: {} → {} ({})",
        resolved.name,
        in_info.name,
        out_info.name,
        point_description(&point)
            .split(" (")
            .next()
            .unwrap_or_default()
    );
    if let Some(path) = &args.plot {
        crate::report::plot_bode(path, &title, &unit, &frequencies, &magnitude_db, &phase)?;
    }
    let peak = (0..magnitude.len())
        .max_by(|&a, &b| magnitude[a].total_cmp(&magnitude[b]))
        .unwrap_or(0);
    let unit_text = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    let at = |k: usize| {
        format!(
            "|H| = {}{unit_text} ({:.2} dB), phase {:.1}° at {} Hz",
            num(magnitude[k]),
            magnitude_db[k],
            phase[k],
            num(frequencies[k])
        )
    };
    let mut summary = format!(
        "frequency response of `{}` from input `{}` [{}] to output `{}` [{}], linearised {}\n  \
         {} frequencies from {} Hz to {} Hz\n  lowest:  {}\n  peak:    {}\n  highest: {}\n",
        resolved.name,
        in_info.name,
        in_info.unit,
        out_info.name,
        out_info.unit,
        point_description(&point),
        frequencies.len(),
        num(from),
        num(to),
        at(0),
        at(peak),
        at(frequencies.len() - 1),
    );
    if let Some(path) = &args.plot {
        let _ = writeln!(summary, "  plot: {}", path.display());
    }
    match &args.out {
        Some(path) if path.as_os_str() != "-" => {
            crate::report::write_csv(path, &header, rows)?;
            let _ = writeln!(summary, "  csv: {}", path.display());
            print_out(&summary)
        }
        _ => {
            eprint!("{summary}");
            crate::report::write_csv(std::path::Path::new("-"), &header, rows)?;
            Ok(())
        }
    }
}
