//! The contract between a model and the solver: [`DaeModel`].
//!
//! A model is a fully implicit system F(t, y, y′) = 0 of `n_states` equations in `n_states`
//! unknowns. Generated code (from `codegen`) and hand-written models implement the same trait;
//! the solver never knows where a model came from. This module must not know anything about the
//! model language.
//!
//! Conventions (fixed vocabulary of the workspace): `t` time, `y` state, `yp` its time
//! derivative y′, `c_j` the coefficient of ∂F/∂y′ in the iteration matrix
//! G = ∂F/∂y + c_j·∂F/∂y′, `p` parameters. Every `_inplace`-style method writes into storage
//! that the caller owns, so that the solver can size everything once and never allocate while
//! stepping.
//!
//! API boundary: the trait is object safe (`&dyn DaeModel`, `Box<dyn DaeModel>` both work) and
//! uses faer's `MatMut<f64>` for dense matrices. A model that exposes a [`Sparsity`] pattern
//! lets the solver choose a sparse LU without any change to this trait; a model whose G is
//! dense only through a few rank-one couplings may describe the split G = S + U Wᵀ
//! ([`LowRank`]) for the solver's Sherman–Morrison–Woodbury solve.

use faer::MatMut;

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

/// The non-zero pattern of the iteration matrix G = ∂F/∂y + c_j·∂F/∂y′, as (row, column)
/// pairs in any order, without duplicates. Entries outside the pattern are structurally zero
/// for every (t, y, y′, c_j).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Sparsity {
    /// The dimension of the (square) iteration matrix.
    pub n: usize,
    /// The structurally non-zero entries (row, column).
    pub entries: Vec<(usize, usize)>,
}

/// The structure of a split of the iteration matrix G = S + U Wᵀ into a sparse n × n part S
/// and the product of two thin n × r matrices U and W (r ≪ n).
///
/// Meant for models whose G is dense only through a few rank-one couplings: a tip mass that
/// couples every pair of beam modes, a rotor whose row and column reach every mode. The solver
/// then factorises S sparsely and solves with G by the Sherman–Morrison–Woodbury identity
/// (see [`crate::LinearSolverKind::LowRank`]). S must be nonsingular wherever G is used; the
/// solver falls back to a dense LU of S + U Wᵀ for any factorisation where it is not.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LowRank {
    /// The structural non-zeros of S (the diagonal is always added). Entries that
    /// [`DaeModel::low_rank_jacobian`] writes outside this pattern are ignored.
    pub sparsity: Sparsity,
    /// The rank r: the number of columns of U and W.
    pub rank: usize,
}

/// The storage that [`DaeModel::low_rank_jacobian`] writes the split G = S + U Wᵀ into.
#[derive(Debug)]
pub struct LowRankParts<'a> {
    /// S, n × n: every entry written, non-zero only within [`LowRank::sparsity`].
    pub s: MatMut<'a, f64>,
    /// U, n × r: every entry written.
    pub u: MatMut<'a, f64>,
    /// W, n × r: every entry written.
    pub w: MatMut<'a, f64>,
}

/// A fully implicit differential-algebraic system F(t, y, y′; p) = 0.
///
/// Only [`DaeModel::n_states`] and [`DaeModel::residual`] are required. A model that can supply
/// the iteration matrix analytically overrides [`DaeModel::provides_jacobian`] to return `true`
/// together with [`DaeModel::jacobian`]; otherwise the solver forms G by finite differences of
/// the residual.
pub trait DaeModel {
    /// The number of states, equations and residual components.
    fn n_states(&self) -> usize;

    /// The name of state `state_idx` (for output headers and error messages).
    fn state_name(&self, state_idx: usize) -> String {
        format!("y[{state_idx}]")
    }

    /// The name of equation `eqn_idx` in the model's terms, e.g. "voltage equation of e_u".
    fn equation_name(&self, eqn_idx: usize) -> String {
        format!("F[{eqn_idx}]")
    }

    /// Whether state `state_idx` is differential or algebraic.
    fn state_kind(&self, state_idx: usize) -> StateKind {
        let _ = state_idx;
        StateKind::Differential
    }

    /// The number of parameters.
    fn n_params(&self) -> usize {
        0
    }

    /// The name of parameter `param_idx`.
    fn param_name(&self, param_idx: usize) -> String {
        format!("p[{param_idx}]")
    }

    /// The current value of parameter `param_idx`.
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

    /// Whether [`DaeModel::jacobian`] is implemented.
    fn provides_jacobian(&self) -> bool {
        false
    }

    /// Writes the iteration matrix G = ∂F/∂y + c_j·∂F/∂y′ into `jac` (n × n, every entry
    /// written, zeros included). Only called when [`DaeModel::provides_jacobian`] is true.
    fn jacobian(&self, t: f64, y: &[f64], yp: &[f64], c_j: f64, jac: MatMut<'_, f64>) {
        let _ = (t, y, yp, c_j, jac);
    }

    /// Evaluates F(t, y, y′) into `out` and the iteration matrix G into `jac` at the same
    /// point, as [`DaeModel::residual`] followed by [`DaeModel::jacobian`] (the default does
    /// exactly that). A model whose residual and Jacobian share subexpressions (angles' sines,
    /// mass-matrix entries) overrides it to compute them once; generated models do. The solver
    /// calls it whenever it forms a new iteration matrix, which is always at a point where it
    /// also needs F. Only called when [`DaeModel::provides_jacobian`] is true.
    fn residual_and_jacobian(
        &self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        c_j: f64,
        out: &mut [f64],
        jac: MatMut<'_, f64>,
    ) {
        self.residual(t, y, yp, out);
        self.jacobian(t, y, yp, c_j, jac);
    }

    /// Writes ∂F/∂y and ∂F/∂y′ separately (each n × n, every entry written). Returns `false`
    /// when the model does not provide them. Used by tools that inspect a model; the solver
    /// needs only [`DaeModel::jacobian`].
    fn jacobian_parts(
        &self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        dfdy: MatMut<'_, f64>,
        dfdyp: MatMut<'_, f64>,
    ) -> bool {
        let _ = (t, y, yp, dfdy, dfdyp);
        false
    }

    /// The structural non-zeros of G, when the model knows them.
    fn sparsity(&self) -> Option<Sparsity> {
        None
    }

    /// The split G = S + U Wᵀ of the iteration matrix, when the model provides one (see
    /// [`LowRank`]); then [`DaeModel::low_rank_jacobian`] writes its parts. Only used together
    /// with an analytic Jacobian ([`DaeModel::provides_jacobian`] true), which the solver still
    /// calls where it needs G whole (consistent initial values).
    fn low_rank(&self) -> Option<LowRank> {
        None
    }

    /// Writes the split G = ∂F/∂y + c_j·∂F/∂y′ = S + U Wᵀ at (t, y, y′, c_j) into `parts`
    /// (see [`LowRankParts`] for what must be written). S + U Wᵀ must equal what
    /// [`DaeModel::jacobian`] writes, up to round-off. Only called when
    /// [`DaeModel::low_rank`] returns a split.
    fn low_rank_jacobian(&self, t: f64, y: &[f64], yp: &[f64], c_j: f64, parts: LowRankParts<'_>) {
        let _ = (t, y, yp, c_j, parts);
    }

    /// The number of named outputs.
    fn n_outputs(&self) -> usize {
        0
    }

    /// The name of output `output_idx`.
    fn output_name(&self, output_idx: usize) -> String {
        format!("out[{output_idx}]")
    }

    /// Evaluates the outputs at (t, y, y′) into `out` (length `n_outputs`).
    fn outputs(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        let _ = (t, y, yp, out);
    }

    /// The number of switches: the model's discontinuities (a `sign`, `step`, `abs`, `min` or
    /// `max` of an expression that may change sign during a run, or a `when` condition), each
    /// with a switching function g_k(t, y, y′).
    ///
    /// The residual, its Jacobian and the outputs are evaluated on the branches that
    /// [`DaeModel::set_modes`] selected, never by the current sign of g_k: between two events
    /// the model is smooth, so the error control never sees a discontinuity, and the solver
    /// locates the sign changes of g_k by root finding (or, for a switch that depends on time
    /// alone, stops at [`DaeModel::time_switch`]) and restarts there on the new branch.
    fn n_switches(&self) -> usize {
        0
    }

    /// What switch `switch_idx` is, in the model's terms (for events and error messages), e.g.
    /// "sign(der(x)) in the equation of motion of x".
    fn switch_name(&self, switch_idx: usize) -> String {
        format!("g[{switch_idx}]")
    }

    /// Evaluates the switching functions g_k(t, y, y′) into `out` (length `n_switches`).
    fn switching_functions(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        let _ = (t, y, yp, out);
    }

    /// Selects the branch of every switch (length `n_switches`): `1` the branch of g_k > 0,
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
