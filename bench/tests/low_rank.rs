//! The hand-written frms model's split of its iteration matrix, G = S + U Wᵀ
//! (its `runtime::LowRankJacobian`): S + U Wᵀ must equal G at varied states (with and
//! without beam damping), S is written in its declared pattern's order, and a run with
//! `LinearSolverKind::LowRank` must reach the dense LU's peak speed.

use bench::frms::{FrmsHand, FrmsParams};
use bench::measure::{dense_jacobian, frms_config, overshoot_percent, run};
use faer::Mat;
use runtime::{BdfConfig, DaeModel, Jacobian, LinearSolverKind, LowRankParts};

/// A state with magnitudes typical of a run (angles of tens of radians, speeds up to
/// 100 rad/s, deflections of millimetres, modal rates of 0.1 m/s, currents of tens of amperes)
/// from a fixed linear congruential sequence (Knuth's MMIX constants).
fn point(n: usize, mut state: u64) -> (f64, Vec<f64>, Vec<f64>, f64) {
    let mut next = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    };
    let dim = 2 * n + 6;
    let scale = |i: usize| -> f64 {
        match i {
            0 => 40.0,
            i if i <= n => 1e-3,
            i if i == n + 1 => 100.0,
            i if i <= 2 * n + 1 => 0.1,
            _ => 40.0,
        }
    };
    let y = (0..dim).map(|i| scale(i) * next()).collect();
    let yp = (0..dim).map(|i| 100.0 * scale(i) * next()).collect();
    let t = 0.5 * next().abs();
    // c_j from 1/h for steps between 1e-6 and 1e-2 s.
    let c_j = 10f64.powf(2.0 + 4.0 * next().abs());
    (t, y, yp, c_j)
}

#[test]
fn s_plus_u_w_transposed_is_the_iteration_matrix() {
    for eta in [0.0, 1e-4] {
        for n in [1, 2, 8] {
            let model = FrmsHand::new(
                n,
                FrmsParams {
                    eta,
                    ..FrmsParams::default()
                },
            );
            let dim = model.info().n_states();
            let split = model.low_rank().expect("frms provides a split");
            let structure = split.split();
            let r = structure.rank;
            assert_eq!(r, if eta == 0.0 { 3 } else { 4 }, "N = {n}, η = {eta}");
            for seed in 1..=4_u64 {
                let (t, y, yp, c_j) = point(n, seed * 7919 + n as u64);
                let mut g = Mat::<f64>::zeros(dim, dim);
                dense_jacobian(&model, t, &y, &yp, c_j, g.as_mut());
                // Start from NaN so that an entry the model fails to write shows.
                let mut s_values = vec![f64::NAN; structure.pattern.nnz()];
                let mut u = Mat::<f64>::from_fn(dim, r, |_, _| f64::NAN);
                let mut w = Mat::<f64>::from_fn(dim, r, |_, _| f64::NAN);
                split.split_values(
                    t,
                    &y,
                    &yp,
                    c_j,
                    LowRankParts {
                        s: &mut s_values,
                        u: u.as_mut(),
                        w: w.as_mut(),
                    },
                );
                assert!(s_values.iter().all(|v| !v.is_nan()), "N = {n}: S unwritten");
                let mut s = Mat::<f64>::zeros(dim, dim);
                for ((i, j), v) in structure.pattern.entries().zip(&s_values) {
                    s[(i, j)] = *v;
                }
                let g_max = (0..dim)
                    .flat_map(|i| (0..dim).map(move |j| (i, j)))
                    .fold(0.0_f64, |m, (i, j)| m.max(g[(i, j)].abs()));
                let mut worst = 0.0_f64;
                for i in 0..dim {
                    for j in 0..dim {
                        let sum = s[(i, j)] + (0..r).map(|k| u[(i, k)] * w[(j, k)]).sum::<f64>();
                        let difference = (sum - g[(i, j)]).abs() / g_max;
                        assert!(
                            difference <= 1e-12,
                            "N = {n}, η = {eta}, seed {seed}: (S + U Wᵀ)[({i}, {j})] = {sum} \
                             against G's {}",
                            g[(i, j)]
                        );
                        worst = worst.max(difference);
                    }
                }
                // The couplings are really in U Wᵀ: S alone differs from G.
                let s_differs = (0..dim)
                    .flat_map(|i| (0..dim).map(move |j| (i, j)))
                    .any(|(i, j)| s[(i, j)] != g[(i, j)]);
                assert!(s_differs, "N = {n}: S is G itself");
                assert!(worst.is_finite());
            }
        }
    }
}

/// The tolerance of the runs compared. At rtol 1e-6 the peak ω of N = 2 moved by 4.2e-6
/// relative between the dense and the low-rank solve; at 1e-8 by 1.1e-6, while the dense and
/// the sparse LU (both exact factorisations, only their round-off differs) already moved it by
/// 1.6e-6 (5387 and 5308 steps): the peak is sampled at the steps, and round-off moves the
/// steps. A tolerance of 1e-6 between two solvers is below that spread.
const RTOL: f64 = 1e-8;

/// The largest relative change of the peak ω accepted between the dense and the low-rank run:
/// three times the dense-against-sparse spread above.
const PEAK_TOLERANCE: f64 = 5e-6;

#[test]
fn a_low_rank_run_reaches_the_dense_peak_speed() {
    for (n, eta) in [(2, 0.0), (8, 0.0), (8, 1e-4)] {
        let model = FrmsHand::new(
            n,
            FrmsParams {
                eta,
                ..FrmsParams::default()
            },
        );
        let result = |kind: LinearSolverKind| {
            let config = BdfConfig {
                linear_solver: kind,
                ..frms_config(RTOL)
            };
            let solver = runtime::Solver::new(&model, 0.0, &config).expect("set up");
            assert_eq!(
                solver.uses_low_rank(),
                kind == LinearSolverKind::LowRank,
                "{kind:?}"
            );
            run(&model, &config, model.omega_index())
        };
        let dense = result(LinearSolverKind::Dense);
        let low_rank = result(LinearSolverKind::LowRank);
        let rpm = model.synchronous_rpm();
        let (mp_dense, mp_low) = (
            overshoot_percent(dense.peak_omega, rpm),
            overshoot_percent(low_rank.peak_omega, rpm),
        );
        let context = format!(
            "N = {n}, η = {eta}: peak ω {} with LowRank, {} with Dense; Mp {mp_low} % and \
             {mp_dense} %; {} and {} steps",
            low_rank.peak_omega, dense.peak_omega, low_rank.stats.steps, dense.stats.steps
        );
        assert!(
            (low_rank.peak_omega - dense.peak_omega).abs() <= PEAK_TOLERANCE * dense.peak_omega,
            "{context}"
        );
        assert!(mp_dense > 10.0, "the run must overshoot: {context}");
        let close = |x: usize, y: usize| x.abs_diff(y) as f64 <= 0.1 * y as f64;
        assert!(close(low_rank.stats.steps, dense.stats.steps), "{context}");
        eprintln!("{context}");
    }
}

#[test]
fn low_rank_frms_steps_do_not_allocate() {
    // The window covers the steps (20 … 46) where the sparse LU once grew its storage.
    for eta in [0.0, 1e-4] {
        let model = FrmsHand::new(
            8,
            FrmsParams {
                eta,
                ..FrmsParams::default()
            },
        );
        let config = BdfConfig {
            linear_solver: LinearSolverKind::LowRank,
            ..frms_config(1e-6)
        };
        let mut solver = runtime::Solver::new(&model, 0.0, &config).expect("set up");
        assert!(solver.uses_low_rank());
        let info = allocation_counter::measure(|| {
            for _ in 0..300 {
                solver.step(1.0).expect("steps");
            }
        });
        assert!(solver.statistics().lu_factorizations > 3, "η = {eta}");
        assert_eq!(info.count_total, 0, "η = {eta}");
    }
}
