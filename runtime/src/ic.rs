//! Consistent initial values, as IDACalcIC with `IDA_YA_YDP_INIT` (Brown, Hindmarsh & Petzold,
//! "Consistent initial condition calculation for differential-algebraic systems", SIAM J. Sci.
//! Comput. 19(5), 1998): given y(t₀), find y′ᵢ(t₀) for every differential component and yᵢ(t₀)
//! for every algebraic one such that F(t₀, y, y′) = 0.
//!
//! The unknowns u mix y′ (differential columns) and y (algebraic columns); the Newton matrix
//! has column j equal to ∂F/∂y′_j or ∂F/∂y_j accordingly. With an analytic model Jacobian these
//! columns come from [`crate::Jacobian::parts`] (∂F/∂y and ∂F/∂y′ in the pattern's order);
//! otherwise from difference quotients in u, one residual per group of structurally orthogonal
//! columns of the model's pattern. The iteration is damped by a
//! backtracking line search on the merit ‖J⁻¹F‖ (IDA's `IDALineSrch` uses the same merit) and
//! has converged when the Newton step is below 0.0033 in the weighted norm (IDA's `epsiccon` =
//! 0.01 · epsNewt), or below the step that the round-off of F alone causes (estimated from the
//! sizes of F's terms, see `residual_noise`): a tight atol on a y′ that is zero would otherwise
//! ask for more digits than F has. Allocation here is fine: this runs once, before stepping.
//!
//! This module must not know about the BDF history beyond its initial values
//! ([`crate::history::History::initial_values_mut`]: φ₀ = y(t₀) and y′(t₀)); it borrows the
//! corrector's iteration matrix and linear solver ([`crate::newton::IterationMatrix`]) for its
//! own Newton matrix.

use crate::error::{EquationResidual, SolveError};
use crate::linear::LinearSolver;
use crate::model::DaeModel;
use crate::newton::first_non_finite;
use crate::solver::{Solver, UROUND};
use crate::weights::wrms;

/// The convergence limit of the Newton step (IDA `epsiccon` = 0.01 · 0.33).
const EPS_IC: f64 = 0.0033;
/// Newton iterations before giving up (IDA's `maxnit` is 4 per Jacobian and `maxnj` 4
/// Jacobians; we re-form the matrix every iteration, so allow their product).
const MAX_IC_ITERS: usize = 16;
/// The smallest damping factor of the line search.
const MIN_LAMBDA: f64 = 1e-5;

impl<M: DaeModel + ?Sized> Solver<'_, M> {
    /// Makes the history's initial values (φ₀, y′(t₀)) consistent at t₀ (IDA's `IDACalcIC`).
    pub(crate) fn calc_ic(&mut self) -> Result<(), SolveError> {
        let n = self.n;
        let t0 = self.t0;
        let (y0, yp0) = self.history.initial_values();
        let mut y = y0.to_vec();
        let mut yp = yp0.to_vec();
        let mut res = vec![0.0; n];
        let mut step = vec![0.0; n];
        let mut y_try = vec![0.0; n];
        let mut yp_try = vec![0.0; n];
        let mut res_try = vec![0.0; n];
        // Weights of the unknowns: the usual weights for y, and the same form relative to y′
        // itself for the y′ unknowns. They are recomputed from every accepted iterate: from a
        // zero guess y′ = 0 the first weights are 1/atol, which would demand y′ to an absolute
        // accuracy of atol·EPS_IC and fail on round-off once y′ is large (a motor's current
        // rates of 1e4 A/s with atol = 1e-10).
        let mut weights = vec![0.0; n];
        self.ic_weights(&yp, &mut weights);
        let nnz = self.newton.matrix().pattern().nnz();
        let mut parts = self
            .newton
            .matrix()
            .jacobian()
            .map(|_| (vec![0.0; nnz], vec![0.0; nnz]));

        self.ic_residual(t0, &y, &yp, &mut res)?;
        let noise = self.residual_noise(t0, &y, &yp, &res);
        let mut noise_step = vec![0.0; n];
        for iteration in 1..=MAX_IC_ITERS {
            self.ic_matrix(t0, &y, &yp, &res, &weights, parts.as_mut())?;
            step.copy_from_slice(&res);
            self.lin().solve_in_place(&mut step);
            let merit = wrms(&step, &weights);
            // The Newton step that round-off in F alone would cause: below it the iterate
            // cannot be improved, and there it is consistent as far as F can tell.
            noise_step.copy_from_slice(&noise);
            self.lin().solve_in_place(&mut noise_step);
            let limit = EPS_IC.max(wrms(&noise_step, &weights));
            if merit <= limit {
                // Consistent: IDA's `idaNewtonIC` stops here too (the first step's norm below
                // epsiccon). The step is applied all the same, which costs nothing.
                self.accept_ic(&y, &yp, &step);
                return Ok(());
            }
            let mut lambda = 1.0;
            loop {
                for i in 0..n {
                    y_try[i] = y[i];
                    yp_try[i] = yp[i];
                    if self.weights.is_differential(i) {
                        yp_try[i] -= lambda * step[i];
                    } else {
                        y_try[i] -= lambda * step[i];
                    }
                }
                self.model.residual(t0, &y_try, &yp_try, &mut res_try);
                self.stats.ic_residual_evals += 1;
                if first_non_finite(&res_try).is_none() {
                    // The merit at the trial point, with the current factorisation.
                    let mut next = res_try.clone();
                    self.lin().solve_in_place(&mut next);
                    let merit_try = wrms(&next, &weights);
                    if merit_try <= (1.0 - 1e-4 * lambda) * merit {
                        y.copy_from_slice(&y_try);
                        yp.copy_from_slice(&yp_try);
                        res.copy_from_slice(&res_try);
                        self.ic_weights(&yp, &mut weights);
                        if wrms(&next, &weights) <= limit {
                            // Apply the (cheap, already computed) next correction too.
                            self.accept_ic(&y, &yp, &next);
                            return Ok(());
                        }
                        break;
                    }
                }
                lambda *= 0.5;
                if lambda < MIN_LAMBDA {
                    return Err(self.inconsistent(t0, iteration, &res));
                }
            }
        }
        Err(self.inconsistent(t0, MAX_IC_ITERS, &res))
    }

    /// The linear solver of the iteration matrix, which holds the initial-value matrix here.
    fn lin(&mut self) -> &mut LinearSolver {
        self.newton.matrix_mut().linear_solver_mut()
    }

    /// An estimate of the round-off in each F_i near the solution: a few units of round-off of
    /// the sizes of the terms F_i is made of, taken as |F_i(t₀, y, 0)| (the sources and the
    /// terms in y, with every differential y′ set to 0) plus |F_i(t₀, y, y′) − F_i(t₀, y, 0)|
    /// (the terms in y′). A motor's voltage row sums supply, inductive and resistive terms of
    /// 100 V to a residual of 1e-14, which no y′ can reduce further.
    fn residual_noise(&mut self, t0: f64, y: &[f64], yp: &[f64], res: &[f64]) -> Vec<f64> {
        let yp_zero: Vec<f64> = yp
            .iter()
            .zip(self.weights.differential())
            .map(|(&v, &d)| if d { 0.0 } else { v })
            .collect();
        let mut base = vec![0.0; self.n];
        self.model.residual(t0, y, &yp_zero, &mut base);
        self.stats.ic_residual_evals += 1;
        base.iter()
            .zip(res)
            .map(|(&b, &r)| {
                let size = b.abs() + (r - b).abs();
                if size.is_finite() {
                    16.0 * UROUND * size
                } else {
                    0.0
                }
            })
            .collect()
    }

    /// The weights of the unknowns at the iterate y′ (the y weights are the solver's).
    fn ic_weights(&self, yp: &[f64], weights: &mut [f64]) {
        for (i, w) in weights.iter_mut().enumerate() {
            *w = if self.weights.is_differential(i) {
                self.weights.weight(i, yp[i])
            } else {
                self.weights.ewt()[i]
            };
        }
    }

    /// Writes u − correction into the solver's initial values.
    fn accept_ic(&mut self, y: &[f64], yp: &[f64], correction: &[f64]) {
        let (y0, yp0) = self.history.initial_values_mut();
        for i in 0..self.n {
            if self.weights.is_differential(i) {
                y0[i] = y[i];
                yp0[i] = yp[i] - correction[i];
            } else {
                y0[i] = y[i] - correction[i];
                yp0[i] = yp[i];
            }
        }
    }

    fn ic_residual(
        &mut self,
        t0: f64,
        y: &[f64],
        yp: &[f64],
        res: &mut [f64],
    ) -> Result<(), SolveError> {
        self.model.residual(t0, y, yp, res);
        self.stats.ic_residual_evals += 1;
        if let Some(eqn_idx) = first_non_finite(res) {
            return Err(SolveError::NonFiniteInitialResidual {
                t: t0,
                eqn_idx,
                equation: self.model.info().equation_name(eqn_idx).to_owned(),
                value: res[eqn_idx],
            });
        }
        Ok(())
    }

    /// Forms and factorises the initial-value Newton matrix into the solver's LU.
    fn ic_matrix(
        &mut self,
        t0: f64,
        y: &[f64],
        yp: &[f64],
        res: &[f64],
        weights: &[f64],
        parts: Option<&mut (Vec<f64>, Vec<f64>)>,
    ) -> Result<(), SolveError> {
        let n = self.n;
        if let (Some((dfdy, dfdyp)), Some(jacobian)) = (parts, self.newton.matrix().jacobian()) {
            jacobian.parts(t0, y, yp, dfdy, dfdyp);
            let (pattern, _, values) = self.newton.matrix_mut().structure_and_values_mut();
            let col_ptr = pattern.col_ptr();
            for j in 0..n {
                let range = col_ptr[j]..col_ptr[j + 1];
                let from = if self.weights.is_differential(j) {
                    &*dfdyp
                } else {
                    &*dfdy
                };
                values[range.clone()].copy_from_slice(&from[range]);
            }
        } else {
            let srur = UROUND.sqrt();
            let mut y_pert = y.to_vec();
            let mut yp_pert = yp.to_vec();
            let mut res_pert = vec![0.0; n];
            let mut incs = vec![0.0; n];
            // Increments as IDA's difference quotients, max(√u |u_j|, 1/w_j); a y′ unknown
            // also at least √u ‖F‖∞, because F is of the size of y′ near the guess and a
            // smaller change would drown in the rounding of F.
            let res_max = res.iter().fold(0.0_f64, |m, r| m.max(r.abs()));
            for g in 0..self.newton.matrix().colouring().len() {
                for &j in &self.newton.matrix().colouring().groups()[g] {
                    let differential = self.weights.is_differential(j);
                    let base = if differential { yp[j] } else { y[j] };
                    let mut inc = (srur * base.abs()).max(1.0 / weights[j]);
                    if differential {
                        inc = inc.max(srur * res_max);
                    }
                    incs[j] = (base + inc) - base;
                    if differential {
                        yp_pert[j] = yp[j] + incs[j];
                    } else {
                        y_pert[j] = y[j] + incs[j];
                    }
                }
                self.model.residual(t0, &y_pert, &yp_pert, &mut res_pert);
                self.stats.ic_residual_evals += 1;
                for &j in &self.newton.matrix().colouring().groups()[g] {
                    y_pert[j] = y[j];
                    yp_pert[j] = yp[j];
                }
                if let Some(eqn_idx) = first_non_finite(&res_pert) {
                    return Err(SolveError::NonFiniteInitialResidual {
                        t: t0,
                        eqn_idx,
                        equation: self.model.info().equation_name(eqn_idx).to_owned(),
                        value: res_pert[eqn_idx],
                    });
                }
                let (pattern, colouring, values) =
                    self.newton.matrix_mut().structure_and_values_mut();
                let (col_ptr, row_idx) = (pattern.col_ptr(), pattern.row_idx());
                for &j in &colouring.groups()[g] {
                    for k in col_ptr[j]..col_ptr[j + 1] {
                        let row = row_idx[k];
                        values[k] = (res_pert[row] - res[row]) / incs[j];
                    }
                }
            }
        }
        self.lin()
            .factor()
            .map_err(|pivot| SolveError::SingularInitialMatrix {
                t: t0,
                state_idx: pivot.column,
                state: self.model.info().state_name(pivot.column).to_owned(),
                eqn_idx: pivot.pivot_row,
                equation: self.model.info().equation_name(pivot.pivot_row).to_owned(),
            })
    }

    /// The error for a failed initial-value iteration: the equations whose residual is within
    /// a factor 1000 of the largest, largest first, at most five.
    fn inconsistent(&self, t0: f64, iterations: usize, res: &[f64]) -> SolveError {
        let largest = res.iter().fold(0.0_f64, |m, r| m.max(r.abs()));
        let mut idx: Vec<usize> = (0..res.len())
            .filter(|&i| res[i].abs() >= 1e-3 * largest && res[i] != 0.0)
            .collect();
        idx.sort_by(|&a, &b| res[b].abs().total_cmp(&res[a].abs()).then(a.cmp(&b)));
        idx.truncate(5);
        SolveError::InconsistentInitialValues {
            t: t0,
            iterations,
            equations: idx
                .into_iter()
                .map(|eqn_idx| EquationResidual {
                    eqn_idx,
                    equation: self.model.info().equation_name(eqn_idx).to_owned(),
                    residual: res[eqn_idx],
                })
                .collect(),
        }
    }
}
