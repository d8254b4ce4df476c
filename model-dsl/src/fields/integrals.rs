//! Integrals `∫₀¹ ξᵐ Π φ_{kᵢ}^{(dᵢ)}(ξ) dξ` of products of basis functions and their derivatives.
//!
//! Polynomial basis: closed form (`polynomial`), exact as a rational when it fits in `i64`.
//!
//! Jacobi basis: the integrand is a polynomial of known degree D (the factors' degrees plus m),
//! so one Gauss–Legendre rule of ⌈(D + 1)/2⌉ points integrates it exactly up to rounding; the
//! values come from the basis's recurrences, never from monomial coefficients. The result is
//! snapped to zero by the same rule as the cantilever basis's (below), so that the
//! orthogonality relations `∫φₖφⱼ = 0` come out as exact zeros.
//!
//! Cantilever basis: composite Gauss–Legendre quadrature. The integrand oscillates with total
//! frequency at most `Σ βₖᵢ` (the product of modes with frequencies βᵢ contains `cos(Σ ± βᵢ ξ)`),
//! plus boundary layers `e^(−β(1−ξ))`, `e^(−βξ)` of width `1/β`. The interval is split into
//! `P = ⌈Σβ/π⌉ + 1 + ⌈m/16⌉` equal panels, so a panel spans at most half a period of the fastest
//! component and at most one boundary-layer width per β, and each panel gets a fixed 20-point rule,
//! exact for polynomials of degree 39. On a panel of half-width `h/2` the 20-point rule's error for
//! `e^(iωξ)` is of order `(ωh/2)⁴⁰/40!` ≤ `(π/2)⁴⁰/40!` ≈ 1e-40: truncation is negligible and the
//! error is rounding in the sum (Neumaier-compensated across panels).
//!
//! # Snapping to zero
//! Along with the value `I = Σ w f` the same rule computes the natural scale `S = Σ w |f|`, an
//! approximation of `∫₀¹ ξᵐ Π |φ_{kᵢ}^{(dᵢ)}| dξ` (≤ the product of the factors' L² norms for two
//! factors, by Cauchy–Schwarz). Rounding makes `|I − exact| ≲ 1e-15 · S`. A result with
//! `|I| < SNAP_RELATIVE · S` (1e-12) is returned as exactly `0.0`: it is indistinguishable from
//! zero at the accuracy of the computation, and genuine zeros — the orthogonality relations
//! `∫φₖφⱼ = 0`, `∫φₖ''φⱼ'' = 0`, `∫φₖφⱼ'''' = 0` for k ≠ j — come out as exact zeros, which keeps
//! modal mass and stiffness matrices structurally diagonal downstream.
//!
//! # Known zeros
//! Those orthogonality relations are theorems, not numerical accidents: the modes are the
//! eigenfunctions of φ'''' = β⁴φ with φ(0) = φ'(0) = 0 and φ''(1) = φ'''(1) = 0, a self-adjoint
//! problem, so for k ≠ j integration by parts gives ∫φₖ''φⱼ'' = ∫φₖφⱼ'''' = βⱼ⁴∫φₖφⱼ and, by
//! symmetry, (βⱼ⁴ − βₖ⁴)∫φₖφⱼ = 0; ∫φₖ'φⱼ''' = [φₖ'φⱼ'']₀¹ − ∫φₖ''φⱼ'' = 0 too.
//! `integral_of_product` returns these zeros without quadrature: a quadratic form in N modes has
//! N² products, of which all but N are such zeros, and each quadrature of a high mode costs
//! thousands of mode evaluations. The quadrature snaps them to the same exact zero (tested).

use std::sync::OnceLock;

use std::sync::Mutex;

use super::cantilever::CantileverMode;
use super::{Basis, jacobi, polynomial, quadrature};
use crate::rational::Rational;

/// The relative threshold of the snapping rule (module doc): a computed cantilever integral whose
/// magnitude is below `SNAP_RELATIVE` times `∫ ξᵐ Π |φ_{kᵢ}^{(dᵢ)}|` is returned as exactly zero.
pub const SNAP_RELATIVE: f64 = 1e-12;

/// Points per panel of the composite rule.
const PANEL_ORDER: usize = 20;

/// `∫₀¹ ξ^xi_power · Π_i φ_{k_i}^{(d_i)}(ξ) dξ` for `factors = [(k_i, d_i)]`.
///
/// Any number of factors works (energies need 0 to 4); no factors gives `∫ ξᵐ = 1/(m + 1)`.
/// Polynomial basis: the closed form, correctly rounded whenever the fraction's numerator is below
/// 2⁵³. Cantilever basis: composite Gauss–Legendre, accurate to about 1e-14 of the natural scale
/// `∫ ξᵐ Π |φ_{kᵢ}^{(dᵢ)}|`, with results below 1e-12 of that scale snapped to exactly zero
/// (module doc).
///
/// # Panics
/// If some `k_i == 0`: modes are numbered from 1.
pub fn integral_of_product(basis: Basis, factors: &[(usize, u32)], xi_power: u32) -> f64 {
    match basis {
        Basis::Polynomial => polynomial::integral(factors, xi_power),
        Basis::Cantilever if is_known_zero(factors, xi_power) => 0.0,
        Basis::Cantilever => cantilever_integral(factors, xi_power).value,
        Basis::Jacobi => jacobi_integral(factors, xi_power).value,
    }
}

/// Whether a cantilever integral is one of the orthogonality relations of the module doc
/// ("Known zeros"): ∫φₖ⁽ᵃ⁾φⱼ⁽ᵇ⁾ with k ≠ j, no power of ξ, and (a, b) one of (0, 0), (2, 2),
/// (0, 4), (1, 3) or their reverses.
fn is_known_zero(factors: &[(usize, u32)], xi_power: u32) -> bool {
    match *factors {
        [(k, a), (j, b)] if k != j && xi_power == 0 => {
            matches!((a.min(b), a.max(b)), (0, 0) | (2, 2) | (0, 4) | (1, 3))
        }
        _ => false,
    }
}

/// The exact rational value of [`integral_of_product`] for the polynomial basis; `None` for the
/// cantilever and Jacobi bases (their integrals are computed by quadrature) and when the
/// reduced fraction does not fit in `i64`.
///
/// # Panics
/// If some `k_i == 0`.
pub fn integral_of_product_exact(
    basis: Basis,
    factors: &[(usize, u32)],
    xi_power: u32,
) -> Option<Rational> {
    match basis {
        Basis::Polynomial => polynomial::integral_exact(factors, xi_power),
        Basis::Cantilever | Basis::Jacobi => None,
    }
}

/// A quadrature result: the (possibly snapped) value and the natural scale it was judged against.
/// Only `value` reaches the public API; the tests read the other two.
#[derive(Clone, Copy, Debug)]
#[allow(dead_code)]
pub(crate) struct Quadrature {
    pub(crate) value: f64,
    /// The value before snapping, kept so that tests can see how far below the threshold a
    /// genuine zero lands.
    pub(crate) unsnapped: f64,
    pub(crate) scale: f64,
}

impl Quadrature {
    /// A computed value and its natural scale, with the snapping rule of the module doc.
    fn snapped(unsnapped: f64, scale: f64) -> Quadrature {
        let value = if unsnapped.abs() < SNAP_RELATIVE * scale {
            0.0
        } else {
            unsnapped
        };
        Quadrature {
            value,
            unsnapped,
            scale,
        }
    }

    /// `∫₀¹ ξᵐ dξ = 1/(m + 1)`, the integral without factors.
    fn of_weight(xi_power: u32) -> Quadrature {
        let value = 1.0 / (f64::from(xi_power) + 1.0);
        Quadrature {
            value,
            unsnapped: value,
            scale: value,
        }
    }
}

/// The 20-point rule on [0, 1], computed once.
fn panel_rule() -> &'static (Vec<f64>, Vec<f64>) {
    static RULE: OnceLock<(Vec<f64>, Vec<f64>)> = OnceLock::new();
    RULE.get_or_init(|| quadrature::gauss_legendre(PANEL_ORDER))
}

pub(crate) fn cantilever_integral(factors: &[(usize, u32)], xi_power: u32) -> Quadrature {
    if factors.is_empty() {
        return Quadrature::of_weight(xi_power);
    }
    let modes: Vec<(CantileverMode, u32)> = factors
        .iter()
        .map(|&(k, deriv)| (CantileverMode::new(k), deriv))
        .collect();
    let total_beta: f64 = modes.iter().map(|(mode, _)| mode.beta).sum();
    let panels =
        (total_beta / std::f64::consts::PI).ceil() as usize + 1 + (xi_power as usize).div_ceil(16);
    let (nodes, weights) = panel_rule();
    let width = 1.0 / panels as f64;
    let mut value = Neumaier::default();
    let mut scale = Neumaier::default();
    for panel in 0..panels {
        let (mut panel_value, mut panel_scale) = (0.0, 0.0);
        for (&node, &weight) in nodes.iter().zip(weights) {
            let xi = (panel as f64 + node) * width;
            let integrand = modes.iter().fold(
                xi.powi(i32::try_from(xi_power).unwrap_or(i32::MAX)),
                |acc, (mode, deriv)| acc * mode.derivative(*deriv, xi),
            );
            panel_value += weight * integrand;
            panel_scale += weight * integrand.abs();
        }
        value.add(panel_value * width);
        scale.add(panel_scale * width);
    }
    Quadrature::snapped(value.total(), scale.total())
}

/// A quadrature rule on [0, 1]: nodes and weights.
type Rule = std::sync::Arc<(Vec<f64>, Vec<f64>)>;

/// The Gauss–Legendre rule of `n` points on [0, 1], computed once per `n`.
fn exact_rule(n: usize) -> Rule {
    static RULES: Mutex<Vec<Option<Rule>>> = Mutex::new(Vec::new());
    let mut rules = RULES
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if rules.len() <= n {
        rules.resize(n + 1, None);
    }
    rules[n]
        .get_or_insert_with(|| std::sync::Arc::new(quadrature::gauss_legendre(n)))
        .clone()
}

pub(crate) fn jacobi_integral(factors: &[(usize, u32)], xi_power: u32) -> Quadrature {
    if factors.is_empty() {
        return Quadrature::of_weight(xi_power);
    }
    let mut total_degree = xi_power as usize;
    for &(k, deriv) in factors {
        match jacobi::degree(k, deriv) {
            Some(degree) => total_degree += degree,
            None => {
                return Quadrature {
                    value: 0.0,
                    unsnapped: 0.0,
                    scale: 0.0,
                };
            }
        }
    }
    let rule = exact_rule(total_degree / 2 + 1);
    let (nodes, weights) = (&rule.0, &rule.1);
    let mut value = Neumaier::default();
    let mut scale = Neumaier::default();
    for (&xi, &weight) in nodes.iter().zip(weights) {
        let integrand = factors.iter().fold(
            xi.powi(i32::try_from(xi_power).unwrap_or(i32::MAX)),
            |acc, &(k, deriv)| acc * jacobi::derivative(k, deriv, xi),
        );
        value.add(weight * integrand);
        scale.add(weight * integrand.abs());
    }
    Quadrature::snapped(value.total(), scale.total())
}

/// Neumaier's improved Kahan–Babuška summation (Neumaier 1974): the running compensation keeps the
/// error of the sum at a few ulps independent of the number of terms.
#[derive(Default)]
struct Neumaier {
    sum: f64,
    compensation: f64,
}

impl Neumaier {
    fn add(&mut self, term: f64) {
        let sum = self.sum + term;
        if self.sum.abs() >= term.abs() {
            self.compensation += (self.sum - sum) + term;
        } else {
            self.compensation += (term - sum) + self.sum;
        }
        self.sum = sum;
    }

    fn total(&self) -> f64 {
        self.sum + self.compensation
    }
}

#[cfg(test)]
mod tests;
