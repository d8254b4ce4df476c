//! No allocation while stepping: after `Solver::new` every work array exists, and `step_to`,
//! `step` and `interpolate` must not touch the heap. `allocation_counter` counts per thread
//! (the test harness's own thread allocates at random moments while a test runs, which made a
//! process-wide counter fail one run in five), and a reallocation counts as an allocation.

use test_support::dense_jacobian;

use faer::MatMut;
use std::sync::LazyLock;

use runtime::{Atol, BdfConfig, DaeModel, Jacobian, ModelInfo, Solver, StepOutcome};

/// A 10-state stiff linear chain y_i′ = −(i + 1)^2 y_i + y_{i−1}.
struct Chain {
    jacobian: bool,
}

impl DaeModel for Chain {
    fn info(&self) -> &ModelInfo {
        static INFO: LazyLock<ModelInfo> = LazyLock::new(|| ModelInfo::new("chain", 10));
        &INFO
    }
    fn initial_state(&self, _t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        y0.fill(1.0);
        yp0.fill(0.0);
    }
    fn residual(&self, _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        for i in 0..10 {
            let k = ((i + 1) * (i + 1)) as f64;
            let coupling = if i > 0 { y[i - 1] } else { 0.0 };
            out[i] = yp[i] + k * y[i] - coupling;
        }
    }
    fn jacobian(&self) -> Option<&dyn Jacobian> {
        self.jacobian.then_some(self as &dyn Jacobian)
    }
}

impl Chain {
    fn dense_jacobian(&self, _t: f64, _y: &[f64], _yp: &[f64], c_j: f64, mut jac: MatMut<'_, f64>) {
        for i in 0..10 {
            for j in 0..10 {
                jac[(i, j)] = 0.0;
            }
            jac[(i, i)] = c_j + ((i + 1) * (i + 1)) as f64;
            if i > 0 {
                jac[(i, i - 1)] = -1.0;
            }
        }
    }
}

dense_jacobian!(Chain);

/// Sets the solver up (allowed to allocate), then counts allocations while it steps.
fn allocations_while_stepping(model: &dyn DaeModel, config: &BdfConfig, outputs: &[f64]) -> u64 {
    let n = model.info().n_states();
    let mut solver = Solver::new(model, 0.0, config).expect("set up");
    let mut y = vec![0.0; n];
    let mut yp = vec![0.0; n];
    let mut steps_seen = 0;
    let info = allocation_counter::measure(|| {
        for &t in outputs {
            let outcome = solver.step_to(t).expect("steps");
            assert_eq!(outcome, StepOutcome::Reached { t });
            solver
                .interpolate(t, &mut y, &mut yp)
                .expect("inside the last step");
        }
        // A few single steps too.
        let t_end = outputs.last().copied().unwrap_or(1.0) * 10.0;
        for _ in 0..20 {
            if let StepOutcome::InternalStep { .. } = solver.step(t_end).expect("steps") {
                steps_seen += 1;
            }
        }
    });
    assert_eq!(steps_seen, 20);
    assert!(solver.statistics().steps > 50, "the run must actually step");
    info.count_total
}

#[test]
fn stepping_does_not_allocate() {
    // Control: the counter does see an allocation made inside a region.
    let control = allocation_counter::measure(|| {
        drop(std::hint::black_box(vec![0_u8; 16]));
    });
    assert!(
        control.count_total >= 1,
        "the counting allocator is installed"
    );

    let rober = test_support::Robertson { dae: false };
    let rober_dae = test_support::Robertson { dae: true };
    let config = BdfConfig {
        rtol: 1e-6,
        atol: Atol::Vector(vec![1e-10, 1e-16, 1e-8]),
        ..BdfConfig::default()
    };
    let outputs = [1e-3, 0.1, 1.0, 10.0, 100.0, 1e3, 1e4, 1e5];
    assert_eq!(
        allocations_while_stepping(&rober, &config, &outputs),
        0,
        "Robertson ODE"
    );
    assert_eq!(
        allocations_while_stepping(&rober_dae, &config, &outputs),
        0,
        "Robertson DAE"
    );
    // The sparse LU reuses its factor storage once the first factorisation (made while setting
    // up, for the initial values) has sized it.
    let heat = test_support::Heat::new(100);
    let sparse = BdfConfig {
        linear_solver: runtime::LinearSolverKind::Sparse,
        ..BdfConfig::default()
    };
    assert!(
        Solver::new(&heat, 0.0, &sparse)
            .expect("set up")
            .uses_sparse_lu()
    );
    assert_eq!(
        allocations_while_stepping(&heat, &sparse, &[1e-4, 1e-3, 0.01, 0.1]),
        0,
        "heat equation, sparse LU"
    );
    let chain_config = BdfConfig::default();
    let chain_outputs = [0.01, 0.1, 0.5, 1.0, 2.0, 5.0];
    for jacobian in [true, false] {
        let chain = Chain { jacobian };
        assert_eq!(
            allocations_while_stepping(&chain, &chain_config, &chain_outputs),
            0,
            "10-state chain, analytic Jacobian: {jacobian}"
        );
    }
}

/// The 10-state chain with two switches that stay put while it is measured: a state switch
/// (y₀ > 0.2, root-found on every step; it crosses only at t = ln 5) and a time switch at
/// t = 50 (a stop time of the inner solver).
struct SwitchedChain {
    modes: std::cell::RefCell<[i8; 2]>,
}

impl DaeModel for SwitchedChain {
    fn info(&self) -> &ModelInfo {
        static INFO: LazyLock<ModelInfo> = LazyLock::new(|| {
            ModelInfo::new("switched_chain", 10).with_switches(&["y[0] - 0.2", "t - 50"])
        });
        &INFO
    }
    fn initial_state(&self, t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        Chain { jacobian: false }.initial_state(t0, y0, yp0);
    }
    fn residual(&self, t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        Chain { jacobian: false }.residual(t, y, yp, out);
        let modes = self.modes.borrow();
        out[1] -= 0.1 * f64::from(modes[0]) + 0.1 * f64::from(modes[1]);
    }
    fn switching_functions(&self, t: f64, y: &[f64], _yp: &[f64], out: &mut [f64]) {
        out[0] = y[0] - 0.2;
        out[1] = t - 50.0;
    }
    fn set_modes(&self, modes: &[i8]) {
        self.modes.borrow_mut().copy_from_slice(modes);
    }
    fn time_switch(&self, switch_idx: usize) -> Option<(f64, f64)> {
        (switch_idx == 1).then_some((50.0, 1.0))
    }
}

#[test]
fn hybrid_stepping_between_events_does_not_allocate() {
    let model = SwitchedChain {
        modes: std::cell::RefCell::new([1, 1]),
    };
    let config = BdfConfig::default();
    let mut solver = runtime::HybridSolver::new(&model, 0.0, &config).expect("set up");
    assert_eq!(solver.modes(), [1, -1]);
    solver.step_to(0.01).expect("steps");
    let info = allocation_counter::measure(|| {
        for t in [0.1, 0.5, 1.0, 1.5] {
            assert_eq!(
                solver.step_to(t).expect("steps"),
                StepOutcome::Reached { t }
            );
        }
    });
    assert!(solver.statistics().steps > 20, "the run must actually step");
    assert_eq!(info.count_total, 0, "between events");
    // The switch does fire later (so the measured stretch did search for roots).
    solver.step_to(2.0).expect("steps");
    assert_eq!(solver.modes(), [-1, -1]);
    assert_eq!(solver.statistics().state_events, 1);
}
