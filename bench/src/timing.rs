//! Wall-clock timing helpers for the `report` program: medians of repeated runs and per-call
//! times of cheap functions measured in batches.
//!
//! This module knows nothing about models; criterion does the careful statistics in
//! `cargo bench`, these helpers only need to be cheap and stable enough for a summary table.

use std::time::{Duration, Instant};

/// The median wall-clock time of `reps` calls of `f` (at least one), with the last result.
pub fn median_of<T>(reps: usize, mut f: impl FnMut() -> T) -> (Duration, T) {
    let mut times = Vec::with_capacity(reps.max(1));
    let mut last = None;
    for _ in 0..reps.max(1) {
        let start = Instant::now();
        let value = f();
        times.push(start.elapsed());
        last = Some(value);
    }
    times.sort();
    (
        times[times.len() / 2],
        last.expect("at least one repetition"),
    )
}

/// The time of one call of `f`: batches sized to take about 2 ms each, the median over
/// `batches` batches, divided by the batch size.
pub fn per_call(batches: usize, mut f: impl FnMut()) -> Duration {
    // Size the batch from a calibration run of 10 calls.
    let start = Instant::now();
    for _ in 0..10 {
        f();
    }
    let ten = start.elapsed().as_secs_f64().max(1e-9);
    let batch = ((2e-3 / ten * 10.0) as usize).clamp(1, 1_000_000);
    let mut times: Vec<f64> = (0..batches.max(1))
        .map(|_| {
            let start = Instant::now();
            for _ in 0..batch {
                f();
            }
            start.elapsed().as_secs_f64() / batch as f64
        })
        .collect();
    times.sort_by(f64::total_cmp);
    Duration::from_secs_f64(times[times.len() / 2])
}

/// A duration in the most readable unit (ns, µs, ms or s) with three significant digits.
pub fn human(d: Duration) -> String {
    let s = d.as_secs_f64();
    let (value, unit) = if s < 1e-6 {
        (s * 1e9, "ns")
    } else if s < 1e-3 {
        (s * 1e6, "µs")
    } else if s < 1.0 {
        (s * 1e3, "ms")
    } else {
        (s, "s")
    };
    if value >= 100.0 {
        format!("{value:.0} {unit}")
    } else if value >= 10.0 {
        format!("{value:.1} {unit}")
    } else {
        format!("{value:.2} {unit}")
    }
}
