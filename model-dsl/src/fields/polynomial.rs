//! The admissible monomial basis `φₖ(ξ) = ξ^(k+1)`: values, derivatives and exact integrals.
//!
//! Everything here is closed form: `φₖ⁽ᵈ⁾ = (k+1)ᵈ̲ ξ^(k+1−d)` with the falling factorial
//! `nᵈ̲ = n (n−1) ⋯ (n−d+1)` (zero when d > n), and the integral of a product of such terms times
//! `ξᵐ` is the product of the coefficients over `(total exponent + 1)`.

use crate::rational::Rational;

/// The exponent and the integer coefficient of `φₖ⁽ᵈ⁾`, or `None` when the derivative vanishes
/// identically (d > k + 1).
fn monomial(k: usize, deriv: u32) -> Option<(u64, u128)> {
    assert!(k >= 1, "polynomial modes are numbered from 1, got k = 0");
    let power = k as u64 + 1;
    let deriv = u64::from(deriv);
    if deriv > power {
        return None;
    }
    let coefficient = (0..deriv).fold(1u128, |acc, i| acc * u128::from(power - i));
    Some((power - deriv, coefficient))
}

/// `dᵈ/dξᵈ ξ^(k+1)` at `xi`.
pub(crate) fn derivative(k: usize, deriv: u32, xi: f64) -> f64 {
    match monomial(k, deriv) {
        None => 0.0,
        Some((power, coefficient)) => coefficient as f64 * int_power(xi, power),
    }
}

/// `x^n` by repeated squaring (exact for the small integer `n` used here, and no `i32` cast).
fn int_power(x: f64, n: u64) -> f64 {
    let (mut base, mut n, mut acc) = (x, n, 1.0);
    while n > 0 {
        if n & 1 == 1 {
            acc *= base;
        }
        base *= base;
        n >>= 1;
    }
    acc
}

/// The product of the factors' coefficients and `total exponent + 1`, i.e. the unreduced
/// fraction `∫₀¹ ξᵐ Π φ_{kᵢ}^{(dᵢ)} dξ = numerator / denominator`; `Ok(None)` when a factor
/// vanishes identically, `Err(())` on `u128` overflow.
fn unreduced(factors: &[(usize, u32)], xi_power: u32) -> Result<Option<(u128, u128)>, ()> {
    let mut numerator: u128 = 1;
    let mut exponent = u128::from(xi_power);
    for &(k, deriv) in factors {
        let Some((power, coefficient)) = monomial(k, deriv) else {
            return Ok(None);
        };
        numerator = numerator.checked_mul(coefficient).ok_or(())?;
        exponent += u128::from(power);
    }
    Ok(Some((numerator, exponent + 1)))
}

/// `∫₀¹ ξᵐ Π φ_{kᵢ}^{(dᵢ)} dξ` exactly, `None` if the reduced fraction does not fit in `i64`.
pub(crate) fn integral_exact(factors: &[(usize, u32)], xi_power: u32) -> Option<Rational> {
    match unreduced(factors, xi_power).ok()? {
        None => Some(Rational::ZERO),
        Some((numerator, denominator)) => Rational::from_u128(numerator, denominator),
    }
}

/// The same integral in floating point, for products too large for the exact form.
///
/// When the unreduced numerator is below 2⁵³ both it and the denominator are exact in `f64`, and
/// the one division is correctly rounded, so the result is bit-identical to
/// `num as f64 / den as f64` of the reduced exact fraction.
pub(crate) fn integral(factors: &[(usize, u32)], xi_power: u32) -> f64 {
    match unreduced(factors, xi_power) {
        Ok(None) => 0.0,
        Ok(Some((numerator, denominator))) => numerator as f64 / denominator as f64,
        Err(()) => {
            // Only reachable for absurd products (each coefficient is below (k+1)⁴); the
            // floating-point product then has a relative error of a few ulps.
            let mut value = 1.0;
            let mut exponent = f64::from(xi_power);
            for &(k, deriv) in factors {
                let Some((power, coefficient)) = monomial(k, deriv) else {
                    return 0.0;
                };
                value *= coefficient as f64;
                exponent += power as f64;
            }
            value / (exponent + 1.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_are_the_falling_factorial_monomials() {
        // φ₂ = ξ³: 3ξ², 6ξ, 6, 0.
        let xi: f64 = 0.7;
        assert_eq!(derivative(2, 0, xi), xi * xi * xi);
        assert_eq!(derivative(2, 1, xi), 3.0 * xi * xi);
        assert_eq!(derivative(2, 2, xi), 6.0 * xi);
        assert_eq!(derivative(2, 3, xi), 6.0);
        assert_eq!(derivative(2, 4, xi), 0.0);
        // φ₁ = ξ² is clamped at 0.
        assert_eq!(derivative(1, 0, 0.0), 0.0);
        assert_eq!(derivative(1, 1, 0.0), 0.0);
    }

    #[test]
    fn overflowing_products_are_none_exactly_and_finite_in_floating_point() {
        // (201·200·199·198)⁴ ≈ 6.3e36 fits in u128 but not, reduced, in i64.
        let factors = [(200, 4); 4];
        assert_eq!(integral_exact(&factors, 0), None);
        let expected = (201.0f64 * 200.0 * 199.0 * 198.0).powi(4) / (4.0 * 197.0 + 1.0);
        let got = integral(&factors, 0);
        assert!((got - expected).abs() <= 4.0 * f64::EPSILON * expected);
    }
}
