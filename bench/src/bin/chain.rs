//! The sparse scaling benchmark: the chain of n masses (`bench::chain`) for n = 100 … 6,400,
//! interpreted (the path of `lmc simulate FILE.lm`) and, with the feature `chains`, compiled
//! (n = 100, 400, 1600), each run in its own child process so that
//! its peak resident memory is its own, and the build cost of the generated code (rustc on
//! the module of n = 100 … 6,400 alone). Writes the section "Sparse chains" of BENCHMARKS.md
//! (replacing it, or appending it before the "Reading" section), or with `--print` only
//! prints it.
//!
//! ```text
//! cargo run --release -p bench --features chains --bin chain   # all n, writes BENCHMARKS.md
//! cargo run --release -p bench --bin chain -- --one 400 interpreted   # one run, one JSON line
//! cargo run --release -p bench --bin chain -- --code 10   # the generated Rust of one n
//! ```

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::Command;

use anyhow::{Context, bail};
use bench::build_cost::{Externs, compile_module};
use bench::chain;
use models::interpreted::InterpretedModel;
use runtime::DaeModel;

/// The chain lengths measured.
const SIZES: [usize; 7] = [100, 200, 400, 800, 1600, 3200, 6400];

/// The heading of the section this program owns in BENCHMARKS.md.
const HEADING: &str = "## Sparse chains";

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let [flag, n, kind] = args.as_slice()
        && flag == "--one"
    {
        let n: usize = n.parse().context("--one N KIND")?;
        println!("{}", one(n, kind == "compiled")?);
        return Ok(());
    }
    if let [flag, n] = args.as_slice()
        && flag == "--code"
    {
        // The generated Rust of the chain, for a look at its size and shape.
        let n: usize = n.parse().context("--code N")?;
        let (system, _) = chain::derive(n);
        let options = codegen::GenerateOptions {
            source_path: format!("chain of {n} masses (bench::chain)"),
        };
        print!("{}", codegen::generate(&system, &options)?);
        return Ok(());
    }
    let print_only = args.iter().any(|a| a == "--print");
    let me = std::env::current_exe()?;
    let mut rows = Vec::new();
    for kind in ["interpreted", "compiled"] {
        for n in SIZES {
            if kind == "compiled" && chain::compiled_chain(n).is_none() {
                continue;
            }
            eprintln!("[chain] {kind}, n = {n}");
            let output = Command::new(&me)
                .args(["--one", &n.to_string(), kind])
                .output()?;
            if !output.status.success() {
                bail!(
                    "{kind}, n = {n} failed: {}",
                    String::from_utf8_lossy(&output.stderr)
                );
            }
            let line: serde_json::Value = serde_json::from_slice(&output.stdout)?;
            rows.push(line);
        }
    }
    let mut section = table(&rows)?;
    build_cost(&mut section)?;
    bench::sections::publish(HEADING, &section, print_only)
}

/// Derives, builds and integrates the chain of `n` masses, interpreted or compiled: one JSON
/// object.
fn one(n: usize, compiled: bool) -> anyhow::Result<serde_json::Value> {
    let (model, derive, prepare): (Box<dyn DaeModel>, f64, f64) = if compiled {
        let started = std::time::Instant::now();
        let model = chain::compiled_chain(n).context("not built: --features chains")?;
        (model, f64::NAN, started.elapsed().as_secs_f64())
    } else {
        let (system, derive) = chain::derive(n);
        let started = std::time::Instant::now();
        let model = InterpretedModel::new(&system);
        (
            Box::new(model),
            derive.as_secs_f64(),
            started.elapsed().as_secs_f64(),
        )
    };
    let nnz = model.jacobian().map_or(0, |j| j.pattern().nnz());
    let run = chain::run(model.as_ref(), 1.0);
    let stats = &run.stats;
    Ok(serde_json::json!({
        "n": n,
        "kind": if compiled { "compiled" } else { "interpreted" },
        "states": model.info().n_states(),
        "nnz": nnz,
        "derive_s": derive,
        "prepare_s": prepare,
        "setup_s": run.setup.as_secs_f64(),
        "solve_s": run.stepping.as_secs_f64(),
        "steps": stats.steps,
        "residual_evals": stats.residual_evals,
        "jacobian_evals": stats.jacobian_evals,
        "lu": stats.lu_factorizations,
        "sparse": run.sparse,
        "peak_rss_bytes": chain::peak_resident_bytes(),
    }))
}

/// The section's markdown from the children's measurements.
fn table(rows: &[serde_json::Value]) -> anyhow::Result<String> {
    let mut md = String::new();
    writeln!(
        md,
        "{HEADING}\n\n\
         A chain of n masses joined by springs and dampers (`bench::chain`: m = 1 kg, k = 1e4 N/m, \
         c = 0.5 N·s/m, fixed at one end, driven by F₀ sin ωt at the other), written in the model \
         language, over [0, 1] s at rtol 1e-6, atol 1e-8, the automatic linear solver: 2n \
         states plus the energy audit's supplied work, a block-tridiagonal iteration matrix with \
         the work's dense row (kept out of the factors by the block triangular form). \
         \"interpreted\" is the path of `lmc simulate FILE.lm` (`codegen::interpret`), \
         \"compiled\" the generated Rust (feature `chains` of `bench`, n = 100, 400 and 1600; \
         its build cost is the second table). One \
         process per run, so \"peak RSS\" is that run's own (parse, derive, prepare and solve). \
         \"derive\" is text to equations (`model_dsl::compile`), \"prepare\" the interpreter's \
         symbolic Jacobians and tapes, \"setup\" the solver's (sparse analysis, consistent \
         initial values), \"time/step\" the stepping alone, \"×(n/4)\" it over the same model's at a quarter of \
         n (4 for a cost linear in n). Regenerate with \
         `cargo run --release -p bench --features chains --bin chain`.\n\n\
         | model | n | states | nnz(G) | derive | prepare | setup | solve | steps | nre | nje | LU | time/step | ×(n/4) | peak RSS |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|"
    )?;
    let mut per_step = std::collections::BTreeMap::new();
    for row in rows {
        let get = |key: &str| row[key].as_f64().unwrap_or(f64::NAN);
        let seconds = |key: &str| {
            let v = get(key);
            if v.is_nan() {
                "–".to_string()
            } else {
                format!("{v:.3} s")
            }
        };
        let n = row["n"].as_u64().unwrap_or(0);
        let kind = row["kind"].as_str().unwrap_or("?").to_string();
        let step = get("solve_s") / get("steps");
        per_step.insert((kind.clone(), n), step);
        let ratio = per_step
            .get(&(kind.clone(), n / 4))
            .map_or_else(|| "–".to_string(), |q| format!("{:.2}", step / q));
        writeln!(
            md,
            "| {kind} | {n} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.1} µs | {ratio} | {:.0} MB |",
            row["states"],
            row["nnz"],
            seconds("derive_s"),
            seconds("prepare_s"),
            seconds("setup_s"),
            seconds("solve_s"),
            row["steps"],
            row["residual_evals"],
            row["jacobian_evals"],
            if row["sparse"].as_bool() == Some(true) {
                "sparse"
            } else {
                "dense"
            },
            step * 1e6,
            get("peak_rss_bytes") / 1e6,
        )?;
    }
    Ok(md)
}

/// The chain lengths whose generated module is compiled alone for the build-cost table.
const BUILT: [usize; 4] = [100, 400, 1600, 6400];

/// The build cost of the generated chains: `rustc -C opt-level=3` on the module alone
/// (`bench::build_cost`), once per n, with its size.
fn build_cost(md: &mut String) -> anyhow::Result<()> {
    let cargo = std::env::var_os("CARGO").map_or_else(|| PathBuf::from("cargo"), PathBuf::from);
    let rustc = std::env::var_os("RUSTC").map_or_else(|| PathBuf::from("rustc"), PathBuf::from);
    let features: &[&str] = if cfg!(feature = "chains") {
        &["chains"]
    } else {
        &[]
    };
    let externs = Externs::from_cargo(&cargo, !cfg!(debug_assertions), features)?;
    writeln!(
        md,
        "\nThe build cost of the generated chain: its module (`codegen::generate`) compiled alone \
         as a library crate, `rustc --edition 2024 --crate-type lib -C opt-level=3` against the \
         compiled `runtime` and `faer` (`bench::build_cost`), one run each, with the peak \
         resident memory of rustc. The repeated equations and Jacobian entries are loops \
         (`codegen::reroll`); what grows with n are the dense rows (the supplied work, the \
         energy outputs: sums over every mass). Before the loops, the module of n = 400 took \
         89 s and that of n = 1600 (8 MB) did not compile within 35 minutes.\n\n\
         | n | lines | bytes | loops | rustc -O | ×(n/4) | rustc peak RSS |\n\
         |---:|---:|---:|---:|---:|---:|---:|"
    )?;
    let dir = std::env::temp_dir().join(format!("lmc-chain-build-{}", std::process::id()));
    let mut times = std::collections::BTreeMap::new();
    for n in BUILT {
        eprintln!("[chain] build cost, n = {n}");
        let (system, _) = chain::derive(n);
        let options = codegen::GenerateOptions {
            source_path: format!("chain of {n} masses (bench::chain)"),
        };
        let code = codegen::generate(&system, &options)?;
        let compiled = compile_module(&rustc, &code, 3, &externs, &dir)?;
        let seconds = compiled.time.as_secs_f64();
        times.insert(n, seconds);
        let ratio = times
            .get(&(n / 4))
            .map_or_else(|| "–".to_string(), |q| format!("{:.2}", seconds / q));
        let loops = code
            .lines()
            .filter(|l| l.trim_start().starts_with("for "))
            .count();
        writeln!(
            md,
            "| {n} | {} | {} | {loops} | {seconds:.1} s | {ratio} | {} |",
            code.lines().count(),
            code.len(),
            compiled
                .peak_rss
                .map_or_else(|| "–".to_string(), |b| format!("{:.0} MB", b as f64 / 1e6)),
        )?;
    }
    std::fs::remove_dir_all(&dir).ok();
    Ok(())
}
