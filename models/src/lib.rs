//! The built-in models and the registry (placeholder).
pub mod cli;
pub mod paper;
pub mod report;
pub mod run;
pub mod sweep;
