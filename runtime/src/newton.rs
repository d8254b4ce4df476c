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

use crate::linear::ZeroPivot;
use crate::model::DaeModel;
#[cfg(doc)]
use crate::model::{Jacobian, LowRankJacobian};
use crate::solver::{Solver, UROUND, worst_component, wrms};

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

impl<M: DaeModel + ?Sized> Solver<'_, M> {
    /// The predictor: y⁽⁰⁾ = Σ_{j=0}^{k} φ_j, y′⁽⁰⁾ = Σ_{j=1}^{k} γ_j φ_j.
    fn predict(&mut self) {
        let n = self.n;
        self.yy_pred.copy_from_slice(&self.phi[..n]);
        self.yp_pred.fill(0.0);
        for j in 1..=self.kk {
            let gamma = self.gamma[j];
            let phi_j = &self.phi[j * n..(j + 1) * n];
            for ((y, yp), p) in self.yy_pred.iter_mut().zip(&mut self.yp_pred).zip(phi_j) {
                *y += p;
                *yp += gamma * p;
            }
        }
    }

    /// Evaluates F at (t_n, yy, yp) into `delta`.
    fn corrector_residual(&mut self) -> Result<(), StepFailure> {
        self.model
            .residual(self.tn, &self.yy, &self.yp, &mut self.delta);
        self.stats.residual_evals += 1;
        match first_non_finite(&self.delta) {
            Some(component) => Err(StepFailure::NonFiniteResidual { component }),
            None => Ok(()),
        }
    }

    /// Predicts and corrects one step; on success `ee` holds y_n − y⁽⁰⁾ and (yy, yp) the new
    /// solution.
    pub(crate) fn nonlinear_solve(&mut self) -> Result<(), StepFailure> {
        self.predict();
        let mut call_setup = false;
        if self.stats.steps == 0 {
            self.cjold = self.cj;
            self.ss = 20.0;
            call_setup = true;
        }
        self.cjratio = self.cj / self.cjold;
        if !(CJ_RATIO_LOW..=CJ_RATIO_HIGH).contains(&self.cjratio) || self.force_setup {
            call_setup = true;
        }
        if self.cj != self.cjlast {
            self.ss = 100.0;
        }
        loop {
            self.yy.copy_from_slice(&self.yy_pred);
            self.yp.copy_from_slice(&self.yp_pred);
            self.ee.fill(0.0);
            if !call_setup {
                self.corrector_residual()?;
            } else if self.jacobian.is_some() {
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
                    self.force_setup = true;
                    return Err(failure);
                }
            }
        }
    }

    /// The Newton iterations from the predictor, `delta` holding F there.
    fn newton_iterations(&mut self) -> Result<(), StepFailure> {
        let scale = if self.cjratio != 1.0 {
            2.0 / (1.0 + self.cjratio)
        } else {
            1.0
        };
        let max_iters = self.config.max_newton_iters;
        for m in 0..max_iters {
            self.stats.newton_iters += 1;
            self.work.copy_from_slice(&self.delta);
            self.lin.solve_in_place(&mut self.work);
            let cj = self.cj;
            for i in 0..self.n {
                let step = -scale * self.work[i];
                self.work[i] = step;
                self.ee[i] += step;
                self.yy[i] = self.yy_pred[i] + self.ee[i];
                self.yp[i] = self.yp_pred[i] + cj * self.ee[i];
            }
            let delnrm = wrms(&self.work, &self.ewt);
            if !delnrm.is_finite() {
                return Err(StepFailure::Convergence {
                    component: worst_component(&self.work, &self.ewt),
                });
            }
            if m == 0 {
                self.oldnrm = delnrm;
                if delnrm <= 0.0001 * 0.0001 * EPS_NEWT {
                    return Ok(());
                }
            } else {
                let rate = (delnrm / self.oldnrm).powf(1.0 / m as f64);
                if rate > RATE_MAX {
                    return Err(StepFailure::Convergence {
                        component: worst_component(&self.work, &self.ewt),
                    });
                }
                self.ss = rate / (1.0 - rate);
            }
            if self.ss * delnrm <= EPS_NEWT {
                return Ok(());
            }
            if m + 1 == max_iters {
                return Err(StepFailure::Convergence {
                    component: worst_component(&self.work, &self.ewt),
                });
            }
            self.corrector_residual()?;
        }
        Err(StepFailure::Convergence {
            component: worst_component(&self.work, &self.ewt),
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
        let (t, cj) = (self.tn, self.cj);
        if let (Some(split), Some(parts)) = (self.low_rank, self.lin.split_mut()) {
            self.model.residual(t, &self.yy, &self.yp, &mut self.delta);
            split.split_values(t, &self.yy, &self.yp, cj, parts);
        } else if let Some(jacobian) = self.jacobian {
            jacobian.residual_and_values(
                t,
                &self.yy,
                &self.yp,
                cj,
                &mut self.delta,
                self.lin.values_mut(),
            );
        }
        if let Some(component) = first_non_finite(&self.delta) {
            return Err(StepFailure::NonFiniteResidual { component });
        }
        self.factor_matrix()
    }

    /// Factorises the freshly formed G and restarts the c_j and rate bookkeeping from it.
    fn factor_matrix(&mut self) -> Result<(), StepFailure> {
        self.stats.lu_factorizations += 1;
        self.force_setup = false;
        self.cjold = self.cj;
        self.cjratio = 1.0;
        self.ss = 20.0;
        self.lin.factor().map_err(StepFailure::Singular)
    }

    /// G by difference quotients of F, one residual per group of structurally orthogonal
    /// columns (`colouring`; a group of one column for a model without a pattern): every
    /// column j of the group moves y_j += Δ_j, y′_j += c_j Δ_j with
    /// Δ_j = max(√u · max(|y_j|, |h y′_j|), 1/w_j), signed like h y′_j (IDA
    /// `idaLsDenseDQJac`), and the rows of column j in the pattern take their quotient from
    /// the one residual (no other column of the group reaches those rows).
    fn difference_quotient_matrix(&mut self) -> Result<(), StepFailure> {
        let srur = UROUND.sqrt();
        let (hh, cj) = (self.hh, self.cj);
        for group in self.colouring.groups() {
            for &j in group {
                let yj = self.yy[j];
                let ypj = self.yp[j];
                let mut inc = (srur * yj.abs().max((hh * ypj).abs())).max(1.0 / self.ewt[j]);
                if hh * ypj < 0.0 {
                    inc = -inc;
                }
                // Make the increment exactly representable so that the quotient divides by
                // the change actually made.
                inc = (yj + inc) - yj;
                self.dq_inc[j] = inc;
                self.yy[j] = yj + inc;
                self.yp[j] = ypj + cj * inc;
            }
            self.model
                .residual(self.tn, &self.yy, &self.yp, &mut self.work);
            self.stats.jac_residual_evals += 1;
            // The matrix is formed at the predictor: restore it exactly.
            for &j in group {
                self.yy[j] = self.yy_pred[j];
                self.yp[j] = self.yp_pred[j];
            }
            if let Some(component) = first_non_finite(&self.work) {
                return Err(StepFailure::NonFiniteResidual { component });
            }
            let (col_ptr, row_idx) = (self.pattern.col_ptr(), self.pattern.row_idx());
            let values = self.lin.values_mut();
            for &j in group {
                let inv = 1.0 / self.dq_inc[j];
                for k in col_ptr[j]..col_ptr[j + 1] {
                    let row = row_idx[k];
                    values[k] = (self.work[row] - self.delta[row]) * inv;
                }
            }
        }
        Ok(())
    }
}
