//! The command-line edge of `lmc fit`: its arguments, the reading of the data and target
//! files (with errors that name the file, line and column), the output checks before the fit,
//! and the report on the terminal or as JSON.
//!
//! The fit itself is [`crate::fit`]; this module holds no numerics.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};
use clap::{Args, ValueEnum};

use super::{CheckOverrides, ResolveModel, RunOptions, check_sets, inputs, note_interpreted, say};
use crate::fit::{self, DataSet, FitSettings, FreeParameter, Target, Weighting};
use crate::report;
use crate::run;

/// `lmc fit`: free parameters of a model fitted to data or to targets of several runs.
#[derive(Args, Clone, Debug, PartialEq)]
#[command(
    allow_hyphen_values = true,
    after_help = "Examples:\n  lmc fit frms --free R,L_s --data measured.csv --columns speed_rpm\n  \
                  lmc fit frms --free R,U_ref --bounds R=1:5,U_ref=100:200 --data measured.csv --json\n  \
                  lmc fit frms --free R,L_s,M,psi_f --target models/data/table2_targets.csv --t-end 0.5 --every 5e-4\n\n\
                  The data CSV has a column `t` (s, increasing, from 0 on) and columns named like states or\n\
                  outputs of the model; each column's residuals are divided by its RMS (--weights none: not\n\
                  scaled). A target file has the columns sets,metric,target,sigma; see docs/fit.md."
)]
pub struct FitArgs {
    /// A built-in model or a model file `FILE.lm`.
    pub model: String,
    /// The parameters to fit, comma-separated; they start from the model's values or `--set`.
    #[arg(long, required = true, value_name = "P,Q", value_delimiter = ',')]
    pub free: Vec<String>,
    /// Bounds of free parameters, `NAME=LO:HI`, comma-separated (the start must lie strictly
    /// inside).
    #[arg(long, value_name = "P=LO:HI,...", value_delimiter = ',')]
    pub bounds: Vec<String>,
    /// The measured data: a CSV with a column `t` and columns named like the model's states or
    /// outputs.
    #[arg(
        long,
        value_name = "FILE.csv",
        required_unless_present = "target",
        conflicts_with = "target"
    )]
    pub data: Option<PathBuf>,
    /// Scalar targets of several runs instead of data: a CSV with the columns
    /// `sets,metric,target,sigma` (see docs/fit.md).
    #[arg(long, value_name = "FILE.csv")]
    pub target: Option<PathBuf>,
    /// The data columns to fit (default: every data column that is a state or output of the
    /// model).
    #[arg(long, value_name = "A,B", value_delimiter = ',')]
    pub columns: Vec<String>,
    /// How each data column's residuals are scaled: by the column's RMS, or not at all.
    #[arg(long, value_enum, default_value_t = WeightsArg::Rms)]
    pub weights: WeightsArg,
    /// The most model evaluations before the fit gives up (a target fit makes one run per
    /// distinct `sets` per evaluation).
    #[arg(long, value_name = "N", default_value_t = 200)]
    pub max_evaluations: usize,
    /// The fit has converged when the relative reduction of the sum of squares, or the
    /// relative step of the parameters, is below this (MINPACK's ftol and xtol). Keep it
    /// above --rtol: the residuals carry the solver's error.
    #[arg(long, value_name = "TOL", default_value_t = 1e-6)]
    pub tolerance: f64,
    #[command(flatten)]
    pub run: RunOptions,
    /// Print the report as JSON on standard output.
    #[arg(long)]
    pub json: bool,
    /// Write the fitted run (of a data fit) as CSV, with its JSON beside it, as `lmc simulate`.
    #[arg(long, value_name = "FILE.csv")]
    pub out: Option<PathBuf>,
}

/// The choices of `--weights`.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum WeightsArg {
    /// Each column's residuals divided by the column's root mean square.
    Rms,
    /// Residuals in the columns' own units.
    None,
}

/// A fit that did not converge: the best point was reported, `lmc` exits with status 1.
#[derive(Debug, thiserror::Error)]
#[error("the fit did not converge ({termination}); the best point found is reported above{note}")]
pub struct NotConverged {
    /// Why the minimiser stopped.
    pub termination: String,
    /// What became of `--out`.
    pub note: String,
}

/// Reads `NAME=LO:HI`.
fn parse_bound(text: &str) -> anyhow::Result<(String, (f64, f64))> {
    let usage = || format!("--bounds `{text}`: expected NAME=LO:HI, e.g. R=1:5");
    let (name, range) = text.split_once('=').with_context(usage)?;
    let (lo, hi) = range.split_once(':').with_context(usage)?;
    let number = |v: &str| -> anyhow::Result<f64> {
        v.trim()
            .parse()
            .with_context(|| format!("--bounds `{text}`: `{}` is not a number", v.trim()))
    };
    Ok((name.trim().to_string(), (number(lo)?, number(hi)?)))
}

/// The free parameters with their bounds; a bound of a parameter that is not free is an error.
fn free_parameters(args: &FitArgs) -> anyhow::Result<Vec<FreeParameter>> {
    let mut bounds: Vec<(String, (f64, f64))> = Vec::new();
    for text in &args.bounds {
        let (name, range) = parse_bound(text)?;
        if !args.free.contains(&name) {
            bail!(
                "--bounds {text}: `{name}` is not a free parameter (--free {})",
                args.free.join(",")
            );
        }
        if bounds.iter().any(|(n, _)| *n == name) {
            bail!("--bounds gives `{name}` twice; give it once");
        }
        bounds.push((name, range));
    }
    Ok(args
        .free
        .iter()
        .map(|name| FreeParameter {
            name: name.trim().to_string(),
            bounds: bounds.iter().find(|(n, _)| n == name).map(|(_, b)| *b),
        })
        .collect())
}

/// Reads the data CSV: `t` and the columns to fit (`wanted`, or every column the model has).
/// Errors name the file, the line and the column.
pub fn read_data(
    path: &Path,
    wanted: &[String],
    model_columns: &[String],
) -> anyhow::Result<DataSet> {
    let shown = path.display();
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_path(path)
        .with_context(|| format!("cannot read the data file `{shown}`"))?;
    let header: Vec<String> = reader
        .headers()
        .with_context(|| format!("`{shown}`: cannot read the header line"))?
        .iter()
        .map(str::to_owned)
        .collect();
    let Some(t_col) = header.iter().position(|h| h == "t") else {
        bail!(
            "`{shown}` has no column `t` (its columns are: {}); the data need their sample times in seconds",
            header.join(", ")
        );
    };
    let names: Vec<String> = if wanted.is_empty() {
        let found: Vec<String> = header
            .iter()
            .filter(|h| *h != "t" && model_columns.contains(h))
            .cloned()
            .collect();
        if found.is_empty() {
            bail!(
                "`{shown}`: none of its columns ({}) is a state or output of the model ({}); name the columns to fit with --columns",
                header.join(", "),
                model_columns.join(", ")
            );
        }
        found
    } else {
        for name in wanted {
            if !header.contains(name) {
                bail!(
                    "--columns {name}: `{shown}` has no column `{name}`; its columns are: {}",
                    header.join(", ")
                );
            }
        }
        wanted.to_vec()
    };
    let indices: Vec<usize> = names
        .iter()
        .map(|n| header.iter().position(|h| h == n).unwrap_or(t_col))
        .collect();
    let mut data = DataSet {
        t: Vec::new(),
        columns: names.iter().map(|n| (n.clone(), Vec::new())).collect(),
    };
    for record in reader.records() {
        let record = record.with_context(|| format!("`{shown}`: cannot read a row"))?;
        let line = record.position().map_or(0, csv::Position::line);
        let value = |index: usize, name: &str| -> anyhow::Result<f64> {
            let text = record.get(index).unwrap_or("");
            let v: f64 = text.parse().with_context(|| {
                format!("`{shown}` line {line}, column `{name}`: `{text}` is not a number")
            })?;
            if !v.is_finite() {
                bail!(
                    "`{shown}` line {line}, column `{name}`: the value is {v}; every value must be finite"
                );
            }
            Ok(v)
        };
        let t = value(t_col, "t")?;
        if t < 0.0 {
            bail!("`{shown}` line {line}: t = {t} is before the start of the run, t = 0");
        }
        if let Some(&before) = data.t.last()
            && t <= before
        {
            bail!(
                "`{shown}` line {line}: t = {t} is not after the time of the row before ({before}); the rows must be sorted by strictly increasing t"
            );
        }
        data.t.push(t);
        for ((_, column), (&index, name)) in data.columns.iter_mut().zip(indices.iter().zip(&names))
        {
            column.push(value(index, name)?);
        }
    }
    if data.t.len() < 2 {
        bail!(
            "`{shown}` has {} data rows; a fit needs at least two",
            data.t.len()
        );
    }
    Ok(data)
}

/// The fields of one row of a target file.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct TargetRow {
    sets: String,
    metric: String,
    target: f64,
    sigma: f64,
}

/// Reads a target file (see docs/fit.md): `sets,metric,target,sigma`, `#` comments.
pub fn read_targets(path: &Path) -> anyhow::Result<Vec<Target>> {
    let shown = path.display();
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_path(path)
        .with_context(|| format!("cannot read the target file `{shown}`"))?;
    let header = reader
        .headers()
        .with_context(|| format!("`{shown}`: cannot read the header line"))?
        .clone();
    let mut targets = Vec::new();
    for record in reader.records() {
        let record = record.with_context(|| format!("`{shown}`: cannot read a row"))?;
        let line = record.position().map_or(0, csv::Position::line);
        let origin = format!("`{shown}` line {line}");
        let row: TargetRow = record
            .deserialize(Some(&header))
            .with_context(|| format!("{origin}: expected the columns sets,metric,target,sigma"))?;
        let mut sets = Vec::new();
        for set in row.sets.split(';').map(str::trim).filter(|s| !s.is_empty()) {
            let parsed =
                super::parse_set(set).map_err(|e| anyhow::anyhow!("{origin}: sets {e}"))?;
            if sets.iter().any(|(n, _): &(String, f64)| *n == parsed.0) {
                bail!("{origin}: sets gives `{}` twice", parsed.0);
            }
            sets.push(parsed);
        }
        let metric = row
            .metric
            .parse()
            .map_err(|e: String| anyhow::anyhow!("{origin}: {e}"))?;
        targets.push(Target {
            origin: format!("line {line}"),
            sets,
            metric_text: row.metric,
            metric,
            value: row.target,
            sigma: row.sigma,
        });
    }
    if targets.is_empty() {
        bail!("`{shown}` holds no target");
    }
    Ok(targets)
}

/// Runs `lmc fit`.
pub fn run_fit(
    args: &FitArgs,
    resolve_model: &ResolveModel<'_>,
    check_overrides: &CheckOverrides<'_>,
) -> anyhow::Result<()> {
    let mut resolved = resolve_model(&args.model, args.run.modes)?;
    let name = resolved.name.clone();
    note_interpreted(&name, resolved.interpreted);
    let settings = FitSettings {
        run: args.run.settings(&name),
        free: free_parameters(args)?,
        weighting: match args.weights {
            WeightsArg::Rms => Weighting::Rms,
            WeightsArg::None => Weighting::None,
        },
        max_evaluations: args.max_evaluations,
        tolerance: args.tolerance,
    };
    check_sets(&resolved, &settings.run.sets, check_overrides)?;
    if args.target.is_some() && args.out.is_some() {
        bail!(
            "--out writes the fitted run of a data fit; a target fit has several runs: run `lmc simulate` with the fitted values"
        );
    }
    if args.target.is_some() && !args.columns.is_empty() {
        bail!("--columns chooses data columns; a target file names its columns in its metrics");
    }
    // Every output path is checked before the fit.
    let json_beside = args.out.as_ref().map(|out| run::json_path_beside(out));
    let mut outputs: Vec<(&str, &Path)> = Vec::new();
    if let Some(out) = &args.out {
        if !report::OutputTarget::of(out)?.is_regular() {
            bail!(
                "--out `{}`: the fitted run must go to a regular file (its JSON goes beside it)",
                out.display()
            );
        }
        outputs.push(("--out", out));
    }
    if let Some(json) = &json_beside {
        outputs.push(("the JSON beside --out", json));
    }
    let mut input_files = inputs(&resolved);
    if let Some(data) = &args.data {
        input_files.push(("the data file", data));
    }
    if let Some(target) = &args.target {
        input_files.push(("the target file", target));
    }
    report::check_outputs(&outputs, &input_files)?;
    for (_, path) in &outputs {
        report::preflight(path)?;
    }
    // Every trial point gets the model file's checks (a derivation, some milliseconds).
    let source = resolved.source.clone();
    let check = |sets: &[(String, f64)]| {
        check_overrides(&source, sets).map_err(|error| super::one_line(&format!("{error:#}")))
    };
    let report = if let Some(target_path) = &args.target {
        let targets = read_targets(target_path)?;
        let runs = fit::target_runs(&targets);
        let mut models = vec![resolved.model];
        for _ in 1..runs.len() {
            models.push(resolve_model(&args.model, args.run.modes)?.model);
        }
        fit::fit_targets(models, &settings, &targets, Some(&check))?
    } else {
        let Some(data_path) = &args.data else {
            bail!("give --data FILE.csv or --target FILE.csv");
        };
        let model_columns = run::column_names(resolved.model.info());
        let data = read_data(data_path, &args.columns, &model_columns)?;
        fit::fit_data(resolved.model.as_mut(), &settings, &data, Some(&check))?
    };
    let mut note = String::new();
    let mut written = Vec::new();
    if let Some(out) = &args.out {
        if report.converged {
            if let Some(run) = &report.fitted_run {
                written.push(out.display().to_string());
                if let Some(json) = run.write_csv(out)? {
                    written.push(json.display().to_string());
                }
            }
        } else {
            let mut removed = false;
            for path in std::iter::once(out.as_path()).chain(json_beside.as_deref()) {
                removed |= super::remove_earlier(path)?;
            }
            note = format!(
                "; --out `{}` was not written{}",
                out.display(),
                if removed {
                    " (an earlier file there was removed)"
                } else {
                    ""
                }
            );
        }
    }
    if args.json {
        super::print_out(&format!("{}\n", report.to_json()))?;
    } else {
        let mut text = report.text();
        for file in &written {
            text.push_str(&format!("wrote {file}\n"));
        }
        say(false, &text)?;
    }
    if super::quiet() || args.json {
        for warning in &report.warnings {
            super::print_err(&format!("warning: {warning}"));
        }
    }
    if !report.converged {
        return Err(NotConverged {
            termination: report.termination.clone(),
            note,
        }
        .into());
    }
    Ok(())
}
