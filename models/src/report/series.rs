//! A labelled time series, the unit of data that the report plots and measures.
//!
//! This module owns [`Series`].
//! It must not know where the samples came from (which model or solver) nor how they are
//! drawn or written.

use super::metrics::{StepMetrics, step_metrics};

/// One named signal sampled at times `t` (sorted, not necessarily uniform).
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// The legend entry, for example `f = 20 Hz`.
    pub name: String,
    /// The sample times, ascending.
    pub t: Vec<f64>,
    /// The sample values, one per time.
    pub y: Vec<f64>,
}

impl Series {
    /// A series from its name, times and values.
    ///
    /// # Panics
    /// If `t` and `y` differ in length: a series is built by the program, never read from a
    /// user, so a mismatch is a bug of the caller.
    pub fn new(name: impl Into<String>, t: Vec<f64>, y: Vec<f64>) -> Series {
        let name = name.into();
        assert_eq!(
            t.len(),
            y.len(),
            "series `{name}` needs one sample time per value"
        );
        Series { name, t, y }
    }

    /// The same samples shifted down by `offset` under a new name; `offset` = the steady value
    /// gives the fluctuation around it (the paper's Fig. 4).
    pub fn minus(&self, name: impl Into<String>, offset: f64) -> Series {
        Series {
            name: name.into(),
            t: self.t.clone(),
            y: self.y.iter().map(|value| value - offset).collect(),
        }
    }

    /// The step-response figures of this series; see [`step_metrics`].
    pub fn step_metrics(&self, target: f64, steady_window: (f64, f64), band: f64) -> StepMetrics {
        step_metrics(&self.t, &self.y, target, steady_window, band)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minus_shifts_every_value_and_keeps_the_times() {
        let s = Series::new("f = 20 Hz", vec![0.0, 0.1, 0.2], vec![0.0, 450.0, 300.0]);
        let fluctuation = s.minus("f = 20 Hz", 300.0);
        assert_eq!(fluctuation.t, s.t);
        assert_eq!(fluctuation.y, vec![-300.0, 150.0, 0.0]);
        let m = s.step_metrics(300.0, (0.1, 0.2), 0.02);
        assert_eq!(m.steady, 375.0);
        assert_eq!(m.final_value, 300.0);
    }
}
