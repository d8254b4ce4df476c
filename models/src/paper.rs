//! The paper reproduction: the FRMS speed responses at f = 20, 30, 40, 50 Hz, Fig. 3, Fig. 4,
//! Table 2 and the energy audit.
//!
//! This module owns the experiment of §3 of the paper (from rest over [0, 0.5] s, one run per
//! supply frequency set through the parameter `f`, Mp of eq. (21) against 60f/p with p read
//! from the model's parameter `p`), the choice of its files and the energy audit's measure.
//! It drives [`crate::run::simulate`] and [`crate::report`]; it must not know how the model was
//! built (compiled or interpreted), the command line, or how progress is shown.
//!
//! **Energy audit.** The compiler adds the state `W_supplied` (W′ = P, the net power put into
//! the system by the sources and lost in dissipation) and the output
//! `energy_audit` = E(t) − E(0) − W(t), zero along exact solutions. The audit reported is
//! max over the samples of |energy_audit| divided by the energy supplied over the run. The
//! voltages u are not outputs of the model, so Σ u·i cannot be integrated from the CSV; the
//! energy supplied is therefore the final `W_supplied`, the net work W(t_end) = E(t_end) − E(0)
//! that stays in the system. That is the smaller, stricter denominator: the gross electrical
//! input also covers the copper and friction losses.
//!
//! **Fig. 4** plots speed − steady speed (the mean over [0.4, 0.5] s). Its time axis starts
//! when the last of the four speeds first reaches its steady value (about 15 ms) and ends at
//! 0.2 s, after which §3 calls the speeds stable: from t = 0 the start-up dip (−300 … −1000
//! r/min) would set the scale and squeeze the fluctuations that eq. (21) measures (peaks of
//! +160 … +280 r/min) into a fifth of the height, and after 0.2 s every curve is flat.
//! `PaperSettings::fig4_end` moves the end; the start is not a setting because it depends on
//! the data.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Duration;

use rayon::prelude::*;
use runtime::{DaeModel, Statistics};
use serde::Serialize;

use crate::report::{self, PAPER_TABLE2, PaperRow, ReportError, Series};
use crate::run::{self, RunError, RunSettings, StatisticsJson};

/// How the reproduction runs are made.
#[derive(Clone, Debug, PartialEq)]
pub struct PaperSettings {
    /// The relative tolerance (default 1e-6: the Mp of every run is then within 0.001
    /// percentage points of the reference's Radau at 1e-10, as published to three decimals).
    pub rtol: f64,
    /// The absolute tolerance for every state (default 1e-8: below a ten-thousandth of the
    /// smallest state scale, the beam's modal deflections of ~1e-4 m).
    pub atol: f64,
    /// The end of the interval (default 0.5 s, as in the paper).
    pub t_end: f64,
    /// The sampling interval of the CSVs and figures (default 1e-4 s).
    pub every: f64,
    /// The window of the steady speed (default [0.4, 0.5] s).
    pub steady_window: (f64, f64),
    /// The settling band of Table 2 (default 0.02).
    pub band: f64,
    /// The end of Fig. 4's time axis (default 0.2 s).
    pub fig4_end: f64,
}

impl Default for PaperSettings {
    fn default() -> Self {
        PaperSettings {
            rtol: 1e-6,
            atol: 1e-8,
            t_end: 0.5,
            every: 1e-4,
            steady_window: (0.4, 0.5),
            band: 0.02,
            fig4_end: 0.2,
        }
    }
}

/// The energy audit of one run (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct EnergyAudit {
    /// max |E(t) − E(0) − W(t)| over the samples (J).
    pub max_abs_audit_j: f64,
    /// The energy supplied: the final `W_supplied` (J).
    pub supplied_j: f64,
    /// `max_abs_audit_j / supplied_j`.
    pub relative: f64,
}

/// One supply frequency's run.
#[derive(Clone, Debug)]
pub struct PaperRun {
    /// The supply frequency (Hz).
    pub f_hz: f64,
    /// Its row of Table 2.
    pub row: PaperRow,
    /// The solver's counters.
    pub statistics: Statistics,
    /// The integration's wall-clock time.
    pub wall_time: Duration,
    /// The energy audit.
    pub energy: EnergyAudit,
}

/// What the reproduction produced, for the terminal summary.
#[derive(Clone, Debug)]
pub struct PaperResult {
    /// The model's name.
    pub model_name: String,
    /// The pole pairs p (the model's parameter `p`).
    pub pole_pairs: f64,
    /// Table 2, one row per frequency.
    pub rows: Vec<PaperRow>,
    /// Table 2 as terminal text ([`report::table2_text`]).
    pub table_text: String,
    /// The runs, in frequency order.
    pub runs: Vec<PaperRun>,
    /// Every file written, in a fixed order.
    pub files: Vec<PathBuf>,
}

/// Why the reproduction could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PaperError {
    /// The model lacks a parameter, state or output the experiment needs.
    #[error("model `{model}` has no {kind} `{name}`, which the paper reproduction needs")]
    Missing {
        /// The model.
        model: String,
        /// `parameter`, `state` or `output`.
        kind: &'static str,
        /// The missing name.
        name: &'static str,
    },
    /// The pole pairs are not a positive finite number.
    #[error("model `{model}` has pole pairs p = {value}; p must be positive")]
    BadPolePairs {
        /// The model.
        model: String,
        /// The value of `p`.
        value: f64,
    },
    /// One of the runs failed.
    #[error("the run at f = {f_hz} Hz failed")]
    Run {
        /// Its frequency.
        f_hz: f64,
        /// The failure.
        source: Box<RunError>,
    },
    /// Writing a file failed.
    #[error(transparent)]
    Report(#[from] ReportError),
}

/// Every file the reproduction writes into `out_dir` (the figures, the tables, `runs.json`, and
/// each run's CSV and JSON), for a caller that must clear an earlier reproduction's files after
/// a failure.
pub fn output_files(out_dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = [
        "fig3-speed.svg",
        "fig4-fluctuation.svg",
        "table2.md",
        "table2.json",
        "runs.json",
    ]
    .iter()
    .map(|name| out_dir.join(name))
    .collect();
    for reference in &PAPER_TABLE2 {
        let csv = out_dir.join(format!("f{}.csv", reference.f_hz));
        files.push(run::json_path_beside(&csv));
        files.push(csv);
    }
    files
}

/// The per-run statistics written to `runs.json`.
#[derive(Serialize)]
struct RunJson {
    f_hz: f64,
    wall_time_s: f64,
    energy: EnergyAudit,
    statistics: StatisticsJson,
}

/// Runs the reproduction with four models from `make_model` (called four times on this
/// thread) and the default [`PaperSettings`], writing into `out_dir`.
///
/// `progress(run_idx, fraction)` is called from the worker threads while run `run_idx`
/// (0 for 20 Hz … 3 for 50 Hz) advances.
pub fn reproduce_paper(
    make_model: &dyn Fn() -> Box<dyn DaeModel + Send>,
    out_dir: &Path,
    progress: Option<&(dyn Fn(usize, f64) + Sync)>,
) -> Result<PaperResult, PaperError> {
    let models = PAPER_TABLE2.iter().map(|_| make_model()).collect();
    reproduce_paper_with(models, "frms", &PaperSettings::default(), out_dir, progress)
}

fn check_names(model: &dyn DaeModel, model_name: &str) -> Result<(), PaperError> {
    let missing = |kind, name| PaperError::Missing {
        model: model_name.to_string(),
        kind,
        name,
    };
    for name in ["f", "p"] {
        if model.info().param_index(name).is_none() {
            return Err(missing("parameter", name));
        }
    }
    if model.info().state_index("W_supplied").is_none() {
        return Err(missing("state", "W_supplied"));
    }
    for name in ["speed_rpm", "energy_audit"] {
        if model.info().output_index(name).is_none() {
            return Err(missing("output", name));
        }
    }
    Ok(())
}

/// [`reproduce_paper`] with the models given (one per frequency of Table 2, in order: 20, 30,
/// 40, 50 Hz) and explicit settings.
///
/// # Panics
/// If `models` does not hold exactly one model per row of [`PAPER_TABLE2`] (a caller's bug).
pub fn reproduce_paper_with(
    models: Vec<Box<dyn DaeModel + Send>>,
    model_name: &str,
    settings: &PaperSettings,
    out_dir: &Path,
    progress: Option<&(dyn Fn(usize, f64) + Sync)>,
) -> Result<PaperResult, PaperError> {
    assert_eq!(
        models.len(),
        PAPER_TABLE2.len(),
        "one model per frequency of Table 2"
    );
    for model in &models {
        check_names(model.as_ref(), model_name)?;
    }
    let p_idx = run::find_param(models[0].as_ref(), model_name, "p")
        .expect("`p` was checked to be a parameter");
    let pole_pairs = models[0].param(p_idx);
    if !(pole_pairs > 0.0 && pole_pairs.is_finite()) {
        return Err(PaperError::BadPolePairs {
            model: model_name.to_string(),
            value: pole_pairs,
        });
    }
    let results: Vec<run::RunResult> = models
        .into_par_iter()
        .enumerate()
        .map(|(run_idx, mut model)| {
            let f_hz = PAPER_TABLE2[run_idx].f_hz;
            let run_settings = RunSettings {
                model_name: model_name.to_string(),
                t_end: settings.t_end,
                rtol: settings.rtol,
                atol: settings.atol,
                every: settings.every,
                sets: vec![("f".to_string(), f_hz)],
                ..RunSettings::default()
            };
            let report_progress = |fraction: f64| {
                if let Some(progress) = progress {
                    progress(run_idx, fraction);
                }
            };
            run::simulate(model.as_mut(), &run_settings, Some(&report_progress)).map_err(|source| {
                PaperError::Run {
                    f_hz,
                    source: Box::new(source),
                }
            })
        })
        .collect::<Result<_, _>>()?;

    let mut files = Vec::new();
    let mut speeds = Vec::new();
    let mut fluctuations = Vec::new();
    let mut runs = Vec::new();
    for (result, reference) in results.iter().zip(&PAPER_TABLE2) {
        let f_hz = reference.f_hz;
        let column = |name: &str| {
            result
                .column(name)
                .expect("the model's columns were checked")
        };
        let name = format!("f = {f_hz} Hz");
        let speed = Series::new(name.clone(), result.t.clone(), column("speed_rpm"));
        let sync_rpm = 60.0 * f_hz / pole_pairs;
        let metrics = speed.step_metrics(sync_rpm, settings.steady_window, settings.band);
        let row = PaperRow::new(sync_rpm, &metrics, reference);
        fluctuations.push(speed.minus(name, metrics.steady));
        speeds.push(speed);
        let audit = column("energy_audit");
        let max_abs_audit_j = audit.iter().fold(0.0_f64, |m, a| m.max(a.abs()));
        let supplied_j = column("W_supplied").last().copied().unwrap_or(f64::NAN);
        runs.push(PaperRun {
            f_hz,
            row,
            statistics: result.statistics.clone(),
            wall_time: result.wall_time,
            energy: EnergyAudit {
                max_abs_audit_j,
                supplied_j,
                relative: max_abs_audit_j / supplied_j,
            },
        });
        let csv = out_dir.join(format!("f{f_hz}.csv"));
        let json = result.write_csv(&csv).map_err(|source| PaperError::Run {
            f_hz,
            source: Box::new(source),
        })?;
        files.push(csv);
        files.extend(json);
    }

    let fig3 = out_dir.join("fig3-speed.svg");
    let sync_lines: Vec<(f64, String)> = runs
        .iter()
        .map(|r| (r.row.sync_rpm, format!("60f/p = {} r/min", r.row.sync_rpm)))
        .collect();
    report::plot_lines(
        &fig3,
        "FRMS speed responses (Fig. 3)",
        "time t [s]",
        "rotor speed [r/min]",
        &speeds,
        &sync_lines,
    )?;
    // Fig. 4 starts when the slowest speed first reaches its steady value (see the module
    // documentation); a series that never does leaves the axis starting at 0.
    let fig4_start = fluctuations
        .iter()
        .map(|s| s.y.iter().position(|&v| v >= 0.0).map_or(0.0, |k| s.t[k]))
        .fold(0.0_f64, f64::max);
    let fig4_end = settings.fig4_end.max(fig4_start);
    let fluctuations: Vec<Series> = fluctuations
        .iter()
        .map(|s| {
            let (t, y): (Vec<f64>, Vec<f64>) =
                s.t.iter()
                    .zip(&s.y)
                    .filter(|(t, _)| **t >= fig4_start && **t <= fig4_end)
                    .unzip();
            Series::new(s.name.clone(), t, y)
        })
        .collect();
    let fig4 = out_dir.join("fig4-fluctuation.svg");
    report::plot_lines(
        &fig4,
        "FRMS speed fluctuations: speed − steady speed (Fig. 4)",
        "time t [s]",
        "speed fluctuation [r/min]",
        &fluctuations,
        &[(0.0, "steady speed".to_string())],
    )?;
    let rows: Vec<PaperRow> = runs.iter().map(|r| r.row).collect();
    let table_md = out_dir.join("table2.md");
    report::write_text(&table_md, &report::table2_markdown(&rows))?;
    let table_json = out_dir.join("table2.json");
    report::write_json(&table_json, &rows)?;
    let runs_json = out_dir.join("runs.json");
    let run_records: Vec<RunJson> = runs
        .iter()
        .map(|r| RunJson {
            f_hz: r.f_hz,
            wall_time_s: r.wall_time.as_secs_f64(),
            energy: r.energy,
            statistics: StatisticsJson::from(&r.statistics),
        })
        .collect();
    report::write_json(&runs_json, &run_records)?;
    let mut all_files = vec![fig3, fig4, table_md, table_json, runs_json];
    all_files.extend(files);
    Ok(PaperResult {
        model_name: model_name.to_string(),
        pole_pairs,
        table_text: report::table2_text(&rows),
        rows,
        runs,
        files: all_files,
    })
}

/// The terminal summary: Table 2, the solver's work and the energy audit per run, the files.
pub fn summary_text(result: &PaperResult) -> String {
    let mut text = String::new();
    let _ = writeln!(
        text,
        "Table 2 ({}, p = {}, Mp = (peak − 60f/p)/(60f/p)):",
        result.model_name, result.pole_pairs
    );
    let _ = writeln!(text, "{}", result.table_text);
    let _ = writeln!(
        text,
        "{:>6} {:>7} {:>8} {:>8} {:>8} {:>9} {:>12} {:>12} {:>10}",
        "f [Hz]",
        "steps",
        "res.ev",
        "jac.ev",
        "newton",
        "err.fail",
        "max|audit|",
        "W_supplied",
        "audit/W"
    );
    for run in &result.runs {
        let s = &run.statistics;
        let _ = writeln!(
            text,
            "{:>6} {:>7} {:>8} {:>8} {:>8} {:>9} {:>10.3e} J {:>10.3} J {:>10.2e}   ({:.3} s)",
            run.f_hz,
            s.steps,
            s.residual_evals + s.jac_residual_evals,
            s.jacobian_evals,
            s.newton_iters,
            s.error_test_fails,
            run.energy.max_abs_audit_j,
            run.energy.supplied_j,
            run.energy.relative,
            run.wall_time.as_secs_f64()
        );
    }
    let _ = writeln!(
        text,
        "energy audit: max |E − E(0) − W| over the run relative to the net energy supplied W(t_end)"
    );
    let _ = writeln!(text, "files:");
    for file in &result.files {
        let _ = writeln!(text, "  {}", file.display());
    }
    text
}
