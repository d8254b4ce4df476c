//! Reporting of simulation results: metrics, tables, figures and the files that hold them.
//!
//! The report takes results as plain data (time series as [`Series`], figures as
//! [`StepMetrics`], table rows as [`PaperRow`]) and turns them into the paper reproduction's
//! files: SVG figures ([`plot_lines`]), the Markdown and JSON forms of Table 2
//! ([`table2_markdown`], [`write_json`]), one CSV per run ([`write_csv`]) and the terminal
//! summary ([`table2_text`]).
//! Every file is written through [`AtomicFile`], so an interrupted run never leaves half a
//! file.
//! This module must not know the model, the solver or the command line: it never simulates,
//! and it takes every number and label from its caller.
//!
//! Submodules: `series` (the data type), `metrics` (step-response figures), `table` (Table 2
//! rows and their rendering), `plot` (SVG figures), `io` (atomic files, writers, errors).

mod io;
mod metrics;
mod plot;
mod series;
mod table;

pub use io::{
    AtomicFile, OutputTarget, ReportError, check_outputs, preflight, remove_stale_temporaries_of,
    remove_temporaries, write_csv, write_json, write_text,
};
pub use metrics::{StepMetrics, step_metrics};
pub use plot::{plot_bode, plot_lines};
pub use series::Series;
pub use table::{PAPER_TABLE2, PaperReference, PaperRow, table2_markdown, table2_text};
