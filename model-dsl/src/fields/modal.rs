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
    frequencies_hz(omega_squared(mass, stiffness)?)
}

/// The generalised eigenvalues ω² of `K v = ω² M v`, ascending, as computed (a rigid-body
/// mode may be slightly negative): [`natural_frequencies_hz`] before [`frequencies_hz`].
pub fn omega_squared(mass: &[Vec<f64>], stiffness: &[Vec<f64>]) -> Result<Vec<f64>, ModalError> {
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
    Ok(omega_squared)
}

/// The frequencies `ω/2π` of ascending eigenvalues ω²: one within rounding below zero (relative
/// to the largest) is a rigid-body mode, 0; a clearly negative one is an error.
pub fn frequencies_hz(omega_squared: Vec<f64>) -> Result<Vec<f64>, ModalError> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fields::{Basis, basis_value, integral_of_product};

    /// The FRMS beam (`docs/frms-model.md`): L, b, h [m], E [Pa], ρ [kg/m³], tip mass [kg].
    const LENGTH: f64 = 0.4;
    const WIDTH: f64 = 0.045;
    const THICKNESS: f64 = 0.003;
    const YOUNG: f64 = 25.24e9;
    const DENSITY: f64 = 2030.0;
    const TIP_MASS: f64 = 1.0;

    fn beam_mass() -> f64 {
        DENSITY * WIDTH * THICKNESS * LENGTH
    }

    fn bending_stiffness() -> f64 {
        YOUNG * WIDTH * THICKNESS.powi(3) / 12.0
    }

    /// Assumed-mode matrices of the clamped beam with a tip mass, with `n` cantilever modes:
    /// `M_ij = ρAL ∫φᵢφⱼ + m_e φᵢ(1)φⱼ(1)`, `K_ij = (EI/L³) ∫φᵢ''φⱼ''`.
    fn tip_mass_beam(n: usize) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        let cantilever = Basis::Cantilever;
        let tip: Vec<f64> = (1..=n)
            .map(|k| basis_value(cantilever, k, 0, 1.0))
            .collect();
        let scale = bending_stiffness() / LENGTH.powi(3);
        let mass = (1..=n)
            .map(|i| {
                (1..=n)
                    .map(|j| {
                        beam_mass() * integral_of_product(cantilever, &[(i, 0), (j, 0)], 0)
                            + TIP_MASS * tip[i - 1] * tip[j - 1]
                    })
                    .collect()
            })
            .collect();
        let stiffness = (1..=n)
            .map(|i| {
                (1..=n)
                    .map(|j| scale * integral_of_product(cantilever, &[(i, 2), (j, 2)], 0))
                    .collect()
            })
            .collect();
        (mass, stiffness)
    }

    /// The exact natural frequencies of the same beam from its frequency equation
    /// `1 + cos λ cosh λ + (m_e/m_b) λ (cos λ sinh λ − sin λ cosh λ) = 0`, `ω = λ² √(EI/(m_b L³))`
    /// (Blevins, *Formulas for Natural Frequency and Mode Shape*, table 8-8), by bisection on a
    /// sign-change scan: an independent reference for the Rayleigh–Ritz values.
    fn exact_frequencies_hz(count: usize) -> Vec<f64> {
        let ratio = TIP_MASS / beam_mass();
        let equation = |l: f64| {
            1.0 + l.cos() * l.cosh() + ratio * l * (l.cos() * l.sinh() - l.sin() * l.cosh())
        };
        let mut roots = Vec::new();
        let step = 1e-3;
        let mut lo = step;
        while roots.len() < count {
            let hi = lo + step;
            if equation(lo).signum() != equation(hi).signum() {
                let (mut a, mut b) = (lo, hi);
                for _ in 0..200 {
                    let mid = 0.5 * (a + b);
                    if equation(mid).signum() == equation(a).signum() {
                        a = mid;
                    } else {
                        b = mid;
                    }
                }
                roots.push(0.5 * (a + b));
            }
            lo = hi;
        }
        let omega_scale = (bending_stiffness() / (beam_mass() * LENGTH.powi(3))).sqrt();
        roots
            .into_iter()
            .map(|l| l * l * omega_scale / std::f64::consts::TAU)
            .collect()
    }

    /// `value` rounds to `printed` at the number of decimals `printed` is given with.
    fn rounds_to(value: f64, printed: f64, decimals: i32) -> bool {
        (value - printed).abs() <= 0.5 * 10f64.powi(-decimals)
    }

    #[test]
    fn tip_mass_beam_with_three_modes_gives_the_reference_values() {
        let (mass, stiffness) = tip_mass_beam(3);
        let f = natural_frequencies_hz(&mass, &stiffness).expect("a valid beam model");
        assert!(rounds_to(f[0], 1.7210, 4), "{f:?}");
        assert!(rounds_to(f[1], 47.471, 3), "{f:?}");
        assert!(rounds_to(f[2], 156.02, 2), "{f:?}");
    }

    #[test]
    fn exact_reference_matches_the_printed_values() {
        let exact = exact_frequencies_hz(3);
        assert!(rounds_to(exact[0], 1.7198, 4), "{exact:?}");
        assert!(rounds_to(exact[1], 47.144, 3), "{exact:?}");
        assert!(rounds_to(exact[2], 152.10, 2), "{exact:?}");
    }

    #[test]
    fn more_modes_converge_to_the_exact_frequencies_from_above() {
        let exact = exact_frequencies_hz(3);
        let mut previous = vec![f64::INFINITY; 3];
        for n in 3..=12 {
            let (mass, stiffness) = tip_mass_beam(n);
            let f = natural_frequencies_hz(&mass, &stiffness).expect("a valid beam model");
            for i in 0..3 {
                // Rayleigh–Ritz: upper bounds, non-increasing as the subspace grows.
                assert!(f[i] >= exact[i] * (1.0 - 1e-12), "n = {n}, mode {i}: {f:?}");
                assert!(
                    f[i] <= previous[i] * (1.0 + 1e-12),
                    "n = {n}, mode {i}: {f:?}"
                );
            }
            previous = f;
        }
        let relative: Vec<f64> = (0..3).map(|i| previous[i] / exact[i] - 1.0).collect();
        // Observed at N = 12: 1.13e-5, 1.12e-4, 3.90e-4. The convergence is slow because the
        // cantilever modes have zero shear at the tip, which the tip mass's inertia force makes
        // non-zero; the bounds keep a margin of about 3.
        for (error, bound) in relative.iter().zip([3e-5, 3e-4, 1e-3]) {
            assert!(*error < bound, "{relative:?}");
        }
    }

    #[test]
    fn two_degree_of_freedom_chain_has_its_closed_form_frequencies() {
        // m q'' + k [[2, −1], [−1, 2]] q = 0 with a non-diagonal mass to exercise the reduction:
        // M = [[2, 1], [1, 2]] and K = [[3, 0], [0, 1]] give det(K − λM) = 3λ² − 8λ + 3 = 0.
        let mass = vec![vec![2.0, 1.0], vec![1.0, 2.0]];
        let stiffness = vec![vec![3.0, 0.0], vec![0.0, 1.0]];
        let f = natural_frequencies_hz(&mass, &stiffness).expect("valid");
        let lambda = [(4.0 - 7f64.sqrt()) / 3.0, (4.0 + 7f64.sqrt()) / 3.0];
        for (got, l) in f.iter().zip(lambda) {
            let expected = l.sqrt() / std::f64::consts::TAU;
            assert!((got - expected).abs() < 1e-14 * expected, "{f:?}");
        }
        // A free body (rigid-body mode) gives an exact 0 Hz, not NaN.
        let f = natural_frequencies_hz(
            &[vec![1.0, 0.0], vec![0.0, 1.0]],
            &[vec![1.0, -1.0], vec![-1.0, 1.0]],
        )
        .expect("valid");
        assert_eq!(f[0], 0.0);
        assert!((f[1] - 2f64.sqrt() / std::f64::consts::TAU).abs() < 1e-15);
        assert_eq!(natural_frequencies_hz(&[], &[]), Ok(vec![]));
    }

    #[test]
    fn invalid_pairs_are_rejected_with_their_reason() {
        let identity = vec![vec![1.0, 0.0], vec![0.0, 1.0]];
        let error = |mass: &[Vec<f64>], stiffness: &[Vec<f64>]| {
            natural_frequencies_hz(mass, stiffness)
                .expect_err("invalid")
                .to_string()
        };
        assert_eq!(
            error(&identity, &[vec![1.0, 0.0]]),
            "the stiffness matrix has a row of length 1, expected 2"
        );
        assert_eq!(
            error(&[vec![1.0, 0.0], vec![0.0]], &identity),
            "the mass matrix has a row of length 1, expected 2"
        );
        assert_eq!(
            error(&[vec![1.0, 2.0], vec![2.0, 1.0]], &identity),
            "the mass matrix is not positive definite"
        );
        assert_eq!(
            error(&identity, &[vec![1.0, 0.5], vec![0.0, 1.0]]),
            "the stiffness matrix is not symmetric at (0, 1)"
        );
        assert_eq!(
            error(&identity, &[vec![1.0, 0.0], vec![0.0, f64::NAN]]),
            "the stiffness matrix has a non-finite entry at (1, 1)"
        );
        assert_eq!(
            error(&identity, &[vec![-1.0, 0.0], vec![0.0, 1.0]]),
            "the stiffness matrix is not positive semi-definite: ω² = -1e0 for mode 0"
        );
    }
}
