//! Writes the generated Rust of frms with N modes to stdout, for reading it or compiling it by
//! hand (`cargo run --release -p bench --example emit -- 64 > frms_m64.rs`); the report's
//! "Build cost of the generated code" table times the same module with rustc itself
//! (`bench::build_cost`).
fn main() -> anyhow::Result<()> {
    let n: usize = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "64".into())
        .parse()?;
    let system = bench::measure::compile_frms(&bench::measure::frms_source(), n);
    let code = codegen::generate(
        &system,
        &codegen::GenerateOptions {
            source_path: "models/frms.lm".into(),
        },
    )?;
    print!("{code}");
    Ok(())
}
