//! The corrector: predictor, modified Newton iteration on
//! G(y) = F(t_n, y, y′⁽⁰⁾ + c_j (y − y⁽⁰⁾)) = 0, and the iteration matrix
//! ∂F/∂y + c_j ∂F/∂y′ (analytic from the model, or by difference quotients). An analytic matrix
//! is always formed together with the residual at the predictor, in one call of
//! [`Jacobian::residual_and_values`], so that a model can share their subexpressions; a
//! difference-quotient matrix costs one residual per group of structurally orthogonal columns
//! of the model's pattern (Curtis–Powell–Reid, [`crate::Colouring`]).
//!
//! The rules follow IDA (`IDANls` and the `idaNls*` functions of ida_nls.c, and the dense
//! difference-quotient Jacobian `idaLsDenseDQJac`): the matrix is re-formed on the first step,
//! when c_j has moved outside (0.6, 5/3) times the c_j it was formed with, or after a Newton
//! failure with a stale matrix; corrections from a stale matrix are scaled by 2/(1 + c_j/c_j,old).
//! The convergence test is s ‖δ‖ ≤ 0.33 with s = ρ/(1 − ρ) from the observed rate ρ (s = 20
//! after a new matrix, 100 when c_j changed, carried over between steps otherwise); ρ > 0.9 or
//! four iterations without convergence is a failure. This module is time-unaware except for
//! passing t_n to the model, and must not know about step-size selection.
//!
//! Its state is [`NewtonState`] (c_j and its companions, the convergence rate, the predicted and
//! corrected iterates) with the [`IterationMatrix`] (where G's values come from, the order they
//! are written in, and the linear solver); the predictor itself is
//! [`crate::history::History::predict`].

use crate::linear::{LinearSolver, ZeroPivot};
use crate::model::{DaeModel, Jacobian, LowRankJacobian};
use crate::pattern::{Colouring, Pattern};
use crate::solver::{Solver, UROUND};
use crate::weights::{worst_component, wrms};

/// Newton's convergence constant (IDA `epsNewt`).
const EPS_NEWT: f64 = 0.33;
/// The maximum observed convergence rate (IDA `RATEMAX`).
const RATE_MAX: f64 = 0.9;
/// The c_j ratio band outside of which the iteration matrix is re-formed (IDA: `XRATE` = 0.25,
/// band ((1 − XRATE)/(1 + XRATE), (1 + XRATE)/(1 − XRATE)) = (0.6, 5/3)).
const CJ_RATIO_LOW: f64 = 0.6;
const CJ_RATIO_HIGH: f64 = 5.0 / 3.0;

/// Why a step attempt failed, with the component to blame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum StepFailure {
    /// Newton did not converge; `component` has the largest weighted last correction.
    Convergence { component: usize },
    /// The residual had a non-finite component.
    NonFiniteResidual { component: usize },
    /// The iteration matrix had a zero pivot.
    Singular(ZeroPivot),
    /// The local error test failed; `component` has the largest weighted error.
    ErrorTest { component: usize },
}

impl StepFailure {
    pub(crate) fn component(self) -> usize {
        match self {
            Self::Convergence { component }
            | Self::NonFiniteResidual { component }
            | Self::ErrorTest { component } => component,
            Self::Singular(pivot) => pivot.column,
        }
    }
}

/// The index of the first non-finite entry.
pub(crate) fn first_non_finite(v: &[f64]) -> Option<usize> {
    v.iter().position(|x| !x.is_finite())
}

/// The iteration matrix G = ∂F/∂y + c_j ∂F/∂y′: where its values come from (the model's
/// analytic Jacobian, its low-rank split, or difference quotients over a colouring), the order
/// they are written in, and the linear solver that factorises it (IDA's linear solver
/// interface `IDALs`: `lsetup`/`lsolve`, with `idaLsDenseDQJac` for the quotients).
///
/// `ic` borrows it for the Newton matrix of the initial values.
pub(crate) struct IterationMatrix<'m> {
    /// The LU of G (or the Woodbury solve of its split), fed with values in `pattern`'s order.
    lin: LinearSolver,
    /// The model's analytic iteration matrix, if it has one.
    jacobian: Option<&'m dyn Jacobian>,
    /// Its split G = S + U Wᵀ, when the low-rank linear solver uses it.
    low_rank: Option<&'m dyn LowRankJacobian>,
    /// The order in which G's values are written: the model's pattern, or every entry.
    pattern: Pattern,
    /// The groups of structurally orthogonal columns of `pattern`, for difference quotients
    /// (only formed for a model without an analytic Jacobian).
    colouring: Colouring,
    /// The increment of every column of the last difference quotients.
    dq_inc: Vec<f64>,
}

impl<'m> IterationMatrix<'m> {
    /// The matrix for the given sources of values, solved by `lin`.
    pub(crate) fn new(
        lin: LinearSolver,
        jacobian: Option<&'m dyn Jacobian>,
        low_rank: Option<&'m dyn LowRankJacobian>,
        pattern: Pattern,
        colouring: Colouring,
    ) -> Self {
        let n = pattern.n();
        Self {
            lin,
            jacobian,
            low_rank,
            pattern,
            colouring,
            dq_inc: vec![0.0; n],
        }
    }

    /// The linear solver.
    pub(crate) fn linear_solver(&self) -> &LinearSolver {
        &self.lin
    }

    /// The linear solver, to factorise or solve with.
    pub(crate) fn linear_solver_mut(&mut self) -> &mut LinearSolver {
        &mut self.lin
    }

    /// The model's analytic Jacobian, if it has one.
    pub(crate) fn jacobian(&self) -> Option<&'m dyn Jacobian> {
        self.jacobian
    }

    /// The order in which the matrix's values are written.
    pub(crate) fn pattern(&self) -> &Pattern {
        &self.pattern
    }

    /// The groups of structurally orthogonal columns, for difference quotients.
    pub(crate) fn colouring(&self) -> &Colouring {
        &self.colouring
    }

    /// The pattern together with the linear solver, to form products in the pattern and
    /// solve with the factorisation at the same time.
    pub(crate) fn pattern_and_solver(&mut self) -> (&Pattern, &mut LinearSolver) {
        (&self.pattern, &mut self.lin)
    }

    /// The pattern and the colouring together with the linear solver's values in the
    /// pattern's order, to be written.
    pub(crate) fn structure_and_values_mut(&mut self) -> (&Pattern, &Colouring, &mut [f64]) {
        (&self.pattern, &self.colouring, self.lin.values_mut())
    }
}

/// The corrector's state: the c_j bookkeeping and convergence rate that decide when the
/// iteration matrix is re-formed, the predicted and corrected iterates, and the matrix (IDA's
/// `cj`, `cjold`, `cjlast`, `cjratio`, `ss`, `oldnrm`, the `yypredict`/`yppredict`,
/// `yy`/`yp`, `ee` and `delta` vectors of `idaNls`).
///
/// Only this module changes c_j's companions: `step` sets c_j for each attempt through
/// [`NewtonState::set_cj`] and reads the accepted correction through
/// [`NewtonState::correction`].
pub(crate) struct NewtonState<'m> {
    /// c_j of the current attempt (IDA's `cj`).
    cj: f64,
    /// c_j of the previous attempt (IDA's `cjlast`): a change sets s = 100.
    cjlast: f64,
    /// c_j at which the matrix was last formed (IDA's `cjold`).
    cjold: f64,
    /// c_j / c_j,old (IDA's `cjratio`): outside (0.6, 5/3) the matrix is re-formed, in between
    /// corrections are scaled by 2/(1 + c_j/c_j,old).
    cjratio: f64,
    /// The convergence-rate factor s = ρ/(1 − ρ) of the Newton test (IDA's `ss`).
    ss: f64,
    /// The norm of the first correction of the current iteration (IDA's `oldnrm`).
    oldnrm: f64,
    /// Whether the next attempt must re-form the matrix (set after a Newton failure, cleared
    /// by a factorisation).
    force_setup: bool,
    /// The iterate y (IDA's `yy`).
    yy: Vec<f64>,
    /// The iterate y′ (IDA's `yp`).
    yp: Vec<f64>,
    /// The predictor y⁽⁰⁾ (IDA's `yypredict`).
    yy_pred: Vec<f64>,
    /// The predictor y′⁽⁰⁾ (IDA's `yppredict`).
    yp_pred: Vec<f64>,
    /// The accumulated corrector correction y_n − y⁽⁰⁾ (IDA's `ee`).
    ee: Vec<f64>,
    /// The residual at the current iterate (IDA's `delta`).
    delta: Vec<f64>,
    /// Scratch: the Newton step, and the perturbed residual of a difference quotient.
    work: Vec<f64>,
    /// The iteration matrix and its linear solver.
    matrix: IterationMatrix<'m>,
}

impl<'m> NewtonState<'m> {
    /// The state for n components around the given iteration matrix.
    pub(crate) fn new(n: usize, matrix: IterationMatrix<'m>) -> Self {
        Self {
            cj: 0.0,
            cjlast: 0.0,
            cjold: 0.0,
            cjratio: 1.0,
            ss: 20.0,
            oldnrm: 0.0,
            force_setup: false,
            yy: vec![0.0; n],
            yp: vec![0.0; n],
            yy_pred: vec![0.0; n],
            yp_pred: vec![0.0; n],
            ee: vec![0.0; n],
            delta: vec![0.0; n],
            work: vec![0.0; n],
            matrix,
        }
    }

    /// c_j for the first step h (IDA: `cj = 1/hh` on the first call of `IDASolve`).
    pub(crate) fn start(&mut self, h: f64) {
        self.cj = 1.0 / h;
    }

    /// Sets c_j for a new attempt, keeping the previous one as `cjlast` (the end of IDA's
    /// `IDASetCoeffs`).
    pub(crate) fn set_cj(&mut self, cj: f64) {
        self.cjlast = self.cj;
        self.cj = cj;
    }

    /// The accepted step's correction y_n − y⁽⁰⁾ (IDA's `ee`), after a successful
    /// [`Solver::nonlinear_solve`].
    pub(crate) fn correction(&self) -> &[f64] {
        &self.ee
    }

    /// The iteration matrix.
    pub(crate) fn matrix(&self) -> &IterationMatrix<'m> {
        &self.matrix
    }

    /// The iteration matrix, for `ic` to form its own Newton matrix in.
    pub(crate) fn matrix_mut(&mut self) -> &mut IterationMatrix<'m> {
        &mut self.matrix
    }

    /// c_j of the current attempt.
    pub(crate) fn cj(&self) -> f64 {
        self.cj
    }

    /// The factor 2/(1 + c_j/c_j,old) that corrections from the current factorisation are
    /// scaled by (1 when it was formed at this c_j).
    pub(crate) fn correction_scale(&self) -> f64 {
        if self.cjratio != 1.0 {
            2.0 / (1.0 + self.cjratio)
        } else {
            1.0
        }
    }

    /// Whether c_j changed from the previous attempt (IDA then starts the rate at s = 100).
    pub(crate) fn cj_changed(&self) -> bool {
        self.cj != self.cjlast
    }

    /// The corrector's converged iterate (y_n, y′_n), after a successful
    /// [`Solver::nonlinear_solve`].
    pub(crate) fn iterate(&self) -> (&[f64], &[f64]) {
        (&self.yy, &self.yp)
    }

    /// Forms G = ∂F/∂y + c_j ∂F/∂y′ from the parts (in the pattern's order) and factorises
    /// it, restarting the c_j and rate bookkeeping from it as a new matrix of the corrector
    /// does (the sensitivities' fresh matrix at the converged point, `sensitivity`).
    pub(crate) fn factor_from_parts(
        &mut self,
        dfdy: &[f64],
        dfdyp: &[f64],
    ) -> Result<(), ZeroPivot> {
        let cj = self.cj;
        for ((v, a), b) in self.matrix.lin.values_mut().iter_mut().zip(dfdy).zip(dfdyp) {
            *v = a + cj * b;
        }
        self.force_setup = false;
        self.cjold = cj;
        self.cjratio = 1.0;
        self.ss = 20.0;
        self.matrix.lin.factor()
    }
}

impl<M: DaeModel + ?Sized> Solver<'_, M> {
    /// Evaluates F at (t_n, yy, yp) into `delta`.
    fn corrector_residual(&mut self) -> Result<(), StepFailure> {
        let nw = &mut self.newton;
        self.model.residual(self.tn, &nw.yy, &nw.yp, &mut nw.delta);
        self.stats.residual_evals += 1;
        match first_non_finite(&nw.delta) {
            Some(component) => Err(StepFailure::NonFiniteResidual { component }),
            None => Ok(()),
        }
    }

    /// Predicts and corrects one step (IDA's `idaNls`); on success `ee` holds y_n − y⁽⁰⁾ and
    /// (yy, yp) the new solution.
    pub(crate) fn nonlinear_solve(&mut self) -> Result<(), StepFailure> {
        let nw = &mut self.newton;
        self.history.predict(&mut nw.yy_pred, &mut nw.yp_pred);
        let mut call_setup = false;
        if self.stats.steps == 0 {
            nw.cjold = nw.cj;
            nw.ss = 20.0;
            call_setup = true;
        }
        nw.cjratio = nw.cj / nw.cjold;
        if !(CJ_RATIO_LOW..=CJ_RATIO_HIGH).contains(&nw.cjratio) || nw.force_setup {
            call_setup = true;
        }
        if nw.cj != nw.cjlast {
            nw.ss = 100.0;
        }
        loop {
            let nw = &mut self.newton;
            nw.yy.copy_from_slice(&nw.yy_pred);
            nw.yp.copy_from_slice(&nw.yp_pred);
            nw.ee.fill(0.0);
            if !call_setup {
                self.corrector_residual()?;
            } else if nw.matrix.jacobian.is_some() {
                // F and G at the same point: one call lets the model share their work.
                self.residual_and_matrix()?;
            } else {
                self.corrector_residual()?;
                self.difference_quotient_setup()?;
            }
            match self.newton_iterations() {
                Ok(()) => return Ok(()),
                Err(failure) => {
                    self.stats.newton_conv_fails += 1;
                    let stale = !call_setup;
                    if stale && matches!(failure, StepFailure::Convergence { .. }) {
                        // Retry once from the predictor with a fresh matrix.
                        call_setup = true;
                        continue;
                    }
                    // A later attempt of this step must not trust the matrix either.
                    self.newton.force_setup = true;
                    return Err(failure);
                }
            }
        }
    }

    /// The Newton iterations from the predictor, `delta` holding F there (IDA's
    /// `idaNlsConvTest` and the iteration of the nonlinear solver it drives).
    fn newton_iterations(&mut self) -> Result<(), StepFailure> {
        let scale = if self.newton.cjratio != 1.0 {
            2.0 / (1.0 + self.newton.cjratio)
        } else {
            1.0
        };
        let max_iters = self.config.max_newton_iters;
        for m in 0..max_iters {
            self.stats.newton_iters += 1;
            let nw = &mut self.newton;
            let ewt = self.weights.ewt();
            nw.work.copy_from_slice(&nw.delta);
            nw.matrix.lin.solve_in_place(&mut nw.work);
            let cj = nw.cj;
            for i in 0..self.n {
                let step = -scale * nw.work[i];
                nw.work[i] = step;
                nw.ee[i] += step;
                nw.yy[i] = nw.yy_pred[i] + nw.ee[i];
                nw.yp[i] = nw.yp_pred[i] + cj * nw.ee[i];
            }
            let delnrm = wrms(&nw.work, ewt);
            if !delnrm.is_finite() {
                return Err(StepFailure::Convergence {
                    component: worst_component(&nw.work, ewt),
                });
            }
            if m == 0 {
                nw.oldnrm = delnrm;
                if delnrm <= 0.0001 * 0.0001 * EPS_NEWT {
                    return Ok(());
                }
            } else {
                let rate = (delnrm / nw.oldnrm).powf(1.0 / m as f64);
                if rate > RATE_MAX {
                    return Err(StepFailure::Convergence {
                        component: worst_component(&nw.work, ewt),
                    });
                }
                nw.ss = rate / (1.0 - rate);
            }
            if nw.ss * delnrm <= EPS_NEWT {
                return Ok(());
            }
            if m + 1 == max_iters {
                return Err(StepFailure::Convergence {
                    component: worst_component(&nw.work, ewt),
                });
            }
            self.corrector_residual()?;
        }
        Err(StepFailure::Convergence {
            component: worst_component(&self.newton.work, self.weights.ewt()),
        })
    }

    /// Forms G = ∂F/∂y + c_j ∂F/∂y′ at the predictor (yy, yp) by difference quotients of F,
    /// `delta` holding F there, and factorises it.
    fn difference_quotient_setup(&mut self) -> Result<(), StepFailure> {
        self.stats.jacobian_evals += 1;
        self.difference_quotient_matrix()?;
        self.factor_matrix()
    }

    /// Evaluates F into `delta` and forms G at the predictor (yy, yp) in one model call
    /// ([`Jacobian::residual_and_values`]), then factorises G.
    ///
    /// With the low-rank linear solver the model writes the split G = S + U Wᵀ instead
    /// ([`LowRankJacobian::split_values`], after its residual).
    fn residual_and_matrix(&mut self) -> Result<(), StepFailure> {
        self.stats.residual_evals += 1;
        self.stats.jacobian_evals += 1;
        let nw = &mut self.newton;
        let (t, cj) = (self.tn, nw.cj);
        let matrix = &mut nw.matrix;
        if let (Some(split), Some(parts)) = (matrix.low_rank, matrix.lin.split_mut()) {
            self.model.residual(t, &nw.yy, &nw.yp, &mut nw.delta);
            split.split_values(t, &nw.yy, &nw.yp, cj, parts);
        } else if let Some(jacobian) = matrix.jacobian {
            jacobian.residual_and_values(
                t,
                &nw.yy,
                &nw.yp,
                cj,
                &mut nw.delta,
                matrix.lin.values_mut(),
            );
        }
        if let Some(component) = first_non_finite(&nw.delta) {
            return Err(StepFailure::NonFiniteResidual { component });
        }
        self.factor_matrix()
    }

    /// Factorises the freshly formed G and restarts the c_j and rate bookkeeping from it.
    fn factor_matrix(&mut self) -> Result<(), StepFailure> {
        self.stats.lu_factorizations += 1;
        let nw = &mut self.newton;
        nw.force_setup = false;
        nw.cjold = nw.cj;
        nw.cjratio = 1.0;
        nw.ss = 20.0;
        nw.matrix.lin.factor().map_err(StepFailure::Singular)
    }

    /// G by difference quotients of F, one residual per group of structurally orthogonal
    /// columns (`colouring`; a group of one column for a model without a pattern): every
    /// column j of the group moves y_j += Δ_j, y′_j += c_j Δ_j with
    /// Δ_j = max(√u · max(|y_j|, |h y′_j|), 1/w_j), signed like h y′_j (IDA
    /// `idaLsDenseDQJac`), and the rows of column j in the pattern take their quotient from
    /// the one residual (no other column of the group reaches those rows).
    fn difference_quotient_matrix(&mut self) -> Result<(), StepFailure> {
        let srur = UROUND.sqrt();
        let nw = &mut self.newton;
        let (hh, cj) = (self.history.step(), nw.cj);
        let ewt = self.weights.ewt();
        let matrix = &mut nw.matrix;
        for group in matrix.colouring.groups() {
            for &j in group {
                let yj = nw.yy[j];
                let ypj = nw.yp[j];
                let mut inc = (srur * yj.abs().max((hh * ypj).abs())).max(1.0 / ewt[j]);
                if hh * ypj < 0.0 {
                    inc = -inc;
                }
                // Make the increment exactly representable so that the quotient divides by
                // the change actually made.
                inc = (yj + inc) - yj;
                matrix.dq_inc[j] = inc;
                nw.yy[j] = yj + inc;
                nw.yp[j] = ypj + cj * inc;
            }
            self.model.residual(self.tn, &nw.yy, &nw.yp, &mut nw.work);
            self.stats.jac_residual_evals += 1;
            // The matrix is formed at the predictor: restore it exactly.
            for &j in group {
                nw.yy[j] = nw.yy_pred[j];
                nw.yp[j] = nw.yp_pred[j];
            }
            if let Some(component) = first_non_finite(&nw.work) {
                return Err(StepFailure::NonFiniteResidual { component });
            }
            let (col_ptr, row_idx) = (matrix.pattern.col_ptr(), matrix.pattern.row_idx());
            let values = matrix.lin.values_mut();
            for &j in group {
                let inv = 1.0 / matrix.dq_inc[j];
                for k in col_ptr[j]..col_ptr[j + 1] {
                    let row = row_idx[k];
                    values[k] = (nw.work[row] - nw.delta[row]) * inv;
                }
            }
        }
        Ok(())
    }
}
