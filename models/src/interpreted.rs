//! Running a model file that is not built in: [`InterpretedModel`] implements
//! `runtime::DaeModel`, `runtime::Jacobian`, `runtime::LowRankJacobian` and
//! `runtime::ParameterJacobian` over
//! `codegen::interpret::Interpreter`; it is the one adapter from a `System` to the solver's
//! contract (the tests and benchmarks use it too).
//!
//! This is the slower path (every evaluation walks expression tapes), reported as such by
//! `lmc`; it evaluates the same plan as the compiled code: the same residual, symbolic
//! Jacobians, parameter-only cache and split G = S + U Wᵀ. The model holds its parameters
//! prepared (`codegen::interpret::Parameters`, the cache computed from them), and
//! `set_param` prepares them again, as the generated model's `update_derived`. This module
//! knows nothing of the model language beyond the `System` it is given, and nothing of the
//! solver beyond the `DaeModel` contract.

use codegen::interpret::{Interpreter, OutputPart, Parameters};
use faer::MatMut;
use model_dsl::mechanics::System;
use runtime::{
    DaeModel, InputInfo, Jacobian, LowRank, LowRankJacobian, LowRankParts, ModelInfo, OutputInfo,
    ParameterInfo, ParameterJacobian, Pattern, StateInfo, StateKind,
};

/// A model evaluated by the interpreter, with its own parameter values.
#[derive(Clone, Debug)]
pub struct InterpretedModel {
    interpreter: Interpreter,
    parameters: Parameters,
    info: ModelInfo,
}

impl InterpretedModel {
    /// The model of `system`, with the parameter values of its model file.
    pub fn new(system: &System) -> InterpretedModel {
        let interpreter = Interpreter::new(system);
        let parameters = interpreter.prepare(interpreter.param_defaults());
        let info = info(system, interpreter.switch_names());
        InterpretedModel {
            interpreter,
            parameters,
            info,
        }
    }

    /// The interpreter behind the model.
    pub fn interpreter(&self) -> &Interpreter {
        &self.interpreter
    }

    /// The current parameter values, in declaration order.
    pub fn params(&self) -> &[f64] {
        self.parameters.values()
    }
}

/// The description of `system` for the solver and the tools: its names, units, kinds and
/// defaults; `switches` are those of its frozen form (the interpreter's).
fn info(system: &System, switches: &[String]) -> ModelInfo {
    ModelInfo {
        name: system.name.clone(),
        description: system.description.clone().unwrap_or_default(),
        states: system
            .states
            .iter()
            .map(|s| StateInfo {
                name: s.name.clone(),
                unit: s.unit.clone(),
                kind: if s.differential {
                    StateKind::Differential
                } else {
                    StateKind::Algebraic
                },
            })
            .collect(),
        equations: system.equations.iter().map(|e| e.name.clone()).collect(),
        parameters: system
            .params
            .iter()
            .map(|p| ParameterInfo {
                name: p.name.clone(),
                unit: p.unit.clone(),
                default: p.value,
                description: p.description.clone().unwrap_or_default(),
            })
            .collect(),
        inputs: system
            .inputs
            .iter()
            .map(|u| InputInfo {
                name: u.name.clone(),
                unit: u.unit.clone(),
                description: u.description.clone().unwrap_or_default(),
            })
            .collect(),
        outputs: system
            .outputs
            .iter()
            .map(|o| OutputInfo {
                name: o.name.clone(),
                unit: o.unit.clone(),
                description: o.description.clone().unwrap_or_default(),
            })
            .collect(),
        switches: switches.to_vec(),
    }
}

impl DaeModel for InterpretedModel {
    fn info(&self) -> &ModelInfo {
        &self.info
    }

    fn param(&self, param_idx: usize) -> f64 {
        self.params().get(param_idx).copied().unwrap_or(f64::NAN)
    }

    fn set_param(&mut self, param_idx: usize, value: f64) {
        let mut values = self.params().to_vec();
        if let Some(p) = values.get_mut(param_idx) {
            *p = value;
            self.parameters = self.interpreter.prepare(&values);
        }
    }

    fn initial_state(&self, t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        let _ = t0;
        self.interpreter.initial_state(&self.parameters, y0);
        yp0.fill(0.0);
    }

    fn residual(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        self.interpreter.residual(t, y, yp, &self.parameters, out);
    }

    fn jacobian(&self) -> Option<&dyn Jacobian> {
        Some(self)
    }

    fn parameter_jacobian(&self) -> Option<&dyn ParameterJacobian> {
        Some(self)
    }

    fn outputs(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        self.interpreter.outputs(t, y, yp, &self.parameters, out);
    }

    fn switching_functions(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        self.interpreter
            .switching_functions(t, y, yp, &self.parameters, out);
    }

    fn set_modes(&self, modes: &[i8]) {
        self.interpreter.set_modes(modes);
    }

    fn time_switch(&self, switch_idx: usize) -> Option<(f64, f64)> {
        self.interpreter.time_switch(switch_idx, &self.parameters)
    }

    fn reset(&self, switch_idx: usize, mode: i8, t: f64, y: &mut [f64]) -> bool {
        self.interpreter
            .reset(switch_idx, mode, t, y, &self.parameters)
    }
}

impl Jacobian for InterpretedModel {
    fn pattern(&self) -> Pattern {
        let (col_ptr, rows) = self.interpreter.pattern();
        Pattern::new(self.info().n_states(), col_ptr.to_vec(), rows.to_vec())
            .expect("the interpreter's pattern is valid compressed sparse columns")
    }

    fn values(&self, t: f64, y: &[f64], yp: &[f64], c_j: f64, values: &mut [f64]) {
        self.interpreter
            .jacobian(t, y, yp, &self.parameters, c_j, values);
    }

    fn parts(&self, t: f64, y: &[f64], yp: &[f64], dfdy: &mut [f64], dfdyp: &mut [f64]) {
        self.interpreter
            .jacobian_parts(t, y, yp, &self.parameters, dfdy, dfdyp);
    }

    fn low_rank(&self) -> Option<&dyn LowRankJacobian> {
        self.interpreter
            .low_rank()
            .map(|_| self as &dyn LowRankJacobian)
    }
}

impl ParameterJacobian for InterpretedModel {
    fn residual_parameter_derivatives(
        &self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        mut dfdp: MatMut<'_, f64>,
    ) {
        let shape = (self.info.n_states(), self.interpreter.n_parameter_columns());
        dfdp.fill(0.0);
        let written = (dfdp.nrows(), dfdp.ncols()) == shape
            && self
                .interpreter
                .parameter_derivatives(t, y, yp, &self.parameters, |row, col, v| {
                    dfdp[(row, col)] = v
                });
        if !written {
            dfdp.fill(f64::NAN);
        }
    }

    fn initial_state_derivatives(&self, t0: f64, mut dy0dp: MatMut<'_, f64>) {
        let _ = t0;
        let shape = (self.info.n_states(), self.interpreter.n_parameter_columns());
        dy0dp.fill(0.0);
        let written = (dy0dp.nrows(), dy0dp.ncols()) == shape
            && self
                .interpreter
                .initial_state_derivatives(&self.parameters, |row, col, v| {
                    dy0dp[(row, col)] = v;
                });
        if !written {
            dy0dp.fill(f64::NAN);
        }
    }

    fn output_derivatives(
        &self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        mut dgdy: MatMut<'_, f64>,
        mut dgdyp: MatMut<'_, f64>,
        mut dgdp: MatMut<'_, f64>,
    ) {
        let (n, n_outputs) = (self.info.n_states(), self.info.n_outputs());
        let n_columns = self.interpreter.n_parameter_columns();
        let fits = (dgdy.nrows(), dgdy.ncols()) == (n_outputs, n)
            && (dgdyp.nrows(), dgdyp.ncols()) == (n_outputs, n)
            && (dgdp.nrows(), dgdp.ncols()) == (n_outputs, n_columns);
        dgdy.fill(0.0);
        dgdyp.fill(0.0);
        dgdp.fill(0.0);
        let written = fits
            && self.interpreter.output_derivatives(
                t,
                y,
                yp,
                &self.parameters,
                |part, row, col, v| match part {
                    OutputPart::State => dgdy[(row, col)] = v,
                    OutputPart::Rate => dgdyp[(row, col)] = v,
                    OutputPart::Parameter => dgdp[(row, col)] = v,
                },
            );
        if !written {
            dgdy.fill(f64::NAN);
            dgdyp.fill(f64::NAN);
            dgdp.fill(f64::NAN);
        }
    }
}

/// The plan's split when it has one; otherwise the trivial split S = G of rank 0 (which
/// `Jacobian::low_rank` does not offer).
impl LowRankJacobian for InterpretedModel {
    fn split(&self) -> LowRank {
        let n = self.info().n_states();
        match self.interpreter.low_rank() {
            Some(shape) => LowRank {
                pattern: Pattern::new(n, shape.col_ptr.to_vec(), shape.rows.to_vec())
                    .expect("the interpreter's split has a valid compressed-sparse-column S"),
                rank: shape.rank,
            },
            None => LowRank {
                pattern: self.pattern(),
                rank: 0,
            },
        }
    }

    fn split_values(&self, t: f64, y: &[f64], yp: &[f64], c_j: f64, parts: LowRankParts<'_>) {
        let LowRankParts { s, mut u, mut w } = parts;
        let n = self.info().n_states();
        let rank = self.interpreter.low_rank().map(|shape| shape.rank);
        let fits = |m: &faer::MatMut<'_, f64>| m.nrows() == n && Some(m.ncols()) == rank;
        if rank.is_none() && u.ncols() == 0 && w.ncols() == 0 {
            self.values(t, y, yp, c_j, s);
        } else if fits(&u) && fits(&w) {
            self.interpreter.split_values(
                t,
                y,
                yp,
                &self.parameters,
                c_j,
                s,
                |row, col, v| u[(row, col)] = v,
                |row, col, v| w[(row, col)] = v,
            );
        } else {
            s.fill(f64::NAN);
            u.fill(f64::NAN);
            w.fill(f64::NAN);
        }
    }
}
