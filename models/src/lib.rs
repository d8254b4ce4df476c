//! The built-in models and the registry (placeholder).
pub mod report;
pub mod run;
pub mod sweep;
pub mod paper;
pub mod cli;
