//! Root finding: zero crossings of user functions g(t, y, y′), located on the interpolating
//! polynomial of each step, as IDA's `IDARcheck1..3` and `IDARootfind` do.
//!
//! After every step (or up to the requested output time inside it) the functions are evaluated
//! at the end of the interval [t_lo, t_hi]; a sign change (or an exact zero) of an active
//! function starts an Illinois-modified secant iteration (Hiebert & Shampine, "Implicitly
//! defined output points for solutions of ODEs", Sandia report SAND80-0180, 1980; as in IDA) on the interpolant until the bracket is shorter than
//! 100 u (|t_n| + |h|). The reported time is the bracket end past the crossing, so that the
//! function has changed sign (or is zero) there. Functions that are exactly zero at t_lo are
//! inactive until they become non-zero, so a root is never reported twice. This module knows
//! the interpolant only through [`History::interpolate`].

use crate::history::History;
use crate::model::DaeModel;
use crate::solver::{Solver, StepOutcome, UROUND};

/// Which crossings of a root function are reported.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RootDirection {
    /// g goes from negative to positive.
    Rising,
    /// g goes from positive to negative.
    Falling,
    /// Either (only for the configuration; events are always `Rising` or `Falling`).
    Both,
}

/// A located zero crossing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RootEvent {
    /// The time of the crossing.
    pub t: f64,
    /// Which root function crossed.
    pub root_idx: usize,
    /// The direction of the crossing.
    pub direction: RootDirection,
}

/// The signature of root functions: g(t, y, y′) written into the last argument.
type RootFn<'a> = dyn Fn(f64, &[f64], &[f64], &mut [f64]) + 'a;

/// A set of root functions g_r(t, y, y′), r = 0..n_roots.
pub struct RootFunctions<'a> {
    n_roots: usize,
    func: Box<RootFn<'a>>,
    directions: Vec<RootDirection>,
}

impl<'a> RootFunctions<'a> {
    /// `n_roots` functions evaluated together by `func(t, y, yp, g_out)`; both crossing
    /// directions are reported.
    pub fn new(n_roots: usize, func: impl Fn(f64, &[f64], &[f64], &mut [f64]) + 'a) -> Self {
        Self {
            n_roots,
            func: Box::new(func),
            directions: vec![RootDirection::Both; n_roots],
        }
    }

    /// Reports only crossings in the given direction for each function (length `n_roots`;
    /// missing entries mean `Both`).
    pub fn with_directions(mut self, directions: &[RootDirection]) -> Self {
        for (slot, dir) in self.directions.iter_mut().zip(directions) {
            *slot = *dir;
        }
        self
    }

    /// The number of root functions.
    pub fn n_roots(&self) -> usize {
        self.n_roots
    }
}

/// The root finder's state between steps.
pub(crate) struct RootState<'a> {
    funcs: RootFunctions<'a>,
    t_lo: f64,
    g_lo: Vec<f64>,
    g_hi: Vec<f64>,
    g_mid: Vec<f64>,
    active: Vec<bool>,
    y: Vec<f64>,
    yp: Vec<f64>,
    pub(crate) events: Vec<RootEvent>,
}

impl<'a> RootState<'a> {
    pub(crate) fn new(funcs: RootFunctions<'a>, n: usize) -> Self {
        let nr = funcs.n_roots;
        Self {
            funcs,
            t_lo: 0.0,
            g_lo: vec![0.0; nr],
            g_hi: vec![0.0; nr],
            g_mid: vec![0.0; nr],
            active: vec![false; nr],
            y: vec![0.0; n],
            yp: vec![0.0; n],
            events: Vec::with_capacity(nr),
        }
    }

    /// Whether a crossing of function `r` from `lo` in its allowed direction is wanted:
    /// IDA's test `rootdir * g_lo <= 0`.
    fn wanted(&self, r: usize, lo: f64) -> bool {
        match self.funcs.directions[r] {
            RootDirection::Both => true,
            RootDirection::Rising => lo <= 0.0,
            RootDirection::Falling => lo >= 0.0,
        }
    }

    /// Scans `g` against `g_lo`: whether some active function changed sign (and which one
    /// changed by the largest fraction, for the secant), and whether one is exactly zero.
    fn scan(&self, g: &[f64]) -> (Option<usize>, bool) {
        let mut imax = None;
        let mut maxfrac = 0.0;
        let mut zroot = false;
        for (r, &gr) in g.iter().enumerate() {
            if !self.active[r] || !self.wanted(r, self.g_lo[r]) {
                continue;
            }
            if gr == 0.0 {
                zroot = true;
            } else if self.g_lo[r] * gr < 0.0 {
                let gfrac = (gr / (gr - self.g_lo[r])).abs();
                if gfrac > maxfrac || imax.is_none() {
                    maxfrac = gfrac;
                    imax = Some(r);
                }
            }
        }
        (imax, zroot)
    }
}

impl<M: DaeModel + ?Sized> Solver<'_, M> {
    /// Evaluates the root functions at the current output point and makes it t_lo.
    pub(crate) fn init_roots(&mut self) {
        let t = self.t();
        let (y, yp) = (self.y().to_vec(), self.yp().to_vec());
        if let Some(state) = self.roots.as_mut() {
            state.t_lo = t;
            (state.funcs.func)(t, &y, &yp, &mut state.g_lo);
            for r in 0..state.g_lo.len() {
                state.active[r] = state.g_lo[r] != 0.0;
            }
            state.events.clear();
        }
    }

    /// Searches [t_lo, t_hi] (inside the last step) for roots. Returns an outcome only when
    /// stopping at roots; otherwise events are recorded and the search continues to t_hi.
    pub(crate) fn find_roots(
        &mut self,
        t_hi: f64,
    ) -> Result<Option<StepOutcome>, crate::SolveError> {
        let Some(state) = self.roots.as_mut() else {
            return Ok(None);
        };
        if state.funcs.n_roots == 0 {
            return Ok(None);
        }
        let stop = self.config.stop_at_root;
        if stop {
            state.events.clear();
        }
        let ttol = 100.0 * UROUND * (self.tn.abs() + self.history.step().abs());
        loop {
            let Some(state) = self.roots.as_mut() else {
                return Ok(None);
            };
            if t_hi <= state.t_lo {
                return Ok(None);
            }
            match root_search(state, &self.history, self.tn, t_hi, ttol) {
                None => return Ok(None),
                Some(t_root) => {
                    if stop {
                        self.set_output(t_root);
                        return Ok(Some(StepOutcome::Root { t: t_root }));
                    }
                }
            }
        }
    }
}

/// One search of [t_lo, t_hi]: returns the root time, having recorded its events and moved
/// t_lo to it, or `None` after moving t_lo to t_hi. The interpolant is that of `history`, whose
/// φ₀ belongs to t_n = `tn`.
fn root_search(
    state: &mut RootState<'_>,
    history: &History,
    tn: f64,
    t_hi: f64,
    ttol: f64,
) -> Option<f64> {
    let eval = |state: &mut RootState<'_>, t: f64, into_hi: bool| {
        history.interpolate(tn, t, &mut state.y, &mut state.yp);
        let out = if into_hi {
            &mut state.g_hi
        } else {
            &mut state.g_mid
        };
        (state.funcs.func)(t, &state.y, &state.yp, out);
    };
    eval(state, t_hi, true);
    let (imax, zroot) = {
        let g_hi = std::mem::take(&mut state.g_hi);
        let found = state.scan(&g_hi);
        state.g_hi = g_hi;
        found
    };
    let Some(mut imax) = imax else {
        if zroot {
            let t_root = t_hi;
            record_events(state, t_root);
            return Some(t_root);
        }
        // No root: the interval is done; functions that became non-zero are active again.
        state.t_lo = t_hi;
        state.g_lo.copy_from_slice(&state.g_hi);
        for r in 0..state.g_lo.len() {
            state.active[r] = state.g_lo[r] != 0.0;
        }
        return None;
    };
    // Illinois iteration on the bracket [tlo, thi] (local copies; t_lo moves only at the end).
    let mut tlo = state.t_lo;
    let mut thi = t_hi;
    let mut alpha = 1.0;
    let mut side = 0;
    let mut side_prev = -1;
    loop {
        if (thi - tlo).abs() <= ttol {
            break;
        }
        // Illinois: halve the retained end's weight when the same side is kept twice.
        if side_prev == side {
            alpha = if side == 2 { alpha * 2.0 } else { alpha * 0.5 };
        } else {
            alpha = 1.0;
        }
        let gl = state.g_lo[imax];
        let gh = state.g_hi[imax];
        let mut tmid = thi - (thi - tlo) * gh / (gh - alpha * gl);
        if (tmid - tlo).abs() < 0.5 * ttol {
            let fracint = (thi - tlo).abs() / ttol;
            let fracsub = if fracint > 5.0 { 0.1 } else { 0.5 / fracint };
            tmid = tlo + fracsub * (thi - tlo);
        }
        if (thi - tmid).abs() < 0.5 * ttol {
            let fracint = (thi - tlo).abs() / ttol;
            let fracsub = if fracint > 5.0 { 0.1 } else { 0.5 / fracint };
            tmid = thi - fracsub * (thi - tlo);
        }
        eval(state, tmid, false);
        side_prev = side;
        let g_mid = std::mem::take(&mut state.g_mid);
        let (imid, zmid) = state.scan(&g_mid);
        if let Some(i) = imid {
            // The crossing is in [tlo, tmid].
            thi = tmid;
            state.g_hi.copy_from_slice(&g_mid);
            state.g_mid = g_mid;
            imax = i;
            side = 1;
            continue;
        }
        if zmid {
            thi = tmid;
            state.g_hi.copy_from_slice(&g_mid);
            state.g_mid = g_mid;
            break;
        }
        // No crossing in [tlo, tmid]: it is in [tmid, thi].
        tlo = tmid;
        state.g_lo.copy_from_slice(&g_mid);
        state.g_mid = g_mid;
        side = 2;
    }
    record_events(state, thi);
    Some(thi)
}

/// Records the events at `t_root` (g_hi holds g there, g_lo the values before the crossing)
/// and restarts the search from `t_root`.
fn record_events(state: &mut RootState<'_>, t_root: f64) {
    for r in 0..state.g_hi.len() {
        if !state.active[r] || !state.wanted(r, state.g_lo[r]) {
            continue;
        }
        let (lo, hi) = (state.g_lo[r], state.g_hi[r]);
        if hi == 0.0 || lo * hi < 0.0 {
            state.events.push(RootEvent {
                t: t_root,
                root_idx: r,
                direction: if lo > 0.0 || (lo == 0.0 && hi < 0.0) {
                    RootDirection::Falling
                } else {
                    RootDirection::Rising
                },
            });
        }
    }
    state.t_lo = t_root;
    state.g_lo.copy_from_slice(&state.g_hi);
    for r in 0..state.g_lo.len() {
        state.active[r] = state.g_lo[r] != 0.0;
    }
}
