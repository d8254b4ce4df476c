//! Measures the one-time reallocations of the sparse LU while stepping the hand-written frms
//! model (a diagnostic for BENCHMARKS.md): `cargo run --release -p bench --example realloc`.
use stats_alloc::{INSTRUMENTED_SYSTEM, Region, StatsAlloc};
use std::alloc::System;
#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;
fn main() {
    for n in [1, 2, 4, 8, 16, 32] {
        let model = bench::frms::FrmsHand::with_modes(n);
        let config = runtime::BdfConfig {
            max_steps: 10_000_000,
            linear_solver: runtime::LinearSolverKind::Sparse,
            ..bench::measure::frms_config(1e-6)
        };
        let mut solver = runtime::Solver::new(&model, 0.0, &config).unwrap();
        let mut events = vec![];
        let mut step = 0;
        let t0 = std::time::Instant::now();
        loop {
            let region = Region::new(GLOBAL);
            let out = solver.step(0.5).unwrap();
            let c = region.change();
            if c.allocations + c.reallocations > 0 {
                events.push((step, c.allocations, c.reallocations, c.bytes_reallocated));
            }
            step += 1;
            if let runtime::StepOutcome::StopTime { .. } = out {
                break;
            }
        }
        println!(
            "N={n} steps={step} events={events:?} t={:?}\n{}",
            t0.elapsed(),
            solver.statistics()
        );
    }
}
