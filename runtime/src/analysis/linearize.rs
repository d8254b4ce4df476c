//! The linearisation of F(t, y, y′) = 0 at a point: [`Linearization`], E ẋ = A x + B u,
//! z = C x + D u.

use faer::Mat;

use super::{
    AnalysisError, analytic_jacobian, check_finite, check_residual, check_vector, scatter,
};
use crate::linear::DenseLu;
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
/// A model that gives its derivatives with respect to its inputs and of its outputs
/// ([`crate::ParameterJacobian`]) also gets B, C and D ([`Linearization::io`]).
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
    /// B, C and D, when the model gives its derivatives with respect to its inputs and of its
    /// outputs (`None` for a model without [`crate::ParameterJacobian`]).
    pub io: Option<InputOutput>,
}

/// The input and output matrices of a linearisation: E ẋ = A x + B u, z = C x + D u, for
/// small deviations u = δu of the model's inputs from their values u₀(t) and z of its
/// outputs from their values at the point.
///
/// B = −∂F/∂u. An output g(t, y, y′) deviates by z = ∂g/∂y x + ∂g/∂y′ ẋ + ∂g/∂u u; when it
/// depends on rates, ẋ is taken from the state equations — the rates of the differential
/// states are the least-squares (here: exact, for a consistent x) solution of
/// E ẋ = A x + B u over E's non-zero columns — so that C and D describe z in terms of x
/// and u alone, as a state-space model has it. The raw ∂g/∂y′ is kept
/// ([`InputOutput::output_rates`]).
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct InputOutput {
    /// B = −∂F/∂u (n × m, m the number of inputs).
    pub b: Mat<f64>,
    /// C (p × n, p the number of outputs).
    pub c: Mat<f64>,
    /// D (p × m).
    pub d: Mat<f64>,
    /// ∂g/∂y′ (p × n), of which C and D hold the effect through the state equations.
    pub output_rates: Mat<f64>,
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
    let io = match model.parameter_jacobian() {
        Some(pj) => Some(input_output(model, pj, t, y, yp, &e, &a)?),
        None => None,
    };
    Ok(Linearization {
        t,
        y: y.to_vec(),
        yp: yp.to_vec(),
        residual,
        e,
        a,
        io,
    })
}

/// B, C and D at (t, y, y′), from the model's derivatives (see [`InputOutput`]).
fn input_output(
    model: &dyn DaeModel,
    pj: &dyn crate::ParameterJacobian,
    t: f64,
    y: &[f64],
    yp: &[f64],
    e: &Mat<f64>,
    a: &Mat<f64>,
) -> Result<InputOutput, AnalysisError> {
    let info = model.info();
    let (n, n_params, m, p) = (y.len(), info.n_params(), info.n_inputs(), info.n_outputs());
    let mut dfdp = Mat::<f64>::zeros(n, n_params + m);
    pj.residual_parameter_derivatives(t, y, yp, dfdp.as_mut());
    let mut dgdy = Mat::<f64>::zeros(p, n);
    let mut dgdyp = Mat::<f64>::zeros(p, n);
    let mut dgdp = Mat::<f64>::zeros(p, n_params + m);
    pj.output_derivatives(t, y, yp, dgdy.as_mut(), dgdyp.as_mut(), dgdp.as_mut());
    let b = Mat::from_fn(n, m, |i, k| -dfdp[(i, n_params + k)]);
    let mut c = dgdy;
    let mut d = Mat::from_fn(p, m, |j, k| dgdp[(j, n_params + k)]);
    for (what, mat) in [
        ("∂F/∂u", &b),
        ("∂g/∂y", &c),
        ("∂g/∂y′", &dgdyp),
        ("∂g/∂u", &d),
    ] {
        check_matrix(what, mat)?;
    }
    let uses_rates = (0..p).any(|j| (0..n).any(|i| dgdyp[(j, i)] != 0.0));
    if uses_rates {
        // ẋ = Z [x; u] over the differential columns K of E: Z = (E_Kᵀ E_K)⁻¹ E_Kᵀ [A B].
        let cols: Vec<usize> = (0..n)
            .filter(|&i| (0..n).any(|r| e[(r, i)] != 0.0))
            .collect();
        let k = cols.len();
        let mut lu = DenseLu::new(k);
        {
            let mut normal = lu.matrix_mut();
            for (jj, &j) in cols.iter().enumerate() {
                for (ii, &i) in cols.iter().enumerate() {
                    normal[(ii, jj)] = (0..n).map(|r| e[(r, i)] * e[(r, j)]).sum();
                }
            }
        }
        lu.factor()
            .map_err(|_| AnalysisError::RateDependentOutput)?;
        let mut column = vec![0.0; k];
        for q in 0..n + m {
            let rhs = |r: usize| if q < n { a[(r, q)] } else { b[(r, q - n)] };
            for (ii, &i) in cols.iter().enumerate() {
                column[ii] = (0..n).map(|r| e[(r, i)] * rhs(r)).sum();
            }
            lu.solve_in_place(&mut column);
            for j in 0..p {
                let through: f64 = cols
                    .iter()
                    .zip(&column)
                    .map(|(&i, &z)| dgdyp[(j, i)] * z)
                    .sum();
                if q < n {
                    c[(j, q)] += through;
                } else {
                    d[(j, q - n)] += through;
                }
            }
        }
    }
    Ok(InputOutput {
        b,
        c,
        d,
        output_rates: dgdyp,
    })
}

/// Checks that every entry of a matrix is finite.
fn check_matrix(what: &'static str, mat: &Mat<f64>) -> Result<(), AnalysisError> {
    for col in 0..mat.ncols() {
        for row in 0..mat.nrows() {
            let value = mat[(row, col)];
            if !value.is_finite() {
                return Err(AnalysisError::NonFiniteDerivative {
                    matrix: what,
                    row,
                    col,
                    value,
                });
            }
        }
    }
    Ok(())
}
