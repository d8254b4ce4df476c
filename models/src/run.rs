//! The simulation driver: one model, one set of [`RunSettings`], one sampled [`RunResult`].
//!
//! This module owns the validation of run settings (tolerances, end time, sampling interval,
//! parameter overrides by name), the stepping of [`runtime::HybridSolver`] from output time to output
//! time, the recording of every state and output at those times, and the two files of a run: the
//! CSV of samples and the JSON of statistics and settings beside it.
//! It works on any `&mut dyn DaeModel` (compiled or interpreted) and must not know where the
//! model came from, the command line, or what the columns mean physically.
//!
//! Output times are `k·every` for k = 0, 1, … up to `t_end` (and `t_end` itself when it is not
//! on that grid). The solver serves them from its interpolating polynomial (it never shortens a
//! step to land on one), so dense sampling costs no extra steps.

use faer::Mat;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use runtime::{
    Atol, BdfConfig, DaeModel, Formula, HybridSolver, ModelInfo, OutputSensitivities,
    SensitivityConfig, SolveError, Statistics, SwitchEvent,
};
use serde::{Serialize, Serializer};

use crate::report::{self, ReportError};

/// The largest number of output samples one run may record: beyond it a run would hold
/// gigabytes, which is never what a user asking for a CSV wants.
pub const MAX_SAMPLES: usize = 10_000_000;

/// What to simulate and how accurately. Start from [`RunSettings::default`] and override.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunSettings {
    /// The model's name, for the JSON file and error messages.
    pub model_name: String,
    /// The end of the simulated interval [0, t_end] (s). Must be positive and finite.
    pub t_end: f64,
    /// The solver's relative tolerance. Must be positive and finite.
    pub rtol: f64,
    /// The solver's absolute tolerance for every state without an entry in `atol_states`.
    pub atol: f64,
    /// Per-state absolute tolerances by state name, overriding `atol`.
    pub atol_states: Vec<(String, f64)>,
    /// The output sampling interval (s, default 1e-4).
    pub every: f64,
    /// Parameter overrides by name, applied in order before the run (`--set name=value`).
    pub sets: Vec<(String, f64)>,
    /// The solver's limit on internal steps.
    pub max_steps: usize,
    /// The highest BDF order, 1..=5 (default 5).
    pub max_order: usize,
    /// The fraction of the tolerances each step's local error is held to, in (0, 1] (default
    /// 0.5; see `runtime::BdfConfig::tolerance_fraction`).
    pub tolerance_fraction: f64,
    /// The multistep formulas (default NDF; see `runtime::Formula`), written as `"ndf"` or
    /// `"bdf"`.
    #[serde(serialize_with = "serialize_formula")]
    pub formula: Formula,
    /// User stop times (s) in (0, t_end]: the solver integrates to each exactly and restarts
    /// there at order 1 (`--stop-at`).
    pub stop_at: Vec<f64>,
    /// Leaves the algebraic states out of the local error test (`--suppress-algebraic`, IDA's
    /// `IDASetSuppressAlg`).
    pub suppress_algebraic: bool,
}

/// `"ndf"` or `"bdf"`, as `--formula` spells them.
fn serialize_formula<S: Serializer>(formula: &Formula, serializer: S) -> Result<S::Ok, S::Error> {
    serializer.serialize_str(match formula {
        Formula::Ndf => "ndf",
        Formula::Bdf => "bdf",
    })
}

impl Default for RunSettings {
    fn default() -> Self {
        RunSettings {
            model_name: "model".to_string(),
            t_end: 1.0,
            rtol: 1e-6,
            atol: 1e-8,
            atol_states: Vec::new(),
            every: 1e-4,
            sets: Vec::new(),
            max_steps: 1_000_000,
            max_order: 5,
            tolerance_fraction: 0.5,
            formula: Formula::Ndf,
            stop_at: Vec::new(),
            suppress_algebraic: false,
        }
    }
}

/// Why a run could not be made; every variant speaks in the model's terms.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A numeric setting is out of range.
    #[error("invalid {what}: {value:?} ({requirement})")]
    InvalidSetting {
        /// The setting (`rtol`, `t_end`, ...).
        what: String,
        /// The value given.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// `--set` names a parameter the model does not have.
    #[error("model `{model}` has no parameter `{name}`; its parameters are: {}", valid.join(", "))]
    UnknownParameter {
        /// The model.
        model: String,
        /// The name given.
        name: String,
        /// The model's parameter names, in declaration order.
        valid: Vec<String>,
    },
    /// `--set` gives a parameter a non-finite value.
    #[error("parameter `{name}` of model `{model}` must be finite, got {value}")]
    NonFiniteParameter {
        /// The model.
        model: String,
        /// The parameter.
        name: String,
        /// The value given.
        value: f64,
    },
    /// A per-state tolerance names a state the model does not have.
    #[error("model `{model}` has no state `{name}`; its states are: {}", valid.join(", "))]
    UnknownState {
        /// The model.
        model: String,
        /// The name given.
        name: String,
        /// The model's state names.
        valid: Vec<String>,
    },
    /// The run would record more than [`MAX_SAMPLES`] samples.
    #[error(
        "t_end = {t_end} with every = {every} asks for {samples} samples, more than {MAX_SAMPLES}; choose a larger sampling interval"
    )]
    TooManySamples {
        /// The end time.
        t_end: f64,
        /// The sampling interval.
        every: f64,
        /// The number of samples asked for.
        samples: f64,
    },
    /// The solver failed; `source` names the equation or component in the model's terms.
    #[error("simulation of `{model}` failed (reached t = {t_reached})")]
    Solve {
        /// The model.
        model: String,
        /// The last output time recorded before the failure.
        t_reached: f64,
        /// The solver's error.
        source: SolveError,
        /// The samples recorded before the failure (marked incomplete).
        partial: Box<RunResult>,
    },
    /// A state or output is not finite at a sample time although the solver succeeded there:
    /// an output's expression is undefined (a division by zero) or the state has left the
    /// model's domain.
    #[error(
        "{what} `{name}` of `{model}` is {value} at t = {t}; an expression of the model is undefined there (a division by zero, a square root or logarithm of a negative value?)"
    )]
    NonFiniteSample {
        /// The model.
        model: String,
        /// `state` or `output`.
        what: &'static str,
        /// Its name.
        name: String,
        /// The sample time.
        t: f64,
        /// The value (NaN or ±inf).
        value: f64,
        /// The samples recorded before this one (marked incomplete).
        partial: Box<RunResult>,
    },
    /// `--set` gives one parameter twice.
    #[error("parameter `{name}` is set twice ({first} and {second}); give it once")]
    SetTwice {
        /// The parameter.
        name: String,
        /// The first value.
        first: f64,
        /// The second value.
        second: f64,
    },
    /// Two columns of the result would have one name (a user output named like a state).
    #[error("model `{model}` has two states or outputs named `{name}`; rename one of them")]
    DuplicateColumn {
        /// The model.
        model: String,
        /// The repeated name.
        name: String,
    },
    /// `--sensitivity` names neither a parameter nor an input of the model.
    #[error(
        "--sensitivity {name}: model `{model}` has no parameter or input `{name}`; its parameters and inputs are: {}",
        valid.join(", ")
    )]
    UnknownSensitivity {
        /// The model.
        model: String,
        /// The name given.
        name: String,
        /// The model's parameters and inputs.
        valid: Vec<String>,
    },
    /// `--sensitivity` names one parameter twice.
    #[error("--sensitivity names `{name}` twice; give it once")]
    SensitivityTwice {
        /// The parameter.
        name: String,
    },
    /// Explicit sample times ([`simulate_at`]) that are not finite, not increasing, or
    /// outside [0, t_end].
    #[error("sample time {index} (t = {t}) {requirement}")]
    BadSampleTime {
        /// Its index in the list (0 for the first).
        index: usize,
        /// The time.
        t: f64,
        /// What it fails.
        requirement: &'static str,
    },
    /// Writing a result file failed.
    #[error(transparent)]
    Report(#[from] ReportError),
}

/// The recorded result of one run: samples, statistics and the settings that made them.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// The settings of the run.
    pub settings: RunSettings,
    /// Every parameter of the model with the value used (after `sets`), in declaration order.
    pub params: Vec<(String, f64)>,
    /// The state names, in the order of y.
    pub state_names: Vec<String>,
    /// The output names.
    pub output_names: Vec<String>,
    /// The sample times.
    pub t: Vec<f64>,
    /// y at each sample time.
    pub y: Vec<Vec<f64>>,
    /// The outputs at each sample time.
    pub outputs: Vec<Vec<f64>>,
    /// y′ at the last sample time (t_end) from the solver's interpolant, the rates that go with
    /// the last row of `y` (a linearisation at t_end needs them); empty for a partial result.
    pub final_yp: Vec<f64>,
    /// The solver's counters at the end of the run (with its events and restarts).
    pub statistics: Statistics,
    /// Every mode change of the model's switches, in time order (empty for a smooth model).
    pub events: Vec<SwitchEvent>,
    /// The parameters (or inputs) whose sensitivities the run computed, in the order asked
    /// for (empty without `--sensitivity`).
    pub sensitivity_params: Vec<String>,
    /// At each sample time, per entry of `sensitivity_params` p: d(state)/d(p) for every
    /// state, then d(output)/d(p) for every output (the columns `d(NAME)/d(p)`).
    pub sensitivities: Vec<Vec<f64>>,
    /// The wall-clock time of the integration (without writing files).
    pub wall_time: Duration,
    /// Why the run stopped before `t_end`; `None` for a complete run.
    pub failure: Option<String>,
    /// What the run found questionable without failing (a tolerance larger than a state), in
    /// the JSON file and on the terminal.
    pub warnings: Vec<String>,
}

/// The solver statistics as JSON (the runtime's type has no serde dependency).
#[derive(Clone, Debug, Serialize)]
pub struct StatisticsJson {
    /// Accepted steps.
    pub steps: usize,
    /// Residual evaluations in the corrector.
    pub residual_evals: usize,
    /// Residual evaluations for finite-difference Jacobians.
    pub jac_residual_evals: usize,
    /// Residual evaluations of the initial-value computation.
    pub ic_residual_evals: usize,
    /// Iteration-matrix evaluations.
    pub jacobian_evals: usize,
    /// LU factorisations.
    pub lu_factorizations: usize,
    /// Newton iterations.
    pub newton_iters: usize,
    /// Newton convergence failures.
    pub newton_conv_fails: usize,
    /// Local error test failures.
    pub error_test_fails: usize,
    /// The order of the last step.
    pub last_order: usize,
    /// The size of the last step.
    pub last_step: f64,
    /// Accepted steps per order 1..=5.
    pub order_histogram: [usize; 5],
    /// Restarts at order 1: after events and at user stop times.
    pub restarts: usize,
    /// Switches that changed at a time event (a stop at a known crossing time).
    pub time_events: usize,
    /// Switches that changed at a located zero crossing.
    pub state_events: usize,
    /// `when` resets that changed the state.
    pub resets: usize,
}

impl From<&Statistics> for StatisticsJson {
    fn from(s: &Statistics) -> Self {
        StatisticsJson {
            steps: s.steps,
            residual_evals: s.residual_evals,
            jac_residual_evals: s.jac_residual_evals,
            ic_residual_evals: s.ic_residual_evals,
            jacobian_evals: s.jacobian_evals,
            lu_factorizations: s.lu_factorizations,
            newton_iters: s.newton_iters,
            newton_conv_fails: s.newton_conv_fails,
            error_test_fails: s.error_test_fails,
            last_order: s.last_order,
            last_step: s.last_step,
            order_histogram: s.order_histogram,
            restarts: s.restarts,
            time_events: s.time_events,
            state_events: s.state_events,
            resets: s.resets,
        }
    }
}

/// Name–value pairs serialised as a JSON object in their given order.
#[derive(Clone, Debug)]
pub struct OrderedValues(pub Vec<(String, f64)>);

impl Serialize for OrderedValues {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_map(self.0.iter().map(|(name, value)| (name, value)))
    }
}

/// The content of the JSON file beside a run's CSV.
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    /// The model's name.
    pub model: String,
    /// Whether the run reached `t_end` (false for the computed part of a failed run).
    pub complete: bool,
    /// Why an incomplete run stopped.
    pub error: Option<String>,
    /// Warnings of the run.
    pub warnings: Vec<String>,
    /// Every parameter with the value used.
    pub parameters: OrderedValues,
    /// The parameter overrides given.
    pub sets: OrderedValues,
    /// The relative tolerance.
    pub rtol: f64,
    /// The absolute tolerance.
    pub atol: f64,
    /// Per-state absolute tolerances.
    pub atol_states: OrderedValues,
    /// The fraction of the tolerances each step's local error is held to.
    pub tolerance_fraction: f64,
    /// The relative tolerance each step's local error is held to: `tolerance_fraction`·`rtol`.
    pub step_rtol: f64,
    /// The absolute tolerance each step's local error is held to: `tolerance_fraction`·`atol`.
    pub step_atol: f64,
    /// The highest order.
    pub max_order: usize,
    /// The multistep formulas, `"ndf"` or `"bdf"`.
    #[serde(serialize_with = "serialize_formula")]
    pub formula: Formula,
    /// The user stop times (s).
    pub stop_at: Vec<f64>,
    /// Whether algebraic states were left out of the error test.
    pub suppress_algebraic: bool,
    /// The end time (s).
    pub t_end: f64,
    /// The sampling interval (s).
    pub every: f64,
    /// The number of samples (CSV rows).
    pub samples: usize,
    /// The CSV's columns.
    pub columns: Vec<String>,
    /// The wall-clock time of the integration (s).
    pub wall_time_s: f64,
    /// The solver's counters.
    pub statistics: StatisticsJson,
}

impl RunResult {
    /// The CSV header: `t`, the state names, the output names, then the sensitivities'
    /// `d(NAME)/d(P)` (states then outputs, parameter by parameter).
    pub fn header(&self) -> Vec<String> {
        std::iter::once("t".to_string())
            .chain(self.state_names.iter().cloned())
            .chain(self.output_names.iter().cloned())
            .chain(self.sensitivity_names())
            .collect()
    }

    /// The sensitivity columns' names, `d(NAME)/d(P)`, in the order of
    /// [`RunResult::sensitivities`].
    pub fn sensitivity_names(&self) -> Vec<String> {
        self.sensitivity_params
            .iter()
            .flat_map(|p| {
                self.state_names
                    .iter()
                    .chain(&self.output_names)
                    .map(move |name| format!("d({name})/d({p})"))
            })
            .collect()
    }

    /// One row per sample in the order of [`RunResult::header`].
    pub fn rows(&self) -> impl Iterator<Item = Vec<f64>> + '_ {
        (0..self.t.len()).map(|k| {
            let mut row = Vec::with_capacity(1 + self.state_names.len() + self.output_names.len());
            row.push(self.t[k]);
            row.extend_from_slice(&self.y[k]);
            row.extend_from_slice(&self.outputs[k]);
            if let Some(s) = self.sensitivities.get(k) {
                row.extend_from_slice(s);
            }
            row
        })
    }

    /// The samples of the state or output called `name` (states first, as in the header).
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        if let Some(idx) = self.state_names.iter().position(|n| n == name) {
            return Some(self.y.iter().map(|y| y[idx]).collect());
        }
        if let Some(idx) = self.output_names.iter().position(|n| n == name) {
            return Some(self.outputs.iter().map(|o| o[idx]).collect());
        }
        let idx = self.sensitivity_names().iter().position(|n| n == name)?;
        Some(self.sensitivities.iter().map(|s| s[idx]).collect())
    }

    /// The names [`RunResult::column`] accepts.
    pub fn column_names(&self) -> Vec<String> {
        self.state_names
            .iter()
            .chain(&self.output_names)
            .cloned()
            .chain(self.sensitivity_names())
            .collect()
    }

    /// The value of parameter `name` used in the run.
    pub fn param(&self, name: &str) -> Option<f64> {
        self.params.iter().find(|(n, _)| n == name).map(|(_, v)| *v)
    }

    /// What the JSON file beside the CSV holds.
    pub fn summary(&self) -> RunSummary {
        RunSummary {
            model: self.settings.model_name.clone(),
            complete: self.failure.is_none(),
            error: self.failure.clone(),
            warnings: self.warnings.clone(),
            parameters: OrderedValues(self.params.clone()),
            sets: OrderedValues(self.settings.sets.clone()),
            rtol: self.settings.rtol,
            atol: self.settings.atol,
            atol_states: OrderedValues(self.settings.atol_states.clone()),
            tolerance_fraction: self.settings.tolerance_fraction,
            step_rtol: self.settings.tolerance_fraction * self.settings.rtol,
            step_atol: self.settings.tolerance_fraction * self.settings.atol,
            max_order: self.settings.max_order,
            formula: self.settings.formula,
            stop_at: self.settings.stop_at.clone(),
            suppress_algebraic: self.settings.suppress_algebraic,
            t_end: self.settings.t_end,
            every: self.settings.every,
            samples: self.t.len(),
            columns: self.header(),
            wall_time_s: self.wall_time.as_secs_f64(),
            statistics: StatisticsJson::from(&self.statistics),
        }
    }

    /// Writes the samples to `path` as CSV and the [`RunSummary`] to the same path with the
    /// extension `json`, both atomically; returns the JSON file's path. `path` may be `-`
    /// (standard output) or a device: then no JSON is written (there is no "beside") and the
    /// result is `None`.
    pub fn write_csv(&self, path: &Path) -> Result<Option<PathBuf>, RunError> {
        let beside = report::OutputTarget::of(path)?.is_regular();
        report::write_csv(path, &self.header(), self.rows())?;
        if !beside {
            return Ok(None);
        }
        let json_path = json_path_beside(path);
        report::write_json(&json_path, &self.summary())?;
        Ok(Some(json_path))
    }
}

/// `dir/name.csv` → `dir/name.json`.
pub fn json_path_beside(csv_path: &Path) -> PathBuf {
    csv_path.with_extension("json")
}

/// `dir/name.csv` → `dir/name.partial.csv`: where the computed part of a failed run goes, so
/// that it never passes for a complete result.
pub fn partial_path(csv_path: &Path) -> PathBuf {
    let mut name = csv_path
        .file_stem()
        .map(std::ffi::OsStr::to_os_string)
        .unwrap_or_default();
    name.push(".partial.");
    name.push(csv_path.extension().unwrap_or(std::ffi::OsStr::new("csv")));
    csv_path.with_file_name(name)
}

/// The relative tolerances a run accepts: above 0.1 no digit is correct, below 1e-14 the
/// tolerance is under the round-off of f64 arithmetic on the states.
pub const RTOL_RANGE: (f64, f64) = (1e-14, 0.1);

/// `x` rounded to 15 significant digits: removes the binary noise of a computed decimal grid
/// (`55·1e-4` is `0.0055000000000000005`, this gives the `f64` nearest to 0.0055) while
/// changing no value by more than 5e-16 relative.
pub fn tidy_decimal(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    format!("{x:.14e}").parse().unwrap_or(x)
}

/// The parameter names of a model, in declaration order.
pub fn param_names(model: &dyn DaeModel) -> Vec<String> {
    model.info().param_names().map(str::to_owned).collect()
}

/// The parameters of a model with their current values, in declaration order.
pub fn param_values(model: &dyn DaeModel) -> Vec<(String, f64)> {
    model
        .info()
        .param_names()
        .enumerate()
        .map(|(i, name)| (name.to_owned(), model.param(i)))
        .collect()
}

/// The names of a run's columns besides `t`: the states, then the outputs.
pub fn column_names(info: &ModelInfo) -> Vec<String> {
    info.state_names()
        .chain(info.output_names())
        .map(str::to_owned)
        .collect()
}

/// The index of the parameter `name`, or the error listing the valid names.
pub fn find_param(model: &dyn DaeModel, model_name: &str, name: &str) -> Result<usize, RunError> {
    model
        .info()
        .param_index(name)
        .ok_or_else(|| RunError::UnknownParameter {
            model: model_name.to_string(),
            name: name.to_string(),
            valid: param_names(model),
        })
}

fn positive_finite(what: &str, value: f64) -> Result<(), RunError> {
    if value > 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(RunError::InvalidSetting {
            what: what.to_string(),
            value,
            requirement: "must be positive and finite",
        })
    }
}

/// The output times 0, every, 2·every, … ≤ t_end, and t_end. Times are computed as k·every
/// rather than by accumulation, so that the grid does not drift by round-off.
fn output_times(t_end: f64, every: f64) -> Result<Vec<f64>, RunError> {
    let samples = (t_end / every).floor() + 2.0;
    if samples > MAX_SAMPLES as f64 {
        return Err(RunError::TooManySamples {
            t_end,
            every,
            samples,
        });
    }
    // A grid point within a millionth of a step of t_end is t_end itself: 0.5/1e-4 is not an
    // integer in binary, and without the slack a sample would duplicate t_end.
    let slack = 1e-6 * every;
    let mut times = Vec::with_capacity(samples as usize);
    let mut k = 0_u64;
    loop {
        let t = tidy_decimal(k as f64 * every);
        if t >= t_end - slack {
            break;
        }
        times.push(t);
        k += 1;
    }
    times.push(t_end);
    Ok(times)
}

/// Checks `settings` against `model` and applies its parameter overrides; returns the per-state
/// absolute tolerances.
fn prepare(model: &mut dyn DaeModel, settings: &RunSettings) -> Result<Vec<f64>, RunError> {
    positive_finite("t_end", settings.t_end)?;
    positive_finite("rtol", settings.rtol)?;
    if !(RTOL_RANGE.0..=RTOL_RANGE.1).contains(&settings.rtol) {
        return Err(RunError::InvalidSetting {
            what: "rtol".to_string(),
            value: settings.rtol,
            requirement: "must lie in [1e-14, 0.1]: above 0.1 no digit of the result is correct, below 1e-14 the tolerance is under the round-off of f64",
        });
    }
    positive_finite("atol", settings.atol)?;
    positive_finite("every", settings.every)?;
    if !(1..=5).contains(&settings.max_order) {
        return Err(RunError::InvalidSetting {
            what: "max_order".to_string(),
            value: settings.max_order as f64,
            requirement: "must be 1 to 5",
        });
    }
    if !(settings.tolerance_fraction > 0.0 && settings.tolerance_fraction <= 1.0) {
        return Err(RunError::InvalidSetting {
            what: "tolerance_fraction".to_string(),
            value: settings.tolerance_fraction,
            requirement: "must lie in (0, 1]; 1 is IDA's setting",
        });
    }
    if settings.max_steps == 0 {
        return Err(RunError::InvalidSetting {
            what: "max_steps".to_string(),
            value: 0.0,
            requirement: "must be positive",
        });
    }
    for &t in &settings.stop_at {
        if !(t.is_finite() && t > 0.0 && t <= settings.t_end) {
            return Err(RunError::InvalidSetting {
                what: "stop time".to_string(),
                value: t,
                requirement: "must lie in (0, t_end]",
            });
        }
    }
    let name = &settings.model_name;
    let mut columns = column_names(model.info());
    columns.push("t".to_string());
    columns.sort();
    if let Some(pair) = columns.windows(2).find(|w| w[0] == w[1]) {
        return Err(RunError::DuplicateColumn {
            model: name.clone(),
            name: pair[0].clone(),
        });
    }
    let mut atol = vec![settings.atol; model.info().n_states()];
    for (state, value) in &settings.atol_states {
        let idx = model
            .info()
            .state_index(state)
            .ok_or_else(|| RunError::UnknownState {
                model: name.clone(),
                name: state.clone(),
                valid: model.info().state_names().map(str::to_owned).collect(),
            })?;
        positive_finite(&format!("atol of `{state}`"), *value)?;
        atol[idx] = *value;
    }
    apply_sets(model, name, &settings.sets)?;
    Ok(atol)
}

/// Applies parameter overrides by name (`--set name=value`), in order: each name must be a
/// parameter of the model, set at most once, to a finite value. Every override is checked
/// before any is applied, so that a failed call leaves the model as it was.
///
/// # Errors
/// [`RunError::SetTwice`], [`RunError::UnknownParameter`] or [`RunError::NonFiniteParameter`].
pub fn apply_sets(
    model: &mut dyn DaeModel,
    name: &str,
    sets: &[(String, f64)],
) -> Result<(), RunError> {
    for (i, (param, value)) in sets.iter().enumerate() {
        if let Some((_, first)) = sets[..i].iter().find(|(p, _)| p == param) {
            return Err(RunError::SetTwice {
                name: param.clone(),
                first: *first,
                second: *value,
            });
        }
    }
    let mut resolved = Vec::with_capacity(sets.len());
    for (param, value) in sets {
        let idx = find_param(model, name, param)?;
        if !value.is_finite() {
            return Err(RunError::NonFiniteParameter {
                model: name.to_string(),
                name: param.clone(),
                value: *value,
            });
        }
        resolved.push((idx, *value));
    }
    for (idx, value) in resolved {
        model.set_param(idx, value);
    }
    Ok(())
}

/// Simulates `model` over [0, t_end] from its initial state with `settings`, recording every
/// state and output at the output times.
///
/// `progress`, when given, is called with the fraction of [0, t_end] done (0 to 1), at most
/// about a thousand times per run.
/// The parameter overrides stay applied to `model` afterwards.
pub fn simulate(
    model: &mut dyn DaeModel,
    settings: &RunSettings,
    progress: Option<&dyn Fn(f64)>,
) -> Result<RunResult, RunError> {
    simulate_with_sensitivities(model, settings, &[], progress)
}

/// The columns of `runtime::ParameterJacobian` of the parameters or inputs `names` (a
/// parameter first, then an input of that name), or the error listing the valid names.
pub fn sensitivity_columns(
    model: &dyn DaeModel,
    model_name: &str,
    names: &[String],
) -> Result<Vec<usize>, RunError> {
    let info = model.info();
    let mut columns: Vec<usize> = Vec::new();
    for name in names {
        let column = match (info.param_index(name), info.input_index(name)) {
            (Some(k), _) => k,
            (None, Some(k)) => info.n_params() + k,
            (None, None) => {
                return Err(RunError::UnknownSensitivity {
                    model: model_name.to_owned(),
                    name: name.clone(),
                    valid: info
                        .param_names()
                        .chain(info.inputs.iter().map(|u| u.name.as_str()))
                        .map(str::to_owned)
                        .collect(),
                });
            }
        };
        if columns.contains(&column) {
            return Err(RunError::SensitivityTwice { name: name.clone() });
        }
        columns.push(column);
    }
    Ok(columns)
}

/// [`simulate`], with the forward sensitivities of every state and output with respect to
/// the parameters (or inputs) `sensitivity` recorded at each sample
/// ([`RunResult::sensitivities`]), solved with the states by the solver's staggered
/// corrector (`runtime::SensitivityConfig`).
pub fn simulate_with_sensitivities(
    model: &mut dyn DaeModel,
    settings: &RunSettings,
    sensitivity: &[String],
    progress: Option<&dyn Fn(f64)>,
) -> Result<RunResult, RunError> {
    let atol = prepare(model, settings)?;
    let times = output_times(settings.t_end, settings.every)?;
    run_at(model, settings, atol, &times, sensitivity, progress)
}

/// [`simulate_with_sensitivities`] sampled at the given `times` instead of the grid of
/// `settings.every` (which is then unused): measured data's times, which need not be uniform.
/// The run integrates over [0, `settings.t_end`]; the times must be finite, strictly
/// increasing and within [0, `settings.t_end`], and the last sample is at the last time given.
///
/// # Errors
/// [`RunError::BadSampleTime`] naming the first offending time, and every error of
/// [`simulate_with_sensitivities`].
pub fn simulate_at(
    model: &mut dyn DaeModel,
    settings: &RunSettings,
    times: &[f64],
    sensitivity: &[String],
    progress: Option<&dyn Fn(f64)>,
) -> Result<RunResult, RunError> {
    let atol = prepare(model, settings)?;
    for (index, &t) in times.iter().enumerate() {
        let requirement = if !t.is_finite() {
            Some("is not finite")
        } else if t < 0.0 {
            Some("is before the start t = 0")
        } else if t > settings.t_end {
            Some("is after the end of the run, t_end")
        } else if index > 0 && t <= times[index - 1] {
            Some("is not after the time before it: the times must be strictly increasing")
        } else {
            None
        };
        if let Some(requirement) = requirement {
            return Err(RunError::BadSampleTime {
                index,
                t,
                requirement,
            });
        }
    }
    run_at(model, settings, atol, times, sensitivity, progress)
}

/// The run itself, after [`prepare`], sampled at `times` (checked: increasing, within
/// [0, t_end]).
fn run_at(
    model: &mut dyn DaeModel,
    settings: &RunSettings,
    atol: Vec<f64>,
    times: &[f64],
    sensitivity: &[String],
    progress: Option<&dyn Fn(f64)>,
) -> Result<RunResult, RunError> {
    let columns = sensitivity_columns(model, &settings.model_name, sensitivity)?;
    let model: &dyn DaeModel = model;
    let atol_used = atol.clone();
    let config = BdfConfig {
        rtol: settings.rtol,
        atol: Atol::Vector(atol),
        max_steps: settings.max_steps,
        max_order: settings.max_order,
        tolerance_fraction: settings.tolerance_fraction,
        formula: settings.formula,
        suppress_algebraic: settings.suppress_algebraic,
        ..BdfConfig::default()
    };
    let n_outputs = model.info().n_outputs();
    let started = Instant::now();
    let mut result = RunResult {
        settings: settings.clone(),
        params: param_values(model),
        state_names: model.info().state_names().map(str::to_owned).collect(),
        output_names: model.info().output_names().map(str::to_owned).collect(),
        t: Vec::with_capacity(times.len()),
        y: Vec::with_capacity(times.len()),
        outputs: Vec::with_capacity(times.len()),
        final_yp: Vec::new(),
        statistics: Statistics::default(),
        events: Vec::new(),
        sensitivity_params: sensitivity.to_vec(),
        sensitivities: Vec::new(),
        wall_time: Duration::ZERO,
        failure: None,
        warnings: Vec::new(),
    };
    // The computed part goes with the error, marked incomplete, so that a caller can keep it
    // (`lmc` writes it to `NAME.partial.csv`).
    let solve_error = |result: RunResult, solver: Option<Counters<'_>>, source: SolveError| {
        let t_reached = result.t.last().copied().unwrap_or(0.0);
        let message = format!("reached t = {t_reached}: {source}");
        RunError::Solve {
            model: settings.model_name.clone(),
            t_reached,
            source,
            partial: into_partial(result, message, started, solver),
        }
    };
    // The hybrid solver stops at the model's events and the user's stop times and restarts
    // there; for a smooth model without stop times it is the plain solver, call for call.
    let created = if columns.is_empty() {
        HybridSolver::new(model, 0.0, &config)
    } else {
        HybridSolver::with_sensitivities(model, 0.0, &config, &SensitivityConfig::new(&columns))
    };
    let mut solver = match created {
        Ok(solver) => solver,
        Err(e) => return Err(solve_error(result, None, e)),
    };
    let mut output_sensitivities = OutputSensitivities::new(model.info(), &columns);
    let n = model.info().n_states();
    let mut dg = Mat::<f64>::zeros(n_outputs, columns.len());
    if let Err(e) = solver.add_stop_times(&settings.stop_at) {
        return Err(solve_error(result, Some(counters(&solver)), e));
    }
    let stride = (times.len() / 1000).max(1);
    for (k, &t_out) in times.iter().enumerate() {
        if let Err(e) = solver.step_to(t_out) {
            return Err(solve_error(result, Some(counters(&solver)), e));
        }
        // Stop times and events are handled inside, so the solver reaches every t_out.
        let t = solver.t();
        let mut out = vec![0.0; n_outputs];
        model.outputs(t, solver.y(), solver.yp(), &mut out);
        let bad = (solver.y().iter().position(|v| !v.is_finite()))
            .map(|i| ("state", result.state_names[i].clone(), solver.y()[i]))
            .or_else(|| {
                out.iter()
                    .position(|v| !v.is_finite())
                    .map(|i| ("output", result.output_names[i].clone(), out[i]))
            });
        if let Some((what, name, value)) = bad {
            let message = format!("{what} `{name}` is {value} at t = {t}");
            return Err(RunError::NonFiniteSample {
                model: settings.model_name.clone(),
                what,
                name,
                t,
                value,
                partial: into_partial(result, message, started, Some(counters(&solver))),
            });
        }
        if let (Some(s), Some(sp), Some(pj)) = (
            solver.sensitivities(),
            solver.sensitivity_derivatives(),
            model.parameter_jacobian(),
        ) {
            output_sensitivities.evaluate(pj, t, solver.y(), solver.yp(), s, sp, dg.as_mut());
            let mut row = Vec::with_capacity(columns.len() * (n + n_outputs));
            for j in 0..columns.len() {
                row.extend((0..n).map(|i| s[(i, j)]));
                row.extend((0..n_outputs).map(|k| dg[(k, j)]));
            }
            result.sensitivities.push(row);
        }
        result.t.push(t);
        result.y.push(solver.y().to_vec());
        result.outputs.push(out);
        if let Some(report) = progress
            && (k % stride == 0 || k + 1 == times.len())
        {
            report(t / times.last().copied().unwrap_or(settings.t_end));
        }
    }
    result.final_yp = solver.yp().to_vec();
    result.wall_time = started.elapsed();
    result.statistics = solver.statistics().clone();
    result.events = solver.events().to_vec();
    result.warnings = tolerance_warnings(&result, &atol_used);
    Ok(result)
}

/// A solver's counters and events, for a partial result.
type Counters<'s> = (&'s Statistics, &'s [SwitchEvent]);

fn counters<'s, M: DaeModel + ?Sized>(solver: &'s HybridSolver<'_, M>) -> Counters<'s> {
    (solver.statistics(), solver.events())
}

/// Marks `result` as the computed part of a failed run.
fn into_partial(
    mut result: RunResult,
    message: String,
    started: Instant,
    solver: Option<Counters<'_>>,
) -> Box<RunResult> {
    if let Some((statistics, events)) = solver {
        result.statistics = statistics.clone();
        result.events = events.to_vec();
    }
    result.wall_time = started.elapsed();
    result.failure = Some(message);
    Box::new(result)
}

/// The states whose absolute tolerance is at least as large as the largest magnitude they
/// reached: their error was not controlled at all (`--atol 1e300`), which the user must hear.
/// More than [`MAX_STATE_WARNINGS`] such states make one warning naming the first of them and
/// the count, so that a model of thousands of states does not print thousands of lines.
fn tolerance_warnings(result: &RunResult, atol: &[f64]) -> Vec<String> {
    let mut uncontrolled = Vec::new();
    for (i, name) in result.state_names.iter().enumerate() {
        let largest = result.y.iter().map(|y| y[i].abs()).fold(0.0, f64::max);
        if largest > 0.0 && atol[i] >= largest {
            uncontrolled.push((name, atol[i], largest));
        }
    }
    if uncontrolled.len() > MAX_STATE_WARNINGS {
        let first: Vec<String> = uncontrolled
            .iter()
            .take(MAX_STATE_WARNINGS)
            .map(|(name, _, _)| format!("`{name}`"))
            .collect();
        return vec![format!(
            "the absolute tolerance of {} states is not below the largest magnitude each reached \
             ({}, …): their error was not controlled; choose a smaller --atol, or --atol NAME=A \
             per state",
            uncontrolled.len(),
            first.join(", ")
        )];
    }
    uncontrolled
        .into_iter()
        .map(|(name, atol, largest)| {
            format!(
                "the absolute tolerance of `{name}` ({atol:e}) is not below the largest |{name}| reached ({largest:e}): its error was not controlled; choose a smaller --atol"
            )
        })
        .collect()
}

/// The most states [`tolerance_warnings`] names one by one.
const MAX_STATE_WARNINGS: usize = 5;

/// A short text summary of a run for the terminal: samples, final output values, statistics.
pub fn summary_text(result: &RunResult) -> String {
    let mut text = String::new();
    let _ = writeln!(
        text,
        "{}: {} samples over [0, {}] s in {:.3} s",
        result.settings.model_name,
        result.t.len(),
        result.settings.t_end,
        result.wall_time.as_secs_f64()
    );
    if let Some(last) = result.outputs.last() {
        for (name, value) in result.output_names.iter().zip(last) {
            let _ = writeln!(text, "  {name:<24} {value:.6e} (final)");
        }
    }
    let settings = &result.settings;
    let kappa = settings.tolerance_fraction;
    let _ = writeln!(
        text,
        "tolerances                 rtol {:e}, atol {:e}{}; each step's local error held to \
         {kappa} of them (rtol {:e}, atol {:e}; --tolerance-fraction 1 is SUNDIALS IDA's)",
        settings.rtol,
        settings.atol,
        if settings.atol_states.is_empty() {
            ""
        } else {
            " (and per state)"
        },
        kappa * settings.rtol,
        kappa * settings.atol,
    );
    let _ = writeln!(text, "{}", result.statistics);
    for warning in &result.warnings {
        let _ = writeln!(text, "warning: {warning}");
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_times_cover_the_interval_without_duplicating_the_end() {
        let times = output_times(0.5, 1e-4).expect("a small grid");
        assert_eq!(times.len(), 5001);
        assert_eq!(times[0], 0.0);
        assert_eq!(times[5000], 0.5);
        assert!(times.windows(2).all(|w| w[1] > w[0]));
        let uneven = output_times(0.25, 0.1).expect("a small grid");
        assert_eq!(uneven, vec![0.0, 0.1, 0.2, 0.25]);
    }

    #[test]
    fn a_huge_grid_is_refused() {
        let err = output_times(1e4, 1e-4).expect_err("1e8 samples");
        assert!(matches!(err, RunError::TooManySamples { .. }), "{err}");
    }
}
