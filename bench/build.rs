//! Generates frms with more modes than `models` builds in (8 and up; `models/frms.lm` declares
//! `variants modes = 1 .. 6`) into `OUT_DIR/generated/`, with `codegen::build`, for the
//! generated-code columns of the report at every N (`src/generated.rs` includes them).
//!
//! N = 8 is always built, so that the tests check a generated model beyond the built-in ones;
//! the feature `large-modes` adds N = 16, 32 and 64 (about 1.6 MB of Rust), which the report
//! enables and the default build (`cargo test --workspace`, clippy) does not pay for.
//! The feature `chains` also generates the chain of n masses (`src/chain_source.rs`) at
//! n = 100, 400 and 1600 into `OUT_DIR/chains/`, for the compiled columns of the sparse
//! scaling benchmark (`src/bin/chain.rs`), only on request. The generator writes the
//! chain's repeated equations and Jacobian entries as loops, so the code grows with the
//! chain only through its dense rows (the supplied work and the energy outputs, sums over
//! every mass).
//! Set `LMC_CODEGEN_DUMP_DIR` to a folder to get a readable copy of every generated file.

use std::path::PathBuf;

#[path = "src/chain_source.rs"]
#[allow(unreachable_pub)]
mod chain_source;

/// The chain lengths compiled with the feature `chains`.
const CHAINS: [usize; 3] = [100, 400, 1600];

fn main() {
    let manifest = PathBuf::from(
        std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"),
    );
    let out_dir = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let frms = manifest.join("../models/frms.lm");
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed={}", frms.display());
    println!("cargo:rerun-if-env-changed=LMC_CODEGEN_DUMP_DIR");
    let modes: &[usize] = if std::env::var_os("CARGO_FEATURE_LARGE_MODES").is_some() {
        &[8, 16, 32, 64]
    } else {
        &[8]
    };
    let options = codegen::build::BuildOptions {
        dump_dir: std::env::var_os("LMC_CODEGEN_DUMP_DIR").map(PathBuf::from),
    };
    if let Err(error) =
        codegen::build::compile_model_at_modes(&frms, modes, &out_dir.join("generated"), &options)
    {
        eprintln!("{error}");
        std::process::exit(1);
    }
    println!("cargo:rerun-if-changed=src/chain_source.rs");
    let chains = out_dir.join("chains");
    if std::env::var_os("CARGO_FEATURE_CHAINS").is_some() {
        let sources = out_dir.join("chain_models");
        let written = std::fs::create_dir_all(&sources).and_then(|()| {
            CHAINS.iter().try_for_each(|&n| {
                std::fs::write(
                    sources.join(format!("chain_{n}.lm")),
                    chain_source::chain_source(n),
                )
            })
        });
        if let Err(error) = written {
            eprintln!("writing the chain models: {error}");
            std::process::exit(1);
        }
        if let Err(error) = codegen::build::compile_models_with(&sources, &chains, &options) {
            eprintln!("{error}");
            std::process::exit(1);
        }
    }
}
