//! Test models shared by the integration tests of `models`: a hand-written first-order lag
//! with an exact step response, and a test-only interpreted model over `model_dsl`'s expression
//! tapes (used for frms until the registry's compiled models exist).
//!
//! This module must not be used by the library: it is test scaffolding.

#![allow(dead_code, unreachable_pub)]

use std::cell::RefCell;
use std::path::PathBuf;

use model_dsl::expr::Tape;
use runtime::{DaeModel, StateKind};

/// A first-order lag driven by a unit step, and the integral of its output:
/// τ·y₀′ + y₀ − K = 0 and y₁′ − y₀ = 0 from rest, so that
/// y₀(t) = K(1 − e^{−t/τ}) and y₁(t) = K(t − τ(1 − e^{−t/τ})).
/// Outputs: `twice` = 2·y₀ and `gap` = K − y₀. The parameter `fail` makes every residual NaN
/// when it exceeds ½, so that a test can make a case fail on purpose.
pub struct Lag {
    pub tau: f64,
    pub gain: f64,
    pub fail: f64,
}

impl Default for Lag {
    fn default() -> Self {
        Lag {
            tau: 0.1,
            gain: 2.0,
            fail: 0.0,
        }
    }
}

impl Lag {
    /// The exact states at time t.
    pub fn exact(&self, t: f64) -> [f64; 2] {
        let decay = (-t / self.tau).exp();
        [
            self.gain * (1.0 - decay),
            self.gain * (t - self.tau * (1.0 - decay)),
        ]
    }
}

const LAG_PARAMS: [&str; 3] = ["tau", "K", "fail"];

impl DaeModel for Lag {
    fn n_states(&self) -> usize {
        2
    }
    fn state_name(&self, state_idx: usize) -> String {
        ["y", "integral"][state_idx].to_string()
    }
    fn equation_name(&self, eqn_idx: usize) -> String {
        ["lag equation", "integrator"][eqn_idx].to_string()
    }
    fn n_params(&self) -> usize {
        3
    }
    fn param_name(&self, param_idx: usize) -> String {
        LAG_PARAMS[param_idx].to_string()
    }
    fn param(&self, param_idx: usize) -> f64 {
        [self.tau, self.gain, self.fail][param_idx]
    }
    fn set_param(&mut self, param_idx: usize, value: f64) {
        match param_idx {
            0 => self.tau = value,
            1 => self.gain = value,
            _ => self.fail = value,
        }
    }
    fn residual(&self, _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        out[0] = self.tau * yp[0] + y[0] - self.gain;
        out[1] = yp[1] - y[0];
        if self.fail > 0.5 {
            out.fill(f64::NAN);
        }
    }
    fn n_outputs(&self) -> usize {
        2
    }
    fn output_name(&self, output_idx: usize) -> String {
        ["twice", "gap"][output_idx].to_string()
    }
    fn outputs(&self, _t: f64, y: &[f64], _yp: &[f64], out: &mut [f64]) {
        out[0] = 2.0 * y[0];
        out[1] = self.gain - y[0];
    }
}

/// A model file's system evaluated by expression tapes: residuals, outputs and initial values
/// over one vector of symbol values (parameters by their symbol, states by `y`/`yp`, time).
pub struct TapeModel {
    residual_tape: Tape,
    output_tape: Tape,
    init_tape: Tape,
    n_symbols: usize,
    time: usize,
    params: Vec<(String, usize, f64)>,
    states: Vec<(String, usize, usize, bool)>,
    equations: Vec<String>,
    outputs: Vec<String>,
    scratch: RefCell<(Vec<f64>, Vec<f64>)>,
    init_scratch: RefCell<Vec<f64>>,
}

impl TapeModel {
    pub fn compile(source: &str, modes: Option<usize>) -> TapeModel {
        let options = model_dsl::DeriveOptions {
            modes,
            ..model_dsl::DeriveOptions::default()
        };
        let system = match model_dsl::compile(source, &options) {
            Ok(system) => system,
            Err(diagnostics) => panic!("the test model does not compile: {diagnostics:?}"),
        };
        let residuals: Vec<_> = system.equations.iter().map(|e| e.residual).collect();
        let outputs: Vec<_> = system.outputs.iter().map(|o| o.expr).collect();
        let inits: Vec<_> = system.states.iter().map(|s| s.init).collect();
        let residual_tape = Tape::new(&system.pool, &residuals);
        let output_tape = Tape::new(&system.pool, &outputs);
        let init_tape = Tape::new(&system.pool, &inits);
        let n_slots = residual_tape.n_slots().max(output_tape.n_slots());
        TapeModel {
            n_symbols: system.pool.n_symbols(),
            time: system.time.index(),
            params: system
                .params
                .iter()
                .map(|p| (p.name.clone(), p.sym.index(), p.value))
                .collect(),
            states: system
                .states
                .iter()
                .map(|s| (s.name.clone(), s.y.index(), s.yp.index(), s.differential))
                .collect(),
            equations: system.equations.iter().map(|e| e.name.clone()).collect(),
            outputs: system.outputs.iter().map(|o| o.name.clone()).collect(),
            scratch: RefCell::new((vec![0.0; system.pool.n_symbols()], vec![0.0; n_slots])),
            init_scratch: RefCell::new(vec![0.0; init_tape.n_slots()]),
            residual_tape,
            output_tape,
            init_tape,
        }
    }

    fn fill(&self, symbols: &mut [f64], t: f64, y: &[f64], yp: &[f64]) {
        symbols[self.time] = t;
        for &(_, sym, value) in &self.params {
            symbols[sym] = value;
        }
        for (i, &(_, y_sym, yp_sym, _)) in self.states.iter().enumerate() {
            symbols[y_sym] = y[i];
            symbols[yp_sym] = yp[i];
        }
    }
}

impl DaeModel for TapeModel {
    fn n_states(&self) -> usize {
        self.states.len()
    }
    fn state_name(&self, state_idx: usize) -> String {
        self.states[state_idx].0.clone()
    }
    fn equation_name(&self, eqn_idx: usize) -> String {
        self.equations[eqn_idx].clone()
    }
    fn state_kind(&self, state_idx: usize) -> StateKind {
        if self.states[state_idx].3 {
            StateKind::Differential
        } else {
            StateKind::Algebraic
        }
    }
    fn n_params(&self) -> usize {
        self.params.len()
    }
    fn param_name(&self, param_idx: usize) -> String {
        self.params[param_idx].0.clone()
    }
    fn param(&self, param_idx: usize) -> f64 {
        self.params[param_idx].2
    }
    fn set_param(&mut self, param_idx: usize, value: f64) {
        self.params[param_idx].2 = value;
    }
    fn initial_state(&self, _t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        let mut symbols = vec![0.0; self.n_symbols];
        for &(_, sym, value) in &self.params {
            symbols[sym] = value;
        }
        let mut slots = self.init_scratch.borrow_mut();
        self.init_tape.eval(&symbols, &mut slots, y0);
        yp0.fill(0.0);
    }
    fn residual(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        let mut scratch = self.scratch.borrow_mut();
        let (symbols, slots) = &mut *scratch;
        self.fill(symbols, t, y, yp);
        let n = self.residual_tape.n_slots();
        self.residual_tape.eval(symbols, &mut slots[..n], out);
    }
    fn n_outputs(&self) -> usize {
        self.outputs.len()
    }
    fn output_name(&self, output_idx: usize) -> String {
        self.outputs[output_idx].clone()
    }
    fn outputs(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        let mut scratch = self.scratch.borrow_mut();
        let (symbols, slots) = &mut *scratch;
        self.fill(symbols, t, y, yp);
        let n = self.output_tape.n_slots();
        self.output_tape.eval(symbols, &mut slots[..n], out);
    }
}

/// The shipped frms model file.
pub fn frms_source() -> String {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("frms.lm");
    std::fs::read_to_string(&path).expect("models/frms.lm is part of the repository")
}

/// A fresh empty directory under the target directory's temporary area, removed on drop.
pub struct TestDir(pub PathBuf);

impl TestDir {
    pub fn new(name: &str) -> TestDir {
        let dir = std::env::temp_dir().join(format!("lmc-test-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("a temporary directory");
        TestDir(dir)
    }
    pub fn path(&self) -> &std::path::Path {
        &self.0
    }
}

/// The names of a directory's entries (hidden ones included), sorted.
pub fn entries(dir: &std::path::Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("the directory exists")
        .map(|e| {
            e.expect("an entry")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    names.sort();
    names
}

impl Drop for TestDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
