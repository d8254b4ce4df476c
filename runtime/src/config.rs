//! Solver configuration: [`BdfConfig`] and [`Atol`], plain data with documented defaults.
//!
//! This module owns only the knobs and their validation against a model's size; it must not
//! know how the solver uses them.

use crate::error::SolveError;

/// The absolute tolerance: one value for every component, or one per component.
#[derive(Clone, Debug, PartialEq)]
pub enum Atol {
    /// The same atol for every component.
    Scalar(f64),
    /// atol_i per component (length `n_states`).
    Vector(Vec<f64>),
}

/// Which LU factorises the iteration matrix.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LinearSolverKind {
    /// Sparse when the model reports a [`crate::Pattern`], has at least 64 states, and
    /// the pattern's LU factors are bound to fill at most 40 % of a triangle (George and Ng's
    /// bound with faer's column ordering; above it the sparse LU measured 1.1–19× slower per
    /// step than the dense one, below 0.33 it measured 0.07–0.7×); dense otherwise (the
    /// default).
    #[default]
    Auto,
    /// Always the dense LU.
    Dense,
    /// The sparse LU whenever the model reports a usable pattern (dense otherwise).
    Sparse,
    /// The Sherman–Morrison–Woodbury solve of the split G = S + U Wᵀ over a sparse LU of S,
    /// whenever the model reports a usable [`crate::LowRank`] split and an analytic Jacobian
    /// (dense otherwise). Never chosen automatically. A factorisation where S or the r × r
    /// capacitance matrix I + Wᵀ S⁻¹ U is singular falls back to the dense LU of S + U Wᵀ, as
    /// does the consistent-initial-value iteration, which needs G whole.
    LowRank,
}

/// The family of multistep formulas: the numerical differentiation formulas or the plain BDF.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Formula {
    /// Klopfenstein's numerical differentiation formulas as chosen by Shampine & Reichelt
    /// (MATLAB's `ode15s`; SIAM J. Sci. Comput. 18(1), 1997): BDF of order k with the term
    /// −κ_k γ_k (y_n − y⁽⁰⁾) added, κ = (−0.1850, −1/9, −0.0823, −0.0415, 0) for k = 1 … 5 and
    /// γ_k = 1 + 1/2 + … + 1/k. The local error constant falls to 0.63, 0.50, 0.40, 0.57 and
    /// 1 times BDF's, so a step may be 26 %, 26 %, 26 %, 12 % and 0 % longer for the same error,
    /// at a small cost in stability (A(α) 90°, 90°, 80°, 66°, 51° against BDF's 90°, 90°, 86°,
    /// 73°, 51°). Measured on the Bari Test Set against SUNDIALS IDA at equal achieved accuracy
    /// (`bench/ida/RESULTS.md`): 0.90× IDA's steps and 0.93× its residual evaluations in
    /// geometric mean (plain BDF: 1.00 and 1.00). The default.
    ///
    /// At changing steps this is not ode15s's method: ode15s keeps the NDF in quasi-constant
    /// step form (it interpolates the history onto the new constant step whenever h changes),
    /// whereas this solver keeps IDA's variable-coefficient history and adds the κ term to it
    /// (c_j scaled by 1 − κ_k, the error estimates by the constant-step ratio of the error
    /// constants), a variable-step extension of our own. At constant steps the two are the same
    /// formula. `docs/ndf.md` analyses the extension on the solver's own coefficient code
    /// (`runtime/tests/ndf_stability.rs` checks it): at changing steps it is at least as
    /// zero-stable as IDA's BDF at every order 2 … 5 (ratio bounds 2.25, 1.52, 1.24, 1.12
    /// against the BDF's 1.92, 1.41, 1.21, 1.12; NDF1 and NDF2 are zero-stable for every ratio
    /// the controller takes), but, like the BDF, not for sustained doubling at orders ≥ 3. Its
    /// one measured disadvantage is order 4's A(α) sector at alternating ratios (43.5° against
    /// the BDF's 60.6° at ×2, ×½). [`Formula::Bdf`], IDA's method, stays the reference when a
    /// run is in doubt.
    #[default]
    Ndf,
    /// The plain BDF of orders 1 … 5 in IDA's fixed-leading-coefficient form: with every other
    /// setting as IDA's (`tolerance_fraction` 1, `calc_ic` off) the solver takes IDA's steps.
    Bdf,
}

impl Formula {
    /// The NDF coefficient κ_k of order k (1..=5); 0 for every order of the plain BDF.
    pub(crate) fn kappa(self, order: usize) -> f64 {
        const NDF_KAPPA: [f64; 5] = [-0.1850, -1.0 / 9.0, -0.0823, -0.0415, 0.0];
        match self {
            Self::Ndf => NDF_KAPPA[order - 1],
            Self::Bdf => 0.0,
        }
    }
}

/// The configuration of the BDF solver. Every field is public plain data; start from
/// [`BdfConfig::default`] and override what you need.
#[derive(Clone, Debug, PartialEq)]
pub struct BdfConfig {
    /// Relative tolerance (default 1e-6). Must be positive.
    pub rtol: f64,
    /// Absolute tolerance (default `Atol::Scalar(1e-6)`). Every entry must be positive.
    pub atol: Atol,
    /// The fraction of the tolerances that each step's local error is held to (default 0.5;
    /// must lie in (0, 1]). Every weight is w_i = 1/(κ (rtol |y_i| + atol_i)) with this κ, so
    /// the controller runs IDA's rules at κ·rtol and κ·atol. With κ = 1 (IDA's own setting)
    /// and the plain BDF the global error of the Bari Test Set problems reaches 13× the
    /// tolerance (van der Pol at rtol 1e-8, HIRES at 1e-4; IDA itself 11.7× and 13.1×), with
    /// the NDF 15×; κ = 0.5 keeps all 21 runs of `runtime/tests` within 10× (BDF 6.9×, NDF
    /// 9.0×, the geometric mean of error/rtol 1.1 with either) for 6 % (BDF) and 17 % (NDF)
    /// more steps than κ = 1 in total. Measured by `runtime/tests/tolerance_fraction.rs`.
    pub tolerance_fraction: f64,
    /// The formulas (default [`Formula::Ndf`]; [`Formula::Bdf`] is IDA's).
    pub formula: Formula,
    /// The highest BDF order used, 1..=5 (default 5).
    pub max_order: usize,
    /// Pins the order: the solver rises to this order during start-up and never changes it
    /// afterwards (default `None`, free order selection). Used to measure the convergence order
    /// of each formula.
    pub fixed_order: Option<usize>,
    /// A constant step size without local error control (default `None`). Meant for
    /// verification (measuring convergence orders), not for production: the order still rises
    /// from 1 during start-up, the local error test never rejects a step, and only Newton
    /// failures shrink the step.
    pub fixed_step: Option<f64>,
    /// The largest step size magnitude (default `f64::INFINITY`).
    pub max_step: f64,
    /// The first step size; `None` (default) chooses it from the problem as IDA does:
    /// h₀ = 0.001 |t_out − t₀|, reduced so that h₀ ‖y′(t₀)‖ ≤ 0.5.
    pub initial_step: Option<f64>,
    /// The maximum number of internal steps over the solver's lifetime (default 100 000).
    pub max_steps: usize,
    /// A time the solver never steps past (default `None`).
    pub stop_time: Option<f64>,
    /// Leave algebraic components out of the local error test (default `false`, as IDA's
    /// `IDASetSuppressAlg`).
    pub suppress_algebraic: bool,
    /// Make the initial values consistent before the first step (default `true`).
    pub calc_ic: bool,
    /// [`crate::solve`]: record every internal step in the [`crate::Solution`], besides the
    /// requested output times (default `false`).
    pub record_every_step: bool,
    /// [`crate::solve`]: record y′ beside y (default `false`).
    pub record_yp: bool,
    /// [`crate::solve`]: record the model's outputs (default `false`).
    pub record_outputs: bool,
    /// Root finding: stop the integration at the first root (default `false`: roots are only
    /// recorded and integration continues).
    pub stop_at_root: bool,
    /// The linear solver (default [`LinearSolverKind::Auto`]).
    pub linear_solver: LinearSolverKind,
    /// The maximum number of Newton iterations per step attempt (default 4, IDA's `MAXIT`).
    pub max_newton_iters: usize,
    /// The maximum number of Newton convergence failures within one step (default 10, IDA's
    /// `maxncf`).
    pub max_convergence_failures: usize,
    /// The maximum number of error-test failures within one step (default 10, IDA's `maxnef`).
    pub max_error_test_failures: usize,
}

impl Default for BdfConfig {
    fn default() -> Self {
        Self {
            rtol: 1e-6,
            atol: Atol::Scalar(1e-6),
            tolerance_fraction: 0.5,
            formula: Formula::Ndf,
            max_order: 5,
            fixed_order: None,
            fixed_step: None,
            max_step: f64::INFINITY,
            initial_step: None,
            max_steps: 100_000,
            stop_time: None,
            suppress_algebraic: false,
            calc_ic: true,
            record_every_step: false,
            record_yp: false,
            record_outputs: false,
            stop_at_root: false,
            linear_solver: LinearSolverKind::Auto,
            max_newton_iters: 4,
            max_convergence_failures: 10,
            max_error_test_failures: 10,
        }
    }
}

impl BdfConfig {
    /// Checks the configuration against a model with `n_states` components and returns the
    /// per-component absolute tolerances.
    pub(crate) fn validate(&self, n_states: usize) -> Result<Vec<f64>, SolveError> {
        if !(self.rtol > 0.0 && self.rtol.is_finite()) {
            return Err(SolveError::InvalidTolerance {
                what: "rtol",
                index: None,
                value: self.rtol,
            });
        }
        let atol = match &self.atol {
            Atol::Scalar(a) => vec![*a; n_states],
            Atol::Vector(v) => {
                if v.len() != n_states {
                    return Err(SolveError::LengthMismatch {
                        what: "atol",
                        expected: n_states,
                        found: v.len(),
                    });
                }
                v.clone()
            }
        };
        if let Some((idx, &a)) = atol
            .iter()
            .enumerate()
            .find(|(_, a)| !(**a > 0.0 && a.is_finite()))
        {
            return Err(SolveError::InvalidTolerance {
                what: "atol",
                index: Some(idx),
                value: a,
            });
        }
        if !(self.tolerance_fraction > 0.0 && self.tolerance_fraction <= 1.0) {
            return Err(SolveError::InvalidToleranceFraction {
                value: self.tolerance_fraction,
            });
        }
        let order_ok = |k: usize| (1..=5).contains(&k);
        if !order_ok(self.max_order) {
            return Err(SolveError::InvalidOrder {
                what: "max_order",
                value: self.max_order,
            });
        }
        if let Some(k) = self.fixed_order
            && !order_ok(k)
        {
            return Err(SolveError::InvalidOrder {
                what: "fixed_order",
                value: k,
            });
        }
        if self.max_step.is_nan() || self.max_step <= 0.0 {
            return Err(SolveError::InvalidStep {
                what: "max_step",
                value: self.max_step,
            });
        }
        for (what, value) in [
            ("initial_step", self.initial_step),
            ("fixed_step", self.fixed_step),
        ] {
            if let Some(h) = value
                && !(h > 0.0 && h.is_finite())
            {
                return Err(SolveError::InvalidStep { what, value: h });
            }
        }
        if self.max_newton_iters == 0 {
            return Err(SolveError::InvalidOrder {
                what: "max_newton_iters",
                value: 0,
            });
        }
        Ok(atol)
    }
}
