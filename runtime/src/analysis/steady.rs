//! Operating points: [`steady_state`] solves F(t, y, y′) = 0 for y at a fixed y′.
//!
//! # Method
//!
//! A Gauss–Newton iteration on the scaled system. With the tolerance of every state
//! tol_j = rtol |y_j| + atol_j and a fixed scale s_i of every equation (the size
//! Σ_j |∂F_i/∂y_j| tol_j of what a change of y within the tolerances does to F_i, taken at the
//! guess), the step δ_j = tol_j z_j solves the linear least-squares problem
//! min ‖S⁻¹ (F + ∂F/∂y δ)‖₂ by a rank-revealing QR with column pivoting of
//! S⁻¹ ∂F/∂y diag(tol) (dense, faer's `ColPivQr`; O(n³) per iteration, meant for n up to a few
//! hundred). Columns whose pivot falls below [`SteadyOptions::rank_tol`] times the largest are
//! left out of the step (the *basic* solution: their states keep their values), so that:
//!
//! - for a square, nonsingular ∂F/∂y it is Newton's method;
//! - a state on which no equation depends at the rates given (the position of a cyclic
//!   coordinate spinning at a given speed) is kept at its guess and reported in
//!   [`SteadyState::undetermined`], and the remaining, possibly overdetermined, equations are
//!   solved in the least-squares sense, which solves them exactly when they are consistent;
//! - equations that contradict each other (a speed in y′ that the torques do not balance)
//!   end at a least-squares point whose residual is not zero, which is reported as
//!   [`AnalysisError::NoSteadyState`] instead of being returned.
//!
//! Each step is damped by a backtracking line search (Armijo's condition with factor 10⁻⁴ on
//! the merit ½ ‖S⁻¹ F‖₂², the backtracking factor from a quadratic model, clamped to
//! [0.1, 0.5]); a trial point with a non-finite residual is backtracked from too.
//!
//! # Convergence
//!
//! The iteration has converged when a step is within the tolerances, max_j |δ_j| / tol_j ≤ 1
//! (this step is then taken, so that the returned y is one Newton step better than that), and
//! at the new point every residual is no larger than a change of y within the tolerances could
//! make it: |F_i| ≤ Σ_j |∂F_i/∂y_j| tol_j plus the round-off of F_i's terms
//! (16 ε times |F_i(t, y, 0)|, |F_i(t, y, y′) − F_i(t, y, 0)| and Σ_j |∂F_i/∂y_j y_j|). A step
//! within the tolerances that leaves a larger residual, or a line search that can only shorten
//! the step below the tolerances, means that the residual cannot be reduced by any y near the
//! iterate: [`AnalysisError::NoSteadyState`], unless the residual already passes the test above
//! (then y is returned: F cannot tell it from a solution).

use faer::Mat;

use super::{
    AnalysisError, analytic_jacobian, check_finite, check_residual, check_vector, scatter,
};
use crate::config::Atol;
use crate::model::DaeModel;

/// The Armijo constant of the line search: a step must reduce the merit by at least this
/// fraction of the decrease the linear model predicts.
const ARMIJO: f64 = 1e-4;
/// Round-off in units of ε allowed in a residual's terms (as the initial-value iteration).
const NOISE_ULPS: f64 = 16.0;

/// The settings of [`steady_state`]; start from [`SteadyOptions::default`].
#[derive(Clone, Debug, PartialEq)]
pub struct SteadyOptions {
    /// The relative tolerance on y (default 1e-10).
    pub rtol: f64,
    /// The absolute tolerance on y, positive (default 1e-10 for every state).
    pub atol: Atol,
    /// The most Gauss–Newton iterations (Jacobian evaluations) before
    /// [`AnalysisError::NoConvergence`] (default 100).
    pub max_iterations: usize,
    /// A pivot of the column-pivoted QR of the scaled ∂F/∂y at or below `rank_tol` times the
    /// largest counts as zero: its column is dependent on the others (default 1e-10; the
    /// scaling makes every row's entries sum to about 1 in magnitude, so this is close to a
    /// bound on the condition number that is still solved for).
    pub rank_tol: f64,
}

impl Default for SteadyOptions {
    fn default() -> Self {
        Self {
            rtol: 1e-10,
            atol: Atol::Scalar(1e-10),
            max_iterations: 100,
            rank_tol: 1e-10,
        }
    }
}

impl SteadyOptions {
    /// The absolute tolerance of every state, checked.
    fn validated_atol(&self, n: usize) -> Result<Vec<f64>, AnalysisError> {
        if !(self.rtol.is_finite() && self.rtol >= 0.0) {
            return Err(AnalysisError::InvalidOption {
                what: "rtol",
                value: self.rtol,
                requirement: "must be finite and non-negative",
            });
        }
        if !(self.rank_tol.is_finite() && (0.0..1.0).contains(&self.rank_tol)) {
            return Err(AnalysisError::InvalidOption {
                what: "rank_tol",
                value: self.rank_tol,
                requirement: "must lie in [0, 1)",
            });
        }
        if self.max_iterations == 0 {
            return Err(AnalysisError::InvalidOption {
                what: "max_iterations",
                value: 0.0,
                requirement: "must be at least 1",
            });
        }
        let atol = match &self.atol {
            Atol::Scalar(a) => vec![*a; n],
            Atol::Vector(v) => {
                if v.len() != n {
                    return Err(AnalysisError::LengthMismatch {
                        what: "atol",
                        expected: n,
                        found: v.len(),
                    });
                }
                v.clone()
            }
        };
        if let Some(&bad) = atol.iter().find(|a| !(a.is_finite() && **a > 0.0)) {
            return Err(AnalysisError::InvalidOption {
                what: "atol",
                value: bad,
                requirement: "must be positive and finite",
            });
        }
        Ok(atol)
    }
}

/// An operating point found by [`steady_state`].
#[derive(Clone, Debug, PartialEq)]
pub struct SteadyState {
    /// The state y with F(t, y, y′) = 0 for the y′ given.
    pub y: Vec<f64>,
    /// The Gauss–Newton iterations made (Jacobian evaluations; 1 when the guess was already a
    /// solution).
    pub iterations: usize,
    /// max_i |F_i(t, y, y′)| at the returned y, in the equations' own units.
    pub residual_norm: f64,
    /// The equation where that maximum is reached.
    pub worst_equation: usize,
    /// The states that the equations do not determine at the solution (columns of ∂F/∂y that
    /// the rank-revealing factorisation found dependent on the others, ascending): they keep
    /// the values of the guess. The position of a cyclic coordinate at a given speed is one;
    /// empty when ∂F/∂y is nonsingular.
    pub undetermined: Vec<usize>,
}

/// Finds y with F(t, y, y′) = 0 for the given constant rates y′, from the guess `y0`.
///
/// For an equilibrium at rest pass y′ = 0. For a steady spin of a cyclic coordinate at speed
/// Ω, pass its rate Ω in y′ (and its velocity state's rate 0): no equation then depends on
/// its position, which keeps the guess's value and is listed in
/// [`SteadyState::undetermined`]. n is `y0.len()`. The method, the tolerances and the
/// convergence test are described in the module documentation: a damped Gauss–Newton
/// iteration with the model's analytic ∂F/∂y ([`crate::Jacobian::values`] at c_j = 0), a dense
/// rank-revealing QR, and convergence when a step is within rtol |y| + atol and the residual
/// is no larger than such a step could leave.
///
/// # Errors
/// [`AnalysisError::NoJacobian`] for a model without an analytic Jacobian; invalid options,
/// wrong lengths or non-finite inputs; a non-finite residual at the guess or a non-finite
/// Jacobian at an iterate; [`AnalysisError::NoSteadyState`] when the residual stalls above
/// zero (no equilibrium near the guess, with the rank of ∂F/∂y and a dependent column when it
/// is singular there); [`AnalysisError::NoConvergence`] after `max_iterations` iterations.
pub fn steady_state(
    model: &dyn DaeModel,
    t: f64,
    y0: &[f64],
    yp: &[f64],
    options: &SteadyOptions,
) -> Result<SteadyState, AnalysisError> {
    let n = y0.len();
    let atol = options.validated_atol(n)?;
    check_finite("t", &[t])?;
    check_vector("y0", y0, n)?;
    check_vector("yp", yp, n)?;
    let (jac, pattern) = analytic_jacobian(model, n)?;

    let tolerances = |y: &[f64]| -> Vec<f64> {
        y.iter()
            .zip(&atol)
            .map(|(yi, ai)| options.rtol * yi.abs() + ai)
            .collect()
    };
    let mut y = y0.to_vec();
    let mut res = vec![0.0; n];
    model.residual(t, &y, yp, &mut res);
    check_residual(&res)?;
    if n == 0 {
        return Ok(SteadyState {
            y,
            iterations: 0,
            residual_norm: 0.0,
            worst_equation: 0,
            undetermined: Vec::new(),
        });
    }

    let mut values = vec![0.0; pattern.nnz()];
    let mut row_scale: Vec<f64> = Vec::new();
    let mut y_try = vec![0.0; n];
    let mut res_try = vec![0.0; n];
    let mut step_norm = f64::NAN;
    for iteration in 1..=options.max_iterations {
        jac.values(t, &y, yp, 0.0, &mut values);
        let dfdy = scatter(&pattern, &values, 1.0, "∂F/∂y")?;
        let tol = tolerances(&y);
        if row_scale.is_empty() {
            row_scale = equation_scales(&dfdy, &tol);
        }
        let scaled = Mat::from_fn(n, n, |i, j| dfdy[(i, j)] * tol[j] / row_scale[i]);
        let rhs: Vec<f64> = res.iter().zip(&row_scale).map(|(f, s)| -f / s).collect();
        let step = least_squares_step(&scaled, &rhs, options.rank_tol);
        let delta: Vec<f64> = step.z.iter().zip(&tol).map(|(z, tj)| z * tj).collect();
        step_norm = step.z.iter().fold(0.0_f64, |m, z| m.max(z.abs()));
        let stalled = |res: &[f64]| {
            let (residual_norm, _) = max_abs(res);
            AnalysisError::NoSteadyState {
                t,
                iterations: iteration,
                residual_norm,
                eqn_idx: worst_scaled(res, &row_scale),
                rank: step.rank,
                n,
                dependent_state: step.dependent.first().copied(),
            }
        };

        if step_norm <= 1.0 {
            // Within the tolerances: take the step and check the residual there.
            for i in 0..n {
                y_try[i] = y[i] + delta[i];
            }
            model.residual(t, &y_try, yp, &mut res_try);
            if res_try.iter().all(|f| f.is_finite()) {
                let tol_try = tolerances(&y_try);
                if residual_explained(model, t, &y_try, &res_try, &dfdy, &tol_try) {
                    return Ok(converged(y_try, res_try, iteration, &step.dependent));
                }
            }
            if residual_explained(model, t, &y, &res, &dfdy, &tol) {
                return Ok(converged(y, res, iteration, &step.dependent));
            }
            return Err(stalled(&res));
        }

        // A damped step: backtrack until the merit decreases enough.
        let merit0 = merit(&res, &row_scale);
        let slope = -step.reducible;
        let mut lambda = 1.0_f64;
        loop {
            for i in 0..n {
                y_try[i] = y[i] + lambda * delta[i];
            }
            model.residual(t, &y_try, yp, &mut res_try);
            let next = if res_try.iter().all(|f| f.is_finite()) {
                let merit_try = merit(&res_try, &row_scale);
                if merit_try <= merit0 + ARMIJO * lambda * slope {
                    break;
                }
                // The minimiser of the quadratic through merit0, slope and merit_try.
                let curvature = merit_try - merit0 - slope * lambda;
                if curvature > 0.0 {
                    -slope * lambda * lambda / (2.0 * curvature)
                } else {
                    0.5 * lambda
                }
            } else {
                0.1 * lambda
            };
            lambda = next.clamp(0.1 * lambda, 0.5 * lambda);
            if lambda * step_norm < 1.0 {
                // Every step that would still move y beyond its tolerances fails to reduce
                // the residual.
                if residual_explained(model, t, &y, &res, &dfdy, &tol) {
                    return Ok(converged(y, res, iteration, &step.dependent));
                }
                return Err(stalled(&res));
            }
        }
        y.copy_from_slice(&y_try);
        res.copy_from_slice(&res_try);
    }
    let (residual_norm, _) = max_abs(&res);
    Err(AnalysisError::NoConvergence {
        t,
        iterations: options.max_iterations,
        step_norm,
        residual_norm,
        eqn_idx: worst_scaled(&res, &row_scale),
    })
}

/// The result at a converged point.
fn converged(y: Vec<f64>, res: Vec<f64>, iterations: usize, dependent: &[usize]) -> SteadyState {
    let (residual_norm, worst_equation) = max_abs(&res);
    let mut undetermined = dependent.to_vec();
    undetermined.sort_unstable();
    SteadyState {
        y,
        iterations,
        residual_norm,
        worst_equation,
        undetermined,
    }
}

/// The scale s_i = Σ_j |∂F_i/∂y_j| tol_j of every equation; an equation that no state moves
/// (s_i = 0) gets the largest scale of the others (1 if there is none).
fn equation_scales(dfdy: &Mat<f64>, tol: &[f64]) -> Vec<f64> {
    let n = tol.len();
    let mut scales = vec![0.0; n];
    for (j, tj) in tol.iter().enumerate() {
        for (i, s) in scales.iter_mut().enumerate() {
            *s += dfdy[(i, j)].abs() * tj;
        }
    }
    let largest = scales.iter().copied().fold(0.0_f64, f64::max);
    let fallback = if largest > 0.0 && largest.is_finite() {
        largest
    } else {
        1.0
    };
    for s in &mut scales {
        if !(*s > 0.0 && s.is_finite()) {
            *s = fallback;
        }
    }
    scales
}

/// Whether every |F_i| is no larger than a change of y within the tolerances could make it,
/// plus the round-off of its terms (see the module documentation).
fn residual_explained(
    model: &dyn DaeModel,
    t: f64,
    y: &[f64],
    res: &[f64],
    dfdy: &Mat<f64>,
    tol: &[f64],
) -> bool {
    let n = y.len();
    let zeros = vec![0.0; n];
    let mut at_rest = vec![0.0; n];
    model.residual(t, y, &zeros, &mut at_rest);
    (0..n).all(|i| {
        let mut reach = 0.0;
        let mut terms = 0.0;
        for j in 0..n {
            reach += dfdy[(i, j)].abs() * tol[j];
            terms += (dfdy[(i, j)] * y[j]).abs();
        }
        let base = at_rest[i];
        if base.is_finite() {
            terms += base.abs() + (res[i] - base).abs();
        }
        res[i].abs() <= reach + NOISE_ULPS * f64::EPSILON * terms
    })
}

/// The merit ½ Σ (F_i / s_i)².
fn merit(res: &[f64], scale: &[f64]) -> f64 {
    0.5 * res
        .iter()
        .zip(scale)
        .map(|(f, s)| (f / s) * (f / s))
        .sum::<f64>()
}

/// max |v_i| and its index (the first).
fn max_abs(v: &[f64]) -> (f64, usize) {
    let mut best = (0.0, 0);
    for (i, x) in v.iter().enumerate() {
        if x.abs() > best.0 {
            best = (x.abs(), i);
        }
    }
    best
}

/// The index of the largest |F_i| / s_i.
fn worst_scaled(res: &[f64], scale: &[f64]) -> usize {
    let scaled: Vec<f64> = res.iter().zip(scale).map(|(f, s)| f / s).collect();
    max_abs(&scaled).1
}

/// A step of the linear least-squares problem min ‖b − M z‖₂.
struct LeastSquaresStep {
    /// The basic solution, in the columns' order (zero in the dependent columns).
    z: Vec<f64>,
    /// The numerical rank of M.
    rank: usize,
    /// The columns left out of the step, in the order the pivoting left them.
    dependent: Vec<usize>,
    /// ‖P b‖₂², P the projection on M's range: the decrease rate of ½ ‖b − λ M z‖₂² at λ = 0.
    reducible: f64,
}

/// The basic least-squares solution of M z ≈ b by a QR with column pivoting of M
/// (M P = Q R): columns whose pivot |R_kk| is at most `rank_tol` |R_00| are dependent and get
/// z = 0.
fn least_squares_step(m: &Mat<f64>, b: &[f64], rank_tol: f64) -> LeastSquaresStep {
    let n = b.len();
    let qr = m.col_piv_qr();
    let r = qr.R();
    let q = qr.compute_Q();
    let qtb: Vec<f64> = (0..n)
        .map(|k| (0..n).map(|i| q[(i, k)] * b[i]).sum())
        .collect();
    // Position k of M P is column `perm[k]` of M.
    let perm = qr.P().arrays().0;
    let largest = r[(0, 0)].abs();
    let mut rank = 0;
    while rank < n && largest > 0.0 && r[(rank, rank)].abs() > rank_tol * largest {
        rank += 1;
    }
    let mut w = qtb[..rank].to_vec();
    for k in (0..rank).rev() {
        let mut sum = w[k];
        for l in k + 1..rank {
            sum -= r[(k, l)] * w[l];
        }
        w[k] = sum / r[(k, k)];
    }
    let mut z = vec![0.0; n];
    for (k, wk) in w.iter().enumerate() {
        z[perm[k]] = *wk;
    }
    LeastSquaresStep {
        z,
        rank,
        dependent: perm[rank..].to_vec(),
        reducible: qtb[..rank].iter().map(|x| x * x).sum(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The permutation convention of faer's column-pivoted QR, as `least_squares_step` reads
    /// it: a full-rank system is solved exactly, and a zero column is the dependent one.
    #[test]
    fn least_squares_step_solves_and_finds_the_dependent_column() {
        let m = Mat::from_fn(3, 3, |i, j| {
            [[1.0, 0.0, 2.0], [0.0, 3.0, 1.0], [4.0, 1.0, 0.5]][i][j]
        });
        let x = [0.5, -2.0, 3.0];
        let b: Vec<f64> = (0..3)
            .map(|i| (0..3).map(|j| m[(i, j)] * x[j]).sum())
            .collect();
        let step = least_squares_step(&m, &b, 1e-12);
        assert_eq!(step.rank, 3);
        for (z, x) in step.z.iter().zip(&x) {
            assert!((z - x).abs() < 1e-13, "{z} against {x}");
        }

        // Column 1 zero: z₁ = 0, the others solve the consistent overdetermined rest.
        let m = Mat::from_fn(3, 3, |i, j| {
            [[1.0, 0.0, 2.0], [0.0, 0.0, 1.0], [4.0, 0.0, 0.5]][i][j]
        });
        let x = [0.5, 0.0, 3.0];
        let b: Vec<f64> = (0..3)
            .map(|i| (0..3).map(|j| m[(i, j)] * x[j]).sum())
            .collect();
        let step = least_squares_step(&m, &b, 1e-12);
        assert_eq!(step.rank, 2);
        assert_eq!(step.dependent, [1]);
        for (z, x) in step.z.iter().zip(&x) {
            assert!((z - x).abs() < 1e-13, "{z} against {x}");
        }
    }
}
