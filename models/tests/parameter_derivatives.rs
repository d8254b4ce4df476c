//! The derivatives with respect to parameters and inputs (`runtime::ParameterJacobian`) of
//! every built-in model: compiled equal to interpreted (1e-12, inputs' columns included), and
//! equal to central differences of the compiled model's residual, initial state and outputs
//! with the parameter (or the state, for ∂g/∂y and ∂g/∂y′) moved (1e-6 of the row's scale).

mod common;

use common::{SplitMix, assert_close, random_point};
use faer::Mat;
use model_dsl::DeriveOptions;
use models::interpreted::InterpretedModel;
use models::registry;
use runtime::{DaeModel, ParameterJacobian};

/// The interpreter over the registry entry's own source.
fn interpreted(entry: &registry::BuiltinModel) -> InterpretedModel {
    let options = DeriveOptions {
        modes: entry.modes,
        ..DeriveOptions::default()
    };
    let system = model_dsl::compile(entry.source, &options).expect("the built-in compiles");
    InterpretedModel::new(&system)
}

fn derivatives(model: &dyn DaeModel) -> &dyn ParameterJacobian {
    model
        .parameter_jacobian()
        .expect("every compiled and interpreted model has its parameter derivatives")
}

/// All four matrices of a model at a point: ∂F/∂(p, u), ∂y₀/∂p, ∂g/∂y, ∂g/∂y′, ∂g/∂(p, u).
fn all(model: &dyn DaeModel, t: f64, y: &[f64], yp: &[f64]) -> [Mat<f64>; 5] {
    let info = model.info();
    let (n, m, k) = (
        info.n_states(),
        info.n_outputs(),
        info.n_params() + info.n_inputs(),
    );
    let pj = derivatives(model);
    let mut dfdp = Mat::zeros(n, k);
    pj.residual_parameter_derivatives(t, y, yp, dfdp.as_mut());
    let mut dy0dp = Mat::zeros(n, k);
    pj.initial_state_derivatives(0.0, dy0dp.as_mut());
    let (mut dgdy, mut dgdyp, mut dgdp) = (Mat::zeros(m, n), Mat::zeros(m, n), Mat::zeros(m, k));
    pj.output_derivatives(t, y, yp, dgdy.as_mut(), dgdyp.as_mut(), dgdp.as_mut());
    [dfdp, dy0dp, dgdy, dgdyp, dgdp]
}

/// `symbolic` (a column) against the central difference (plus − minus)/(2h), allowing 1e-6 of
/// the row's largest entry in `row_scale` plus the quotient's rounding floor.
#[track_caller]
fn assert_difference(what: &str, symbolic: f64, plus: f64, minus: f64, h: f64, row_scale: f64) {
    let fd = (plus - minus) / (2.0 * h);
    let rounding = 4.0 * f64::EPSILON * plus.abs().max(minus.abs()) / h;
    let allowed = 1e-6 * row_scale.max(1.0) + rounding;
    assert!(
        (symbolic - fd).abs() <= allowed,
        "{what}: {symbolic:e} vs {fd:e} (allowed {allowed:e})"
    );
}

/// The largest |entry| of row `i` of `m`.
fn row_scale(m: &Mat<f64>, i: usize) -> f64 {
    (0..m.ncols()).fold(0.0, |s, j| s.max(m[(i, j)].abs()))
}

#[test]
fn every_builtin_has_its_parameter_derivatives_right() {
    for (seed, entry) in registry::builtin_models().iter().enumerate() {
        let name = entry.name;
        let compiled = (entry.make)();
        let reference = interpreted(entry);
        let info = compiled.info().clone();
        let (n, m, n_params) = (info.n_states(), info.n_outputs(), info.n_params());
        let mut rng = SplitMix::new(seed as u64 + 41);
        for point in 0..5 {
            let (t, y, yp) = random_point(compiled.as_ref(), &mut rng);
            let ours = all(compiled.as_ref(), t, &y, &yp);
            let theirs = all(&reference, t, &y, &yp);
            let labels = ["∂F/∂p", "∂y0/∂p", "∂g/∂y", "∂g/∂y′", "∂g/∂p"];
            for ((a, b), label) in ours.iter().zip(&theirs).zip(labels) {
                for i in 0..a.nrows() {
                    for j in 0..a.ncols() {
                        let what = format!("{name}: {label} ({i}, {j}) at point {point}");
                        assert_close(&what, a[(i, j)], b[(i, j)], 1e-12, 1e-300);
                    }
                }
            }
            let [dfdp, dy0dp, dgdy, dgdyp, dgdp] = &ours;
            // Parameters: move each one in a model of its own.
            for k in 0..n_params {
                let p = compiled.param(k);
                // Relative to the parameter itself (a capacitance of 1 µF is not moved by 1e-9
                // absolute), 1e-3 for a parameter that is zero.
                let h = f64::EPSILON.cbrt() * if p == 0.0 { 1e-3 } else { p.abs() };
                let evaluate = |value: f64| {
                    let mut model = (entry.make)();
                    model.set_param(k, value);
                    let (mut f, mut g) = (vec![0.0; n], vec![0.0; m]);
                    let (mut y0, mut yp0) = (vec![0.0; n], vec![0.0; n]);
                    model.residual(t, &y, &yp, &mut f);
                    model.outputs(t, &y, &yp, &mut g);
                    model.initial_state(0.0, &mut y0, &mut yp0);
                    (f, g, y0)
                };
                let (plus, minus) = (evaluate(p + h), evaluate(p - h));
                let param = &info.parameters[k].name;
                for i in 0..n {
                    assert_difference(
                        &format!("{name}: ∂F[{i}]/∂{param} at point {point}"),
                        dfdp[(i, k)],
                        plus.0[i],
                        minus.0[i],
                        h,
                        row_scale(dfdp, i),
                    );
                    assert_difference(
                        &format!("{name}: ∂y0[{i}]/∂{param}"),
                        dy0dp[(i, k)],
                        plus.2[i],
                        minus.2[i],
                        h,
                        row_scale(dy0dp, i),
                    );
                }
                for i in 0..m {
                    assert_difference(
                        &format!("{name}: ∂g[{i}]/∂{param} at point {point}"),
                        dgdp[(i, k)],
                        plus.1[i],
                        minus.1[i],
                        h,
                        row_scale(dgdp, i),
                    );
                }
            }
            // States and rates of the outputs.
            for (j, rate) in (0..n).flat_map(|j| [(j, false), (j, true)]) {
                let base = if rate { yp[j] } else { y[j] };
                let h = f64::EPSILON.cbrt() * base.abs().max(1e-3);
                let outputs = |value: f64| {
                    let (mut yh, mut yph) = (y.clone(), yp.clone());
                    if rate {
                        yph[j] = value;
                    } else {
                        yh[j] = value;
                    }
                    let mut g = vec![0.0; m];
                    compiled.outputs(t, &yh, &yph, &mut g);
                    g
                };
                let (plus, minus) = (outputs(base + h), outputs(base - h));
                let symbolic = if rate { dgdyp } else { dgdy };
                for i in 0..m {
                    assert_difference(
                        &format!(
                            "{name}: ∂g[{i}]/∂{}{} at point {point}",
                            info.state_name(j),
                            if rate { "′" } else { "" }
                        ),
                        symbolic[(i, j)],
                        plus[i],
                        minus[i],
                        h,
                        row_scale(dgdy, i).max(row_scale(dgdyp, i)),
                    );
                }
            }
        }
    }
}

#[test]
fn wrong_shapes_give_nan_not_a_panic() {
    for entry in registry::builtin_models().iter().take(3) {
        let compiled = (entry.make)();
        let n = compiled.info().n_states();
        let (y, yp) = (vec![0.0; n], vec![0.0; n]);
        let mut wrong = Mat::<f64>::zeros(n + 1, 1);
        derivatives(compiled.as_ref()).residual_parameter_derivatives(0.0, &y, &yp, wrong.as_mut());
        assert!(wrong[(0, 0)].is_nan(), "{}", entry.name);
        let reference = interpreted(entry);
        let mut wrong = Mat::<f64>::zeros(n + 1, 1);
        derivatives(&reference).residual_parameter_derivatives(0.0, &y, &yp, wrong.as_mut());
        assert!(wrong[(0, 0)].is_nan(), "{}", entry.name);
    }
}
