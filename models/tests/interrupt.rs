//! Ctrl-C: the temporaries of files being written are removed, and `lmc sweep` stops after the
//! cases already running, with their results journaled, exit status 130 and a hint to resume.

mod harness;

use std::io::Write as _;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use harness::{TestDir, entries};
use models::report::{AtomicFile, remove_temporaries};

#[test]
fn remove_temporaries_deletes_what_is_being_written_and_nothing_else() {
    let dir = TestDir::new("interrupt-temporaries");
    let kept = dir.path().join("kept.csv");
    std::fs::write(&kept, "an earlier result\n").expect("write");
    let mut file = AtomicFile::create(&kept).expect("create");
    file.write_all(b"half of a new result").expect("write");
    let mut other = AtomicFile::create(&dir.path().join("new.json")).expect("create");
    other.write_all(b"{").expect("write");
    assert_eq!(entries(dir.path()).len(), 3, "{:?}", entries(dir.path()));
    remove_temporaries();
    // The earlier target is untouched; no temporary and no new target exist.
    assert_eq!(entries(dir.path()), ["kept.csv"]);
    assert_eq!(
        std::fs::read_to_string(&kept).expect("read"),
        "an earlier result\n"
    );
    // Committing after the interrupt fails with the target named, and changes nothing.
    let error = file.commit().expect_err("the temporary is gone");
    assert!(error.to_string().contains("kept.csv"), "{error}");
    drop(other);
    assert_eq!(entries(dir.path()), ["kept.csv"]);
}

/// SIGINT through `kill`, once the sweep has opened its journal (so the handler is installed).
#[cfg(unix)]
#[test]
fn ctrl_c_stops_a_sweep_after_its_running_cases() {
    let dir = TestDir::new("interrupt-sweep");
    let out = dir.path().join("s.csv");
    let journal = models::sweep::journal_path(&out);
    // 400 cases of about 100 source periods each (a few milliseconds per case): far more
    // than can finish before the signal.
    let child = Command::new(env!("CARGO_BIN_EXE_lmc"))
        .args(["sweep", "rlc", "--vary", "R=1:400:400", "--metric", "i"])
        .args(["--t-end", "2", "--out"])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("lmc starts");
    let started = Instant::now();
    while !journal.is_file() {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "no journal after a minute"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(status.success());
    let output = child.wait_with_output().expect("lmc ends");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "stderr:\n{stderr}");
    assert!(
        stderr.contains("finishing the running cases")
            && stderr.contains("of 400 cases are in the journal")
            && stderr.contains("run the same command again to resume"),
        "stderr:\n{stderr}"
    );
    // The journal holds its header and the finished cases; no table was written, and no
    // temporary is left.
    assert_eq!(entries(dir.path()), ["s.journal.jsonl"]);
    let lines = std::fs::read_to_string(&journal)
        .expect("the journal")
        .lines()
        .count();
    assert!((1..400).contains(&lines), "{lines} journal lines");
}
