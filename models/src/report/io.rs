//! Writing report files so that a reader never sees half of one.
//!
//! This module owns [`AtomicFile`] (write to a temporary sibling, fsync, rename over the target
//! on commit; straight through to a device or FIFO; `-` for standard output), the writers built
//! on it ([`write_text`], [`write_csv`], [`write_json`]), the checks made before a run
//! ([`check_outputs`]: no two outputs and no output and input on one file; [`preflight`]: the
//! target can be written) and the error type [`ReportError`] shared by the whole report module.
//!
//! **Targets.** A regular file (or a new one) is replaced atomically. A symbolic link is
//! followed: the file it points to is replaced and the link stays; a link to nothing is refused,
//! because the file it would create is not the path the user named. A directory is refused. Any
//! other file (a character or block device such as `/dev/null`, a FIFO, a socket) is written
//! straight through, never replaced: renaming a regular file over `/dev/null` would replace the
//! system's device, and a write error there (`/dev/full`: "no space left") is reported like any
//! other.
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
    ///
    /// The OS error is part of the message and deliberately not a `source`: a report of the
    /// whole chain would print it twice.
    #[error("cannot write `{}`: {error}", path.display())]
    Io {
        /// The target file (not the temporary one), or the directory that could not be made.
        path: PathBuf,
        /// The operating system's error.
        error: io::Error,
    },
    /// The path names something that must not be written or replaced (a directory, a link to
    /// nothing).
    #[error("cannot write `{}`: {reason}", path.display())]
    Target {
        /// The path given.
        path: PathBuf,
        /// Why, with what to do instead.
        reason: String,
    },
    /// Two outputs of one run, or an output and an input, are the same file.
    #[error("{first} `{}` and {second} `{}` are the same file; {hint}", first_path.display(), second_path.display())]
    Collision {
        /// What the first path is (`--out`, `the JSON beside --out`, `the model file`).
        first: String,
        /// Its path.
        first_path: PathBuf,
        /// What the second path is.
        second: String,
        /// Its path.
        second_path: PathBuf,
        /// What to do.
        hint: &'static str,
    },
    /// The CSV encoder refused a record (for example a row whose length differs from the
    /// header's).
    #[error("cannot write CSV `{}`: {error}", path.display())]
    Csv {
        /// The target file.
        path: PathBuf,
        /// The encoder's error (in the message, so not a `source` as well).
        error: csv::Error,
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
    #[error("cannot write JSON `{}`: {error}", path.display())]
    Json {
        /// The target file.
        path: PathBuf,
        /// The encoder's error (in the message, so not a `source` as well).
        error: serde_json::Error,
    },
}

impl ReportError {
    fn io(path: &Path, error: io::Error) -> Self {
        ReportError::Io {
            path: path.to_path_buf(),
            error,
        }
    }

    fn target(path: &Path, reason: impl Into<String>) -> Self {
        ReportError::Target {
            path: path.to_path_buf(),
            reason: reason.into(),
        }
    }

    /// Whether the error is a closed pipe on the way to standard output (`lmc … | head`): the
    /// reader has all it wanted, which is not a failure to report.
    pub fn is_broken_pipe(&self) -> bool {
        match self {
            ReportError::Io { error, .. } => error.kind() == io::ErrorKind::BrokenPipe,
            ReportError::Csv { error, .. } => {
                matches!(error.kind(), csv::ErrorKind::Io(e) if e.kind() == io::ErrorKind::BrokenPipe)
            }
            ReportError::Json { error, .. } => {
                error.io_error_kind() == Some(io::ErrorKind::BrokenPipe)
            }
            _ => false,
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

/// What an output path names, with symbolic links followed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum OutputTarget {
    /// `-`: standard output.
    Stdout,
    /// A regular file, or nothing yet: it is replaced atomically at this path (a link's
    /// destination when the path was a symbolic link).
    Regular(PathBuf),
    /// A device, FIFO or socket: written straight through, never replaced.
    Special(PathBuf),
}

impl OutputTarget {
    /// Resolves `path` (see the module's **Targets**); a directory and a link to nothing are
    /// errors that say what to do.
    pub fn of(path: &Path) -> Result<OutputTarget, ReportError> {
        if path == Path::new("-") {
            return Ok(OutputTarget::Stdout);
        }
        let meta = match fs::symlink_metadata(path) {
            Ok(meta) => meta,
            Err(error) if error.kind() == io::ErrorKind::NotFound => {
                return Ok(OutputTarget::Regular(path.to_path_buf()));
            }
            Err(error) => return Err(ReportError::io(path, error)),
        };
        let (real, meta) = if meta.file_type().is_symlink() {
            match fs::canonicalize(path) {
                Ok(real) => {
                    let meta = fs::metadata(&real).map_err(|e| ReportError::io(path, e))?;
                    (real, meta)
                }
                Err(error) if error.kind() == io::ErrorKind::NotFound => {
                    return Err(ReportError::target(
                        path,
                        "it is a symbolic link to a file that does not exist; remove the link or \
                         write to the path it should name",
                    ));
                }
                Err(error) => return Err(ReportError::io(path, error)),
            }
        } else {
            (path.to_path_buf(), meta)
        };
        if meta.is_dir() {
            Err(ReportError::target(
                path,
                "it is a directory; give a file name inside it",
            ))
        } else if meta.is_file() {
            Ok(OutputTarget::Regular(real))
        } else {
            Ok(OutputTarget::Special(real))
        }
    }

    /// Whether a file written here is a regular file (so that files beside it make sense).
    pub fn is_regular(&self) -> bool {
        matches!(self, OutputTarget::Regular(_))
    }
}

/// Where the bytes of an [`AtomicFile`] go.
#[derive(Debug)]
enum Sink {
    /// A temporary sibling of the target, renamed over it on commit.
    Temporary {
        /// The temporary's path.
        temp: PathBuf,
        /// The final path (a symbolic link's destination).
        real: PathBuf,
        /// The open temporary.
        file: BufWriter<File>,
    },
    /// A device or FIFO, written in place.
    Through(BufWriter<File>),
    /// Standard output.
    Stdout(BufWriter<io::Stdout>),
}

/// A file that appears at its path complete or not at all.
///
/// For a regular target, bytes go to a temporary file in the target's directory, named
/// `.NAME.tmp-PID-N`; the directory is the same so that the final `rename` stays on one file
/// system and is atomic (POSIX `rename(2)`).
/// [`AtomicFile::commit`] flushes, fsyncs the data, renames the temporary over the target and
/// then fsyncs the directory so that the rename itself survives a crash.
/// Dropping an `AtomicFile` without committing removes the temporary and leaves any existing
/// target untouched, so an interrupted run (an error, a panic) never leaves a half-written
/// report; on Ctrl-C, SIGTERM or SIGHUP, [`remove_temporaries`] does the same for every live one
/// (`lmc` installs the handler). A process that is killed outright (SIGKILL) can leave the
/// temporary behind, never a partial target; the next `AtomicFile` for the same target removes
/// such leftovers of processes that no longer run (on Linux, where `/proc` tells).
/// A device, FIFO or socket target (and `-`, standard output) is written through instead: there
/// is nothing to replace atomically, and its write errors are reported at the latest by
/// `commit`.
#[derive(Debug)]
pub struct AtomicFile {
    target: PathBuf,
    /// `None` only after `commit` has taken the sink out.
    sink: Option<Sink>,
}

impl AtomicFile {
    /// Opens a new temporary file beside `target` (creating the parent directories if needed),
    /// or the device, FIFO or standard output `target` names.
    pub fn create(target: &Path) -> Result<AtomicFile, ReportError> {
        let sink = match OutputTarget::of(target)? {
            OutputTarget::Stdout => Sink::Stdout(BufWriter::new(io::stdout())),
            OutputTarget::Special(real) => {
                let file = OpenOptions::new()
                    .write(true)
                    .open(&real)
                    .map_err(|error| ReportError::io(target, error))?;
                Sink::Through(BufWriter::new(file))
            }
            OutputTarget::Regular(real) => {
                let (temp, file) = Self::open_temporary(target, &real)?;
                Sink::Temporary {
                    temp,
                    real,
                    file: BufWriter::new(file),
                }
            }
        };
        Ok(AtomicFile {
            target: target.to_path_buf(),
            sink: Some(sink),
        })
    }

    /// Creates the temporary beside `real` and puts it on the list of [`remove_temporaries`].
    fn open_temporary(target: &Path, real: &Path) -> Result<(PathBuf, File), ReportError> {
        let Some(file_name) = real.file_name() else {
            return Err(ReportError::io(
                target,
                io::Error::new(io::ErrorKind::InvalidInput, "the path names no file"),
            ));
        };
        let dir = match real.parent() {
            Some(parent) if !parent.as_os_str().is_empty() => parent.to_path_buf(),
            _ => PathBuf::from("."),
        };
        fs::create_dir_all(&dir).map_err(|error| ReportError::io(&dir, error))?;
        remove_stale_temporaries(&dir, file_name);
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
            .map_err(|error| ReportError::io(target, error))?;
        live_temporaries().push(temp.clone());
        Ok((temp, file))
    }

    /// The path the file will have after [`AtomicFile::commit`].
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Makes the written bytes durable and moves them to the target path, replacing any file
    /// there (for a device, FIFO or standard output: flushes them).
    pub fn commit(mut self) -> Result<(), ReportError> {
        let sink = self
            .sink
            .take()
            .expect("an AtomicFile owns its sink until commit consumes it");
        match sink {
            Sink::Temporary { temp, real, file } => {
                let result = Self::finish(file, &temp, &real, &self.target);
                forget_temporary(&temp);
                if result.is_err() {
                    // The temporary is useless after a failed commit; removing it is best
                    // effort because the error being reported is the interesting one.
                    let _ = fs::remove_file(&temp);
                }
                result
            }
            Sink::Through(mut file) => file
                .flush()
                .map_err(|error| ReportError::io(&self.target, error)),
            Sink::Stdout(mut out) => out
                .flush()
                .map_err(|error| ReportError::io(&self.target, error)),
        }
    }

    fn finish(
        writer: BufWriter<File>,
        temp: &Path,
        real: &Path,
        target: &Path,
    ) -> Result<(), ReportError> {
        let file = writer
            .into_inner()
            .map_err(|error| ReportError::io(target, error.into_error()))?;
        file.sync_all()
            .map_err(|error| ReportError::io(target, error))?;
        drop(file);
        fs::rename(temp, real).map_err(|error| ReportError::io(target, error))?;
        sync_parent_dir(real).map_err(|error| ReportError::io(target, error))
    }

    fn writer(&mut self) -> &mut dyn Write {
        match self
            .sink
            .as_mut()
            .expect("an AtomicFile owns its sink until commit consumes it")
        {
            Sink::Temporary { file, .. } | Sink::Through(file) => file,
            Sink::Stdout(out) => out,
        }
    }
}

/// Takes a temporary off the list of [`remove_temporaries`].
fn forget_temporary(temp: &Path) {
    live_temporaries().retain(|live| live != temp);
}

/// Removes the temporaries `.NAME.tmp-PID-N` beside `NAME` that processes no longer running
/// left behind (killed outright, so that no handler ran). Linux only: `/proc/PID` tells whether
/// a process runs; elsewhere leftovers stay (they are hidden and never pass for a result).
#[cfg(target_os = "linux")]
fn remove_stale_temporaries(dir: &Path, file_name: &std::ffi::OsStr) {
    use std::os::unix::ffi::OsStrExt;
    if !Path::new("/proc/self").exists() {
        return;
    }
    let mut prefix = b".".to_vec();
    prefix.extend_from_slice(file_name.as_bytes());
    prefix.extend_from_slice(b".tmp-");
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    let own = std::process::id();
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(rest) = name.as_bytes().strip_prefix(prefix.as_slice()) else {
            continue;
        };
        let Some((pid, serial)) = std::str::from_utf8(rest)
            .ok()
            .and_then(|rest| rest.split_once('-'))
        else {
            continue;
        };
        let (Ok(pid), Ok(_)) = (pid.parse::<u32>(), serial.parse::<u64>()) else {
            continue;
        };
        if pid != own && !Path::new("/proc").join(pid.to_string()).exists() {
            let _ = fs::remove_file(entry.path());
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn remove_stale_temporaries(_dir: &Path, _file_name: &std::ffi::OsStr) {}

/// Removes the temporaries that killed processes left beside `target` (see [`AtomicFile`]);
/// for a caller that holds a lock on the target's results, such as a resumed sweep.
pub fn remove_stale_temporaries_of(target: &Path) {
    let (Some(dir), Some(name)) = (target.parent(), target.file_name()) else {
        return;
    };
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    remove_stale_temporaries(dir, name);
}

/// Checks before a run that `path` can be written: its directory can be made and a file
/// created in it (the temporary is removed again). A device, FIFO or standard output is not
/// opened (opening a FIFO waits for its reader).
pub fn preflight(path: &Path) -> Result<(), ReportError> {
    match OutputTarget::of(path)? {
        OutputTarget::Regular(_) => AtomicFile::create(path).map(drop),
        OutputTarget::Stdout | OutputTarget::Special(_) => Ok(()),
    }
}

/// One file's identity, for [`check_outputs`].
#[derive(Debug, PartialEq, Eq)]
enum Identity {
    Stdout,
    /// A file that exists: its device and inode (hard links and symbolic links included).
    #[cfg(unix)]
    Inode(u64, u64),
    /// A file that does not exist yet: its absolute path, the directory resolved where it
    /// exists.
    Path(PathBuf),
}

fn identity(path: &Path) -> Option<Identity> {
    if path == Path::new("-") {
        return Some(Identity::Stdout);
    }
    if let Ok(meta) = fs::metadata(path) {
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            // Several outputs may go to one device (`/dev/null` for all of them).
            if !meta.is_file() {
                return None;
            }
            return Some(Identity::Inode(meta.dev(), meta.ino()));
        }
        #[cfg(not(unix))]
        if !meta.is_file() {
            return None;
        }
    }
    let absolute = std::path::absolute(path).ok()?;
    let resolved = match (absolute.parent(), absolute.file_name()) {
        (Some(dir), Some(name)) => fs::canonicalize(dir)
            .map(|dir| dir.join(name))
            .unwrap_or(absolute.clone()),
        _ => absolute,
    };
    Some(Identity::Path(resolved))
}

/// Refuses, before anything runs, outputs of which two are the same file (`--out r.csv --plot
/// r.csv`, a CSV named `r.json` beside its JSON) and outputs that are one of the inputs (the
/// model file): each pair is described as `(what, path)`, e.g. `("--out", "r.csv")`.
/// Several outputs to one device (`/dev/null`) are allowed; two to standard output are not.
pub fn check_outputs(
    outputs: &[(&str, &Path)],
    inputs: &[(&str, &Path)],
) -> Result<(), ReportError> {
    let ids: Vec<Option<Identity>> = outputs.iter().map(|(_, p)| identity(p)).collect();
    for (i, (what, path)) in outputs.iter().enumerate() {
        let Some(id) = &ids[i] else { continue };
        for (j, (other, other_path)) in outputs.iter().enumerate().take(i) {
            if ids[j].as_ref() == Some(id) {
                return Err(ReportError::Collision {
                    first: (*other).to_string(),
                    first_path: other_path.to_path_buf(),
                    second: (*what).to_string(),
                    second_path: path.to_path_buf(),
                    hint: "give each output its own path",
                });
            }
        }
        for (input, input_path) in inputs {
            if identity(input_path).as_ref() == Some(id) {
                return Err(ReportError::Collision {
                    first: (*what).to_string(),
                    first_path: path.to_path_buf(),
                    second: (*input).to_string(),
                    second_path: input_path.to_path_buf(),
                    hint: "writing it would destroy an input; choose another output path",
                });
            }
        }
    }
    Ok(())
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
        if let Some(Sink::Temporary { temp, file, .. }) = self.sink.take() {
            // Not committed: discard the bytes. Closing before removing matters on systems
            // that cannot delete an open file; errors are ignored because a destructor has no
            // one to report them to, and a leftover dot-file is harmless.
            drop(file.into_parts());
            let _ = fs::remove_file(&temp);
            forget_temporary(&temp);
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
    serde_json::to_writer_pretty(&mut file, value).map_err(|error| ReportError::Json {
        path: path.to_path_buf(),
        error,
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
    let csv_error = |error| ReportError::Csv {
        path: path.to_path_buf(),
        error,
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
            "cannot write `/`: it is a directory; give a file name inside it"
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
