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
//! **The meaning of c_j.** In FLC form the corrector's leading coefficient depends only on the
//! order k and the current step h_n, not on the past step ratios: with the guide's
//! α_s = −Σ_{j=1}^{k} 1/j, c_j = −α_s/h_n = (1 + 1/2 + … + 1/k)/h_n (the guide writes the
//! same quantity as α_s/h_n with the opposite sign convention for α_s).
//! Each step solves G(y_n) = F(t_n, y_n, y′⁽⁰⁾ + c_j (y_n − y⁽⁰⁾)) = 0 by a modified Newton
//! iteration with the iteration matrix ∂F/∂y + c_j ∂F/∂y′ (the convention of
//! [`Jacobian::values`]). The matrix and its LU factorisation are kept while c_j stays within
//! the ratio band (0.6, 5/3) of the c_j they were formed with (IDA: `XRATE` = 0.25, band
//! ((1 − XRATE)/(1 + XRATE), its inverse)); in between, Newton corrections are scaled by
//! 2/(1 + c_j/c_j,old) as IDA's dense linear solver does.
//!
//! **The formulas.** By default ([`Formula::Ndf`]) the corrector is Klopfenstein's numerical
//! differentiation formula of order k as MATLAB's `ode15s` uses it (Shampine & Reichelt, "The
//! MATLAB ODE suite", SIAM J. Sci. Comput. 18(1), 1997): the BDF relation
//! h y′_n = h y′⁽⁰⁾ + γ_k (y_n − y⁽⁰⁾), γ_k = 1 + … + 1/k, less κ_k γ_k (y_n − y⁽⁰⁾). In FLC form
//! that is the same corrector with c_j = (1 − κ_k) γ_k / h_n, and every local error estimate at
//! order q is the BDF one times the ratio of the error constants, 1 + (q + 1) κ_q γ_q. With
//! κ = (−0.1850, −1/9, −0.0823, −0.0415, 0) the orders 1–4 make 0.63, 0.50, 0.40 and 0.57 times
//! BDF's local error for the same step (`tests/linear.rs` measures the ratios); order 5 is the
//! BDF. [`Formula::Bdf`] is IDA's method unchanged.
//!
//! **Tolerances.** Error weights are w_i = 1/(κ (rtol |y_i| + atol_i)) with a scalar or a
//! per-component atol, recomputed from the solution after every step; κ =
//! [`BdfConfig::tolerance_fraction`] (default 0.5) holds each step's local error to a fraction
//! of the tolerances so that the *global* error stays within a small multiple of them (IDA is
//! κ = 1, whose global error exceeds 10× rtol on van der Pol and HIRES; see the field's
//! documentation for the measurement). Every norm is the
//! weighted root mean square ‖v‖ = sqrt(Σ (w_i v_i)² / n). The Newton iteration has converged
//! when the rate-scaled correction satisfies s ‖δ‖ ≤ 0.33 (s = ρ/(1 − ρ) with ρ the observed
//! convergence rate; IDA's `epsNewt`), and a step is accepted when the local truncation error
//! estimate satisfies C_k ‖e_n‖ ≤ 1, so that the local error is about κ·rtol relative plus κ·atol
//! absolute per component.
//!
//! **Initial values.** Unless disabled, the solver first makes (y(t₀), y′(t₀)) consistent as
//! IDACalcIC with `IDA_YA_YDP_INIT` does: for every [`StateKind::Differential`] component
//! y′ᵢ(t₀) is the unknown, for every [`StateKind::Algebraic`] component yᵢ(t₀) is; a damped
//! Newton iteration solves F(t₀, y, y′) = 0 for them.
//!
//! # Use
//!
//! ```
//! use runtime::{Atol, BdfConfig, DaeModel, ModelInfo, Solver, StepOutcome};
//!
//! /// y′ = −y as the residual F = y′ + y.
//! struct Decay {
//!     info: ModelInfo,
//! }
//! impl DaeModel for Decay {
//!     fn info(&self) -> &ModelInfo {
//!         &self.info
//!     }
//!     fn initial_state(&self, _t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
//!         y0[0] = 1.0;
//!         yp0[0] = 0.0; // made consistent (−1) by the solver
//!     }
//!     fn residual(&self, _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
//!         out[0] = yp[0] + y[0];
//!     }
//! }
//!
//! let decay = Decay { info: ModelInfo::new("decay", 1).with_state_names(&["y"]) };
//! let config = BdfConfig { rtol: 1e-8, atol: Atol::Scalar(1e-10), ..BdfConfig::default() };
//! // All at once:
//! let solution = runtime::solve(&decay, 0.0, 1.0, &[0.5], &config)?;
//! assert_eq!(solution.t, [0.0, 0.5, 1.0]);
//! assert!((solution.y[2][0] - (-1.0_f64).exp()).abs() < 1e-7);
//! // Or step-wise, e.g. to drive a progress bar:
//! let mut solver = Solver::new(&decay, 0.0, &config)?;
//! for i in 1..=10 {
//!     let t = 0.1 * i as f64;
//!     assert_eq!(solver.step_to(t)?, StepOutcome::Reached { t });
//!     assert!((solver.y()[0] - (-t).exp()).abs() < 1e-7);
//! }
//! println!("{}", solver.statistics());
//! # Ok::<(), runtime::SolveError>(())
//! ```
//!
//! Module map: `config` (plain data configuration), `solver` ([`Solver`]: the public driver,
//! holding the method's state in parts that each module below keeps), `history` (φ, ψ and the
//! step-history arrays, order and step; predictor and interpolant), `step` (coefficients,
//! error test, step and order selection), `newton` (corrector iteration, c_j bookkeeping and
//! iteration matrix), `weights` (tolerances, error weights and norms), `linear` (the dense or
//! sparse LU behind the iteration matrix, or the low-rank Woodbury solve, see
//! [`LinearSolverKind`]), `ic`
//! (consistent initial values), `roots` (event location), `sensitivity` (forward parameter
//! sensitivities s = ∂y/∂p by IDAS's staggered corrector: [`Solver::with_sensitivities`],
//! [`SensitivityConfig`], [`OutputSensitivities`]), `hybrid` ([`HybridSolver`]: models
//! with switches, restarted at every time and state event), `solve` (the convenience driver and
//! [`Solution`]), `stats` and `error`. The public module [`analysis`] holds the linear analyses
//! of a model at a point: steady states, linearisations E ẋ = A x and their modes.

pub mod analysis;
mod config;
mod error;
mod history;
mod hybrid;
mod ic;
mod info;
mod linear;
mod model;
mod newton;
mod pattern;
#[doc(hidden)]
pub mod probe;
mod roots;
mod sensitivity;
mod solve;
mod solver;
mod stats;
mod step;
mod weights;

pub use config::{Atol, BdfConfig, Formula, LinearSolverKind};
pub use error::{EquationResidual, SolveError};
pub use hybrid::{EventConfig, EventKind, HybridSolver, SwitchEvent};
pub use info::{InfoError, InfoTables, InputInfo, ModelInfo, OutputInfo, ParameterInfo, StateInfo};
pub use linear::{DenseLu, ZeroPivot};
pub use model::{
    Colouring, DaeModel, Jacobian, LowRank, LowRankJacobian, LowRankParts, ParameterJacobian,
    Pattern, PatternError, StateKind,
};
pub use roots::{RootDirection, RootEvent, RootFunctions};
pub use sensitivity::{OutputSensitivities, SensitivityConfig};
pub use solve::{Solution, solve, solve_with_roots};
pub use solver::{Solver, StepOutcome};
pub use stats::Statistics;
