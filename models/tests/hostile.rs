//! The hostile-input and fault catalogue of `lmc`'s file handling and command line (issue 18):
//! outputs that are devices, FIFOs, links or inputs; sweeps that run at once, are killed, or
//! find a journal of another model; a closed or full standard output; runs that fail or give
//! values that are not numbers; limits and tolerances out of range. Every test runs the real
//! binary; `docs/reliability.md` lists which guarantee each one checks.

mod harness;

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use harness::{TestDir, entries};

fn lmc() -> Command {
    Command::new(env!("CARGO_BIN_EXE_lmc"))
}

/// Runs `lmc args` (in `dir` when given) and returns its output.
fn run(dir: Option<&Path>, args: &[&str]) -> Output {
    let mut command = lmc();
    command.args(args);
    if let Some(dir) = dir {
        command.current_dir(dir);
    }
    command.output().expect("lmc runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// A short run of the compiled RLC circuit: 21 samples.
const SHORT: [&str; 5] = ["simulate", "rlc", "--t-end", "0.002", "--every=1e-4"];

fn short_with(extra: &[&str]) -> Vec<String> {
    SHORT.iter().chain(extra).map(|s| s.to_string()).collect()
}

fn run_short(dir: &Path, extra: &[&str]) -> Output {
    let args = short_with(extra);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    run(Some(dir), &args)
}

fn assert_fails_with(output: &Output, needle: &str) {
    let stderr = text(&output.stderr);
    assert!(!output.status.success(), "should fail; stderr:\n{stderr}");
    assert!(stderr.contains(needle), "expected `{needle}` in:\n{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

/// Makes a FIFO (named pipe) at `path`.
#[cfg(unix)]
fn mkfifo(path: &Path) {
    let status = Command::new("mkfifo")
        .arg(path)
        .status()
        .expect("mkfifo runs");
    assert!(status.success(), "mkfifo {}", path.display());
}

// Finding 2: devices, FIFOs, links and directories as `--out`.

#[cfg(unix)]
#[test]
fn a_device_is_written_through_and_never_replaced() {
    use std::os::unix::fs::FileTypeExt;
    let dir = TestDir::new("hostile-device");
    let output = run_short(dir.path(), &["--out", "/dev/null"]);
    assert!(output.status.success(), "{}", text(&output.stderr));
    let meta = std::fs::metadata("/dev/null").expect("/dev/null");
    assert!(
        meta.file_type().is_char_device(),
        "/dev/null is still a device"
    );
    // No JSON "beside" a device, and no temporary in /dev.
    assert!(!Path::new("/dev/null.json").exists());
    assert!(
        !entries(Path::new("/dev"))
            .iter()
            .any(|n| n.starts_with(".null.tmp-")),
        "no temporary in /dev"
    );
    // /dev/full reports its disk-full error, with the OS error once.
    let output = run_short(dir.path(), &["--out", "/dev/full"]);
    assert_fails_with(&output, "cannot write `/dev/full`: No space left on device");
    assert_eq!(
        text(&output.stderr).matches("No space left").count(),
        1,
        "the OS error is said once"
    );
}

#[cfg(unix)]
#[test]
fn a_fifo_receives_the_csv_and_stays_a_fifo() {
    use std::os::unix::fs::FileTypeExt;
    let dir = TestDir::new("hostile-fifo");
    let fifo = dir.path().join("pipe.csv");
    mkfifo(&fifo);
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).expect("the FIFO reads"))
    };
    let output = run_short(dir.path(), &["--out", fifo.to_str().expect("utf-8")]);
    assert!(output.status.success(), "{}", text(&output.stderr));
    let received = reader.join().expect("the reader ends");
    assert!(received.starts_with("t,q,der(q)"), "{received}");
    assert_eq!(received.lines().count(), 22, "header and 21 samples");
    let meta = std::fs::symlink_metadata(&fifo).expect("the FIFO");
    assert!(meta.file_type().is_fifo(), "still a FIFO");
    assert_eq!(entries(dir.path()), ["pipe.csv"], "no JSON beside a FIFO");
}

#[cfg(unix)]
#[test]
fn a_link_is_followed_a_dangling_link_and_a_directory_are_refused() {
    let dir = TestDir::new("hostile-links");
    let real = dir.path().join("real.csv");
    std::fs::write(&real, "old\n").expect("seed");
    let link = dir.path().join("link.csv");
    std::os::unix::fs::symlink(&real, &link).expect("symlink");
    let output = run_short(dir.path(), &["--out", "link.csv"]);
    assert!(output.status.success(), "{}", text(&output.stderr));
    // The link stays a link; the file it names holds the result.
    let meta = std::fs::symlink_metadata(&link).expect("the link");
    assert!(meta.file_type().is_symlink());
    let csv = std::fs::read_to_string(&real).expect("the real file");
    assert!(csv.starts_with("t,q,"), "{csv}");

    let dangling = dir.path().join("dangling.csv");
    std::os::unix::fs::symlink(dir.path().join("nowhere.csv"), &dangling).expect("symlink");
    let output = run_short(dir.path(), &["--out", "dangling.csv"]);
    assert_fails_with(
        &output,
        "it is a symbolic link to a file that does not exist",
    );
    assert!(!dir.path().join("nowhere.csv").exists());

    std::fs::create_dir(dir.path().join("sub")).expect("mkdir");
    let output = run_short(dir.path(), &["--out", "sub"]);
    assert_fails_with(&output, "cannot write `sub`: it is a directory");
}

// Finding 5: outputs that collide with each other or with the model file.

#[test]
fn colliding_outputs_and_inputs_are_refused_before_running() {
    let dir = TestDir::new("hostile-collisions");
    let model = dir.path().join("rlc.lm");
    let source = include_str!("../rlc.lm");
    std::fs::write(&model, source).expect("copy the model");
    let cases: [(&[&str], &str); 4] = [
        (
            &["simulate", "rlc", "--out", "res.json"],
            "--out `res.json` and the JSON beside --out `res.json` are the same file",
        ),
        (
            &["simulate", "rlc.lm", "--out", "rlc.lm"],
            "--out `rlc.lm` and the model file `rlc.lm` are the same file; writing it would destroy an input",
        ),
        (
            &["simulate", "rlc.lm", "--plot", "./rlc.lm"],
            "--plot `./rlc.lm` and the model file `rlc.lm` are the same file",
        ),
        (
            &["simulate", "rlc", "--plot", "r.csv", "--out", "r.csv"],
            "--out `r.csv` and --plot `r.csv` are the same file",
        ),
    ];
    for (args, expected) in cases {
        let output = run(Some(dir.path()), args);
        assert_fails_with(&output, expected);
        // Refused before the run: no summary, and nothing written.
        assert_eq!(text(&output.stdout), "", "{args:?}");
        assert_eq!(entries(dir.path()), ["rlc.lm"], "{args:?}");
    }
    assert_eq!(std::fs::read_to_string(&model).expect("read"), source);
    let output = run(
        Some(dir.path()),
        &["sweep", "rlc.lm", "--vary", "R=1,2", "--out", "rlc.lm"],
    );
    assert_fails_with(&output, "the model file `rlc.lm` are the same file");
    assert_eq!(std::fs::read_to_string(&model).expect("read"), source);
}

#[test]
fn an_unwritable_output_fails_before_the_run() {
    let dir = TestDir::new("hostile-unwritable");
    std::fs::write(dir.path().join("file"), "a regular file").expect("seed");
    // A directory that cannot be made (its parent is a file): refused before a long run.
    let output = run(
        Some(dir.path()),
        &["simulate", "frms", "--t-end", "100", "--out", "file/x.csv"],
    );
    assert_fails_with(&output, "cannot write `file/x.csv`: Not a directory");
    assert_eq!(text(&output.stdout), "");
}

// Finding 7 and 11: a failed run keeps its computed part apart and removes the earlier result.

/// A model whose force is undefined after t = 0.5 (a square root of 1 − t/t0).
const UNDEFINED_LATER: &str = "model undefined_later \"a force that is not defined after t0\"
param m = 1 [kg] \"mass\"
param k = 1 [N/m] \"stiffness\"
param F0 = 1 [N] \"force\"
param t0 = 0.5 [s] \"time\"
coord x [m] = 0 \"position\"
kinetic = m*der(x)^2/2
potential = k*x^2/2
force x = F0*sqrt(1 - t/t0)
output pos = x
";

#[test]
fn a_failed_run_writes_its_part_apart_and_removes_an_earlier_result() {
    let dir = TestDir::new("hostile-failed-run");
    std::fs::write(dir.path().join("m.lm"), UNDEFINED_LATER).expect("model");
    std::fs::write(dir.path().join("m.csv"), "t,x\n0,0\n").expect("an earlier result");
    std::fs::write(dir.path().join("m.json"), "{}").expect("an earlier result");
    let output = run(
        Some(dir.path()),
        &[
            "simulate", "m.lm", "--t-end", "1", "--every", "0.01", "--out", "m.csv",
        ],
    );
    assert_fails_with(&output, "is not finite at t = 0.5000000000000019");
    let stderr = text(&output.stderr);
    assert!(
        stderr.contains("the 50 samples computed up to t = 0.49 are in `m.partial.csv`")
            && stderr
                .contains("the earlier results `m.csv` and `m.json` (of another run) were removed"),
        "{stderr}"
    );
    assert_eq!(
        entries(dir.path()),
        ["m.lm", "m.partial.csv", "m.partial.json"]
    );
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("m.partial.json")).expect("read"),
    )
    .expect("JSON");
    assert_eq!(json["complete"], false);
    assert!(
        json["error"]
            .as_str()
            .expect("an error")
            .contains("not finite"),
        "{json}"
    );
    let partial = std::fs::read_to_string(dir.path().join("m.partial.csv")).expect("read");
    assert_eq!(partial.lines().count(), 51, "header and 50 samples");

    // A complete run at the same path removes the partial files of the failed one.
    let output = run(
        Some(dir.path()),
        &[
            "simulate", "m.lm", "--t-end", "0.4", "--every", "0.01", "--out", "m.csv",
        ],
    );
    assert!(output.status.success(), "{}", text(&output.stderr));
    assert_eq!(entries(dir.path()), ["m.csv", "m.json", "m.lm"]);
}

#[test]
fn the_step_limit_can_be_raised_and_its_failure_says_how() {
    let dir = TestDir::new("hostile-max-steps");
    let output = run_short(dir.path(), &["--max-steps", "5", "--out", "r.csv"]);
    assert_fails_with(&output, "maximum number of steps (5) reached");
    assert!(
        text(&output.stderr).contains("hint: raise the limit with --max-steps N"),
        "{}",
        text(&output.stderr)
    );
    assert!(dir.path().join("r.partial.csv").is_file());
    let output = run_short(dir.path(), &["--max-steps", "2000000", "--out", "r.csv"]);
    assert!(output.status.success(), "{}", text(&output.stderr));
    let json = std::fs::read_to_string(dir.path().join("r.json")).expect("read");
    assert!(json.contains("\"complete\": true"), "{json}");
}

// Finding 10: values that would make results silently wrong.

#[test]
fn tolerances_and_overrides_out_of_range_are_refused_or_warned() {
    let dir = TestDir::new("hostile-values");
    assert_fails_with(
        &run_short(dir.path(), &["--rtol", "10"]),
        "invalid rtol: 10.0 (must lie in [1e-14, 0.1]",
    );
    assert_fails_with(&run_short(dir.path(), &["--rtol", "1e-17"]), "invalid rtol");
    assert_fails_with(
        &run_short(dir.path(), &["--set", "R=20", "--set", "R=30"]),
        "parameter `R` is set twice (20 and 30); give it once",
    );
    // A tolerance above every value of a state: the run completes, but says so, on the
    // terminal and in the JSON.
    let output = run_short(dir.path(), &["--atol", "1e300", "--out", "a.csv"]);
    assert!(output.status.success(), "{}", text(&output.stderr));
    let stdout = text(&output.stdout);
    assert!(
        stdout.contains(
            "warning: the absolute tolerance of `q` (1e300) is not below the largest |q| reached"
        ),
        "{stdout}"
    );
    let json = std::fs::read_to_string(dir.path().join("a.json")).expect("read");
    assert!(json.contains("its error was not controlled"), "{json}");
    // Many such states (a chain of 40 masses barely moving in a millisecond): one warning
    // with the count, not one line per state.
    let source = "model many \"forty masses\"
let N = 40
param m = 1 [kg]
param k = 100 [N/m]
param F = 1e-9 [N]
coord x[1 .. N] [m] = 0
kinetic = sum(i in 1 .. N, m/2*der(x[i])^2)
potential = k/2*x[1]^2 + sum(i in 1 .. N-1, k/2*(x[i+1] - x[i])^2)
force x[N] = F
";
    let file = dir.path().join("many.lm");
    std::fs::write(&file, source).expect("write");
    let output = lmc()
        .current_dir(dir.path())
        .args([
            "simulate", "many.lm", "--t-end", "0.001", "--atol", "1e-3", "--out", "m.csv",
        ])
        .output()
        .expect("runs");
    assert!(output.status.success(), "{}", text(&output.stderr));
    let stdout = text(&output.stdout);
    let warnings: Vec<&str> = stdout
        .lines()
        .filter(|l| l.starts_with("warning:"))
        .collect();
    assert_eq!(warnings.len(), 1, "{stdout}");
    assert!(
        warnings[0].contains(" states is not below the largest magnitude each reached (`"),
        "{}",
        warnings[0]
    );
}

#[test]
fn an_output_that_is_not_a_number_fails_the_run_at_its_time() {
    let dir = TestDir::new("hostile-nan-output");
    let source = "model nan_output \"an output that is not defined once x < 0\"
param m = 1 [kg] \"mass\"
param k = 1 [N/m] \"stiffness\"
param x0 = 1 [m] \"length scale\"
coord x [m] = 1 \"position\"
kinetic = m*der(x)^2/2
potential = k*x^2/2
output root = sqrt(x/x0)
";
    std::fs::write(dir.path().join("n.lm"), source).expect("model");
    let output = run(
        Some(dir.path()),
        &[
            "simulate", "n.lm", "--t-end", "3", "--every", "0.01", "--out", "n.csv",
        ],
    );
    // x = cos t turns negative after π/2.
    assert_fails_with(&output, "output `root` of `nan_output` is NaN at t = 1.58");
    let partial = std::fs::read_to_string(dir.path().join("n.partial.csv")).expect("read");
    assert!(!partial.contains("NaN"), "only finite samples are kept");
    assert_eq!(partial.lines().count(), 1 + 158);
}

#[test]
fn a_sweep_whose_cases_fail_exits_with_failure_after_writing_its_table() {
    let dir = TestDir::new("hostile-sweep-fails");
    let output = run(
        Some(dir.path()),
        &[
            "sweep",
            "rlc",
            "--vary",
            "R=10,20",
            "--max-steps",
            "3",
            "--t-end",
            "0.01",
            "--out",
            "s.csv",
        ],
    );
    assert_fails_with(
        &output,
        "2 of 2 cases failed (their rows in `s.csv` say why)",
    );
    let table = std::fs::read_to_string(dir.path().join("s.csv")).expect("the table");
    assert_eq!(table.matches(",failed,").count(), 2, "{table}");
}

#[test]
fn a_set_overridden_by_a_vary_is_warned_and_grid_values_are_tidy_decimals() {
    let dir = TestDir::new("hostile-vary-set");
    let output = run(
        Some(dir.path()),
        &[
            "sweep",
            "rlc",
            "--vary",
            "R=0.1:0.3:3",
            "--set",
            "R=5",
            "--t-end",
            "0.001",
            "--out",
            "s.csv",
        ],
    );
    assert!(output.status.success(), "{}", text(&output.stderr));
    assert!(
        text(&output.stderr).contains("warning: --set R=5 is overridden by --vary R"),
        "{}",
        text(&output.stderr)
    );
    let table = std::fs::read_to_string(dir.path().join("s.csv")).expect("the table");
    let values: Vec<&str> = table
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).expect("the R column"))
        .collect();
    assert_eq!(values, ["0.1", "0.2", "0.3"], "{table}");
}

#[test]
fn sample_times_are_the_decimals_of_the_grid() {
    let dir = TestDir::new("hostile-times");
    let output = run(
        Some(dir.path()),
        &[
            "simulate", "rlc", "--t-end", "0.01", "--every", "1e-4", "--out", "r.csv",
        ],
    );
    assert!(output.status.success(), "{}", text(&output.stderr));
    let csv = std::fs::read_to_string(dir.path().join("r.csv")).expect("read");
    let times: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().expect("t"))
        .collect();
    assert_eq!(times.len(), 101);
    for (k, t) in times.iter().enumerate() {
        // Every time prints as the short decimal k/10⁴ (0.0055, not 0.0055000000000000005).
        let expected = format!("{}", k as f64 / 1e4);
        assert_eq!(*t, if k == 0 { "0.0" } else { &expected }, "sample {k}");
    }
}

// Finding 8: a closed or full standard output.

#[cfg(unix)]
#[test]
fn a_closed_standard_output_ends_quietly_and_a_full_one_is_an_error() {
    let dir = TestDir::new("hostile-stdout");
    let commands: [&[&str]; 4] = [
        &["list"],
        &["equations", "rlc"],
        &["states", "frms"],
        &["residual", "rlc", "--y", "0,0,0", "--yp", "0,0,0"],
    ];
    for args in commands {
        // A pipe whose reader is gone before lmc writes: every write fails with EPIPE.
        let (reader, writer) = std::io::pipe().expect("a pipe");
        drop(reader);
        let output = lmc()
            .args(args)
            .stdout(writer)
            .stderr(Stdio::piped())
            .output()
            .expect("lmc runs");
        assert_eq!(
            output.status.code(),
            Some(0),
            "{args:?}: {}",
            text(&output.stderr)
        );
        assert_eq!(text(&output.stderr), "", "{args:?}: quiet");

        let full = std::fs::File::create("/dev/full").expect("/dev/full");
        let output = lmc()
            .args(args)
            .stdout(full)
            .stderr(Stdio::piped())
            .output()
            .expect("lmc runs");
        assert_eq!(output.status.code(), Some(1), "{args:?}");
        assert_eq!(
            text(&output.stderr),
            "error: cannot write to standard output: No space left on device (os error 28)\n",
            "{args:?}"
        );
    }
    // With a closed standard output, every file is still written.
    let (reader, writer) = std::io::pipe().expect("a pipe");
    drop(reader);
    let args = short_with(&["--out", "r.csv", "--plot", "r.svg"]);
    let output = lmc()
        .args(&args)
        .current_dir(dir.path())
        .stdout(writer)
        .stderr(Stdio::piped())
        .output()
        .expect("lmc runs");
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    assert_eq!(entries(dir.path()), ["r.csv", "r.json", "r.svg"]);
    // The CSV itself on a closed standard output: the plot is written first.
    let (reader, writer) = std::io::pipe().expect("a pipe");
    drop(reader);
    let args = short_with(&["--out", "-", "--plot", "s.svg"]);
    let output = lmc()
        .args(&args)
        .current_dir(dir.path())
        .stdout(writer)
        .stderr(Stdio::piped())
        .output()
        .expect("lmc runs");
    assert_eq!(output.status.code(), Some(0), "{}", text(&output.stderr));
    assert!(dir.path().join("s.svg").is_file(), "the plot is written");
}

// Finding 13: the conveniences.

#[test]
fn csv_to_standard_output_quiet_runs_and_per_state_tolerances() {
    let dir = TestDir::new("hostile-conveniences");
    let output = run_short(dir.path(), &["--out", "-"]);
    assert!(output.status.success(), "{}", text(&output.stderr));
    let stdout = text(&output.stdout);
    assert!(stdout.starts_with("t,q,der(q),"), "{stdout}");
    assert_eq!(stdout.lines().count(), 22, "only the CSV on stdout");
    assert!(
        text(&output.stderr).contains("rlc: 21 samples"),
        "the summary on stderr"
    );
    assert_eq!(
        entries(dir.path()),
        Vec::<String>::new(),
        "no JSON for stdout"
    );

    let output = run_short(dir.path(), &["-q", "--out", "q.csv"]);
    assert!(output.status.success());
    assert_eq!(text(&output.stdout), "");
    assert_eq!(text(&output.stderr), "");
    assert_eq!(entries(dir.path()), ["q.csv", "q.json"]);

    let output = run_short(
        dir.path(),
        &["--atol", "1e-9", "--atol", "q=1e-12", "--out", "a.csv"],
    );
    assert!(output.status.success(), "{}", text(&output.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("a.json")).expect("read"))
            .expect("JSON");
    assert_eq!(json["atol"], 1e-9);
    assert_eq!(json["atol_states"]["q"], 1e-12);
    assert_fails_with(
        &run_short(dir.path(), &["--atol", "nosuch=1e-9"]),
        "model `rlc` has no state `nosuch`",
    );
}

#[test]
fn a_variant_and_a_contradicting_mode_count_are_refused() {
    let output = run(None, &["states", "frms_m3", "--modes", "2"]);
    assert_fails_with(
        &output,
        "`frms_m3` is the 3-mode variant, but --modes 2 asks for 2; use `frms --modes 2` or leave out --modes",
    );
    let output = run(None, &["states", "frms_m3", "--modes", "3"]);
    assert!(output.status.success(), "{}", text(&output.stderr));
}

#[test]
fn the_paper_example_does_not_overwrite_the_default_results() {
    let output = run(None, &["paper", "--help"]);
    let help = text(&output.stdout);
    for line in help
        .lines()
        .filter(|l| l.trim_start().starts_with("lmc paper --model"))
    {
        assert!(
            line.contains("--out") && !line.contains("--out out/paper "),
            "an example with another model writes elsewhere: {line}"
        );
    }
}

// Findings 3, 4 and 6: sweeps that find another model's journal, run at once, or are killed.

#[test]
fn a_journal_of_another_model_source_is_refused() {
    let dir = TestDir::new("hostile-fingerprint");
    let source = include_str!("../rlc.lm");
    std::fs::write(dir.path().join("rlc.lm"), source).expect("model");
    let sweep = [
        "sweep", "rlc.lm", "--vary", "R=10,20", "--t-end", "0.001", "--out", "s.csv",
    ];
    let output = run(Some(dir.path()), &sweep);
    assert!(output.status.success(), "{}", text(&output.stderr));
    // The same `model` line and arguments, another inductance: not this journal's model.
    std::fs::write(
        dir.path().join("rlc.lm"),
        source.replace("param Lc = 0.1 [H]", "param Lc = 0.2 [H]"),
    )
    .expect("edit");
    assert_fails_with(
        &run(Some(dir.path()), &sweep),
        "was written by a sweep with other arguments, another version of the model",
    );
    // The original source again: the journal is reused.
    std::fs::write(dir.path().join("rlc.lm"), source).expect("restore");
    let output = run(Some(dir.path()), &sweep);
    assert!(output.status.success(), "{}", text(&output.stderr));
    assert!(
        text(&output.stdout).contains("(0 run now, 2 from the journal)"),
        "{}",
        text(&output.stdout)
    );
}

#[test]
fn a_locked_journal_stops_a_second_sweep_at_once() {
    let dir = TestDir::new("hostile-lock");
    let journal = dir.path().join("s.journal.jsonl");
    let held = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&journal)
        .expect("the journal");
    held.lock().expect("the test holds the lock");
    let output = run(
        Some(dir.path()),
        &[
            "sweep", "rlc", "--vary", "R=10,20", "--t-end", "0.001", "--out", "s.csv",
        ],
    );
    assert_fails_with(
        &output,
        "another sweep is writing to the journal `s.journal.jsonl` (it is locked)",
    );
    assert_eq!(std::fs::read_to_string(&journal).expect("read"), "");
    drop(held);
    let output = run(
        Some(dir.path()),
        &[
            "sweep", "rlc", "--vary", "R=10,20", "--t-end", "0.001", "--out", "s.csv",
        ],
    );
    assert!(output.status.success(), "{}", text(&output.stderr));
}

#[test]
fn two_sweeps_started_together_never_mix_their_journal() {
    let dir = TestDir::new("hostile-concurrent");
    let args = [
        "sweep",
        "rlc",
        "--vary",
        "R=1:40:40",
        "--t-end",
        "0.05",
        "--out",
        "s.csv",
    ];
    for trial in 0..5 {
        let _ = std::fs::remove_file(dir.path().join("s.journal.jsonl"));
        let spawn = || {
            lmc()
                .args(args)
                .current_dir(dir.path())
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .expect("lmc starts")
        };
        let (a, b) = (spawn(), spawn());
        let outputs = [a.wait_with_output(), b.wait_with_output()].map(|o| o.expect("ends"));
        let mut succeeded = 0;
        for output in &outputs {
            if output.status.success() {
                succeeded += 1;
            } else {
                assert_fails_with(output, "(it is locked)");
            }
        }
        assert!(succeeded >= 1, "trial {trial}: one sweep finishes");
        let journal = std::fs::read_to_string(dir.path().join("s.journal.jsonl")).expect("read");
        let lines: Vec<&str> = journal.lines().collect();
        assert_eq!(lines.len(), 41, "trial {trial}: one header and 40 cases");
        assert!(lines[0].contains("lmc sweep journal"), "trial {trial}");
        for line in &lines {
            serde_json::from_str::<serde_json::Value>(line).expect("every line is whole JSON");
        }
        let table = std::fs::read_to_string(dir.path().join("s.csv")).expect("the table");
        assert_eq!(table.lines().count(), 41, "trial {trial}");
    }
}

/// Starts a long sweep and waits until its journal exists (its handler is installed then).
#[cfg(unix)]
fn start_long_sweep(dir: &Path) -> std::process::Child {
    let child = lmc()
        .args([
            "sweep",
            "rlc",
            "--vary",
            "R=1:400:400",
            "--metric",
            "i",
            "--t-end",
            "2",
        ])
        .args(["--out", "s.csv"])
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("lmc starts");
    let started = Instant::now();
    while !dir.join("s.journal.jsonl").is_file() {
        assert!(started.elapsed() < Duration::from_secs(60), "no journal");
        std::thread::sleep(Duration::from_millis(5));
    }
    child
}

#[cfg(unix)]
fn signal(child: &std::process::Child, name: &str) {
    let status = Command::new("kill")
        .args([&format!("-{name}"), &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(status.success());
}

#[cfg(unix)]
#[test]
fn sigterm_and_sighup_stop_a_sweep_like_ctrl_c() {
    for name in ["TERM", "HUP"] {
        let dir = TestDir::new(&format!("hostile-sig{name}"));
        let child = start_long_sweep(dir.path());
        signal(&child, name);
        let output = child.wait_with_output().expect("lmc ends");
        let stderr = text(&output.stderr);
        assert_eq!(output.status.code(), Some(130), "SIG{name}: {stderr}");
        assert!(
            stderr.contains("run the same command again to resume"),
            "{stderr}"
        );
        assert_eq!(
            entries(dir.path()),
            ["s.journal.jsonl"],
            "SIG{name}: nothing else"
        );
    }
}

#[cfg(unix)]
#[test]
fn a_sigterm_during_a_simulation_leaves_no_temporary() {
    let dir = TestDir::new("hostile-sigterm-simulate");
    // A long run with a large CSV: the signal arrives while it integrates or writes.
    let child = lmc()
        .args([
            "simulate", "rlc", "--t-end", "20", "--every", "1e-5", "--out", "big.csv",
        ])
        .current_dir(dir.path())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("lmc starts");
    std::thread::sleep(Duration::from_millis(400));
    signal(&child, "TERM");
    let output = child.wait_with_output().expect("lmc ends");
    if output.status.code() == Some(130) {
        // No temporary is left; a target exists only if it was complete (renamed) before the
        // signal, which the time the run takes makes all but impossible.
        let names = entries(dir.path());
        assert!(
            names.iter().all(|n| !n.starts_with('.')),
            "no temporary: {names:?}"
        );
    } else {
        // It finished first: then the files are complete.
        assert!(output.status.success(), "{}", text(&output.stderr));
        assert_eq!(entries(dir.path()), ["big.csv", "big.json"]);
    }
}

#[cfg(target_os = "linux")]
#[test]
fn stale_temporaries_of_killed_runs_are_removed_and_live_ones_kept() {
    let dir = TestDir::new("hostile-stale");
    // A pid far above Linux's default pid_max (4194304 at most) belongs to no process.
    let stale = dir.path().join(".s.csv.tmp-99999999-0");
    std::fs::write(&stale, "half a table of a killed sweep").expect("seed");
    // This test's own pid is alive: its temporary is someone's work in progress.
    let live = dir
        .path()
        .join(format!(".s.csv.tmp-{}-7", std::process::id()));
    std::fs::write(&live, "being written").expect("seed");
    let output = run(
        Some(dir.path()),
        &[
            "sweep", "rlc", "--vary", "R=10,20", "--t-end", "0.001", "--out", "s.csv",
        ],
    );
    assert!(output.status.success(), "{}", text(&output.stderr));
    assert!(!stale.exists(), "the stale temporary is gone");
    assert!(live.exists(), "the live one stays");

    // SIGKILL: no handler runs, so a temporary may stay; the next run removes it.
    let child = lmc()
        .args([
            "simulate", "rlc", "--t-end", "20", "--every", "1e-5", "--out", "k.csv",
        ])
        .current_dir(dir.path())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("lmc starts");
    let started = Instant::now();
    let temporary = |dir: &Path| {
        entries(dir)
            .into_iter()
            .find(|n| n.starts_with(".k.csv.tmp-"))
    };
    // The CSV's temporary once it holds data (the empty one of the check before the run is
    // removed at once): the process is then killed in the middle of writing its result.
    let writing = |dir: &Path| {
        temporary(dir)
            .is_some_and(|name| std::fs::metadata(dir.join(name)).is_ok_and(|m| m.len() > 0))
    };
    while !writing(dir.path()) && started.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(1));
    }
    signal(&child, "KILL");
    let _ = child.wait_with_output();
    assert!(!dir.path().join("k.csv").exists(), "never a partial target");
    assert!(
        temporary(dir.path()).is_some(),
        "the killed writer left its temporary"
    );
    let output = run_short(dir.path(), &["--out", "k.csv"]);
    assert!(output.status.success(), "{}", text(&output.stderr));
    assert_eq!(
        temporary(dir.path()),
        None,
        "the killed run's temporary is removed"
    );
}

#[cfg(unix)]
#[test]
fn a_file_size_limit_kills_the_writer_and_leaves_no_partial_target() {
    let dir = TestDir::new("hostile-ulimit");
    std::fs::write(dir.path().join("big.csv"), "an earlier result\n").expect("seed");
    // 64 blocks of 512 bytes: the CSV of this run is about 40 MB.
    let status = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -f 64; exec {} simulate rlc --t-end 2 --every 1e-5 --out big.csv",
            env!("CARGO_BIN_EXE_lmc")
        ))
        .current_dir(dir.path())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .expect("sh runs");
    assert!(!status.success(), "the write exceeds the limit");
    assert_eq!(
        std::fs::read_to_string(dir.path().join("big.csv")).expect("read"),
        "an earlier result\n",
        "the earlier file is untouched"
    );
    // The temporary the killed process left is removed by the next run for that target.
    let output = run_short(dir.path(), &["--out", "big.csv"]);
    assert!(output.status.success(), "{}", text(&output.stderr));
    assert_eq!(entries(dir.path()), ["big.csv", "big.json"]);
}

// Finding 9: model files that are not files.

#[cfg(unix)]
#[test]
fn a_device_or_fifo_as_model_file_is_refused_without_blocking() {
    let dir = TestDir::new("hostile-model-file");
    let fifo = dir.path().join("m.lm");
    mkfifo(&fifo);
    // Nobody writes to the FIFO: opening it for reading would wait forever.
    for (args, expected) in [
        (
            vec!["check", "/dev/zero"],
            "`/dev/zero` is a character device, not a model file",
        ),
        (
            vec!["check", "m.lm"],
            "`m.lm` is a FIFO (named pipe), not a model file",
        ),
        (
            vec!["simulate", "m.lm"],
            "`m.lm` is a FIFO (named pipe), not a model file",
        ),
        (vec!["equations", "./"], "is a directory, not a model file"),
    ] {
        assert_fails_with(&run(Some(dir.path()), &args), expected);
    }
}

// Finding 10: `--set` values get the model file's checks.

#[test]
fn overrides_get_the_checks_of_the_model_file() {
    let dir = TestDir::new("hostile-overrides");
    for (args, expected) in [
        (
            vec!["simulate", "frms", "--set", "m_e=-1", "--t-end", "0.01"],
            "Error: with m_e = -1 (overriding the model file): the mass matrix is not positive definite at the initial state",
        ),
        (
            vec!["simulate", "rlc", "--set", "Lc=-0.4", "--t-end", "0.01"],
            "Error: with Lc = -0.4 (overriding the model file): the inductance matrix is not positive definite",
        ),
    ] {
        let output = run(Some(dir.path()), &args);
        assert_fails_with(&output, expected);
        assert_eq!(
            entries(dir.path()),
            Vec::<String>::new(),
            "refused before the run"
        );
    }
    // In a sweep, a case with such a value fails with the check's message on one line.
    let output = run(
        Some(dir.path()),
        &[
            "sweep",
            "rlc",
            "--vary",
            "Lc=-0.1,0.1",
            "--t-end",
            "0.001",
            "--out",
            "s.csv",
        ],
    );
    assert_fails_with(&output, "1 of 2 cases failed");
    let table = std::fs::read_to_string(dir.path().join("s.csv")).expect("the table");
    let failed = table.lines().find(|l| l.starts_with("0,")).expect("case 0");
    assert!(
        failed.ends_with(
            ",failed,,,,,,,,,,,,,0.0,with Lc = -0.1 (overriding the model file): the inductance matrix is not positive definite at the initial state"
        ),
        "{failed}"
    );
    assert!(table.lines().any(|l| l.starts_with("1,0.1,ok,")), "{table}");
}

// Finding 12: nothing a user typed drives the terminal.

#[test]
fn hidden_characters_in_paths_are_escaped_in_messages() {
    let dir = TestDir::new("hostile-escapes");
    let name = "x\u{1b}[31mred\u{202e}.csv";
    let output = run_short(dir.path(), &["--out", name]);
    assert!(output.status.success(), "{}", text(&output.stderr));
    let stdout = text(&output.stdout);
    assert!(
        stdout.contains("wrote x\\u{001B}[31mred\\u{202E}.csv\n"),
        "{stdout}"
    );
    assert!(
        !stdout.contains('\u{1b}') && !stdout.contains('\u{202e}'),
        "{stdout}"
    );
    // The file itself has the name asked for.
    assert!(dir.path().join(name).is_file());
    // An error naming such a path (two outputs on it).
    let output = run_short(
        dir.path(),
        &["--out", "\u{1b}[2J.csv", "--plot", "\u{1b}[2J.csv"],
    );
    assert_fails_with(
        &output,
        "--out `\\u{001B}[2J.csv` and --plot `\\u{001B}[2J.csv`",
    );
    assert!(
        !text(&output.stderr).contains('\u{1b}'),
        "{}",
        text(&output.stderr)
    );
}
