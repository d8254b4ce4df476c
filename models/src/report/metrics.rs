//! Step-response figures of one sampled signal: steady value, peak, overshoot, settling time.
//!
//! This module owns [`step_metrics`] and its result [`StepMetrics`].
//! It works on plain slices of sample times and values, which need not be uniformly spaced
//! (a variable-step solver's output can be used directly); it must not know which model,
//! quantity or unit the signal has, nor anything about files or plots.

/// The step-response figures of one signal, as computed by [`step_metrics`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepMetrics {
    /// The time average of the signal over the steady window (NaN when the window does not
    /// overlap the samples).
    pub steady: f64,
    /// The largest value, refined between samples (see [`step_metrics`]).
    pub peak: f64,
    /// The time of [`StepMetrics::peak`].
    pub peak_time: f64,
    /// `(peak − target) / target · 100`, the overshoot of eq. (21) of the paper.
    pub overshoot_percent: f64,
    /// The last time the signal is outside the band `target ± band·|target|`, or `None` when
    /// the last sample is still outside (the signal never settles within the record).
    /// A signal that is inside from the first sample on settles at the first sample time.
    pub settling_time: Option<f64>,
    /// The last sample.
    pub final_value: f64,
}

/// Computes the step-response figures of the signal `y(t)` against the value `target` it
/// should reach.
///
/// - `steady` is the trapezoidal time average `∫ y dt / (b − a)` over `steady_window = (a, b)`,
///   clipped to the sampled interval, with the signal interpolated linearly at the window's
///   ends; weighting by time keeps it right for non-uniform sampling.
///   A window of zero length gives the interpolated value at that time.
/// - `peak` is the maximum sample refined by the vertex of the parabola through it and its two
///   neighbours (successive parabolic interpolation, Press et al., *Numerical Recipes*, 3rd
///   ed., eq. 10.3.1, written for non-uniform abscissae).
///   Sampling a smooth maximum at spacing `h` misses it by O(h) in time and O(h²) in value; the
///   vertex misses it by O(h²) in time and O(h³) in value (the interpolation error of the
///   parabola), so a coarse record still gives an accurate overshoot.
///   A maximum at the first or last sample is not refined.
/// - `overshoot_percent` is relative to `target` (infinite or NaN for a zero target).
/// - `settling_time` is the time at which the signal last leaves the band
///   `|y − target| ≤ band·|target|`, interpolated linearly between the last outside sample and
///   the next one; see [`StepMetrics::settling_time`] for the two edge cases.
///
/// NaN samples are skipped by the peak search. An empty record gives NaN figures and no
/// settling time.
///
/// # Panics
/// If `t` and `y` have different lengths: that is a caller's bug, not a property of the data.
pub fn step_metrics(
    t: &[f64],
    y: &[f64],
    target: f64,
    steady_window: (f64, f64),
    band: f64,
) -> StepMetrics {
    assert_eq!(
        t.len(),
        y.len(),
        "step_metrics needs one sample time per sample value"
    );
    let (peak_time, peak) = refined_peak(t, y);
    StepMetrics {
        steady: time_average(t, y, steady_window),
        peak,
        peak_time,
        overshoot_percent: (peak - target) / target * 100.0,
        settling_time: settling_time(t, y, target, band),
        final_value: y.last().copied().unwrap_or(f64::NAN),
    }
}

/// The trapezoidal time average of the piecewise-linear interpolant over the window.
fn time_average(t: &[f64], y: &[f64], (start, end): (f64, f64)) -> f64 {
    let (Some(&first), Some(&last)) = (t.first(), t.last()) else {
        return f64::NAN;
    };
    let start = start.max(first);
    let end = end.min(last);
    if start.is_nan() || end.is_nan() || start > end {
        return f64::NAN;
    }
    if start == end {
        return interpolate(t, y, start);
    }
    let mut integral = 0.0;
    for i in 1..t.len() {
        let (t0, t1) = (t[i - 1], t[i]);
        let lo = t0.max(start);
        let hi = t1.min(end);
        if hi <= lo {
            continue;
        }
        // The interpolant is linear on [t0, t1], so the trapezoid on the clipped piece
        // [lo, hi] is exact for it.
        let y_lo = lerp(t0, y[i - 1], t1, y[i], lo);
        let y_hi = lerp(t0, y[i - 1], t1, y[i], hi);
        integral += 0.5 * (y_lo + y_hi) * (hi - lo);
    }
    integral / (end - start)
}

/// The value of the line through (t0, y0) and (t1, y1) at `at`, for t0 < t1.
fn lerp(t0: f64, y0: f64, t1: f64, y1: f64, at: f64) -> f64 {
    if at <= t0 {
        y0
    } else if at >= t1 {
        y1
    } else {
        y0 + (y1 - y0) * (at - t0) / (t1 - t0)
    }
}

/// The piecewise-linear interpolant at `at`, which lies within the sampled interval.
fn interpolate(t: &[f64], y: &[f64], at: f64) -> f64 {
    // The first sample time not before `at`; samples are sorted by time.
    let i = t.partition_point(|&ti| ti < at);
    if i == 0 {
        y[0]
    } else if i == t.len() {
        y[t.len() - 1]
    } else {
        lerp(t[i - 1], y[i - 1], t[i], y[i], at)
    }
}

/// The largest sample, refined by the vertex of the parabola through it and its neighbours.
fn refined_peak(t: &[f64], y: &[f64]) -> (f64, f64) {
    // The first of equal maxima wins, so a plateau reports its start.
    let mut best: Option<usize> = None;
    for (i, &value) in y.iter().enumerate() {
        if !value.is_nan() && best.is_none_or(|b| value > y[b]) {
            best = Some(i);
        }
    }
    let Some(i) = best else {
        return (f64::NAN, f64::NAN);
    };
    if i == 0 || i + 1 == y.len() {
        return (t[i], y[i]);
    }
    let (ta, tb, tc) = (t[i - 1], t[i], t[i + 1]);
    let (ya, yb, yc) = (y[i - 1], y[i], y[i + 1]);
    // Vertex of the parabola through three points (Numerical Recipes eq. 10.3.1):
    // x = b − ½·[(b−a)²(f_b−f_c) − (b−c)²(f_b−f_a)] / [(b−a)(f_b−f_c) − (b−c)(f_b−f_a)].
    let p = (tb - ta) * (yb - yc);
    let q = (tb - tc) * (yb - ya);
    let denominator = p - q;
    // A zero or non-finite denominator is a flat top or NaN neighbours: no curvature to use.
    if !(denominator.is_finite() && denominator != 0.0) {
        return (tb, yb);
    }
    let vertex = tb - 0.5 * ((tb - ta) * p - (tb - tc) * q) / denominator;
    // With yb the largest of the three the vertex lies in [ta, tc]; the clamp only guards
    // against rounding.
    let vertex = vertex.clamp(ta, tc);
    // The parabola's value at the vertex, from Newton's divided differences.
    let d1 = (yb - ya) / (tb - ta);
    let d2 = ((yc - yb) / (tc - tb) - d1) / (tc - ta);
    let value = ya + (vertex - ta) * (d1 + (vertex - tb) * d2);
    if value.is_finite() && value >= yb {
        (vertex, value)
    } else {
        (tb, yb)
    }
}

/// The time the signal last leaves the band `|y − target| ≤ band·|target|`.
fn settling_time(t: &[f64], y: &[f64], target: f64, band: f64) -> Option<f64> {
    let tolerance = band * target.abs();
    // NaN counts as outside: an undefined sample is not a settled one.
    let outside = |value: f64| {
        let deviation = (value - target).abs();
        deviation.is_nan() || deviation > tolerance
    };
    let last_outside = match y.iter().rposition(|&value| outside(value)) {
        None => return t.first().copied(),
        Some(i) if i + 1 == y.len() => return None,
        Some(i) => i,
    };
    let (t0, y0) = (t[last_outside], y[last_outside]);
    let (t1, y1) = (t[last_outside + 1], y[last_outside + 1]);
    // The band edge that the signal crosses on its way in is the one on y0's side.
    let edge = if y0 > target {
        target + tolerance
    } else {
        target - tolerance
    };
    if !(y0.is_finite() && y1 != y0) {
        return Some(t1);
    }
    let fraction = ((edge - y0) / (y1 - y0)).clamp(0.0, 1.0);
    Some(t0 + fraction * (t1 - t0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// The unit step response of ẍ + 2ζω_n ẋ + ω_n² x = ω_n² for 0 < ζ < 1:
    /// x(t) = 1 − e^{−ζω_n t}·(cos ω_d t + ζ/√(1−ζ²)·sin ω_d t), ω_d = ω_n√(1−ζ²).
    fn second_order_step(zeta: f64, omega_n: f64, t: f64) -> f64 {
        let root = (1.0 - zeta * zeta).sqrt();
        let omega_d = omega_n * root;
        1.0 - (-zeta * omega_n * t).exp()
            * ((omega_d * t).cos() + zeta / root * (omega_d * t).sin())
    }

    fn sampled(n: usize, end: f64, f: impl Fn(f64) -> f64) -> (Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..n).map(|i| end * i as f64 / (n - 1) as f64).collect();
        let y = t.iter().map(|&ti| f(ti)).collect();
        (t, y)
    }

    /// Peak time π/ω_d and overshoot e^{−ζπ/√(1−ζ²)}, the textbook closed forms.
    fn closed_form_peak(zeta: f64, omega_n: f64) -> (f64, f64) {
        let root = (1.0 - zeta * zeta).sqrt();
        (PI / (omega_n * root), 1.0 + (-zeta * PI / root).exp())
    }

    #[test]
    fn second_order_peak_matches_the_closed_form_with_fine_sampling() {
        let (zeta, omega_n) = (0.2, 10.0);
        let (t, y) = sampled(20_001, 2.0, |t| second_order_step(zeta, omega_n, t));
        let m = step_metrics(&t, &y, 1.0, (1.5, 2.0), 0.02);
        let (peak_time, peak) = closed_form_peak(zeta, omega_n);
        assert!((m.peak_time - peak_time).abs() < 1e-6, "{m:?}");
        assert!((m.peak - peak).abs() < 1e-6, "{m:?}");
        assert!(
            (m.overshoot_percent - (peak - 1.0) * 100.0).abs() < 1e-4,
            "{m:?}"
        );
    }

    #[test]
    fn parabola_refinement_makes_coarse_sampling_accurate() {
        let (zeta, omega_n) = (0.2, 10.0);
        let (peak_time, peak) = closed_form_peak(zeta, omega_n);
        // 121 samples over 2 s: 16.7 ms apart, about 38 samples per oscillation period, and
        // placed so that no sample falls near the true peak.
        let (t, y) = sampled(121, 2.0, |t| second_order_step(zeta, omega_n, t));
        let m = step_metrics(&t, &y, 1.0, (1.5, 2.0), 0.02);
        assert!((m.peak_time - peak_time).abs() < 5e-4, "{m:?}");
        assert!((m.peak - peak).abs() < 1e-4, "{m:?}");
        // Without the refinement the best sample is off by far more, in value and in time.
        let (raw_index, raw) =
            y.iter()
                .copied()
                .enumerate()
                .fold((0, f64::NEG_INFINITY), |best, (i, v)| {
                    if v > best.1 { (i, v) } else { best }
                });
        assert!((raw - peak).abs() > 3e-4, "raw {raw} vs {peak}");
        assert!(
            (t[raw_index] - peak_time).abs() > 3e-3,
            "raw {} vs {peak_time}",
            t[raw_index]
        );
    }

    #[test]
    fn refinement_is_exact_for_a_parabola_on_a_non_uniform_grid() {
        let t = [0.0, 0.3, 0.45, 1.1, 2.0];
        let y: Vec<f64> = t
            .iter()
            .map(|&ti| 3.0 - 2.0 * (ti - 0.61_f64).powi(2))
            .collect();
        let m = step_metrics(&t, &y, 2.0, (0.0, 2.0), 0.1);
        assert!((m.peak_time - 0.61).abs() < 1e-12, "{m:?}");
        assert!((m.peak - 3.0).abs() < 1e-12, "{m:?}");
        assert!((m.overshoot_percent - 50.0).abs() < 1e-10, "{m:?}");
    }

    #[test]
    fn steady_mean_of_a_sine_over_whole_periods_is_its_offset() {
        let offset = 750.0;
        let signal = |t: f64| offset + 40.0 * (2.0 * PI * 50.0 * t + 0.3).sin();
        // Uniform sampling; the window [0.4, 0.5] s holds five periods of 20 ms.
        let (t, y) = sampled(5001, 0.5, signal);
        let m = step_metrics(&t, &y, offset, (0.4, 0.5), 0.02);
        assert!((m.steady - offset).abs() < 1e-9, "{m:?}");
        // Non-uniform sampling, ten times denser where the sine is positive: the time
        // weighting keeps the mean right, where a plain average of the samples is biased.
        let mut t = vec![0.4];
        while let Some(&last) = t.last() {
            if last >= 0.5 {
                break;
            }
            let step = if signal(last) > offset { 1e-5 } else { 1e-4 };
            t.push((last + step).min(0.5));
        }
        let y: Vec<f64> = t.iter().map(|&ti| signal(ti)).collect();
        let m = step_metrics(&t, &y, offset, (0.4, 0.5), 0.02);
        assert!((m.steady - offset).abs() < 1e-2, "{m:?}");
        let plain = y.iter().sum::<f64>() / y.len() as f64;
        assert!(
            plain - offset > 10.0,
            "the plain average {plain} should be biased"
        );
        // A window that starts and ends between samples is clipped by interpolation.
        let m = step_metrics(&t, &y, offset, (0.400_037, 0.480_037), 0.02);
        assert!((m.steady - offset).abs() < 1e-2, "{m:?}");
    }

    #[test]
    fn settling_time_of_a_decaying_exponential_is_where_it_meets_the_band() {
        // y = 1 + e^{−t/τ} enters the 2 % band when e^{−t/τ} = 0.02, at t = τ·ln 50.
        let tau = 0.05;
        let (t, y) = sampled(5001, 0.5, |t| 1.0 + (-t / tau).exp());
        let m = step_metrics(&t, &y, 1.0, (0.4, 0.5), 0.02);
        let expected = tau * 50.0_f64.ln();
        let settling = m.settling_time.expect("settles");
        assert!(
            (settling - expected).abs() < 1e-6,
            "{settling} vs {expected}"
        );
    }

    #[test]
    fn settling_time_of_a_damped_oscillation_lies_under_its_envelope() {
        // y = 1 − e^{−t/τ}cos ωt: the signal leaves the band for the last time near a peak
        // of |cos ωt| shortly before the envelope e^{−t/τ} meets the band, and within half a
        // period of it.
        let (tau, omega) = (0.05, 2.0 * PI * 40.0);
        let (t, y) = sampled(50_001, 0.5, |t| 1.0 - (-t / tau).exp() * (omega * t).cos());
        let m = step_metrics(&t, &y, 1.0, (0.4, 0.5), 0.02);
        let envelope = tau * 50.0_f64.ln();
        let settling = m.settling_time.expect("settles");
        assert!(settling <= envelope, "{settling} vs {envelope}");
        assert!(settling > envelope - PI / omega, "{settling} vs {envelope}");
        let below = (-settling / tau).exp() * (omega * settling).cos().abs();
        assert!(
            (below - 0.02).abs() < 1e-6,
            "|y − 1| = {below} at the settling time"
        );
    }

    #[test]
    fn settling_edge_cases() {
        let t = [0.0, 1.0, 2.0];
        // Never outside: settled from the first sample.
        let inside = step_metrics(&t, &[1.0, 1.01, 0.99], 1.0, (0.0, 2.0), 0.02);
        assert_eq!(inside.settling_time, Some(0.0));
        // Outside at the end: never settled.
        let outside = step_metrics(&t, &[1.0, 1.0, 1.5], 1.0, (0.0, 2.0), 0.02);
        assert_eq!(outside.settling_time, None);
        assert_eq!(outside.final_value, 1.5);
        // Entering from below, halfway between samples onto the lower edge 0.98.
        let rising = step_metrics(&t, &[0.0, 0.96, 1.0], 1.0, (0.0, 2.0), 0.02);
        assert!((rising.settling_time.expect("settles") - 1.5).abs() < 1e-12);
    }

    #[test]
    fn empty_and_degenerate_records_do_not_panic() {
        let empty = step_metrics(&[], &[], 1.0, (0.0, 1.0), 0.02);
        assert!(empty.steady.is_nan() && empty.peak.is_nan() && empty.final_value.is_nan());
        assert_eq!(empty.settling_time, None);
        let single = step_metrics(&[0.25], &[3.0], 2.0, (0.0, 1.0), 0.02);
        assert_eq!(
            (single.steady, single.peak, single.peak_time),
            (3.0, 3.0, 0.25)
        );
        let beside = step_metrics(&[0.0, 1.0], &[1.0, 2.0], 2.0, (5.0, 6.0), 0.02);
        assert!(beside.steady.is_nan());
        let instant = step_metrics(&[0.0, 1.0], &[1.0, 2.0], 2.0, (0.25, 0.25), 0.02);
        assert_eq!(instant.steady, 1.25);
    }
}
