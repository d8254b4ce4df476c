//! The generated frms models with more modes than `models` builds in: `build.rs` compiles
//! `models/frms.lm` through `codegen::build` at N = 8 (always) and N = 16, 32, 64 (feature
//! `large-modes`), and this module includes the result.
//!
//! It knows nothing of how the code was generated; [`crate::measure::generated_frms`] finds a
//! generated frms at any N, here or in `models`.

include!(concat!(env!("OUT_DIR"), "/generated/registry.rs"));
