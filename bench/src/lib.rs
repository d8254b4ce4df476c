//! Benchmarks of the frms model (see `BENCHMARKS.md` at the workspace root): a hand-written
//! baseline of the model ([`frms`], from the `test-support` crate), the generated model at more
//! modes than `models` builds in ([`generated`]), the
//! measurements shared by the criterion benches and the `report` program ([`measure`]), and
//! the build cost of generated code ([`build_cost`]), and the sparse scaling problem, a chain
//! of n masses ([`chain`]). The interpreted model they compare is the product's own,
//! `models::interpreted::InterpretedModel`.
//!
//! This crate only measures; it owns no part of the compiler, the code generator or the solver
//! and must not be a dependency of any of them.

pub mod build_cost;
pub mod chain;
pub mod chain_source;
/// The hand-written frms model, which lives in `test-support` so that the runtime's examples
/// can use it too.
pub use test_support::frms;
pub mod generated;
pub mod measure;
pub mod sections;
pub mod timing;
