//! Test models shared by the integration tests of `models`: a hand-written first-order lag
//! with an exact step response, and the shipped frms model file (which the tests run through
//! `models::interpreted::InterpretedModel`, the one adapter from a `System` to the solver).
//!
//! This module must not be used by the library: it is test scaffolding.

#![allow(dead_code, unreachable_pub)]

use std::path::PathBuf;
use std::sync::LazyLock;

use runtime::{DaeModel, ModelInfo};

/// A first-order lag driven by a unit step, and the integral of its output:
/// τ·y₀′ + y₀ − K = 0 and y₁′ − y₀ = 0 from rest, so that
/// y₀(t) = K(1 − e^{−t/τ}) and y₁(t) = K(t − τ(1 − e^{−t/τ})).
/// Outputs: `twice` = 2·y₀ and `gap` = K − y₀. The parameter `fail` makes every residual NaN
/// when it exceeds ½, so that a test can make a case fail on purpose.
pub struct Lag {
    pub tau: f64,
    pub gain: f64,
    pub fail: f64,
}

impl Default for Lag {
    fn default() -> Self {
        Lag {
            tau: 0.1,
            gain: 2.0,
            fail: 0.0,
        }
    }
}

impl Lag {
    /// The exact states at time t.
    pub fn exact(&self, t: f64) -> [f64; 2] {
        let decay = (-t / self.tau).exp();
        [
            self.gain * (1.0 - decay),
            self.gain * (t - self.tau * (1.0 - decay)),
        ]
    }
}

impl DaeModel for Lag {
    fn info(&self) -> &ModelInfo {
        static INFO: LazyLock<ModelInfo> = LazyLock::new(|| {
            let defaults = Lag::default();
            ModelInfo::new("lag", 2)
                .with_state_names(&["y", "integral"])
                .with_equation_names(&["lag equation", "integrator"])
                .with_parameters(&[
                    ("tau", defaults.tau),
                    ("K", defaults.gain),
                    ("fail", defaults.fail),
                ])
                .with_outputs(&["twice", "gap"])
        });
        &INFO
    }
    fn param(&self, param_idx: usize) -> f64 {
        [self.tau, self.gain, self.fail][param_idx]
    }
    fn set_param(&mut self, param_idx: usize, value: f64) {
        match param_idx {
            0 => self.tau = value,
            1 => self.gain = value,
            _ => self.fail = value,
        }
    }
    fn residual(&self, _t: f64, y: &[f64], yp: &[f64], out: &mut [f64]) {
        out[0] = self.tau * yp[0] + y[0] - self.gain;
        out[1] = yp[1] - y[0];
        if self.fail > 0.5 {
            out.fill(f64::NAN);
        }
    }
    fn outputs(&self, _t: f64, y: &[f64], _yp: &[f64], out: &mut [f64]) {
        out[0] = 2.0 * y[0];
        out[1] = self.gain - y[0];
    }
}

/// The shipped frms model file.
pub fn frms_source() -> String {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("frms.lm");
    std::fs::read_to_string(&path).expect("models/frms.lm is part of the repository")
}

/// A fresh empty directory under the target directory's temporary area, removed on drop.
pub struct TestDir(pub PathBuf);

impl TestDir {
    pub fn new(name: &str) -> TestDir {
        let dir = std::env::temp_dir().join(format!("lmc-test-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("a temporary directory");
        TestDir(dir)
    }
    pub fn path(&self) -> &std::path::Path {
        &self.0
    }
}

/// The names of a directory's entries (hidden ones included), sorted.
pub fn entries(dir: &std::path::Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("the directory exists")
        .map(|e| {
            e.expect("an entry")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    names.sort();
    names
}

impl Drop for TestDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs the `lmc` binary in the crate's directory: (success, stdout, stderr).
pub fn lmc(args: &[&str]) -> (bool, String, String) {
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_lmc"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("lmc runs");
    (
        output.status.success(),
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

/// Runs `lmc` and parses its standard output as JSON.
pub fn lmc_json(args: &[&str]) -> serde_json::Value {
    let (ok, stdout, stderr) = lmc(args);
    assert!(ok, "lmc {args:?} failed: {stderr}");
    serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("lmc {args:?}: {e}\n{stdout}"))
}

/// Runs `lmc` expecting it to fail; returns its standard error.
pub fn lmc_error(args: &[&str]) -> String {
    let (ok, stdout, stderr) = lmc(args);
    assert!(!ok, "lmc {args:?} should fail; printed {stdout}");
    assert!(stderr.starts_with("error: "), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    stderr
}

pub fn matrix(value: &serde_json::Value) -> Vec<Vec<f64>> {
    value
        .as_array()
        .expect("rows")
        .iter()
        .map(|row| {
            row.as_array()
                .expect("a row")
                .iter()
                .map(|x| x.as_f64().expect("a number"))
                .collect()
        })
        .collect()
}
