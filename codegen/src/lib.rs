//! `codegen`: a derived [`System`](model_dsl::mechanics::System) → readable Rust source
//! implementing `runtime::DaeModel`, and an interpreter evaluating the same expressions
//! without compiling.
//!
//! Entry points: [`generate`] (one model → one formatted module), [`build::compile_models`]
//! (a folder of model files → generated files and a registry, for build scripts) and
//! [`interpret::Interpreter`] (the reference evaluator and the slower path for model files
//! that are not built in). This crate depends on `model-dsl` only: the generated code names
//! `::runtime` and `::faer` paths, but this crate never links them.

pub mod build;
mod derived;
mod emit;
mod generate;
pub mod interpret;
mod jacobian;
mod low_rank;
mod namer;
mod parameter_derivatives;
mod plan;
mod reroll;
mod trig;

pub use generate::{CodegenError, GenerateOptions, generate, module_name};
