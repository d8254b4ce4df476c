//! Evaluating a system without compiling it: the reference that generated code is tested
//! against, and the slower path for model files that are not built in.
//!
//! This module owns [`Interpreter`], which compiles the residual, the symbolic Jacobians (the
//! very expressions that `generate` emits, from `jacobian`), the outputs and the initial
//! values into `model_dsl::expr::Tape`s and evaluates them on plain slices. It knows nothing
//! of the runtime: Jacobians are value slices in the order of the pattern
//! ([`Interpreter::pattern`], compressed sparse columns), and the adapter to
//! `runtime::DaeModel` lives in the `models` crate.

use std::cell::Cell;

use model_dsl::expr::{ExprId, SymId, Tape};
use model_dsl::mechanics::System;

use crate::jacobian::{Entry, Jacobians};

/// A system's residual, Jacobians, outputs and initial values, ready to evaluate.
///
/// Every evaluation takes the parameter values `p` explicitly (in the order of
/// [`Interpreter::param_names`]), so one interpreter serves any parameter set. Evaluations
/// allocate their scratch space (this is the slow path); they never panic on wrong slice
/// lengths but fill the output with NaN.
#[derive(Clone, Debug)]
pub struct Interpreter {
    name: String,
    description: Option<String>,
    state_names: Vec<String>,
    equation_names: Vec<String>,
    output_names: Vec<String>,
    param_names: Vec<String>,
    param_defaults: Vec<f64>,
    differential: Vec<bool>,
    /// The symbol layout: time, c_j, each parameter, each state's y and yp.
    n_symbols: usize,
    time: SymId,
    c_j: SymId,
    param_syms: Vec<SymId>,
    y_syms: Vec<SymId>,
    yp_syms: Vec<SymId>,
    residual: Tape,
    outputs: Tape,
    init: Tape,
    /// G's pattern: column pointers and rows (compressed sparse columns).
    col_ptr: Vec<usize>,
    rows: Vec<usize>,
    /// ∂F/∂y and ∂F/∂y′: the position in G's pattern of each entry, and their tape.
    dfdy: (Vec<usize>, Tape),
    dfdyp: (Vec<usize>, Tape),
    /// G's values in its pattern's order.
    iteration: Tape,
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
}

impl Interpreter {
    /// Prepares the evaluation of `system` (differentiating it symbolically).
    pub fn new(system: &System) -> Interpreter {
        // The frozen form, as the generated code: discontinuities on their modes' branches.
        let system = &system.frozen();
        let jacobians = Jacobians::new(system);
        let pool = &jacobians.pool;
        let tape = |roots: &[ExprId]| Tape::new(pool, roots);
        let entries = |list: &[Entry]| {
            let positions = list
                .iter()
                .map(|e| {
                    jacobians
                        .position(e.row, e.col)
                        .expect("∂F/∂y and ∂F/∂y′ lie within the pattern of G")
                })
                .collect();
            let roots: Vec<ExprId> = list.iter().map(|e| e.expr).collect();
            (positions, Tape::new(pool, &roots))
        };
        let (col_ptr, rows) = jacobians.pattern(system.states.len());
        let iteration: Vec<ExprId> = jacobians.iteration.iter().map(|e| e.expr).collect();
        let residuals: Vec<ExprId> = system.equations.iter().map(|e| e.residual).collect();
        let outputs: Vec<ExprId> = system.outputs.iter().map(|o| o.expr).collect();
        let inits: Vec<ExprId> = system.states.iter().map(|s| s.init).collect();
        let functions: Vec<ExprId> = system.switches.iter().map(|s| s.function).collect();
        // The pool of `jacobians` is a copy of the system's, so the switches' expressions
        // mean the same there; time-affine parts are taped from the system's own pool.
        let time_switches = system
            .switches
            .iter()
            .map(|s| s.time_affine.map(|(a, b)| Tape::new(&system.pool, &[a, b])))
            .collect();
        let resets = system
            .switches
            .iter()
            .enumerate()
            .flat_map(|(k, s)| {
                s.resets.iter().map(move |r| {
                    let targets = r.assignments.iter().map(|&(state, _)| state).collect();
                    let values: Vec<ExprId> = r.assignments.iter().map(|&(_, v)| v).collect();
                    (k, r.on_mode, targets, Tape::new(&system.pool, &values))
                })
            })
            .collect();
        Interpreter {
            resets,
            switch_names: system.switches.iter().map(|s| s.name.clone()).collect(),
            mode_syms: system.switches.iter().map(|s| s.mode).collect(),
            switches: tape(&functions),
            time_switches,
            modes: system.switches.iter().map(|_| Cell::new(1.0)).collect(),
            name: system.name.clone(),
            description: system.description.clone(),
            state_names: system.states.iter().map(|s| s.name.clone()).collect(),
            equation_names: system.equations.iter().map(|e| e.name.clone()).collect(),
            output_names: system.outputs.iter().map(|o| o.name.clone()).collect(),
            param_names: system.params.iter().map(|p| p.name.clone()).collect(),
            param_defaults: system.params.iter().map(|p| p.value).collect(),
            differential: system.states.iter().map(|s| s.differential).collect(),
            n_symbols: pool.n_symbols(),
            time: system.time,
            c_j: jacobians.c_j,
            param_syms: system.params.iter().map(|p| p.sym).collect(),
            y_syms: system.states.iter().map(|s| s.y).collect(),
            yp_syms: system.states.iter().map(|s| s.yp).collect(),
            residual: tape(&residuals),
            outputs: tape(&outputs),
            init: tape(&inits),
            dfdy: entries(&jacobians.dfdy),
            dfdyp: entries(&jacobians.dfdyp),
            iteration: tape(&iteration),
            col_ptr,
            rows,
        }
    }

    /// The model's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The model's description.
    pub fn description(&self) -> Option<&str> {
        self.description.as_deref()
    }

    /// The number of states (and equations).
    pub fn n_states(&self) -> usize {
        self.state_names.len()
    }

    /// The number of parameters.
    pub fn n_params(&self) -> usize {
        self.param_names.len()
    }

    /// The number of outputs.
    pub fn n_outputs(&self) -> usize {
        self.output_names.len()
    }

    /// The states, in the order of y.
    pub fn state_names(&self) -> &[String] {
        &self.state_names
    }

    /// The equations, in the order of the residual.
    pub fn equation_names(&self) -> &[String] {
        &self.equation_names
    }

    /// The outputs.
    pub fn output_names(&self) -> &[String] {
        &self.output_names
    }

    /// The parameters, in declaration order (the order of `p`).
    pub fn param_names(&self) -> &[String] {
        &self.param_names
    }

    /// The parameter values of the model file.
    pub fn param_defaults(&self) -> &[f64] {
        &self.param_defaults
    }

    /// Whether each state is differential (its rate appears in the residual).
    pub fn differential(&self) -> &[bool] {
        &self.differential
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

    /// The symbol values for one evaluation, or `None` when a slice has the wrong length.
    fn symbols(&self, t: f64, y: &[f64], yp: &[f64], p: &[f64], c_j: f64) -> Option<Vec<f64>> {
        let n = self.n_states();
        if y.len() != n || yp.len() != n || p.len() != self.n_params() {
            return None;
        }
        let mut values = vec![0.0; self.n_symbols];
        values[self.time.index()] = t;
        values[self.c_j.index()] = c_j;
        for (s, &v) in self.param_syms.iter().zip(p) {
            values[s.index()] = v;
        }
        for (s, &v) in self.y_syms.iter().zip(y) {
            values[s.index()] = v;
        }
        for (s, &v) in self.yp_syms.iter().zip(yp) {
            values[s.index()] = v;
        }
        for (s, m) in self.mode_syms.iter().zip(&self.modes) {
            values[s.index()] = m.get();
        }
        Some(values)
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
    pub fn switching_functions(&self, t: f64, y: &[f64], yp: &[f64], p: &[f64], out: &mut [f64]) {
        match self.symbols(t, y, yp, p, 0.0) {
            Some(values) if out.len() == self.switch_names.len() => {
                run(&self.switches, &values, out);
            }
            _ => out.fill(f64::NAN),
        }
    }

    /// Applies the `when` resets of switch `switch_idx` taking `mode` at time `t` to `y`
    /// (values computed from `y` before any is set); whether any applied.
    pub fn reset(&self, switch_idx: usize, mode: i8, t: f64, y: &mut [f64], p: &[f64]) -> bool {
        let n = self.n_states();
        let zeros = vec![0.0; n];
        let Some(values) = self.symbols(t, y, &zeros, p, 0.0) else {
            return false;
        };
        let mut applied = false;
        for (k, on, targets, tape) in &self.resets {
            if *k == switch_idx && *on == mode {
                let mut new = vec![0.0; targets.len()];
                run(tape, &values, &mut new);
                for (&state, v) in targets.iter().zip(new) {
                    y[state] = v;
                }
                applied = true;
            }
        }
        applied
    }

    /// For a switch affine in time alone, its crossing time and slope for the parameters `p`.
    pub fn time_switch(&self, switch_idx: usize, p: &[f64]) -> Option<(f64, f64)> {
        let tape = self.time_switches.get(switch_idx)?.as_ref()?;
        let n = self.n_states();
        let zeros = vec![0.0; n];
        let values = self.symbols(0.0, &zeros, &zeros, p, 0.0)?;
        let mut ab = [0.0; 2];
        run(tape, &values, &mut ab);
        let crossing = -ab[1] / ab[0];
        (ab[0] != 0.0 && crossing.is_finite()).then_some((crossing, ab[0]))
    }

    /// Evaluates F(t, y, y′; p) into `out` (length `n_states`).
    pub fn residual(&self, t: f64, y: &[f64], yp: &[f64], p: &[f64], out: &mut [f64]) {
        match self.symbols(t, y, yp, p, 0.0) {
            Some(values) if out.len() == self.n_states() => run(&self.residual, &values, out),
            _ => out.fill(f64::NAN),
        }
    }

    /// Evaluates the outputs into `out` (length `n_outputs`).
    pub fn outputs(&self, t: f64, y: &[f64], yp: &[f64], p: &[f64], out: &mut [f64]) {
        match self.symbols(t, y, yp, p, 0.0) {
            Some(values) if out.len() == self.n_outputs() => run(&self.outputs, &values, out),
            _ => out.fill(f64::NAN),
        }
    }

    /// Writes y(t₀) for the parameter values `p` into `y0` (length `n_states`).
    pub fn initial_state(&self, p: &[f64], y0: &mut [f64]) {
        let n = self.n_states();
        let zeros = vec![0.0; n];
        match self.symbols(0.0, &zeros, &zeros, p, 0.0) {
            Some(values) if y0.len() == n => run(&self.init, &values, y0),
            _ => y0.fill(f64::NAN),
        }
    }

    /// Writes ∂F/∂y and ∂F/∂y′ in the order of [`Interpreter::pattern`] (every value
    /// written, zeros included).
    pub fn jacobian_parts(
        &self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        p: &[f64],
        dfdy: &mut [f64],
        dfdyp: &mut [f64],
    ) {
        let nnz = self.rows.len();
        match self.symbols(t, y, yp, p, 0.0) {
            Some(values) if dfdy.len() == nnz && dfdyp.len() == nnz => {
                scatter(&self.dfdy, &values, dfdy);
                scatter(&self.dfdyp, &values, dfdyp);
            }
            _ => {
                dfdy.fill(f64::NAN);
                dfdyp.fill(f64::NAN);
            }
        }
    }

    /// Writes the values of G = ∂F/∂y + c_j·∂F/∂y′ in the order of [`Interpreter::pattern`].
    pub fn jacobian(&self, t: f64, y: &[f64], yp: &[f64], p: &[f64], c_j: f64, g: &mut [f64]) {
        match self.symbols(t, y, yp, p, c_j) {
            Some(values) if g.len() == self.rows.len() => run(&self.iteration, &values, g),
            _ => g.fill(f64::NAN),
        }
    }
}

fn run(tape: &Tape, values: &[f64], out: &mut [f64]) {
    let mut slots = vec![0.0; tape.n_slots()];
    tape.eval(values, &mut slots, out);
}

/// Evaluates the entries of a sub-pattern of G and writes them at their positions in G's
/// order, zeros elsewhere.
fn scatter(entries: &(Vec<usize>, Tape), values: &[f64], out: &mut [f64]) {
    let (positions, tape) = entries;
    let mut computed = vec![0.0; positions.len()];
    run(tape, values, &mut computed);
    out.fill(0.0);
    for (&k, v) in positions.iter().zip(computed) {
        out[k] = v;
    }
}
