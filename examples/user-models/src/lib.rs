//! An example of a user's crate with its own models: `build.rs` compiles `models/*.lm`, and
//! this file includes the generated registry, which brings one module per model (here
//! `voice_coil`, with `voice_coil::Model` implementing `runtime::DaeModel`) and the list
//! `BUILTIN_MODELS`.

include!(concat!(env!("OUT_DIR"), "/registry.rs"));
