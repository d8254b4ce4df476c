//! An analysis hook, not part of the solver's API: [`FormulaProbe`] drives the solver's own
//! history and coefficient code (`History::set_coefficients`, `History::predict`,
//! `History::update_differences` and the corrector's c_j of `step`) through a chosen sequence
//! of orders and step sizes, with the corrector's equation solved by the caller. Applied to a
//! history φ set to unit vectors, one step yields a column of the method's propagation matrix
//! for a linear test equation, so that the stability analysis of `docs/ndf.md` and
//! `runtime/tests/ndf_stability.rs` measures the implementation and not a re-derivation of it.
//! It takes no part in a solve.

use crate::config::Formula;
use crate::history::{History, MAX_ORDER, N_PHI};
use crate::step::{corrector_cj, formula_tables};

/// The solver's multistep history driven step by step by the caller (an analysis hook: see the
/// module documentation; hidden from the documented API on purpose).
#[doc(hidden)]
pub struct FormulaProbe {
    history: History,
    kappa: [f64; N_PHI],
    error_scale: [f64; N_PHI],
    y_pred: Vec<f64>,
    yp_pred: Vec<f64>,
    correction: Vec<f64>,
    first: bool,
}

impl FormulaProbe {
    /// The history of `formula` for `n` independent components, all zero, before a first step
    /// h0 (at order 1, as the solver starts; y′(t₀) = 0).
    pub fn new(formula: Formula, n: usize, h0: f64) -> Self {
        let zeros = vec![0.0; n];
        let mut history = History::new(n);
        history.reset(&zeros, &zeros);
        history.start(h0);
        let (kappa, error_scale) = formula_tables(formula);
        Self {
            history,
            kappa,
            error_scale,
            y_pred: zeros.clone(),
            yp_pred: zeros.clone(),
            correction: zeros,
            first: true,
        }
    }

    /// One accepted step of order `order` and size `h`, as the solver takes it: the
    /// coefficients for (h, order) with the rescaling of φ, the predictor y⁽⁰⁾, y′⁽⁰⁾, the
    /// corrector `corrector(y⁽⁰⁾, y′⁽⁰⁾, c_j, e)`, which must write the correction
    /// e = y − y⁽⁰⁾ that solves the caller's equation with y′ = y′⁽⁰⁾ + c_j e, and the update of
    /// the differences. Returns (c_j, IDA's error constant C_k). The order may rise by at most
    /// one per step (the caller keeps the controller's other rules).
    pub fn step(
        &mut self,
        order: usize,
        h: f64,
        corrector: impl FnOnce(&[f64], &[f64], f64, &mut [f64]),
    ) -> (f64, f64) {
        assert!((1..=MAX_ORDER).contains(&order) && order <= self.history.order_used() + 1);
        self.history.set_order(order);
        self.history.set_step(h);
        if self.first {
            self.history.rescale_first_step();
            self.first = false;
        }
        let (alphas, ck) = self.history.set_coefficients();
        let cj = corrector_cj(alphas, self.kappa[order], h);
        self.history.predict(&mut self.y_pred, &mut self.yp_pred);
        corrector(&self.y_pred, &self.yp_pred, cj, &mut self.correction);
        self.history.accept();
        self.history.update_differences(&self.correction);
        (cj, ck)
    }

    /// φ_j after the last step (φ₀ is the solution; at constant steps φ_j = ∇ʲ y_n).
    pub fn phi(&self, j: usize) -> &[f64] {
        self.history.phi(j)
    }

    /// The solver's interpolant of the history after the last step at t_n + `dt` (the order
    /// used, as `History::interpolate`), written to `y`.
    pub fn interpolate(&self, dt: f64, y: &mut [f64]) {
        let mut yp = vec![0.0; y.len()];
        self.history.interpolate(0.0, dt, y, &mut yp);
    }

    /// Overwrites φ_j (j = 0 … 5) for the next step.
    pub fn set_phi(&mut self, j: usize, values: &[f64]) {
        self.history.phi_mut(j).copy_from_slice(values);
    }

    /// The formula's local error constant relative to BDF's at `order`, the factor of every
    /// error estimate at that order.
    pub fn error_scale(&self, order: usize) -> f64 {
        self.error_scale[order]
    }
}
