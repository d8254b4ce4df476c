//! The analyses an engineer runs after a simulation, in a model's own terms: operating points
//! ([`steady`]), linearisations at a chosen point ([`Point`], [`linearize_at`]) with the
//! inputs and outputs chosen by name ([`select_io`]), their modes, and frequency responses
//! ([`frequency_response`]), on top of [`runtime::analysis`].
//!
//! `runtime::analysis` works with indices and a given rate vector y′; this module chooses the
//! point from names (`--guess theta=0.3`, `--speed theta=100`), decides the rates of a steady
//! state, settles a switched model's branches at the point, and speaks in the names of
//! [`runtime::ModelInfo`] when something fails (an equation's name, not `F[2]`).
//!
//! # The rates of a steady state
//!
//! A steady state solves F(t, y, y′) = 0 for y at constant rates y′. The rates are zero, except:
//!
//! - a coordinate given a speed (`--speed theta=100`): y′(theta) = 100, and its velocity state
//!   `der(theta)` (when it has one) starts at 100 with rate 0, so that the coordinate turns at
//!   a constant speed;
//! - the *free-rate* states: those whose value no equation depends on (∂F/∂yₖ = 0) and whose
//!   rate appears in exactly one equation (its own). Their rate is not imposed but solved for,
//!   in place of their value (which keeps the guess): the energy audit's `W_supplied`, whose
//!   rate is the supplied power, a charge whose current a source drives (`q` of a DC motor: its
//!   rate is the current `der(q)`), a cyclic coordinate whose speed the equations decide (a
//!   motor's angle when no force depends on it). Without this a DC motor at rest would have no
//!   steady state at all (its current cannot be zero under a voltage), and every model with an
//!   energy audit none (its supplied power is not zero). A free-rate state is found numerically,
//!   at the guess and at a second, perturbed point, so that a stiffness that happens to vanish
//!   at the guess does not make a state free. `--speed NAME=0` pins a free-rate coordinate at
//!   rest instead.
//!
//! Switched models are evaluated on the branches the point lies on (the sign of every switching
//! function there, re-read until it no longer changes, as `lmc residual` does); a steady state
//! is solved again from its solution when its branches differ from the guess's.

use std::fmt::Write as _;

use faer::linalg::solvers::Solve;
use faer::{Mat, c64};
use runtime::analysis::{self, AnalysisError, Linearization, ModeOptions, SteadyOptions};
use runtime::{DaeModel, Jacobian, ModelInfo, Pattern, StateKind};

use crate::run::{self, RunError, RunSettings};

/// Why an analysis could not be made, in the model's terms.
#[derive(Debug, thiserror::Error)]
pub enum AnalysesError {
    /// `--guess` or `--speed` names a state the model does not have.
    #[error("{flag}: model `{model}` has no state `{name}`; its states are: {}", valid.join(", "))]
    UnknownState {
        /// The option.
        flag: &'static str,
        /// The model.
        model: String,
        /// The name given.
        name: String,
        /// The model's state names.
        valid: Vec<String>,
    },
    /// `--speed` names a velocity state instead of its coordinate.
    #[error(
        "--speed {name}: `{name}` is the velocity state of `{coordinate}`; a constant speed is \
         given to the coordinate: --speed {coordinate}=V"
    )]
    SpeedOfVelocity {
        /// The name given.
        name: String,
        /// Its coordinate.
        coordinate: String,
    },
    /// `--speed` names an algebraic state, which has no rate.
    #[error("--speed {name}: `{name}` is an algebraic state, which has no rate")]
    SpeedOfAlgebraic {
        /// The name given.
        name: String,
    },
    /// An option names a state twice.
    #[error("{flag} {name} is given twice ({first} and {second})")]
    Twice {
        /// The option.
        flag: &'static str,
        /// The state.
        name: String,
        /// The first value.
        first: f64,
        /// The second value.
        second: f64,
    },
    /// An option's value is not finite.
    #[error("{flag} {name}: the value must be finite, got {value}")]
    NonFinite {
        /// The option.
        flag: &'static str,
        /// The state.
        name: String,
        /// The value.
        value: f64,
    },
    /// `--inputs`, `--input`, `--outputs` or `--output` names what the model does not have.
    #[error(
        "{flag} {name}: model `{model}` has no {what} `{name}`; {}",
        valid_list(what, valid)
    )]
    UnknownIo {
        /// The option.
        flag: &'static str,
        /// "input" or "output".
        what: &'static str,
        /// The model.
        model: String,
        /// The name given.
        name: String,
        /// The model's inputs or outputs.
        valid: Vec<String>,
    },
    /// The linearisation has no B, C and D (a model without `runtime::ParameterJacobian`).
    #[error(
        "model `{0}` does not give the derivatives with respect to its inputs and of its \
         outputs, so its linearisation has no B, C and D"
    )]
    NoInputOutput(String),
    /// A frequency response was asked at a frequency where jωE − A is singular (a pole on the
    /// imaginary axis).
    #[error(
        "the frequency response of `{model}` is not finite at {frequency_hz} Hz: jωE − A is \
         singular there (an undamped mode at that frequency) or the frequency is out of range \
         for the model's scales; choose a frequency grid that avoids it"
    )]
    OnPole {
        /// The model.
        model: String,
        /// The frequency.
        frequency_hz: f64,
    },
    /// The simulation to the linearisation time failed.
    #[error(transparent)]
    Run(#[from] RunError),
    /// The analysis failed; the message names the equations and states.
    #[error("{0}")]
    Analysis(String),
}

/// The end of [`AnalysesError::UnknownIo`]'s message: the valid names, or how to declare one.
fn valid_list(what: &str, valid: &[String]) -> String {
    if valid.is_empty() {
        if what == "input" {
            "it declares no inputs (declare one in the model file: `input u [V] = U*sin(2*pi*f*t)`, then use `u` where the value was)".to_owned()
        } else {
            "it has no outputs".to_owned()
        }
    } else {
        format!("its {what}s are: {}", valid.join(", "))
    }
}

/// The inputs and outputs of a linearisation that an analysis looks at, as indices of
/// [`ModelInfo::inputs`] and [`ModelInfo::outputs`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct IoSelection {
    /// The inputs, in the order asked for.
    pub inputs: Vec<usize>,
    /// The outputs, in the order asked for.
    pub outputs: Vec<usize>,
}

/// The inputs and outputs named in `inputs` and `outputs` (every one of the model's when a
/// list is empty).
///
/// # Errors
/// [`AnalysesError::UnknownIo`] for a name the model does not have, listing those it has.
pub fn select_io(
    info: &ModelInfo,
    inputs: &[String],
    outputs: &[String],
    flags: (&'static str, &'static str),
) -> Result<IoSelection, AnalysesError> {
    let pick = |names: &[String],
                flag: &'static str,
                what: &'static str,
                all: Vec<String>|
     -> Result<Vec<usize>, AnalysesError> {
        if names.is_empty() {
            return Ok((0..all.len()).collect());
        }
        names
            .iter()
            .map(|name| {
                all.iter()
                    .position(|n| n == name)
                    .ok_or_else(|| AnalysesError::UnknownIo {
                        flag,
                        what,
                        model: info.name.clone(),
                        name: name.clone(),
                        valid: all.clone(),
                    })
            })
            .collect()
    };
    let input_names = info.inputs.iter().map(|u| u.name.clone()).collect();
    let output_names = info.output_names().map(str::to_owned).collect();
    Ok(IoSelection {
        inputs: pick(inputs, flags.0, "input", input_names)?,
        outputs: pick(outputs, flags.1, "output", output_names)?,
    })
}

/// B, C and D of a linearisation for chosen inputs and outputs ([`selected_io`]).
#[derive(Clone, Debug)]
pub struct SelectedIo {
    /// B's columns of the chosen inputs (n × m).
    pub b: Mat<f64>,
    /// C's rows of the chosen outputs (p × n).
    pub c: Mat<f64>,
    /// D's entries of both (p × m).
    pub d: Mat<f64>,
}

/// B, C and D of `lin` restricted to `selection` (columns of B and D: the chosen inputs;
/// rows of C and D: the chosen outputs).
///
/// # Errors
/// [`AnalysesError::NoInputOutput`] when the linearisation has none.
pub fn selected_io(
    lin: &Linearization,
    selection: &IoSelection,
    model: &str,
) -> Result<SelectedIo, AnalysesError> {
    let io = lin
        .io
        .as_ref()
        .ok_or_else(|| AnalysesError::NoInputOutput(model.to_owned()))?;
    let (ins, outs) = (&selection.inputs, &selection.outputs);
    let b = Mat::from_fn(lin.n(), ins.len(), |i, k| io.b[(i, ins[k])]);
    let c = Mat::from_fn(outs.len(), lin.n(), |j, i| io.c[(outs[j], i)]);
    let d = Mat::from_fn(outs.len(), ins.len(), |j, k| io.d[(outs[j], ins[k])]);
    Ok(SelectedIo { b, c, d })
}

/// `points` frequencies from `from` to `to` (Hz, both included), evenly spaced in log f.
pub fn log_frequencies(from: f64, to: f64, points: usize) -> Vec<f64> {
    if points < 2 {
        return vec![from];
    }
    let (a, b) = (from.log10(), to.log10());
    (0..points)
        .map(|k| 10f64.powf(a + (b - a) * k as f64 / (points - 1) as f64))
        .collect()
}

/// A frequency band that shows the dynamics of `lin`: from a decade below its slowest
/// non-zero eigenvalue |λ|/2π to a decade above its fastest, at most nine decades wide
/// (anchored at the slow end), and 0.1 Hz to 1 kHz when it has no finite non-zero eigenvalue.
pub fn default_band(lin: &Linearization) -> (f64, f64) {
    let Ok(modes) = analysis::modes(lin, &ModeOptions::default()) else {
        return (0.1, 1e3);
    };
    let rates = modes
        .oscillatory
        .iter()
        .map(|m| m.natural_frequency_hz)
        .chain(
            modes
                .real
                .iter()
                .map(|m| m.eigenvalue.abs() / std::f64::consts::TAU),
        )
        .filter(|f| f.is_finite() && *f > 0.0);
    let (lo, hi) = rates.fold((f64::INFINITY, 0.0_f64), |(lo, hi), f| {
        (lo.min(f), hi.max(f))
    });
    if !lo.is_finite() || hi <= 0.0 {
        return (0.1, 1e3);
    }
    let from = lo / 10.0;
    let to = (hi * 10.0).min(from * 1e9);
    (from, to)
}

/// The frequency response H(jω) = C (jωE − A)⁻¹ B + D of the single input `input` to the
/// single output `output` of `lin` (indices of [`ModelInfo::inputs`] and
/// [`ModelInfo::outputs`]), at each of `frequencies_hz` (ω = 2πf).
///
/// # Errors
/// [`AnalysesError::NoInputOutput`] for a linearisation without B, C and D;
/// [`AnalysesError::OnPole`] at a frequency where jωE − A is singular.
pub fn frequency_response(
    lin: &Linearization,
    input: usize,
    output: usize,
    frequencies_hz: &[f64],
    model: &str,
) -> Result<Vec<c64>, AnalysesError> {
    let io = lin
        .io
        .as_ref()
        .ok_or_else(|| AnalysesError::NoInputOutput(model.to_owned()))?;
    let n = lin.n();
    let b = Mat::from_fn(n, 1, |i, _| c64::new(io.b[(i, input)], 0.0));
    let d = io.d[(output, input)];
    frequencies_hz
        .iter()
        .map(|&f| {
            let omega = std::f64::consts::TAU * f;
            let pencil = Mat::from_fn(n, n, |i, j| c64::new(-lin.a[(i, j)], omega * lin.e[(i, j)]));
            let x = pencil.partial_piv_lu().solve(&b);
            let h: c64 = (0..n)
                .map(|i| x[(i, 0)] * io.c[(output, i)])
                .fold(c64::new(d, 0.0), |acc, v| acc + v);
            if h.re.is_finite() && h.im.is_finite() {
                Ok(h)
            } else {
                Err(AnalysesError::OnPole {
                    model: model.to_owned(),
                    frequency_hz: f,
                })
            }
        })
        .collect()
}

/// The phases of `response` in degrees, unwrapped along the frequency axis (no jump of more
/// than 180° between neighbours), starting in (−180°, 180°].
pub fn unwrapped_phase_deg(response: &[c64]) -> Vec<f64> {
    let mut phases: Vec<f64> = Vec::with_capacity(response.len());
    for h in response {
        let raw = h.im.atan2(h.re).to_degrees();
        let phase = match phases.last() {
            Some(&previous) => raw + 360.0 * ((previous - raw) / 360.0).round(),
            None => raw,
        };
        phases.push(phase);
    }
    phases
}

/// An operating point found by [`steady`].
#[derive(Clone, Debug)]
pub struct OperatingPoint {
    /// The time it is computed at (time-dependent sources frozen there).
    pub t: f64,
    /// The state.
    pub y: Vec<f64>,
    /// The rates: zero, the given speeds, and the solved rates of the free-rate states.
    pub yp: Vec<f64>,
    /// The free-rate states (ascending): their rate was solved for, their value is the guess's.
    pub solved_rates: Vec<usize>,
    /// What the equations leave undetermined at the solution (it keeps the guess): a state's
    /// name, or `NAME'` for the rate of a free-rate state.
    pub undetermined: Vec<String>,
    /// The Gauss–Newton iterations (of the last solve, when the branches changed).
    pub iterations: usize,
    /// max |Fᵢ| at the point.
    pub residual_norm: f64,
    /// The equation where it is reached.
    pub worst_equation: usize,
}

/// Checks `NAME=V` pairs against the model's states: known names, each once, finite values.
fn state_values(
    info: &ModelInfo,
    flag: &'static str,
    pairs: &[(String, f64)],
) -> Result<Vec<(usize, f64)>, AnalysesError> {
    let mut out: Vec<(usize, f64)> = Vec::with_capacity(pairs.len());
    for (name, value) in pairs {
        let Some(idx) = info.state_index(name) else {
            return Err(AnalysesError::UnknownState {
                flag,
                model: info.name.clone(),
                name: name.clone(),
                valid: info.state_names().map(str::to_owned).collect(),
            });
        };
        if let Some(&(_, first)) = out.iter().find(|(i, _)| *i == idx) {
            return Err(AnalysesError::Twice {
                flag,
                name: name.clone(),
                first,
                second: *value,
            });
        }
        if !value.is_finite() {
            return Err(AnalysesError::NonFinite {
                flag,
                name: name.clone(),
                value: *value,
            });
        }
        out.push((idx, *value));
    }
    Ok(out)
}

/// The coordinate of a velocity state `der(X)` whose coordinate `X` is a state.
pub fn coordinate_of_velocity<'a>(info: &ModelInfo, name: &'a str) -> Option<&'a str> {
    let inner = name.strip_prefix("der(")?.strip_suffix(')')?;
    info.state_index(inner).map(|_| inner)
}

/// The model's initial state y(0) with `--guess` values applied.
pub fn initial_guess(
    model: &dyn DaeModel,
    guess: &[(String, f64)],
) -> Result<Vec<f64>, AnalysesError> {
    let info = model.info();
    let n = info.n_states();
    let (mut y0, mut yp0) = (vec![0.0; n], vec![0.0; n]);
    model.initial_state(0.0, &mut y0, &mut yp0);
    for (idx, value) in state_values(info, "--guess", guess)? {
        y0[idx] = value;
    }
    Ok(y0)
}

/// Selects the branches of a switched model that (t, y, y′) lies on: the sign of every
/// switching function there, re-read until the modes no longer change (a switch inside
/// another's function is settled first; at most once per switch). Returns the modes.
pub fn settle_modes(model: &dyn DaeModel, t: f64, y: &[f64], yp: &[f64]) -> Vec<i8> {
    let n_switches = model.info().n_switches();
    let mut modes = vec![1i8; n_switches];
    if n_switches == 0 {
        return modes;
    }
    let mut g = vec![0.0; n_switches];
    for _ in 0..=n_switches {
        model.set_modes(&modes);
        model.switching_functions(t, y, yp, &mut g);
        let next: Vec<i8> = g
            .iter()
            .map(|&g| i8::from(g > 0.0) - i8::from(g < 0.0))
            .collect();
        if next == modes {
            break;
        }
        modes = next;
    }
    model.set_modes(&modes);
    modes
}

/// The model as a function of z, where zₖ is the rate y′ₖ of a free-rate state and the value
/// yₖ of every other: the free-rate states' values and the other states' rates are fixed.
/// Its ∂G/∂z takes the free-rate columns from ∂F/∂y′ and the others from ∂F/∂y (the pattern
/// of G = ∂F/∂y + c_j ∂F/∂y′ holds both); G does not depend on z′.
struct RatesAsUnknowns<'a> {
    model: &'a dyn DaeModel,
    jac: &'a dyn Jacobian,
    pattern: Pattern,
    free: Vec<bool>,
    /// The free-rate states' values (the other components are overwritten by z).
    y: Vec<f64>,
    /// The other states' rates (the free-rate components are overwritten by z).
    yp: Vec<f64>,
}

impl RatesAsUnknowns<'_> {
    fn split(&self, z: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let (mut y, mut yp) = (self.y.clone(), self.yp.clone());
        for (k, &free) in self.free.iter().enumerate() {
            if free {
                yp[k] = z[k];
            } else {
                y[k] = z[k];
            }
        }
        (y, yp)
    }

    /// z from a state and its rates.
    fn join(&self, y: &[f64], yp: &[f64]) -> Vec<f64> {
        (0..y.len())
            .map(|k| if self.free[k] { yp[k] } else { y[k] })
            .collect()
    }
}

impl DaeModel for RatesAsUnknowns<'_> {
    fn info(&self) -> &ModelInfo {
        self.model.info()
    }

    fn residual(&self, t: f64, z: &[f64], _zp: &[f64], out: &mut [f64]) {
        let (y, yp) = self.split(z);
        self.model.residual(t, &y, &yp, out);
    }

    fn jacobian(&self) -> Option<&dyn Jacobian> {
        Some(self)
    }
}

impl Jacobian for RatesAsUnknowns<'_> {
    fn pattern(&self) -> Pattern {
        self.pattern.clone()
    }

    fn values(&self, t: f64, z: &[f64], zp: &[f64], _c_j: f64, values: &mut [f64]) {
        let mut zero = vec![0.0; values.len()];
        self.parts(t, z, zp, values, &mut zero);
    }

    fn parts(&self, t: f64, z: &[f64], _zp: &[f64], dfdz: &mut [f64], dfdzp: &mut [f64]) {
        let (y, yp) = self.split(z);
        let mut dfdyp = vec![0.0; dfdz.len()];
        self.jac.parts(t, &y, &yp, dfdz, &mut dfdyp);
        for (((_, col), value), rate) in self.pattern.entries().zip(dfdz.iter_mut()).zip(&dfdyp) {
            if self.free[col] {
                *value = *rate;
            }
        }
        dfdzp.fill(0.0);
    }
}

/// The free-rate states at (t, y, y′): differential, not `fixed`, no equation depending on
/// their value at y and at a perturbed point, and their rate in exactly one equation (one
/// state per such equation).
fn free_rate_states(
    jac: &dyn Jacobian,
    pattern: &Pattern,
    info: &ModelInfo,
    t: f64,
    y: &[f64],
    yp: &[f64],
    fixed: &[bool],
) -> Vec<bool> {
    let n = y.len();
    let nnz = pattern.nnz();
    let columns = |y: &[f64]| {
        let (mut dfdy, mut dfdyp) = (vec![0.0; nnz], vec![0.0; nnz]);
        jac.parts(t, y, yp, &mut dfdy, &mut dfdyp);
        let mut value_used = vec![false; n];
        let mut rate_rows: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (((row, col), a), b) in pattern.entries().zip(&dfdy).zip(&dfdyp) {
            // A non-finite derivative counts as a dependence.
            if *a != 0.0 {
                value_used[col] = true;
            }
            if *b != 0.0 {
                rate_rows[col].push(row);
            }
        }
        (value_used, rate_rows)
    };
    let (used, rate_rows) = columns(y);
    let perturbed: Vec<f64> = y
        .iter()
        .enumerate()
        .map(|(i, v)| v + 1e-3 * (1.0 + v.abs()) * (1.0 + 0.37 * (i % 5) as f64))
        .collect();
    let (used_there, _) = columns(&perturbed);
    let mut rows_taken = vec![false; n];
    let mut free = vec![false; n];
    for k in 0..n {
        if fixed[k] || info.states[k].kind != StateKind::Differential || used[k] || used_there[k] {
            continue;
        }
        if let [row] = rate_rows[k][..]
            && !rows_taken[row]
        {
            rows_taken[row] = true;
            free[k] = true;
        }
    }
    free
}

/// An operating point of `model` at time `t`, from its initial state overridden by `guess`,
/// with the rates of the module documentation (`speed`: constant rates of coordinates).
///
/// # Errors
/// Unknown or repeated names, non-finite values, a speed given to a velocity or algebraic state;
/// [`AnalysesError::Analysis`] when there is no steady state near the guess (naming the
/// equation that stays unbalanced) or the model has no analytic Jacobian.
pub fn steady(
    model: &dyn DaeModel,
    t: f64,
    guess: &[(String, f64)],
    speed: &[(String, f64)],
) -> Result<OperatingPoint, AnalysesError> {
    let info = model.info();
    let n = info.n_states();
    if !t.is_finite() {
        return Err(AnalysesError::NonFinite {
            flag: "--t",
            name: "t".to_owned(),
            value: t,
        });
    }
    let mut y = initial_guess(model, guess)?;
    let mut yp = vec![0.0; n];
    let mut fixed = vec![false; n];
    for (idx, value) in state_values(info, "--speed", speed)? {
        let name = info.state_name(idx);
        if let Some(coordinate) = coordinate_of_velocity(info, name) {
            return Err(AnalysesError::SpeedOfVelocity {
                name: name.to_owned(),
                coordinate: coordinate.to_owned(),
            });
        }
        if info.states[idx].kind == StateKind::Algebraic {
            return Err(AnalysesError::SpeedOfAlgebraic {
                name: name.to_owned(),
            });
        }
        yp[idx] = value;
        fixed[idx] = true;
        if let Some(velocity) = info.state_index(&format!("der({name})")) {
            y[velocity] = value;
        }
    }
    let Some(jac) = model.jacobian() else {
        return Err(AnalysesError::Analysis(
            AnalysisError::NoJacobian.to_string(),
        ));
    };
    let pattern = jac.pattern();
    let mut modes = settle_modes(model, t, &y, &yp);
    let free = free_rate_states(jac, &pattern, info, t, &y, &yp, &fixed);
    let mut wrapper = RatesAsUnknowns {
        model,
        jac,
        pattern,
        free,
        y,
        yp,
    };
    let options = SteadyOptions::default();
    let mut z = wrapper.join(&wrapper.y, &wrapper.yp);
    for _ in 0..=info.n_switches() {
        let result = analysis::steady_state(&wrapper, t, &z, &vec![0.0; n], &options)
            .map_err(|e| AnalysesError::Analysis(named_error(&e, info, &wrapper.free, true)))?;
        let (y, yp) = wrapper.split(&result.y);
        let settled = settle_modes(model, t, &y, &yp);
        if settled == modes {
            let undetermined = result
                .undetermined
                .iter()
                .map(|&k| unknown_name(info, &wrapper.free, k))
                .collect();
            return Ok(OperatingPoint {
                t,
                y,
                yp,
                solved_rates: (0..n).filter(|&k| wrapper.free[k]).collect(),
                undetermined,
                iterations: result.iterations,
                residual_norm: result.residual_norm,
                worst_equation: result.worst_equation,
            });
        }
        // The solution lies on other branches: solve again from it on those.
        modes = settled;
        z = result.y;
        wrapper.y = y;
        wrapper.yp = yp;
    }
    Err(AnalysesError::Analysis(format!(
        "no steady state of `{}` at t = {t}: the solution moves across a switch every time it \
         is solved on the branches it lies on (a steady state on a switching surface)",
        info.name
    )))
}

/// The name of unknown k of a steady-state solve: the state, or `NAME'` for a free-rate
/// state's rate.
fn unknown_name(info: &ModelInfo, free: &[bool], k: usize) -> String {
    if free.get(k).copied().unwrap_or(false) {
        format!("{}'", info.state_name(k))
    } else {
        info.state_name(k).to_owned()
    }
}

/// An [`AnalysisError`] in the model's terms: equations and states by name.
pub fn named_error(error: &AnalysisError, info: &ModelInfo, free: &[bool], steady: bool) -> String {
    let eq = |i: usize| -> String {
        info.equations
            .get(i)
            .map_or_else(|| format!("F[{i}]"), |e| format!("`{e}` (F[{i}])"))
    };
    let unknown = |k: usize| -> String {
        if k < info.n_states() {
            format!("`{}`", unknown_name(info, free, k))
        } else {
            format!("y[{k}]")
        }
    };
    let model = &info.name;
    match error {
        AnalysisError::NoSteadyState {
            t,
            iterations,
            residual_norm,
            eqn_idx,
            rank,
            n,
            dependent_state,
        } => {
            let mut text = format!(
                "no steady state of `{model}` at t = {t}: after {iterations} iterations the \
                 residual stays at max |F| = {residual_norm:.3e} (largest in {}) and no step \
                 reduces it",
                eq(*eqn_idx)
            );
            if let Some(col) = dependent_state
                && rank < n
            {
                let _ = write!(
                    text,
                    "; ∂F/∂y there has rank {rank} < {n} ({} depends on the others)",
                    unknown(*col)
                );
            }
            text.push_str(
                ": at these rates no state balances that equation (a load that no configuration \
                 holds, a speed that the drive cannot keep), or the guess is too far from a \
                 steady state (try --guess NAME=V; a coordinate turning at a constant speed \
                 needs --speed NAME=V)",
            );
            text
        }
        AnalysisError::NoConvergence {
            t,
            iterations,
            step_norm,
            residual_norm,
            eqn_idx,
        } => format!(
            "the steady-state iteration of `{model}` did not converge in {iterations} iterations \
             at t = {t} (last weighted step {step_norm:.3e}, max |F| = {residual_norm:.3e} in {}); \
             try a guess closer to the operating point (--guess NAME=V)",
            eq(*eqn_idx)
        ),
        AnalysisError::NonFiniteResidual { eqn_idx, value } => format!(
            "the residual of `{model}` is not finite at the {}: {} = {value:?}",
            if steady { "guess" } else { "point" },
            eq(*eqn_idx)
        ),
        AnalysisError::NonFiniteJacobian {
            matrix,
            row,
            col,
            value,
        } => format!(
            "{matrix} of `{model}` is not finite at ({}, {}): {value:?}",
            eq(*row),
            unknown(*col)
        ),
        AnalysisError::NonFiniteInput { what, index, value } if *what != "t" => format!(
            "{what} of `{model}` is not finite at {}: {value:?}",
            unknown(*index)
        ),
        AnalysisError::SingularPencil { state, equation } => {
            let mut text = format!(
                "the linearisation of `{model}` is singular: det(A − λE) = 0 for every λ (the \
                 DAE is not regular at this point), so it has no modes"
            );
            if let Some(k) = state {
                let _ = write!(text, "; no equation depends on {} or its rate", unknown(*k));
            } else if let Some(i) = equation {
                let _ = write!(text, "; {} depends on no state and no rate", eq(*i));
            }
            text
        }
        other => format!("`{model}`: {other}"),
    }
}

/// Where a linearisation is taken.
#[derive(Clone, Debug)]
pub enum PointKind {
    /// The model's initial state with all rates zero.
    AtRest,
    /// A steady state ([`steady`]).
    Steady(OperatingPoint),
    /// The state of a simulation from t = 0 at its end time.
    Simulation,
}

impl PointKind {
    /// Its name in the JSON (`at_rest`, `steady`, `simulation`).
    pub fn name(&self) -> &'static str {
        match self {
            PointKind::AtRest => "at_rest",
            PointKind::Steady(_) => "steady",
            PointKind::Simulation => "simulation",
        }
    }
}

/// A point (t, y, y′) to linearise at.
#[derive(Clone, Debug)]
pub struct Point {
    /// How it was found.
    pub kind: PointKind,
    /// The time.
    pub t: f64,
    /// The state.
    pub y: Vec<f64>,
    /// The rates.
    pub yp: Vec<f64>,
}

impl Point {
    /// The model's initial state y(0) at rest (y′ = 0), at t = 0.
    pub fn at_rest(model: &dyn DaeModel) -> Result<Point, AnalysesError> {
        let y = initial_guess(model, &[])?;
        let n = y.len();
        Ok(Point {
            kind: PointKind::AtRest,
            t: 0.0,
            y,
            yp: vec![0.0; n],
        })
    }

    /// The steady state of [`steady`] at time `t`.
    pub fn steady(
        model: &dyn DaeModel,
        t: f64,
        guess: &[(String, f64)],
        speed: &[(String, f64)],
    ) -> Result<Point, AnalysesError> {
        let point = steady(model, t, guess, speed)?;
        Ok(Point {
            t: point.t,
            y: point.y.clone(),
            yp: point.yp.clone(),
            kind: PointKind::Steady(point),
        })
    }

    /// (T, y(T), y′(T)) of a simulation of `model` from its initial state to `settings.t_end`
    /// = T ([`run::simulate`] with its settings; the parameter overrides must already be
    /// applied, `settings.sets` empty). Only the end is sampled.
    pub fn simulated(
        model: &mut dyn DaeModel,
        settings: &RunSettings,
    ) -> Result<Point, AnalysesError> {
        let settings = RunSettings {
            every: settings.t_end,
            ..settings.clone()
        };
        let result = run::simulate(model, &settings, None)?;
        let (Some(&t), Some(y)) = (result.t.last(), result.y.last()) else {
            return Err(AnalysesError::Analysis(format!(
                "the simulation of `{}` recorded no sample",
                settings.model_name
            )));
        };
        Ok(Point {
            kind: PointKind::Simulation,
            t,
            y: y.clone(),
            yp: result.final_yp,
        })
    }
}

/// The linearisation of `model` at `point`, on the branches the point lies on.
///
/// # Errors
/// [`AnalysesError::Analysis`] for a model without an analytic Jacobian or a non-finite
/// residual or Jacobian at the point.
pub fn linearize_at(model: &dyn DaeModel, point: &Point) -> Result<Linearization, AnalysesError> {
    settle_modes(model, point.t, &point.y, &point.yp);
    analysis::linearize(model, point.t, &point.y, &point.yp)
        .map_err(|e| AnalysesError::Analysis(named_error(&e, model.info(), &[], false)))
}

/// A dense matrix as rows.
pub fn rows(m: &Mat<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

/// The states that count when a mode shape's dominant states are chosen: every state except
/// a velocity `der(X)` whose coordinate X is a state too (its component is λ times X's, so it
/// would dominate every fast mode), and the energy audit's `W_supplied`.
pub fn shape_states(info: &ModelInfo) -> Vec<bool> {
    info.states
        .iter()
        .map(|s| coordinate_of_velocity(info, &s.name).is_none() && s.name != "W_supplied")
        .collect()
}

/// The dominant states of a mode shape given by its magnitudes: the states of
/// [`shape_states`] (all states if none has a non-zero component) whose magnitude is at least
/// a tenth of the largest among them, largest first, at most `max`; with their magnitude
/// relative to that largest.
pub fn dominant(magnitudes: &[f64], counted: &[bool], max: usize) -> Vec<(usize, f64)> {
    let pick = |use_all: bool| -> Vec<(usize, f64)> {
        let largest = magnitudes
            .iter()
            .zip(counted)
            .filter(|(_, c)| use_all || **c)
            .map(|(m, _)| *m)
            .fold(0.0_f64, f64::max);
        if largest <= 0.0 {
            return Vec::new();
        }
        let mut picked: Vec<(usize, f64)> = magnitudes
            .iter()
            .enumerate()
            .filter(|&(i, m)| (use_all || counted[i]) && *m >= 0.1 * largest)
            .map(|(i, m)| (i, m / largest))
            .collect();
        picked.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        picked.truncate(max);
        picked
    };
    let picked = pick(false);
    if picked.is_empty() {
        pick(true)
    } else {
        picked
    }
}
