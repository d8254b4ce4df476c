//! Checks that a compiled model agrees with the interpreter and with finite differences.

#![allow(dead_code)]

use faer::Mat;
use runtime::{DaeModel, Jacobian, LowRankParts, Pattern};

/// A small deterministic generator (SplitMix64, Steele, Lea and Flood 2014), so that the
/// random points of every run are the same.
pub(crate) struct SplitMix(u64);

impl SplitMix {
    pub(crate) fn new(seed: u64) -> SplitMix {
        SplitMix(seed)
    }

    /// A uniform value in [-1, 1).
    pub(crate) fn symmetric(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// `|a - b| ≤ tol·max(|a|, |b|, floor)`, with a message naming what differs.
#[track_caller]
pub(crate) fn assert_close(what: &str, a: f64, b: f64, tol: f64, floor: f64) {
    let scale = a.abs().max(b.abs()).max(floor);
    assert!(
        (a - b).abs() <= tol * scale,
        "{what}: {a:e} vs {b:e} (difference {:e}, allowed {:e})",
        (a - b).abs(),
        tol * scale
    );
}

/// A random point (t, y, y′) around the model's initial state: each component within half
/// its own magnitude (or within ±0.5 when it starts at zero), so that a millimetre gap stays a
/// millimetre gap and does not cross a pole of the model.
pub(crate) fn random_point(model: &dyn DaeModel, rng: &mut SplitMix) -> (f64, Vec<f64>, Vec<f64>) {
    let n = model.info().n_states();
    let (mut y0, mut yp0) = (vec![0.0; n], vec![0.0; n]);
    model.initial_state(0.0, &mut y0, &mut yp0);
    let t = 0.5 * (1.0 + rng.symmetric());
    let y = y0
        .iter()
        .map(|&v| v + 0.5 * rng.symmetric() * if v == 0.0 { 1.0 } else { v.abs() })
        .collect();
    let yp = (0..n).map(|_| rng.symmetric()).collect();
    (t, y, yp)
}

/// Values in `pattern`'s order as a dense row-major n × n matrix (zeros outside it).
pub(crate) fn dense(pattern: &Pattern, values: &[f64]) -> Vec<f64> {
    let n = pattern.n();
    let mut out = vec![0.0; n * n];
    for ((row, col), &v) in pattern.entries().zip(values) {
        out[row * n + col] = v;
    }
    out
}

/// The model's analytic Jacobian, which every compiled and interpreted model has.
pub(crate) fn analytic(model: &dyn DaeModel) -> &dyn Jacobian {
    model.jacobian().expect("an analytic Jacobian")
}

/// G = ∂F/∂y + c_j·∂F/∂y′ at (t, y, y′) as a dense row-major matrix.
pub(crate) fn dense_g(model: &dyn DaeModel, t: f64, y: &[f64], yp: &[f64], c_j: f64) -> Vec<f64> {
    let jacobian = analytic(model);
    let pattern = jacobian.pattern();
    let mut values = vec![0.0; pattern.nnz()];
    jacobian.values(t, y, yp, c_j, &mut values);
    dense(&pattern, &values)
}

/// ∂F/∂y and ∂F/∂y′ at (t, y, y′) as dense row-major matrices.
pub(crate) fn dense_parts(
    model: &dyn DaeModel,
    t: f64,
    y: &[f64],
    yp: &[f64],
) -> (Vec<f64>, Vec<f64>) {
    let jacobian = analytic(model);
    let pattern = jacobian.pattern();
    let (mut a, mut b) = (vec![0.0; pattern.nnz()], vec![0.0; pattern.nnz()]);
    jacobian.parts(t, y, yp, &mut a, &mut b);
    (dense(&pattern, &a), dense(&pattern, &b))
}

/// Residual, Jacobian parts, iteration matrix and outputs of `compiled` equal those of
/// `reference` (the interpreter) to `1e-12` relative at `n_points` seeded random points, the
/// one-pass `residual_and_values` equals the separate residual and iteration matrix exactly,
/// and the Jacobians equal central finite differences of the compiled residual to `1e-6`.
pub(crate) fn compare_with_reference(
    name: &str,
    compiled: &dyn DaeModel,
    reference: &dyn DaeModel,
    n_points: usize,
    seed: u64,
) {
    let n = compiled.info().n_states();
    assert_eq!(n, reference.info().n_states(), "{name}: state counts");
    assert_eq!(
        compiled.info().n_outputs(),
        reference.info().n_outputs(),
        "{name}: output counts"
    );
    let pattern = analytic(compiled).pattern();
    let mut rng = SplitMix::new(seed);
    for point in 0..n_points {
        let (t, y, yp) = random_point(compiled, &mut rng);
        let c_j = 10.0 * (1.0 + rng.symmetric());
        let (mut fa, mut fb) = (vec![0.0; n], vec![0.0; n]);
        compiled.residual(t, &y, &yp, &mut fa);
        reference.residual(t, &y, &yp, &mut fb);
        for i in 0..n {
            let what = format!(
                "{name}: F[{i}] ({}) at point {point}",
                compiled.info().equation_name(i).to_owned()
            );
            assert_close(&what, fa[i], fb[i], 1e-12, 1e-300);
        }
        let m = compiled.info().n_outputs();
        let (mut oa, mut ob) = (vec![0.0; m], vec![0.0; m]);
        compiled.outputs(t, &y, &yp, &mut oa);
        reference.outputs(t, &y, &yp, &mut ob);
        for i in 0..m {
            let what = format!(
                "{name}: output {} at point {point}",
                compiled.info().outputs[i].name.clone()
            );
            assert_close(&what, oa[i], ob[i], 1e-12, 1e-300);
        }
        let (a_y, a_yp) = dense_parts(compiled, t, &y, &yp);
        let (b_y, b_yp) = dense_parts(reference, t, &y, &yp);
        let ga = dense_g(compiled, t, &y, &yp, c_j);
        let gb = dense_g(reference, t, &y, &yp, c_j);
        // The one-pass F and G that the solver calls are the separate ones, bit for bit (the
        // generated code lowers them together to share subexpressions).
        let mut f_both = vec![0.0; n];
        let mut g_both = vec![0.0; pattern.nnz()];
        analytic(compiled).residual_and_values(t, &y, &yp, c_j, &mut f_both, &mut g_both);
        for i in 0..n {
            assert_eq!(
                f_both[i].to_bits(),
                fa[i].to_bits(),
                "{name}: F[{i}] of residual_and_values at point {point}: {:e} vs {:e}",
                f_both[i],
                fa[i]
            );
        }
        let g_both = dense(&pattern, &g_both);
        for (k, (both, alone)) in g_both.iter().zip(&ga).enumerate() {
            assert_eq!(
                both.to_bits(),
                alone.to_bits(),
                "{name}: G entry {k} of residual_and_values at point {point}"
            );
        }
        assert_eq!(
            analytic(reference).pattern(),
            pattern,
            "{name}: the interpreter's pattern"
        );
        for i in 0..n {
            for j in 0..n {
                let k = i * n + j;
                let at = format!("({i}, {j}) at point {point}");
                assert_close(
                    &format!("{name}: dF/dy {at}"),
                    a_y[k],
                    b_y[k],
                    1e-12,
                    1e-300,
                );
                assert_close(
                    &format!("{name}: dF/dyp {at}"),
                    a_yp[k],
                    b_yp[k],
                    1e-12,
                    1e-300,
                );
                assert_close(&format!("{name}: G {at}"), ga[k], gb[k], 1e-12, 1e-300);
                let g = a_y[k] + c_j * a_yp[k];
                assert_close(
                    &format!("{name}: G = dF/dy + c_j dF/dyp {at}"),
                    ga[k],
                    g,
                    1e-12,
                    1e-300,
                );
                if ga[k] != 0.0 || a_y[k] != 0.0 || a_yp[k] != 0.0 {
                    assert!(
                        pattern.position(i, j).is_some(),
                        "{name}: ({i}, {j}) outside the sparsity pattern"
                    );
                }
            }
        }
        // Central differences of the compiled residual, column by column, with the step
        // ε^(1/3)·max(|x|, 10⁻³) that balances truncation and rounding error (Nocedal and Wright,
        // Numerical Optimization, §8.1). The comparison allows 1e-6 relative to the row's
        // largest entry plus the rounding floor of the quotient, 4ε·max|F(x ± h)|/h: a
        // difference quotient cannot be more accurate than that.
        for (j, rate) in (0..n).flat_map(|j| [(j, false), (j, true)]) {
            let base = if rate { yp[j] } else { y[j] };
            let h = f64::EPSILON.cbrt() * base.abs().max(1e-3);
            let (mut yh, mut yph) = (y.clone(), yp.clone());
            let (mut plus, mut minus) = (vec![0.0; n], vec![0.0; n]);
            let target = if rate { &mut yph } else { &mut yh };
            target[j] = base + h;
            compiled.residual(t, &yh, &yph, &mut plus);
            let target = if rate { &mut yph } else { &mut yh };
            target[j] = base - h;
            compiled.residual(t, &yh, &yph, &mut minus);
            let symbolic = if rate { &a_yp } else { &a_y };
            for i in 0..n {
                let fd = (plus[i] - minus[i]) / (2.0 * h);
                let row_scale = (0..n)
                    .map(|c| symbolic[i * n + c].abs())
                    .fold(1.0, f64::max);
                let rounding = 4.0 * f64::EPSILON * plus[i].abs().max(minus[i].abs()) / h;
                let what = format!(
                    "{name}: finite difference of F[{i}] by {}{} at point {point}",
                    compiled.info().state_name(j).to_owned(),
                    if rate { "′" } else { "" }
                );
                let allowed = 1e-6 * row_scale + rounding;
                let difference = (symbolic[i * n + j] - fd).abs();
                assert!(
                    difference <= allowed,
                    "{what}: {:e} vs {fd:e} (difference {difference:e}, allowed {allowed:e})",
                    symbolic[i * n + j]
                );
            }
        }
    }
}

/// The model's split G = S + U Wᵀ is its iteration matrix G at `n_points` seeded random
/// points (1e-12 relative, with the floor of the largest term of the product), every entry of
/// S is written, S is sparse (at most max(6, n/4) entries in a row, the compiler's threshold)
/// and differs from G. Panics if the model has no split.
pub(crate) fn assert_split_is_g(name: &str, model: &dyn DaeModel, n_points: usize, seed: u64) {
    let n = model.info().n_states();
    let split = analytic(model).low_rank().expect("a split");
    let structure = split.split();
    let r = structure.rank;
    let pattern = &structure.pattern;
    for row in 0..n {
        let in_row = pattern.entries().filter(|e| e.0 == row).count();
        assert!(
            in_row <= 6.max(n / 4),
            "{name}: row {row} of S has {in_row}"
        );
    }
    let mut rng = SplitMix::new(seed);
    for point in 0..n_points {
        let (t, y, yp) = random_point(model, &mut rng);
        let c_j = 10f64.powf(1.0 + 3.0 * (1.0 + rng.symmetric()));
        let g = dense_g(model, t, &y, &yp, c_j);
        let g = Mat::<f64>::from_fn(n, n, |i, j| g[i * n + j]);
        // NaN everywhere first, so that an entry the model fails to write shows.
        let mut s_values = vec![f64::NAN; pattern.nnz()];
        let mut u = Mat::<f64>::from_fn(n, r, |_, _| f64::NAN);
        let mut w = Mat::<f64>::from_fn(n, r, |_, _| f64::NAN);
        let parts = LowRankParts {
            s: &mut s_values,
            u: u.as_mut(),
            w: w.as_mut(),
        };
        split.split_values(t, &y, &yp, c_j, parts);
        assert!(
            s_values.iter().all(|v| !v.is_nan()),
            "{name}: an entry of S left unwritten"
        );
        let s_dense = dense(pattern, &s_values);
        let s = Mat::<f64>::from_fn(n, n, |i, j| s_dense[i * n + j]);
        let mut s_differs = false;
        for i in 0..n {
            for j in 0..n {
                s_differs |= s[(i, j)] != g[(i, j)];
                let product: f64 = (0..r).map(|k| u[(i, k)] * w[(j, k)]).sum();
                // Relative to the entry, with a floor of the row's largest term, which is
                // what round-off in a sum of cancelling terms can reach.
                let scale = (0..r)
                    .map(|k| (u[(i, k)] * w[(j, k)]).abs())
                    .fold(g[(i, j)].abs().max(s[(i, j)].abs()), f64::max);
                assert_close(
                    &format!("{name}: (S + U Wᵀ)[({i}, {j})] at point {point}"),
                    s[(i, j)] + product,
                    g[(i, j)],
                    1e-12,
                    scale.max(1e-300),
                );
            }
        }
        assert!(s_differs, "{name}: S is G itself");
    }
}

/// The model file `source` run through the interpreter (default derivation options).
pub(crate) fn interpreted(source: &str) -> models::interpreted::InterpretedModel {
    let system = model_dsl::compile(source, &model_dsl::DeriveOptions::default())
        .unwrap_or_else(|d| panic!("the model derives: {}", d[0].message));
    models::interpreted::InterpretedModel::new(&system)
}

/// `compiled` and `reference` run with `settings` to the same grid and states, 1e-9 relative
/// with a floor of 1e-9 (the solvers' error control, not rounding, decides the difference);
/// the compiled run's result.
pub(crate) fn assert_runs_agree(
    compiled: &mut dyn DaeModel,
    reference: &mut dyn DaeModel,
    settings: &models::run::RunSettings,
) -> models::run::RunResult {
    let a = models::run::simulate(compiled, settings, None).expect("the compiled model runs");
    let b = models::run::simulate(reference, settings, None).expect("the interpreted model runs");
    assert_eq!(a.t.len(), b.t.len());
    for (ya, yb) in a.y.iter().zip(&b.y) {
        for (u, v) in ya.iter().zip(yb) {
            assert!((u - v).abs() <= 1e-9 * (1.0 + u.abs()), "{u} vs {v}");
        }
    }
    a
}
