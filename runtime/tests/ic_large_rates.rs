//! Consistent initial values when y′(t₀) is large and atol tiny: from the zero guess the first
//! Newton step makes y′ exact up to round-off, and the convergence test must then judge the
//! remaining round-off relative to y′ itself, not to atol (a regression: a motor started at
//! rest with currents rising at 1e5 A/s and atol = 1e-10 was reported inconsistent).

use test_support::dense_jacobian;

use std::sync::LazyLock;

use runtime::{Atol, BdfConfig, DaeModel, Jacobian, ModelInfo, Solver};

/// Three coupled inductive circuits L·i′ + R·i = u with mutual inductance, started from rest.
struct Coils;

const L_SELF: f64 = 1.5455e-3;
const L_MUTUAL: f64 = -0.6955e-3;
const R: f64 = 3.201;
const U: [f64; 3] = [0.0, -115.97, 115.97];

impl DaeModel for Coils {
    fn info(&self) -> &ModelInfo {
        static INFO: LazyLock<ModelInfo> = LazyLock::new(|| ModelInfo::new("coils", 3));
        &INFO
    }

    fn residual(&self, _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        for k in 0..3 {
            let mut flux_rate = 0.0;
            for (j, &rate) in yp.iter().enumerate() {
                flux_rate += if j == k { L_SELF } else { L_MUTUAL } * rate;
            }
            out[k] = flux_rate + R * y[k] - U[k];
        }
    }

    fn jacobian(&self) -> Option<&dyn Jacobian> {
        Some(self)
    }
}

impl Coils {
    fn dense_jacobian(
        &self,
        _t: f64,
        _y: &[f64],
        _yp: &[f64],
        c_j: f64,
        mut jac: faer::MatMut<'_, f64>,
    ) {
        for k in 0..3 {
            for j in 0..3 {
                let inductance = if j == k { L_SELF } else { L_MUTUAL };
                jac[(k, j)] = c_j * inductance + if j == k { R } else { 0.0 };
            }
        }
    }
}

dense_jacobian!(Coils);

#[test]
fn large_initial_rates_with_a_tiny_atol_are_consistent() {
    for atol in [1e-6, 1e-8, 1e-10, 1e-12] {
        let config = BdfConfig {
            rtol: 1e-8,
            atol: Atol::Scalar(atol),
            ..BdfConfig::default()
        };
        let mut solver =
            Solver::new(&Coils, 0.0, &config).unwrap_or_else(|e| panic!("atol {atol:e}: {e}"));
        let yp = solver.yp().to_vec();
        // L·y′ = U at rest: y′ = L⁻¹U, with L = (L_s − M)·I + M·11ᵀ and ΣU = 0.
        for k in 0..3 {
            let exact = U[k] / (L_SELF - L_MUTUAL);
            assert!(
                (yp[k] - exact).abs() <= 1e-10 * exact.abs().max(1.0),
                "atol {atol:e}: y′[{k}] = {} but {exact}",
                yp[k]
            );
        }
        solver
            .step_to(1e-3)
            .expect("steps after a consistent start");
    }
}
