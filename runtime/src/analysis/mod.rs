//! Linear analyses of a model at a point: operating points, linearisations and modes.
//!
//! Three steps, each usable on its own:
//!
//! 1. [`steady_state`]: an operating point, the y that solves F(t, y, y′) = 0 for a given,
//!    constant rate vector y′ (zeros for an equilibrium at rest; the speed of a cyclic
//!    coordinate in its slot for a steady spin), by a damped Gauss–Newton iteration with the
//!    model's analytic ∂F/∂y.
//! 2. [`linearize`]: the descriptor system E ẋ = A x + B u, z = C x + D u of the small
//!    deviations x from a point (t, y, y′), with E = ∂F/∂y′ and A = −∂F/∂y taken exactly from
//!    [`crate::Jacobian::parts`] (no difference quotients), and B, C, D from the model's
//!    derivatives with respect to its inputs and of its outputs.
//! 3. [`modes`] (or [`pencil_modes`] for any pair of matrices): the generalised eigenproblem
//!    A v = λ E v by faer's QZ algorithm, with the infinite eigenvalues of the algebraic states
//!    dropped and the finite ones classified into oscillatory modes (natural and damped
//!    frequency, damping ratio), real modes (rates and time constants) and zero modes
//!    (rigid-body motion, cyclic coordinates), each with its normalised mode shape.
//!
//! Everything here is dense: the matrices are n × n [`faer::Mat`]s and the factorisations
//! are O(n³), which is meant for the sizes of interest, n up to a few hundred (the modes of a
//! 200-state pencil take about 2.5 s in the test profile, most of it faer's eigenvectors; a
//! steady-state iteration costs a column-pivoted QR per iteration). Nothing here uses a
//! model's names: n is the length of the y given, the model is reached through
//! [`crate::DaeModel::residual`], [`crate::DaeModel::jacobian`], the [`crate::Jacobian`]
//! methods and, for B, C and D, [`crate::ParameterJacobian`] (whose column counts are those
//! of [`crate::ModelInfo`]), so callers attach names to the indices they get back.
//!
//! This module must not know the model language, and it does not use the BDF solver.

mod linearize;
mod modes;
mod steady;

pub use linearize::{InputOutput, Linearization, linearize};
pub use modes::{ModeOptions, Modes, OscillatoryMode, RealMode, ZeroMode, modes, pencil_modes};
pub use steady::{SteadyOptions, SteadyState, steady_state};

use faer::Mat;

use crate::model::{DaeModel, Jacobian, Pattern};

/// A failed linear analysis. Every variant names the numbers needed to see what went wrong;
/// indices are those of y (states, columns) and of F (equations, rows).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AnalysisError {
    /// The model does not implement [`crate::Jacobian`].
    #[error(
        "the model has no analytic Jacobian: linear analyses need ∂F/∂y and ∂F/∂y′ exactly \
         (a model implements runtime::Jacobian and returns itself from DaeModel::jacobian)"
    )]
    NoJacobian,
    /// The model's Jacobian pattern is not n × n for the n of the y given.
    #[error("the model's Jacobian pattern is {found} × {found}, but y has {expected} components")]
    PatternMismatch {
        /// The length of y.
        expected: usize,
        /// The dimension of the pattern.
        found: usize,
    },
    /// A vector or matrix has the wrong size.
    #[error("{what} has size {found}, expected {expected}")]
    LengthMismatch {
        /// Which vector or matrix.
        what: &'static str,
        /// The size it must have.
        expected: usize,
        /// The size given.
        found: usize,
    },
    /// An input (t, a component of y or y′, a matrix entry) is NaN or infinite.
    #[error("{what}[{index}] is not finite: {value:?}")]
    NonFiniteInput {
        /// Which input.
        what: &'static str,
        /// The component (0 for a scalar; the column-major position for a matrix).
        index: usize,
        /// The value.
        value: f64,
    },
    /// An option is out of its range.
    #[error("invalid {what}: {value:?} ({requirement})")]
    InvalidOption {
        /// The option's name.
        what: &'static str,
        /// The value given.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// The residual is not finite at the point where the analysis starts.
    #[error("the residual is not finite at the given point: F[{eqn_idx}] = {value:?}")]
    NonFiniteResidual {
        /// The first non-finite equation.
        eqn_idx: usize,
        /// Its value.
        value: f64,
    },
    /// An entry of ∂F/∂y or ∂F/∂y′ is not finite.
    #[error("{matrix} is not finite at entry (F[{row}], y[{col}]): {value:?}")]
    NonFiniteJacobian {
        /// "∂F/∂y" or "∂F/∂y′".
        matrix: &'static str,
        /// The equation.
        row: usize,
        /// The state.
        col: usize,
        /// The value.
        value: f64,
    },
    /// An entry of a derivative with respect to the inputs, or of the outputs, is not finite.
    #[error("{matrix} is not finite at entry ({row}, {col}): {value:?}")]
    NonFiniteDerivative {
        /// "∂F/∂u", "∂g/∂y", "∂g/∂y′" or "∂g/∂u".
        matrix: &'static str,
        /// The row (an equation or an output).
        row: usize,
        /// The column (a state or an input).
        col: usize,
        /// The value.
        value: f64,
    },
    /// An output depends on rates y′, and the rates are not determined by E ẋ = A x + B u
    /// (E's non-zero columns are linearly dependent), so C and D cannot express it.
    #[error(
        "an output depends on rates y′, but E = ∂F/∂y′ does not determine the rates (its \
         non-zero columns are linearly dependent), so C and D cannot express that output"
    )]
    RateDependentOutput,
    /// The steady-state iteration stopped at a point where F is not zero and cannot be reduced
    /// further: a minimum of the (scaled) residual that is not a root. Either there is no
    /// steady state (a load that no configuration balances, a rate vector y′ that contradicts
    /// the equations) or the guess lies in the basin of such a minimum.
    #[error(
        "no steady state found at t = {t}: after {iterations} iterations the residual stays \
         at max |F| = {residual_norm:.3e} (largest in F[{eqn_idx}]) and no step within the \
         tolerances reduces it{}; there may be no steady state for this y′ (a load that no \
         configuration balances), or the guess is too far from one",
        rank_note(*rank, *n, *dependent_state)
    )]
    NoSteadyState {
        /// The time of the analysis.
        t: f64,
        /// The iterations made.
        iterations: usize,
        /// max |F_i| at the last iterate.
        residual_norm: f64,
        /// The equation with the largest scaled residual there.
        eqn_idx: usize,
        /// The numerical rank of ∂F/∂y there (see [`SteadyOptions::rank_tol`]).
        rank: usize,
        /// The number of states.
        n: usize,
        /// When ∂F/∂y is rank deficient, the first column the rank-revealing factorisation
        /// found dependent on the others.
        dependent_state: Option<usize>,
    },
    /// The steady-state iteration did not converge within
    /// [`SteadyOptions::max_iterations`] iterations.
    #[error(
        "the steady-state iteration did not converge in {iterations} iterations at t = {t} \
         (last weighted step {step_norm:.3e}, max |F| = {residual_norm:.3e} in F[{eqn_idx}])"
    )]
    NoConvergence {
        /// The time of the analysis.
        t: f64,
        /// The iterations made.
        iterations: usize,
        /// The weighted max norm of the last step taken (1 is the tolerance).
        step_norm: f64,
        /// max |F_i| at the last iterate.
        residual_norm: f64,
        /// The equation with the largest scaled residual there.
        eqn_idx: usize,
    },
    /// The pencil (A, E) is singular: det(A − λE) vanishes for every λ, so that its
    /// eigenvalues mean nothing (the DAE is not regular at this point).
    #[error(
        "the pencil (A, E) = (−∂F/∂y, ∂F/∂y′) is singular: det(A − λE) ≡ 0, the DAE is not \
         regular here{}",
        singular_note(*state, *equation)
    )]
    SingularPencil {
        /// A state on which no equation depends (a zero column of both A and E), if any.
        state: Option<usize>,
        /// An equation that depends on no state or rate (a zero row of both), if any.
        equation: Option<usize>,
    },
    /// faer's QZ iteration did not converge.
    #[error("the generalised eigenvalue iteration (QZ) did not converge on the {n} × {n} pencil")]
    EigenNoConvergence {
        /// The dimension.
        n: usize,
    },
}

/// The rank part of [`AnalysisError::NoSteadyState`]'s message.
fn rank_note(rank: usize, n: usize, dependent: Option<usize>) -> String {
    match dependent {
        Some(col) if rank < n => {
            format!("; ∂F/∂y there has rank {rank} < {n} (column y[{col}] depends on the others)")
        }
        _ => String::new(),
    }
}

/// The location part of [`AnalysisError::SingularPencil`]'s message.
fn singular_note(state: Option<usize>, equation: Option<usize>) -> String {
    match (state, equation) {
        (Some(col), _) => format!(" (no equation depends on y[{col}] or its rate)"),
        (None, Some(row)) => format!(" (F[{row}] depends on no state and no rate)"),
        (None, None) => String::new(),
    }
}

/// Checks that a vector has length n and finite components.
fn check_vector(what: &'static str, v: &[f64], n: usize) -> Result<(), AnalysisError> {
    if v.len() != n {
        return Err(AnalysisError::LengthMismatch {
            what,
            expected: n,
            found: v.len(),
        });
    }
    check_finite(what, v)
}

/// Checks that every component is finite.
fn check_finite(what: &'static str, v: &[f64]) -> Result<(), AnalysisError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(AnalysisError::NonFiniteInput {
            what,
            index,
            value: v[index],
        }),
        None => Ok(()),
    }
}

/// The model's analytic Jacobian and its pattern, checked against n.
fn analytic_jacobian(
    model: &dyn DaeModel,
    n: usize,
) -> Result<(&dyn Jacobian, Pattern), AnalysisError> {
    let jac = model.jacobian().ok_or(AnalysisError::NoJacobian)?;
    let pattern = jac.pattern();
    if pattern.n() != n {
        return Err(AnalysisError::PatternMismatch {
            expected: n,
            found: pattern.n(),
        });
    }
    Ok((jac, pattern))
}

/// The first non-finite component, as [`AnalysisError::NonFiniteResidual`].
fn check_residual(res: &[f64]) -> Result<(), AnalysisError> {
    match res.iter().position(|x| !x.is_finite()) {
        Some(eqn_idx) => Err(AnalysisError::NonFiniteResidual {
            eqn_idx,
            value: res[eqn_idx],
        }),
        None => Ok(()),
    }
}

/// Scatters `sign` times the values given in the pattern's order into a dense n × n matrix,
/// checking that they are finite (`matrix` names the matrix in the error).
fn scatter(
    pattern: &Pattern,
    values: &[f64],
    sign: f64,
    matrix: &'static str,
) -> Result<Mat<f64>, AnalysisError> {
    let n = pattern.n();
    let mut dense = Mat::<f64>::zeros(n, n);
    for ((row, col), &value) in pattern.entries().zip(values) {
        if !value.is_finite() {
            return Err(AnalysisError::NonFiniteJacobian {
                matrix,
                row,
                col,
                value,
            });
        }
        dense[(row, col)] = sign * value;
    }
    Ok(dense)
}
