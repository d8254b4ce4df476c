//! The error weights and the weighted norms every test of the solver is made in.
//!
//! [`Weights`] holds the tolerances (rtol, a per-component atol, the tolerance fraction κ) and
//! the weights derived from them at the current solution: `ewt`, w_i = 1/(κ (rtol |y_i| +
//! atol_i)) (IDA's `ewt`, set by `IDAEwtSet` after every step), and `ewt_err`, the weights of
//! the local error test, equal to `ewt` except for zeros at the algebraic components when they
//! are excluded from the test ([`crate::BdfConfig::suppress_algebraic`], IDA's `suppressalg`,
//! which multiplies `ewt` by the differential/algebraic mask `id`). The norms are IDA's
//! weighted root mean square (`IDAWrmsNorm`). This module must not know about the history, the
//! corrector or the model.

use crate::config::BdfConfig;

/// The weighted root-mean-square norm sqrt(Σ (w_i v_i)² / n) (IDA's `IDAWrmsNorm`).
pub(crate) fn wrms(v: &[f64], w: &[f64]) -> f64 {
    let sum: f64 = v.iter().zip(w).map(|(vi, wi)| (vi * wi) * (vi * wi)).sum();
    (sum / v.len().max(1) as f64).sqrt()
}

/// The index of the largest |w_i v_i|.
pub(crate) fn worst_component(v: &[f64], w: &[f64]) -> usize {
    let mut best = 0;
    let mut best_val = -1.0;
    for (idx, (vi, wi)) in v.iter().zip(w).enumerate() {
        let val = (vi * wi).abs();
        if val > best_val || val.is_nan() {
            best = idx;
            best_val = if val.is_nan() { f64::INFINITY } else { val };
        }
    }
    best
}

/// The tolerances and the error weights at the current solution (IDA's `ewt`, `rtol`,
/// `atol`/`Vatol` and `suppressalg`).
///
/// The weights are only written by [`Weights::set`], always both together, so that `ewt_err`
/// is `ewt` with the suppressed components zeroed.
pub(crate) struct Weights {
    /// The relative tolerance.
    rtol: f64,
    /// The absolute tolerance of every component (a scalar atol repeated).
    atol: Vec<f64>,
    /// The tolerance fraction κ: each step's local error is held to κ times the tolerances.
    fraction: f64,
    /// Whether the algebraic components are left out of the local error test.
    suppress_algebraic: bool,
    /// Whether each component is differential (IDA's `id` vector: 1 differential, 0 algebraic).
    differential: Vec<bool>,
    /// w_i = 1/(κ (rtol |y_i| + atol_i)): Newton's convergence test, difference-quotient
    /// increments, the first step (IDA's `ewt`).
    ewt: Vec<f64>,
    /// The weights of the local error test: `ewt`, with zeros for suppressed algebraic
    /// components.
    ewt_err: Vec<f64>,
}

impl Weights {
    /// The tolerances of `config` (`atol` already expanded to one per component and
    /// validated) for components of the given kinds; the weights are zero until
    /// [`Weights::set`].
    pub(crate) fn new(config: &BdfConfig, atol: Vec<f64>, differential: Vec<bool>) -> Self {
        let n = atol.len();
        Self {
            rtol: config.rtol,
            atol,
            fraction: config.tolerance_fraction,
            suppress_algebraic: config.suppress_algebraic,
            differential,
            ewt: vec![0.0; n],
            ewt_err: vec![0.0; n],
        }
    }

    /// The tolerance κ (rtol |v| + atol_i) of component i at the value v.
    pub(crate) fn tolerance(&self, i: usize, v: f64) -> f64 {
        self.fraction * (self.rtol * v.abs() + self.atol[i])
    }

    /// The weight 1/(κ (rtol |v| + atol_i)) of component i at the value v.
    pub(crate) fn weight(&self, i: usize, v: f64) -> f64 {
        1.0 / self.tolerance(i, v)
    }

    /// The weight 1/(κ (rtol |v| + atol_i / p̄)) of a sensitivity of component i with respect
    /// to a parameter of scale p̄ at the value v (IDAS's `ewtS` with its estimated
    /// tolerances `atolS = atol / |p̄|`).
    pub(crate) fn scaled_weight(&self, i: usize, v: f64, scale: f64) -> f64 {
        1.0 / (self.fraction * (self.rtol * v.abs() + self.atol[i] / scale))
    }

    /// Whether component i takes part in the local error test (not a suppressed algebraic
    /// component).
    pub(crate) fn in_error_test(&self, i: usize) -> bool {
        !self.suppress_algebraic || self.differential[i]
    }

    /// Sets the error weights from the solution y (IDA's `IDAEwtSet`).
    pub(crate) fn set(&mut self, y: &[f64]) {
        for (i, &yi) in y.iter().enumerate() {
            let w = self.weight(i, yi);
            self.ewt[i] = w;
            self.ewt_err[i] = if self.suppress_algebraic && !self.differential[i] {
                0.0
            } else {
                w
            };
        }
    }

    /// The error weights w (IDA's `ewt`).
    pub(crate) fn ewt(&self) -> &[f64] {
        &self.ewt
    }

    /// The weights of the local error test (`ewt` with the suppressed components zeroed).
    pub(crate) fn ewt_err(&self) -> &[f64] {
        &self.ewt_err
    }

    /// Whether component i is differential ([`crate::StateKind::Differential`]).
    pub(crate) fn is_differential(&self, i: usize) -> bool {
        self.differential[i]
    }

    /// The kind of every component: `true` for differential (IDA's `id`).
    pub(crate) fn differential(&self) -> &[bool] {
        &self.differential
    }
}
