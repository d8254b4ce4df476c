//! Progress bars on stderr for the long-running commands (indicatif hides them when stderr is
//! not a terminal, so piped output stays clean).
//!
//! This module owns only the look of the bars; it must not know what is being computed.

use indicatif::{MultiProgress, ProgressBar, ProgressStyle};

/// The resolution of a fraction bar: positions are thousandths of the simulated interval.
const FRACTION_STEPS: u64 = 1000;

fn style(template: &str) -> ProgressStyle {
    ProgressStyle::with_template(template)
        .expect("the progress templates are fixed and valid")
        .progress_chars("=> ")
}

/// A bar over the fraction of one run's interval.
pub(crate) fn fraction_bar(label: &str) -> ProgressBar {
    let bar = ProgressBar::new(FRACTION_STEPS);
    bar.set_style(style(
        "{prefix:>12} [{bar:40}] {percent:>3}% {elapsed_precise}",
    ));
    bar.set_prefix(label.to_string());
    bar
}

/// Moves a fraction bar to `fraction` (0 to 1).
pub(crate) fn set_fraction(bar: &ProgressBar, fraction: f64) {
    bar.set_position((fraction.clamp(0.0, 1.0) * FRACTION_STEPS as f64).round() as u64);
}

/// A bar over the cases of a sweep.
pub(crate) fn case_bar() -> ProgressBar {
    let bar = ProgressBar::new(0);
    bar.set_style(style(
        "cases [{bar:40}] {pos}/{len} {elapsed_precise} (eta {eta})",
    ));
    bar
}

/// One bar per supply frequency of the paper reproduction.
pub(crate) struct PaperBars {
    multi: MultiProgress,
    bars: Vec<ProgressBar>,
}

impl PaperBars {
    pub(crate) fn new(frequencies: &[f64]) -> PaperBars {
        let multi = MultiProgress::new();
        let bars = frequencies
            .iter()
            .map(|f| multi.add(fraction_bar(&format!("f = {f} Hz"))))
            .collect();
        PaperBars { multi, bars }
    }

    pub(crate) fn set(&self, run_idx: usize, fraction: f64) {
        if let Some(bar) = self.bars.get(run_idx) {
            set_fraction(bar, fraction);
        }
    }

    /// Draws nothing (`-q`).
    pub(crate) fn hide(&self) {
        self.multi
            .set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }

    pub(crate) fn finish(&self) {
        for bar in &self.bars {
            bar.finish_and_clear();
        }
    }
}
