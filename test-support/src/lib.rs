//! The test problems that several crates of the workspace share, as one crate instead of
//! source files included by path.
//!
//! - The Bari Test Set problems (Robertson as ODE and DAE, van der Pol, HIRES, Chemical Akzo
//!   Nobel) with their reference solutions and SUNDIALS IDA's published counts, the runs and
//!   comparisons built on them ([`test_set()`], [`Problem`], [`run`], [`at_ida_accuracy`]), used
//!   by the runtime's accuracy tests, its criterion bench and its `vs_ida` example, and by the
//!   bench report.
//! - [`Heat`], the heat equation by central differences: large, sparse, exactly solvable.
//! - [`NoJacobian`] and [`PatternOnly`], which hide a model's analytic Jacobian so that the
//!   solver takes its difference-quotient paths.
//! - [`dense_jacobian!`], a test convenience for hand-written models that write G densely.
//! - [`frms`]: the hand-written frms model (`FrmsHand`, `FrmsParams`), the baseline the
//!   compiler's output is checked against and timed against, used by `bench` and by the
//!   runtime's `vs_ida` example.
//!
//! It depends on `runtime` and `faer` only. The runtime uses it as a dev-dependency, from its
//! integration tests, examples and benches; not from unit tests inside `runtime/src`, where
//! `runtime`'s types would be those of a second instance of the crate.

mod dense;
pub mod frms;
mod heat;
mod test_set;
mod wrappers;

#[doc(hidden)]
pub use dense::__private;
pub use heat::Heat;
pub use test_set::*;
pub use wrappers::{NoJacobian, PatternOnly};
