//! The contract between a model and the solver: [`DaeModel`].
//!
//! A model is a fully implicit system F(t, y, y′) = 0 of n equations in n unknowns, and a
//! [`ModelInfo`] that names them (n = [`ModelInfo::n_states`]). Generated code (from `codegen`) and hand-written models implement the same trait;
//! the solver never knows where a model came from. This module must not know anything about the
//! model language.
//!
//! Conventions (fixed vocabulary of the workspace): `t` time, `y` state, `yp` its time
//! derivative y′, `c_j` the coefficient of ∂F/∂y′ in the iteration matrix
//! G = ∂F/∂y + c_j·∂F/∂y′, `p` parameters. Every `_inplace`-style method writes into storage
//! that the caller owns, so that the solver can size everything once and never allocate while
//! stepping.
//!
//! API boundary: the traits are object safe (`&dyn DaeModel`, `Box<dyn DaeModel>` both work).
//! What a model can do beyond its residual is typed, not flagged: a model with an analytic
//! iteration matrix returns itself as a [`Jacobian`] from [`DaeModel::jacobian`] — a trait whose
//! methods it must implement to compile — which gives the matrix's [`Pattern`] once and writes
//! its values in the pattern's order; a model whose G is dense only through a few rank-one
//! couplings also returns a [`LowRankJacobian`] (G = S + U Wᵀ) for the solver's
//! Sherman–Morrison–Woodbury solve. A model without an analytic Jacobian may still state its
//! pattern ([`DaeModel::sparsity`]) so that difference quotients need one residual per group
//! of structurally orthogonal columns instead of one per column.

use faer::MatMut;

use crate::info::ModelInfo;

pub use crate::pattern::{Colouring, Pattern, PatternError};

/// Whether a state component appears differentiated in F.
///
/// The solver uses this for consistent initial values (the algebraic components of y(t₀) are
/// solved for, as IDACalcIC does) and may exclude algebraic components from the local error
/// test when asked to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StateKind {
    /// y′ᵢ appears in F: y′ᵢ(t₀) is computed from y(t₀).
    Differential,
    /// y′ᵢ does not appear in F: yᵢ(t₀) is computed from the other components.
    Algebraic,
}

/// The structure of a split of the iteration matrix G = S + U Wᵀ into a sparse n × n part S
/// and the product of two thin n × r matrices U and W (r ≪ n).
///
/// Meant for models whose G is dense only through a few rank-one couplings: a tip mass that
/// couples every pair of beam modes, a rotor whose row and column reach every mode. The solver
/// then factorises S sparsely and solves with G by the Sherman–Morrison–Woodbury identity
/// (see [`crate::LinearSolverKind::LowRank`]). S must be nonsingular wherever G is used; the
/// solver falls back to an LU of S + U Wᵀ for any factorisation where it is not.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LowRank {
    /// The structural non-zeros of S; [`LowRankJacobian::split_values`] writes S's values in
    /// this pattern's order.
    pub pattern: Pattern,
    /// The rank r: the number of columns of U and W.
    pub rank: usize,
}

/// The storage that [`LowRankJacobian::split_values`] writes the split G = S + U Wᵀ into.
#[derive(Debug)]
pub struct LowRankParts<'a> {
    /// The values of S in the order of [`LowRank::pattern`].
    pub s: &'a mut [f64],
    /// U, n × r: every entry written.
    pub u: MatMut<'a, f64>,
    /// W, n × r: every entry written.
    pub w: MatMut<'a, f64>,
}

/// An analytic iteration matrix G = ∂F/∂y + c_j·∂F/∂y′ in a fixed sparsity pattern.
///
/// The pattern is the model's promise: entries outside it are zero for every (t, y, y′, c_j)
/// and every parameter value. Values are exchanged in the pattern's order (column by column,
/// rows ascending), so that neither side ever touches the n² entries of a dense matrix unless
/// the pattern is dense.
pub trait Jacobian: DaeModel {
    /// The structural non-zeros of G (the same on every call; the solver asks once).
    fn pattern(&self) -> Pattern;

    /// Writes the values of G at (t, y, y′, c_j) into `values`, in the order of
    /// [`Jacobian::pattern`] (length nnz, every value written).
    fn values(&self, t: f64, y: &[f64], yp: &[f64], c_j: f64, values: &mut [f64]);

    /// Evaluates F(t, y, y′) into `out` and G's values into `values` at the same point, as
    /// [`DaeModel::residual`] followed by [`Jacobian::values`] (the default does exactly that).
    /// A model whose residual and Jacobian share subexpressions (angles' sines, mass-matrix
    /// entries) overrides it to compute them once; generated models do. The solver calls it
    /// whenever it forms a new iteration matrix, which is always at a point where it also
    /// needs F.
    fn residual_and_values(
        &self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        c_j: f64,
        out: &mut [f64],
        values: &mut [f64],
    ) {
        self.residual(t, y, yp, out);
        self.values(t, y, yp, c_j, values);
    }

    /// Writes ∂F/∂y into `dfdy` and ∂F/∂y′ into `dfdyp`, each in the order of
    /// [`Jacobian::pattern`] (which holds both). The default forms them from G at c_j = 0 and
    /// c_j = 1 (∂F/∂y′ then carries the round-off of one subtraction); generated models write
    /// them exactly. Used by the consistent-initial-value iteration and by tools that inspect a
    /// model.
    fn parts(&self, t: f64, y: &[f64], yp: &[f64], dfdy: &mut [f64], dfdyp: &mut [f64]) {
        self.values(t, y, yp, 0.0, dfdy);
        self.values(t, y, yp, 1.0, dfdyp);
        for (b, a) in dfdyp.iter_mut().zip(dfdy.iter()) {
            *b -= a;
        }
    }

    /// The split G = S + U Wᵀ of the iteration matrix, when the model provides one.
    fn low_rank(&self) -> Option<&dyn LowRankJacobian> {
        None
    }
}

/// A split G = S + U Wᵀ of an analytic iteration matrix (see [`LowRank`]).
pub trait LowRankJacobian: Jacobian {
    /// The pattern of S and the rank r (the same on every call; the solver asks once).
    fn split(&self) -> LowRank;

    /// Writes the split at (t, y, y′, c_j) into `parts` (see [`LowRankParts`]). S + U Wᵀ must
    /// equal what [`Jacobian::values`] describes, up to round-off.
    fn split_values(&self, t: f64, y: &[f64], yp: &[f64], c_j: f64, parts: LowRankParts<'_>);
}

/// The derivatives of a model's residual and outputs with respect to its parameters and its
/// inputs, and of its outputs with respect to the state: what forward sensitivities
/// (∂F/∂y s + ∂F/∂y′ s′ + ∂F/∂p = 0) and the B, C and D of a linearisation are made of.
///
/// The columns that belong to parameters and inputs are numbered together: column k <
/// n_params is ∂/∂p_k (the parameter [`DaeModel::param`] reads with index k), column
/// n_params + m is ∂/∂u_m (input m of [`ModelInfo::inputs`], a perturbation u_m = u₀ + δu_m of the
/// value the model gives it, taken at δu_m = 0). Every matrix is dense, and every entry is
/// written (zeros included). A derivative with respect to a parameter is the total one: it
/// includes the parameter's effect through every derived quantity and through the inputs'
/// values u₀(t, p).
pub trait ParameterJacobian: DaeModel {
    /// Writes ∂F/∂(p, u) at (t, y, y′) into `dfdp` (n × (n_params + n_inputs)).
    fn residual_parameter_derivatives(&self, t: f64, y: &[f64], yp: &[f64], dfdp: MatMut<'_, f64>);

    /// Writes ∂y(t₀)/∂(p, u) of the initial state that [`DaeModel::initial_state`] writes
    /// into `dy0dp` (n × (n_params + n_inputs); the inputs' columns are zero): where the
    /// forward sensitivities start.
    fn initial_state_derivatives(&self, t0: f64, dy0dp: MatMut<'_, f64>);

    /// Writes the derivatives of the outputs g(t, y, y′) at (t, y, y′): ∂g/∂y into `dgdy`
    /// (n_outputs × n), ∂g/∂y′ into `dgdyp` (n_outputs × n) and ∂g/∂(p, u) into `dgdp`
    /// (n_outputs × (n_params + n_inputs)).
    fn output_derivatives(
        &self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        dgdy: MatMut<'_, f64>,
        dgdyp: MatMut<'_, f64>,
        dgdp: MatMut<'_, f64>,
    );
}

/// A fully implicit differential-algebraic system F(t, y, y′; p) = 0.
///
/// Only [`DaeModel::info`] and [`DaeModel::residual`] are required. A model that can supply
/// the iteration matrix analytically implements [`Jacobian`] and returns itself from
/// [`DaeModel::jacobian`]; otherwise the solver forms G by difference quotients of the residual,
/// coloured by [`DaeModel::sparsity`] when the model states one.
pub trait DaeModel {
    /// What the model is: the names, units and kinds of its states, its equations,
    /// parameters, outputs and switches (see [`ModelInfo`]). The counts the solver sizes its
    /// storage by are this value's list lengths ([`ModelInfo::n_states`] and the like).
    fn info(&self) -> &ModelInfo;

    /// The current value of parameter `param_idx` (an index of [`ModelInfo::parameters`]).
    fn param(&self, param_idx: usize) -> f64 {
        let _ = param_idx;
        f64::NAN
    }

    /// Sets parameter `param_idx`. Models without parameters ignore it.
    fn set_param(&mut self, param_idx: usize, value: f64) {
        let _ = (param_idx, value);
    }

    /// Writes the model's initial state y(t₀) and a first guess of y′(t₀) (zeros are a fine
    /// guess: the solver makes them consistent). Both slices have length `n_states`.
    fn initial_state(&self, t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        let _ = t0;
        y0.fill(0.0);
        yp0.fill(0.0);
    }

    /// Evaluates F(t, y, y′) into `out` (length `n_states`). Must not allocate or panic; a
    /// non-finite component signals a failed evaluation to the solver.
    fn residual(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]);

    /// The model's analytic iteration matrix, if it has one: `Some(self)` for a model that
    /// implements [`Jacobian`].
    fn jacobian(&self) -> Option<&dyn Jacobian> {
        None
    }

    /// The model's derivatives with respect to its parameters and inputs, if it has them:
    /// `Some(self)` for a model that implements [`ParameterJacobian`].
    fn parameter_jacobian(&self) -> Option<&dyn ParameterJacobian> {
        None
    }

    /// The structural non-zeros of G = ∂F/∂y + c_j·∂F/∂y′, when known: the analytic
    /// Jacobian's pattern by default. A model without an analytic Jacobian may state one so
    /// that difference quotients are coloured (one residual per group of columns).
    fn sparsity(&self) -> Option<Pattern> {
        self.jacobian().map(Jacobian::pattern)
    }

    /// Evaluates the outputs at (t, y, y′) into `out`, one per entry of [`ModelInfo::outputs`].
    fn outputs(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        let _ = (t, y, yp, out);
    }

    /// Evaluates the switching functions g_k(t, y, y′) into `out`, one per entry of
    /// [`ModelInfo::switches`].
    ///
    /// A switch is one of the model's discontinuities: a `sign`, `step`, `abs`, `min` or `max`
    /// of an expression that may change sign during a run, or a `when` condition. The
    /// residual, its Jacobian and the outputs are evaluated on the branches that
    /// [`DaeModel::set_modes`] selected, never by the current sign of g_k: between two events
    /// the model is smooth, so the error control never sees a discontinuity, and the solver
    /// locates the sign changes of g_k by root finding (or, for a switch that depends on time
    /// alone, stops at [`DaeModel::time_switch`]) and restarts there on the new branch.
    fn switching_functions(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        let _ = (t, y, yp, out);
    }

    /// Selects the branch of every switch (one per switch): `1` the branch of g_k > 0,
    /// `-1` that of g_k < 0, `0` the value at g_k = 0 exactly (where `sign` is 0 and `step`
    /// is 0). Takes `&self` because the solver holds the model shared while it runs; models
    /// keep their modes in cells. Every model starts with all modes 1 until this is called.
    fn set_modes(&self, modes: &[i8]) {
        let _ = modes;
    }

    /// For a switch whose function depends on time alone, affinely (g_k = a·t + b with a and
    /// b fixed by the parameters, as `step(t - t_on)`): its crossing time t* = −b/a and its
    /// slope a. The solver then stops at t* exactly instead of locating it by root finding.
    /// `None` for every other switch (and when a = 0).
    fn time_switch(&self, switch_idx: usize) -> Option<(f64, f64)> {
        let _ = switch_idx;
        None
    }

    /// The reset of an event (a `when` clause's `reinit`): called after switch `switch_idx`
    /// took the branch `mode` at time `t`, it may change the states in `y` (a velocity reversed
    /// at an impact). Returns whether it changed anything. The solver then restarts from the
    /// new `y` with consistent y′.
    fn reset(&self, switch_idx: usize, mode: i8, t: f64, y: &mut [f64]) -> bool {
        let _ = (switch_idx, mode, t, y);
        false
    }
}
