//! The built-in models and their registry, the adapter that runs a model file through the
//! interpreter, and the reports.
pub mod interpreted;
pub mod registry;
pub mod report;
