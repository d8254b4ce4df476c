//! The runtime: an IDA-class BDF solver for fully implicit systems F(t, y, y′) = 0.
//!
//! This crate does not know the model language or the code generator; any hand-written model
//! that implements [`DaeModel`] can be integrated.

mod model;

pub use model::{DaeModel, Sparsity, StateKind};
