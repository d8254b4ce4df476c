//! Parameter fitting (`lmc fit`): the free parameters of a model chosen so that its runs match
//! measured data ([`fit_data`]) or scalar targets of several runs ([`fit_targets`]), by
//! Levenberg–Marquardt with the forward sensitivities as the Jacobian.
//!
//! This module owns the residuals and their scaling, the parameter transform for bounds and
//! conditioning, the call of MINPACK's Levenberg–Marquardt (the `levenberg-marquardt` crate),
//! and the statistics of the result (standard errors, correlations, the warnings of an
//! ill-determined fit). It drives [`crate::run::simulate_at`]; it must not know the command
//! line, how a model was built, or how files are read (the caller passes a [`DataSet`] or
//! [`Target`]s already read).
//!
//! # Residuals
//!
//! - **Data**: r = (model − data)/s per column and sample, with s the column's scale
//!   ([`Weighting::Rms`]: the root mean square of the data column, so that every column counts
//!   alike whatever its unit; [`Weighting::None`]: 1). The Jacobian is the sensitivity column
//!   `d(COL)/d(P)` over the same scale.
//! - **Targets**: r = (metric − target)/σ with σ the target's standard uncertainty. The
//!   derivative of a peak is the sensitivity at the peak's time (the envelope theorem:
//!   d/dp max_t y(t, p) = ∂y/∂p(t*, p) where ∂y/∂t = 0); the peak is refined between samples
//!   by the parabola through the largest sample and its neighbours ([`crate::report::step_metrics`]),
//!   and its derivative is that parabola's value of the sensitivities at the vertex, exact for
//!   the refined value.
//!
//! # Parameters and bounds
//!
//! The minimiser works on u, one per free parameter: p = |p₀|·u without bounds (u starts at
//! ±1: every parameter has the same scale whatever its unit), p = lo + (hi − lo)(1 + sin u)/2
//! with bounds (the transform of MINUIT and lmfit: every u is feasible, and a parameter
//! approaches a bound only as u tends to ±π/2, where it stops moving). The start must lie
//! strictly inside its bounds.
//!
//! # Statistics
//!
//! At the fit, J is the Jacobian of r in the physical parameters; the covariance is
//! σ̂² (JᵀJ)⁻¹ with σ̂² = SSR/(m − n) for data (m residuals, n parameters); for targets the σ
//! are the uncertainties and σ̂² = 1. (JᵀJ)⁻¹ is computed from the singular values of J with
//! its columns scaled by |p|, singular values below [`SINGULAR_RATIO`] of the largest being
//! treated as zero (then the parameters in that direction have no standard error). A condition
//! number of the scaled JᵀJ above [`NEAR_SINGULAR_CONDITION`] or a correlation above
//! [`HIGH_CORRELATION`] in magnitude makes a warning naming the parameters.
//!
//! A run that fails at a trial point of the minimiser rejects that step (its residuals are
//! reported as huge); a run that fails at the start ends the fit with its error.

use std::fmt::Write as _;

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt, TerminationReason};
use lm_nalgebra::{DMatrix, DVector, Dyn, Owned};
use rayon::prelude::*;
use runtime::{DaeModel, SolveError};
use serde::{Serialize, Serializer};

use crate::report;
use crate::run::{self, RunError, RunResult, RunSettings};

/// Singular values of the scaled Jacobian below this fraction of the largest are zero: the
/// combination of parameters they belong to is not determined at all.
pub const SINGULAR_RATIO: f64 = 1e-12;

/// The condition number of the scaled JᵀJ above which the fit is reported as nearly singular.
pub const NEAR_SINGULAR_CONDITION: f64 = 1e10;

/// The magnitude of a correlation above which two parameters are reported as not determined
/// separately.
pub const HIGH_CORRELATION: f64 = 0.99;

/// One free parameter of a fit.
#[derive(Clone, Debug, PartialEq)]
pub struct FreeParameter {
    /// The model's parameter.
    pub name: String,
    /// Its bounds (lo, hi), if any: lo < start < hi.
    pub bounds: Option<(f64, f64)>,
}

/// How the columns of data are scaled in the residuals.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Weighting {
    /// By the root mean square of the data column.
    Rms,
    /// Not at all (the residuals in the columns' units).
    None,
}

/// Measured data: sample times and the columns to fit, by the model's state or output names.
#[derive(Clone, Debug, PartialEq)]
pub struct DataSet {
    /// The sample times (s), strictly increasing, from 0 on.
    pub t: Vec<f64>,
    /// The columns fitted: a state or output name and its samples, one per time.
    pub columns: Vec<(String, Vec<f64>)>,
}

/// A scalar of a run that a target prescribes.
#[derive(Clone, Debug, PartialEq)]
pub enum Metric {
    /// The largest value of a state or output over the run, refined between samples.
    Peak(String),
    /// `(peak − reference)/reference · 100`, with the reference an expression of the run's
    /// parameters (`60*f/p`): the paper's overshoot Mp.
    Overshoot {
        /// The state or output.
        column: String,
        /// The reference value.
        reference: Expr,
    },
    /// The value of a state or output at a time (s).
    ValueAt {
        /// The state or output.
        column: String,
        /// The time.
        t: f64,
    },
}

impl Metric {
    /// The state or output the metric measures.
    pub fn column(&self) -> &str {
        match self {
            Metric::Peak(column)
            | Metric::Overshoot { column, .. }
            | Metric::ValueAt { column, .. } => column,
        }
    }
}

/// One target of a target fit: a run (its parameter values), a metric of it, the value the
/// metric should have and its standard uncertainty.
#[derive(Clone, Debug, PartialEq)]
pub struct Target {
    /// Where it was read (`line 3`), for messages.
    pub origin: String,
    /// The run's parameter values (`f=20`), on top of the fit's `--set` values.
    pub sets: Vec<(String, f64)>,
    /// The metric as written.
    pub metric_text: String,
    /// The metric.
    pub metric: Metric,
    /// The value it should have.
    pub value: f64,
    /// Its standard uncertainty, positive (the residual is divided by it).
    pub sigma: f64,
}

/// An arithmetic expression of numbers and parameter names: `+ - * /`, parentheses, unary
/// minus.
#[derive(Clone, Debug, PartialEq)]
pub enum Expr {
    /// A number.
    Number(f64),
    /// A parameter of the model.
    Param(String),
    /// `-e`.
    Neg(Box<Expr>),
    /// `a op b` with op one of `+ - * /`.
    Binary(char, Box<Expr>, Box<Expr>),
}

impl Expr {
    /// Parses `text`; the error says what was expected where.
    pub fn parse(text: &str) -> Result<Expr, String> {
        let tokens = tokenize(text)?;
        let mut parser = ExprParser { tokens, at: 0 };
        let expr = parser.sum()?;
        if parser.at != parser.tokens.len() {
            return Err(format!(
                "`{text}`: unexpected `{}`",
                parser.tokens[parser.at]
            ));
        }
        Ok(expr)
    }

    /// The parameter names it uses.
    pub fn params(&self) -> Vec<&str> {
        match self {
            Expr::Number(_) => Vec::new(),
            Expr::Param(name) => vec![name.as_str()],
            Expr::Neg(e) => e.params(),
            Expr::Binary(_, a, b) => {
                let mut names = a.params();
                names.extend(b.params());
                names
            }
        }
    }

    /// Its value with the parameters' values from `params` (a name not there is NaN).
    pub fn eval(&self, params: &[(String, f64)]) -> f64 {
        match self {
            Expr::Number(v) => *v,
            Expr::Param(name) => params
                .iter()
                .find(|(n, _)| n == name)
                .map_or(f64::NAN, |(_, v)| *v),
            Expr::Neg(e) => -e.eval(params),
            Expr::Binary(op, a, b) => {
                let (a, b) = (a.eval(params), b.eval(params));
                match op {
                    '+' => a + b,
                    '-' => a - b,
                    '*' => a * b,
                    _ => a / b,
                }
            }
        }
    }
}

/// The tokens of an expression: numbers, names and the characters `+-*/()`.
fn tokenize(text: &str) -> Result<Vec<String>, String> {
    let chars: Vec<char> = text.chars().collect();
    let mut tokens = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c.is_whitespace() {
            i += 1;
        } else if "+-*/()".contains(c) {
            tokens.push(c.to_string());
            i += 1;
        } else if c.is_ascii_digit() || c == '.' {
            let start = i;
            while i < chars.len()
                && (chars[i].is_ascii_digit()
                    || chars[i] == '.'
                    || chars[i] == 'e'
                    || chars[i] == 'E'
                    || ((chars[i] == '-' || chars[i] == '+') && matches!(chars[i - 1], 'e' | 'E')))
            {
                i += 1;
            }
            tokens.push(chars[start..i].iter().collect());
        } else if c.is_alphabetic() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            tokens.push(chars[start..i].iter().collect());
        } else {
            return Err(format!("`{text}`: unexpected character `{c}`"));
        }
    }
    Ok(tokens)
}

/// A recursive-descent parser over the tokens.
struct ExprParser {
    tokens: Vec<String>,
    at: usize,
}

impl ExprParser {
    fn peek(&self) -> Option<&str> {
        self.tokens.get(self.at).map(String::as_str)
    }

    fn sum(&mut self) -> Result<Expr, String> {
        let mut left = self.product()?;
        while let Some(op @ ("+" | "-")) = self.peek() {
            let op = op.chars().next().unwrap_or('+');
            self.at += 1;
            left = Expr::Binary(op, Box::new(left), Box::new(self.product()?));
        }
        Ok(left)
    }

    fn product(&mut self) -> Result<Expr, String> {
        let mut left = self.unary()?;
        while let Some(op @ ("*" | "/")) = self.peek() {
            let op = op.chars().next().unwrap_or('*');
            self.at += 1;
            left = Expr::Binary(op, Box::new(left), Box::new(self.unary()?));
        }
        Ok(left)
    }

    fn unary(&mut self) -> Result<Expr, String> {
        match self.peek() {
            Some("-") => {
                self.at += 1;
                Ok(Expr::Neg(Box::new(self.unary()?)))
            }
            Some("(") => {
                self.at += 1;
                let inner = self.sum()?;
                if self.peek() != Some(")") {
                    return Err("expected `)`".to_string());
                }
                self.at += 1;
                Ok(inner)
            }
            Some(token) => {
                let token = token.to_string();
                self.at += 1;
                if token.starts_with(|c: char| c.is_ascii_digit() || c == '.') {
                    token
                        .parse()
                        .map(Expr::Number)
                        .map_err(|_| format!("`{token}` is not a number"))
                } else if token.starts_with(|c: char| c.is_alphabetic() || c == '_') {
                    Ok(Expr::Param(token))
                } else {
                    Err(format!("expected a number or a name, found `{token}`"))
                }
            }
            None => Err("expected a number or a name at the end".to_string()),
        }
    }
}

impl std::str::FromStr for Metric {
    type Err = String;

    /// `peak(COL)`, `overshoot(COL, REF)` or `value_at(COL, T)`.
    fn from_str(text: &str) -> Result<Metric, String> {
        let usage = "expected peak(COLUMN), overshoot(COLUMN, REFERENCE) or value_at(COLUMN, T)";
        let text = text.trim();
        let (name, rest) = text
            .split_once('(')
            .ok_or_else(|| format!("metric `{text}`: {usage}"))?;
        let args = rest
            .strip_suffix(')')
            .ok_or_else(|| format!("metric `{text}`: no closing `)`; {usage}"))?;
        let (column, arg) = match args.split_once(',') {
            Some((column, arg)) => (column.trim().to_string(), Some(arg.trim())),
            None => (args.trim().to_string(), None),
        };
        if column.is_empty() {
            return Err(format!("metric `{text}`: no column; {usage}"));
        }
        match (name.trim(), arg) {
            ("peak", None) => Ok(Metric::Peak(column)),
            ("overshoot", Some(reference)) => Ok(Metric::Overshoot {
                column,
                reference: Expr::parse(reference).map_err(|e| format!("metric `{text}`: {e}"))?,
            }),
            ("value_at", Some(t)) => {
                let t: f64 = t
                    .parse()
                    .map_err(|_| format!("metric `{text}`: the time `{t}` is not a number"))?;
                Ok(Metric::ValueAt { column, t })
            }
            _ => Err(format!("metric `{text}`: {usage}")),
        }
    }
}

/// The settings of a fit.
#[derive(Clone, Debug, PartialEq)]
pub struct FitSettings {
    /// The runs' settings (tolerances, `--set` values, t_end, every for target runs). A data
    /// fit samples at the data's times and ends at the last of them.
    pub run: RunSettings,
    /// The free parameters, started from the model's values after `run.sets`.
    pub free: Vec<FreeParameter>,
    /// The scaling of data columns.
    pub weighting: Weighting,
    /// The most model evaluations (each a run with sensitivities, or one per distinct run of a
    /// target fit) before the fit gives up.
    pub max_evaluations: usize,
    /// MINPACK's `ftol` and `xtol`: the fit has converged when the relative reduction of the
    /// sum of squares, or the relative size of the step, falls below it. Keep it above the
    /// solver's accuracy: the residuals carry the solver's error (about `rtol`), and below it
    /// the minimiser chases that noise until `max_evaluations` (default 1e-6).
    pub tolerance: f64,
}

/// Checks the parameter values of a run before it is made (`lmc fit` derives the model again
/// with them, so that a trial point the model file's checks refuse, such as an inductance
/// matrix that is not positive definite, is rejected in milliseconds instead of by a failing
/// run); the error says which check fails.
pub type CheckPoint<'a> = dyn Fn(&[(String, f64)]) -> Result<(), String> + Sync + 'a;

/// Why a fit could not be made or did not converge; every variant names the model's terms.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// A free parameter is not a parameter of the model.
    #[error("--free {name}: model `{model}` has no parameter `{name}`; its parameters are: {}", valid.join(", "))]
    UnknownParameter {
        /// The model.
        model: String,
        /// The name given.
        name: String,
        /// The model's parameters.
        valid: Vec<String>,
    },
    /// No free parameter, or one twice.
    #[error("{0}")]
    BadFree(String),
    /// A bound is malformed or does not contain the start.
    #[error(
        "--bounds {name}={lo}:{hi}: {problem} (the start is {start}; set another with --set {name}=VALUE)"
    )]
    BadBounds {
        /// The parameter.
        name: String,
        /// The lower bound.
        lo: f64,
        /// The upper bound.
        hi: f64,
        /// Its start value.
        start: f64,
        /// What is wrong.
        problem: &'static str,
    },
    /// A fitted column is not a state or output of the model.
    #[error("{what}: model `{model}` has no state or output `{name}`; it has: {}", valid.join(", "))]
    UnknownColumn {
        /// Where the name came from.
        what: String,
        /// The model.
        model: String,
        /// The name.
        name: String,
        /// The model's states and outputs.
        valid: Vec<String>,
    },
    /// The data or targets are unusable.
    #[error("{0}")]
    BadInput(String),
    /// The model has events after t₀: its sensitivities (the Jacobian) are not available.
    #[error(
        "cannot fit `{model}`: {source}\nhint: lmc fit needs the forward sensitivities, which are not yet available across the model's events (switch crossings after t = 0); fit over an interval before the first event, or with --set values that avoid it"
    )]
    Events {
        /// The model.
        model: String,
        /// The solver's error.
        source: SolveError,
    },
    /// The run at the start point failed.
    #[error("the run of `{model}` at the start point ({point}) failed: {message}")]
    StartRun {
        /// The model.
        model: String,
        /// The start values.
        point: String,
        /// The failure, with its causes.
        message: String,
    },
}

/// The result of a fit.
#[derive(Clone, Debug)]
pub struct FitReport {
    /// The model's name.
    pub model: String,
    /// `data` or `targets`.
    pub kind: &'static str,
    /// The free parameters' start and fitted values and standard errors.
    pub parameters: Vec<FittedParameter>,
    /// The correlation matrix of the fitted parameters (NaN where undefined), in the order of
    /// `parameters`.
    pub correlation: Vec<Vec<f64>>,
    /// ‖r‖ at the fit (scaled residuals).
    pub residual_norm: f64,
    /// ‖r‖ at the start.
    pub start_residual_norm: f64,
    /// The number of residuals m.
    pub residuals: usize,
    /// σ̂² of the covariance (see the module documentation).
    pub sigma2: f64,
    /// The condition number of the scaled JᵀJ at the fit (infinite when singular).
    pub condition_number: f64,
    /// The minimiser's iterations (Jacobian evaluations).
    pub iterations: usize,
    /// The model runs made.
    pub model_runs: usize,
    /// Whether the minimiser converged.
    pub converged: bool,
    /// Why it stopped, in words.
    pub termination: String,
    /// What the fit found questionable (ill-determined parameters, runs that failed).
    pub warnings: Vec<String>,
    /// Per data column: its scale and the RMS of model − data before and after (data fits).
    pub columns: Vec<ColumnFit>,
    /// Per target: its metric before and after (target fits).
    pub targets: Vec<TargetFit>,
    /// The fitted run (data fits; without sensitivity columns), for `--out`.
    pub fitted_run: Option<RunResult>,
}

/// One fitted parameter.
#[derive(Clone, Debug, Serialize)]
pub struct FittedParameter {
    /// Its name.
    #[serde(skip)]
    pub name: String,
    /// The fitted value.
    pub value: f64,
    /// Its standard error (infinite, `null` in JSON, when the fit does not determine it).
    pub std_error: f64,
    /// The start value.
    pub start: f64,
    /// Its bounds.
    pub bounds: Option<(f64, f64)>,
}

/// One data column of a fit.
#[derive(Clone, Debug, Serialize)]
pub struct ColumnFit {
    /// The state or output.
    pub name: String,
    /// The scale its residuals are divided by.
    pub scale: f64,
    /// RMS of model − data at the start.
    pub start_rms_error: f64,
    /// RMS of model − data at the fit.
    pub rms_error: f64,
}

/// One target of a fit.
#[derive(Clone, Debug, Serialize)]
pub struct TargetFit {
    /// Where it was read.
    pub origin: String,
    /// The run's parameter values.
    pub sets: String,
    /// The metric as written.
    pub metric: String,
    /// The target value.
    pub target: f64,
    /// Its uncertainty.
    pub sigma: f64,
    /// The metric at the start.
    pub start_value: f64,
    /// The metric at the fit.
    pub value: f64,
}

/// One evaluation of the residuals: r, ∂r/∂p (m rows of n, physical parameters) and what the
/// report needs of it.
struct Evaluation<X> {
    residuals: Vec<f64>,
    jacobian: Vec<Vec<f64>>,
    extra: X,
}

/// The map from the minimiser's u to a parameter (see the module documentation).
#[derive(Clone, Copy, Debug)]
enum Transform {
    Scaled(f64),
    Bounded(f64, f64),
}

impl Transform {
    fn u_to_param(self, u: f64) -> f64 {
        match self {
            Transform::Scaled(s) => s * u,
            Transform::Bounded(lo, hi) => lo + (hi - lo) * (1.0 + u.sin()) / 2.0,
        }
    }

    fn param_to_u(self, p: f64) -> f64 {
        match self {
            Transform::Scaled(s) => p / s,
            Transform::Bounded(lo, hi) => {
                (2.0 * (p - lo) / (hi - lo) - 1.0).clamp(-1.0, 1.0).asin()
            }
        }
    }

    fn derivative(self, u: f64) -> f64 {
        match self {
            Transform::Scaled(s) => s,
            Transform::Bounded(lo, hi) => (hi - lo) / 2.0 * u.cos(),
        }
    }
}

/// A function from the physical parameters to an evaluation, or the run's failure in words.
type Evaluate<'e, X> = dyn FnMut(&[f64]) -> Result<Evaluation<X>, String> + 'e;

/// One distinct run of a target fit: its `sets` and the indices of its targets.
pub type TargetRun = (Vec<(String, f64)>, Vec<usize>);

/// The problem the minimiser sees: u ↦ r, with the evaluation at the current u cached.
struct Problem<'e, X> {
    evaluate: &'e mut Evaluate<'e, X>,
    names: &'e [String],
    transforms: Vec<Transform>,
    u: Vec<f64>,
    current: Option<Evaluation<X>>,
    /// The evaluation with the smallest ‖r‖ so far and its parameters.
    best: Option<(Vec<f64>, f64, Evaluation<X>)>,
    m: usize,
    evaluations: usize,
    /// The Jacobians handed out: the minimiser's iterations (`jacobian` takes `&self`).
    jacobians: std::cell::Cell<usize>,
    failures: Vec<String>,
}

impl<X: Clone> Problem<'_, X> {
    fn params_of(&self, u: &[f64]) -> Vec<f64> {
        self.transforms
            .iter()
            .zip(u)
            .map(|(t, &u)| t.u_to_param(u))
            .collect()
    }

    fn run(&mut self) {
        let p = self.params_of(&self.u);
        self.evaluations += 1;
        match (self.evaluate)(&p) {
            Ok(evaluation) => {
                let norm = norm(&evaluation.residuals);
                if self.best.as_ref().is_none_or(|(_, best, _)| norm < *best) {
                    self.best = Some((
                        p,
                        norm,
                        Evaluation {
                            residuals: evaluation.residuals.clone(),
                            jacobian: evaluation.jacobian.clone(),
                            extra: evaluation.extra.clone(),
                        },
                    ));
                }
                self.current = Some(evaluation);
            }
            Err(message) => {
                let point = describe_point(self.names, &p);
                self.failures.push(format!("at {point}: {message}"));
                self.current = None;
            }
        }
    }
}

impl<X: Clone> LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_, X> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.u = x.iter().copied().collect();
        self.run();
    }

    fn params(&self) -> DVector<f64> {
        DVector::from_vec(self.u.clone())
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        match &self.current {
            Some(evaluation) => Some(DVector::from_vec(evaluation.residuals.clone())),
            // A failed run: residuals so large that the step is rejected and the trust region
            // shrinks (MINPACK takes a norm more than 10 times the current one as a failure).
            None => Some(DVector::from_element(
                self.m,
                1e100 / (self.m.max(1) as f64).sqrt(),
            )),
        }
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let evaluation = self.current.as_ref()?;
        let n = self.u.len();
        let dp_du: Vec<f64> = self
            .transforms
            .iter()
            .zip(&self.u)
            .map(|(t, &u)| t.derivative(u))
            .collect();
        self.jacobians.set(self.jacobians.get() + 1);
        Some(DMatrix::from_fn(evaluation.jacobian.len(), n, |i, j| {
            evaluation.jacobian[i][j] * dp_du[j]
        }))
    }
}

fn norm(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// `R = 3.2, L_s = 0.0015`.
fn describe_point(names: &[String], p: &[f64]) -> String {
    names
        .iter()
        .zip(p)
        .map(|(n, v)| format!("{n} = {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// What the generic driver returns besides the evaluation at the best point.
struct Minimised<X> {
    start: Vec<f64>,
    start_evaluation: Evaluation<X>,
    best: Vec<f64>,
    best_evaluation: Evaluation<X>,
    iterations: usize,
    evaluations: usize,
    converged: bool,
    termination: String,
    failures: Vec<String>,
}

/// Checks the free parameters against the model and returns their start values and transforms.
fn prepare_free(
    model: &mut dyn DaeModel,
    settings: &FitSettings,
) -> Result<(Vec<f64>, Vec<Transform>), FitError> {
    let name = &settings.run.model_name;
    if settings.free.is_empty() {
        return Err(FitError::BadFree(
            "--free names no parameter; give the parameters to fit, e.g. --free R,L_s".into(),
        ));
    }
    if !(settings.tolerance > 0.0 && settings.tolerance < 1.0) {
        return Err(FitError::BadInput(format!(
            "--tolerance {}: must lie in (0, 1), e.g. 1e-6",
            settings.tolerance
        )));
    }
    if settings.max_evaluations == 0 {
        return Err(FitError::BadInput(
            "--max-evaluations 0: the fit needs at least one evaluation".into(),
        ));
    }
    let mut start = Vec::new();
    let mut transforms = Vec::new();
    run::apply_sets(model, name, &settings.run.sets)
        .map_err(|e| FitError::BadInput(e.to_string()))?;
    for (i, free) in settings.free.iter().enumerate() {
        if settings.free[..i].iter().any(|f| f.name == free.name) {
            return Err(FitError::BadFree(format!(
                "--free names `{}` twice; give it once",
                free.name
            )));
        }
        let Some(idx) = model.info().param_index(&free.name) else {
            return Err(FitError::UnknownParameter {
                model: name.clone(),
                name: free.name.clone(),
                valid: run::param_names(model),
            });
        };
        let p0 = model.param(idx);
        let transform = match free.bounds {
            None => Transform::Scaled(if p0 == 0.0 { 1.0 } else { p0.abs() }),
            Some((lo, hi)) => {
                let bad = |problem| FitError::BadBounds {
                    name: free.name.clone(),
                    lo,
                    hi,
                    start: p0,
                    problem,
                };
                if !(lo.is_finite() && hi.is_finite()) {
                    return Err(bad("the bounds must be finite"));
                }
                if lo >= hi {
                    return Err(bad("the lower bound must be below the upper"));
                }
                if !(lo < p0 && p0 < hi) {
                    return Err(bad("the start value must lie strictly inside the bounds"));
                }
                Transform::Bounded(lo, hi)
            }
        };
        start.push(p0);
        transforms.push(transform);
    }
    Ok((start, transforms))
}

/// Runs the minimiser on `evaluate` from `start`.
fn minimise<X: Clone>(
    evaluate: &mut Evaluate<'_, X>,
    names: &[String],
    start: &[f64],
    transforms: Vec<Transform>,
    (max_evaluations, tolerance): (usize, f64),
    start_error: &dyn Fn(String) -> FitError,
) -> Result<Minimised<X>, FitError> {
    let start_evaluation = evaluate(start).map_err(start_error)?;
    let m = start_evaluation.residuals.len();
    let u0: Vec<f64> = transforms
        .iter()
        .zip(start)
        .map(|(t, &p)| t.param_to_u(p))
        .collect();
    let n = start.len();
    let mut problem = Problem {
        evaluate,
        names,
        transforms,
        u: u0,
        current: Some(Evaluation {
            residuals: start_evaluation.residuals.clone(),
            jacobian: start_evaluation.jacobian.clone(),
            extra: start_evaluation.extra.clone(),
        }),
        best: None,
        m,
        evaluations: 1,
        jacobians: std::cell::Cell::new(0),
        failures: Vec::new(),
    };
    problem.best = Some((
        start.to_vec(),
        norm(&start_evaluation.residuals),
        Evaluation {
            residuals: start_evaluation.residuals.clone(),
            jacobian: start_evaluation.jacobian.clone(),
            extra: start_evaluation.extra.clone(),
        },
    ));
    // MINPACK counts evaluations against patience·(n + 1).
    let patience = max_evaluations.div_ceil(n + 1).max(1);
    let (problem, report) = LevenbergMarquardt::new()
        .with_patience(patience)
        .with_ftol(tolerance)
        .with_xtol(tolerance)
        .minimize(problem);
    let iterations = problem.jacobians.get();
    let converged = report.termination.was_successful()
        || matches!(
            report.termination,
            TerminationReason::NoImprovementPossible(_)
        );
    let termination = match &report.termination {
        TerminationReason::Converged { ftol: true, .. } => {
            format!("converged: the relative reduction of the sum of squares is below {tolerance:e}")
        }
        TerminationReason::Converged { .. } => {
            format!("converged: the relative change of the parameters is below {tolerance:e}")
        }
        TerminationReason::Orthogonal => {
            "converged: the residuals are orthogonal to the Jacobian's columns (the gradient is zero)".to_string()
        }
        TerminationReason::ResidualsZero => "converged: the residuals are zero".to_string(),
        TerminationReason::NoImprovementPossible(what) => format!(
            "converged to the accuracy of the arithmetic: no further reduction is possible ({what} at machine precision)"
        ),
        TerminationReason::LostPatience => format!(
            "not converged: the limit of {max_evaluations} model evaluations was reached"
        ),
        other => format!("not converged: the minimiser stopped ({other:?})"),
    };
    let (best, _, best_evaluation) = problem.best.expect("the start point was evaluated");
    let failures = problem.failures;
    Ok(Minimised {
        start: start.to_vec(),
        start_evaluation,
        best,
        best_evaluation,
        iterations,
        evaluations: problem.evaluations,
        converged,
        termination,
        failures,
    })
}

/// The statistics of the fit at `p` from the Jacobian there.
struct Statistics {
    std_errors: Vec<f64>,
    correlation: Vec<Vec<f64>>,
    condition_number: f64,
    warnings: Vec<String>,
}

fn statistics(names: &[String], p: &[f64], jacobian: &[Vec<f64>], sigma2: f64) -> Statistics {
    let (m, n) = (jacobian.len(), p.len());
    let scale: Vec<f64> = p
        .iter()
        .map(|&v| if v == 0.0 { 1.0 } else { v.abs() })
        .collect();
    let js = DMatrix::from_fn(m, n, |i, j| jacobian[i][j] * scale[j]);
    let mut warnings = Vec::new();
    if m < n {
        warnings.push(format!(
            "there are fewer residuals ({m}) than free parameters ({n}): the fit cannot determine them all"
        ));
    }
    // Thin SVD of the m×n scaled Jacobian; for m < n it has min(m, n) singular values and the
    // parameters' remaining directions are undetermined.
    let svd = js.svd(false, true);
    let v_t = svd.v_t.expect("V was asked for");
    let sv = svd.singular_values;
    let largest = sv.iter().fold(0.0_f64, |a, &b| a.max(b));
    let k = sv.len();
    let mut cov = DMatrix::<f64>::zeros(n, n);
    let mut null_directions: Vec<Vec<f64>> = Vec::new();
    for r in 0..k {
        if largest > 0.0 && sv[r] > SINGULAR_RATIO * largest {
            let w = 1.0 / (sv[r] * sv[r]);
            for a in 0..n {
                for b in 0..n {
                    cov[(a, b)] += w * v_t[(r, a)] * v_t[(r, b)];
                }
            }
        } else {
            null_directions.push((0..n).map(|a| v_t[(r, a)]).collect());
        }
    }
    let smallest = if k < n {
        0.0
    } else {
        sv.iter().fold(f64::INFINITY, |a, &b| a.min(b))
    };
    let condition_number = if smallest > 0.0 {
        (largest / smallest).powi(2)
    } else {
        f64::INFINITY
    };
    // Parameters with a component in an undetermined direction have no standard error. With
    // m < n the directions missing from the thin SVD are undetermined too: a parameter is
    // determined only if the retained directions span it.
    let mut undetermined = vec![false; n];
    for a in 0..n {
        let spanned: f64 = (0..k)
            .filter(|&r| largest > 0.0 && sv[r] > SINGULAR_RATIO * largest)
            .map(|r| v_t[(r, a)].powi(2))
            .sum();
        if spanned < 1.0 - 1e-6 {
            undetermined[a] = true;
        }
    }
    let std_errors: Vec<f64> = (0..n)
        .map(|a| {
            if undetermined[a] {
                f64::INFINITY
            } else {
                scale[a] * (sigma2 * cov[(a, a)]).sqrt()
            }
        })
        .collect();
    // The projector on the undetermined directions, I − Σ v vᵀ over the retained ones.
    let mut null_projector = DMatrix::<f64>::identity(n, n);
    for r in (0..k).filter(|&r| largest > 0.0 && sv[r] > SINGULAR_RATIO * largest) {
        for a in 0..n {
            for b in 0..n {
                null_projector[(a, b)] -= v_t[(r, a)] * v_t[(r, b)];
            }
        }
    }
    // The correlations are the limit of those of (JᵀJ + εI)⁻¹ as ε → 0: between two
    // undetermined parameters that of the undetermined directions (the covariance grows as
    // 1/ε along them), between an undetermined and a determined one zero, and between two
    // determined ones that of the pseudo-inverse.
    let correlation: Vec<Vec<f64>> = (0..n)
        .map(|a| {
            (0..n)
                .map(|b| {
                    if a == b {
                        return 1.0;
                    }
                    let (c, d) = match (undetermined[a], undetermined[b]) {
                        (true, true) => (
                            null_projector[(a, b)],
                            (null_projector[(a, a)] * null_projector[(b, b)]).sqrt(),
                        ),
                        (false, false) => (cov[(a, b)], (cov[(a, a)] * cov[(b, b)]).sqrt()),
                        _ => (0.0, 1.0),
                    };
                    if d > 0.0 { c / d } else { f64::NAN }
                })
                .collect()
        })
        .collect();
    // The direction of the smallest singular value, in parameters relative to their values.
    let weakest = if k == n && k > 0 {
        let r = (0..k).min_by(|&a, &b| sv[a].total_cmp(&sv[b])).unwrap_or(0);
        Some((0..n).map(|a| v_t[(r, a)]).collect::<Vec<f64>>())
    } else {
        null_directions.first().cloned()
    };
    let combination = |direction: &[f64]| {
        let mut terms: Vec<(usize, f64)> = direction
            .iter()
            .copied()
            .enumerate()
            .filter(|(_, c)| c.abs() > 0.05)
            .collect();
        terms.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
        terms
            .iter()
            .map(|&(a, c)| format!("{c:+.3}·Δ{0}/|{0}|", names[a]))
            .collect::<Vec<_>>()
            .join(" ")
    };
    if condition_number > NEAR_SINGULAR_CONDITION {
        let direction = weakest.unwrap_or_default();
        let involved: Vec<&str> = direction
            .iter()
            .enumerate()
            .filter(|(_, c)| c.abs() > 0.05)
            .map(|(a, _)| names[a].as_str())
            .collect();
        warnings.push(format!(
            "JᵀJ is {}singular (condition number {condition_number:.3e} with the parameters scaled by their values): the data do not determine {} separately; the combination {} is (nearly) free{}",
            if condition_number.is_finite() { "nearly " } else { "" },
            join_and(&involved),
            combination(&direction),
            if condition_number.is_finite() {
                "; its standard errors are not meaningful"
            } else {
                "; the parameters in it have no standard error"
            }
        ));
    }
    for a in 0..n {
        for b in a + 1..n {
            let c = correlation[a][b];
            if c.abs() > HIGH_CORRELATION {
                warnings.push(format!(
                    "the data do not determine {} and {} separately (correlation {c:+.4})",
                    names[a], names[b]
                ));
            }
        }
    }
    Statistics {
        std_errors,
        correlation,
        condition_number,
        warnings,
    }
}

/// `a`, `a and b`, `a, b and c`.
fn join_and(names: &[&str]) -> String {
    match names {
        [] => "all parameters".to_string(),
        [one] => one.to_string(),
        [init @ .., last] => format!("{} and {last}", init.join(", ")),
    }
}

/// The `--set` values of a run with the free parameters at `p`: the fit's own sets (without
/// the free parameters and the run's own names), the run's, then the free parameters.
fn merged_sets(
    base: &[(String, f64)],
    run_sets: &[(String, f64)],
    names: &[String],
    p: &[f64],
) -> Vec<(String, f64)> {
    let mut sets: Vec<(String, f64)> = base
        .iter()
        .filter(|(n, _)| !names.contains(n) && !run_sets.iter().any(|(r, _)| r == n))
        .cloned()
        .collect();
    sets.extend(run_sets.iter().cloned());
    sets.extend(names.iter().cloned().zip(p.iter().copied()));
    sets
}

/// A run's error as one line, with the event error turned into [`FitError::Events`] by the
/// caller.
fn is_event_error(error: &RunError) -> bool {
    matches!(
        error,
        RunError::Solve {
            source: SolveError::SensitivitiesAcrossEvent { .. },
            ..
        }
    )
}

fn start_error(
    model: &str,
    names: &[String],
    start: &[f64],
) -> impl Fn(String) -> FitError + use<> {
    let model = model.to_string();
    let point = describe_point(names, start);
    move |message| FitError::StartRun {
        model: model.clone(),
        point: point.clone(),
        message,
    }
}

/// The model's states and outputs, for messages.
fn valid_columns(model: &dyn DaeModel) -> Vec<String> {
    run::column_names(model.info())
}

/// Fits the free parameters of `model` to `data`. `check`, when given, vets each point's
/// parameter values before its run ([`CheckPoint`]).
///
/// # Errors
/// Bad free parameters, bounds or columns, data that are not finite or not sorted, a model
/// with events (no sensitivities), or a failed run at the start. A fit that does not converge
/// is not an error: the report says so ([`FitReport::converged`]) and holds the best point.
pub fn fit_data(
    model: &mut dyn DaeModel,
    settings: &FitSettings,
    data: &DataSet,
    check: Option<&CheckPoint<'_>>,
) -> Result<FitReport, FitError> {
    let model_name = settings.run.model_name.clone();
    let (start, transforms) = prepare_free(model, settings)?;
    let names: Vec<String> = settings.free.iter().map(|f| f.name.clone()).collect();
    if data.columns.is_empty() {
        return Err(FitError::BadInput(
            "no column to fit: give --columns NAME,… with names of the model's states or outputs"
                .into(),
        ));
    }
    let valid = valid_columns(model);
    let mut scales = Vec::new();
    for (name, values) in &data.columns {
        if !valid.contains(name) {
            return Err(FitError::UnknownColumn {
                what: format!("data column `{name}`"),
                model: model_name.clone(),
                name: name.clone(),
                valid: valid.clone(),
            });
        }
        if values.len() != data.t.len() {
            return Err(FitError::BadInput(format!(
                "data column `{name}` has {} values for {} times",
                values.len(),
                data.t.len()
            )));
        }
        if let Some(k) = values.iter().position(|v| !v.is_finite()) {
            return Err(FitError::BadInput(format!(
                "data column `{name}` is {} at t = {} (sample {k}): every fitted value must be finite",
                values[k], data.t[k]
            )));
        }
        let scale = match settings.weighting {
            Weighting::None => 1.0,
            Weighting::Rms => {
                let rms = (values.iter().map(|v| v * v).sum::<f64>() / values.len() as f64).sqrt();
                if rms > 0.0 {
                    rms
                } else {
                    return Err(FitError::BadInput(format!(
                        "data column `{name}` is zero throughout, so it has no RMS to scale by; use --weights none"
                    )));
                }
            }
        };
        scales.push(scale);
    }
    let Some(&t_last) = data.t.last() else {
        return Err(FitError::BadInput("the data have no rows".into()));
    };
    if t_last <= 0.0 {
        return Err(FitError::BadInput(
            "the data's last time is not after t = 0: there is nothing to fit".into(),
        ));
    }
    let mut run_settings = settings.run.clone();
    run_settings.t_end = t_last;
    let base_sets = settings.run.sets.clone();
    let mut fatal: Option<FitError> = None;
    let mut evaluate = |p: &[f64]| -> Result<Evaluation<RunResult>, String> {
        let mut s = run_settings.clone();
        s.sets = merged_sets(&base_sets, &[], &names, p);
        if let Some(check) = check {
            check(&s.sets).map_err(|e| format!("the model's checks refuse it: {e}"))?;
        }
        let result = match run::simulate_at(model, &s, &data.t, &names, None) {
            Ok(result) => result,
            Err(error) => {
                let message = error_chain(&error);
                if is_event_error(&error)
                    && let RunError::Solve { source, .. } = error
                {
                    fatal.get_or_insert(FitError::Events {
                        model: s.model_name.clone(),
                        source,
                    });
                }
                return Err(message);
            }
        };
        let mut residuals = Vec::with_capacity(data.t.len() * data.columns.len());
        let mut jacobian = Vec::with_capacity(residuals.capacity());
        for ((name, values), scale) in data.columns.iter().zip(&scales) {
            let y = result.column(name).ok_or("a fitted column vanished")?;
            let sens: Vec<Vec<f64>> = names
                .iter()
                .map(|q| {
                    result
                        .column(&format!("d({name})/d({q})"))
                        .unwrap_or_default()
                })
                .collect();
            for k in 0..values.len() {
                residuals.push((y[k] - values[k]) / scale);
                jacobian.push(sens.iter().map(|s| s[k] / scale).collect());
            }
        }
        Ok(Evaluation {
            residuals,
            jacobian,
            extra: result,
        })
    };
    let on_start_failure = start_error(&model_name, &names, &start);
    let outcome = minimise(
        &mut evaluate,
        &names,
        &start,
        transforms,
        (settings.max_evaluations, settings.tolerance),
        &on_start_failure,
    );
    if let Some(fatal) = fatal {
        return Err(fatal);
    }
    let outcome = outcome?;
    let m = outcome.best_evaluation.residuals.len();
    let n = names.len();
    let ssr: f64 = outcome
        .best_evaluation
        .residuals
        .iter()
        .map(|r| r * r)
        .sum();
    let mut warnings = Vec::new();
    let sigma2 = if m > n {
        ssr / (m - n) as f64
    } else {
        warnings.push(format!(
            "{m} residuals for {n} parameters leave no degree of freedom to estimate σ̂²: the standard errors assume σ̂² = 1"
        ));
        1.0
    };
    let stats = statistics(
        &names,
        &outcome.best,
        &outcome.best_evaluation.jacobian,
        sigma2,
    );
    let rms = |evaluation: &Evaluation<RunResult>, c: usize, scale: f64| {
        let k = data.t.len();
        let r = &evaluation.residuals[c * k..(c + 1) * k];
        scale * (r.iter().map(|v| v * v).sum::<f64>() / k as f64).sqrt()
    };
    let columns = data
        .columns
        .iter()
        .enumerate()
        .map(|(c, (name, _))| ColumnFit {
            name: name.clone(),
            scale: scales[c],
            start_rms_error: rms(&outcome.start_evaluation, c, scales[c]),
            rms_error: rms(&outcome.best_evaluation, c, scales[c]),
        })
        .collect();
    let mut fitted_run = outcome.best_evaluation.extra.clone();
    fitted_run.sensitivity_params.clear();
    fitted_run.sensitivities.clear();
    Ok(finish(
        model_name,
        "data",
        settings,
        &names,
        outcome,
        stats,
        sigma2,
        warnings,
        columns,
        Vec::new(),
        Some(fitted_run),
    ))
}

/// An error with its causes, on one line (`a: b: c`).
fn error_chain(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut source = error.source();
    while let Some(s) = source {
        let _ = write!(text, ": {s}");
        source = s.source();
    }
    text
}

#[allow(clippy::too_many_arguments)]
fn finish<X>(
    model: String,
    kind: &'static str,
    settings: &FitSettings,
    names: &[String],
    outcome: Minimised<X>,
    stats: Statistics,
    sigma2: f64,
    mut warnings: Vec<String>,
    columns: Vec<ColumnFit>,
    targets: Vec<TargetFit>,
    fitted_run: Option<RunResult>,
) -> FitReport {
    warnings.extend(stats.warnings);
    if !outcome.failures.is_empty() {
        warnings.push(format!(
            "{} trial point(s) of the minimiser failed to run and were rejected; the first: {}",
            outcome.failures.len(),
            outcome.failures[0]
        ));
    }
    let parameters = names
        .iter()
        .enumerate()
        .map(|(j, name)| FittedParameter {
            name: name.clone(),
            value: outcome.best[j],
            std_error: stats.std_errors[j],
            start: outcome.start[j],
            bounds: settings.free[j].bounds,
        })
        .collect();
    FitReport {
        model,
        kind,
        parameters,
        correlation: stats.correlation,
        residual_norm: norm(&outcome.best_evaluation.residuals),
        start_residual_norm: norm(&outcome.start_evaluation.residuals),
        residuals: outcome.best_evaluation.residuals.len(),
        sigma2,
        condition_number: stats.condition_number,
        iterations: outcome.iterations,
        model_runs: outcome.evaluations,
        converged: outcome.converged,
        termination: outcome.termination,
        warnings,
        columns,
        targets,
        fitted_run,
    }
}

/// The distinct runs of a target fit (targets with the same `sets` share one), in first-seen
/// order: each run's sets and the indices of its targets.
pub fn target_runs(targets: &[Target]) -> Vec<TargetRun> {
    let mut runs: Vec<TargetRun> = Vec::new();
    for (i, target) in targets.iter().enumerate() {
        match runs.iter_mut().find(|(sets, _)| *sets == target.sets) {
            Some((_, members)) => members.push(i),
            None => runs.push((target.sets.clone(), vec![i])),
        }
    }
    runs
}

/// A metric of one run and its derivative with respect to each free parameter.
fn metric_of(
    result: &RunResult,
    target: &Target,
    names: &[String],
) -> Result<(f64, Vec<f64>), String> {
    let column = target.metric.column();
    let y = result
        .column(column)
        .ok_or_else(|| format!("no column `{column}`"))?;
    let sens: Vec<Vec<f64>> = names
        .iter()
        .map(|q| {
            result
                .column(&format!("d({column})/d({q})"))
                .unwrap_or_default()
        })
        .collect();
    let peak = || -> (f64, Vec<f64>) {
        let metrics = report::step_metrics(&result.t, &y, 1.0, (0.0, 0.0), 0.0);
        let k = y
            .iter()
            .enumerate()
            .filter(|(_, v)| !v.is_nan())
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map_or(0, |(k, _)| k);
        // The parabola's Lagrange weights at the vertex: the refined peak is Σ wᵢ yᵢ, and by
        // the envelope theorem its derivative is Σ wᵢ ∂yᵢ/∂p.
        let weights: Vec<(usize, f64)> = if k > 0 && k + 1 < y.len() {
            let ts = [result.t[k - 1], result.t[k], result.t[k + 1]];
            let at = metrics.peak_time;
            (0..3)
                .map(|i| {
                    let mut w = 1.0;
                    for j in 0..3 {
                        if j != i {
                            w *= (at - ts[j]) / (ts[i] - ts[j]);
                        }
                    }
                    (k - 1 + i, w)
                })
                .collect()
        } else {
            vec![(k, 1.0)]
        };
        let gradient = sens
            .iter()
            .map(|s| weights.iter().map(|&(i, w)| w * s[i]).sum())
            .collect();
        (metrics.peak, gradient)
    };
    match &target.metric {
        Metric::Peak(_) => Ok(peak()),
        Metric::Overshoot { reference, .. } => {
            let reference = reference.eval(&result.params);
            if !(reference.is_finite() && reference != 0.0) {
                return Err(format!(
                    "the reference of `{}` is {reference}",
                    target.metric_text
                ));
            }
            let (value, gradient) = peak();
            Ok((
                (value - reference) / reference * 100.0,
                gradient.iter().map(|g| g / reference * 100.0).collect(),
            ))
        }
        Metric::ValueAt { t, .. } => {
            let k = result
                .t
                .iter()
                .position(|s| s == t)
                .ok_or_else(|| format!("no sample at t = {t}"))?;
            Ok((y[k], sens.iter().map(|s| s[k]).collect()))
        }
    }
}

/// Fits the free parameters so that the metrics of the targets' runs take the target values.
/// `models` holds one fresh model per distinct run ([`target_runs`]); the runs of one
/// evaluation are made in parallel.
///
/// # Errors
/// As [`fit_data`]; also a target whose metric names no state or output, whose reference uses
/// a free parameter or no parameter of the model, whose time is outside the run, or whose sets
/// name a free parameter.
///
/// # Panics
/// If `models` does not hold one model per distinct run (a caller's bug).
pub fn fit_targets(
    mut models: Vec<Box<dyn DaeModel + Send>>,
    settings: &FitSettings,
    targets: &[Target],
    check: Option<&CheckPoint<'_>>,
) -> Result<FitReport, FitError> {
    let runs = target_runs(targets);
    assert_eq!(models.len(), runs.len(), "one model per distinct run");
    let model_name = settings.run.model_name.clone();
    if targets.is_empty() {
        return Err(FitError::BadInput("the target file has no target".into()));
    }
    let (start, transforms) = prepare_free(models[0].as_mut(), settings)?;
    let names: Vec<String> = settings.free.iter().map(|f| f.name.clone()).collect();
    let valid = valid_columns(models[0].as_ref());
    let params = run::param_names(models[0].as_ref());
    let mut extra_times: Vec<Vec<f64>> = vec![Vec::new(); runs.len()];
    for (r, (_, members)) in runs.iter().enumerate() {
        for &i in members {
            let target = &targets[i];
            let column = target.metric.column();
            if !valid.iter().any(|v| v == column) {
                return Err(FitError::UnknownColumn {
                    what: format!("{}: metric `{}`", target.origin, target.metric_text),
                    model: model_name.clone(),
                    name: column.to_string(),
                    valid: valid.clone(),
                });
            }
            for (set, _) in &target.sets {
                if names.contains(set) {
                    return Err(FitError::BadInput(format!(
                        "{}: the run sets `{set}`, which is a free parameter of the fit",
                        target.origin
                    )));
                }
                if !params.contains(set) {
                    return Err(FitError::BadInput(format!(
                        "{}: model `{model_name}` has no parameter `{set}`; its parameters are: {}",
                        target.origin,
                        params.join(", ")
                    )));
                }
            }
            if let Metric::Overshoot { reference, .. } = &target.metric {
                for used in reference.params() {
                    if names.iter().any(|n| n == used) {
                        return Err(FitError::BadInput(format!(
                            "{}: the reference of `{}` uses the free parameter `{used}`; a reference must be fixed",
                            target.origin, target.metric_text
                        )));
                    }
                    if !params.iter().any(|p| p == used) {
                        return Err(FitError::BadInput(format!(
                            "{}: the reference of `{}` uses `{used}`, which is not a parameter of `{model_name}`; its parameters are: {}",
                            target.origin,
                            target.metric_text,
                            params.join(", ")
                        )));
                    }
                }
            }
            if let Metric::ValueAt { t, .. } = target.metric {
                if !(t >= 0.0 && t <= settings.run.t_end) {
                    return Err(FitError::BadInput(format!(
                        "{}: `{}` asks for t = {t}, outside the run's [0, {}] (--t-end)",
                        target.origin, target.metric_text, settings.run.t_end
                    )));
                }
                extra_times[r].push(t);
            }
            if !(target.value.is_finite() && target.sigma.is_finite() && target.sigma > 0.0) {
                return Err(FitError::BadInput(format!(
                    "{}: the target must be finite and sigma positive and finite (got {} and {})",
                    target.origin, target.value, target.sigma
                )));
            }
        }
    }
    // Each run samples the grid of `every` and its targets' times.
    let grid = uniform_grid(settings.run.t_end, settings.run.every)
        .map_err(|e| FitError::BadInput(e.to_string()))?;
    let times: Vec<Vec<f64>> = extra_times
        .iter()
        .map(|extra| {
            let mut times = grid.clone();
            times.extend(extra);
            times.sort_by(f64::total_cmp);
            times.dedup();
            times
        })
        .collect();
    let base_sets = settings.run.sets.clone();
    let fatal = std::sync::Mutex::new(None::<FitError>);
    let runs_made = std::sync::atomic::AtomicUsize::new(0);
    let mut evaluate = |p: &[f64]| -> Result<Evaluation<Vec<f64>>, String> {
        let results: Vec<Result<RunResult, String>> = models
            .par_iter_mut()
            .zip(runs.par_iter())
            .zip(times.par_iter())
            .map(|((model, (run_sets, _)), times)| {
                runs_made.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let mut s = settings.run.clone();
                s.sets = merged_sets(&base_sets, run_sets, &names, p);
                if let Some(check) = check {
                    check(&s.sets).map_err(|e| {
                        format!(
                            "the run with {}: the model's checks refuse it: {e}",
                            describe_sets(run_sets)
                        )
                    })?;
                }
                run::simulate_at(model.as_mut(), &s, times, &names, None).map_err(|error| {
                    let described = describe_sets(run_sets);
                    let message = format!("the run with {described}: {}", error_chain(&error));
                    if is_event_error(&error)
                        && let RunError::Solve { source, .. } = error
                        && let Ok(mut fatal) = fatal.lock()
                    {
                        fatal.get_or_insert(FitError::Events {
                            model: s.model_name.clone(),
                            source,
                        });
                    }
                    message
                })
            })
            .collect();
        let mut residuals = vec![0.0; targets.len()];
        let mut jacobian = vec![Vec::new(); targets.len()];
        let mut values = vec![0.0; targets.len()];
        for (result, (_, members)) in results.into_iter().zip(&runs) {
            let result = result?;
            for &i in members {
                let (value, gradient) = metric_of(&result, &targets[i], &names)
                    .map_err(|e| format!("{}: {e}", targets[i].origin))?;
                let sigma = targets[i].sigma;
                values[i] = value;
                residuals[i] = (value - targets[i].value) / sigma;
                jacobian[i] = gradient.iter().map(|g| g / sigma).collect();
            }
        }
        Ok(Evaluation {
            residuals,
            jacobian,
            extra: values,
        })
    };
    let on_start_failure = start_error(&model_name, &names, &start);
    let outcome = minimise(
        &mut evaluate,
        &names,
        &start,
        transforms,
        (settings.max_evaluations, settings.tolerance),
        &on_start_failure,
    );
    if let Some(fatal) = fatal.into_inner().ok().flatten() {
        return Err(fatal);
    }
    let mut outcome = outcome?;
    outcome.evaluations = runs_made.into_inner();
    let m = targets.len();
    let n = names.len();
    let ssr: f64 = outcome
        .best_evaluation
        .residuals
        .iter()
        .map(|r| r * r)
        .sum();
    let mut warnings = Vec::new();
    if m > n {
        warnings.push(format!(
            "the reduced χ² SSR/(m − n) is {:.3}: near 1 when the sigmas of the targets are their true uncertainties (the standard errors take them as such)",
            ssr / (m - n) as f64
        ));
    }
    let stats = statistics(
        &names,
        &outcome.best,
        &outcome.best_evaluation.jacobian,
        1.0,
    );
    let target_fits = targets
        .iter()
        .enumerate()
        .map(|(i, t)| TargetFit {
            origin: t.origin.clone(),
            sets: describe_sets(&t.sets),
            metric: t.metric_text.clone(),
            target: t.value,
            sigma: t.sigma,
            start_value: outcome.start_evaluation.extra[i],
            value: outcome.best_evaluation.extra[i],
        })
        .collect();
    Ok(finish(
        model_name,
        "targets",
        settings,
        &names,
        outcome,
        stats,
        1.0,
        warnings,
        Vec::new(),
        target_fits,
        None,
    ))
}

/// `f=20;m_e=2`, or `(defaults)` for none.
fn describe_sets(sets: &[(String, f64)]) -> String {
    if sets.is_empty() {
        return "(defaults)".to_string();
    }
    sets.iter()
        .map(|(n, v)| format!("{n}={v}"))
        .collect::<Vec<_>>()
        .join(";")
}

/// 0, every, 2·every, … and t_end (the grid of `lmc simulate`).
fn uniform_grid(t_end: f64, every: f64) -> Result<Vec<f64>, RunError> {
    if !(t_end > 0.0 && t_end.is_finite()) {
        return Err(RunError::InvalidSetting {
            what: "t_end".into(),
            value: t_end,
            requirement: "must be positive and finite",
        });
    }
    if !(every > 0.0 && every.is_finite()) || t_end / every > run::MAX_SAMPLES as f64 {
        return Err(RunError::InvalidSetting {
            what: "every".into(),
            value: every,
            requirement: "must be positive, with at most 10⁷ samples up to t_end",
        });
    }
    let mut times = Vec::new();
    let mut k = 0_u64;
    loop {
        let t = run::tidy_decimal(k as f64 * every);
        if t >= t_end - 1e-6 * every {
            break;
        }
        times.push(t);
        k += 1;
    }
    times.push(t_end);
    Ok(times)
}

/// Name–value maps in order, for the JSON of a report.
struct NamedParameters<'r>(&'r [FittedParameter]);

impl Serialize for NamedParameters<'_> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_map(self.0.iter().map(|p| (&p.name, p)))
    }
}

/// The correlation matrix as a map of maps by name.
struct NamedMatrix<'r>(&'r [FittedParameter], &'r [Vec<f64>]);

impl Serialize for NamedMatrix<'_> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_map(self.0.iter().zip(self.1).map(|(p, row)| {
            (
                &p.name,
                run::OrderedValues(
                    self.0
                        .iter()
                        .zip(row)
                        .map(|(q, &c)| (q.name.clone(), c))
                        .collect(),
                ),
            )
        }))
    }
}

/// The JSON of `lmc fit --json`.
#[derive(Serialize)]
struct ReportJson<'r> {
    model: &'r str,
    kind: &'r str,
    converged: bool,
    termination: &'r str,
    parameters: NamedParameters<'r>,
    correlation: NamedMatrix<'r>,
    residual_norm: f64,
    start_residual_norm: f64,
    residuals: usize,
    sigma2: f64,
    condition_number: f64,
    iterations: usize,
    model_runs: usize,
    warnings: &'r [String],
    #[serde(skip_serializing_if = "is_empty")]
    columns: &'r [ColumnFit],
    #[serde(skip_serializing_if = "is_empty")]
    targets: &'r [TargetFit],
}

/// Whether a slice of a report is empty (for serde's `skip_serializing_if`).
fn is_empty<T>(items: &&[T]) -> bool {
    items.is_empty()
}

impl FitReport {
    /// The parameter called `name`.
    pub fn parameter(&self, name: &str) -> Option<&FittedParameter> {
        self.parameters.iter().find(|p| p.name == name)
    }

    /// The correlation of two parameters by name.
    pub fn correlation_of(&self, a: &str, b: &str) -> Option<f64> {
        let i = self.parameters.iter().position(|p| p.name == a)?;
        let j = self.parameters.iter().position(|p| p.name == b)?;
        Some(self.correlation[i][j])
    }

    /// The report as pretty JSON (non-finite numbers, such as an undetermined standard error,
    /// are `null`).
    pub fn to_json(&self) -> String {
        let json = ReportJson {
            model: &self.model,
            kind: self.kind,
            converged: self.converged,
            termination: &self.termination,
            parameters: NamedParameters(&self.parameters),
            correlation: NamedMatrix(&self.parameters, &self.correlation),
            residual_norm: self.residual_norm,
            start_residual_norm: self.start_residual_norm,
            residuals: self.residuals,
            sigma2: self.sigma2,
            condition_number: self.condition_number,
            iterations: self.iterations,
            model_runs: self.model_runs,
            warnings: &self.warnings,
            columns: &self.columns,
            targets: &self.targets,
        };
        serde_json::to_string_pretty(&json).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }

    /// The report as terminal text.
    pub fn text(&self) -> String {
        let mut text = String::new();
        let _ = writeln!(
            text,
            "fit of `{}` to {}: {} ({} iterations, {} model runs)",
            self.model,
            if self.kind == "data" {
                "data"
            } else {
                "targets"
            },
            self.termination,
            self.iterations,
            self.model_runs
        );
        let width = self
            .parameters
            .iter()
            .map(|p| p.name.chars().count())
            .max()
            .unwrap_or(0)
            .max(9);
        let _ = writeln!(
            text,
            "  {:width$}  {:>14}  {:>11}  {:>9}  {:>14}",
            "parameter", "value", "std. error", "rel.", "start"
        );
        for p in &self.parameters {
            let rel = p.std_error / p.value.abs();
            let _ = writeln!(
                text,
                "  {:width$}  {:>14.8e}  {:>11}  {:>9}  {:>14.8e}",
                p.name,
                p.value,
                if p.std_error.is_finite() {
                    format!("{:.3e}", p.std_error)
                } else {
                    "undetermined".into()
                },
                if rel.is_finite() {
                    format!("{:.2e}", rel)
                } else {
                    "-".into()
                },
                p.start
            );
        }
        if self.parameters.len() > 1 {
            let _ = writeln!(text, "  correlation:");
            let _ = write!(text, "    {:width$}", "");
            for p in &self.parameters {
                let _ = write!(text, "  {:>8}", p.name);
            }
            let _ = writeln!(text);
            for (p, row) in self.parameters.iter().zip(&self.correlation) {
                let _ = write!(text, "    {:width$}", p.name);
                for c in row {
                    let _ = write!(
                        text,
                        "  {:>8}",
                        if c.is_finite() {
                            format!("{c:+.4}")
                        } else {
                            "-".into()
                        }
                    );
                }
                let _ = writeln!(text);
            }
        }
        let _ = writeln!(
            text,
            "  residual norm {:.6e} (start {:.6e}), {} residuals, σ̂² {:.4e}, condition number of JᵀJ {:.3e}",
            self.residual_norm,
            self.start_residual_norm,
            self.residuals,
            self.sigma2,
            self.condition_number
        );
        for c in &self.columns {
            let _ = writeln!(
                text,
                "  column {}: RMS of model − data {:.6e} (start {:.6e}), scaled by {:.6e}",
                c.name, c.rms_error, c.start_rms_error, c.scale
            );
        }
        for t in &self.targets {
            let _ = writeln!(
                text,
                "  {} [{}] {}: {:.6} (start {:.6}), target {} ± {}",
                t.origin, t.sets, t.metric, t.value, t.start_value, t.target, t.sigma
            );
        }
        for warning in &self.warnings {
            let _ = writeln!(text, "warning: {warning}");
        }
        text
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn references_parse_and_evaluate_with_the_runs_parameters() {
        let expr = Expr::parse("60*f/p").expect("a product");
        let params = vec![("f".to_string(), 20.0), ("p".to_string(), 4.0)];
        assert_eq!(expr.eval(&params), 300.0);
        assert_eq!(expr.params(), vec!["f", "p"]);
        let expr = Expr::parse("-(1.5e-3 + x) * 2").expect("unary minus and exponents");
        assert_eq!(expr.eval(&[("x".to_string(), 0.5e-3)]), -4e-3);
        assert!(Expr::parse("60*").is_err());
        assert!(Expr::parse("60 f").is_err());
        assert!(Expr::parse("(1").is_err());
        assert!(Expr::parse("a $ b").is_err());
    }

    #[test]
    fn metrics_parse_with_errors_that_list_the_forms() {
        assert_eq!(
            "peak(speed_rpm)".parse::<Metric>(),
            Ok(Metric::Peak("speed_rpm".into()))
        );
        assert_eq!(
            " value_at( torque , 0.05 )".parse::<Metric>(),
            Ok(Metric::ValueAt {
                column: "torque".into(),
                t: 0.05
            })
        );
        let overshoot: Metric = "overshoot(speed_rpm, 60*f/p)"
            .parse()
            .expect("an overshoot");
        assert_eq!(overshoot.column(), "speed_rpm");
        for bad in [
            "mean(x)",
            "peak(x, 2)",
            "overshoot(x)",
            "peak()",
            "value_at(x, soon)",
            "x",
        ] {
            let error = bad.parse::<Metric>().expect_err(bad);
            assert!(error.contains(bad.trim()), "{error}");
        }
    }

    #[test]
    fn the_bounded_transform_maps_every_u_inside_the_bounds_and_back() {
        let t = Transform::Bounded(1.0, 5.0);
        for p in [1.5, 3.0, 4.99] {
            let u = t.param_to_u(p);
            assert!((t.u_to_param(u) - p).abs() < 1e-12);
        }
        for u in [-10.0, -1.0, 0.0, 2.0, 100.0] {
            let p = t.u_to_param(u);
            assert!((1.0..=5.0).contains(&p), "{p}");
        }
        let h = 1e-6;
        let u = 0.3;
        let numeric = (t.u_to_param(u + h) - t.u_to_param(u - h)) / (2.0 * h);
        assert!((numeric - t.derivative(u)).abs() < 1e-8);
    }

    #[test]
    fn opposite_columns_are_reported_as_not_determined_separately() {
        // r = a·(x − y) + b·z: x and y enter only as their difference.
        let names = ["x", "y", "z"].map(String::from);
        let jacobian: Vec<Vec<f64>> = (0..5)
            .map(|i| {
                let a = 1.0 + i as f64;
                vec![a, -a, (i as f64).sin() + 2.0]
            })
            .collect();
        let stats = statistics(&names, &[1.0, 1.0, 1.0], &jacobian, 1.0);
        assert!(stats.condition_number.is_infinite());
        assert!(stats.std_errors[0].is_infinite() && stats.std_errors[1].is_infinite());
        assert!(stats.std_errors[2].is_finite());
        // Along the free direction x and y move together: correlation +1.
        assert!(
            (stats.correlation[0][1] - 1.0).abs() < 1e-9,
            "{:?}",
            stats.correlation
        );
        assert!(
            stats.warnings.iter().any(|w| w.contains("x and y")),
            "{:?}",
            stats.warnings
        );
    }
}
