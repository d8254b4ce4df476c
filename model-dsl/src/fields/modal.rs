//! Natural frequencies of an assembled linear mass–stiffness pair: the build-time consistency
//! check of derived models (for example, a beam's modal matrices against its known frequencies).
//!
//! It knows only dense `f64` matrices; where they came from is the caller's business.
//!
//! Algorithm: the generalised symmetric-definite eigenproblem `K v = ω² M v` is reduced to a
//! standard one with the Cholesky factor `M = L Lᵀ`: `(L⁻¹ K L⁻ᵀ) u = ω² u`, `u = Lᵀ v`
//! (Golub & Van Loan, *Matrix Computations*, 4th ed., §8.7.2). The reduced matrix is symmetrised
//! against rounding and handed to nalgebra's symmetric QR eigen-solver.

use nalgebra::DMatrix;

/// Why a mass–stiffness pair has no set of natural frequencies.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ModalError {
    /// A matrix is not square, or the two have different sizes.
    #[error("the {matrix} matrix has a row of length {found}, expected {expected}")]
    SizeMismatch {
        /// `"mass"` or `"stiffness"`.
        matrix: &'static str,
        /// The dimension required (the mass matrix's number of rows).
        expected: usize,
        /// The offending row length or row count.
        found: usize,
    },
    /// An entry is NaN or infinite.
    #[error("the {matrix} matrix has a non-finite entry at ({row}, {col})")]
    NonFinite {
        /// `"mass"` or `"stiffness"`.
        matrix: &'static str,
        /// Row index (0-based).
        row: usize,
        /// Column index (0-based).
        col: usize,
    },
    /// `M[row][col]` and `M[col][row]` (or the same for K) differ by more than rounding.
    #[error("the {matrix} matrix is not symmetric at ({row}, {col})")]
    NotSymmetric {
        /// `"mass"` or `"stiffness"`.
        matrix: &'static str,
        /// Row index (0-based).
        row: usize,
        /// Column index (0-based).
        col: usize,
    },
    /// The Cholesky factorisation of the mass matrix failed.
    #[error("the mass matrix is not positive definite")]
    MassNotPositiveDefinite,
    /// The stiffness matrix has a clearly negative generalised eigenvalue (an unstable mode),
    /// beyond the rounding tolerance below which ω² is clamped to zero (a rigid-body mode).
    #[error(
        "the stiffness matrix is not positive semi-definite: ω² = {omega_squared:e} for mode {mode}"
    )]
    NegativeStiffness {
        /// 0-based index of the mode in ascending order.
        mode: usize,
        /// The offending eigenvalue ω² [1/s² in consistent units].
        omega_squared: f64,
    },
}

/// Relative tolerance for symmetry and for clamping tiny negative ω² to zero.
const ROUNDING_TOLERANCE: f64 = 1e-10;

/// The natural frequencies `ωᵢ/2π` (in Hz when M and K are in consistent SI units) of
/// `M q'' + K q = 0`, ascending. `mass` and `stiffness` are row-major square matrices of the same
/// size; an empty pair gives an empty list.
pub fn natural_frequencies_hz(
    mass: &[Vec<f64>],
    stiffness: &[Vec<f64>],
) -> Result<Vec<f64>, ModalError> {
    let n = mass.len();
    let mass = to_matrix("mass", mass, n)?;
    let stiffness = to_matrix("stiffness", stiffness, n)?;
    if n == 0 {
        return Ok(Vec::new());
    }
    let cholesky = mass.cholesky().ok_or(ModalError::MassNotPositiveDefinite)?;
    let lower = cholesky.l();
    // X = L⁻¹ K, then A = L⁻¹ Xᵀ = L⁻¹ K L⁻ᵀ (K is symmetric).
    let x = lower
        .solve_lower_triangular(&stiffness)
        .ok_or(ModalError::MassNotPositiveDefinite)?;
    let reduced = lower
        .solve_lower_triangular(&x.transpose())
        .ok_or(ModalError::MassNotPositiveDefinite)?;
    let reduced = (&reduced + reduced.transpose()) * 0.5;
    let mut omega_squared: Vec<f64> = reduced.symmetric_eigenvalues().iter().copied().collect();
    omega_squared.sort_by(f64::total_cmp);
    let largest = omega_squared.iter().fold(0.0f64, |acc, w| acc.max(w.abs()));
    omega_squared
        .into_iter()
        .enumerate()
        .map(|(mode, w2)| {
            if w2 >= 0.0 {
                Ok(w2.sqrt() / std::f64::consts::TAU)
            } else if -w2 <= ROUNDING_TOLERANCE * largest {
                Ok(0.0)
            } else {
                Err(ModalError::NegativeStiffness {
                    mode,
                    omega_squared: w2,
                })
            }
        })
        .collect()
}

/// Checks shape, finiteness and symmetry, and copies into a dense matrix.
fn to_matrix(
    matrix: &'static str,
    rows: &[Vec<f64>],
    n: usize,
) -> Result<DMatrix<f64>, ModalError> {
    if rows.len() != n {
        return Err(ModalError::SizeMismatch {
            matrix,
            expected: n,
            found: rows.len(),
        });
    }
    if let Some(row) = rows.iter().find(|row| row.len() != n) {
        return Err(ModalError::SizeMismatch {
            matrix,
            expected: n,
            found: row.len(),
        });
    }
    let dense = DMatrix::from_fn(n, n, |row, col| rows[row][col]);
    let largest = dense.iter().fold(0.0f64, |acc, v| acc.max(v.abs()));
    for row in 0..n {
        for col in 0..n {
            if !dense[(row, col)].is_finite() {
                return Err(ModalError::NonFinite { matrix, row, col });
            }
            if col > row
                && (dense[(row, col)] - dense[(col, row)]).abs() > ROUNDING_TOLERANCE * largest
            {
                return Err(ModalError::NotSymmetric { matrix, row, col });
            }
        }
    }
    Ok(dense)
}
