//! Forward parameter sensitivities s_k = ∂y/∂p_k, solved with the state as SUNDIALS IDAS does
//! with its *staggered corrector* (`IDA_STAGGERED`; Hindmarsh et al., ACM TOMS 31(3), 2005;
//! the IDAS user guide's "Forward sensitivity analysis" chapter; Maly & Petzold, "Numerical
//! methods and software for sensitivity analysis of differential-algebraic systems", Appl.
//! Numer. Math. 20, 1996).
//!
//! # Method
//!
//! Differentiating F(t, y(t; p), y′(t; p); p) = 0 by a parameter (or input) column p_k gives
//! the sensitivity equations, linear in s_k:
//!
//! ∂F/∂y · s_k + ∂F/∂y′ · s′_k + ∂F/∂p_k = 0.
//!
//! Their history φ^s is kept beside y's φ (`History`: every rescaling, restore, update,
//! prediction and interpolation of φ is applied to φ^s with the same coefficients), so step
//! and order changes and output interpolation work on s exactly as on y. In each step, *after*
//! the state's corrector has converged to (y_n, y′_n), the model's ∂F/∂y and ∂F/∂y′
//! ([`Jacobian::parts`], in the pattern's order) and ∂F/∂p ([`ParameterJacobian`]) are
//! evaluated once at (t_n, y_n, y′_n); s_k is predicted from φ^s as y is from φ, and corrected
//! with s′_k = s′⁽⁰⁾_k + c_j (s_k − s⁽⁰⁾_k), the corrector formula of y, by the iteration
//!
//! s_k ← s_k − σ G⁻¹ (∂F/∂y s_k + ∂F/∂y′ s′_k + ∂F/∂p_k),
//!
//! with the corrector's factorised iteration matrix G (formed at the predictor, perhaps some
//! steps ago, at c_j,old) and σ = 2/(1 + c_j/c_j,old) its usual scaling. The residual is the
//! exact one at the new point (products in the pattern, no model call per iteration), so the
//! iteration converges to the exact solution of the discretised sensitivity equation at the
//! rate of ‖I − σ G⁻¹ G_n‖; it has converged by the corrector's test (rate-scaled correction
//! ≤ 0.33 in the sensitivities' weighted norm, the largest over the k sensitivities, at most
//! [`crate::BdfConfig::max_newton_iters`] iterations). When it does not converge, G is
//! re-formed *at the converged point* from the parts already evaluated
//! (G_n = ∂F/∂y + c_j ∂F/∂y′, no model call), after which one iteration solves the linear
//! equation to round-off and the second confirms it; only if that fails too is the step
//! retried with a smaller step (a convergence failure).
//!
//! **Weights and error control.** Sensitivity k has the weights w_i = 1/(κ (rtol |s_ik| +
//! atol_i / p̄_k)) (IDAS's estimated sensitivity tolerances `atolS = atol/|p̄|`), with p̄_k
//! the magnitude of the parameter (|p_k|, 1 for a zero parameter and for inputs) unless given
//! ([`SensitivityConfig::scales`]). They drive the sensitivity corrector's convergence test.
//! With [`SensitivityConfig::error_control`] (IDAS's `errconS`) the corrections e^s_k =
//! s_k − s⁽⁰⁾_k also enter the local error test and the order selection: every estimate is the
//! largest of y's and the sensitivities' (IDAS's `IDASensUpdateNorm`). Without it the
//! step sizes are the state's alone and s is as accurate as the state's steps make it.
//!
//! **Initial values.** s_k(t₀) is the column k of [`ParameterJacobian::initial_state_derivatives`];
//! then, as `ic` does for y (IDA_YA_YDP_INIT), the differential components' s′_k(t₀) and the
//! algebraic components' s_k(t₀) are solved from the linearised consistency condition at the
//! consistent (t₀, y₀, y′₀): one linear solve with the initial-value matrix (column j is ∂F/∂y′_j
//! or ∂F/∂y_j by kind) and one refinement, whatever [`crate::BdfConfig::calc_ic`] says (the model
//! gives no s′(t₀), and its ∂y₀/∂p of an algebraic component need not satisfy the constraint).
//!
//! **Events.** [`crate::HybridSolver`] passes sensitivities to its segments. A restart at a
//! stop time where nothing changes keeps s (continuous there) and makes s′ consistent again.
//! A mode change after t₀ — a time event, a state event, a reset — stops the run with
//! [`SolveError::SensitivitiesAcrossEvent`]: at an event at τ(p) the sensitivities jump by
//! (y′⁻ − y′⁺) dτ/dp (and by the reset's Jacobian), and a time switch's t* = −b/a may depend
//! on the parameters too, which the model contract does not say. Only if t* does not depend on
//! p and nothing is reset are the differential components of s continuous (the algebraic ones
//! then follow from the new branch's linearised constraint, as at a restart); that case is not
//! told apart yet either. The initial mode decision at t₀ is supported.
//!
//! **Cost.** Per step: one evaluation of ∂F/∂y, ∂F/∂y′ and ∂F/∂p, and per sensitivity one
//! residual product and one linear solve per iteration (mostly one or two iterations) with the
//! factorisation the state already has; N finite-difference runs instead cost N more runs of
//! the state's whole work (Newton residuals, Jacobians, factorisations). The counts are in
//! [`crate::Statistics`] (`sens_derivative_evals`, `sens_residual_evals`,
//! `sens_linear_solves`, `sens_conv_fails`); `runtime/tests/sensitivities.rs` prints them for
//! its damped oscillator.
//!
//! The module keeps [`SensitivityState`]; it must not know about step selection beyond
//! reading the history, and it talks to the model through [`ParameterJacobian`] and
//! [`Jacobian::parts`] only. Stepping does not allocate.

use faer::{MatMut, MatRef};

use crate::error::SolveError;
use crate::history::N_PHI;
use crate::info::ModelInfo;
use crate::model::{DaeModel, Jacobian, ParameterJacobian};
use crate::newton::{StepFailure, first_non_finite};
use crate::pattern::Pattern;
use crate::solver::Solver;
use crate::weights::{Weights, worst_component, wrms};

/// Newton's convergence constant (IDA `epsNewt`), for the sensitivity corrector too.
const EPS_NEWT: f64 = 0.33;
/// The maximum observed convergence rate (IDA `RATEMAX`).
const RATE_MAX: f64 = 0.9;

/// Which forward sensitivities a [`Solver`] computes, and how.
///
/// The columns are those of [`ParameterJacobian`]: column c < n_params is ∂/∂p_c, column
/// n_params + m is ∂/∂u_m (input m). The sensitivities are then read as an n × k matrix whose
/// column j belongs to `columns[j]` ([`Solver::sensitivities`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SensitivityConfig {
    /// The parameter and input columns to compute s = ∂y/∂p for, in the order they are
    /// returned (repeats allowed, though pointless).
    pub columns: Vec<usize>,
    /// Include the sensitivities in the local error test and the order selection (IDAS's
    /// `errconS`). Default `false`: the steps are the state's, and s is as accurate as those
    /// steps make it. `runtime/tests/sensitivities.rs` measures the difference: at rtol 1e-8
    /// both meet 1e-6 relative on its linear problems (see the test's documentation).
    pub error_control: bool,
    /// The scale p̄ of each column (length of `columns`), positive: sensitivity j is held to
    /// rtol relative and atol/p̄_j absolute. `None` (the default) takes |p| of a parameter
    /// (1 when it is zero) and 1 for an input.
    pub scales: Option<Vec<f64>>,
}

impl SensitivityConfig {
    /// Sensitivities for `columns`, without error control and with the default scales.
    pub fn new(columns: &[usize]) -> Self {
        Self {
            columns: columns.to_vec(),
            error_control: false,
            scales: None,
        }
    }

    /// The same with [`SensitivityConfig::error_control`] set to `on`.
    pub fn with_error_control(mut self, on: bool) -> Self {
        self.error_control = on;
        self
    }
}

/// The sensitivities' state in a [`Solver`]: the model's derivative capabilities, the chosen
/// columns and scales, the derivatives at the last point, the corrector's iterates and the
/// weights (IDAS's `yySpredict`, `ypSpredict`, `eeS`, `ewtS`, `ssS`). Every vector of
/// sensitivities is n·k long, sensitivity j at `j*n..(j+1)*n`.
pub(crate) struct SensitivityState<'m> {
    pj: &'m dyn ParameterJacobian,
    jacobian: &'m dyn Jacobian,
    /// The chosen columns of ∂F/∂(p, u).
    columns: Vec<usize>,
    /// The number of columns of ∂F/∂(p, u): n_params + n_inputs.
    n_cols: usize,
    error_control: bool,
    /// p̄ of every sensitivity.
    scales: Vec<f64>,
    /// ∂F/∂y and ∂F/∂y′ at the last point, in the pattern's order.
    dfdy: Vec<f64>,
    dfdyp: Vec<f64>,
    /// ∂F/∂(p, u) at the last point, n × n_cols, column-major.
    dfdp: Vec<f64>,
    /// The iterates s and s′, their predictors, the correction e^s = s − s⁽⁰⁾.
    s: Vec<f64>,
    sp: Vec<f64>,
    s_pred: Vec<f64>,
    sp_pred: Vec<f64>,
    ee: Vec<f64>,
    /// The sensitivity residuals, then the corrections solved from them.
    res: Vec<f64>,
    /// Scratch for the error estimates at neighbouring orders.
    work: Vec<f64>,
    /// The corrector's weights and the local error test's (zeros for suppressed components).
    ewt: Vec<f64>,
    ewt_err: Vec<f64>,
    /// The rate factor s = ρ/(1 − ρ) of the sensitivity corrector (IDAS's `ssS`).
    rate: f64,
    /// The LU factorisations counted when the rate was last reset: a new one resets it.
    seen_factorizations: usize,
    /// s and s′ at the last returned time.
    out_s: Vec<f64>,
    out_sp: Vec<f64>,
}

/// Whether every entry of `v` is finite, in one branch-free pass: x·0 is ±0 for a finite x
/// and NaN for an infinite or NaN one, so the sum of the products is zero exactly when every
/// entry is finite (four partial sums, so that the loop vectorises).
fn all_finite(v: &[f64]) -> bool {
    let mut acc = [0.0_f64; 4];
    let chunks = v.chunks_exact(4);
    let tail: f64 = chunks.remainder().iter().map(|x| x * 0.0).sum();
    for chunk in chunks {
        for (a, x) in acc.iter_mut().zip(chunk) {
            *a += x * 0.0;
        }
    }
    acc.iter().sum::<f64>() + tail == 0.0
}

impl<'m> SensitivityState<'m> {
    /// Checks that `model` can give sensitivities for `config` and sizes the state.
    pub(crate) fn new<M: DaeModel + ?Sized>(
        model: &'m M,
        config: &SensitivityConfig,
    ) -> Result<Self, SolveError> {
        let info = model.info();
        let unsupported = |missing, hint| SolveError::SensitivitiesUnsupported {
            model: info.name.clone(),
            missing,
            hint,
        };
        let pj = model.parameter_jacobian().ok_or_else(|| {
            unsupported(
                "parameter derivatives ∂F/∂p",
                "DaeModel::parameter_jacobian returns None",
            )
        })?;
        let jacobian = model
            .jacobian()
            .ok_or_else(|| unsupported("analytic Jacobian", "DaeModel::jacobian returns None"))?;
        let (n, n_params, n_inputs) = (info.n_states(), info.n_params(), info.n_inputs());
        let n_cols = n_params + n_inputs;
        if let Some(&column) = config.columns.iter().find(|&&c| c >= n_cols) {
            return Err(SolveError::InvalidSensitivityColumn {
                model: info.name.clone(),
                column,
                n_params,
                n_inputs,
            });
        }
        let k = config.columns.len();
        let scales = match &config.scales {
            Some(scales) if scales.len() != k => {
                return Err(SolveError::LengthMismatch {
                    what: "sensitivity scales (one per column)",
                    expected: k,
                    found: scales.len(),
                });
            }
            Some(scales) => scales.clone(),
            None => config
                .columns
                .iter()
                .map(|&c| {
                    let p = if c < n_params {
                        model.param(c).abs()
                    } else {
                        1.0
                    };
                    if p > 0.0 && p.is_finite() { p } else { 1.0 }
                })
                .collect(),
        };
        if let Some((j, &value)) = scales
            .iter()
            .enumerate()
            .find(|(_, s)| !(**s > 0.0 && s.is_finite()))
        {
            return Err(SolveError::InvalidSensitivityScale {
                column: config.columns[j],
                value,
            });
        }
        let nnz = jacobian.pattern().nnz();
        let nk = n * k;
        Ok(Self {
            pj,
            jacobian,
            columns: config.columns.clone(),
            n_cols,
            error_control: config.error_control,
            scales,
            dfdy: vec![0.0; nnz],
            dfdyp: vec![0.0; nnz],
            dfdp: vec![0.0; n * n_cols],
            s: vec![0.0; nk],
            sp: vec![0.0; nk],
            s_pred: vec![0.0; nk],
            sp_pred: vec![0.0; nk],
            ee: vec![0.0; nk],
            res: vec![0.0; nk],
            work: vec![0.0; nk],
            ewt: vec![0.0; nk],
            ewt_err: vec![0.0; nk],
            rate: 20.0,
            seen_factorizations: 0,
            out_s: vec![0.0; nk],
            out_sp: vec![0.0; nk],
        })
    }

    /// The number of sensitivities k.
    pub(crate) fn len(&self) -> usize {
        self.columns.len()
    }

    /// The chosen columns.
    pub(crate) fn columns(&self) -> &[usize] {
        &self.columns
    }

    /// s and s′ at the last returned time (n·k each).
    pub(crate) fn output(&self) -> (&[f64], &[f64]) {
        (&self.out_s, &self.out_sp)
    }

    /// s and s′ at the last returned time, to be written.
    pub(crate) fn output_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        (&mut self.out_s, &mut self.out_sp)
    }

    /// Sets the weights from the sensitivities s = φ^s₀ (IDAS's `IDASensEwtSet`).
    pub(crate) fn set_weights(&mut self, weights: &Weights, s: &[f64]) {
        let n = s.len() / self.len().max(1);
        for (j, &scale) in self.scales.iter().enumerate() {
            for i in 0..n {
                let idx = j * n + i;
                let w = weights.scaled_weight(i, s[idx], scale);
                self.ewt[idx] = w;
                self.ewt_err[idx] = if weights.in_error_test(i) { w } else { 0.0 };
            }
        }
    }

    /// Evaluates ∂F/∂y, ∂F/∂y′ and ∂F/∂(p, u) at (t, y, y′); the first non-finite equation,
    /// if any.
    fn derivatives(&mut self, t: f64, y: &[f64], yp: &[f64]) -> Option<usize> {
        let n = y.len();
        self.jacobian
            .parts(t, y, yp, &mut self.dfdy, &mut self.dfdyp);
        self.pj.residual_parameter_derivatives(
            t,
            y,
            yp,
            MatMut::from_column_major_slice_mut(&mut self.dfdp, n, self.n_cols),
        );
        let used = |c: usize| c * n..(c + 1) * n;
        if all_finite(&self.dfdy)
            && all_finite(&self.dfdyp)
            && self
                .columns
                .iter()
                .all(|&c| all_finite(&self.dfdp[used(c)]))
        {
            return None;
        }
        // A non-finite derivative (rare: the step is then retried): blame the first row of a
        // used column of ∂F/∂p that has one, else the first equation.
        (0..n)
            .find(|&row| {
                self.columns
                    .iter()
                    .any(|&c| !self.dfdp[used(c)][row].is_finite())
            })
            .or(Some(0))
    }

    /// res_j = ∂F/∂y s_j + ∂F/∂y′ s′_j + ∂F/∂p_{c_j} for every sensitivity j, from the
    /// derivatives last evaluated.
    fn residuals(&mut self, pattern: &Pattern, s: &[f64], sp: &[f64]) {
        let n = pattern.n();
        let (col_ptr, row_idx) = (pattern.col_ptr(), pattern.row_idx());
        for (j, &c) in self.columns.iter().enumerate() {
            let res = &mut self.res[j * n..(j + 1) * n];
            res.copy_from_slice(&self.dfdp[c * n..(c + 1) * n]);
            let (s, sp) = (&s[j * n..(j + 1) * n], &sp[j * n..(j + 1) * n]);
            for (col, (&a, &b)) in s.iter().zip(sp).enumerate() {
                let range = col_ptr[col]..col_ptr[col + 1];
                let entries = row_idx[range.clone()]
                    .iter()
                    .zip(&self.dfdy[range.clone()])
                    .zip(&self.dfdyp[range]);
                for ((&row, &dy), &dyp) in entries {
                    res[row] += dy * a + dyp * b;
                }
            }
        }
    }

    /// The largest weighted norm of the sensitivities in `v` (n·k) with the weights `w`, and
    /// the component (state index) with the largest weighted entry.
    fn norm(&self, v: &[f64], w: &[f64]) -> (f64, usize) {
        let n = v.len() / self.len().max(1);
        let mut worst = (0.0_f64, 0);
        for j in 0..self.len() {
            let range = j * n..(j + 1) * n;
            let norm = wrms(&v[range.clone()], &w[range.clone()]);
            if norm > worst.0 || norm.is_nan() {
                worst = (norm, worst_component(&v[range.clone()], &w[range]));
            }
        }
        worst
    }
}

impl<'m, M: DaeModel + ?Sized> Solver<'m, M> {
    /// Whether this solver computes sensitivities.
    pub(crate) fn has_sensitivities(&self) -> bool {
        self.sens.is_some()
    }

    /// Starts the sensitivities at t₀: s(t₀) = `s0` (n·k) or, when `None`, the model's
    /// ∂y(t₀)/∂p for the chosen columns; then s′ of the differential and s of the algebraic
    /// components from the linearised consistency condition at the history's (consistent)
    /// initial values. Allocation is fine here: this runs once per (re)start.
    pub(crate) fn init_sensitivities(&mut self, s0: Option<&[f64]>) -> Result<(), SolveError> {
        let Some(sens) = self.sens.as_mut() else {
            return Ok(());
        };
        let (n, k, t0) = (self.n, sens.len(), self.t0);
        let mut s = vec![0.0; n * k];
        match s0 {
            Some(s0) => s.copy_from_slice(s0),
            None => {
                let mut dy0dp = vec![0.0; n * sens.n_cols];
                sens.pj.initial_state_derivatives(
                    t0,
                    MatMut::from_column_major_slice_mut(&mut dy0dp, n, sens.n_cols),
                );
                for (j, &c) in sens.columns.iter().enumerate() {
                    s[j * n..(j + 1) * n].copy_from_slice(&dy0dp[c * n..(c + 1) * n]);
                }
            }
        }
        if let Some(idx) = first_non_finite(&s) {
            let state_idx = idx % n.max(1);
            return Err(SolveError::NonFiniteInitialValue {
                state_idx,
                state: self.model.info().state_name(state_idx).to_owned(),
                value: s[idx],
            });
        }
        let mut sp = vec![0.0; n * k];
        let (y0, yp0) = self.history.initial_values();
        self.stats.sens_derivative_evals += 1;
        if let Some(eqn_idx) = sens.derivatives(t0, y0, yp0) {
            return Err(SolveError::NonFiniteInitialResidual {
                t: t0,
                eqn_idx,
                equation: self.model.info().equation_name(eqn_idx).to_owned(),
                value: f64::NAN,
            });
        }
        if k > 0 {
            // The initial-value matrix: column j is ∂F/∂y′_j (differential) or ∂F/∂y_j.
            let (pattern, _, values) = self.newton.matrix_mut().structure_and_values_mut();
            let col_ptr = pattern.col_ptr();
            for j in 0..n {
                let range = col_ptr[j]..col_ptr[j + 1];
                let from = if self.weights.is_differential(j) {
                    &sens.dfdyp
                } else {
                    &sens.dfdy
                };
                values[range.clone()].copy_from_slice(&from[range]);
            }
            self.newton
                .matrix_mut()
                .linear_solver_mut()
                .factor()
                .map_err(|pivot| SolveError::SingularInitialMatrix {
                    t: t0,
                    state_idx: pivot.column,
                    state: self.model.info().state_name(pivot.column).to_owned(),
                    eqn_idx: pivot.pivot_row,
                    equation: self.model.info().equation_name(pivot.pivot_row).to_owned(),
                })?;
            // The condition is linear: one solve, and one refinement against round-off.
            for _ in 0..2 {
                let (pattern, lin) = self.newton.matrix_mut().pattern_and_solver();
                sens.residuals(pattern, &s, &sp);
                self.stats.sens_residual_evals += k;
                for j in 0..k {
                    lin.solve_in_place(&mut sens.res[j * n..(j + 1) * n]);
                }
                self.stats.sens_linear_solves += k;
                for j in 0..k {
                    for i in 0..n {
                        let idx = j * n + i;
                        if self.weights.is_differential(i) {
                            sp[idx] -= sens.res[idx];
                        } else {
                            s[idx] -= sens.res[idx];
                        }
                    }
                }
            }
        }
        self.history.reset_sensitivities(&s, &sp);
        let sens = self.sens.as_mut().expect("checked above");
        sens.out_s.copy_from_slice(&s);
        sens.out_sp.copy_from_slice(&sp);
        sens.set_weights(&self.weights, &s);
        sens.rate = 20.0;
        Ok(())
    }

    /// The staggered sensitivity corrector of one step, after the state's corrector has
    /// converged (see the module documentation); on success the correction e^s = s_n − s⁽⁰⁾ is
    /// kept for the error test and the history update.
    pub(crate) fn sensitivity_solve(&mut self) -> Result<(), StepFailure> {
        let Some(sens) = self.sens.as_mut() else {
            return Ok(());
        };
        let (y, yp) = self.newton.iterate();
        self.stats.sens_derivative_evals += 1;
        if let Some(component) = sens.derivatives(self.tn, y, yp) {
            return Err(StepFailure::NonFiniteResidual { component });
        }
        self.history
            .predict_sensitivities(&mut sens.s_pred, &mut sens.sp_pred);
        if self.stats.lu_factorizations != sens.seen_factorizations {
            sens.seen_factorizations = self.stats.lu_factorizations;
            sens.rate = 20.0;
        } else if self.newton.cj_changed() {
            sens.rate = 100.0;
        }
        let mut fresh = false;
        loop {
            match self.sensitivity_iterations() {
                Ok(()) => return Ok(()),
                Err(failure) => {
                    self.stats.sens_conv_fails += 1;
                    if fresh || !matches!(failure, StepFailure::Convergence { .. }) {
                        return Err(failure);
                    }
                    // G at the converged point from the parts at hand: the linear equation is
                    // then solved to round-off in one iteration.
                    let sens = self.sens.as_mut().expect("checked above");
                    self.stats.lu_factorizations += 1;
                    self.newton
                        .factor_from_parts(&sens.dfdy, &sens.dfdyp)
                        .map_err(StepFailure::Singular)?;
                    sens.seen_factorizations = self.stats.lu_factorizations;
                    sens.rate = 20.0;
                    fresh = true;
                }
            }
        }
    }

    /// The iterations of the sensitivity corrector from the predictor.
    fn sensitivity_iterations(&mut self) -> Result<(), StepFailure> {
        let Some(sens) = self.sens.as_mut() else {
            return Ok(());
        };
        let (n, k) = (self.n, sens.len());
        let (cj, scale) = (self.newton.cj(), self.newton.correction_scale());
        sens.s.copy_from_slice(&sens.s_pred);
        sens.sp.copy_from_slice(&sens.sp_pred);
        sens.ee.fill(0.0);
        let mut oldnrm = 0.0;
        let max_iters = self.config.max_newton_iters;
        for m in 0..max_iters {
            let (pattern, lin) = self.newton.matrix_mut().pattern_and_solver();
            // Borrow the iterates apart from the state they are kept in.
            let (s, sp) = (std::mem::take(&mut sens.s), std::mem::take(&mut sens.sp));
            sens.residuals(pattern, &s, &sp);
            sens.s = s;
            sens.sp = sp;
            self.stats.sens_residual_evals += k;
            for j in 0..k {
                lin.solve_in_place(&mut sens.res[j * n..(j + 1) * n]);
            }
            self.stats.sens_linear_solves += k;
            for idx in 0..n * k {
                let step = -scale * sens.res[idx];
                sens.res[idx] = step;
                sens.ee[idx] += step;
                sens.s[idx] = sens.s_pred[idx] + sens.ee[idx];
                sens.sp[idx] = sens.sp_pred[idx] + cj * sens.ee[idx];
            }
            let (delnrm, component) = sens.norm(&sens.res, &sens.ewt);
            if !delnrm.is_finite() {
                return Err(StepFailure::Convergence { component });
            }
            if m == 0 {
                oldnrm = delnrm;
                if delnrm <= 0.0001 * 0.0001 * EPS_NEWT {
                    return Ok(());
                }
            } else {
                let rate = (delnrm / oldnrm).powf(1.0 / m as f64);
                if rate > RATE_MAX {
                    return Err(StepFailure::Convergence { component });
                }
                sens.rate = rate / (1.0 - rate);
            }
            if sens.rate * delnrm <= EPS_NEWT {
                return Ok(());
            }
            if m + 1 == max_iters {
                return Err(StepFailure::Convergence { component });
            }
        }
        Err(StepFailure::Convergence { component: 0 })
    }

    /// The sensitivities' error norms for the local error test at order `kk`: the largest
    /// weighted norm over the sensitivities of e^s, e^s + φ^s_k and e^s + φ^s_k + φ^s_{k−1}
    /// (the estimates at orders k, k − 1, k − 2, without σ and the formula's scale), and the
    /// state index with the largest weighted e^s. Zeros without error control.
    pub(crate) fn sensitivity_error_norms(&mut self, kk: usize) -> ([f64; 3], usize) {
        let Some(sens) = self.sens.as_mut().filter(|sens| sens.error_control) else {
            return ([0.0; 3], 0);
        };
        let (norm_k, component) = sens.norm(&sens.ee, &sens.ewt_err);
        let mut norms = [norm_k, 0.0, 0.0];
        if kk > 1 {
            for ((w, p), e) in sens
                .work
                .iter_mut()
                .zip(self.history.phi_s(kk))
                .zip(&sens.ee)
            {
                *w = p + e;
            }
            norms[1] = sens.norm(&sens.work, &sens.ewt_err).0;
            if kk > 2 {
                for (w, p) in sens.work.iter_mut().zip(self.history.phi_s(kk - 1)) {
                    *w += p;
                }
                norms[2] = sens.norm(&sens.work, &sens.ewt_err).0;
            }
        }
        (norms, component)
    }

    /// The sensitivities' error norm of the estimate at order `kk` + 1 (e^s − φ^s_{k+1}),
    /// for the order selection after an accepted step; 0 without error control.
    pub(crate) fn sensitivity_error_norm_raised(&mut self, kk: usize) -> f64 {
        let Some(sens) = self.sens.as_mut().filter(|sens| sens.error_control) else {
            return 0.0;
        };
        if kk + 1 >= N_PHI {
            return 0.0;
        }
        for ((w, e), p) in sens
            .work
            .iter_mut()
            .zip(&sens.ee)
            .zip(self.history.phi_s(kk + 1))
        {
            *w = e - p;
        }
        sens.norm(&sens.work, &sens.ewt_err).0
    }

    /// The accepted step's sensitivity correction, into the history (after
    /// [`crate::history::History::update_differences`]).
    pub(crate) fn update_sensitivity_history(&mut self) {
        if let Some(sens) = &self.sens {
            self.history.update_sensitivity_differences(&sens.ee);
        }
    }

    /// The weighted norm of s′(t₀) for the first step's size, when the sensitivities are in
    /// the error test (IDAS includes them); 0 otherwise.
    pub(crate) fn initial_sensitivity_rate_norm(&self) -> f64 {
        match &self.sens {
            Some(sens) if sens.error_control => {
                sens.norm(self.history.initial_sensitivities().1, &sens.ewt_err)
                    .0
            }
            _ => 0.0,
        }
    }

    /// The columns of ∂F/∂(p, u) whose sensitivities this solver computes (empty without
    /// sensitivities).
    pub fn sensitivity_columns(&self) -> &[usize] {
        self.sens.as_ref().map_or(&[], |sens| sens.columns())
    }

    /// The sensitivities s = ∂y/∂p at [`Solver::t`]: an n × k matrix whose column j is the
    /// sensitivity to column `sensitivity_columns()[j]`; `None` without sensitivities.
    pub fn sensitivities(&self) -> Option<MatRef<'_, f64>> {
        self.sens
            .as_ref()
            .map(|sens| MatRef::from_column_major_slice(sens.output().0, self.n, sens.len()))
    }

    /// Their time derivatives s′ at [`Solver::t`], as [`Solver::sensitivities`].
    pub fn sensitivity_derivatives(&self) -> Option<MatRef<'_, f64>> {
        self.sens
            .as_ref()
            .map(|sens| MatRef::from_column_major_slice(sens.output().1, self.n, sens.len()))
    }

    /// Writes s(t) and s′(t) (each n × k, as [`Solver::sensitivities`]) from the
    /// interpolating polynomial of the last step, as [`Solver::interpolate`] does for y; t
    /// must lie within the last step (or equal t₀ before the first step).
    pub fn interpolate_sensitivities(
        &self,
        t: f64,
        mut s: MatMut<'_, f64>,
        mut sp: MatMut<'_, f64>,
    ) -> Result<(), SolveError> {
        let Some(sens) = &self.sens else {
            return Err(SolveError::NoSensitivities);
        };
        let (n, k) = (self.n, sens.len());
        for (what, m) in [("s", s.as_ref()), ("sp", sp.as_ref())] {
            if m.nrows() != n || m.ncols() != k {
                return Err(SolveError::LengthMismatch {
                    what: if what == "s" {
                        "s (rows: states; columns: sensitivities)"
                    } else {
                        "sp (rows: states; columns: sensitivities)"
                    },
                    expected: n * k,
                    found: m.nrows() * m.ncols(),
                });
            }
        }
        self.check_in_last_step(t)?;
        if self.stats.steps == 0 {
            let (s0, sp0) = self.history.initial_sensitivities();
            for j in 0..k {
                for i in 0..n {
                    s[(i, j)] = s0[j * n + i];
                    sp[(i, j)] = sp0[j * n + i];
                }
            }
            return Ok(());
        }
        let (order, cs, ds) = self.history.interpolation(self.tn, t);
        for j in 0..k {
            for i in 0..n {
                let idx = j * n + i;
                let mut v = self.history.phi_s(0)[idx];
                let mut d = 0.0;
                for q in 1..=order {
                    let p = self.history.phi_s(q)[idx];
                    v += cs[q] * p;
                    d += ds[q] * p;
                }
                s[(i, j)] = v;
                sp[(i, j)] = d;
            }
        }
        Ok(())
    }
}

/// The sensitivities of a model's outputs, dg/dp = ∂g/∂y s + ∂g/∂y′ s′ + ∂g/∂p, from the
/// state's sensitivities: what a table of `d(out)/d(p)` columns is made of. Holds the scratch
/// for the model's output derivatives, so that evaluating it at many times does not allocate.
pub struct OutputSensitivities {
    columns: Vec<usize>,
    n: usize,
    n_out: usize,
    n_cols: usize,
    dgdy: Vec<f64>,
    dgdyp: Vec<f64>,
    dgdp: Vec<f64>,
}

impl OutputSensitivities {
    /// The output sensitivities of a model described by `info` for the sensitivity columns
    /// `columns` (those of the [`SensitivityConfig`] the state's sensitivities came from).
    pub fn new(info: &ModelInfo, columns: &[usize]) -> Self {
        let (n, n_out) = (info.n_states(), info.n_outputs());
        let n_cols = info.n_params() + info.n_inputs();
        Self {
            columns: columns.to_vec(),
            n,
            n_out,
            n_cols,
            dgdy: vec![0.0; n_out * n],
            dgdyp: vec![0.0; n_out * n],
            dgdp: vec![0.0; n_out * n_cols],
        }
    }

    /// Writes dg/dp (n_outputs × k, column j for `columns[j]`) at (t, y, y′) with the state's
    /// sensitivities `s` and `sp` there (n × k, as [`Solver::sensitivities`] and
    /// [`Solver::sensitivity_derivatives`] return them).
    ///
    /// # Panics
    ///
    /// When a matrix's dimensions do not match the model and the columns.
    #[allow(clippy::too_many_arguments)]
    pub fn evaluate(
        &mut self,
        model: &dyn ParameterJacobian,
        t: f64,
        y: &[f64],
        yp: &[f64],
        s: MatRef<'_, f64>,
        sp: MatRef<'_, f64>,
        mut out: MatMut<'_, f64>,
    ) {
        let (n, n_out, k) = (self.n, self.n_out, self.columns.len());
        assert!(
            s.nrows() == n && s.ncols() == k && sp.nrows() == n && sp.ncols() == k,
            "s and s′ must be {n} × {k}"
        );
        assert!(
            out.nrows() == n_out && out.ncols() == k,
            "the output sensitivities are {n_out} × {k}"
        );
        model.output_derivatives(
            t,
            y,
            yp,
            MatMut::from_column_major_slice_mut(&mut self.dgdy, n_out, n),
            MatMut::from_column_major_slice_mut(&mut self.dgdyp, n_out, n),
            MatMut::from_column_major_slice_mut(&mut self.dgdp, n_out, self.n_cols),
        );
        for (j, &c) in self.columns.iter().enumerate() {
            for r in 0..n_out {
                let mut v = self.dgdp[c * n_out + r];
                for i in 0..n {
                    v += self.dgdy[i * n_out + r] * s[(i, j)]
                        + self.dgdyp[i * n_out + r] * sp[(i, j)];
                }
                out[(r, j)] = v;
            }
        }
    }
}
