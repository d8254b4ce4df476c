//! Parameter sweeps: the cartesian grid of `--vary` values, run in parallel, measured, journaled
//! and tabulated.
//!
//! This module owns the `--vary` syntax ([`Vary`]), the grid order, the per-case measurement of
//! one chosen output (peak, overshoot, settling time, final value, via
//! [`crate::report::step_metrics`]), the journal that makes a sweep resumable, and the final
//! results table (CSV and JSON).
//! It drives [`crate::run::simulate`] and must not know the command line, how models are
//! resolved, or how progress is displayed (callers pass a callback).
//!
//! **Journal.** `<out>.journal.jsonl` starts with one line naming what its results are valid
//! for (its fingerprint: the arguments, the model's name, the digest of its source text, its
//! parameter values and lmc's version); every finished case, succeeded or failed, is appended as
//! one JSON line and flushed to disk as soon as it completes. A re-run with the same fingerprint
//! reads the journal, skips the cases already there and runs only the rest; a journal written
//! for anything else (other arguments, an edited model) is refused rather than mixed in. A line
//! cut short by a killed process is dropped. While a sweep runs it holds an advisory lock on its
//! journal, so a second sweep on the same `--out` fails at once instead of interleaving. The
//! final CSV and JSON are written atomically once every case is in; results at those paths that
//! this sweep has not finished are an earlier sweep's and are removed when it starts.

use std::fs::{self, File, OpenOptions};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;
use runtime::DaeModel;
use serde::{Deserialize, Serialize};

use crate::report::{self, AtomicFile, ReportError};
use crate::run::{self, RunError, RunSettings};

/// One `--vary` argument: a parameter and the values it takes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Vary {
    /// The parameter's name.
    pub name: String,
    /// Its values, in the given order, distinct and finite.
    pub values: Vec<f64>,
}

/// Why a `--vary` argument could not be read; each message fits on one line.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum VaryError {
    /// No `=` or an empty name.
    #[error("`{0}`: expected `name=v1,v2,...` or `name=start:stop:count`")]
    Syntax(String),
    /// A value is not a finite number.
    #[error("`{arg}`: `{value}` is not a finite number")]
    NotANumber {
        /// The whole argument.
        arg: String,
        /// The offending piece.
        value: String,
    },
    /// The count of a range is not an integer of at least 2.
    #[error("`{arg}`: the count `{count}` of `start:stop:count` must be an integer >= 2")]
    BadCount {
        /// The whole argument.
        arg: String,
        /// The offending count.
        count: String,
    },
    /// A range with the same start and stop.
    #[error("`{0}`: the range is empty (start = stop); give the value as `name=v`")]
    EmptyRange(String),
    /// A value repeats.
    #[error("`{arg}`: the value {value} is listed twice")]
    Duplicate {
        /// The whole argument.
        arg: String,
        /// The repeated value.
        value: f64,
    },
}

fn parse_number(arg: &str, piece: &str) -> Result<f64, VaryError> {
    match piece.trim().parse::<f64>() {
        Ok(value) if value.is_finite() => Ok(value),
        _ => Err(VaryError::NotANumber {
            arg: arg.to_string(),
            value: piece.trim().to_string(),
        }),
    }
}

impl FromStr for Vary {
    type Err = VaryError;

    /// Reads `name=v1,v2,…` (a list) or `name=start:stop:count` (`count` equally spaced values
    /// from start to stop, both included).
    fn from_str(arg: &str) -> Result<Vary, VaryError> {
        let Some((name, spec)) = arg.split_once('=') else {
            return Err(VaryError::Syntax(arg.to_string()));
        };
        let name = name.trim();
        if name.is_empty() || spec.trim().is_empty() {
            return Err(VaryError::Syntax(arg.to_string()));
        }
        let values = if spec.contains(':') {
            let pieces: Vec<&str> = spec.split(':').collect();
            let [start, stop, count] = pieces[..] else {
                return Err(VaryError::Syntax(arg.to_string()));
            };
            let start = parse_number(arg, start)?;
            let stop = parse_number(arg, stop)?;
            let count: usize = match count.trim().parse() {
                Ok(n) if n >= 2 => n,
                _ => {
                    return Err(VaryError::BadCount {
                        arg: arg.to_string(),
                        count: count.trim().to_string(),
                    });
                }
            };
            if start == stop {
                return Err(VaryError::EmptyRange(arg.to_string()));
            }
            // start + (stop − start)·i/(count − 1), with both ends exact.
            (0..count)
                .map(|i| {
                    if i + 1 == count {
                        stop
                    } else {
                        start + (stop - start) * i as f64 / (count - 1) as f64
                    }
                })
                .collect()
        } else {
            spec.split(',')
                .map(|piece| parse_number(arg, piece))
                .collect::<Result<Vec<f64>, _>>()?
        };
        for (i, value) in values.iter().enumerate() {
            if values[..i].contains(value) {
                return Err(VaryError::Duplicate {
                    arg: arg.to_string(),
                    value: *value,
                });
            }
        }
        Ok(Vary {
            name: name.to_string(),
            values,
        })
    }
}

/// What to sweep and what to measure.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepSpec {
    /// The varied parameters; the grid is their cartesian product, the first one outermost.
    pub vary: Vec<Vary>,
    /// The state or output measured; `None` takes the model's first output (or first state).
    pub metric: Option<String>,
    /// The value overshoot and settling are measured against; `None` takes each case's final
    /// value.
    pub target: Option<f64>,
    /// The settling band, relative to |target| (default 0.02).
    pub band: f64,
    /// The settings of every run; the varied values are appended to its `sets`.
    pub settings: RunSettings,
    /// What identifies the model beyond its name, for the journal's fingerprint: `lmc` gives
    /// [`source_digest`] of the model's source text and variant, so that an edited model, or
    /// another file with the same `model` line, never reuses the journal of this one.
    pub model_digest: String,
}

/// The SHA-256 of a model's source text and its mode count, in hex: the
/// [`SweepSpec::model_digest`] `lmc` uses.
pub fn source_digest(source: &str, modes: Option<usize>) -> String {
    use sha2::{Digest, Sha256};
    let mut hasher = Sha256::new();
    hasher.update(source.as_bytes());
    hasher.update(format!("\0modes={modes:?}").as_bytes());
    hasher
        .finalize()
        .iter()
        .map(|byte| format!("{byte:02x}"))
        .collect()
}

/// Why a sweep could not be made (a failing case is not an error: it is recorded).
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// No `--vary` was given.
    #[error("nothing to sweep: give at least one `--vary name=values`")]
    NothingToVary,
    /// The same parameter is varied twice.
    #[error("parameter `{0}` is varied twice")]
    VariedTwice(String),
    /// The grid is too large to hold.
    #[error("the grid has {0} cases, more than the limit of 1000000")]
    GridTooLarge(f64),
    /// The settings or a varied name do not fit the model.
    #[error(transparent)]
    Run(#[from] RunError),
    /// The model could not be made.
    #[error("cannot make the model: {0}")]
    Model(String),
    /// `--metric` names neither a state nor an output.
    #[error("model `{model}` has no state or output `{name}`; it has: {}", valid.join(", "))]
    UnknownMetric {
        /// The model.
        model: String,
        /// The name given.
        name: String,
        /// The states and outputs.
        valid: Vec<String>,
    },
    /// The model has neither states nor outputs to measure.
    #[error("model `{0}` has nothing to measure")]
    NothingToMeasure(String),
    /// `--target` or the band is not finite (or the band not positive).
    #[error("invalid {what}: {value} (must be finite{})", if *what == "band" { " and positive" } else { "" })]
    InvalidMeasure {
        /// `target` or `band`.
        what: &'static str,
        /// The value.
        value: f64,
    },
    /// The journal belongs to a sweep with other arguments.
    #[error(
        "the journal `{}` was written by a sweep with other arguments, another version of the model (its source or parameters) or another version of lmc; delete it or choose another --out",
        path.display()
    )]
    ForeignJournal {
        /// The journal.
        path: PathBuf,
    },
    /// Another process holds the journal's lock: a sweep writing to the same `--out` runs.
    #[error(
        "another sweep is writing to the journal `{}` (it is locked); wait for it to finish or choose another --out",
        path.display()
    )]
    Locked {
        /// The journal.
        path: PathBuf,
    },
    /// The journal cannot be read or parsed.
    #[error("cannot use the journal `{}`: {message}", path.display())]
    BadJournal {
        /// The journal.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Reading or appending to the journal failed.
    #[error("cannot write the journal `{}`: {error}", path.display())]
    JournalIo {
        /// The journal.
        path: PathBuf,
        /// The operating system's error (in the message, so not a `source` as well).
        error: std::io::Error,
    },
    /// Writing the results failed.
    #[error(transparent)]
    Report(#[from] ReportError),
}

/// Whether a case ran to the end.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CaseStatus {
    /// The run completed and was measured.
    Ok,
    /// The model could not be made or the run failed; see the error.
    Failed,
}

/// The solver counters kept per case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseStatistics {
    /// Accepted steps.
    pub steps: usize,
    /// Residual evaluations (corrector).
    pub residual_evals: usize,
    /// Residual evaluations for finite-difference Jacobians.
    pub jac_residual_evals: usize,
    /// Jacobian evaluations.
    pub jacobian_evals: usize,
    /// Newton iterations.
    pub newton_iters: usize,
    /// Newton convergence failures.
    pub newton_conv_fails: usize,
    /// Error test failures.
    pub error_test_fails: usize,
}

/// One case of the grid and its result: a journal line and a table row.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseRecord {
    /// The case's position in the grid (row-major, first `--vary` outermost).
    pub case: usize,
    /// The varied values, in `--vary` order.
    pub values: Vec<f64>,
    /// Whether it ran.
    pub status: CaseStatus,
    /// The error message of a failed case.
    pub error: Option<String>,
    /// The largest value of the metric.
    pub peak: Option<f64>,
    /// Its time (s).
    pub peak_time: Option<f64>,
    /// (peak − target)/target·100, target = `--target` or the final value.
    pub overshoot_percent: Option<f64>,
    /// The last time the metric leaves target ± band·|target| (s); `None` if never settled.
    pub settling_time: Option<f64>,
    /// The metric's last value.
    pub final_value: Option<f64>,
    /// The solver's counters.
    pub statistics: Option<CaseStatistics>,
    /// The wall-clock time of the run (s).
    pub wall_time_s: f64,
}

/// The first line of a journal.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct JournalHeader {
    journal: String,
    fingerprint: serde_json::Value,
}

const JOURNAL_KIND: &str = "lmc sweep journal v1";

/// What a sweep did.
#[derive(Clone, Debug)]
pub struct SweepOutcome {
    /// The measured state or output.
    pub metric: String,
    /// Every finished case, in grid order (all of them when `complete`).
    pub records: Vec<CaseRecord>,
    /// The number of cases in the grid.
    pub total: usize,
    /// The cases run by this call.
    pub computed: usize,
    /// The cases taken from the journal.
    pub resumed: usize,
    /// Whether every case is finished (false after a cancellation); only then are the CSV and
    /// JSON written.
    pub complete: bool,
    /// The results table.
    pub csv: PathBuf,
    /// The results as JSON.
    pub json: PathBuf,
    /// The journal.
    pub journal: PathBuf,
    /// Earlier results at the table's or the JSON's path that were removed because this sweep
    /// had not finished them (they belonged to another sweep).
    pub removed: Vec<PathBuf>,
}

/// A check of one case's parameter values: an error message fails the case.
pub type CheckCase<'a> = dyn Fn(&[(String, f64)]) -> Result<(), String> + Sync + 'a;

/// Hooks into a running sweep.
#[derive(Clone, Copy, Default)]
pub struct SweepControl<'a> {
    /// When set, cases not yet started are skipped (finished ones stay in the journal).
    pub cancel: Option<&'a AtomicBool>,
    /// Called once before the cases run, with the grid's size and the number of cases taken
    /// from the journal.
    pub on_start: Option<&'a (dyn Fn(usize, usize) + Sync)>,
    /// Called after every finished case (from the worker thread that ran it).
    pub on_case: Option<&'a (dyn Fn(&CaseRecord) + Sync)>,
    /// Checks a case's parameter values (every override, the varied values last) before it
    /// runs; an error fails the case with that message. `lmc` derives the model again with
    /// them, so that a case gets the checks its values would get in the model file.
    pub check_case: Option<&'a CheckCase<'a>>,
}

/// `dir/name.csv` → `dir/name.journal.jsonl`.
pub fn journal_path(out_csv: &Path) -> PathBuf {
    out_csv.with_extension("journal.jsonl")
}

/// The grid's cases in row-major order (the first varied parameter outermost).
pub fn grid(vary: &[Vary]) -> Vec<Vec<f64>> {
    let mut cases: Vec<Vec<f64>> = vec![Vec::new()];
    for v in vary {
        cases = cases
            .into_iter()
            .flat_map(|prefix| {
                v.values.iter().map(move |&value| {
                    let mut case = prefix.clone();
                    case.push(value);
                    case
                })
            })
            .collect();
    }
    cases
}

/// What a journal is valid for: the model (its name, source digest and parameter values), the
/// grid, the measurement, every setting, and the version of lmc that ran the cases.
fn fingerprint(
    spec: &SweepSpec,
    metric: &str,
    parameters: run::OrderedValues,
) -> serde_json::Value {
    serde_json::json!({
        "lmc_version": env!("CARGO_PKG_VERSION"),
        "model": spec.settings.model_name,
        "model_digest": spec.model_digest,
        "parameters": parameters,
        "vary": spec.vary,
        "metric": metric,
        "target": spec.target,
        "band": spec.band,
        "settings": spec.settings,
    })
}

/// Checks the spec against a probe model and returns the metric's name.
fn validate(spec: &SweepSpec, probe: &dyn DaeModel) -> Result<String, SweepError> {
    if spec.vary.is_empty() {
        return Err(SweepError::NothingToVary);
    }
    let model = &spec.settings.model_name;
    for (i, v) in spec.vary.iter().enumerate() {
        if spec.vary[..i].iter().any(|w| w.name == v.name) {
            return Err(SweepError::VariedTwice(v.name.clone()));
        }
        run::find_param(probe, model, &v.name)?;
    }
    let size: f64 = spec.vary.iter().map(|v| v.values.len() as f64).product();
    if size > 1e6 {
        return Err(SweepError::GridTooLarge(size));
    }
    if let Some(target) = spec.target
        && !target.is_finite()
    {
        return Err(SweepError::InvalidMeasure {
            what: "target",
            value: target,
        });
    }
    if !(spec.band > 0.0 && spec.band.is_finite()) {
        return Err(SweepError::InvalidMeasure {
            what: "band",
            value: spec.band,
        });
    }
    let columns = run::column_names(probe.info());
    let metric = match &spec.metric {
        Some(name) => {
            if !columns.contains(name) {
                return Err(SweepError::UnknownMetric {
                    model: model.clone(),
                    name: name.clone(),
                    valid: columns,
                });
            }
            name.clone()
        }
        None if let Some(first) = probe.info().outputs.first() => first.name.clone(),
        None => columns
            .first()
            .cloned()
            .ok_or_else(|| SweepError::NothingToMeasure(model.clone()))?,
    };
    Ok(metric)
}

/// Reads the journal's finished cases (empty when there is none) and leaves the file ready for
/// appending: a trailing partial line is cut off, a missing header is written.
fn open_journal(
    path: &Path,
    header: &JournalHeader,
    grid: &[Vec<f64>],
) -> Result<(File, Vec<CaseRecord>), SweepError> {
    let io_error = |error| SweepError::JournalIo {
        path: path.to_path_buf(),
        error,
    };
    let bad = |message: String| SweepError::BadJournal {
        path: path.to_path_buf(),
        message,
    };
    if let Some(dir) = path.parent()
        && !dir.as_os_str().is_empty()
    {
        fs::create_dir_all(dir).map_err(io_error)?;
    }
    // Opened (and created) first, then locked, then read: two sweeps on one `--out` must not
    // both read an empty journal and both write its header.
    let mut file = OpenOptions::new()
        .read(true)
        .append(true)
        .create(true)
        .open(path)
        .map_err(io_error)?;
    match file.try_lock() {
        Ok(()) => {}
        Err(fs::TryLockError::WouldBlock) => {
            return Err(SweepError::Locked {
                path: path.to_path_buf(),
            });
        }
        Err(fs::TryLockError::Error(error)) => return Err(io_error(error)),
    }
    let mut text = String::new();
    match std::io::Read::read_to_string(&mut file, &mut text) {
        Ok(_) => {}
        Err(e) if e.kind() == std::io::ErrorKind::InvalidData => {
            return Err(bad("it is not UTF-8 text".to_string()));
        }
        Err(e) => return Err(io_error(e)),
    }
    // Only lines ended by a newline are complete; anything after the last one is the remnant
    // of a killed process.
    let complete = match text.rfind('\n') {
        Some(end) => &text[..=end],
        None => "",
    };
    let keep_bytes = complete.len() as u64;
    let mut records: Vec<CaseRecord> = Vec::new();
    let mut lines = complete.lines();
    if let Some(first) = lines.next() {
        let found: JournalHeader = serde_json::from_str(first)
            .map_err(|e| bad(format!("the first line is not a sweep journal header: {e}")))?;
        if found != *header {
            return Err(SweepError::ForeignJournal {
                path: path.to_path_buf(),
            });
        }
    }
    for (line_idx, line) in lines.enumerate() {
        let record: CaseRecord =
            serde_json::from_str(line).map_err(|e| bad(format!("line {}: {e}", line_idx + 2)))?;
        if grid.get(record.case) != Some(&record.values) {
            return Err(bad(format!(
                "line {}: case {} does not belong to this grid",
                line_idx + 2,
                record.case
            )));
        }
        if !records.iter().any(|r| r.case == record.case) {
            records.push(record);
        }
    }
    file.set_len(keep_bytes).map_err(io_error)?;
    if keep_bytes == 0 {
        let line = serde_json::to_string(header).expect("a journal header serialises");
        writeln!(file, "{line}").map_err(io_error)?;
        file.sync_data().map_err(io_error)?;
    }
    Ok((file, records))
}

fn finite(value: f64) -> Option<f64> {
    value.is_finite().then_some(value)
}

/// A model for one case, or why it could not be made.
type MadeModel = Result<Box<dyn DaeModel + Send>, String>;

/// Runs one case and measures it; never fails (a failure is the record's status).
fn run_case(
    model: MadeModel,
    check: Option<&CheckCase<'_>>,
    spec: &SweepSpec,
    metric: &str,
    case: usize,
    values: &[f64],
) -> CaseRecord {
    let failed = |error: String, wall_time_s: f64| CaseRecord {
        case,
        values: values.to_vec(),
        status: CaseStatus::Failed,
        error: Some(error),
        peak: None,
        peak_time: None,
        overshoot_percent: None,
        settling_time: None,
        final_value: None,
        statistics: None,
        wall_time_s,
    };
    let mut model = match model {
        Ok(model) => model,
        Err(message) => return failed(format!("cannot make the model: {message}"), 0.0),
    };
    let mut settings = spec.settings.clone();
    settings.sets.extend(
        spec.vary
            .iter()
            .zip(values)
            .map(|(v, &value)| (v.name.clone(), value)),
    );
    if let Some(check) = check
        && let Err(message) = check(&settings.sets)
    {
        return failed(message, 0.0);
    }
    let started = std::time::Instant::now();
    let result = match run::simulate(model.as_mut(), &settings, None) {
        Ok(result) => result,
        Err(error) => {
            // The whole chain of causes: the run's context and the solver's reason.
            let mut message = error.to_string();
            let mut source = std::error::Error::source(&error);
            while let Some(cause) = source {
                message.push_str(&format!(": {cause}"));
                source = cause.source();
            }
            return failed(message, started.elapsed().as_secs_f64());
        }
    };
    let y = result
        .column(metric)
        .expect("the metric was checked against the model's columns");
    let final_value = y.last().copied().unwrap_or(f64::NAN);
    let target = spec.target.unwrap_or(final_value);
    let t_end = settings.t_end;
    let m = report::step_metrics(&result.t, &y, target, (t_end, t_end), spec.band);
    let s = &result.statistics;
    CaseRecord {
        case,
        values: values.to_vec(),
        status: CaseStatus::Ok,
        error: None,
        peak: finite(m.peak),
        peak_time: finite(m.peak_time),
        overshoot_percent: finite(m.overshoot_percent),
        settling_time: m.settling_time,
        final_value: finite(m.final_value),
        statistics: Some(CaseStatistics {
            steps: s.steps,
            residual_evals: s.residual_evals,
            jac_residual_evals: s.jac_residual_evals,
            jacobian_evals: s.jacobian_evals,
            newton_iters: s.newton_iters,
            newton_conv_fails: s.newton_conv_fails,
            error_test_fails: s.error_test_fails,
        }),
        wall_time_s: result.wall_time.as_secs_f64(),
    }
}

/// Runs the sweep `spec` with models from `make_model`, journaling to
/// [`journal_path`]`(out_csv)` and, once every case is finished, writing `out_csv` and the JSON
/// beside it.
///
/// `make_model` is called once for a probe (to check names) and once per case still to run,
/// on the calling thread; the cases then run in parallel on rayon's pool. A case whose model
/// cannot be made or whose run fails is recorded as failed and the sweep goes on.
pub fn run_sweep<E: std::fmt::Display>(
    make_model: &dyn Fn() -> Result<Box<dyn DaeModel + Send>, E>,
    spec: &SweepSpec,
    out_csv: &Path,
    control: SweepControl<'_>,
) -> Result<SweepOutcome, SweepError> {
    let probe = make_model().map_err(|e| SweepError::Model(e.to_string()))?;
    let metric = validate(spec, probe.as_ref())?;
    let parameters = run::OrderedValues(run::param_values(probe.as_ref()));
    drop(probe);
    let cases = grid(&spec.vary);
    let journal = journal_path(out_csv);
    let json = run::json_path_beside(out_csv);
    report::check_outputs(
        &[
            ("the results table", out_csv),
            ("the JSON beside it", &json),
            ("the journal", &journal),
        ],
        &[],
    )?;
    let header = JournalHeader {
        journal: JOURNAL_KIND.to_string(),
        fingerprint: fingerprint(spec, &metric, parameters),
    };
    let (file, done) = open_journal(&journal, &header, &cases)?;
    let resumed = done.len();
    // With the journal locked, nobody else writes these targets: leftovers of a killed sweep
    // go, and results at the final paths that this sweep has not finished are an earlier
    // sweep's, which must not pass for this one's (a table is written only when complete).
    let mut removed = Vec::new();
    for path in [out_csv, json.as_path()] {
        report::remove_stale_temporaries_of(path);
        if done.len() < cases.len() && fs::symlink_metadata(path).is_ok_and(|m| m.is_file()) {
            fs::remove_file(path).map_err(|error| ReportError::Io {
                path: path.to_path_buf(),
                error,
            })?;
            removed.push(path.to_path_buf());
        }
    }
    let pending: Vec<(usize, MadeModel)> = (0..cases.len())
        .filter(|case| !done.iter().any(|r| r.case == *case))
        .map(|case| (case, make_model().map_err(|e| e.to_string())))
        .collect();
    if let Some(on_start) = control.on_start {
        on_start(cases.len(), resumed);
    }
    let file = Mutex::new(file);
    let new_records: Vec<Option<CaseRecord>> = pending
        .into_par_iter()
        .map(|(case, model)| {
            if control.cancel.is_some_and(|c| c.load(Ordering::SeqCst)) {
                return Ok(None);
            }
            let record = run_case(model, control.check_case, spec, &metric, case, &cases[case]);
            let line = serde_json::to_string(&record).expect("a case record serialises");
            {
                let mut file = file.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
                writeln!(file, "{line}")
                    .and_then(|()| file.sync_data())
                    .map_err(|error| SweepError::JournalIo {
                        path: journal.clone(),
                        error,
                    })?;
            }
            if let Some(on_case) = control.on_case {
                on_case(&record);
            }
            Ok(Some(record))
        })
        .collect::<Result<_, SweepError>>()?;
    let mut records = done;
    let computed = new_records.iter().flatten().count();
    records.extend(new_records.into_iter().flatten());
    records.sort_by_key(|r| r.case);
    let complete = records.len() == cases.len();
    if complete {
        write_table_csv(out_csv, spec, &records)?;
        report::write_json(
            &json,
            &serde_json::json!({
                "model": spec.settings.model_name,
                "metric": metric,
                "target": spec.target,
                "band": spec.band,
                "vary": spec.vary,
                "settings": spec.settings,
                "cases": records,
            }),
        )?;
    }
    Ok(SweepOutcome {
        metric,
        records,
        total: cases.len(),
        computed,
        resumed,
        complete,
        csv: out_csv.to_path_buf(),
        json,
        journal,
        removed,
    })
}

/// The column names of the results table.
pub fn table_header(vary: &[Vary]) -> Vec<String> {
    let mut header = vec!["case".to_string()];
    header.extend(vary.iter().map(|v| v.name.clone()));
    header.extend(
        [
            "status",
            "peak",
            "peak_time",
            "overshoot_percent",
            "settling_time",
            "final_value",
            "steps",
            "residual_evals",
            "jac_residual_evals",
            "jacobian_evals",
            "newton_iters",
            "newton_conv_fails",
            "error_test_fails",
            "wall_time_s",
            "error",
        ]
        .map(String::from),
    );
    header
}

fn write_table_csv(
    path: &Path,
    spec: &SweepSpec,
    records: &[CaseRecord],
) -> Result<(), SweepError> {
    let csv_error = |error| ReportError::Csv {
        path: path.to_path_buf(),
        error,
    };
    let file = AtomicFile::create(path)?;
    let mut writer = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(file);
    writer
        .write_record(table_header(&spec.vary))
        .map_err(csv_error)?;
    let number = |v: Option<f64>| v.map(|v| format!("{v:?}")).unwrap_or_default();
    for r in records {
        let mut row = vec![r.case.to_string()];
        row.extend(r.values.iter().map(|v| format!("{v:?}")));
        row.push(
            match r.status {
                CaseStatus::Ok => "ok",
                CaseStatus::Failed => "failed",
            }
            .to_string(),
        );
        for v in [
            r.peak,
            r.peak_time,
            r.overshoot_percent,
            r.settling_time,
            r.final_value,
        ] {
            row.push(number(v));
        }
        match &r.statistics {
            Some(s) => row.extend(
                [
                    s.steps,
                    s.residual_evals,
                    s.jac_residual_evals,
                    s.jacobian_evals,
                    s.newton_iters,
                    s.newton_conv_fails,
                    s.error_test_fails,
                ]
                .map(|n| n.to_string()),
            ),
            None => row.extend(std::iter::repeat_n(String::new(), 7)),
        }
        row.push(format!("{:?}", r.wall_time_s));
        row.push(r.error.clone().unwrap_or_default());
        writer.write_record(&row).map_err(csv_error)?;
    }
    let file = writer.into_inner().map_err(|error| ReportError::Io {
        path: path.to_path_buf(),
        error: error.into_error(),
    })?;
    file.commit()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_and_ranges_parse() {
        let v: Vary = "f=20, 30,40".parse().expect("a list");
        assert_eq!(v.name, "f");
        assert_eq!(v.values, vec![20.0, 30.0, 40.0]);
        let r: Vary = "m_e=0.5:1.5:5".parse().expect("a range");
        assert_eq!(r.values, vec![0.5, 0.75, 1.0, 1.25, 1.5]);
    }

    #[test]
    fn bad_vary_arguments_name_the_problem() {
        let err = |s: &str| s.parse::<Vary>().expect_err(s).to_string();
        assert_eq!(
            err("f"),
            "`f`: expected `name=v1,v2,...` or `name=start:stop:count`"
        );
        assert_eq!(err("f=20,x"), "`f=20,x`: `x` is not a finite number");
        assert_eq!(
            err("f=1:2:1"),
            "`f=1:2:1`: the count `1` of `start:stop:count` must be an integer >= 2"
        );
        assert_eq!(
            err("f=1:2"),
            "`f=1:2`: expected `name=v1,v2,...` or `name=start:stop:count`"
        );
        assert_eq!(err("f=20,20"), "`f=20,20`: the value 20 is listed twice");
        assert_eq!(
            err("f=3:3:4"),
            "`f=3:3:4`: the range is empty (start = stop); give the value as `name=v`"
        );
        assert_eq!(
            err("=3"),
            "`=3`: expected `name=v1,v2,...` or `name=start:stop:count`"
        );
        assert_eq!(err("f=inf"), "`f=inf`: `inf` is not a finite number");
    }

    #[test]
    fn the_grid_is_row_major() {
        let vary = [
            Vary {
                name: "a".into(),
                values: vec![1.0, 2.0],
            },
            Vary {
                name: "b".into(),
                values: vec![10.0, 20.0, 30.0],
            },
        ];
        let cases = grid(&vary);
        assert_eq!(cases.len(), 6);
        assert_eq!(cases[0], vec![1.0, 10.0]);
        assert_eq!(cases[2], vec![1.0, 30.0]);
        assert_eq!(cases[3], vec![2.0, 10.0]);
    }
}
