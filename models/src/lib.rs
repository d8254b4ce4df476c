//! The built-in models and their registry, and the adapter that runs a model file through the
//! interpreter.
pub mod interpreted;
