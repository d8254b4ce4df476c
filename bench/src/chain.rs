//! The scaling problem of sparse models: a chain of n masses joined by springs and dampers,
//! fixed at one end and driven at the other, written in the model language.
//!
//! Its iteration matrix is block tridiagonal (about 4.5 entries per column of 2n + 1, with
//! the energy audit's supplied-work row reaching every velocity), so every cost
//! of a step — residual, Jacobian values, sparse LU, solves — should grow like n. The
//! measurement integrates it over [0, 1] s at rtol 1e-6 (the setting of the issue that found
//! the 50 ms steps at n = 1,600) and reports the wall time per step, the solver's counters and
//! the peak resident memory of the process that ran it.

use std::time::{Duration, Instant};

use model_dsl::{DeriveOptions, System};
use runtime::{Atol, BdfConfig, DaeModel, Statistics};

pub use crate::chain_source::chain_source;

/// Parses, checks and derives the chain of `n` masses; also returns the time it took.
///
/// # Panics
/// When the model does not derive (a bug of the compiler).
pub fn derive(n: usize) -> (System, Duration) {
    let source = chain_source(n);
    let started = Instant::now();
    let system = model_dsl::compile(&source, &DeriveOptions::default()).expect("the chain derives");
    (system, started.elapsed())
}

/// The solver settings of the measurement.
pub fn config() -> BdfConfig {
    BdfConfig {
        rtol: 1e-6,
        atol: Atol::Scalar(1e-8),
        ..BdfConfig::default()
    }
}

/// What one integration of the chain cost.
#[derive(Clone, Debug)]
pub struct ChainRun {
    /// The solver's counters.
    pub stats: Statistics,
    /// Setting the solver up: the linear solver's analysis and consistent initial values.
    pub setup: Duration,
    /// The steps over the whole interval.
    pub stepping: Duration,
    /// Whether the sparse LU was used.
    pub sparse: bool,
}

/// Integrates `model` over [0, `t_end`].
///
/// # Panics
/// When the solver fails (the chain is a linear, damped system: it must not).
pub fn run(model: &dyn DaeModel, t_end: f64) -> ChainRun {
    let config = BdfConfig {
        stop_time: Some(t_end),
        ..config()
    };
    let started = Instant::now();
    let mut solver = runtime::Solver::new(model, 0.0, &config).expect("set up");
    let setup = started.elapsed();
    let started = Instant::now();
    solver.step_to(t_end).expect("the chain integrates");
    ChainRun {
        stats: solver.statistics().clone(),
        setup,
        stepping: started.elapsed(),
        sparse: solver.uses_sparse_lu(),
    }
}

/// The compiled chains (feature `chains`; see `build.rs`).
#[cfg(feature = "chains")]
mod compiled {
    include!(concat!(env!("OUT_DIR"), "/chains/registry.rs"));
}

/// The generated, compiled chain of `n` masses, when it was built (feature `chains`, n = 100,
/// 400, 1600).
pub fn compiled_chain(n: usize) -> Option<Box<dyn DaeModel + Send>> {
    #[cfg(feature = "chains")]
    {
        let name = format!("chain_{n}");
        compiled::BUILTIN_MODELS
            .iter()
            .find(|m| m.name == name)
            .map(|m| (m.make)())
    }
    #[cfg(not(feature = "chains"))]
    {
        let _ = n;
        None
    }
}

/// The peak resident set of this process (`VmHWM` of /proc/self/status) in bytes, where
/// Linux reports it.
pub fn peak_resident_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The chain's equations are the textbook ones. At rest (every velocity and acceleration
    /// zero) with positions xᵢ = i²/100, the equation of motion of mass i is its spring balance
    /// k (xᵢ − xᵢ₋₁) − k (xᵢ₊₁ − xᵢ) (x₀ = 0, no spring beyond the last mass, which carries the
    /// drive F₀ sin ωt), and the pattern is block tridiagonal.
    #[test]
    fn the_chain_has_the_textbook_equations_and_a_block_tridiagonal_pattern() {
        let n = 6;
        let (system, _) = derive(n);
        let model = models::interpreted::InterpretedModel::new(&system);
        // 2n coordinates and velocities, and the supplied work of the energy audit.
        let dim = model.info().n_states();
        assert_eq!(dim, 2 * n + 1);
        let index = |name: &str| {
            model
                .info()
                .state_index(name)
                .unwrap_or_else(|| panic!("no state {name}"))
        };
        let x = |i: usize| if i == 0 { 0.0 } else { (i * i) as f64 / 100.0 };
        let mut y = vec![0.0; dim];
        for i in 1..=n {
            y[index(&format!("x_{i}"))] = x(i);
        }
        let t = 0.1;
        let mut f = vec![0.0; dim];
        model.residual(t, &y, &vec![0.0; dim], &mut f);
        let (k, f0, w) = (1e4, 1.0, 10.0_f64);
        for i in 1..=n {
            let row = (0..dim)
                .find(|&r| model.info().equation_name(r) == format!("equation of motion of x_{i}"))
                .expect("an equation of motion per mass");
            let right = if i < n {
                k * (x(i + 1) - x(i))
            } else {
                f0 * (w * t).sin()
            };
            let expected = k * (x(i) - x(i - 1)) - right;
            assert!(
                (f[row] - expected).abs() <= 1e-9 * expected.abs().max(1.0),
                "mass {i}: {} against {expected}",
                f[row]
            );
        }
        let pattern = model.jacobian().expect("analytic").pattern();
        // A kinematic row reaches x′ and v; an equation of motion its own acceleration and
        // the positions and velocities of itself and its neighbours; the supplied work's row
        // its own rate and every velocity (the dampers' and the drive's power).
        let expected_nnz = 2 * n + 2 * (3 * n - 2) + (n + 1);
        assert_eq!(pattern.nnz(), expected_nnz);
    }
}
