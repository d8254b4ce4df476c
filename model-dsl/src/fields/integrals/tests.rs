//! Integrals against closed forms and independent high-precision references.

use super::*;
use crate::fields::{cantilever_beta, cantilever_sigma, gauss_legendre};

fn cantilever(factors: &[(usize, u32)], xi_power: u32) -> f64 {
    integral_of_product(Basis::Cantilever, factors, xi_power)
}

/// The largest relative error of the closed-form relations for mode pairs among `modes`; each
/// error is measured against the natural scale of its integral (1 for ∫φφ, β⁴ for ∫φ''φ'', and
/// for the orthogonality relations the quadrature's own scale ∫|integrand|). Off-diagonal
/// orthogonality must also hold exactly after snapping (0.0).
fn worst_closed_form_error(modes: &[usize]) -> f64 {
    let mut worst: f64 = 0.0;
    let mut check = |got: f64, expected: f64, scale: f64| {
        worst = worst.max((got - expected).abs() / scale);
    };
    for &k in modes {
        let beta_k = cantilever_beta(k);
        let sigma_k = cantilever_sigma(k);
        for &j in modes {
            // Cross terms with one and two derivatives (the tables of Bishop & Johnson and of
            // Blevins; each checked against mpmath quadrature for several (k, j) before use).
            let (beta_j, sigma_j) = (cantilever_beta(j), cantilever_sigma(j));
            let sign = if (k + j) % 2 == 0 { 1.0 } else { -1.0 };
            let ratio2 = (beta_k / beta_j).powi(2);
            let (first, second) = if k == j {
                // ∫φφ' = φ(1)²/2 = 2 and ∫φφ'' = βσ(2 − βσ).
                (2.0, beta_j * sigma_j * (2.0 - beta_j * sigma_j))
            } else {
                (
                    4.0 / (ratio2 + sign),
                    4.0 * (beta_j * sigma_j - beta_k * sigma_k) / (sign - ratio2),
                )
            };
            check(cantilever(&[(k, 0), (j, 1)], 0), first, beta_j);
            check(cantilever(&[(k, 0), (j, 2)], 0), second, beta_j * beta_j);
            if k == j {
                let b4 = beta_k.powi(4);
                check(cantilever(&[(k, 0), (k, 0)], 0), 1.0, 1.0);
                check(cantilever(&[(k, 2), (k, 2)], 0), b4, b4);
                check(cantilever(&[(k, 0), (k, 4)], 0), b4, b4);
                // ∫φ'φ''' = [φ'φ'']₀¹ − ∫φ''² = −β⁴.
                check(cantilever(&[(k, 1), (k, 3)], 0), -b4, b4);
                // ∫φ'² = βσ(βσ + 2) (verified against mpmath quadrature for k = 1, 2, 3, 5, 8).
                let bs = beta_k * sigma_k;
                check(
                    cantilever(&[(k, 1), (k, 1)], 0),
                    bs * (bs + 2.0),
                    bs * (bs + 2.0),
                );
            } else {
                for (factors, what) in [
                    ([(k, 0), (j, 0)], "∫φₖφⱼ"),
                    ([(k, 2), (j, 2)], "∫φₖ''φⱼ''"),
                    ([(k, 0), (j, 4)], "∫φₖφⱼ''''"),
                    ([(k, 1), (j, 3)], "∫φₖ'φⱼ'''"),
                ] {
                    let quadrature = cantilever_integral(&factors, 0);
                    assert_eq!(
                        quadrature.value, 0.0,
                        "{what} for k = {k}, j = {j} not snapped"
                    );
                    // The snap hides rounding only: the raw value is far below the threshold.
                    check(quadrature.unsnapped, 0.0, quadrature.scale);
                }
            }
        }
        // ∫φ = −φ'''(0)/β⁴ = 2σ/β, and ∫ξφ = φ''(0)/β⁴ = 2/β² (integrate φ'''' = β⁴φ by parts).
        check(cantilever(&[(k, 0)], 0), 2.0 * sigma_k / beta_k, 1.0);
        check(cantilever(&[(k, 0)], 1), 2.0 / (beta_k * beta_k), 1.0);
    }
    worst
}

#[test]
fn cantilever_closed_forms_hold_for_the_first_eight_modes() {
    let modes: Vec<usize> = (1..=8).collect();
    let worst = worst_closed_form_error(&modes);
    assert!(worst < 1e-12, "worst relative error {worst:e}");
}

#[test]
fn cantilever_closed_forms_hold_for_high_modes() {
    // The same 1e-12 holds (observed worst: 4.4e-16 at k = 32 alone, 1.3e-15 at k = 64 alone,
    // 4.6e-15 for the pairs of 63 and 64; 8e-16 over k = 1..8), although at k = 64 the rule has
    // ~130 panels and cosh βξ reaches 1e86: the stable form loses nothing.
    let worst = worst_closed_form_error(&[1, 7, 32, 63, 64]);
    assert!(worst < 1e-12, "worst relative error {worst:e}");
}

/// One integral: the factors `(k, d)`, the power of ξ and the reference value.
type Case = (&'static [(usize, u32)], u32, f64);

#[test]
#[allow(clippy::excessive_precision)]
fn cantilever_products_match_high_precision_quadrature() {
    // References: mpmath `quad` at 40 digits of the naive closed form, panels at multiples of 1/8,
    // printed to 20 digits and kept as printed.
    let cases: [Case; 7] = [
        (&[(1, 0), (2, 1)], 0, -4.759_461_029_572_498_3),
        (&[(1, 0), (2, 0), (3, 0)], 0, -0.452_051_584_169_649_55),
        (
            &[(1, 0), (1, 0), (1, 0), (1, 0)],
            0,
            2.348_656_620_533_704_6,
        ),
        (&[(1, 1), (1, 1), (2, 2)], 1, -47.445_898_714_423_952),
        (&[(3, 0), (4, 0)], 2, -0.213_647_381_220_331_51),
        (&[(1, 3), (2, 3)], 0, 571.745_569_450_135_21),
        (&[(5, 0), (6, 2), (7, 1)], 3, -286.953_184_455_888_67),
    ];
    for (factors, xi_power, expected) in cases {
        let got = cantilever(factors, xi_power);
        let scale = cantilever_integral(factors, xi_power).scale;
        assert!(
            (got - expected).abs() < 1e-13 * scale,
            "{factors:?}, ξ^{xi_power}: {got} vs {expected}"
        );
    }
}

#[test]
fn sixty_four_mode_matrices_are_exactly_diagonal() {
    // The modal mass matrix must come out as the identity and the stiffness as diag(β⁴) with every
    // off-diagonal entry exactly zero, so that downstream code sees a diagonal structure.
    let n = 64;
    for i in 1..=n {
        let beta4 = cantilever_beta(i).powi(4);
        for j in i..=n {
            let mass = cantilever(&[(i, 0), (j, 0)], 0);
            let stiffness = cantilever(&[(i, 2), (j, 2)], 0);
            if i == j {
                assert!((mass - 1.0).abs() < 1e-14, "M[{i}][{i}] = {mass}");
                assert!((stiffness / beta4 - 1.0).abs() < 1e-14, "K[{i}][{i}]");
            } else {
                assert_eq!((mass, stiffness), (0.0, 0.0), "({i}, {j})");
            }
        }
    }
}

#[test]
fn known_zeros_are_what_the_quadrature_gives() {
    // The shortcut of "Known zeros" may only skip work: every two-factor integral it answers
    // must equal the quadrature's (snapped) value, and it must answer no other.
    let mut answered = 0;
    for k in 1..=12 {
        for j in 1..=12 {
            for a in 0..=4 {
                for b in 0..=4 {
                    for xi_power in 0..=1 {
                        let factors = [(k, a), (j, b)];
                        let quadrature = cantilever_integral(&factors, xi_power).value;
                        if is_known_zero(&factors, xi_power) {
                            answered += 1;
                            assert_eq!(quadrature, 0.0, "{factors:?}, ξ^{xi_power}");
                        }
                        assert_eq!(
                            cantilever(&factors, xi_power),
                            quadrature,
                            "{factors:?}, ξ^{xi_power}"
                        );
                    }
                }
            }
        }
    }
    // 12·11 ordered pairs of modes times the 6 ordered derivative pairs.
    assert_eq!(answered, 12 * 11 * 6);
}

#[test]
fn genuinely_non_zero_integrals_are_not_snapped() {
    // ∫φₖφⱼ' and ∫φₖ'φⱼ' for k ≠ j are not orthogonality relations and must survive.
    for k in 1..=8 {
        for j in 1..=8 {
            assert_ne!(cantilever(&[(k, 0), (j, 1)], 0), 0.0, "∫φ_{k}φ_{j}'");
            assert_ne!(cantilever(&[(k, 1), (j, 1)], 0), 0.0, "∫φ_{k}'φ_{j}'");
        }
    }
}

#[test]
fn no_factors_integrate_the_weight_alone() {
    for basis in Basis::ALL {
        assert_eq!(integral_of_product(basis, &[], 0), 1.0);
        assert_eq!(integral_of_product(basis, &[], 3), 0.25);
    }
    assert_eq!(
        integral_of_product_exact(Basis::Polynomial, &[], 4),
        Rational::new(1, 5)
    );
    assert_eq!(
        integral_of_product_exact(Basis::Cantilever, &[(1, 0)], 0),
        None
    );
}

#[test]
fn polynomial_integrals_are_exact() {
    let exact = |factors: &[(usize, u32)], xi_power| {
        integral_of_product_exact(Basis::Polynomial, factors, xi_power)
    };
    // ∫ξ²·ξ³ = 1/6; ∫(ξ²)''·(ξ³)'' = ∫2·6ξ = 6; ∫ξ·(ξ⁴)' = ∫4ξ⁴ = 4/5; ∫(ξ²)''' = 0.
    assert_eq!(exact(&[(1, 0), (2, 0)], 0), Rational::new(1, 6));
    assert_eq!(exact(&[(1, 2), (2, 2)], 0), Rational::new(6, 1));
    assert_eq!(exact(&[(3, 1)], 1), Rational::new(4, 5));
    assert_eq!(exact(&[(1, 3)], 0), Some(Rational::ZERO));
    // ∫(ξ³)''(ξ³)''(ξ⁴)' ξ² = ∫ 6ξ·6ξ·4ξ³·ξ² = 144/8 = 18.
    assert_eq!(exact(&[(2, 2), (2, 2), (3, 1)], 2), Rational::new(18, 1));
    assert_eq!(
        integral_of_product(Basis::Polynomial, &[(1, 0), (2, 0)], 0),
        1.0 / 6.0
    );
    assert_eq!(
        integral_of_product(Basis::Polynomial, &[(1, 2), (2, 2)], 0),
        6.0
    );
}

#[test]
fn polynomial_floating_point_agrees_with_exact_and_with_quadrature() {
    // A Gauss rule with 64 points is exact for the degrees below (≤ 4·9 + 3 = 39 < 127).
    let (nodes, weights) = gauss_legendre(64);
    let mut checked = 0;
    for k1 in 1..=8 {
        for k2 in k1..=8 {
            for d1 in 0..=4 {
                for d2 in 0..=4 {
                    for xi_power in [0, 1, 3] {
                        let factors = [(k1, d1), (k2, d2), (1, 0)];
                        let value = integral_of_product(Basis::Polynomial, &factors, xi_power);
                        let exact =
                            integral_of_product_exact(Basis::Polynomial, &factors, xi_power)
                                .expect("small products fit in i64");
                        assert_eq!(
                            value,
                            exact.num() as f64 / exact.den() as f64,
                            "{factors:?}"
                        );
                        let quadrature: f64 = nodes
                            .iter()
                            .zip(&weights)
                            .map(|(&xi, &w)| {
                                w * xi.powi(xi_power as i32)
                                    * factors
                                        .iter()
                                        .map(|&(k, d)| {
                                            crate::fields::basis_value(Basis::Polynomial, k, d, xi)
                                        })
                                        .product::<f64>()
                            })
                            .sum();
                        assert!(
                            (quadrature - value).abs() <= 1e-14 * value.abs().max(1.0),
                            "{factors:?}"
                        );
                        checked += 1;
                    }
                }
            }
        }
    }
    assert_eq!(checked, 36 * 25 * 3);
}

/// The Jacobi basis is orthonormal: `∫φₖφⱼ = δₖⱼ`, the zeros exact (snapped), for many modes.
#[test]
fn the_jacobi_basis_is_orthonormal() {
    for k in 1..=40 {
        for j in 1..=40 {
            let value = integral_of_product(Basis::Jacobi, &[(k, 0), (j, 0)], 0);
            if k == j {
                assert!((value - 1.0).abs() < 1e-13, "∫φ_{k}² = {value}");
            } else {
                assert_eq!(value, 0.0, "∫φ_{k}φ_{j}");
            }
        }
    }
}

/// Rayleigh–Ritz for a uniform clamped–free beam: with M = ∫φᵢφⱼ and K = ∫φᵢ''φⱼ'', the
/// eigenvalues of K M⁻¹ are βₖ⁴ of the exact cantilever modes (cos β cosh β = −1), from above.
/// Twenty Jacobi modes give the first four to 1e-9 (twelve give the fourth to 2e-7 only: the
/// error is the approximation's, not rounding); twelve monomials span the same space as twelve
/// Jacobi modes but their mass matrix has a condition number above 1e13, which is why the
/// Jacobi basis exists.
#[test]
fn twenty_jacobi_modes_give_the_cantilever_frequencies() {
    let n = 20;
    let matrix = |d: u32| {
        nalgebra::DMatrix::from_fn(n, n, |i, j| {
            integral_of_product(Basis::Jacobi, &[(i + 1, d), (j + 1, d)], 0)
        })
    };
    let (mass, stiffness) = (matrix(0), matrix(2));
    // Orthonormal: the mass matrix is the identity to rounding.
    assert!((&mass - nalgebra::DMatrix::identity(n, n)).amax() < 1e-13);
    let mut eigenvalues: Vec<f64> = stiffness
        .symmetric_eigen()
        .eigenvalues
        .iter()
        .copied()
        .collect();
    eigenvalues.sort_by(f64::total_cmp);
    for k in 1..=4 {
        let exact = crate::fields::cantilever_beta(k).powi(4);
        let ritz = eigenvalues[k - 1];
        assert!(
            ritz >= exact * (1.0 - 1e-10),
            "mode {k}: {ritz} below {exact}"
        );
        assert!(
            (ritz - exact).abs() < 1e-9 * exact,
            "mode {k}: {ritz} vs {exact}"
        );
    }
    let monomial_mass = nalgebra::DMatrix::from_fn(12, 12, |i, j| {
        integral_of_product(Basis::Polynomial, &[(i + 1, 0), (j + 1, 0)], 0)
    });
    let singular = monomial_mass.singular_values();
    assert!(
        singular.max() / singular.min() > 1e13,
        "the monomials are ill-conditioned"
    );
}
