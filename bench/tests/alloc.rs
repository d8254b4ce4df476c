//! No heap allocation per step after set-up, for the hand-written frms model with the runtime
//! solver (dense and sparse LU), and for the generated frms_m2 and frms_m6. `allocation_counter`
//! counts per thread (libtest's main thread allocates at random moments while a test runs,
//! which made a process-wide counter fail 16 runs in 40), and a reallocation counts as an
//! allocation.
//!
//! The count starts with the first step after `Solver::new`. The sparse LU used to grow its
//! factor storage when a later factorisation pivoted into more fill than the first (two
//! reallocations between steps 20 and 46 for N = 8 … 32), so the window of 300 steps covers
//! those steps; the runtime now sizes that storage for the worst fill while setting up.

use bench::frms::FrmsHand;
use bench::measure::{T_END, frms_config};
use runtime::{DaeModel, LinearSolverKind, Solver, StepOutcome};

/// Sets the solver up (allowed to allocate), then counts the allocations of its first `steps`
/// steps. Returns the allocations (reallocations included) and whether the sparse LU was used.
fn allocations_per_run(
    model: &dyn DaeModel,
    linear_solver: LinearSolverKind,
    steps: usize,
) -> (u64, bool) {
    let config = runtime::BdfConfig {
        linear_solver,
        ..frms_config(1e-6)
    };
    let mut solver = Solver::new(model, 0.0, &config).expect("set up");
    let sparse = solver.uses_sparse_lu();
    let info = allocation_counter::measure(|| {
        for _ in 0..steps {
            let outcome = solver.step(T_END).expect("steps");
            assert!(matches!(outcome, StepOutcome::InternalStep { .. }));
        }
    });
    (info.count_total, sparse)
}

#[test]
fn frms_steps_do_not_allocate() {
    let control = allocation_counter::measure(|| {
        drop(std::hint::black_box(vec![0_u8; 16]));
    });
    assert!(
        control.count_total >= 1,
        "the counting allocator is installed"
    );
    for n in [2, 32] {
        let model = FrmsHand::with_modes(n);
        for (kind, expect_sparse) in [
            (LinearSolverKind::Dense, false),
            (LinearSolverKind::Sparse, true),
        ] {
            let (allocs, sparse) = allocations_per_run(&model, kind, 300);
            assert_eq!(sparse, expect_sparse, "N = {n}, {kind:?}");
            assert_eq!(allocs, 0, "N = {n}, {kind:?}");
        }
    }
    // The generated model, started from the hand-written model's consistent initial values.
    for n in [2, 6] {
        let generated =
            models::registry::builtin(&format!("frms_m{n}")).expect("frms_mN is built in");
        let hand = FrmsHand::with_modes(n);
        let model = bench::measure::Started::from(generated.as_ref(), &hand);
        let (allocs, _) = allocations_per_run(&model, LinearSolverKind::Dense, 300);
        assert_eq!(allocs, 0, "generated frms_m{n}");
    }
}
