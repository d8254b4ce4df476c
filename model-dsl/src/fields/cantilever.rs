//! The clamped–free Euler–Bernoulli eigenfunctions: eigenvalues `βₖ`, the coefficients `σₖ`, and
//! a numerically stable evaluation of `φₖ` and all its derivatives.
//!
//! This module knows only the closed forms; integration lives in `integrals`.
//!
//! # The stable form
//! With `z = βξ`, the derivatives of `φ(ξ) = cosh z − cos z − σ (sinh z − sin z)` are
//!
//! ```text
//! φ    /β⁰ = (cosh z − σ sinh z) + (−cos z + σ sin z)
//! φ'   /β¹ = (sinh z − σ cosh z) + ( sin z + σ cos z)
//! φ''  /β² = (cosh z − σ sinh z) + ( cos z − σ sin z)
//! φ''' /β³ = (sinh z − σ cosh z) + (−sin z − σ cos z)
//! φ''''/β⁴ = φ                                           (period 2 in the hyperbolic part,
//!                                                         period 4 in the trigonometric one)
//! ```
//!
//! For large `k` the hyperbolic parts are differences of two numbers of size `e^β/2` (≈ 1e86 at
//! k = 64) whose difference is of order 1, so the naive form loses everything. Writing them as
//!
//! ```text
//! cosh z − σ sinh z = ½ [(1 − σ) e^z + (1 + σ) e^(−z)]
//! sinh z − σ cosh z = ½ [(1 − σ) e^z − (1 + σ) e^(−z)]
//! ```
//!
//! only helps if `1 − σ` (≈ ±2e^(−β)) is computed without cancellation and `(1 − σ) e^z` without
//! overflow. Multiplying numerator and denominator of `σ` by `2e^(−β)` gives, with `ε = e^(−β)`,
//!
//! ```text
//! σ           = (1 + ε² + 2ε cos β) / D,      D = 1 − ε² + 2ε sin β   (= 2ε (sinh β + sin β))
//! 1 − σ       = 2ε (sin β − cos β − ε) / D
//! ω := (1 − σ) e^β = 2 (sin β − cos β − ε) / D                          (of order 1)
//! (1 − σ) e^z = ω e^(−β (1 − ξ))
//! ```
//!
//! Every term is now of order one or smaller and no exponential ever exceeds 1, for any `k`.
//! The one remaining cancellation, near ξ = 0 where `φ = O((βξ)²)` is a difference of order-one
//! terms, costs absolute accuracy of a few ulps of the natural scale `β^d`, which is all the
//! integrals need.

use std::f64::consts::PI;

/// The `k`-th positive root of `cos β cosh β = −1` (the clamped–free frequency equation).
///
/// Algorithm: safeguarded Newton iteration on `g(β) = cos β + sech β`, which has the same roots
/// (cosh β > 0) but, unlike `cos β cosh β + 1`, stays bounded with `|g'| ≈ |sin β| ≈ 1` at the roots,
/// so the iteration is well conditioned for every `k`. The root lies in `((k−1)π, kπ)`, where `g`
/// changes sign (|sech| < 1 there for k ≥ 2; g(0) = 2 for k = 1). Newton starts from the asymptotic
/// value `(2k−1)π/2`, and a step leaving the current bracket is replaced by bisection. The result
/// is accurate to about one ulp of `β` (the argument reduction of `cos` is exact).
///
/// # Panics
/// If `k == 0`: modes are numbered from 1.
pub fn cantilever_beta(k: usize) -> f64 {
    assert!(k >= 1, "cantilever modes are numbered from 1, got k = 0");
    let g = |beta: f64| beta.cos() + sech(beta);
    let k_f = k as f64;
    let (mut lo, mut hi) = ((k_f - 1.0) * PI, k_f * PI);
    let lo_is_positive = g(lo) > 0.0;
    let mut beta = (k_f - 0.5) * PI;
    // Newton needs a handful of steps for k = 1 and one or two for large k, where the start is
    // already within a few ulps of the root; the bound only guards the loop.
    for _ in 0..64 {
        let value = g(beta);
        if value == 0.0 {
            break;
        }
        if (value > 0.0) == lo_is_positive {
            lo = beta;
        } else {
            hi = beta;
        }
        let slope = -beta.sin() - sech(beta) * beta.tanh();
        let mut next = beta - value / slope;
        // The current iterate is an end of the bracket, and a converged step may round back onto
        // it, so the ends themselves are acceptable.
        if !(lo..=hi).contains(&next) {
            next = 0.5 * (lo + hi);
        }
        let step = (next - beta).abs();
        beta = next;
        if step <= 2.0 * f64::EPSILON * beta {
            break;
        }
    }
    beta
}

/// `σₖ = (cosh βₖ + cos βₖ)/(sinh βₖ + sin βₖ)`, evaluated in the scaled, overflow-free form of
/// the module doc (σₖ → 1 as k grows; |1 − σₖ| ≈ 2e^(−βₖ)).
///
/// # Panics
/// If `k == 0`.
pub fn cantilever_sigma(k: usize) -> f64 {
    CantileverMode::new(k).sigma
}

/// `sech x = 2e^(−|x|)/(1 + e^(−2|x|))`, which never overflows.
fn sech(x: f64) -> f64 {
    let e = (-x.abs()).exp();
    2.0 * e / (1.0 + e * e)
}

/// One cantilever mode with its constants precomputed, for evaluating it at many points.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CantileverMode {
    pub(crate) beta: f64,
    sigma: f64,
    /// `(1 − σ) e^β`, of order one (see the module doc).
    omega: f64,
}

impl CantileverMode {
    pub(crate) fn new(k: usize) -> CantileverMode {
        let beta = cantilever_beta(k);
        let eps = (-beta).exp();
        let (sin_b, cos_b) = beta.sin_cos();
        let denominator = 1.0 - eps * eps + 2.0 * eps * sin_b;
        let sigma = (1.0 + eps * eps + 2.0 * eps * cos_b) / denominator;
        let omega = 2.0 * (sin_b - cos_b - eps) / denominator;
        CantileverMode { beta, sigma, omega }
    }

    /// `dᵈφ/dξᵈ` at `xi`, by the stable form of the module doc.
    pub(crate) fn derivative(&self, deriv: u32, xi: f64) -> f64 {
        let CantileverMode { beta, sigma, omega } = *self;
        let z = beta * xi;
        let growing = omega * (-beta * (1.0 - xi)).exp();
        let decaying = (1.0 + sigma) * (-z).exp();
        let hyperbolic = if deriv.is_multiple_of(2) {
            0.5 * (growing + decaying)
        } else {
            0.5 * (growing - decaying)
        };
        let (sin_z, cos_z) = z.sin_cos();
        let trigonometric = match deriv % 4 {
            0 => -cos_z + sigma * sin_z,
            1 => sin_z + sigma * cos_z,
            2 => cos_z - sigma * sin_z,
            _ => -sin_z - sigma * cos_z,
        };
        beta_power(beta, deriv) * (hyperbolic + trigonometric)
    }
}

/// `β^d`, the natural scale of the d-th derivative (`‖φ⁽ᵈ⁾‖ = β^d` exactly for d = 0, 2, 4).
pub(crate) fn beta_power(beta: f64, deriv: u32) -> f64 {
    (0..deriv).fold(1.0, |acc, _| acc * beta)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// βₖ and σₖ from mpmath at 40 significant digits (`findroot(cos(x) + 1/cosh(x), (2k−1)π/2)`),
    /// rounded to 22 digits: an independent reference, kept as printed.
    #[allow(clippy::excessive_precision)]
    const REFERENCE: [(usize, f64, f64); 10] = [
        (1, 1.875104068711961166445, 0.7340955137589127558288),
        (2, 4.694091132974174576436, 1.018467318759219405033),
        (3, 7.854757438237612564861, 0.9992244965174282872164),
        (4, 10.99554073487546699067, 1.000033553251713398399),
        (5, 14.13716839104647058092, 0.9999985501086500851361),
        (6, 17.27875953208823633354, 1.000000062655628440864),
        (7, 20.42035225104125099442, 0.9999999972924050592569),
        (8, 23.56194490180644350152, 1.000000000117005786956),
        (32, 98.96016858807848701157, 1.0),
        (64, 199.4911335029518706424, 1.0),
    ];

    #[test]
    fn first_eigenvalues_match_the_printed_digits() {
        // The ten decimals printed in the FRMS reference model.
        for (k, printed) in [(1, 1.8751040687), (2, 4.6940911330), (3, 7.8547574382)] {
            assert!(
                (cantilever_beta(k) - printed).abs() < 0.5e-10,
                "β_{k} = {}",
                cantilever_beta(k)
            );
        }
    }

    #[test]
    fn eigenvalues_and_sigmas_match_high_precision_references() {
        for (k, beta, sigma) in REFERENCE {
            let got = cantilever_beta(k);
            assert!(
                (got - beta).abs() <= f64::EPSILON * beta,
                "β_{k}: {got} vs {beta}"
            );
            let got = cantilever_sigma(k);
            assert!(
                (got - sigma).abs() <= 4.0 * f64::EPSILON,
                "σ_{k}: {got} vs {sigma}"
            );
        }
    }

    #[test]
    fn eigenvalues_approach_the_asymptotic_formula() {
        // From cos(β₀ + δ) = (−1)ᵏ sin δ = −sech β with β₀ = (2k−1)π/2:
        // δ = (−1)^(k+1) 2e^(−β₀) (1 + O(e^(−β₀))).
        for k in 3..=80 {
            let beta0 = (2 * k - 1) as f64 * PI / 2.0;
            let delta = cantilever_beta(k) - beta0;
            let sign = if k % 2 == 1 { 1.0 } else { -1.0 };
            let predicted = sign * 2.0 * (-beta0).exp();
            let tolerance = 8.0 * (-2.0 * beta0).exp() + 2.0 * f64::EPSILON * beta0;
            assert!(
                (delta - predicted).abs() <= tolerance,
                "k = {k}: δ = {delta:e}"
            );
        }
    }

    #[test]
    fn clamped_and_free_end_conditions_hold() {
        for k in (1..=8).chain([16, 32, 64]) {
            let mode = CantileverMode::new(k);
            let beta = mode.beta;
            // Each value is compared with the natural scale βᵈ of its derivative.
            let relative = |d: u32, xi: f64| mode.derivative(d, xi) / beta_power(beta, d);
            assert!(relative(0, 0.0).abs() < 1e-14, "φ_{k}(0)");
            assert!(relative(1, 0.0).abs() < 1e-14, "φ_{k}'(0)");
            assert!(relative(2, 1.0).abs() < 1e-14, "φ_{k}''(1)");
            // φ'''(1)/β³ = −2(1 + cos β cosh β)/(sinh β + sin β) ≈ −2 g(β) also carries the
            // rounding of β (about ulp(β) ≈ 3e-14 at k = 64).
            assert!(
                relative(3, 1.0).abs() < 5e-14,
                "φ_{k}'''(1)/β³ = {:e}",
                relative(3, 1.0)
            );
            // The tip value of the normalised mode is 2(−1)^(k+1).
            let tip = if k % 2 == 1 { 2.0 } else { -2.0 };
            assert!((mode.derivative(0, 1.0) - tip).abs() < 1e-13, "φ_{k}(1)");
        }
    }

    #[test]
    fn stable_form_agrees_with_the_naive_closed_form_where_that_is_accurate() {
        // For small β the textbook form loses little (about ulp(cosh β) ≈ 3e-13 at k = 3), so it
        // is an independent check of the rearrangement, including the derivative cycle.
        for k in 1..=3 {
            let beta = cantilever_beta(k);
            let sigma = (beta.cosh() + beta.cos()) / (beta.sinh() + beta.sin());
            let mode = CantileverMode::new(k);
            for i in 0..=10 {
                let xi = i as f64 / 10.0;
                let z = beta * xi;
                let naive = [
                    z.cosh() - z.cos() - sigma * (z.sinh() - z.sin()),
                    z.sinh() + z.sin() - sigma * (z.cosh() - z.cos()),
                    z.cosh() + z.cos() - sigma * (z.sinh() + z.sin()),
                    z.sinh() - z.sin() - sigma * (z.cosh() + z.cos()),
                    z.cosh() - z.cos() - sigma * (z.sinh() - z.sin()),
                    z.sinh() + z.sin() - sigma * (z.cosh() - z.cos()),
                ];
                for (d, expected) in naive.into_iter().enumerate() {
                    let d = d as u32;
                    let got = mode.derivative(d, xi) / beta_power(beta, d);
                    assert!((got - expected).abs() < 1e-12, "k = {k}, d = {d}, ξ = {xi}");
                }
            }
        }
    }

    #[test]
    fn high_modes_stay_bounded_and_finite() {
        // On [0, 1], |φ⁽ᵈ⁾|/βᵈ ≤ (1 + |σ|) + (|ω| + 1 + σ)/2 with σ ≈ 1 and |ω| ≈ 2|sin β − cos β| ≈ 2,
        // so about 4; the naive form would give inf − inf = NaN here.
        for k in [32, 64, 200] {
            let mode = CantileverMode::new(k);
            for i in 0..=1000 {
                let xi = i as f64 / 1000.0;
                for d in 0..=4 {
                    let scaled = mode.derivative(d, xi) / beta_power(mode.beta, d);
                    assert!(
                        scaled.is_finite() && scaled.abs() <= 4.0,
                        "k = {k}, ξ = {xi}"
                    );
                }
            }
        }
    }
}
