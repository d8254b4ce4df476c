//! An interpreted model: a [`DaeModel`] that evaluates a compiled [`System`] with the
//! expression pool's [`Tape`], and its iteration matrix from symbolic derivatives of the
//! residuals evaluated on a second tape.
//!
//! This is the stand-in for generated code until `codegen` is merged, and the independent
//! evaluation the hand-written model is checked against. It knows the `System` contract (states
//! own `y`/`yp` symbols, parameters `sym`, time `time`) and nothing of the model language.

use std::cell::RefCell;

use model_dsl::System;
use model_dsl::expr::Tape;
use runtime::{DaeModel, Jacobian, Pattern, StateKind};

/// A structurally non-zero entry of G: (row, column, slot of ∂F/∂y or `None`, slot of ∂F/∂y′
/// or `None`), slots indexing the Jacobian tape's roots.
type Entry = (usize, usize, Option<usize>, Option<usize>);

/// A compiled system evaluated by tapes.
#[derive(Debug)]
pub struct TapeModel {
    n: usize,
    names: Vec<String>,
    differential: Vec<bool>,
    params: Vec<(usize, f64)>,
    time: usize,
    y_syms: Vec<usize>,
    yp_syms: Vec<usize>,
    residual: Tape,
    jacobian: Tape,
    entries: Vec<Entry>,
    scratch: RefCell<Scratch>,
}

/// The evaluation buffers, sized once.
#[derive(Debug)]
struct Scratch {
    values: Vec<f64>,
    residual_slots: Vec<f64>,
    jacobian_slots: Vec<f64>,
    derivatives: Vec<f64>,
}

impl TapeModel {
    /// Compiles the residual tape and differentiates every residual with respect to every
    /// y and y′ symbol for the Jacobian tape.
    pub fn new(system: &System) -> Self {
        let mut pool = system.pool.clone();
        let n = system.states.len();
        let residuals: Vec<_> = system.equations.iter().map(|e| e.residual).collect();
        let residual = Tape::new(&pool, &residuals);
        let mut roots = Vec::new();
        let mut entries = Vec::new();
        for (row, &f) in residuals.iter().enumerate() {
            for (col, s) in system.states.iter().enumerate() {
                let mut slot_of = |sym| {
                    let d = pool.diff(f, sym);
                    (!pool.is_zero(d)).then(|| {
                        roots.push(d);
                        roots.len() - 1
                    })
                };
                let dy = slot_of(s.y);
                let dyp = slot_of(s.yp);
                if dy.is_some() || dyp.is_some() {
                    entries.push((row, col, dy, dyp));
                }
            }
        }
        // Column by column, rows ascending: the pattern's order.
        entries.sort_by_key(|&(row, col, _, _)| (col, row));
        let jacobian = Tape::new(&pool, &roots);
        let scratch = Scratch {
            values: vec![0.0; pool.n_symbols()],
            residual_slots: vec![0.0; residual.n_slots()],
            jacobian_slots: vec![0.0; jacobian.n_slots()],
            derivatives: vec![0.0; jacobian.n_roots()],
        };
        Self {
            n,
            names: system.states.iter().map(|s| s.name.clone()).collect(),
            differential: system.states.iter().map(|s| s.differential).collect(),
            params: system
                .params
                .iter()
                .map(|p| (p.sym.index(), p.value))
                .collect(),
            time: system.time.index(),
            y_syms: system.states.iter().map(|s| s.y.index()).collect(),
            yp_syms: system.states.iter().map(|s| s.yp.index()).collect(),
            residual,
            jacobian,
            entries,
            scratch: RefCell::new(scratch),
        }
    }

    /// The number of instructions of the residual tape and of the Jacobian tape.
    pub fn tape_sizes(&self) -> (usize, usize) {
        (self.residual.n_slots(), self.jacobian.n_slots())
    }

    /// Loads t, y, y′ and the parameters into the symbol values.
    fn load(&self, values: &mut [f64], t: f64, y: &[f64], yp: &[f64]) {
        for &(sym, value) in &self.params {
            values[sym] = value;
        }
        values[self.time] = t;
        for i in 0..self.n {
            values[self.y_syms[i]] = y[i];
            values[self.yp_syms[i]] = yp[i];
        }
    }
}

impl DaeModel for TapeModel {
    fn n_states(&self) -> usize {
        self.n
    }

    fn state_name(&self, state_idx: usize) -> String {
        self.names[state_idx].clone()
    }

    fn state_kind(&self, state_idx: usize) -> StateKind {
        if self.differential[state_idx] {
            StateKind::Differential
        } else {
            StateKind::Algebraic
        }
    }

    fn residual(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        let mut scratch = self.scratch.borrow_mut();
        let Scratch {
            values,
            residual_slots,
            ..
        } = &mut *scratch;
        self.load(values, t, y, yp);
        self.residual.eval(values, residual_slots, out);
    }

    fn jacobian(&self) -> Option<&dyn Jacobian> {
        Some(self)
    }
}

impl Jacobian for TapeModel {
    fn pattern(&self) -> Pattern {
        Pattern::from_entries(self.n, self.entries.iter().map(|&(r, c, _, _)| (r, c)))
            .expect("entries of the system's states")
    }

    fn values(&self, t: f64, y: &[f64], yp: &[f64], c_j: f64, out: &mut [f64]) {
        let mut scratch = self.scratch.borrow_mut();
        let Scratch {
            values,
            jacobian_slots,
            derivatives,
            ..
        } = &mut *scratch;
        self.load(values, t, y, yp);
        self.jacobian.eval(values, jacobian_slots, derivatives);
        for (slot, &(_, _, dy, dyp)) in out.iter_mut().zip(&self.entries) {
            let dy = dy.map_or(0.0, |s| derivatives[s]);
            let dyp = dyp.map_or(0.0, |s| derivatives[s]);
            *slot = dy + c_j * dyp;
        }
    }
}
