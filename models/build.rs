//! Compiles the model files `models/*.lm` into Rust (`OUT_DIR/<model>.rs`) and a registry
//! (`OUT_DIR/registry.rs`) with `codegen::build`; all logic lives there, tested.
//!
//! Set `LMC_CODEGEN_DUMP_DIR` to a folder to get a readable copy of every generated file.
//! A model error fails the build with the rendered diagnostic.

use std::path::PathBuf;

fn main() {
    let manifest = PathBuf::from(
        std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"),
    );
    let out_dir = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=LMC_CODEGEN_DUMP_DIR");
    // The folder itself, so that a new model file is picked up.
    println!("cargo:rerun-if-changed={}", manifest.display());
    match codegen::build::model_files(&manifest) {
        Ok(files) => {
            for file in files {
                println!("cargo:rerun-if-changed={}", file.display());
            }
        }
        Err(error) => fail(&error),
    }
    let options = codegen::build::BuildOptions {
        dump_dir: std::env::var_os("LMC_CODEGEN_DUMP_DIR").map(PathBuf::from),
    };
    if let Err(error) = codegen::build::compile_models_with(&manifest, &out_dir, &options) {
        fail(&error);
    }
}

fn fail(error: &codegen::build::BuildError) -> ! {
    eprintln!("{error}");
    std::process::exit(1);
}
