//! Table 2 of the paper: one row per supply frequency, rendered as Markdown, text and JSON.
//!
//! This module owns [`PaperRow`] (whose field names are the JSON keys of `table2.json`), the
//! published values [`PAPER_TABLE2`], and the two renderings [`table2_markdown`] and
//! [`table2_text`].
//! It must not know how the rows were computed (no model, no solver) nor where they are
//! written.

use serde::{Deserialize, Serialize};

use super::metrics::StepMetrics;

/// The published overshoots for one supply frequency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperReference {
    /// Supply frequency f (Hz).
    pub f_hz: f64,
    /// Mp from the paper's Table 2 (%).
    pub paper_mp_percent: f64,
    /// Mp of the independent reference implementation (%), from `docs/frms-model.md`
    /// (N = 2 beam modes, Radau at rtol 1e-10).
    pub reference_mp_percent: f64,
}

/// The paper's Table 2 (Mp = 52.5, 50.3556, 42.85, 35.8667 %) beside the reference model's
/// values, for f = 20, 30, 40, 50 Hz.
pub const PAPER_TABLE2: [PaperReference; 4] = [
    PaperReference {
        f_hz: 20.0,
        paper_mp_percent: 52.5,
        reference_mp_percent: 53.739,
    },
    PaperReference {
        f_hz: 30.0,
        paper_mp_percent: 50.3556,
        reference_mp_percent: 48.878,
    },
    PaperReference {
        f_hz: 40.0,
        paper_mp_percent: 42.85,
        reference_mp_percent: 44.104,
    },
    PaperReference {
        f_hz: 50.0,
        paper_mp_percent: 35.8667,
        reference_mp_percent: 37.383,
    },
];

/// One row of Table 2. The field names are the keys of `table2.json`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperRow {
    /// Supply frequency f (Hz).
    pub f_hz: f64,
    /// Mean speed over the steady window (r/min).
    pub steady_rpm: f64,
    /// Synchronous speed 60f/p (r/min).
    pub sync_rpm: f64,
    /// Peak speed (r/min).
    pub peak_rpm: f64,
    /// Time of the peak speed (s).
    pub peak_time_s: f64,
    /// Mp = (peak − 60f/p)/(60f/p)·100, eq. (21) of the paper (%).
    pub mp_percent: f64,
    /// Mp from the paper's Table 2 (%).
    pub paper_mp_percent: f64,
    /// Mp of the independent reference implementation (%).
    pub reference_mp_percent: f64,
    /// `mp_percent − paper_mp_percent` (percentage points).
    pub difference_to_paper_pp: f64,
    /// The last time the speed is outside the ±2 % band around 60f/p (s); `null` when it is
    /// still outside at the end of the run.
    pub settling_time_s: Option<f64>,
}

impl PaperRow {
    /// A row from the step-response figures of the speed, measured against `sync_rpm` (so
    /// that `metrics.overshoot_percent` is the paper's Mp), and the published values.
    pub fn new(sync_rpm: f64, metrics: &StepMetrics, reference: &PaperReference) -> PaperRow {
        PaperRow {
            f_hz: reference.f_hz,
            steady_rpm: metrics.steady,
            sync_rpm,
            peak_rpm: metrics.peak,
            peak_time_s: metrics.peak_time,
            mp_percent: metrics.overshoot_percent,
            paper_mp_percent: reference.paper_mp_percent,
            reference_mp_percent: reference.reference_mp_percent,
            difference_to_paper_pp: metrics.overshoot_percent - reference.paper_mp_percent,
            settling_time_s: metrics.settling_time,
        }
    }
}

/// The column headers, with units, in table order.
const HEADERS: [&str; 10] = [
    "f [Hz]",
    "steady [r/min]",
    "60f/p [r/min]",
    "peak [r/min]",
    "t_peak [s]",
    "Mp [%]",
    "Mp paper [%]",
    "Δ to paper [pp]",
    "Mp reference [%]",
    "settling ±2 % [s]",
];

/// The cells of one row, formatted to the precision the data supports: speeds to 0.01 r/min,
/// times to 0.1 ms (the sampling interval of the runs), percentages to four decimals (the
/// paper prints up to four).
fn cells(row: &PaperRow) -> [String; 10] {
    [
        format!("{}", row.f_hz),
        format!("{:.2}", row.steady_rpm),
        format!("{:.2}", row.sync_rpm),
        format!("{:.2}", row.peak_rpm),
        format!("{:.4}", row.peak_time_s),
        format!("{:.4}", row.mp_percent),
        format!("{:.4}", row.paper_mp_percent),
        format!("{:+.4}", row.difference_to_paper_pp),
        format!("{:.4}", row.reference_mp_percent),
        match row.settling_time_s {
            Some(time) => format!("{time:.4}"),
            None => "not settled".to_string(),
        },
    ]
}

/// Table 2 as a Markdown table, one line per row, headers with units, every column
/// right-aligned so that the decimal points of a column line up.
///
/// `Δ to paper [pp]` is our Mp minus the paper's, in percentage points, with its sign.
/// `settling ±2 % [s]` assumes the rows were measured with a 2 % band, as Table 2 is defined.
pub fn table2_markdown(rows: &[PaperRow]) -> String {
    let mut out = String::new();
    out.push_str(&markdown_line(HEADERS.iter().map(|h| h.to_string())));
    out.push_str(&markdown_line(HEADERS.iter().map(|_| "---:".to_string())));
    for row in rows {
        out.push_str(&markdown_line(cells(row).into_iter()));
    }
    out
}

fn markdown_line(cells: impl Iterator<Item = String>) -> String {
    let mut line = String::from("|");
    for cell in cells {
        line.push(' ');
        line.push_str(&cell);
        line.push_str(" |");
    }
    line.push('\n');
    line
}

/// Table 2 as aligned plain text for the terminal: a header line, a rule, one line per row,
/// every column right-aligned.
pub fn table2_text(rows: &[PaperRow]) -> String {
    let body: Vec<[String; 10]> = rows.iter().map(cells).collect();
    // Widths count characters, not bytes, because of `Δ` and `±`.
    let mut widths = HEADERS.map(|h| h.chars().count());
    for row in &body {
        for (width, cell) in widths.iter_mut().zip(row) {
            *width = (*width).max(cell.chars().count());
        }
    }
    let line = |cells: &[String]| -> String {
        let mut text = String::new();
        for (index, (cell, width)) in cells.iter().zip(widths).enumerate() {
            if index > 0 {
                text.push_str("  ");
            }
            // Right-aligned, like the Markdown table.
            text.extend(std::iter::repeat_n(' ', width - cell.chars().count()));
            text.push_str(cell);
        }
        text.push('\n');
        text
    };
    let mut out = line(&HEADERS.map(str::to_string));
    let total = widths.iter().sum::<usize>() + 2 * (widths.len() - 1);
    out.extend(std::iter::repeat_n('-', total));
    out.push('\n');
    for row in &body {
        out.push_str(&line(row));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows with hand-picked values, including one that never settles.
    fn fixed_rows() -> Vec<PaperRow> {
        let figures = [
            (300.0, 461.217, 0.0513, Some(0.2381)),
            (450.0, 669.951, 0.0587, Some(0.2212)),
            (600.0, 864.624, 0.0661, Some(0.2044)),
            (750.0, 1030.3725, 0.07345, None),
        ];
        figures
            .iter()
            .zip(&PAPER_TABLE2)
            .map(|(&(sync, peak, peak_time, settling), reference)| {
                let metrics = StepMetrics {
                    steady: sync + 0.004,
                    peak,
                    peak_time,
                    overshoot_percent: (peak - sync) / sync * 100.0,
                    settling_time: settling,
                    final_value: sync,
                };
                PaperRow::new(sync, &metrics, reference)
            })
            .collect()
    }

    #[test]
    fn row_fields_follow_the_metrics_and_the_paper() {
        let rows = fixed_rows();
        assert_eq!(rows[0].f_hz, 20.0);
        assert!((rows[0].mp_percent - 53.739).abs() < 1e-9);
        assert!((rows[0].difference_to_paper_pp - 1.239).abs() < 1e-9);
        assert_eq!(rows[3].settling_time_s, None);
    }

    #[test]
    fn table2_markdown_snapshot() {
        insta::assert_snapshot!(table2_markdown(&fixed_rows()));
    }

    #[test]
    fn table2_text_is_aligned() {
        let text = table2_text(&fixed_rows());
        let lengths: Vec<usize> = text.lines().map(|line| line.chars().count()).collect();
        assert_eq!(lengths.len(), 6);
        assert!(
            lengths.iter().all(|&n| n == lengths[0]),
            "{lengths:?}\n{text}"
        );
        insta::assert_snapshot!(text);
    }

    #[test]
    fn json_has_exactly_the_required_keys_and_round_trips() {
        let rows = fixed_rows();
        let json = serde_json::to_string_pretty(&rows).expect("serialise");
        let value: serde_json::Value = serde_json::from_str(&json).expect("parse");
        let list = value.as_array().expect("a list");
        assert_eq!(list.len(), 4);
        let mut keys: Vec<&str> = list[0]
            .as_object()
            .expect("an object")
            .keys()
            .map(String::as_str)
            .collect();
        keys.sort_unstable();
        assert_eq!(
            keys,
            [
                "difference_to_paper_pp",
                "f_hz",
                "mp_percent",
                "paper_mp_percent",
                "peak_rpm",
                "peak_time_s",
                "reference_mp_percent",
                "settling_time_s",
                "steady_rpm",
                "sync_rpm",
            ]
        );
        assert_eq!(list[3]["settling_time_s"], serde_json::Value::Null);
        assert_eq!(list[1]["paper_mp_percent"], serde_json::json!(50.3556));
        let back: Vec<PaperRow> = serde_json::from_str(&json).expect("deserialise");
        assert_eq!(back, rows);
    }

    #[test]
    fn json_with_an_unknown_key_is_rejected() {
        let mut value = serde_json::to_value(fixed_rows()[0]).expect("serialise");
        value["extra"] = serde_json::json!(1);
        let error = serde_json::from_value::<PaperRow>(value).expect_err("unknown key");
        assert!(
            error.to_string().starts_with("unknown field `extra`"),
            "{error}"
        );
    }
}
