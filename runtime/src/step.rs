//! The step-size and order machinery of one BDF step, as IDA's `IDASetCoeffs`,
//! `IDATestError`, `IDARestore`, `IDAHandleNFlag` and `IDACompleteStep` (Hindmarsh et al.
//! 2005; Brenan, Campbell & Petzold 1996, §5.2–5.4): the FLC coefficients for a step, the local
//! error test and the order-lowering estimates, the undoing of a failed attempt, the reaction
//! to failures, and the choice of the next order and step after a success. With the NDF
//! ([`crate::Formula::Ndf`]) c_j carries the factor 1 − κ_k and every error estimate at order
//! q the factor `Solver::error_scale[q]`; with the BDF both are 1 and the arithmetic is IDA's.
//!
//! IDA's tuning constants are used unchanged: after an accepted step the step grows by exactly 2
//! when the estimate allows at least that, shrinks to a factor in [1/2, 0.9] when it asks for
//! less than 1, and is kept otherwise; an error-test failure cuts it by 0.9 · estimate within
//! [1/4, 0.9] (first failure) or by 1/4 (later ones, order 1 from the third on); a Newton
//! failure cuts it by 1/4. This module must not know about models, Newton or output.

use crate::error::SolveError;
use crate::model::DaeModel;
use crate::newton::StepFailure;
use crate::solver::{MAX_ORDER, Solver, worst_component, wrms};

impl<M: DaeModel + ?Sized> Solver<'_, M> {
    /// IDA's `IDASetCoeffs`: the FLC coefficients for step h and order k. Returns the error
    /// constant C_k of the local error test (BDF's; the formula's scale is applied in
    /// `error_test`).
    pub(crate) fn set_coefficients(&mut self) -> f64 {
        let kk = self.kk;
        let hh = self.hh;
        if hh != self.hused || kk != self.kused {
            self.ns = 0;
        }
        self.ns = (self.ns + 1).min(self.kused + 2);
        // With constant h and k for k + 1 steps the coefficients no longer change.
        if kk + 1 >= self.ns {
            self.beta[0] = 1.0;
            self.alpha[0] = 1.0;
            self.gamma[0] = 0.0;
            self.sigma[0] = 1.0;
            let mut temp1 = hh;
            for i in 1..=kk {
                let temp2 = self.psi[i - 1];
                self.psi[i - 1] = temp1;
                self.beta[i] = self.beta[i - 1] * self.psi[i - 1] / temp2;
                temp1 = temp2 + hh;
                self.alpha[i] = hh / temp1;
                self.sigma[i] = i as f64 * self.sigma[i - 1] * self.alpha[i];
                self.gamma[i] = self.gamma[i - 1] + self.alpha[i - 1] / hh;
            }
            self.psi[kk] = temp1;
        }
        let mut alphas = 0.0;
        let mut alpha0 = 0.0;
        for i in 0..kk {
            alphas -= 1.0 / (i + 1) as f64;
            alpha0 -= self.alpha[i];
        }
        self.cjlast = self.cj;
        // BDF: h y′ = h y′⁽⁰⁾ + γ_k (y − y⁽⁰⁾); NDF subtracts κ_k γ_k (y − y⁽⁰⁾) more.
        self.cj = -alphas * (1.0 - self.kappa[kk]) / hh;
        let ck = (self.alpha[kk] + alphas - alpha0).abs().max(self.alpha[kk]);
        // Rescale the history to the new step (φ_j ← β_j φ_j) where the ratios changed.
        let n = self.n;
        if self.ns <= kk {
            for i in self.ns..=kk {
                let beta = self.beta[i];
                for p in &mut self.phi[i * n..(i + 1) * n] {
                    *p *= beta;
                }
            }
        }
        ck
    }

    /// IDA's `IDATestError`: the local error estimate at order k, and the estimates at k − 1
    /// and k − 2 that decide whether to lower the order.
    pub(crate) fn error_test(&mut self, ck: f64) -> Result<(), StepFailure> {
        let n = self.n;
        let kk = self.kk;
        // Every estimate at order q carries the formula's error constant relative to BDF's.
        let scale = self.error_scale;
        let enorm_k = wrms(&self.ee, &self.ewt_err) * scale[kk];
        self.err_k = self.sigma[kk] * enorm_k;
        let terr_k = (kk + 1) as f64 * self.err_k;
        self.knew = kk;
        if kk > 1 {
            for ((w, p), e) in self
                .work
                .iter_mut()
                .zip(&self.phi[kk * n..(kk + 1) * n])
                .zip(&self.ee)
            {
                *w = p + e;
            }
            let enorm_km1 = wrms(&self.work, &self.ewt_err) * scale[kk - 1];
            self.err_km1 = self.sigma[kk - 1] * enorm_km1;
            let terr_km1 = kk as f64 * self.err_km1;
            if kk > 2 {
                for (w, p) in self.work.iter_mut().zip(&self.phi[(kk - 1) * n..kk * n]) {
                    *w += p;
                }
                let enorm_km2 = wrms(&self.work, &self.ewt_err) * scale[kk - 2];
                let err_km2 = self.sigma[kk - 2] * enorm_km2;
                let terr_km2 = (kk - 1) as f64 * err_km2;
                if terr_km1.max(terr_km2) <= terr_k {
                    self.knew = kk - 1;
                }
            } else if terr_km1 <= 0.5 * terr_k {
                self.knew = kk - 1;
            }
        }
        if self.order_locked {
            self.knew = kk;
        }
        if ck * enorm_k > 1.0 && self.config.fixed_step.is_none() {
            return Err(StepFailure::ErrorTest {
                component: worst_component(&self.ee, &self.ewt_err),
            });
        }
        Ok(())
    }

    /// IDA's `IDARestore`: undoes the ψ and φ updates of a failed attempt.
    pub(crate) fn restore(&mut self, saved_t: f64) {
        self.tn = saved_t;
        for j in 1..=self.kk {
            self.psi[j - 1] = self.psi[j] - self.hh;
        }
        let n = self.n;
        if self.ns <= self.kk {
            for j in self.ns..=self.kk {
                let inv = 1.0 / self.beta[j];
                for p in &mut self.phi[j * n..(j + 1) * n] {
                    *p *= inv;
                }
            }
        }
    }

    /// IDA's `IDAHandleNFlag`: shrinks the step (and perhaps the order) after a failed
    /// attempt, or gives up after too many failures.
    pub(crate) fn handle_failure(
        &mut self,
        failure: StepFailure,
        ncf: &mut usize,
        nef: &mut usize,
        saved_t: f64,
    ) -> Result<(), SolveError> {
        let (t, h, order) = (saved_t, self.hh, self.kk);
        // Any failure ends the start-up phase of order raising and step doubling.
        self.phase_one = true;
        let component = failure.component();
        let equation = |model: &M| model.equation_name(component);
        match failure {
            StepFailure::ErrorTest { .. } => {
                *nef += 1;
                self.stats.error_test_fails += 1;
                if *nef >= self.config.max_error_test_failures {
                    return Err(SolveError::ErrorTestFailures {
                        t,
                        h,
                        order,
                        failures: *nef,
                        component,
                        equation: equation(self.model),
                    });
                }
                let rr = if *nef == 1 {
                    // Keep or lower the order; the new step follows from the error estimate
                    // at the chosen order with a safety factor 0.9, within [1/4, 0.9].
                    let err_knew = if self.kk == self.knew {
                        self.err_k
                    } else {
                        self.err_km1
                    };
                    self.kk = self.knew;
                    let rr = 0.9 * (2.0 * err_knew + 0.0001).powf(-1.0 / (self.kk + 1) as f64);
                    rr.clamp(0.25, 0.9)
                } else if *nef == 2 {
                    self.kk = self.knew;
                    0.25
                } else {
                    if !self.order_locked {
                        self.kk = 1;
                    }
                    0.25
                };
                self.hh *= rr;
            }
            StepFailure::Convergence { .. }
            | StepFailure::NonFiniteResidual { .. }
            | StepFailure::Singular(_) => {
                *ncf += 1;
                if *ncf >= self.config.max_convergence_failures {
                    return Err(match failure {
                        StepFailure::NonFiniteResidual { component } => {
                            SolveError::NonFiniteResidual {
                                t: self.tn_failed(saved_t),
                                h,
                                order,
                                component,
                                equation: equation(self.model),
                            }
                        }
                        StepFailure::Singular(pivot) => SolveError::SingularMatrix {
                            t,
                            h,
                            order,
                            component: pivot.column,
                            state: self.model.state_name(pivot.column),
                            equation: self.model.equation_name(pivot.pivot_row),
                        },
                        _ => SolveError::ConvergenceFailures {
                            t,
                            h,
                            order,
                            failures: *ncf,
                            component,
                            equation: equation(self.model),
                        },
                    });
                }
                self.hh *= 0.25;
            }
        }
        Ok(())
    }

    /// The time of the failed attempt that started at `saved_t`.
    fn tn_failed(&self, saved_t: f64) -> f64 {
        saved_t + self.hh
    }

    /// IDA's `IDACompleteStep`: accepts the step, chooses the next order and step size, and
    /// updates the history φ.
    pub(crate) fn complete_step(&mut self) {
        let n = self.n;
        self.stats.steps += 1;
        self.stats.order_histogram[self.kk - 1] += 1;
        let kdiff = self.kk as isize - self.kused as isize;
        self.kused = self.kk;
        self.hused = self.hh;
        if self.knew + 1 == self.kk || self.kk == self.max_order {
            self.phase_one = true;
        }
        if !self.phase_one {
            // Start-up phase: raise the order and double the step after every step.
            if self.stats.steps > 1 {
                self.kk += 1;
                if self.config.fixed_step.is_none() {
                    self.hh = self.limit_step_growth(2.0 * self.hh);
                }
            }
        } else {
            #[derive(PartialEq)]
            enum Action {
                Unset,
                Lower,
                Maintain,
                Raise,
            }
            let kk = self.kk;
            let mut action = Action::Unset;
            let mut err_kp1 = 0.0;
            if self.knew + 1 == kk {
                action = Action::Lower;
            } else if kk == self.max_order || kk + 1 >= self.ns || kdiff == 1 {
                action = Action::Maintain;
            }
            if action == Action::Unset {
                for ((w, e), p) in self
                    .work
                    .iter_mut()
                    .zip(&self.ee)
                    .zip(&self.phi[(kk + 1) * n..(kk + 2) * n])
                {
                    *w = e - p;
                }
                err_kp1 =
                    wrms(&self.work, &self.ewt_err) * self.error_scale[kk + 1] / (kk + 2) as f64;
                // Compare the error norms scaled by (order + 1), as IDA does.
                let terr_k = (kk + 1) as f64 * self.err_k;
                let terr_kp1 = (kk + 2) as f64 * err_kp1;
                action = if kk == 1 {
                    if terr_kp1 >= 0.5 * terr_k {
                        Action::Maintain
                    } else {
                        Action::Raise
                    }
                } else if kk as f64 * self.err_km1 <= terr_k.min(terr_kp1) {
                    Action::Lower
                } else if terr_kp1 >= terr_k {
                    Action::Maintain
                } else {
                    Action::Raise
                };
            }
            let err_knew = match action {
                Action::Raise => {
                    self.kk += 1;
                    err_kp1
                }
                Action::Lower => {
                    self.kk -= 1;
                    self.err_km1
                }
                _ => self.err_k,
            };
            // Step ratio from the error at the new order; grow only by a factor 2 and only when
            // the estimate allows at least that, shrink to [1/2, 0.9] when it asks for less
            // than 1 (IDA's eta limits).
            let rr = (2.0 * err_knew + 0.0001).powf(-1.0 / (self.kk + 1) as f64);
            if self.config.fixed_step.is_some() {
                // Verification mode: the step stays where it is.
            } else if rr >= 2.0 {
                self.hh = self.limit_step_growth(2.0 * self.hh);
            } else if rr <= 1.0 {
                self.hh *= rr.clamp(0.5, 0.9);
            }
        }
        // Save the correction for a possible order increase, then update the differences.
        let kused = self.kused;
        if kused < MAX_ORDER {
            self.phi[(kused + 1) * n..(kused + 2) * n].copy_from_slice(&self.ee);
        }
        for (p, e) in self.phi[kused * n..(kused + 1) * n]
            .iter_mut()
            .zip(&self.ee)
        {
            *p += e;
        }
        for j in (0..kused).rev() {
            let (lo, hi) = self.phi.split_at_mut((j + 1) * n);
            for (p, q) in lo[j * n..].iter_mut().zip(&hi[..n]) {
                *p += q;
            }
        }
        self.stats.last_order = self.kused;
        self.stats.last_step = self.hused;
        self.stats.next_step = self.hh;
    }

    /// Limits a step increase to the maximum step size.
    fn limit_step_growth(&self, hnew: f64) -> f64 {
        let tmp = hnew.abs() * self.hmax_inv;
        if tmp > 1.0 { hnew / tmp } else { hnew }
    }
}
