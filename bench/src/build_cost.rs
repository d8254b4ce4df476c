//! The build cost of generated code: compiling one generated module, alone, as a library
//! crate with `rustc` at a given opt-level, timed (and its peak memory, where `/usr/bin/time`
//! can report it).
//!
//! This module owns finding the compiled crates the generated code refers to (`runtime` and
//! `faer`, asked of cargo) and running `rustc` on a temporary file; it must not know how the
//! code was generated or how the numbers are printed.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use anyhow::{Context as _, bail};

/// The compiled libraries a generated module is built against: the `--extern` arguments of
/// `rustc` and the folder holding their own dependencies.
#[derive(Clone, Debug)]
pub struct Externs {
    /// `libruntime-….rlib`.
    pub runtime: PathBuf,
    /// `libfaer-….rlib`, the one `runtime` was built against.
    pub faer: PathBuf,
    /// The folder of the compiled dependencies (`target/<profile>/deps`).
    pub deps: PathBuf,
}

impl Externs {
    /// Asks cargo for this crate's compiled dependencies: `cargo build -p bench --lib
    /// --message-format=json` in the workspace (with `--release` and the features given, so that
    /// it names the artifacts the calling program was built with and builds nothing new), and
    /// takes the `runtime` and `faer` libraries from its artifact messages.
    pub fn from_cargo(cargo: &Path, release: bool, features: &[&str]) -> anyhow::Result<Self> {
        let workspace = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
        let mut command = Command::new(cargo);
        command.current_dir(&workspace).args([
            "build",
            "-p",
            "bench",
            "--lib",
            "--message-format=json",
        ]);
        if release {
            command.arg("--release");
        }
        if !features.is_empty() {
            command.arg("--features").arg(features.join(","));
        }
        let output = command
            .output()
            .with_context(|| format!("running {}", cargo.display()))?;
        if !output.status.success() {
            bail!(
                "cargo build failed:\n{}",
                String::from_utf8_lossy(&output.stderr)
            );
        }
        let stdout = String::from_utf8_lossy(&output.stdout);
        let rlib = |name: &str| -> anyhow::Result<PathBuf> {
            stdout
                .lines()
                .filter_map(|line| serde_json::from_str::<serde_json::Value>(line).ok())
                .filter(|m| m["reason"] == "compiler-artifact" && m["target"]["name"] == name)
                .filter_map(|m| {
                    m["filenames"].as_array().and_then(|files| {
                        files
                            .iter()
                            .filter_map(serde_json::Value::as_str)
                            .find(|f| f.ends_with(".rlib"))
                            .map(PathBuf::from)
                    })
                })
                .next_back()
                .with_context(|| format!("cargo named no rlib of `{name}`"))
        };
        let runtime = rlib("runtime")?;
        let faer = rlib("faer")?;
        let deps = runtime
            .parent()
            .context("an rlib is inside a folder")?
            .to_path_buf();
        Ok(Self {
            runtime,
            faer,
            deps,
        })
    }
}

/// What one `rustc` run cost.
#[derive(Clone, Copy, Debug)]
pub struct Compiled {
    /// Wall-clock time.
    pub time: Duration,
    /// Peak resident memory in bytes, when `/usr/bin/time` reported it.
    pub peak_rss: Option<u64>,
}

/// The program that reports a child's peak memory (GNU time), where it exists.
const GNU_TIME: &str = "/usr/bin/time";

/// The marker in front of the peak memory in GNU time's output.
const RSS_MARK: &str = "lmc-peak-rss-kb ";

/// Compiles `code` (one generated module) as a library crate with `rustc -C
/// opt-level=<opt_level>`, edition 2024, no debug information and rustc's default codegen
/// units, in the folder `dir` (created if missing; the file and the library are left there).
///
/// Lints are capped, so that the time is the compilation's and the output is not flooded.
pub fn compile_module(
    rustc: &Path,
    code: &str,
    opt_level: u8,
    externs: &Externs,
    dir: &Path,
) -> anyhow::Result<Compiled> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let source = dir.join("generated.rs");
    std::fs::write(&source, code).with_context(|| format!("writing {}", source.display()))?;
    let measure_rss = Path::new(GNU_TIME).is_file();
    let mut command = if measure_rss {
        let mut c = Command::new(GNU_TIME);
        c.arg("-f").arg(format!("{RSS_MARK}%M")).arg(rustc);
        c
    } else {
        Command::new(rustc)
    };
    command
        .args(["--edition", "2024", "--crate-type", "lib"])
        .args(["--crate-name", "generated", "--cap-lints", "allow"])
        .arg("-C")
        .arg(format!("opt-level={opt_level}"))
        .arg("-L")
        .arg(format!("dependency={}", externs.deps.display()))
        .arg("--extern")
        .arg(format!("runtime={}", externs.runtime.display()))
        .arg("--extern")
        .arg(format!("faer={}", externs.faer.display()))
        .arg("--out-dir")
        .arg(dir)
        .arg(&source);
    let start = Instant::now();
    let output = command
        .output()
        .with_context(|| format!("running {}", rustc.display()))?;
    let time = start.elapsed();
    let stderr = String::from_utf8_lossy(&output.stderr);
    if !output.status.success() {
        bail!("rustc failed on {}:\n{stderr}", source.display());
    }
    let peak_rss = stderr
        .lines()
        .filter_map(|l| l.strip_prefix(RSS_MARK))
        .filter_map(|kb| kb.trim().parse::<u64>().ok())
        .next_back()
        .map(|kb| kb * 1024);
    Ok(Compiled { time, peak_rss })
}
