//! The step-size and order machinery of one BDF step, as IDA's `IDASetCoeffs`,
//! `IDATestError`, `IDARestore`, `IDAHandleNFlag` and `IDACompleteStep` (Hindmarsh et al.
//! 2005; Brenan, Campbell & Petzold 1996, §5.2–5.4): the FLC coefficients for a step, the local
//! error test and the order-lowering estimates, the undoing of a failed attempt, the reaction
//! to failures, and the choice of the next order and step after a success. With the NDF
//! ([`crate::Formula::Ndf`]) c_j carries the factor 1 − κ_k and every error estimate at order
//! q the factor `StepControl::error_scale[q]`; with the BDF both are 1 and the arithmetic is IDA's.
//!
//! IDA's tuning constants are used unchanged: after an accepted step the step grows by exactly 2
//! when the estimate allows at least that, shrinks to a factor in [1/2, 0.9] when it asks for
//! less than 1, and is kept otherwise; an error-test failure cuts it by 0.9 · estimate within
//! [1/4, 0.9] (first failure) or by 1/4 (later ones, order 1 from the third on); a Newton
//! failure cuts it by 1/4.
//!
//! [`StepControl`] is what this module keeps between steps: the formula's tables, the start-up
//! phase, the order limits, the maximum step, and the error estimates of the last test. The
//! history it acts on is [`History`]'s (whose φ and ψ only `history` rescales); c_j goes to the
//! corrector through [`crate::newton::NewtonState::set_cj`]. This module must not know about
//! models, Newton or output.

use crate::config::{BdfConfig, Formula};
use crate::error::SolveError;
#[cfg(doc)]
use crate::history::History;
use crate::history::{MAX_ORDER, N_PHI};
use crate::model::DaeModel;
use crate::newton::StepFailure;
use crate::solver::Solver;
use crate::weights::{worst_component, wrms};

/// The step and order controller's state between steps (IDA's `phase`, `maxord`, `hmax_inv`,
/// `knew` and the error estimates `err_k`, `err_km1` of `IDATestError`, with the formula's
/// tables added).
pub(crate) struct StepControl {
    /// The formula's κ_k by order k (index 0 unused): c_j = (1 − κ_k) γ_k / h.
    kappa: [f64; N_PHI],
    /// The formula's local error constant relative to BDF's by order q (index 0 unused):
    /// 1 + (q + 1) κ_q γ_q, multiplying every error estimate at order q.
    error_scale: [f64; N_PHI],
    /// Whether the start-up phase of order raising and step doubling is over (IDA's
    /// `phase` = 1).
    phase_one: bool,
    /// The highest order allowed (IDA's `maxord`; the fixed order when one is set).
    max_order: usize,
    /// Whether the order is fixed ([`BdfConfig::fixed_order`]).
    order_locked: bool,
    /// 1 / the maximum step (IDA's `hmax_inv`).
    hmax_inv: f64,
    /// The order the last error test suggests (IDA's `knew`).
    knew: usize,
    /// σ_k ‖e‖ at the order k of the last error test (IDA's `err_k`).
    err_k: f64,
    /// The estimate at order k − 1 (IDA's `err_km1`).
    err_km1: f64,
    /// Scratch for the error estimates at the neighbouring orders.
    work: Vec<f64>,
}

impl StepControl {
    /// The controller of `config` for n components: the formula's per-order tables and the
    /// order and step limits.
    pub(crate) fn new(config: &BdfConfig, n: usize) -> Self {
        let (kappa, error_scale) = formula_tables(config.formula);
        Self {
            kappa,
            error_scale,
            phase_one: false,
            max_order: config.fixed_order.unwrap_or(config.max_order),
            order_locked: config.fixed_order.is_some(),
            hmax_inv: 1.0 / config.max_step,
            knew: 1,
            err_k: 0.0,
            err_km1: 0.0,
            work: vec![0.0; n],
        }
    }

    /// Starts over in the start-up phase (a new integration).
    pub(crate) fn restart(&mut self) {
        self.phase_one = false;
    }

    /// 1 / the maximum step size (IDA's `hmax_inv`).
    pub(crate) fn hmax_inv(&self) -> f64 {
        self.hmax_inv
    }

    /// Limits a step increase to the maximum step size.
    fn limit_step_growth(&self, hnew: f64) -> f64 {
        let tmp = hnew.abs() * self.hmax_inv;
        if tmp > 1.0 { hnew / tmp } else { hnew }
    }
}

/// The formula's per-order tables (index 0 unused): κ_k, and the local error constant relative
/// to BDF's, 1 + (k + 1) κ_k γ_k with γ_k = 1 + 1/2 + … + 1/k.
pub(crate) fn formula_tables(formula: Formula) -> ([f64; N_PHI], [f64; N_PHI]) {
    let mut kappa = [0.0; N_PHI];
    let mut error_scale = [1.0; N_PHI];
    for order in 1..=MAX_ORDER {
        let harmonic: f64 = (1..=order).map(|j| 1.0 / j as f64).sum();
        kappa[order] = formula.kappa(order);
        error_scale[order] = 1.0 + (order + 1) as f64 * kappa[order] * harmonic;
    }
    (kappa, error_scale)
}

/// The corrector's c_j = (1 − κ_k) γ_k / h from IDA's α_s = −γ_k (BDF: h y′ = h y′⁽⁰⁾ +
/// γ_k (y − y⁽⁰⁾); the NDF subtracts κ_k γ_k (y − y⁽⁰⁾) more).
pub(crate) fn corrector_cj(alphas: f64, kappa: f64, hh: f64) -> f64 {
    -alphas * (1.0 - kappa) / hh
}

impl<M: DaeModel + ?Sized> Solver<'_, M> {
    /// IDA's `IDASetCoeffs`: the FLC coefficients for step h and order k (in the history) and
    /// c_j = (1 − κ_k) γ_k / h (to the corrector). Returns the error constant C_k of the local
    /// error test (BDF's; the formula's scale is applied in `error_test`).
    pub(crate) fn set_coefficients(&mut self) -> f64 {
        let (alphas, ck) = self.history.set_coefficients();
        let (kk, hh) = (self.history.order(), self.history.step());
        self.newton
            .set_cj(corrector_cj(alphas, self.control.kappa[kk], hh));
        ck
    }

    /// IDA's `IDATestError`: the local error estimate at order k, and the estimates at k − 1
    /// and k − 2 that decide whether to lower the order.
    pub(crate) fn error_test(&mut self, ck: f64) -> Result<(), StepFailure> {
        let kk = self.history.order();
        // With error control on the sensitivities, every estimate is the largest of y's and
        // theirs (IDAS's `IDASensUpdateNorm`); zeros otherwise.
        let (sens_norms, sens_component) = self.sensitivity_error_norms(kk);
        let ee = self.newton.correction();
        let ewt_err = self.weights.ewt_err();
        let history = &self.history;
        let ctl = &mut self.control;
        // Every estimate at order q carries the formula's error constant relative to BDF's.
        let scale = ctl.error_scale;
        let enorm_y = wrms(ee, ewt_err);
        let enorm_k = enorm_y.max(sens_norms[0]) * scale[kk];
        ctl.err_k = history.sigma(kk) * enorm_k;
        let terr_k = (kk + 1) as f64 * ctl.err_k;
        ctl.knew = kk;
        if kk > 1 {
            for ((w, p), e) in ctl.work.iter_mut().zip(history.phi(kk)).zip(ee) {
                *w = p + e;
            }
            let enorm_km1 = wrms(&ctl.work, ewt_err).max(sens_norms[1]) * scale[kk - 1];
            ctl.err_km1 = history.sigma(kk - 1) * enorm_km1;
            let terr_km1 = kk as f64 * ctl.err_km1;
            if kk > 2 {
                for (w, p) in ctl.work.iter_mut().zip(history.phi(kk - 1)) {
                    *w += p;
                }
                let enorm_km2 = wrms(&ctl.work, ewt_err).max(sens_norms[2]) * scale[kk - 2];
                let err_km2 = history.sigma(kk - 2) * enorm_km2;
                let terr_km2 = (kk - 1) as f64 * err_km2;
                if terr_km1.max(terr_km2) <= terr_k {
                    ctl.knew = kk - 1;
                }
            } else if terr_km1 <= 0.5 * terr_k {
                ctl.knew = kk - 1;
            }
        }
        if ctl.order_locked {
            ctl.knew = kk;
        }
        if ck * enorm_k > 1.0 && self.config.fixed_step.is_none() {
            let component = if sens_norms[0] > enorm_y {
                sens_component
            } else {
                worst_component(ee, ewt_err)
            };
            return Err(StepFailure::ErrorTest { component });
        }
        Ok(())
    }

    /// IDA's `IDARestore`: undoes the ψ and φ updates of a failed attempt.
    pub(crate) fn restore(&mut self, saved_t: f64) {
        self.tn = saved_t;
        self.history.restore();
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
        let (t, h, order) = (saved_t, self.history.step(), self.history.order());
        // Any failure ends the start-up phase of order raising and step doubling.
        self.control.phase_one = true;
        let component = failure.component();
        let equation = |model: &M| model.info().equation_name(component).to_owned();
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
                let ctl = &self.control;
                let rr = if *nef == 1 {
                    // Keep or lower the order; the new step follows from the error estimate
                    // at the chosen order with a safety factor 0.9, within [1/4, 0.9].
                    let err_knew = if order == ctl.knew {
                        ctl.err_k
                    } else {
                        ctl.err_km1
                    };
                    self.history.set_order(ctl.knew);
                    let kk = ctl.knew;
                    let rr = 0.9 * (2.0 * err_knew + 0.0001).powf(-1.0 / (kk + 1) as f64);
                    rr.clamp(0.25, 0.9)
                } else if *nef == 2 {
                    self.history.set_order(ctl.knew);
                    0.25
                } else {
                    if !ctl.order_locked {
                        self.history.set_order(1);
                    }
                    0.25
                };
                self.history.set_step(h * rr);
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
                            state: self.model.info().state_name(pivot.column).to_owned(),
                            equation: self.model.info().equation_name(pivot.pivot_row).to_owned(),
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
                self.history.set_step(h * 0.25);
            }
        }
        Ok(())
    }

    /// The time of the failed attempt that started at `saved_t`.
    fn tn_failed(&self, saved_t: f64) -> f64 {
        saved_t + self.history.step()
    }

    /// IDA's `IDACompleteStep`: accepts the step, chooses the next order and step size, and
    /// updates the history φ.
    pub(crate) fn complete_step(&mut self) {
        let kk = self.history.order();
        self.stats.steps += 1;
        self.stats.order_histogram[kk - 1] += 1;
        let kdiff = self.history.accept();
        let sens_kp1 = self.sensitivity_error_norm_raised(kk);
        let ctl = &mut self.control;
        let history = &mut self.history;
        let ee = self.newton.correction();
        if ctl.knew + 1 == kk || kk == ctl.max_order {
            ctl.phase_one = true;
        }
        if !ctl.phase_one {
            // Start-up phase: raise the order and double the step after every step.
            if self.stats.steps > 1 {
                history.set_order(kk + 1);
                if self.config.fixed_step.is_none() {
                    history.set_step(ctl.limit_step_growth(2.0 * history.step()));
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
            let mut action = Action::Unset;
            let mut err_kp1 = 0.0;
            if ctl.knew + 1 == kk {
                action = Action::Lower;
            } else if kk == ctl.max_order || kk + 1 >= history.steps_at_constant() || kdiff == 1 {
                action = Action::Maintain;
            }
            if action == Action::Unset {
                for ((w, e), p) in ctl.work.iter_mut().zip(ee).zip(history.phi(kk + 1)) {
                    *w = e - p;
                }
                err_kp1 = wrms(&ctl.work, self.weights.ewt_err()).max(sens_kp1)
                    * ctl.error_scale[kk + 1]
                    / (kk + 2) as f64;
                // Compare the error norms scaled by (order + 1), as IDA does.
                let terr_k = (kk + 1) as f64 * ctl.err_k;
                let terr_kp1 = (kk + 2) as f64 * err_kp1;
                action = if kk == 1 {
                    if terr_kp1 >= 0.5 * terr_k {
                        Action::Maintain
                    } else {
                        Action::Raise
                    }
                } else if kk as f64 * ctl.err_km1 <= terr_k.min(terr_kp1) {
                    Action::Lower
                } else if terr_kp1 >= terr_k {
                    Action::Maintain
                } else {
                    Action::Raise
                };
            }
            let (knext, err_knew) = match action {
                Action::Raise => (kk + 1, err_kp1),
                Action::Lower => (kk - 1, ctl.err_km1),
                _ => (kk, ctl.err_k),
            };
            history.set_order(knext);
            // Step ratio from the error at the new order; grow only by a factor 2 and only when
            // the estimate allows at least that, shrink to [1/2, 0.9] when it asks for less
            // than 1 (IDA's eta limits).
            let rr = (2.0 * err_knew + 0.0001).powf(-1.0 / (knext + 1) as f64);
            let hh = history.step();
            if self.config.fixed_step.is_some() {
                // Verification mode: the step stays where it is.
            } else if rr >= 2.0 {
                history.set_step(ctl.limit_step_growth(2.0 * hh));
            } else if rr <= 1.0 {
                history.set_step(hh * rr.clamp(0.5, 0.9));
            }
        }
        // Save the correction for a possible order increase, then update the differences.
        history.update_differences(ee);
        self.stats.last_order = history.order_used();
        self.stats.last_step = history.step_used();
        self.stats.next_step = history.step();
        self.update_sensitivity_history();
    }
}
