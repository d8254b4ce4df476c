//! Times the generated code of one built-in model: the per-call cost of `residual`, `jacobian`
//! and `Jacobian::parts` at a fixed state near its initial state, over `CALLS` calls, the
//! median of `RUNS` runs. Build it in release:
//!
//! ```text
//! cargo run --release -p models --example time_generated -- frms_m2
//! ```
//!
//! This is a measuring tool, not a test: nothing is asserted.

use std::hint::black_box;
use std::time::Instant;

const CALLS: u32 = 1_000_000;
const RUNS: usize = 5;

/// The median over `RUNS` runs of the time per call of `f` in nanoseconds.
fn per_call_ns(mut f: impl FnMut()) -> f64 {
    let mut runs: Vec<f64> = (0..RUNS)
        .map(|_| {
            let start = Instant::now();
            for _ in 0..CALLS {
                f();
            }
            start.elapsed().as_secs_f64() * 1e9 / f64::from(CALLS)
        })
        .collect();
    runs.sort_by(f64::total_cmp);
    runs[RUNS / 2]
}

fn main() {
    let name = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "frms_m2".to_owned());
    let Some(model) = models::registry::builtin(&name) else {
        eprintln!("unknown model `{name}`");
        std::process::exit(2);
    };
    let n = model.info().n_states();
    let (mut y, mut yp) = (vec![0.0; n], vec![0.0; n]);
    model.initial_state(0.0, &mut y, &mut yp);
    // A state away from rest, so that no branch of the model is trivially zero.
    for (i, (y, yp)) in y.iter_mut().zip(&mut yp).enumerate() {
        *y += 0.1 * (i as f64 + 1.0);
        *yp = 0.3 - 0.05 * i as f64;
    }
    let t = 0.0123;
    let mut out = vec![0.0; n];
    let residual = per_call_ns(|| {
        model.residual(black_box(t), black_box(&y), black_box(&yp), &mut out);
        black_box(&out);
    });
    let jac = model
        .jacobian()
        .expect("generated models have an analytic Jacobian");
    let nnz = jac.pattern().nnz();
    let mut values = vec![0.0; nnz];
    let jacobian = per_call_ns(|| {
        jac.values(
            black_box(t),
            black_box(&y),
            black_box(&yp),
            1e3,
            &mut values,
        );
        black_box(&values);
    });
    let (mut dfdy, mut dfdyp) = (vec![0.0; nnz], vec![0.0; nnz]);
    let parts = per_call_ns(|| {
        jac.parts(
            black_box(t),
            black_box(&y),
            black_box(&yp),
            &mut dfdy,
            &mut dfdyp,
        );
        black_box((&dfdy, &dfdyp));
    });
    println!(
        "{name}: residual {residual:.1} ns, jacobian {jacobian:.1} ns, parts {parts:.1} ns \
         per call (median of {RUNS} runs of {CALLS} calls)"
    );
}
