//! The runtime: an IDA-class variable-order, variable-step BDF solver for fully implicit
//! systems F(t, y, y′) = 0.
//!
//! This crate does not know the model language or the code generator; any hand-written model
//! that implements [`DaeModel`] can be integrated. It owns the integration method, its state,
//! its configuration and its statistics, and it must not know where a model came from.
//!
//! # Method
//!
//! The integrator is the backward differentiation formula (BDF) of orders 1 to 5 in
//! *fixed-leading-coefficient* (FLC) form, as in DASSL and IDA (Brenan, Campbell & Petzold,
//! *Numerical Solution of Initial-Value Problems in Differential-Algebraic Equations*, SIAM
//! 1996, ch. 5; Hindmarsh et al., "SUNDIALS: Suite of nonlinear and differential/algebraic
//! equation solvers", ACM TOMS 31(3), 2005; and the IDA user guide's "Mathematical
//! considerations" chapter). The solution history is kept as modified divided differences
//! φ₀ … φ_k of the interpolating polynomial through the last k + 1 solution values; the
//! step-history arrays ψ, α, β, σ, γ turn them into the predictor
//! y⁽⁰⁾ = Σ_{j≤k} φ_j, y′⁽⁰⁾ = Σ_{1≤j≤k} γ_j φ_j and into the corrector formula
//! y′_n = y′⁽⁰⁾ + c_j (y_n − y⁽⁰⁾).
//!
//! **The meaning of c_j.** In FLC form the corrector's leading coefficient is
//! c_j = −α_s / h_n with α_s = −Σ_{j=1}^{k} 1/j, i.e. c_j = α_s/h in the guide's sign
//! convention: it depends only on the order and the current step, not on the past step ratios.
//! Each step solves G(y_n) = F(t_n, y_n, y′⁽⁰⁾ + c_j (y_n − y⁽⁰⁾)) = 0 by a modified Newton
//! iteration with the iteration matrix ∂F/∂y + c_j ∂F/∂y′ (the convention of
//! [`DaeModel::jacobian`]). The matrix and its LU factorisation are kept while c_j stays within
//! the ratio band (0.6, 5/3) of the c_j they were formed with (IDA: `XRATE` = 0.25, band
//! ((1 − XRATE)/(1 + XRATE), its inverse)); in between, Newton corrections are scaled by
//! 2/(1 + c_j/c_j,old) as IDA's dense linear solver does.
//!
//! **Tolerances.** Error weights are w_i = 1/(rtol |y_i| + atol_i) with a scalar or a
//! per-component atol, recomputed from the solution after every step. Every norm is the
//! weighted root mean square ‖v‖ = sqrt(Σ (w_i v_i)² / n). The Newton iteration has converged
//! when the rate-scaled correction satisfies s ‖δ‖ ≤ 0.33 (s = ρ/(1 − ρ) with ρ the observed
//! convergence rate; IDA's `epsNewt`), and a step is accepted when the local truncation error
//! estimate satisfies C_k ‖e_n‖ ≤ 1, so that the local error is about rtol relative plus atol
//! absolute per component.
//!
//! **Initial values.** Unless disabled, the solver first makes (y(t₀), y′(t₀)) consistent as
//! IDACalcIC with `IDA_YA_YDP_INIT` does: for every [`StateKind::Differential`] component
//! y′ᵢ(t₀) is the unknown, for every [`StateKind::Algebraic`] component yᵢ(t₀) is; a damped
//! Newton iteration solves F(t₀, y, y′) = 0 for them.
//!
//! Module map: `config` (plain data configuration), `solver` (the stepper and its state),
//! `newton` (corrector iteration and iteration matrix), `linear` (the LU behind it), `ic`
//! (consistent initial values), `roots` (event location), `solve` (the convenience driver and
//! [`Solution`]), `stats` and `error`.

mod config;
mod error;
mod ic;
mod linear;
mod model;
mod newton;
mod roots;
mod solve;
mod solver;
mod stats;

pub use config::{Atol, BdfConfig};
pub use error::{EquationResidual, SolveError};
pub use model::{DaeModel, Sparsity, StateKind};
pub use roots::{RootDirection, RootEvent, RootFunctions};
pub use solve::{Solution, solve, solve_with_roots};
pub use solver::{Solver, StepOutcome};
pub use stats::Statistics;
