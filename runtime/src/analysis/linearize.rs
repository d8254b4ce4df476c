//! The linearisation of F(t, y, y′) = 0 at a point: [`Linearization`], E ẋ = A x.

use faer::Mat;

use super::{
    AnalysisError, analytic_jacobian, check_finite, check_residual, check_vector, scatter,
};
use crate::model::DaeModel;

/// The linear descriptor system E ẋ = A x of small deviations x = y − y* from a point
/// (t*, y*, y′*) of F(t, y, y′) = 0.
///
/// From F(t*, y* + x, y′* + ẋ) ≈ F(t*, y*, y′*) + ∂F/∂y x + ∂F/∂y′ ẋ: E = ∂F/∂y′ and
/// A = −∂F/∂y, both n × n and dense, exactly as the model's [`crate::Jacobian::parts`]
/// writes them. The point need not be a steady state (F(t*, y*, y′*) is then a constant
/// forcing that this description leaves out; [`Linearization::residual`] keeps it so that a
/// caller can tell). Rows are equations and columns states, in the model's order.
///
/// Inputs and outputs (B, C and D of E ẋ = A x + B u, z = C x + D u) are for later; the
/// struct is `#[non_exhaustive]` so that they can be added as fields.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct Linearization {
    /// The time t* of the point.
    pub t: f64,
    /// The state y* of the point.
    pub y: Vec<f64>,
    /// The rates y′* of the point.
    pub yp: Vec<f64>,
    /// F(t*, y*, y′*): zero at a consistent point up to the accuracy it was found to.
    pub residual: Vec<f64>,
    /// E = ∂F/∂y′ (n × n).
    pub e: Mat<f64>,
    /// A = −∂F/∂y (n × n).
    pub a: Mat<f64>,
}

impl Linearization {
    /// The number of states n.
    pub fn n(&self) -> usize {
        self.y.len()
    }
}

/// The linearisation E ẋ = A x of `model` at (t, y, y′) (see [`Linearization`]), from the
/// model's analytic ∂F/∂y and ∂F/∂y′ ([`crate::Jacobian::parts`]); n is `y.len()`.
///
/// # Errors
/// [`AnalysisError::NoJacobian`] for a model without an analytic Jacobian; a y′ whose length
/// is not n or a pattern that is not n × n; a non-finite t, y or y′, residual or Jacobian entry.
pub fn linearize(
    model: &dyn DaeModel,
    t: f64,
    y: &[f64],
    yp: &[f64],
) -> Result<Linearization, AnalysisError> {
    let n = y.len();
    check_finite("t", &[t])?;
    check_vector("y", y, n)?;
    check_vector("yp", yp, n)?;
    let (jac, pattern) = analytic_jacobian(model, n)?;
    let mut residual = vec![0.0; n];
    model.residual(t, y, yp, &mut residual);
    check_residual(&residual)?;
    let mut dfdy = vec![0.0; pattern.nnz()];
    let mut dfdyp = vec![0.0; pattern.nnz()];
    jac.parts(t, y, yp, &mut dfdy, &mut dfdyp);
    let a = scatter(&pattern, &dfdy, -1.0, "∂F/∂y")?;
    let e = scatter(&pattern, &dfdyp, 1.0, "∂F/∂y′")?;
    Ok(Linearization {
        t,
        y: y.to_vec(),
        yp: yp.to_vec(),
        residual,
        e,
        a,
    })
}
