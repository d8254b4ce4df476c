//! What the event-driven solver costs a model without events: the generated frms (N = 2, the
//! paper's run, and N = 8) sampled every 0.1 ms over [0, 0.5] s at rtol 1e-6, as `lmc`
//! samples it, once with the plain `Solver` and once with `HybridSolver` (which `lmc` uses since
//! events landed), alternating, the median of `reps` runs each:
//! `cargo run --release -p bench --example hybrid_overhead [reps]` (default 7).
//! Prints the steps of both (they must be equal: the hybrid solver makes the plain solver's
//! calls) and the ratio Hybrid/Plain of the wall-clock times.
use std::time::{Duration, Instant};

use bench::measure::{frms_config, generated_frms};
use runtime::{BdfConfig, DaeModel, HybridSolver, Solver, Statistics};

/// The output grid of a paper run: every 0.1 ms up to 0.5 s.
fn grid() -> Vec<f64> {
    (0..=5000).map(|k| k as f64 * 1e-4).collect()
}

/// What a timed run needs of a solver; the plain and the hybrid solver both have it.
trait Stepping {
    fn advance_to(&mut self, t: f64);
    fn first_state(&self) -> f64;
    fn counters(&self) -> Statistics;
}

/// Both solvers have the same three methods; the impls differ only in the type.
macro_rules! stepping {
    ($solver:ty) => {
        impl Stepping for $solver {
            fn advance_to(&mut self, t: f64) {
                self.step_to(t).expect("frms runs");
            }
            fn first_state(&self) -> f64 {
                self.y()[0]
            }
            fn counters(&self) -> Statistics {
                self.statistics().clone()
            }
        }
    };
}

stepping!(Solver<'_>);
stepping!(HybridSolver<'_>);

/// Sets a solver up with `make` and steps it over `times`, timing both.
fn timed<S: Stepping>(make: impl FnOnce() -> S, times: &[f64]) -> (Duration, Statistics) {
    let start = Instant::now();
    let mut solver = make();
    let mut sum = 0.0;
    for &t in times {
        solver.advance_to(t);
        sum += solver.first_state();
    }
    std::hint::black_box(sum);
    (start.elapsed(), solver.counters())
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn main() {
    let reps: usize = std::env::args()
        .nth(1)
        .and_then(|arg| arg.parse().ok())
        .unwrap_or(7);
    let times = grid();
    let config = BdfConfig {
        stop_time: None,
        ..frms_config(1e-6)
    };
    println!("| N | steps plain | steps hybrid | plain | hybrid | hybrid/plain |");
    println!("|---:|---:|---:|---:|---:|---:|");
    for n in [2, 8] {
        let model = generated_frms(n).expect("a generated frms");
        let (mut a, mut b) = (Vec::new(), Vec::new());
        let (mut steps_a, mut steps_b) = (0, 0);
        for _ in 0..reps {
            let model: &dyn DaeModel = model.as_ref();
            let (t, s) = timed(
                || Solver::new(model, 0.0, &config).expect("frms sets up"),
                &times,
            );
            a.push(t);
            steps_a = s.steps;
            let (t, s) = timed(
                || HybridSolver::new(model, 0.0, &config).expect("frms sets up"),
                &times,
            );
            b.push(t);
            steps_b = s.steps;
        }
        let (a, b) = (median(a), median(b));
        println!(
            "| {n} | {steps_a} | {steps_b} | {:.2} ms | {:.2} ms | {:.3} |",
            a.as_secs_f64() * 1e3,
            b.as_secs_f64() * 1e3,
            b.as_secs_f64() / a.as_secs_f64()
        );
    }
}
