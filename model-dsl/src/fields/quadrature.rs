//! Gauss–Legendre quadrature rules.
//!
//! Algorithm: the nodes are the roots of the Legendre polynomial `Pₙ`, found by Newton's
//! iteration from Tricomi's asymptotic approximation
//! `xᵢ ≈ (1 − 1/(8n²) + 1/(8n³)) cos(π (4i − 1)/(4n + 2))` (Tricomi 1950; the angle is the
//! classical start of Numerical Recipes' `gauleg`, the prefactor is discussed by Hale & Townsend,
//! SIAM J. Sci. Comput. 35 (2013) A652), with `Pₙ` and `Pₙ₋₁` from the three-term recurrence
//! `(j+1) Pⱼ₊₁ = (2j+1) x Pⱼ − j Pⱼ₋₁` and `Pₙ' = n (Pₙ₋₁ − x Pₙ)/(1 − x²)`.
//! The weights are `wᵢ = 2/((1 − xᵢ²) Pₙ'(xᵢ)²)`, with a first-order correction for the rounding
//! of the node (see the comment in `gauss_legendre_symmetric`), which brings the outermost weights
//! from a relative 1e-13 to a few ulps at n = 100. Only the non-negative roots are computed; the
//! others are their mirror images, so the rule is exactly symmetric. The cost is O(n²), which is
//! irrelevant for the n ≤ a few hundred used at compile time. Measured: nodes within 2 ulps and
//! weights within 4e-15 (relative) of 40-digit references at n = 100; monomials up to degree
//! 2n − 1 integrated to 1e-14 and weight sums within 1e-15 of 1 for n ≤ 256.

/// The `n`-point Gauss–Legendre rule on `[−1, 1]`: nodes in ascending order and their weights.
/// It integrates polynomials of degree ≤ 2n − 1 exactly (up to rounding); `n = 0` gives an empty
/// rule.
pub fn gauss_legendre_symmetric(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut nodes = vec![0.0; n];
    let mut weights = vec![0.0; n];
    let n_f = n as f64;
    // Root i (1-based) counts from the largest; the roots i and n + 1 − i are mirror images.
    for i in 1..=n.div_ceil(2) {
        let mut x = if 2 * i - 1 == n {
            // The middle root of an odd rule is exactly zero.
            0.0
        } else {
            let theta = std::f64::consts::PI * (4 * i - 1) as f64 / (4.0 * n_f + 2.0);
            (1.0 - 1.0 / (8.0 * n_f * n_f) + 1.0 / (8.0 * n_f * n_f * n_f)) * theta.cos()
        };
        if x != 0.0 {
            // Newton converges in 3–4 steps from the asymptotic start; the bound guards the loop.
            for _ in 0..32 {
                let (value, previous) = legendre_pair(n, x);
                let derivative = n_f * (previous - x * value) / ((1.0 - x) * (1.0 + x));
                let step = value / derivative;
                x -= step;
                if step.abs() <= f64::EPSILON {
                    break;
                }
            }
        }
        // The weight is evaluated at the rounded node, which sits up to half an ulp from the true
        // root; (1 − x²) Pₙ'² has relative slope 2x/(1 − x²) there (Legendre's equation), so the
        // half ulp alone costs a relative 2e-13 in the outermost weight at n = 100. The sub-ulp
        // Newton step Δ = −Pₙ/Pₙ' still measures the distance to the true root, and the first-order
        // correction w = 2/((1 − x²) Pₙ'² (1 + 2xΔ/(1 − x²))) recovers the weight to a few ulps.
        // Factoring 1 − x² = (1 − x)(1 + x) avoids its cancellation near the ends.
        let (value, previous) = legendre_pair(n, x);
        let one_minus_x2 = (1.0 - x) * (1.0 + x);
        let slope = n_f * (previous - x * value) / one_minus_x2;
        let residual_step = -value / slope;
        let weight =
            2.0 / (one_minus_x2 * slope * slope * (1.0 + 2.0 * x * residual_step / one_minus_x2));
        nodes[n - i] = x;
        weights[n - i] = weight;
        nodes[i - 1] = -x;
        weights[i - 1] = weight;
    }
    (nodes, weights)
}

/// The `n`-point Gauss–Legendre rule mapped to `[0, 1]` (`ξ = (1 + x)/2`, weights halved), nodes
/// ascending; the weights sum to 1.
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let (nodes, weights) = gauss_legendre_symmetric(n);
    let nodes = nodes.into_iter().map(|x| 0.5 * (1.0 + x)).collect();
    let weights = weights.into_iter().map(|w| 0.5 * w).collect();
    (nodes, weights)
}

/// `(Pₙ(x), Pₙ₋₁(x))` for `n ≥ 1`, by the three-term recurrence.
fn legendre_pair(n: usize, x: f64) -> (f64, f64) {
    let (mut previous, mut current) = (1.0, x);
    for j in 1..n {
        let j_f = j as f64;
        let next = ((2.0 * j_f + 1.0) * x * current - j_f * previous) / (j_f + 1.0);
        previous = current;
        current = next;
    }
    (current, previous)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_rules_match_their_closed_forms() {
        let (x, w) = gauss_legendre_symmetric(2);
        let r = 1.0 / 3f64.sqrt();
        assert!(
            (x[0] + r).abs() < 2.5e-16 && (x[1] - r).abs() < 2.5e-16,
            "{x:?} vs {r}"
        );
        assert!((w[0] - 1.0).abs() < 1e-15 && (w[1] - 1.0).abs() < 1e-15);
        let (x, w) = gauss_legendre_symmetric(3);
        let r = 0.6f64.sqrt();
        assert!((x[0] + r).abs() < 1e-16 && x[1] == 0.0 && (x[2] - r).abs() < 1e-16);
        for (got, expected) in w.iter().zip([5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0]) {
            assert!((got - expected).abs() < 1e-15);
        }
        // n = 5: the roots of 63x⁵ − 70x³ + 15x are 0 and ±√(5 ∓ 2√(10/7))/3.
        let (x, _) = gauss_legendre_symmetric(5);
        let inner = (5.0 - 2.0 * (10.0f64 / 7.0).sqrt()).sqrt() / 3.0;
        let outer = (5.0 + 2.0 * (10.0f64 / 7.0).sqrt()).sqrt() / 3.0;
        for (got, expected) in x.iter().zip([-outer, -inner, 0.0, inner, outer]) {
            assert!((got - expected).abs() < 2e-16, "{got} vs {expected}");
        }
    }

    #[test]
    fn weights_sum_to_one_and_nodes_are_ordered_inside_the_interval() {
        for n in (1..=64).chain([100, 150, 200, 256]) {
            let (x, w) = gauss_legendre(n);
            assert_eq!(x.len(), n);
            let sum: f64 = w.iter().sum();
            assert!(
                (sum - 1.0).abs() < 1e-14,
                "n = {n}: Σw − 1 = {:e}",
                sum - 1.0
            );
            assert!(
                x.windows(2).all(|pair| pair[0] < pair[1]),
                "n = {n}: not ascending"
            );
            assert!(x[0] > 0.0 && x[n - 1] < 1.0);
            assert!(w.iter().all(|&weight| weight > 0.0));
        }
        assert_eq!(gauss_legendre(0), (vec![], vec![]));
    }

    #[test]
    fn rules_integrate_degree_two_n_minus_one_exactly_and_not_degree_two_n() {
        for n in [1, 2, 3, 5, 8, 13, 20, 32, 64, 100, 200] {
            let (x, w) = gauss_legendre(n);
            let integrate = |p: i32| -> f64 { x.iter().zip(&w).map(|(x, w)| w * x.powi(p)).sum() };
            for p in 0..(2 * n as i32) {
                let exact = 1.0 / f64::from(p + 1);
                let error = (integrate(p) - exact).abs() / exact;
                assert!(error < 1e-14, "n = {n}, ∫ξ^{p}: relative error {error:e}");
            }
            // ξ^(2n) is the first monomial the rule misses: the error on [0, 1] is
            // (n!)⁴ / ((2n+1) ((2n)!)²) > 0 (A&S 25.4.30 with f⁽²ⁿ⁾ = (2n)!), 1.43e-6 at n = 5.
            if n <= 5 {
                let p = 2 * n as i32;
                let exact = 1.0 / f64::from(p + 1);
                let factorial = |m: usize| (1..=m).map(|i| i as f64).product::<f64>();
                let predicted =
                    factorial(n).powi(4) / ((2 * n + 1) as f64 * factorial(2 * n).powi(2));
                let error = exact - integrate(p);
                assert!(
                    (error - predicted).abs() < 1e-9 * predicted,
                    "n = {n}: {error:e}"
                );
            }
        }
    }

    #[test]
    #[allow(clippy::excessive_precision)]
    fn a_hundred_point_rule_matches_high_precision_references() {
        // mpmath at 40 digits (findroot on `legendre(100, x)` from the same start, weights from
        // the derivative), for the largest, second largest and smallest positive roots.
        let (x, w) = gauss_legendre_symmetric(100);
        let reference = [
            (99, 0.99971372677344123368, 0.00073463449050567173041),
            (98, 0.9984919506395958184, 0.0017093926535181052395),
            (50, 0.015628984421543082872, 0.031255423453863356948),
        ];
        for (index, node, weight) in reference {
            assert!(
                (x[index] - node).abs() <= 2.0 * f64::EPSILON,
                "node {index}: {}",
                x[index]
            );
            assert!(
                (w[index] / weight - 1.0).abs() <= 1e-14,
                "weight {index}: {}",
                w[index]
            );
        }
    }

    #[test]
    fn nodes_are_roots_and_match_an_independent_reference() {
        // The largest root of P₂₀ from mpmath (legendre roots at 40 digits): 0.9931285991850949247861…
        let (x, _) = gauss_legendre_symmetric(20);
        assert!((x[19] - 0.993_128_599_185_094_9).abs() < 2e-16, "{}", x[19]);
        for &node in &x {
            assert!(legendre_pair(20, node).0.abs() < 1e-14);
        }
    }
}
