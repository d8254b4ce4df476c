//! Compiles this crate's own model files, `models/*.lm`, into `OUT_DIR` with the same entry
//! point as the workspace's `models` crate: `codegen::build::compile_models`.

use std::path::PathBuf;

fn main() {
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let out_dir = PathBuf::from(std::env::var_os("OUT_DIR").expect("set by cargo"));
    let models = manifest.join("models");
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed={}", models.display());
    if let Err(error) = codegen::build::compile_models(&models, &out_dir) {
        eprintln!("{error}");
        std::process::exit(1);
    }
}
