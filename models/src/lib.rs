//! The built-in models and the registry (placeholder).
pub mod report;
