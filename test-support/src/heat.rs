//! The heat equation: a large sparse problem with an exact semi-discrete solution.

use runtime::{DaeModel, Jacobian, ModelInfo, Pattern};

/// The heat equation u_t = u_xx on (0, 1) with u = 0 at both ends, by central differences on
/// `n` interior points: y_i′ = (y_{i−1} − 2 y_i + y_{i+1})/Δx². From y_i(0) = sin(π x_i) the
/// semi-discrete solution is exactly y_i(t) = e^{λ t} sin(π x_i), λ = −(4/Δx²) sin²(π Δx / 2).
/// Tridiagonal, with its sparsity pattern, for the sparse LU.
pub struct Heat {
    n: usize,
    info: ModelInfo,
}

impl Heat {
    /// The equation on `n` interior points.
    pub fn new(n: usize) -> Self {
        Self {
            n,
            info: ModelInfo::new("heat", n),
        }
    }
    /// The number of interior points.
    pub fn n(&self) -> usize {
        self.n
    }
    fn dx(&self) -> f64 {
        1.0 / (self.n + 1) as f64
    }
    pub fn exact(&self, t: f64) -> Vec<f64> {
        let dx = self.dx();
        let lambda = -(4.0 / (dx * dx)) * (std::f64::consts::PI * dx / 2.0).sin().powi(2);
        (1..=self.n)
            .map(|i| (lambda * t).exp() * (std::f64::consts::PI * i as f64 * dx).sin())
            .collect()
    }
}

impl DaeModel for Heat {
    fn info(&self) -> &ModelInfo {
        &self.info
    }
    fn initial_state(&self, _t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        y0.copy_from_slice(&self.exact(0.0));
        yp0.fill(0.0);
    }
    fn residual(&self, _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        let k = 1.0 / (self.dx() * self.dx());
        for i in 0..self.n {
            let left = if i > 0 { y[i - 1] } else { 0.0 };
            let right = if i + 1 < self.n { y[i + 1] } else { 0.0 };
            out[i] = yp[i] - k * (left - 2.0 * y[i] + right);
        }
    }
    fn jacobian(&self) -> Option<&dyn Jacobian> {
        Some(self)
    }
}

impl Jacobian for Heat {
    /// Tridiagonal.
    fn pattern(&self) -> Pattern {
        let n = self.n;
        Pattern::from_entries(
            n,
            (0..n).flat_map(|i| (i.saturating_sub(1)..(i + 2).min(n)).map(move |j| (i, j))),
        )
        .expect("in range")
    }
    fn values(&self, _t: f64, _y: &[f64], _yp: &[f64], c_j: f64, values: &mut [f64]) {
        // Column by column, rows ascending.
        let k = 1.0 / (self.dx() * self.dx());
        let mut slot = 0;
        for j in 0..self.n {
            for i in j.saturating_sub(1)..(j + 2).min(self.n) {
                values[slot] = if i == j { c_j + 2.0 * k } else { -k };
                slot += 1;
            }
        }
    }
}
