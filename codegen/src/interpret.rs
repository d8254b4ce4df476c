//! Evaluating a system without compiling it: the reference that generated code is tested
//! against, and the slower path for model files that are not built in.
//!
//! This module owns [`Interpreter`], the second backend of the evaluation plan (`plan`): it
//! compiles the plan's roots — the residual, the symbolic Jacobians (the very expressions
//! that `generate` emits), the outputs, the initial values, the switches, the resets and the
//! split G = S + U Wᵀ — into `model_dsl::expr::Tape`s reading the plan's parameter-only cache
//! as inputs ([`Parameters`], prepared once per parameter set), and evaluates them on plain
//! slices. It knows nothing of the runtime: Jacobians are value slices in the order of the
//! pattern ([`Interpreter::pattern`], compressed sparse columns), and the adapter to
//! `runtime::DaeModel` lives in the `models` crate.

use std::cell::{Cell, RefCell, RefMut};
use std::collections::BTreeMap;

use model_dsl::expr::{ExprId, SymId, Tape};
use model_dsl::mechanics::System;

use crate::jacobian::Entry;
use crate::plan::Plan;

/// A system's residual, Jacobians, outputs and initial values, ready to evaluate.
///
/// Built from the same evaluation plan (`codegen`'s `plan::Plan`) as the generated code, so
/// that both evaluate the same arithmetic: the parameter-only values of the plan's cache are computed once per parameter
/// set ([`Interpreter::prepare`], the generated model's `update_derived`) and read as inputs
/// by the tapes of the residual, the Jacobians, the outputs, the switching functions, the
/// resets and the split G = S + U Wᵀ, whose products of a cached group and other factors are
/// evaluated as that group times the others. Initial values and the crossing times of time
/// switches are computed inline, as in the generated code.
///
/// Every evaluation takes the prepared [`Parameters`] explicitly, so one interpreter serves
/// any parameter set. Evaluations reuse the interpreter's own scratch space (a `RefCell`, so
/// an interpreter is not `Sync`, like its modes); they never panic on wrong slice lengths
/// but fill the output with NaN.
#[derive(Clone, Debug)]
pub struct Interpreter {
    param_defaults: Vec<f64>,
    /// The number of outputs.
    n_outputs: usize,
    /// The layout of the values a tape reads: every symbol of the plan's pool (time, c_j,
    /// each parameter, each state's y and yp, the modes, …), then the cached values from
    /// `cache_base` on.
    n_values: usize,
    cache_base: usize,
    time: SymId,
    c_j: SymId,
    param_syms: Vec<SymId>,
    y_syms: Vec<SymId>,
    yp_syms: Vec<SymId>,
    /// The cached parameter-only values, from the parameters alone.
    derived: Tape,
    residual: Tape,
    outputs: Tape,
    init: Tape,
    /// G's pattern: column pointers and rows (compressed sparse columns).
    col_ptr: Vec<usize>,
    rows: Vec<usize>,
    /// ∂F/∂y's entries then ∂F/∂y′'s: the position in G's pattern of each, how many belong
    /// to ∂F/∂y, and their tape.
    parts: (Vec<usize>, usize, Tape),
    /// G's values in its pattern's order.
    iteration: Tape,
    /// The split G = S + U Wᵀ, when the plan has one.
    low_rank: Option<Split>,
    /// The number of columns of the derivatives with respect to parameters and inputs.
    n_columns: usize,
    /// ∂F/∂(p, u): the (row, column) of every entry and their tape.
    dfdp: (Vec<(usize, usize)>, Tape),
    /// ∂y₀/∂p, likewise (a tape of the parameters alone).
    dy0dp: (Vec<(usize, usize)>, Tape),
    /// ∂g/∂y's entries, then ∂g/∂y′'s, then ∂g/∂(p, u)'s: where each goes and their tape.
    dg: (Vec<(OutputPart, usize, usize)>, Tape),
    /// The switches of the frozen system: names, mode symbols, the switching functions, and
    /// the (slope, offset) tapes of those affine in time alone.
    switch_names: Vec<String>,
    mode_syms: Vec<SymId>,
    switches: Tape,
    time_switches: Vec<Option<Tape>>,
    /// The current branch of every switch (1, −1 or 0), set through `&self` as the solver
    /// does while it holds the model.
    modes: Vec<Cell<f64>>,
    /// The `when` resets: (switch, mode it fires on, states set, tape of their new values).
    resets: Vec<(usize, i8, Vec<usize>, Tape)>,
    scratch: RefCell<Scratch>,
}

/// A parameter set prepared for evaluation by [`Interpreter::prepare`]: the values, in the
/// order of declaration, and the plan's parameter-only values computed from
/// them.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameters {
    values: Vec<f64>,
    derived: Vec<f64>,
}

impl Parameters {
    /// The parameter values.
    pub fn values(&self) -> &[f64] {
        &self.values
    }
}

/// The shape of the split G = S + U Wᵀ ([`Interpreter::low_rank`]).
#[derive(Clone, Copy, Debug)]
pub struct LowRankShape<'a> {
    /// S's pattern in compressed sparse columns: the column pointers (n + 1 offsets) …
    pub col_ptr: &'a [usize],
    /// … and the row of every entry, column by column, rows ascending.
    pub rows: &'a [usize],
    /// The rank r: the number of columns of U and W.
    pub rank: usize,
}

/// The interpreter's split G = S + U Wᵀ: S's pattern, the rank, and one tape of S's, U's and
/// W's entries in the plan's order (S's entries, then each term's U and W entries), with
/// where each value goes.
#[derive(Clone, Debug)]
struct Split {
    col_ptr: Vec<usize>,
    rows: Vec<usize>,
    rank: usize,
    targets: Vec<Target>,
    tape: Tape,
}

/// Where a value of the split's tape goes.
#[derive(Clone, Copy, Debug)]
enum Target {
    /// Position k of S's values.
    S(usize),
    /// U's or W's entry (row, column).
    U(usize, usize),
    W(usize, usize),
}

/// Which derivative of the outputs an entry belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputPart {
    /// ∂g/∂y.
    State,
    /// ∂g/∂y′.
    Rate,
    /// ∂g/∂(p, u).
    Parameter,
}

/// The space one evaluation works in: the values tapes read, their slots, and the roots'
/// results (each as long as the largest use).
#[derive(Clone, Debug)]
struct Scratch {
    values: Vec<f64>,
    slots: Vec<f64>,
    computed: Vec<f64>,
}

/// Where an evaluation happens: time, the states and rates (`None`: zeros, for the
/// evaluations that take none) and c_j.
#[derive(Clone, Copy)]
struct At<'a> {
    t: f64,
    y: Option<&'a [f64]>,
    yp: Option<&'a [f64]>,
    c_j: f64,
}

impl<'a> At<'a> {
    /// At time `t`, states `y`, rates `yp` and coefficient `c_j`.
    fn states(t: f64, y: &'a [f64], yp: &'a [f64], c_j: f64) -> At<'a> {
        At {
            t,
            y: Some(y),
            yp: Some(yp),
            c_j,
        }
    }

    /// t = 0, zero states and rates: an evaluation of parameters alone.
    const NOWHERE: At<'static> = At {
        t: 0.0,
        y: None,
        yp: None,
        c_j: 0.0,
    };
}

impl Interpreter {
    /// Prepares the evaluation of `system` (freezing it and differentiating it symbolically:
    /// its evaluation plan).
    pub fn new(system: &System) -> Interpreter {
        Interpreter::from_plan(&Plan::new(system))
    }

    /// The interpreter backend of `plan`: its expressions compiled into tapes.
    pub(crate) fn from_plan(plan: &Plan) -> Interpreter {
        let system = &plan.system;
        let roots = &plan.roots;
        let jacobians = &plan.jacobians;
        let pool = &jacobians.pool;
        let cache_base = pool.n_symbols();
        // The cached values as inputs past the symbols, and the products of a cached group
        // and other factors as that group times the others.
        let inputs: BTreeMap<ExprId, usize> = plan
            .cache
            .values
            .iter()
            .enumerate()
            .map(|(k, &e)| (e, cache_base + k))
            .collect();
        let regrouped: BTreeMap<ExprId, Vec<ExprId>> = plan
            .cache
            .split
            .iter()
            .map(|(&n, (group, rest))| (n, std::iter::once(*group).chain(rest.clone()).collect()))
            .collect();
        let hot = |roots: &[ExprId]| Tape::with_inputs(pool, roots, &inputs, &regrouped);
        let plain = |roots: &[ExprId]| Tape::new(pool, roots);
        let position = |e: &Entry| {
            jacobians
                .position(e.row, e.col)
                .expect("∂F/∂y and ∂F/∂y′ lie within the pattern of G")
        };
        let part_entries = || jacobians.dfdy.iter().chain(&jacobians.dfdyp);
        let part_roots: Vec<ExprId> = part_entries().map(|e| e.expr).collect();
        let parts = (
            part_entries().map(position).collect(),
            jacobians.dfdy.len(),
            hot(&part_roots),
        );
        let (col_ptr, rows) = jacobians.pattern(system.states.len());
        let iteration: Vec<ExprId> = jacobians.iteration.iter().map(|e| e.expr).collect();
        let low_rank = plan.low_rank.as_ref().map(|split| {
            let order = split.s_order();
            let (col_ptr, rows) =
                crate::jacobian::compressed_columns(system.states.len(), order.iter().copied());
            let mut targets: Vec<Target> = split
                .s
                .iter()
                .map(|e| {
                    let k = order
                        .binary_search_by_key(&(e.col, e.row), |&(row, col)| (col, row))
                        .expect("every entry of S is in its pattern");
                    Target::S(k)
                })
                .collect();
            for (k, term) in split.terms.iter().enumerate() {
                targets.extend(term.u.iter().map(|&(row, _)| Target::U(row, k)));
                targets.extend(term.w.iter().map(|&(state, _)| Target::W(state, k)));
            }
            Split {
                col_ptr,
                rows,
                rank: split.terms.len(),
                targets,
                tape: hot(&split.roots()),
            }
        });
        let time_switches: Vec<Option<Tape>> = roots
            .time_switches
            .iter()
            .map(|ab| ab.map(|(a, b)| plain(&[a, b])))
            .collect();
        let resets: Vec<(usize, i8, Vec<usize>, Tape)> = roots
            .resets
            .iter()
            .map(|r| (r.switch, r.on_mode, r.targets.clone(), hot(&r.values)))
            .collect();
        let derivatives = &plan.parameters;
        let places = |entries: &[Entry]| entries.iter().map(|e| (e.row, e.col)).collect();
        let exprs = |entries: &[Entry]| entries.iter().map(|e| e.expr).collect::<Vec<_>>();
        let dfdp = (places(&derivatives.dfdp), hot(&exprs(&derivatives.dfdp)));
        let dy0dp = (
            places(&derivatives.dy0dp),
            plain(&exprs(&derivatives.dy0dp)),
        );
        let output_parts = [
            (OutputPart::State, &derivatives.dgdy),
            (OutputPart::Rate, &derivatives.dgdyp),
            (OutputPart::Parameter, &derivatives.dgdp),
        ];
        let dg_places = output_parts
            .iter()
            .flat_map(|&(part, entries)| entries.iter().map(move |e| (part, e.row, e.col)))
            .collect();
        let dg_exprs: Vec<ExprId> = output_parts
            .iter()
            .flat_map(|&(_, entries)| exprs(entries))
            .collect();
        let dg = (dg_places, hot(&dg_exprs));
        let derived = plain(&plan.cache.values);
        let residual = hot(&roots.residuals);
        let outputs = hot(&roots.outputs);
        let init = plain(&roots.inits);
        let switches = hot(&roots.switches);
        let iteration = hot(&iteration);
        let mut tapes = vec![
            &derived, &residual, &outputs, &init, &switches, &iteration, &parts.2, &dfdp.1,
            &dy0dp.1, &dg.1,
        ];
        tapes.extend(time_switches.iter().flatten());
        tapes.extend(resets.iter().map(|r| &r.3));
        tapes.extend(low_rank.iter().map(|s| &s.tape));
        let n_slots = tapes.iter().map(|t| t.n_slots()).max().unwrap_or(0);
        let n_computed = tapes.iter().map(|t| t.n_roots()).max().unwrap_or(0);
        let n_values = cache_base + plan.cache.values.len();
        let scratch = RefCell::new(Scratch {
            values: vec![0.0; n_values],
            slots: vec![0.0; n_slots],
            computed: vec![0.0; n_computed],
        });
        Interpreter {
            scratch,
            resets,
            switch_names: system.switches.iter().map(|s| s.name.clone()).collect(),
            mode_syms: system.switches.iter().map(|s| s.mode).collect(),
            switches,
            time_switches,
            modes: system.switches.iter().map(|_| Cell::new(1.0)).collect(),
            param_defaults: system.params.iter().map(|p| p.value).collect(),
            n_outputs: system.outputs.len(),
            n_values,
            cache_base,
            time: system.time,
            c_j: jacobians.c_j,
            param_syms: system.params.iter().map(|p| p.sym).collect(),
            y_syms: system.states.iter().map(|s| s.y).collect(),
            yp_syms: system.states.iter().map(|s| s.yp).collect(),
            derived,
            residual,
            outputs,
            init,
            parts,
            iteration,
            low_rank,
            n_columns: derivatives.n_columns,
            dfdp,
            dy0dp,
            dg,
            col_ptr,
            rows,
        }
    }

    /// The number of states (and equations).
    pub fn n_states(&self) -> usize {
        self.y_syms.len()
    }

    /// The number of parameters.
    pub fn n_params(&self) -> usize {
        self.param_syms.len()
    }

    /// The number of outputs.
    pub fn n_outputs(&self) -> usize {
        self.n_outputs
    }

    /// The number of columns of the derivatives with respect to parameters and inputs: the
    /// parameters, then the inputs (see `runtime::ParameterJacobian`).
    pub fn n_parameter_columns(&self) -> usize {
        self.n_columns
    }

    /// Evaluates ∂F/∂(p, u) at (t, y, y′), passing every structurally non-zero entry to
    /// `set(row, column, value)` (the caller zeroes the rest); `false`, with nothing passed,
    /// when a slice has the wrong length.
    pub fn parameter_derivatives(
        &self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        parameters: &Parameters,
        mut set: impl FnMut(usize, usize, f64),
    ) -> bool {
        let (places, tape) = &self.dfdp;
        let Some(values) = self.evaluate(tape, At::states(t, y, yp, 0.0), parameters) else {
            return false;
        };
        for (&(row, col), &v) in places.iter().zip(values.iter()) {
            set(row, col, v);
        }
        true
    }

    /// Evaluates ∂y₀/∂p, as [`Interpreter::parameter_derivatives`] does ∂F/∂(p, u).
    pub fn initial_state_derivatives(
        &self,
        parameters: &Parameters,
        mut set: impl FnMut(usize, usize, f64),
    ) -> bool {
        let (places, tape) = &self.dy0dp;
        let Some(values) = self.evaluate(tape, At::NOWHERE, parameters) else {
            return false;
        };
        for (&(row, col), &v) in places.iter().zip(values.iter()) {
            set(row, col, v);
        }
        true
    }

    /// Evaluates the outputs' ∂g/∂y, ∂g/∂y′ and ∂g/∂(p, u) at (t, y, y′), passing every
    /// structurally non-zero entry to `set(part, output, column, value)`.
    pub fn output_derivatives(
        &self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        parameters: &Parameters,
        mut set: impl FnMut(OutputPart, usize, usize, f64),
    ) -> bool {
        let (places, tape) = &self.dg;
        let Some(values) = self.evaluate(tape, At::states(t, y, yp, 0.0), parameters) else {
            return false;
        };
        for (&(part, row, col), &v) in places.iter().zip(values.iter()) {
            set(part, row, col, v);
        }
        true
    }

    /// The parameter values of the model file.
    pub fn param_defaults(&self) -> &[f64] {
        &self.param_defaults
    }

    /// The structural non-zeros of G = ∂F/∂y + c_j·∂F/∂y′ in compressed sparse columns: the
    /// column pointers (n + 1 offsets) and the row of every entry, column by column, rows
    /// ascending. The Jacobians' values are written in this order.
    pub fn pattern(&self) -> (&[usize], &[usize]) {
        (&self.col_ptr, &self.rows)
    }

    /// The number of instructions of the residual's tape and of the iteration matrix's tape
    /// (G's values with c_j as a symbol): the size of one evaluation of each, for the
    /// measurements of the benchmarks.
    pub fn tape_sizes(&self) -> (usize, usize) {
        (self.residual.n_slots(), self.iteration.n_slots())
    }

    /// The shape of the split G = S + U Wᵀ when the plan has one (see `runtime::LowRank`):
    /// S's pattern and the rank.
    pub fn low_rank(&self) -> Option<LowRankShape<'_>> {
        self.low_rank.as_ref().map(|split| LowRankShape {
            col_ptr: &split.col_ptr,
            rows: &split.rows,
            rank: split.rank,
        })
    }

    /// The parameter values `p` (in the order of declaration) prepared for
    /// evaluation: the plan's parameter-only values computed from them, once. With the wrong
    /// number of values, every evaluation with them writes NaN.
    pub fn prepare(&self, p: &[f64]) -> Parameters {
        let mut parameters = Parameters {
            values: p.to_vec(),
            derived: vec![0.0; self.n_values - self.cache_base],
        };
        let derived = self
            .evaluate(&self.derived, At::NOWHERE, &parameters)
            .map(|values| values.to_vec());
        parameters.derived = derived.unwrap_or_default();
        parameters
    }

    /// Evaluates `tape` at `at` with `parameters` into the scratch space; the roots' values,
    /// or `None` when a slice has the wrong length.
    fn evaluate(
        &self,
        tape: &Tape,
        at: At<'_>,
        parameters: &Parameters,
    ) -> Option<RefMut<'_, [f64]>> {
        let n = self.n_states();
        let wrong = |v: Option<&[f64]>| v.is_some_and(|v| v.len() != n);
        if wrong(at.y)
            || wrong(at.yp)
            || parameters.values.len() != self.n_params()
            || parameters.derived.len() != self.n_values - self.cache_base
        {
            return None;
        }
        let mut scratch = self.scratch.borrow_mut();
        let Scratch {
            values,
            slots,
            computed,
        } = &mut *scratch;
        values[self.time.index()] = at.t;
        values[self.c_j.index()] = at.c_j;
        for (s, &v) in self.param_syms.iter().zip(&parameters.values) {
            values[s.index()] = v;
        }
        for (k, (y, yp)) in self.y_syms.iter().zip(&self.yp_syms).enumerate() {
            values[y.index()] = at.y.map_or(0.0, |y| y[k]);
            values[yp.index()] = at.yp.map_or(0.0, |yp| yp[k]);
        }
        for (s, m) in self.mode_syms.iter().zip(&self.modes) {
            values[s.index()] = m.get();
        }
        values[self.cache_base..].copy_from_slice(&parameters.derived);
        tape.eval(
            values,
            &mut slots[..tape.n_slots()],
            &mut computed[..tape.n_roots()],
        );
        let n_roots = tape.n_roots();
        Some(RefMut::map(scratch, |s| &mut s.computed[..n_roots]))
    }

    /// Evaluates `tape` into `out`, or fills `out` with NaN when a slice has the wrong length.
    fn write(&self, tape: &Tape, at: At<'_>, parameters: &Parameters, out: &mut [f64]) {
        match self.evaluate(tape, at, parameters) {
            Some(values) if out.len() == values.len() => out.copy_from_slice(&values),
            _ => out.fill(f64::NAN),
        }
    }

    /// The switches (discontinuities on frozen branches), by name.
    pub fn switch_names(&self) -> &[String] {
        &self.switch_names
    }

    /// Selects the branch of every switch (1, −1 or 0; see `runtime::DaeModel::set_modes`).
    pub fn set_modes(&self, modes: &[i8]) {
        for (cell, &mode) in self.modes.iter().zip(modes) {
            cell.set(f64::from(mode.signum()));
        }
    }

    /// Evaluates the switching functions into `out` (length: the number of switches).
    pub fn switching_functions(
        &self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        parameters: &Parameters,
        out: &mut [f64],
    ) {
        let at = At::states(t, y, yp, 0.0);
        self.write(&self.switches, at, parameters, out);
    }

    /// Applies the `when` resets of switch `switch_idx` taking `mode` at time `t` to `y`
    /// (values computed from `y` before any is set); whether any applied.
    pub fn reset(
        &self,
        switch_idx: usize,
        mode: i8,
        t: f64,
        y: &mut [f64],
        parameters: &Parameters,
    ) -> bool {
        let mut applied = false;
        for (k, on, targets, tape) in &self.resets {
            if *k == switch_idx && *on == mode {
                let at = At {
                    t,
                    y: Some(y),
                    yp: None,
                    c_j: 0.0,
                };
                let Some(new) = self.evaluate(tape, at, parameters) else {
                    return false;
                };
                for (&state, &v) in targets.iter().zip(new.iter()) {
                    y[state] = v;
                }
                applied = true;
            }
        }
        applied
    }

    /// For a switch affine in time alone, its crossing time and slope for the parameters.
    pub fn time_switch(&self, switch_idx: usize, parameters: &Parameters) -> Option<(f64, f64)> {
        let tape = self.time_switches.get(switch_idx)?.as_ref()?;
        let ab = self.evaluate(tape, At::NOWHERE, parameters)?;
        let crossing = -ab[1] / ab[0];
        (ab[0] != 0.0 && crossing.is_finite()).then_some((crossing, ab[0]))
    }

    /// Evaluates F(t, y, y′; p) into `out` (length `n_states`).
    pub fn residual(
        &self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        parameters: &Parameters,
        out: &mut [f64],
    ) {
        let at = At::states(t, y, yp, 0.0);
        self.write(&self.residual, at, parameters, out);
    }

    /// Evaluates the outputs into `out` (length `n_outputs`).
    pub fn outputs(&self, t: f64, y: &[f64], yp: &[f64], parameters: &Parameters, out: &mut [f64]) {
        let at = At::states(t, y, yp, 0.0);
        self.write(&self.outputs, at, parameters, out);
    }

    /// Writes y(t₀) for the parameters into `y0` (length `n_states`).
    pub fn initial_state(&self, parameters: &Parameters, y0: &mut [f64]) {
        self.write(&self.init, At::NOWHERE, parameters, y0);
    }

    /// Writes ∂F/∂y and ∂F/∂y′ in the order of [`Interpreter::pattern`] (every value
    /// written, zeros included).
    pub fn jacobian_parts(
        &self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        parameters: &Parameters,
        dfdy: &mut [f64],
        dfdyp: &mut [f64],
    ) {
        let nnz = self.rows.len();
        let at = At::states(t, y, yp, 0.0);
        let (positions, n_dfdy, tape) = &self.parts;
        match self.evaluate(tape, at, parameters) {
            Some(values) if dfdy.len() == nnz && dfdyp.len() == nnz => {
                dfdy.fill(0.0);
                dfdyp.fill(0.0);
                for (i, (&k, &v)) in positions.iter().zip(values.iter()).enumerate() {
                    if i < *n_dfdy {
                        dfdy[k] = v;
                    } else {
                        dfdyp[k] = v;
                    }
                }
            }
            _ => {
                dfdy.fill(f64::NAN);
                dfdyp.fill(f64::NAN);
            }
        }
    }

    /// Writes the values of G = ∂F/∂y + c_j·∂F/∂y′ in the order of [`Interpreter::pattern`].
    pub fn jacobian(
        &self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        parameters: &Parameters,
        c_j: f64,
        g: &mut [f64],
    ) {
        let at = At::states(t, y, yp, c_j);
        self.write(&self.iteration, at, parameters, g);
    }

    /// Writes the split G = S + U Wᵀ (see [`Interpreter::low_rank`]): S's values in the
    /// order of its pattern into `s`, and every entry (row, column) of U and W, zeros
    /// included, through `u` and `w` (which must not evaluate this interpreter: its scratch
    /// space is in use). Without a split, or with a slice of the wrong length, `s` and every
    /// entry of U and W (n × r) are NaN.
    #[allow(clippy::too_many_arguments)]
    pub fn split_values(
        &self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        parameters: &Parameters,
        c_j: f64,
        s: &mut [f64],
        mut u: impl FnMut(usize, usize, f64),
        mut w: impl FnMut(usize, usize, f64),
    ) {
        let n = self.n_states();
        let rank = self.low_rank.as_ref().map_or(0, |split| split.rank);
        let mut fill = |value: f64, s: &mut [f64]| {
            s.fill(value);
            for (i, k) in (0..n).flat_map(|i| (0..rank).map(move |k| (i, k))) {
                u(i, k, value);
                w(i, k, value);
            }
        };
        let at = At::states(t, y, yp, c_j);
        let Some(split) = &self.low_rank else {
            return fill(f64::NAN, s);
        };
        match self.evaluate(&split.tape, at, parameters) {
            Some(values) if s.len() == split.rows.len() => {
                fill(0.0, s);
                for (target, &v) in split.targets.iter().zip(values.iter()) {
                    match *target {
                        Target::S(k) => s[k] = v,
                        Target::U(row, col) => u(row, col, v),
                        Target::W(row, col) => w(row, col, v),
                    }
                }
            }
            _ => fill(f64::NAN, s),
        }
    }
}
