//! [`Statistics`]: the solver's work counters, named and counted as IDA reports them.
//!
//! This module only stores and prints numbers; the solver increments them.

use std::fmt;

/// Work counters of one solver, cumulative since it was created (or re-initialised).
///
/// The names follow IDA's `IDAGetIntegratorStats` and linear-solver statistics: `steps` is
/// `nst`, `residual_evals` is `nre` (corrector iterations only, like IDA), `jac_residual_evals`
/// is `nreLS` (residual evaluations spent on difference-quotient Jacobians), `jacobian_evals`
/// is `nje`, `lu_factorizations` is `nsetups`, `newton_iters` is `nni`, `newton_conv_fails` is
/// `ncfn` and `error_test_fails` is `netf`. Residual evaluations of the consistent-initial-value
/// computation are counted apart, in `ic_residual_evals`.
///
/// The sensitivity counters (`sens_derivative_evals`, `sens_residual_evals`,
/// `sens_linear_solves`, `sens_conv_fails`; IDAS's `nrSe`, `nniS`, `ncfnS` in spirit) count the
/// forward sensitivities' work ([`crate::Solver::with_sensitivities`]); `Display` prints them
/// only when sensitivities were computed.
///
/// The event counters (`restarts`, `time_events`, `state_events`, `resets`) are counted by
/// [`crate::HybridSolver`] only (a plain [`crate::Solver`] leaves them zero), and `Display`
/// prints them only when one is non-zero.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Statistics {
    /// Accepted steps.
    pub steps: usize,
    /// Residual evaluations in the corrector (IDA `nre`).
    pub residual_evals: usize,
    /// Residual evaluations for finite-difference Jacobians (IDA `nreLS`).
    pub jac_residual_evals: usize,
    /// Residual evaluations of the initial-value computation.
    pub ic_residual_evals: usize,
    /// Iteration-matrix evaluations (analytic or finite-difference).
    pub jacobian_evals: usize,
    /// LU factorisations of the iteration matrix.
    pub lu_factorizations: usize,
    /// Newton iterations (linear solves) in the corrector.
    pub newton_iters: usize,
    /// Failed Newton iterations (each leads to a retry with a fresh matrix or a smaller step).
    pub newton_conv_fails: usize,
    /// Failed local error tests.
    pub error_test_fails: usize,
    /// The order of the last accepted step (0 before the first step).
    pub last_order: usize,
    /// The size of the last accepted step (0 before the first step).
    pub last_step: f64,
    /// The step size the solver will try next.
    pub next_step: f64,
    /// `order_histogram[k - 1]` counts the accepted steps taken with order k.
    pub order_histogram: [usize; 5],
    /// Restarts of the integration at order 1 (after events and at user stop times).
    pub restarts: usize,
    /// Switches that changed at a time event (a stop at a [`crate::DaeModel::time_switch`]).
    pub time_events: usize,
    /// Switches that changed at a located zero crossing of their switching function.
    pub state_events: usize,
    /// Calls of [`crate::DaeModel::reset`] that changed the state.
    pub resets: usize,
    /// Evaluations of ∂F/∂y, ∂F/∂y′ ([`crate::Jacobian::parts`]) together with ∂F/∂p
    /// ([`crate::ParameterJacobian::residual_parameter_derivatives`]) for the sensitivities:
    /// one per step attempt whose state corrector converged, and one per (re)start.
    pub sens_derivative_evals: usize,
    /// Sensitivity residuals ∂F/∂y s + ∂F/∂y′ s′ + ∂F/∂p formed (products in the pattern, no
    /// model call), one per sensitivity and iteration.
    pub sens_residual_evals: usize,
    /// Linear solves with the iteration matrix for the sensitivities, one per sensitivity and
    /// iteration (those of the consistent initial sensitivities included).
    pub sens_linear_solves: usize,
    /// Sensitivity corrector iterations that failed to converge (each leads to a fresh matrix
    /// at the converged state or a smaller step).
    pub sens_conv_fails: usize,
}

impl Statistics {
    /// Adds the counters of a later segment (`later`) to these: every count and the order
    /// histogram are summed; the last order and step sizes are the later segment's once it
    /// has taken a step.
    pub(crate) fn accumulate(&mut self, later: &Statistics) {
        self.steps += later.steps;
        self.residual_evals += later.residual_evals;
        self.jac_residual_evals += later.jac_residual_evals;
        self.ic_residual_evals += later.ic_residual_evals;
        self.jacobian_evals += later.jacobian_evals;
        self.lu_factorizations += later.lu_factorizations;
        self.newton_iters += later.newton_iters;
        self.newton_conv_fails += later.newton_conv_fails;
        self.error_test_fails += later.error_test_fails;
        if later.steps > 0 {
            self.last_order = later.last_order;
            self.last_step = later.last_step;
            self.next_step = later.next_step;
        }
        for (total, count) in self.order_histogram.iter_mut().zip(later.order_histogram) {
            *total += count;
        }
        self.restarts += later.restarts;
        self.time_events += later.time_events;
        self.state_events += later.state_events;
        self.resets += later.resets;
        self.sens_derivative_evals += later.sens_derivative_evals;
        self.sens_residual_evals += later.sens_residual_evals;
        self.sens_linear_solves += later.sens_linear_solves;
        self.sens_conv_fails += later.sens_conv_fails;
    }
}

impl fmt::Display for Statistics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "steps                      {}", self.steps)?;
        writeln!(f, "residual evaluations       {}", self.residual_evals)?;
        writeln!(f, "  for FD Jacobians         {}", self.jac_residual_evals)?;
        writeln!(f, "  for initial values       {}", self.ic_residual_evals)?;
        writeln!(f, "Jacobian evaluations       {}", self.jacobian_evals)?;
        writeln!(f, "LU factorisations          {}", self.lu_factorizations)?;
        writeln!(f, "Newton iterations          {}", self.newton_iters)?;
        writeln!(f, "Newton convergence fails   {}", self.newton_conv_fails)?;
        writeln!(f, "error test fails           {}", self.error_test_fails)?;
        writeln!(f, "last order                 {}", self.last_order)?;
        writeln!(f, "last step                  {:e}", self.last_step)?;
        writeln!(f, "next step                  {:e}", self.next_step)?;
        write!(f, "order histogram (1..5)    ")?;
        for count in self.order_histogram {
            write!(f, " {count}")?;
        }
        if self.restarts + self.time_events + self.state_events + self.resets > 0 {
            writeln!(f)?;
            writeln!(f, "restarts                   {}", self.restarts)?;
            writeln!(f, "time events                {}", self.time_events)?;
            writeln!(f, "state events               {}", self.state_events)?;
            write!(f, "resets                     {}", self.resets)?;
        }
        if self.sens_derivative_evals > 0 {
            writeln!(f)?;
            writeln!(
                f,
                "sensitivity derivatives    {}",
                self.sens_derivative_evals
            )?;
            writeln!(f, "sensitivity residuals      {}", self.sens_residual_evals)?;
            writeln!(f, "sensitivity linear solves  {}", self.sens_linear_solves)?;
            write!(f, "sensitivity conv. fails    {}", self.sens_conv_fails)?;
        }
        Ok(())
    }
}
