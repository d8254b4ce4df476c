//! The orthonormal admissible polynomial basis
//! `φₖ(ξ) = √(2k + 3) · ξ² · P_{k−1}^{(0,4)}(2ξ − 1)`, k = 1, 2, …
//!
//! It spans the same functions as the monomials ξ², ξ³, …, ξ^(N+1) of the `polynomial` basis
//! (so an assumed-modes model gives the same Ritz approximation with either), but it is
//! well-conditioned for any number of modes: the Jacobi polynomials `P_n^{(0,4)}` are orthogonal
//! on [−1, 1] with the weight `(1 + x)⁴`, so with `x = 2ξ − 1` the functions `ξ² P_n^{(0,4)}` are
//! orthogonal on [0, 1] without weight, and `∫₀¹ ξ⁴ P_n^{(0,4)}(2ξ − 1)² dξ = 1/(2n + 5)`
//! (the norm `h_n = 2^{α+β+1}/(2n+α+β+1) · Γ(n+α+1)Γ(n+β+1)/(Γ(n+α+β+1) n!)`, Abramowitz &
//! Stegun 22.2.1, is 32/(2n + 5) for α = 0, β = 4), which the factor √(2k + 3) normalises:
//! `∫₀¹ φₖ φⱼ dξ = δₖⱼ`. The factor ξ² gives the geometric conditions of a clamp at ξ = 0,
//! φ(0) = φ'(0) = 0, as the monomials do.
//!
//! Evaluation is by the three-term recurrence (A&S 22.7.1), never through monomial
//! coefficients (which would bring back the cancellation this basis exists to avoid), with the
//! derivatives from `d/dx P_n^{(α,β)} = (n + α + β + 1)/2 · P_{n−1}^{(α+1,β+1)}` (A&S 22.8.1) and
//! the product rule for the factor ξ². Integrals of products are polynomials of known degree and
//! are computed by one Gauss–Legendre rule that integrates that degree exactly (see
//! `integrals`).

/// `P_n^{(α,β)}(x)` by the three-term recurrence.
fn jacobi(n: usize, alpha: f64, beta: f64, x: f64) -> f64 {
    if n == 0 {
        return 1.0;
    }
    let (a, b) = (alpha, beta);
    let mut previous = 1.0;
    let mut current = (a + 1.0) + (a + b + 2.0) * (x - 1.0) / 2.0;
    for m in 2..=n {
        let m_f = m as f64;
        let s = 2.0 * m_f + a + b;
        let c1 = 2.0 * m_f * (m_f + a + b) * (s - 2.0);
        let c2 = (s - 1.0) * (s * (s - 2.0) * x + a * a - b * b);
        let c3 = 2.0 * (m_f + a - 1.0) * (m_f + b - 1.0) * s;
        let next = (c2 * current - c3 * previous) / c1;
        previous = current;
        current = next;
    }
    current
}

/// The `m`-th ξ-derivative of `P_n^{(0,4)}(2ξ − 1)`: `Π_{i<m} (n + 5 + i) · P_{n−m}^{(m, 4+m)}`,
/// zero when m > n.
fn shifted_derivative(n: usize, m: u32, xi: f64) -> f64 {
    let m_usize = m as usize;
    if m_usize > n {
        return 0.0;
    }
    let factor: f64 = (0..m_usize).map(|i| (n + 5 + i) as f64).product();
    let m_f = f64::from(m);
    factor * jacobi(n - m_usize, m_f, 4.0 + m_f, 2.0 * xi - 1.0)
}

/// `dᵈφₖ/dξᵈ` at `xi` (k ≥ 1): `√(2k+3) [ξ² J⁽ᵈ⁾ + 2d ξ J⁽ᵈ⁻¹⁾ + d(d−1) J⁽ᵈ⁻²⁾]` with
/// `J = P_{k−1}^{(0,4)}(2ξ − 1)`.
pub(crate) fn derivative(k: usize, deriv: u32, xi: f64) -> f64 {
    assert!(k >= 1, "modes are numbered from 1, got k = 0");
    let n = k - 1;
    let d = f64::from(deriv);
    let mut value = xi * xi * shifted_derivative(n, deriv, xi);
    if deriv >= 1 {
        value += 2.0 * d * xi * shifted_derivative(n, deriv - 1, xi);
    }
    if deriv >= 2 {
        value += d * (d - 1.0) * shifted_derivative(n, deriv - 2, xi);
    }
    ((2 * k + 3) as f64).sqrt() * value
}

/// The polynomial degree of `φₖ⁽ᵈ⁾` (k + 1 − d, or `None` when it vanishes identically).
pub(crate) fn degree(k: usize, deriv: u32) -> Option<usize> {
    (k + 1).checked_sub(deriv as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_modes_are_the_closed_forms() {
        // P₁^{(0,4)}(x) = 1 + 3(x − 1), so φ₂ = √7 ξ² (6ξ − 5).
        for xi in [0.0, 0.1, 0.37, 0.5, 0.9, 1.0] {
            let phi1 = 5f64.sqrt() * xi * xi;
            let phi2 = 7f64.sqrt() * xi * xi * (6.0 * xi - 5.0);
            assert!((derivative(1, 0, xi) - phi1).abs() < 1e-14, "{xi}");
            assert!((derivative(2, 0, xi) - phi2).abs() < 1e-14, "{xi}");
            let dphi2 = 7f64.sqrt() * (18.0 * xi * xi - 10.0 * xi);
            assert!((derivative(2, 1, xi) - dphi2).abs() < 1e-13, "{xi}");
            let ddphi2 = 7f64.sqrt() * (36.0 * xi - 10.0);
            assert!((derivative(2, 2, xi) - ddphi2).abs() < 1e-13, "{xi}");
            assert!((derivative(2, 3, xi) - 7f64.sqrt() * 36.0).abs() < 1e-12);
            assert_eq!(derivative(2, 4, xi), 0.0);
        }
    }

    #[test]
    fn the_clamp_conditions_hold_and_derivatives_match_differences() {
        for k in 1..=20 {
            assert_eq!(derivative(k, 0, 0.0), 0.0);
            assert_eq!(derivative(k, 1, 0.0), 0.0);
            // Central differences of each derivative against the next one.
            for d in 0..4 {
                for xi in [0.2, 0.55, 0.8] {
                    let h = 1e-5;
                    let difference =
                        (derivative(k, d, xi + h) - derivative(k, d, xi - h)) / (2.0 * h);
                    let exact = derivative(k, d + 1, xi);
                    let scale = (2.0 * (k + 4) as f64).powi(d as i32 + 1);
                    assert!(
                        (difference - exact).abs() <= 1e-6 * scale,
                        "k = {k}, d = {d}, ξ = {xi}: {difference} vs {exact}"
                    );
                }
            }
        }
    }

    #[test]
    fn degrees_follow_the_derivative() {
        assert_eq!(degree(1, 0), Some(2));
        assert_eq!(degree(3, 2), Some(2));
        assert_eq!(degree(1, 3), None);
    }
}
