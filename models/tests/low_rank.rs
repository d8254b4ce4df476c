//! The compiler's split of the iteration matrix, G = S + U Wᵀ (the generated models'
//! `runtime::LowRankJacobian`): which built-in models get one, that S + U Wᵀ is the generated
//! G at random points with S written in its declared pattern's order,
//! that a run with `LinearSolverKind::LowRank` reaches the dense LU's peak speed, and that the
//! interpreter (`models::interpreted`, built from the same plan) gives the same split and
//! runs with it.

mod common;

use faer::Mat;
use model_dsl::DeriveOptions;
use models::interpreted::InterpretedModel;
use models::registry;
use runtime::{
    Atol, BdfConfig, DaeModel, LinearSolverKind, LowRankJacobian, LowRankParts, Solver, StepOutcome,
};

/// The model's split, if it has one.
fn split_of(model: &dyn DaeModel) -> Option<&dyn LowRankJacobian> {
    model.jacobian().and_then(|jacobian| jacobian.low_rank())
}

/// The built-in models with a split and its rank: the frms variants from 16 states on (N = 5
/// and 6 modes: 2N + 6 states). Each has the tip acceleration shared by the rotor's and every
/// modal equation, the rotor equation's own modal sum, the supplied work's row and the rotor
/// speed's column (rank 4). Smaller models have fewer than 16 states and get none.
const SPLIT: &[(&str, usize)] = &[("frms_m5", 4), ("frms_m6", 4)];

#[test]
fn exactly_the_large_frms_variants_have_a_split() {
    for entry in registry::builtin_models() {
        let model = (entry.make)();
        let expected = SPLIT.iter().find(|(name, _)| *name == entry.name);
        match (split_of(model.as_ref()).map(|s| s.split()), expected) {
            (Some(split), Some(&(_, rank))) => {
                assert_eq!(split.rank, rank, "{}", entry.name);
                assert_eq!(split.pattern.n(), model.info().n_states(), "{}", entry.name);
            }
            (None, None) => assert!(
                model.info().n_states() < 16,
                "{}: {} states and no split",
                entry.name,
                model.info().n_states()
            ),
            (got, _) => panic!(
                "{}: split {:?}, expected rank {:?}",
                entry.name,
                got.map(|s| s.rank),
                expected.map(|e| e.1)
            ),
        }
    }
}

#[test]
fn s_plus_u_w_transposed_is_the_generated_jacobian() {
    for &(name, _) in SPLIT {
        let model = registry::builtin(name).expect("built in");
        common::assert_split_is_g(name, model.as_ref(), 20, 11);
    }
}

#[test]
fn the_split_outside_its_dimensions_writes_nan() {
    let model = registry::builtin("frms_m6").expect("built in");
    let n = model.info().n_states();
    let split = split_of(model.as_ref()).expect("a split");
    let r = split.split().rank;
    let nnz = split.split().pattern.nnz();
    let (y, yp) = (vec![0.0; n], vec![0.0; n]);
    let mut s = vec![0.0; nnz];
    let mut u = Mat::<f64>::zeros(n, r + 1);
    let mut w = Mat::<f64>::zeros(n, r + 1);
    let parts = LowRankParts {
        s: &mut s,
        u: u.as_mut(),
        w: w.as_mut(),
    };
    split.split_values(0.0, &y, &yp, 1.0, parts);
    assert!(s[0].is_nan() && u[(0, r)].is_nan() && w[(n - 1, 0)].is_nan());
}

/// The peak rotor speed of frms_m6 over the first 0.2 s (the start-up overshoot) with
/// `kind`, the solver's step count and how many of its factorisations used the Woodbury solve
/// (all but those that fell back to the dense LU).
fn peak_speed(kind: LinearSolverKind) -> (f64, usize, usize) {
    let model = registry::builtin("frms_m6").expect("built in");
    peak_speed_of(model.as_ref(), kind)
}

/// As [`peak_speed`], for any frms `model`.
fn peak_speed_of(model: &dyn DaeModel, kind: LinearSolverKind) -> (f64, usize, usize) {
    let omega = model
        .info()
        .state_index("der(theta_m)")
        .expect("frms has the rotor speed");
    let config = BdfConfig {
        rtol: 1e-8,
        atol: Atol::Scalar(1e-11),
        stop_time: Some(0.2),
        linear_solver: kind,
        ..BdfConfig::default()
    };
    let mut solver = Solver::new(model, 0.0, &config).expect("sets up");
    assert_eq!(solver.uses_low_rank(), kind == LinearSolverKind::LowRank);
    let mut peak = f64::NEG_INFINITY;
    loop {
        let outcome = solver.step(0.2).expect("the run succeeds");
        peak = peak.max(solver.y()[omega]);
        if let StepOutcome::StopTime { .. } = outcome {
            break;
        }
    }
    let factorizations = solver.statistics().lu_factorizations;
    let woodbury = if kind == LinearSolverKind::LowRank {
        factorizations - solver.low_rank_dense_fallbacks()
    } else {
        0
    };
    (peak, solver.statistics().steps, woodbury)
}

/// The largest relative change of the peak speed accepted between the two solves: as for the
/// hand-written model (`bench/tests/low_rank.rs`), three times the spread that round-off alone
/// causes between two exact factorisations at rtol 1e-8.
const PEAK_TOLERANCE: f64 = 5e-6;

#[test]
fn a_low_rank_run_of_generated_frms_reaches_the_dense_peak_speed() {
    let (dense, dense_steps, _) = peak_speed(LinearSolverKind::Dense);
    let (low_rank, low_rank_steps, woodbury) = peak_speed(LinearSolverKind::LowRank);
    let context = format!(
        "peak ω {low_rank} with LowRank, {dense} with Dense; {low_rank_steps} and {dense_steps} \
         steps; {woodbury} Woodbury factorisations"
    );
    // S is regular along the run: the split is what factorises, not the dense fallback.
    assert!(woodbury > 10, "{context}");
    assert!(
        (low_rank - dense).abs() <= PEAK_TOLERANCE * dense,
        "{context}"
    );
    assert!(
        dense_steps.abs_diff(low_rank_steps) as f64 <= 0.1 * dense_steps as f64,
        "{context}"
    );
    // A start-up of a few hundred rad/s: the run went somewhere.
    assert!(dense > 50.0, "{context}");
    eprintln!("{context}");
}

/// The interpreter over the registry entry's own source and mode count.
fn interpreted(name: &str) -> InterpretedModel {
    let entry = registry::builtin_info(name).expect("built in");
    let options = DeriveOptions {
        modes: entry.modes,
        ..DeriveOptions::default()
    };
    let system = model_dsl::compile(entry.source, &options).expect("the built-in compiles");
    InterpretedModel::new(&system)
}

/// S, U and W of `split` at a point, NaN-filled first so that an unwritten entry shows.
fn split_at(
    split: &dyn LowRankJacobian,
    n: usize,
    (t, y, yp, c_j): (f64, &[f64], &[f64], f64),
) -> (Vec<f64>, Mat<f64>, Mat<f64>) {
    let structure = split.split();
    let r = structure.rank;
    let mut s = vec![f64::NAN; structure.pattern.nnz()];
    let mut u = Mat::<f64>::from_fn(n, r, |_, _| f64::NAN);
    let mut w = Mat::<f64>::from_fn(n, r, |_, _| f64::NAN);
    let parts = LowRankParts {
        s: &mut s,
        u: u.as_mut(),
        w: w.as_mut(),
    };
    split.split_values(t, y, yp, c_j, parts);
    (s, u, w)
}

#[test]
fn the_interpreter_gives_the_generated_split() {
    for &(name, _) in SPLIT {
        let compiled = registry::builtin(name).expect("built in");
        let reference = interpreted(name);
        let n = compiled.info().n_states();
        let a = split_of(compiled.as_ref()).expect("a compiled split");
        let b = split_of(&reference).expect("an interpreted split");
        assert_eq!(a.split().pattern, b.split().pattern, "{name}: S's pattern");
        assert_eq!(a.split().rank, b.split().rank, "{name}: the rank");
        let mut rng = common::SplitMix::new(23);
        for point in 0..20 {
            let (t, y, yp) = common::random_point(compiled.as_ref(), &mut rng);
            let c_j = 10f64.powf(1.0 + 3.0 * (1.0 + rng.symmetric()));
            let at = (t, y.as_slice(), yp.as_slice(), c_j);
            let (s_a, u_a, w_a) = split_at(a, n, at);
            let (s_b, u_b, w_b) = split_at(b, n, at);
            for (k, (&x, &z)) in s_a.iter().zip(&s_b).enumerate() {
                let what = format!("{name}: S value {k} at point {point}");
                common::assert_close(&what, x, z, 1e-12, 1e-300);
            }
            for (which, x, z) in [("U", &u_a, &u_b), ("W", &w_a, &w_b)] {
                for i in 0..n {
                    for k in 0..x.ncols() {
                        let what = format!("{name}: {which}[({i}, {k})] at point {point}");
                        common::assert_close(&what, x[(i, k)], z[(i, k)], 1e-12, 1e-300);
                    }
                }
            }
        }
    }
}

#[test]
fn a_low_rank_run_of_interpreted_frms_reaches_the_compiled_peak_speed() {
    let model = interpreted("frms_m6");
    let (compiled, compiled_steps, _) = peak_speed(LinearSolverKind::LowRank);
    let (peak, steps, woodbury) = peak_speed_of(&model, LinearSolverKind::LowRank);
    let context = format!(
        "peak ω {peak} interpreted, {compiled} compiled; {steps} and {compiled_steps} steps; \
         {woodbury} Woodbury factorisations"
    );
    assert!(woodbury > 10, "{context}");
    assert!(
        (peak - compiled).abs() <= PEAK_TOLERANCE * compiled,
        "{context}"
    );
    eprintln!("{context}");
}
