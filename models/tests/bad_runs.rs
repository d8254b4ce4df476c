//! The catalogue of bad command lines and failing runs: each gets one clear message on stderr
//! and a non-zero exit status, never a panic or a backtrace. The messages are snapshotted.

use std::process::Command;

fn lmc(args: &[&str]) -> (bool, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_lmc"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("RUST_BACKTRACE", "1")
        .output()
        .expect("lmc runs");
    (
        output.status.success(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

/// Replaces the last step size of a failure message (`step size … too small`, `h = … (order`)
/// by `<h>`: it is ~1e-105, and its digits move with every rounding change in the solver
/// (`failing_simulation.rs` checks the time of the failure against the analytic escape time
/// instead).
fn redact_step_size(text: &str) -> String {
    for (head, tail) in [("step size ", " too small"), (", h = ", " (order")] {
        if let Some(start) = text.find(head) {
            let from = start + head.len();
            if let Some(len) = text[from..].find(tail) {
                return format!("{}<h>{}", &text[..from], &text[from + len..]);
            }
        }
    }
    text.to_string()
}

#[test]
fn bad_command_lines_and_failing_runs() {
    let cases: &[(&str, &[&str])] = &[
        ("unknown_model", &["simulate", "frmz"]),
        (
            "unknown_parameter",
            &["simulate", "frms", "--set", "bogus=1"],
        ),
        ("malformed_set", &["simulate", "frms", "--set", "f=fast"]),
        (
            "non_finite_parameter",
            &["simulate", "frms", "--set", "f=inf"],
        ),
        ("negative_rtol", &["simulate", "frms", "--rtol", "-1e-6"]),
        ("zero_end_time", &["simulate", "frms", "--t-end", "0"]),
        (
            "order_out_of_range",
            &["simulate", "frms", "--max-order", "6"],
        ),
        (
            "tolerance_fraction_above_one",
            &["simulate", "frms", "--tolerance-fraction", "2"],
        ),
        ("unknown_variant", &["simulate", "frms", "--modes", "9"]),
        (
            "plot_not_svg",
            &[
                "simulate",
                "rlc",
                "--out",
                "../target/bad_runs/rlc.csv",
                "--plot",
                "../target/bad_runs/rlc.png",
            ],
        ),
        ("bad_vary", &["sweep", "frms", "--vary", "f=20:50"]),
        ("missing_file", &["check", "tests/data/bad/no_such_file.lm"]),
        (
            "solver_failure",
            &[
                "simulate",
                "tests/data/bad/blow_up.lm",
                "--t-end",
                "2",
                "--out",
                "../target/bad_runs/blow_up.csv",
            ],
        ),
    ];
    let mut report = String::new();
    for (name, args) in cases {
        let (ok, stderr) = lmc(args);
        assert!(!ok, "{name}: `lmc {}` must fail", args.join(" "));
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
        assert!(!stderr.contains("stack backtrace"), "{name}: {stderr}");
        let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error")).collect();
        assert_eq!(errors.len(), 1, "{name}: one error line, got {stderr}");
        let stderr = redact_step_size(&stderr);
        report.push_str(&format!("## {name}: lmc {}\n{stderr}\n", args.join(" ")));
    }
    insta::assert_snapshot!(report);
}
