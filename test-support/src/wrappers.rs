//! Wrappers that hide part of a model's capabilities, so that a test can make the solver take
//! another path on the same problem.

use runtime::{DaeModel, ModelInfo, Pattern};

/// Forwards the residual of a model but hides its Jacobian, so the solver must use difference
/// quotients.
pub struct NoJacobian<M>(pub M);

impl<M: DaeModel> DaeModel for NoJacobian<M> {
    fn info(&self) -> &ModelInfo {
        self.0.info()
    }
    fn initial_state(&self, t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        self.0.initial_state(t0, y0, yp0)
    }
    fn residual(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        self.0.residual(t, y, yp, out)
    }
}

/// Forwards the residual of a model and states its Jacobian's pattern but hides the values, so
/// the solver forms coloured difference quotients (one residual per group of structurally
/// orthogonal columns).
pub struct PatternOnly<M>(pub M);

impl<M: DaeModel> DaeModel for PatternOnly<M> {
    fn info(&self) -> &ModelInfo {
        self.0.info()
    }
    fn initial_state(&self, t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        self.0.initial_state(t0, y0, yp0)
    }
    fn residual(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        self.0.residual(t, y, yp, out)
    }
    fn sparsity(&self) -> Option<Pattern> {
        self.0.sparsity()
    }
}
