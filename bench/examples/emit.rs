//! Writes the generated Rust of frms with N modes to stdout, for measuring its build time
//! (`cargo run --release -p bench --example emit -- 64 > frms_m64.rs`).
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
