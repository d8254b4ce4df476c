//! `model-dsl`: text → checked model → equations of motion.
//!
//! The phases, one module each, each consuming the previous phase's output type:
//! `syntax` (lexer, parser, AST with spans) → `resolve` (names, units, dependency order) →
//! `mechanics` (lowering into the expression pool, assumed-mode expansion of fields, the
//! Lagrange–Maxwell derivation, the implicit first-order system) — with `expr` (the hash-consed
//! expression pool and its algebra), `fields` (basis functions and their integrals), `units`,
//! `rational` (the one exact number type and decimal parser) and `diagnostics` serving them. This crate does no terminal IO and depends on no other
//! crate of the workspace; its one file access is [`read_model_file`] (`source`), so that
//! every program reads model files with the same checks and messages.

pub mod diagnostics;
pub mod expr;
pub mod fields;
pub mod mechanics;
pub mod rational;
pub mod resolve;
pub mod source;
mod stack;
pub mod syntax;
pub mod units;

pub use mechanics::{DeriveOptions, System};
pub use source::{MAX_MODEL_FILE_BYTES, SourceError, escape_hidden, read_model_file};

/// Parses, checks and derives a model file's text: the whole front end in one call.
///
/// Every error of the file is returned (as diagnostics with spans into `source`); render them
/// with [`diagnostics::render`].
pub fn compile(
    source: &str,
    options: &DeriveOptions,
) -> Result<System, Vec<diagnostics::Diagnostic>> {
    // One helper thread for the whole front end (the passes called below run in place on it).
    stack::with_large_stack(|| {
        let model = resolve::check(source)?;
        mechanics::derive(&model, options)
    })
}
