//! The hand-written frms model against the compiler: same state layout, same residual and the
//! same iteration matrix (from symbolic derivatives of the compiled residuals) at random points.

use bench::frms::FrmsHand;
use bench::measure::{compile_frms, dense_jacobian, frms_source};
use faer::Mat;
use models::interpreted::InterpretedModel;
use proptest::prelude::*;
use runtime::DaeModel;

/// The state names of the hand-written layout documented on `FrmsHand`.
fn hand_layout(n: usize) -> Vec<String> {
    let mut names = vec!["theta_m".to_string()];
    names.extend((1..=n).map(|k| format!("w_{k}")));
    names.push("der(theta_m)".to_string());
    names.extend((1..=n).map(|k| format!("der(w_{k})")));
    names.extend(["der(e_u)", "der(e_v)", "der(e_w)", "W_supplied"].map(String::from));
    names
}

#[test]
fn state_layout_matches_the_compiler() {
    let source = frms_source();
    for n in [1, 2, 5] {
        let system = compile_frms(&source, n);
        let names: Vec<String> = system.states.iter().map(|s| s.name.clone()).collect();
        assert_eq!(names, hand_layout(n), "N = {n}");
    }
}

/// A point with magnitudes typical of a run: angles of tens of radians, speeds up to 100 rad/s,
/// deflections of millimetres, currents of tens of amperes.
fn point(n: usize, seed: &[f64]) -> (f64, Vec<f64>, Vec<f64>) {
    let dim = 2 * n + 6;
    let scale = |i: usize| -> f64 {
        if i == 0 {
            40.0
        } else if i <= n {
            1e-3
        } else if i == n + 1 {
            100.0
        } else if i <= 2 * n + 1 {
            0.1
        } else {
            40.0
        }
    };
    let y = (0..dim).map(|i| scale(i) * seed[i]).collect();
    let yp = (0..dim).map(|i| 100.0 * scale(i) * seed[dim + i]).collect();
    (0.5 * seed[2 * dim].abs(), y, yp)
}

/// max |a − b| / max(|a|, |b|, floor) over all components.
fn rel_diff(a: &[f64], b: &[f64], floor: f64) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / x.abs().max(y.abs()).max(floor))
        .fold(0.0, f64::max)
}

/// The first disagreement between two models' residuals (relative to 1, the size of their
/// terms' rounding) or iteration matrices at (t, y, y′, c_j), to 1e-11; `None` if they agree.
fn mismatch(
    hand: &dyn DaeModel,
    other: &dyn DaeModel,
    (t, y, yp): (f64, &[f64], &[f64]),
    c_j: f64,
) -> Option<String> {
    let dim = hand.info().n_states();
    let mut f_hand = vec![0.0; dim];
    let mut f_other = vec![0.0; dim];
    hand.residual(t, y, yp, &mut f_hand);
    other.residual(t, y, yp, &mut f_other);
    if rel_diff(&f_hand, &f_other, 1.0) >= 1e-11 {
        return Some(format!("F: {f_hand:?} vs {f_other:?}"));
    }
    let mut g_hand = Mat::<f64>::zeros(dim, dim);
    let mut g_other = Mat::<f64>::zeros(dim, dim);
    dense_jacobian(hand, t, y, yp, c_j, g_hand.as_mut());
    dense_jacobian(other, t, y, yp, c_j, g_other.as_mut());
    for row in 0..dim {
        for col in 0..dim {
            let (a, b) = (g_hand[(row, col)], g_other[(row, col)]);
            if (a - b).abs() > 1e-11 * a.abs().max(b.abs()).max(1.0) {
                return Some(format!("G[{row}, {col}]: hand {a} vs {b}"));
            }
        }
    }
    None
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]
    #[test]
    fn residual_and_jacobian_match_the_compiler(
        n in prop_oneof![Just(1usize), Just(2), Just(3), Just(6)],
        seed in prop::collection::vec(-1.0f64..1.0, 2 * 12 + 13),
        c_j in 1.0f64..1e5,
    ) {
        let source = frms_source();
        let system = compile_frms(&source, n);
        let interpreted = InterpretedModel::new(&system);
        let hand = FrmsHand::with_modes(n);
        let dim = hand.info().n_states();
        prop_assert_eq!(interpreted.info().n_states(), dim);
        let (t, y, yp) = point(n, &seed);
        let found = mismatch(&hand, &interpreted, (t, &y, &yp), c_j);
        prop_assert!(found.is_none(), "{:?}", found);
        let mut g_interpreted = Mat::<f64>::zeros(dim, dim);
        dense_jacobian(&interpreted, t, &y, &yp, c_j, g_interpreted.as_mut());
        // The reported pattern covers every non-zero of G.
        let pattern = hand.sparsity().expect("the hand-written model reports its pattern");
        let mut covered = vec![false; dim * dim];
        for (r, c) in pattern.entries() {
            covered[r * dim + c] = true;
        }
        for row in 0..dim {
            for col in 0..dim {
                prop_assert!(covered[row * dim + col] || g_interpreted[(row, col)] == 0.0,
                    "G[{}, {}] = {} outside the pattern", row, col, g_interpreted[(row, col)]);
            }
        }
    }
}

/// Seeds in [-1, 1) for [`point`]: a fixed linear congruential sequence (Knuth's MMIX
/// constants), so that the test sees the same varied states on every run.
fn seeds(count: usize, mut state: u64) -> Vec<f64> {
    (0..count)
        .map(|_| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        })
        .collect()
}

/// The mode counts `bench/build.rs` generates in this configuration.
fn generated_modes() -> Vec<usize> {
    if cfg!(feature = "large-modes") {
        vec![8, 16, 32, 64]
    } else {
        vec![8]
    }
}

#[test]
fn generated_models_beyond_the_built_in_ones_match_the_hand_written_model() {
    let built: Vec<Option<usize>> = bench::generated::BUILTIN_MODELS
        .iter()
        .map(|m| m.modes)
        .collect();
    let expected: Vec<Option<usize>> = generated_modes().into_iter().map(Some).collect();
    assert_eq!(built, expected);
    // Undamped (the reference) and with the beam's Kelvin–Voigt damping η, whose terms vanish
    // at the default η = 0.
    for (n, eta) in generated_modes()
        .into_iter()
        .flat_map(|n| [(n, 0.0), (n, 2e-4)])
    {
        let mut generated = bench::measure::generated_frms(n).expect("built by bench/build.rs");
        let eta_idx = generated
            .info()
            .param_index("eta")
            .expect("frms has the parameter eta");
        generated.set_param(eta_idx, eta);
        let hand = FrmsHand::new(
            n,
            bench::frms::FrmsParams {
                eta,
                ..bench::frms::FrmsParams::default()
            },
        );
        let dim = hand.info().n_states();
        assert_eq!(generated.info().n_states(), dim, "N = {n}");
        for (i, seed) in [1u64, 2, 3].into_iter().enumerate() {
            let (t, y, yp) = point(n, &seeds(4 * n + 13, seed));
            // The hand-written model's residual is not zero at these arbitrary states, so an
            // agreement is a real check of every component.
            let mut f_hand = vec![0.0; dim];
            hand.residual(t, &y, &yp, &mut f_hand);
            assert!(f_hand.iter().all(|v| v.abs() > 0.0), "{f_hand:?}");
            let c_j = 10f64.powi(i as i32 + 1);
            if let Some(found) = mismatch(&hand, generated.as_ref(), (t, &y, &yp), c_j) {
                panic!("N = {n}, η = {eta}, point {i}: {found}");
            }
        }
    }
}
