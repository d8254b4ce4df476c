//! The low-rank linear solver ([`LinearSolverKind::LowRank`]) inside the solver: on a small
//! nonlinear system whose iteration matrix is a tridiagonal S plus a rank-two U Wᵀ (a rank-one
//! mass coupling and one dense row), it must reproduce the dense LU's solution and step counts,
//! step without allocating, and fall back to the dense LU for a model without a split.

use faer::MatMut;
use std::sync::LazyLock;

use runtime::{
    Atol, BdfConfig, DaeModel, Jacobian, LinearSolverKind, LowRank, LowRankJacobian, LowRankParts,
    ModelInfo, Pattern, Solver, StepOutcome,
};

const N: usize = 12;

/// F_i = y′_i + a_i (a·y′) + Σ_j K_ij y_j + 0.1 y_i³ + δ_i0 (b·y) − δ_i1 sin(5t) with K
/// tridiagonal (2(i + 1) on the diagonal, −0.5 beside it): a stiff, damped system with a
/// dense mass matrix I + a aᵀ and a dense first row. G = S + U Wᵀ with S = K + diag(0.3 y²) +
/// c_j I (tridiagonal), U = [c_j a, e₀], W = [a, b].
struct Coupled {
    split: bool,
}

fn a(i: usize) -> f64 {
    0.3 * (i as f64).cos()
}

fn b(j: usize) -> f64 {
    0.2 * ((j + 1) as f64).sin()
}

fn stiffness(i: usize, j: usize) -> f64 {
    if i == j {
        2.0 * (i + 1) as f64
    } else if i.abs_diff(j) == 1 {
        -0.5
    } else {
        0.0
    }
}

/// The tridiagonal pattern of S.
fn tridiagonal() -> Pattern {
    Pattern::from_entries(
        N,
        (0..N).flat_map(|i| (i.saturating_sub(1)..(i + 2).min(N)).map(move |j| (i, j))),
    )
    .expect("in range")
}

impl Coupled {
    /// S at (y, c_j), entry (i, j).
    fn s(y: &[f64], c_j: f64, i: usize, j: usize) -> f64 {
        stiffness(i, j) + if i == j { 0.3 * y[i] * y[i] + c_j } else { 0.0 }
    }
}

impl DaeModel for Coupled {
    fn info(&self) -> &ModelInfo {
        static INFO: LazyLock<ModelInfo> = LazyLock::new(|| ModelInfo::new("coupled", N));
        &INFO
    }
    fn initial_state(&self, _t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        y0.fill(1.0);
        yp0.fill(0.0);
    }
    fn residual(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        let a_yp: f64 = (0..N).map(|j| a(j) * yp[j]).sum();
        let b_y: f64 = (0..N).map(|j| b(j) * y[j]).sum();
        for i in 0..N {
            let k_y: f64 = (i.saturating_sub(1)..(i + 2).min(N))
                .map(|j| stiffness(i, j) * y[j])
                .sum();
            out[i] = yp[i] + a(i) * a_yp + k_y + 0.1 * y[i].powi(3);
        }
        out[0] += b_y;
        out[1] -= (5.0 * t).sin();
    }
    fn jacobian(&self) -> Option<&dyn Jacobian> {
        Some(self)
    }
}

impl Jacobian for Coupled {
    fn pattern(&self) -> Pattern {
        Pattern::dense(N)
    }
    fn values(&self, _t: f64, y: &[f64], _yp: &[f64], c_j: f64, values: &mut [f64]) {
        let mut jac = MatMut::from_column_major_slice_mut(values, N, N);
        for i in 0..N {
            for j in 0..N {
                jac[(i, j)] = Self::s(y, c_j, i, j) + c_j * a(i) * a(j);
            }
        }
        for j in 0..N {
            jac[(0, j)] += b(j);
        }
    }
    fn low_rank(&self) -> Option<&dyn LowRankJacobian> {
        self.split.then_some(self as &dyn LowRankJacobian)
    }
}

impl LowRankJacobian for Coupled {
    fn split(&self) -> LowRank {
        LowRank {
            pattern: tridiagonal(),
            rank: 2,
        }
    }
    fn split_values(&self, _t: f64, y: &[f64], _yp: &[f64], c_j: f64, parts: LowRankParts<'_>) {
        let LowRankParts { s, mut u, mut w } = parts;
        // Column by column, rows ascending (the pattern's order), without allocating.
        let mut k = 0;
        for j in 0..N {
            for i in j.saturating_sub(1)..(j + 2).min(N) {
                s[k] = Self::s(y, c_j, i, j);
                k += 1;
            }
        }
        for i in 0..N {
            u[(i, 0)] = c_j * a(i);
            w[(i, 0)] = a(i);
            u[(i, 1)] = if i == 0 { 1.0 } else { 0.0 };
            w[(i, 1)] = b(i);
        }
    }
}

fn config(kind: LinearSolverKind) -> BdfConfig {
    BdfConfig {
        rtol: 1e-8,
        atol: Atol::Scalar(1e-10),
        linear_solver: kind,
        ..BdfConfig::default()
    }
}

/// Integrates to t = 2; returns y(2), the step count and the number of LU factorisations.
fn run(model: &Coupled, kind: LinearSolverKind) -> (Vec<f64>, usize, usize, bool) {
    let mut solver = Solver::new(model, 0.0, &config(kind)).expect("set up");
    assert_eq!(
        solver.step_to(2.0).expect("steps"),
        StepOutcome::Reached { t: 2.0 }
    );
    assert_eq!(solver.low_rank_dense_fallbacks(), 0);
    let stats = solver.statistics();
    (
        solver.y().to_vec(),
        stats.steps,
        stats.lu_factorizations,
        solver.uses_low_rank(),
    )
}

#[test]
fn low_rank_solve_reproduces_the_dense_run() {
    let model = Coupled { split: true };
    let (y_dense, steps_dense, nlu_dense, low_rank_dense) = run(&model, LinearSolverKind::Dense);
    let (y_low, steps_low, nlu_low, low_rank_low) = run(&model, LinearSolverKind::LowRank);
    assert!(!low_rank_dense && low_rank_low);
    let scale = y_dense.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    assert!(
        scale > 1e-3,
        "the solution must not have decayed to nothing: {scale:e}"
    );
    for i in 0..N {
        assert!(
            (y_low[i] - y_dense[i]).abs() <= 1e-6 * scale,
            "y[{i}] = {} with LowRank, {} with Dense",
            y_low[i],
            y_dense[i]
        );
    }
    // Both solve the same Newton systems up to round-off, so they take nearly the same steps.
    let close = |x: usize, y: usize| x.abs_diff(y) as f64 <= 0.05 * y as f64 + 2.0;
    assert!(
        close(steps_low, steps_dense),
        "{steps_low} against {steps_dense} steps"
    );
    assert!(
        close(nlu_low, nlu_dense),
        "{nlu_low} against {nlu_dense} LUs"
    );
}

#[test]
fn low_rank_without_a_split_falls_back_to_the_dense_lu() {
    let model = Coupled { split: false };
    let (y_dense, _, _, _) = run(&model, LinearSolverKind::Dense);
    let (y_fallback, _, _, low_rank) = run(&model, LinearSolverKind::LowRank);
    assert!(!low_rank);
    assert_eq!(y_fallback, y_dense);
}

#[test]
fn low_rank_stepping_does_not_allocate() {
    let model = Coupled { split: true };
    let mut solver = Solver::new(&model, 0.0, &config(LinearSolverKind::LowRank)).expect("set up");
    assert!(solver.uses_low_rank());
    let info = allocation_counter::measure(|| {
        for i in 1..=20 {
            let t = 0.1 * i as f64;
            assert_eq!(
                solver.step_to(t).expect("steps"),
                StepOutcome::Reached { t }
            );
        }
    });
    assert!(solver.statistics().steps > 50, "the run must actually step");
    assert!(
        solver.statistics().lu_factorizations > 5,
        "and re-factorise"
    );
    assert_eq!(info.count_total, 0);
}
