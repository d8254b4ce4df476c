//! Writing report files so that a reader never sees half of one.
//!
//! This module owns [`AtomicFile`] (write to a temporary sibling, fsync, rename over the target
//! on commit), the writers built on it ([`write_text`], [`write_csv`], [`write_json`]) and the
//! error type [`ReportError`] shared by the whole report module.
//! It knows bytes, paths and the CSV and JSON encodings; it must not know what the numbers mean
//! (no models, no metrics, no plotting).

use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, PoisonError};

use serde::Serialize;

/// Everything that can go wrong while writing a report file; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// Creating, writing, syncing or renaming a file failed.
    #[error("cannot write `{}`: {source}", path.display())]
    Io {
        /// The target file (not the temporary one), or the directory that could not be made.
        path: PathBuf,
        /// The operating system's error.
        source: io::Error,
    },
    /// The CSV encoder refused a record (for example a row whose length differs from the
    /// header's).
    #[error("cannot write CSV `{}`: {source}", path.display())]
    Csv {
        /// The target file.
        path: PathBuf,
        /// The encoder's error.
        source: csv::Error,
    },
    /// plotters could not lay out or draw the figure, or the data had nothing to draw.
    #[error("cannot draw the plot `{}`: {message}", path.display())]
    Plot {
        /// The target file.
        path: PathBuf,
        /// What went wrong; plotters' error type is generic over its backend, so it arrives here
        /// as its rendered message.
        message: String,
    },
    /// serde_json could not encode the value.
    #[error("cannot write JSON `{}`: {source}", path.display())]
    Json {
        /// The target file.
        path: PathBuf,
        /// The encoder's error.
        source: serde_json::Error,
    },
}

impl ReportError {
    fn io(path: &Path, source: io::Error) -> Self {
        ReportError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Distinguishes the temporary files of one process, so that two `AtomicFile`s for the same
/// target never share a temporary name.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// The temporaries of this process's uncommitted [`AtomicFile`]s, for [`remove_temporaries`].
static LIVE_TEMPORARIES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live_temporaries() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    LIVE_TEMPORARIES
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
}

/// Removes the temporary file of every uncommitted [`AtomicFile`] of this process, leaving
/// their targets untouched. For a Ctrl-C handler that exits next (a process killed by a signal
/// does not unwind, so no destructor would run): `lmc` calls it before exiting with status 130.
pub fn remove_temporaries() {
    for temp in live_temporaries().drain(..) {
        let _ = fs::remove_file(temp);
    }
}

/// A file that appears at its path complete or not at all.
///
/// Bytes go to a temporary file in the target's directory, named `.NAME.tmp-PID-N`; the
/// directory is the same so that the final `rename` stays on one file system and is atomic
/// (POSIX `rename(2)`).
/// [`AtomicFile::commit`] flushes, fsyncs the data, renames the temporary over the target and
/// then fsyncs the directory so that the rename itself survives a crash.
/// Dropping an `AtomicFile` without committing removes the temporary and leaves any existing
/// target untouched, so an interrupted run (an error, a panic) never leaves a half-written
/// report; on Ctrl-C, [`remove_temporaries`] does the same for every live one (`lmc` installs
/// the handler). A process that is killed outright can leave the temporary behind, never a
/// partial target.
#[derive(Debug)]
pub struct AtomicFile {
    target: PathBuf,
    temp: PathBuf,
    /// `None` only after `commit` has taken the file out.
    file: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Opens a new temporary file beside `target`, creating the parent directories if needed.
    pub fn create(target: &Path) -> Result<AtomicFile, ReportError> {
        let Some(file_name) = target.file_name() else {
            return Err(ReportError::io(
                target,
                io::Error::new(io::ErrorKind::InvalidInput, "the path names no file"),
            ));
        };
        let dir = match target.parent() {
            Some(parent) if !parent.as_os_str().is_empty() => parent.to_path_buf(),
            _ => PathBuf::from("."),
        };
        fs::create_dir_all(&dir).map_err(|source| ReportError::io(&dir, source))?;
        let serial = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let mut temp_name = std::ffi::OsString::from(".");
        temp_name.push(file_name);
        temp_name.push(format!(".tmp-{}-{serial}", std::process::id()));
        let temp = dir.join(temp_name);
        // `create_new` refuses to reuse a stale temporary of a killed process with the same
        // pid, which could otherwise be a file someone else is writing.
        let file = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temp)
            .map_err(|source| ReportError::io(target, source))?;
        live_temporaries().push(temp.clone());
        Ok(AtomicFile {
            target: target.to_path_buf(),
            temp,
            file: Some(BufWriter::new(file)),
        })
    }

    /// The path the file will have after [`AtomicFile::commit`].
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Makes the written bytes durable and moves them to the target path, replacing any file
    /// there.
    pub fn commit(mut self) -> Result<(), ReportError> {
        let writer = self
            .file
            .take()
            .expect("an AtomicFile owns its writer until commit consumes it");
        let result = Self::finish(writer, &self.temp, &self.target);
        self.forget_temporary();
        if result.is_err() {
            // The temporary is useless after a failed commit; removing it is best effort
            // because the error being reported is the interesting one.
            let _ = fs::remove_file(&self.temp);
        }
        result
    }

    fn finish(writer: BufWriter<File>, temp: &Path, target: &Path) -> Result<(), ReportError> {
        let file = writer
            .into_inner()
            .map_err(|error| ReportError::io(target, error.into_error()))?;
        file.sync_all()
            .map_err(|source| ReportError::io(target, source))?;
        drop(file);
        fs::rename(temp, target).map_err(|source| ReportError::io(target, source))?;
        sync_parent_dir(target).map_err(|source| ReportError::io(target, source))
    }

    /// Takes the temporary off the list of [`remove_temporaries`].
    fn forget_temporary(&self) {
        live_temporaries().retain(|temp| temp != &self.temp);
    }

    fn writer(&mut self) -> &mut BufWriter<File> {
        self.file
            .as_mut()
            .expect("an AtomicFile owns its writer until commit consumes it")
    }
}

/// Fsyncs the directory holding `path`, so that a completed rename is on disk.
#[cfg(unix)]
fn sync_parent_dir(path: &Path) -> io::Result<()> {
    let dir = match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent,
        _ => Path::new("."),
    };
    File::open(dir)?.sync_all()
}

/// Other systems cannot open a directory as a file; their rename is as durable as they make it.
#[cfg(not(unix))]
fn sync_parent_dir(_path: &Path) -> io::Result<()> {
    Ok(())
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.writer().write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.writer().flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if let Some(writer) = self.file.take() {
            // Not committed: discard the bytes. Closing before removing matters on systems
            // that cannot delete an open file; errors are ignored because a destructor has no
            // one to report them to, and a leftover dot-file is harmless.
            drop(writer.into_parts());
            let _ = fs::remove_file(&self.temp);
            self.forget_temporary();
        }
    }
}

/// Writes `text` to `path` atomically.
pub fn write_text(path: &Path, text: &str) -> Result<(), ReportError> {
    let mut file = AtomicFile::create(path)?;
    file.write_all(text.as_bytes())
        .map_err(|source| ReportError::io(path, source))?;
    file.commit()
}

/// Writes `value` as pretty-printed JSON with a final newline to `path` atomically.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), ReportError> {
    let mut file = AtomicFile::create(path)?;
    serde_json::to_writer_pretty(&mut file, value).map_err(|source| ReportError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    file.write_all(b"\n")
        .map_err(|source| ReportError::io(path, source))?;
    file.commit()
}

/// Writes a CSV file with one header line and one line per row to `path` atomically.
///
/// Numbers are written in the shortest form that parses back to the same `f64` (Rust's `{:?}`
/// formatting, which switches to exponent notation for very small and very large magnitudes),
/// so the file loses no precision and stays compact.
/// Every row must have as many values as the header has names.
pub fn write_csv(
    path: &Path,
    header: &[String],
    rows: impl Iterator<Item = Vec<f64>>,
) -> Result<(), ReportError> {
    let csv_error = |source| ReportError::Csv {
        path: path.to_path_buf(),
        source,
    };
    let file = AtomicFile::create(path)?;
    let mut writer = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(file);
    writer.write_record(header).map_err(csv_error)?;
    let mut field = String::new();
    for row in rows {
        for value in &row {
            field.clear();
            // Writing into a String cannot fail.
            let _ = std::fmt::Write::write_fmt(&mut field, format_args!("{value:?}"));
            writer.write_field(&field).map_err(csv_error)?;
        }
        writer.write_record(None::<&[u8]>).map_err(csv_error)?;
    }
    let file = writer
        .into_inner()
        .map_err(|error| ReportError::io(path, error.into_error()))?;
    file.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh empty directory under the system's temporary directory, removed on drop.
    struct TestDir(PathBuf);

    impl TestDir {
        fn new(name: &str) -> TestDir {
            let serial = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
            let dir = std::env::temp_dir()
                .join(format!("lmc-report-{name}-{}-{serial}", std::process::id()));
            let _ = fs::remove_dir_all(&dir);
            fs::create_dir_all(&dir).expect("the temporary directory is writable");
            TestDir(dir)
        }

        fn entries(&self) -> Vec<String> {
            let mut names: Vec<String> = fs::read_dir(&self.0)
                .expect("the test directory exists")
                .map(|entry| {
                    entry
                        .expect("a readable entry")
                        .file_name()
                        .to_string_lossy()
                        .into_owned()
                })
                .collect();
            names.sort();
            names
        }
    }

    impl Drop for TestDir {
        fn drop(&mut self) {
            let _ = fs::remove_dir_all(&self.0);
        }
    }

    #[test]
    fn dropped_without_commit_leaves_nothing() {
        let dir = TestDir::new("drop");
        let target = dir.0.join("table2.md");
        {
            let mut file = AtomicFile::create(&target).expect("create");
            file.write_all(b"half a table").expect("write");
            // The temporary exists while writing, under a hidden name.
            let names = dir.entries();
            assert_eq!(names.len(), 1);
            assert!(names[0].starts_with(".table2.md.tmp-"), "{names:?}");
        }
        assert!(!target.exists());
        assert_eq!(dir.entries(), Vec::<String>::new());
    }

    #[test]
    fn commit_writes_the_complete_content() {
        let dir = TestDir::new("commit");
        let target = dir.0.join("sub").join("out.txt");
        let text = "line\n".repeat(100_000);
        write_text(&target, &text).expect("write_text");
        assert_eq!(fs::read_to_string(&target).expect("read"), text);
        assert_eq!(dir.entries(), vec!["sub".to_string()]);
    }

    #[test]
    fn existing_target_is_replaced_only_on_commit() {
        let dir = TestDir::new("replace");
        let target = dir.0.join("f20.csv");
        fs::write(&target, "old").expect("seed");
        let mut file = AtomicFile::create(&target).expect("create");
        file.write_all(b"new").expect("write");
        file.flush().expect("flush");
        assert_eq!(fs::read_to_string(&target).expect("read"), "old");
        drop(file);
        assert_eq!(fs::read_to_string(&target).expect("read"), "old");
        assert_eq!(dir.entries(), vec!["f20.csv".to_string()]);

        let mut file = AtomicFile::create(&target).expect("create");
        file.write_all(b"new").expect("write");
        assert_eq!(fs::read_to_string(&target).expect("read"), "old");
        file.commit().expect("commit");
        assert_eq!(fs::read_to_string(&target).expect("read"), "new");
        assert_eq!(dir.entries(), vec!["f20.csv".to_string()]);
    }

    #[test]
    fn a_path_without_a_file_name_is_an_io_error_naming_it() {
        let error = AtomicFile::create(Path::new("/")).expect_err("no file name");
        assert_eq!(
            error.to_string(),
            "cannot write `/`: the path names no file"
        );
    }

    #[test]
    fn csv_values_round_trip_exactly() {
        let dir = TestDir::new("csv");
        let target = dir.0.join("f50.csv");
        let values = [
            0.1,
            1.0 / 3.0,
            -2.5e-12,
            6.02214076e23,
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            f64::MAX,
        ];
        let header = vec!["t".to_string(), "speed_rpm".to_string()];
        let rows = values.iter().enumerate().map(|(i, v)| vec![i as f64, *v]);
        write_csv(&target, &header, rows).expect("write_csv");
        let text = fs::read_to_string(&target).expect("read");
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("t,speed_rpm"));
        for (i, (line, value)) in lines.zip(values).enumerate() {
            let (t, y) = line.split_once(',').expect("two fields");
            assert_eq!(t.parse::<f64>().expect("t").to_bits(), (i as f64).to_bits());
            assert_eq!(y.parse::<f64>().expect("y").to_bits(), value.to_bits());
        }
        assert_eq!(text.lines().count(), values.len() + 1);
        assert!(text.contains("\n0.1,") || text.contains(",0.1\n"), "{text}");
    }

    #[test]
    fn csv_row_of_the_wrong_length_fails_and_leaves_no_file() {
        let dir = TestDir::new("csv-bad");
        let target = dir.0.join("bad.csv");
        let header = vec!["t".to_string(), "y".to_string()];
        let rows = vec![vec![0.0, 1.0], vec![1.0]].into_iter();
        let error = write_csv(&target, &header, rows).expect_err("unequal lengths");
        assert!(matches!(error, ReportError::Csv { ref path, .. } if *path == target));
        assert_eq!(dir.entries(), Vec::<String>::new());
    }

    #[test]
    fn json_is_pretty_and_ends_with_a_newline() {
        let dir = TestDir::new("json");
        let target = dir.0.join("v.json");
        write_json(&target, &vec![1.5, 2.0]).expect("write_json");
        assert_eq!(
            fs::read_to_string(&target).expect("read"),
            "[\n  1.5,\n  2.0\n]\n"
        );
    }
}
