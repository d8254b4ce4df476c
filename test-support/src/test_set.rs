//! The Bari Test Set problems (Mazzia & Magherini, *Test Set for IVP Solvers*, release 2.4,
//! 2008: rober.f, vdpol.f, hires.f, chemakzo.f) written as residuals F = M y′ − f(t, y) with
//! analytic iteration matrices, their reference solutions, and SUNDIALS IDA's statistics
//! recorded in `docs/reference-counts.md`; the runs, errors and work-at-equal-accuracy fits
//! that the runtime's accuracy tests, its criterion bench, its `vs_ida` example and the bench
//! report share.
// Reference values keep the published digits verbatim.
#![allow(clippy::excessive_precision)]

use faer::MatMut;
use std::sync::LazyLock;

use runtime::{Atol, BdfConfig, DaeModel, Jacobian, ModelInfo, Statistics};

use crate::dense_jacobian;

/// Robertson's chemical kinetics, as an ODE or (with `dae`) with the third equation replaced
/// by the conservation law y1 + y2 + y3 − 1 = 0.
pub struct Robertson {
    pub dae: bool,
}

impl DaeModel for Robertson {
    fn info(&self) -> &ModelInfo {
        static ODE: LazyLock<ModelInfo> = LazyLock::new(|| {
            ModelInfo::new("robertson", 3)
                .with_state_names(&["y1", "y2", "y3"])
                .with_equation_names(&["rate of y1", "rate of y2", "rate of y3"])
        });
        static DAE: LazyLock<ModelInfo> = LazyLock::new(|| {
            ModelInfo::new("robertson_dae", 3)
                .with_state_names(&["y1", "y2", "y3"])
                .with_equation_names(&["rate of y1", "rate of y2", "conservation"])
                .with_algebraic(&[2])
        });
        if self.dae { &DAE } else { &ODE }
    }
    fn initial_state(&self, _t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        y0.copy_from_slice(&[1.0, 0.0, 0.0]);
        yp0.fill(0.0);
    }
    fn residual(&self, _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        let r1 = 0.04 * y[0];
        let r2 = 1e4 * y[1] * y[2];
        let r3 = 3e7 * y[1] * y[1];
        out[0] = yp[0] - (-r1 + r2);
        out[1] = yp[1] - (r1 - r2 - r3);
        out[2] = if self.dae {
            y[0] + y[1] + y[2] - 1.0
        } else {
            yp[2] - r3
        };
    }
    fn jacobian(&self) -> Option<&dyn Jacobian> {
        Some(self)
    }
}

impl Robertson {
    fn dense_jacobian(&self, _t: f64, y: &[f64], _yp: &[f64], c_j: f64, mut jac: MatMut<'_, f64>) {
        jac[(0, 0)] = c_j + 0.04;
        jac[(0, 1)] = -1e4 * y[2];
        jac[(0, 2)] = -1e4 * y[1];
        jac[(1, 0)] = -0.04;
        jac[(1, 1)] = c_j + 1e4 * y[2] + 6e7 * y[1];
        jac[(1, 2)] = 1e4 * y[1];
        if self.dae {
            jac[(2, 0)] = 1.0;
            jac[(2, 1)] = 1.0;
            jac[(2, 2)] = 1.0;
        } else {
            jac[(2, 0)] = 0.0;
            jac[(2, 1)] = -6e7 * y[1];
            jac[(2, 2)] = c_j;
        }
    }
}

dense_jacobian!(Robertson);

/// Van der Pol in the Test Set's scaled form: y1′ = y2, y2′ = ((1 − y1²) y2 − y1)/ε.
pub struct VanDerPol {
    pub eps: f64,
}

impl DaeModel for VanDerPol {
    fn info(&self) -> &ModelInfo {
        static INFO: LazyLock<ModelInfo> = LazyLock::new(|| ModelInfo::new("vdpol", 2));
        &INFO
    }
    fn initial_state(&self, _t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        y0.copy_from_slice(&[2.0, 0.0]);
        yp0.fill(0.0);
    }
    fn residual(&self, _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        out[0] = yp[0] - y[1];
        out[1] = yp[1] - ((1.0 - y[0] * y[0]) * y[1] - y[0]) / self.eps;
    }
    fn jacobian(&self) -> Option<&dyn Jacobian> {
        Some(self)
    }
}

impl VanDerPol {
    fn dense_jacobian(&self, _t: f64, y: &[f64], _yp: &[f64], c_j: f64, mut jac: MatMut<'_, f64>) {
        jac[(0, 0)] = c_j;
        jac[(0, 1)] = -1.0;
        jac[(1, 0)] = (2.0 * y[0] * y[1] + 1.0) / self.eps;
        jac[(1, 1)] = c_j - (1.0 - y[0] * y[0]) / self.eps;
    }
}

dense_jacobian!(VanDerPol);

/// HIRES: high irradiance responses of photomorphogenesis, 8 states.
pub struct Hires;

impl Hires {
    fn rhs(y: &[f64], f: &mut [f64]) {
        f[0] = -1.71 * y[0] + 0.43 * y[1] + 8.32 * y[2] + 0.0007;
        f[1] = 1.71 * y[0] - 8.75 * y[1];
        f[2] = -10.03 * y[2] + 0.43 * y[3] + 0.035 * y[4];
        f[3] = 8.32 * y[1] + 1.71 * y[2] - 1.12 * y[3];
        f[4] = -1.745 * y[4] + 0.43 * y[5] + 0.43 * y[6];
        f[5] = -280.0 * y[5] * y[7] + 0.69 * y[3] + 1.71 * y[4] - 0.43 * y[5] + 0.69 * y[6];
        f[6] = 280.0 * y[5] * y[7] - 1.81 * y[6];
        f[7] = -f[6];
    }
}

impl DaeModel for Hires {
    fn info(&self) -> &ModelInfo {
        static INFO: LazyLock<ModelInfo> = LazyLock::new(|| ModelInfo::new("hires", 8));
        &INFO
    }
    fn initial_state(&self, _t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        y0.copy_from_slice(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0057]);
        yp0.fill(0.0);
    }
    fn residual(&self, _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        Self::rhs(y, out);
        for (o, p) in out.iter_mut().zip(yp) {
            *o = p - *o;
        }
    }
    fn jacobian(&self) -> Option<&dyn Jacobian> {
        Some(self)
    }
}

impl Hires {
    fn dense_jacobian(&self, _t: f64, y: &[f64], _yp: &[f64], c_j: f64, mut jac: MatMut<'_, f64>) {
        let mut dfdy = [[0.0_f64; 8]; 8];
        dfdy[0][0] = -1.71;
        dfdy[0][1] = 0.43;
        dfdy[0][2] = 8.32;
        dfdy[1][0] = 1.71;
        dfdy[1][1] = -8.75;
        dfdy[2][2] = -10.03;
        dfdy[2][3] = 0.43;
        dfdy[2][4] = 0.035;
        dfdy[3][1] = 8.32;
        dfdy[3][2] = 1.71;
        dfdy[3][3] = -1.12;
        dfdy[4][4] = -1.745;
        dfdy[4][5] = 0.43;
        dfdy[4][6] = 0.43;
        dfdy[5][3] = 0.69;
        dfdy[5][4] = 1.71;
        dfdy[5][5] = -280.0 * y[7] - 0.43;
        dfdy[5][6] = 0.69;
        dfdy[5][7] = -280.0 * y[5];
        dfdy[6][5] = 280.0 * y[7];
        dfdy[6][6] = -1.81;
        dfdy[6][7] = 280.0 * y[5];
        dfdy[7][5] = -280.0 * y[7];
        dfdy[7][6] = 1.81;
        dfdy[7][7] = -280.0 * y[5];
        for i in 0..8 {
            for j in 0..8 {
                jac[(i, j)] = -dfdy[i][j] + if i == j { c_j } else { 0.0 };
            }
        }
    }
}

dense_jacobian!(Hires);

/// Chemical Akzo Nobel: index-1 DAE with 5 differential and 1 algebraic state.
pub struct ChemAkzo;

const AKZO_K: [f64; 4] = [18.7, 0.58, 0.09, 0.42];
const AKZO_KBIG: f64 = 34.4;
const AKZO_KLA: f64 = 3.3;
const AKZO_KS: f64 = 115.83;
const AKZO_PCO2: f64 = 0.9;
const AKZO_H: f64 = 737.0;

impl DaeModel for ChemAkzo {
    fn info(&self) -> &ModelInfo {
        static INFO: LazyLock<ModelInfo> =
            LazyLock::new(|| ModelInfo::new("chemakzo", 6).with_algebraic(&[5]));
        &INFO
    }
    fn initial_state(&self, _t0: f64, y0: &mut [f64], yp0: &mut [f64]) {
        y0.copy_from_slice(&[0.444, 0.00123, 0.0, 0.007, 0.0, AKZO_KS * 0.444 * 0.007]);
        yp0.fill(0.0);
    }
    fn residual(&self, _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        let [k1, k2, k3, k4] = AKZO_K;
        let sq = y[1].sqrt();
        let r1 = k1 * y[0].powi(4) * sq;
        let r2 = k2 * y[2] * y[3];
        let r3 = k2 / AKZO_KBIG * y[0] * y[4];
        let r4 = k3 * y[0] * y[3] * y[3];
        let r5 = k4 * y[5] * y[5] * sq;
        let fin = AKZO_KLA * (AKZO_PCO2 / AKZO_H - y[1]);
        out[0] = yp[0] - (-2.0 * r1 + r2 - r3 - r4);
        out[1] = yp[1] - (-0.5 * r1 - r4 - 0.5 * r5 + fin);
        out[2] = yp[2] - (r1 - r2 + r3);
        out[3] = yp[3] - (-r2 + r3 - 2.0 * r4);
        out[4] = yp[4] - (r2 - r3 + r5);
        out[5] = AKZO_KS * y[0] * y[3] - y[5];
    }
    fn jacobian(&self) -> Option<&dyn Jacobian> {
        Some(self)
    }
}

impl ChemAkzo {
    fn dense_jacobian(&self, _t: f64, y: &[f64], _yp: &[f64], c_j: f64, mut jac: MatMut<'_, f64>) {
        let [k1, k2, k3, k4] = AKZO_K;
        let sq = y[1].sqrt();
        // Partial derivatives of the rates (Test Set chemakzo.f, `jeval`).
        let r11 = 4.0 * k1 * y[0].powi(3) * sq;
        let r12 = 0.5 * k1 * y[0].powi(4) / sq;
        let r23 = k2 * y[3];
        let r24 = k2 * y[2];
        let r31 = k2 / AKZO_KBIG * y[4];
        let r35 = k2 / AKZO_KBIG * y[0];
        let r41 = k3 * y[3] * y[3];
        let r44 = 2.0 * k3 * y[0] * y[3];
        let r52 = 0.5 * k4 * y[5] * y[5] / sq;
        let r56 = 2.0 * k4 * y[5] * sq;
        let fin2 = -AKZO_KLA;
        let mut dfdy = [[0.0_f64; 6]; 6];
        dfdy[0][0] = -2.0 * r11 - r31 - r41;
        dfdy[0][1] = -2.0 * r12;
        dfdy[0][2] = r23;
        dfdy[0][3] = r24 - r44;
        dfdy[0][4] = -r35;
        dfdy[1][0] = -0.5 * r11 - r41;
        dfdy[1][1] = -0.5 * r12 - 0.5 * r52 + fin2;
        dfdy[1][3] = -r44;
        dfdy[1][5] = -0.5 * r56;
        dfdy[2][0] = r11 + r31;
        dfdy[2][1] = r12;
        dfdy[2][2] = -r23;
        dfdy[2][3] = -r24;
        dfdy[2][4] = r35;
        dfdy[3][0] = r31 - 2.0 * r41;
        dfdy[3][2] = -r23;
        dfdy[3][3] = -r24 - 2.0 * r44;
        dfdy[3][4] = r35;
        dfdy[4][0] = -r31;
        dfdy[4][1] = r52;
        dfdy[4][2] = r23;
        dfdy[4][3] = r24;
        dfdy[4][4] = -r35;
        dfdy[4][5] = r56;
        dfdy[5][0] = AKZO_KS * y[3];
        dfdy[5][3] = AKZO_KS * y[0];
        dfdy[5][5] = -1.0;
        for i in 0..6 {
            for j in 0..6 {
                let mass = if i == j && i < 5 { c_j } else { 0.0 };
                // Rows 0..5 are y′ − f; row 5 is the algebraic equation itself.
                jac[(i, j)] = if i < 5 { mass - dfdy[i][j] } else { dfdy[i][j] };
            }
        }
    }
}

dense_jacobian!(ChemAkzo);

/// One row of IDA's statistics: (steps, nre, nje, nlu, netf, error).
pub type IdaRow = (usize, usize, usize, usize, usize, f64);

/// A standard problem: model, interval, tolerance scale, reference and IDA's statistics.
pub struct Problem {
    pub name: &'static str,
    pub model: Box<dyn DaeModel>,
    pub t_end: f64,
    /// atol_i = rtol · scale_i.
    pub scale: Vec<f64>,
    pub reference: Vec<f64>,
    /// SUNDIALS IDA 6.4.1 at rtol 1e-4, 1e-6, 1e-8.
    pub ida: Option<[IdaRow; 3]>,
}

/// Robertson at t = 1e5: not published in the Test Set; see `rober_1e5.rs` for how it was
/// computed.
pub const ROBER_1E5: [f64; 3] = ROBER_1E5_VALUES;
include!("rober_1e5.rs");

/// Robertson at t = 1e11 (Test Set rober.f, `solut`).
pub const ROBER_1E11: [f64; 3] = [
    0.2083340149701255e-07,
    0.8333360770334713e-13,
    0.9999999791665050,
];

pub fn robertson(dae: bool, long: bool) -> Problem {
    let name = match (dae, long) {
        (false, false) => "rober",
        (true, false) => "rober_dae",
        (false, true) => "rober_long",
        (true, true) => "rober_dae_long",
    };
    let ida = match (dae, long) {
        (false, false) => [
            (282, 416, 54, 54, 8, 5.31e-05),
            (689, 936, 64, 64, 14, 1.15e-06),
            (1205, 1522, 77, 77, 17, 6.93e-08),
        ],
        (true, false) => [
            (282, 416, 54, 54, 8, 5.31e-05),
            (710, 979, 66, 66, 11, 7.88e-07),
            (1031, 1235, 85, 85, 17, 4.43e-08),
        ],
        (false, true) => [
            (509, 716, 77, 77, 13, 1.75e-05),
            (1187, 1563, 91, 91, 21, 1.06e-06),
            (2181, 2665, 145, 145, 41, 1.04e-08),
        ],
        (true, true) => [
            (509, 715, 77, 77, 13, 1.73e-05),
            (1126, 1455, 101, 101, 17, 5.54e-07),
            (1956, 2302, 154, 154, 38, 1.50e-08),
        ],
    };
    Problem {
        name,
        model: Box::new(Robertson { dae }),
        t_end: if long { 1e11 } else { 1e5 },
        scale: vec![1e-4, 1e-10, 1e-2],
        reference: if long {
            ROBER_1E11.to_vec()
        } else {
            ROBER_1E5.to_vec()
        },
        ida: Some(ida),
    }
}

pub fn vdpol() -> Problem {
    Problem {
        name: "vdpol",
        model: Box::new(VanDerPol { eps: 1e-6 }),
        t_end: 2.0,
        scale: vec![1.0, 1.0],
        // Test Set vdpol.f, `solut` (RADAU at rtol = atol = 1.1e-18).
        reference: vec![0.1706167732170483e+01, -0.8928097010247975e+00],
        ida: Some([
            (766, 1271, 122, 122, 22, 1.17e-03),
            (1234, 2166, 120, 120, 35, 6.42e-06),
            (2903, 4054, 172, 172, 51, 1.09e-07),
        ]),
    }
}

pub fn hires() -> Problem {
    Problem {
        name: "hires",
        model: Box::new(Hires),
        t_end: 321.8122,
        scale: vec![1e-4; 8],
        // Test Set hires.f, `hiressol` (RADAU5 on a Cray C90, rtol = atol = 1.1e-18).
        reference: vec![
            0.7371312573325668e-3,
            0.1442485726316185e-3,
            0.5888729740967575e-4,
            0.1175651343283149e-2,
            0.2386356198831331e-2,
            0.6238968252742796e-2,
            0.2849998395185769e-2,
            0.2850001604814231e-2,
        ],
        ida: Some([
            (274, 441, 39, 39, 6, 1.31e-03),
            (509, 802, 49, 49, 14, 2.16e-06),
            (956, 1292, 74, 74, 18, 3.89e-09),
        ]),
    }
}

pub fn chemakzo() -> Problem {
    Problem {
        name: "chemakzo",
        model: Box::new(ChemAkzo),
        t_end: 180.0,
        // Our choice (IDA's reference counts have no Akzo entry): the smallest reference components
        // are ~4e-4, so s = 1e-4 keeps every component under relative control.
        scale: vec![1e-4; 6],
        // Test Set chemakzo.f, `solut` (PSIDE on a Cray C90, rtol = atol = 1e-19).
        reference: vec![
            0.1150794920661702,
            0.1203831471567715e-2,
            0.1611562887407974,
            0.3656156421249283e-3,
            0.1708010885264404e-1,
            0.4873531310307455e-2,
        ],
        ida: None,
    }
}

/// The configuration of the comparison: rtol and atol_i = rtol · s_i.
pub fn config_for(problem: &Problem, rtol: f64) -> BdfConfig {
    BdfConfig {
        rtol,
        atol: Atol::Vector(problem.scale.iter().map(|s| rtol * s).collect()),
        ..BdfConfig::default()
    }
}

/// The Test Set's mixed error max_i |y_i − yref_i| / (|yref_i| + s_i).
pub fn mixed_error(y: &[f64], reference: &[f64], scale: &[f64]) -> f64 {
    y.iter()
        .zip(reference)
        .zip(scale)
        .map(|((y, r), s)| (y - r).abs() / (r.abs() + s))
        .fold(0.0, f64::max)
}

/// Solves a problem with a configuration and returns the statistics and the mixed error at
/// t_end.
pub fn run(problem: &Problem, config: &BdfConfig) -> (Statistics, f64) {
    let solution = runtime::solve(problem.model.as_ref(), 0.0, problem.t_end, &[], config)
        .unwrap_or_else(|e| panic!("{} at rtol {:e}: {e}", problem.name, config.rtol));
    let y_end = solution.y.last().expect("t_end is recorded");
    let error = mixed_error(y_end, &problem.reference, &problem.scale);
    (solution.statistics, error)
}

/// Our work at the accuracy of one of IDA's published runs.
pub struct AtIdaAccuracy {
    /// The tolerance of IDA's run.
    pub rtol: f64,
    /// The mixed error IDA's run achieved.
    pub ida_error: f64,
    pub ida_steps: usize,
    pub ida_nre: usize,
    /// Our steps and residual evaluations at `ida_error`, from our work-precision line.
    pub steps: f64,
    pub nre: f64,
}

/// Work at equal accuracy: our runs (with the solver settings of `settings`, its tolerances
/// replaced) at rtol = 10^-3, 10^-3.25, …, 10^-9.5
/// give a work-precision line log(work) = a + b log(error) (least squares; the points scatter
/// by ±20 % about it because the global error is not a smooth function of the tolerance);
/// evaluated at each of IDA's published achieved errors, it gives our steps and residual
/// evaluations for IDA's accuracy. Empty when IDA's counts are not published.
pub fn work_at_ida_accuracy(problem: &Problem, settings: &BdfConfig) -> Vec<AtIdaAccuracy> {
    let Some(ida) = problem.ida else {
        return Vec::new();
    };
    let mut points = Vec::new();
    for quarter in 12..=38 {
        let rtol = 10f64.powf(-f64::from(quarter) / 4.0);
        let config = BdfConfig {
            formula: settings.formula,
            tolerance_fraction: settings.tolerance_fraction,
            max_order: settings.max_order,
            ..config_for(problem, rtol)
        };
        let (stats, error) = run(problem, &config);
        let nre = stats.residual_evals + stats.jac_residual_evals;
        points.push((error.ln(), (stats.steps as f64).ln(), (nre as f64).ln()));
    }
    let steps_line = fit(points.iter().map(|p| (p.0, p.1)));
    let nre_line = fit(points.iter().map(|p| (p.0, p.2)));
    ida.iter()
        .zip([1e-4, 1e-6, 1e-8])
        .map(
            |(&(ida_steps, ida_nre, .., ida_error), rtol)| AtIdaAccuracy {
                rtol,
                ida_error,
                ida_steps,
                ida_nre,
                steps: (steps_line.0 + steps_line.1 * ida_error.ln()).exp(),
                nre: (nre_line.0 + nre_line.1 * ida_error.ln()).exp(),
            },
        )
        .collect()
}

impl AtIdaAccuracy {
    /// Our steps over IDA's at IDA's accuracy.
    pub fn steps_ratio(&self) -> f64 {
        self.steps / self.ida_steps as f64
    }

    /// Our residual evaluations over IDA's at IDA's accuracy.
    pub fn nre_ratio(&self) -> f64 {
        self.nre / self.ida_nre as f64
    }
}

/// Every published IDA run of the Test Set compared at IDA's accuracy, summarised.
pub struct AtIdaSummary {
    /// Problem name and comparison, per published run.
    pub rows: Vec<(&'static str, AtIdaAccuracy)>,
    /// The runs on which we need no more steps, and no more residual evaluations, than IDA.
    pub fewer_steps: usize,
    pub fewer_nre: usize,
    /// The geometric means of the two ratios over the runs.
    pub steps_mean: f64,
    pub nre_mean: f64,
}

/// [`work_at_ida_accuracy`] over the whole Test Set, with its summary.
pub fn at_ida_accuracy(settings: &BdfConfig) -> AtIdaSummary {
    let rows: Vec<(&'static str, AtIdaAccuracy)> = test_set()
        .iter()
        .flat_map(|problem| {
            work_at_ida_accuracy(problem, settings)
                .into_iter()
                .map(|row| (problem.name, row))
        })
        .collect();
    let count = |ok: &dyn Fn(&AtIdaAccuracy) -> bool| rows.iter().filter(|(_, r)| ok(r)).count();
    let mean = |ratio: &dyn Fn(&AtIdaAccuracy) -> f64| {
        let logs: f64 = rows.iter().map(|(_, r)| ratio(r).ln()).sum();
        (logs / rows.len().max(1) as f64).exp()
    };
    AtIdaSummary {
        fewer_steps: count(&|r| r.steps_ratio() <= 1.0),
        fewer_nre: count(&|r| r.nre_ratio() <= 1.0),
        steps_mean: mean(&|r| r.steps_ratio()),
        nre_mean: mean(&|r| r.nre_ratio()),
        rows,
    }
}

/// The least-squares line y = a + b x through the points, as (a, b).
fn fit(points: impl Iterator<Item = (f64, f64)> + Clone) -> (f64, f64) {
    let n = points.clone().count() as f64;
    let (sx, sy, sxx, sxy) = points.fold((0.0, 0.0, 0.0, 0.0), |(sx, sy, sxx, sxy), (x, y)| {
        (sx + x, sy + y, sxx + x * x, sxy + x * y)
    });
    let b = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    ((sy - b * sx) / n, b)
}

/// Every problem of the Test Set runs: Robertson as ODE and DAE on both intervals, van der Pol,
/// HIRES and Chemical Akzo Nobel.
pub fn test_set() -> Vec<Problem> {
    vec![
        robertson(false, false),
        robertson(true, false),
        robertson(false, true),
        robertson(true, true),
        vdpol(),
        hires(),
        chemakzo(),
    ]
}

/// The work counters as Markdown cells: steps | nre | nje | nlu | nni | ncfn | netf (nre counts
/// the difference-quotient residuals too).
pub fn count_cells(stats: &Statistics) -> String {
    format!(
        "{} | {} | {} | {} | {} | {} | {}",
        stats.steps,
        stats.residual_evals + stats.jac_residual_evals,
        stats.jacobian_evals,
        stats.lu_factorizations,
        stats.newton_iters,
        stats.newton_conv_fails,
        stats.error_test_fails,
    )
}

/// The snapshot table: our statistics and IDA's beside them, per tolerance.
pub fn table(problem: &Problem, rows: &[(f64, Statistics, f64)]) -> String {
    let mut text = format!(
        "{}: t_end = {:e}, atol_i = rtol * {:?}\n\n",
        problem.name, problem.t_end, problem.scale
    );
    text.push_str(
        "| solver | rtol | steps | nre | nje | nlu | nni | ncfn | netf | error |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for (pos, (rtol, stats, error)) in rows.iter().enumerate() {
        text.push_str(&format!(
            "| ours | {rtol:e} | {} | {error:.2e} |\n",
            count_cells(stats)
        ));
        if let Some(ida) = problem.ida {
            let (steps, nre, nje, nlu, netf, err) = ida[pos];
            text.push_str(&format!(
                "| ida | {rtol:e} | {steps} | {nre} | {nje} | {nlu} | - | - | {netf} | {err:.2e} |\n"
            ));
        }
    }
    text
}
