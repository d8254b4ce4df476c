//! Basis functions of assumed-mode field discretisations and the spatial integrals of their
//! products.
//!
//! A continuum field on `a ≤ x ≤ b` is discretised as `w(x, t) = Σₖ φₖ(ξ) qₖ(t)`, with the
//! normalised coordinate `ξ = (x − a)/(b − a) ∈ [0, 1]` and modes numbered `k = 1..N`.
//! Energies quadratic (or higher) in the field turn into sums of `qᵢ qⱼ …` times integrals
//! `∫₀¹ ξᵐ Π φ_{kᵢ}^{(dᵢ)}(ξ) dξ`; this module owns those numbers: the bases (`Basis`), the
//! eigenvalues of the cantilever modes, the stable evaluation of every derivative, Gauss–Legendre
//! quadrature, the integrals (exact rationals for the polynomial basis), and a modal check of an
//! assembled mass/stiffness pair (`modal`).
//! It must not know the model language, the expression pool or the derivation: its API is plain
//! `f64` and integers, so that it can be tested (and trusted) on its own.

mod cantilever;
mod integrals;
mod jacobi;
pub mod modal;
mod polynomial;
mod quadrature;

/// The most modes a field may have (`modes N`, `variants`, `DeriveOptions::modes`): the
/// largest count the derivation and the generated code are tested and measured at.
pub const MAX_MODES: usize = 64;

pub use cantilever::{cantilever_beta, cantilever_sigma};
pub use integrals::{SNAP_RELATIVE, integral_of_product, integral_of_product_exact};
pub use quadrature::{gauss_legendre, gauss_legendre_symmetric};

/// The family of shape functions `φₖ(ξ)`, `k = 1, 2, …`, on `ξ ∈ [0, 1]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Basis {
    /// Clamped (ξ = 0) – free (ξ = 1) Euler–Bernoulli eigenfunctions
    /// `φₖ(ξ) = cosh βₖξ − cos βₖξ − σₖ (sinh βₖξ − sin βₖξ)` with `cos βₖ cosh βₖ = −1` and
    /// `σₖ = (cosh βₖ + cos βₖ)/(sinh βₖ + sin βₖ)`.
    /// They are orthonormal, `∫₀¹ φₖ φⱼ dξ = δₖⱼ`, and `φₖ'''' = βₖ⁴ φₖ`.
    Cantilever,
    /// Admissible monomials `φₖ(ξ) = ξ^(k+1)` (k = 1 → ξ²): they satisfy the geometric
    /// conditions of a clamp at ξ = 0, not the natural ones at ξ = 1, and they are not orthogonal.
    Polynomial,
    /// Orthonormal admissible polynomials `φₖ(ξ) = √(2k+3) ξ² P_{k−1}^{(0,4)}(2ξ − 1)` (Jacobi
    /// polynomials): the same span as `Polynomial` with as many modes, so the same Ritz
    /// approximation, but `∫₀¹ φₖ φⱼ dξ = δₖⱼ` and well-conditioned for any number of modes.
    Jacobi,
}

impl Basis {
    /// Every basis, in declaration order (for diagnostics listing the valid names).
    pub const ALL: [Basis; 3] = [Basis::Cantilever, Basis::Polynomial, Basis::Jacobi];

    /// The name the model language uses for this basis.
    pub fn name(self) -> &'static str {
        match self {
            Basis::Cantilever => "cantilever",
            Basis::Polynomial => "polynomial",
            Basis::Jacobi => "jacobi",
        }
    }

    /// The basis called `s` in the model language, if there is one (exact, case-sensitive match).
    pub fn from_name(s: &str) -> Option<Basis> {
        Basis::ALL.into_iter().find(|basis| basis.name() == s)
    }
}

/// `dᵈφₖ/dξᵈ` at `ξ`, for mode `k ≥ 1` and any derivative order `deriv` (0..=4 are the ones
/// energies need; higher orders follow the same closed forms).
///
/// The cantilever modes are evaluated in an overflow-free, cancellation-free form (see the
/// `cantilever` module): the result has an absolute error of a few ulps of `βₖ^deriv`, the
/// natural scale of the derivative, for every `k` (tested up to k = 64, β ≈ 200).
/// Values outside `[0, 1]` are the analytic continuation and are not used by the compiler.
///
/// # Panics
/// If `k == 0`: modes are numbered from 1, and a 0 is a bug in the caller.
pub fn basis_value(basis: Basis, k: usize, deriv: u32, xi: f64) -> f64 {
    match basis {
        Basis::Cantilever => cantilever::CantileverMode::new(k).derivative(deriv, xi),
        Basis::Polynomial => polynomial::derivative(k, deriv, xi),
        Basis::Jacobi => jacobi::derivative(k, deriv, xi),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_are_rejected() {
        for basis in Basis::ALL {
            assert_eq!(Basis::from_name(basis.name()), Some(basis));
        }
        assert_eq!(Basis::Cantilever.name(), "cantilever");
        assert_eq!(Basis::Polynomial.name(), "polynomial");
        assert_eq!(Basis::from_name("Cantilever"), None);
        assert_eq!(Basis::from_name("fourier"), None);
    }
}
