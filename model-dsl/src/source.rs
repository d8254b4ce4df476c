//! Reading a model file safely, and showing untrusted text on one line.
//!
//! [`read_model_file`] is the one place where the front end touches the file system: it is what
//! every program (the `lmc` command line, `codegen::build` in a build script) calls to get a
//! model file's text, so that all of them refuse the same inputs with the same messages: a path
//! that is not a regular file (a directory, a FIFO, a device such as `/dev/zero`, a socket) —
//! without opening it, so that a FIFO cannot block the reader —, a file larger than
//! [`MAX_MODEL_FILE_BYTES`], and a file that is not UTF-8 (with the line and column of the
//! first invalid byte). Everything else in this crate takes strings.
//!
//! [`escape_hidden`] turns text from a user (a file name, a description) into a form that
//! cannot end a line or change how a line displays, for messages and generated comments.

use std::borrow::Cow;
use std::fmt::Write as _;
use std::io::Read;
use std::path::{Path, PathBuf};

/// The largest model file [`read_model_file`] reads: 16 MiB, a thousand times the largest
/// shipped model, and small enough that checking it takes seconds and bounded memory.
pub const MAX_MODEL_FILE_BYTES: u64 = 16 << 20;

/// Why a model file could not be read. `Display` is one complete line naming the file and
/// saying what to do; the underlying OS error, where there is one, is part of that line and
/// is not repeated as a `source`.
#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    /// The file could not be inspected, opened or read.
    #[error("cannot read the model file {}: {error}", shown(.path))]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        error: std::io::Error,
    },
    /// The path is not a regular file.
    #[error(
        "{} is {kind}, not a model file: give the path of a `.lm` text file",
        shown(.path)
    )]
    NotAFile {
        /// The path.
        path: PathBuf,
        /// What it is instead ("a directory", "a FIFO (named pipe)", "a character device", …).
        kind: &'static str,
    },
    /// The file is larger than [`MAX_MODEL_FILE_BYTES`].
    #[error(
        "the model file {} is larger than {} MiB, the limit for a model file: check that it is \
         the intended file, or split the model",
        shown(.path),
        .limit >> 20
    )]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The limit in bytes.
        limit: u64,
    },
    /// The file is not valid UTF-8.
    #[error(
        "the model file {} is not UTF-8 text: invalid byte 0x{byte:02X} at line {line}, column \
         {column}; save the file as UTF-8",
        shown(.path)
    )]
    NotUtf8 {
        /// The file.
        path: PathBuf,
        /// The first invalid byte.
        byte: u8,
        /// Its 1-based line (lines end at LF, CR LF or a lone CR, as the lexer counts them).
        line: usize,
        /// Its 1-based column, in characters.
        column: usize,
    },
}

/// A path for a message: in backticks, with hidden characters escaped.
fn shown(path: &Path) -> String {
    format!("`{}`", escape_hidden(&path.to_string_lossy()))
}

/// What a file type is, for [`SourceError::NotAFile`].
fn kind_of(file_type: std::fs::FileType) -> &'static str {
    if file_type.is_dir() {
        return "a directory";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if file_type.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if file_type.is_socket() {
            return "a socket";
        }
        if file_type.is_char_device() {
            return "a character device";
        }
        if file_type.is_block_device() {
            return "a block device";
        }
    }
    "not a regular file"
}

/// Reads a model file: a regular file of at most [`MAX_MODEL_FILE_BYTES`] bytes of UTF-8.
///
/// The file's type is checked on its metadata (following symbolic links) before it is opened,
/// so that a FIFO or a device is refused without blocking or reading from it. Between that
/// check and the open, the path could be replaced by a FIFO (a race this function cannot close
/// without `O_NONBLOCK`, which would need a dependency on `libc`); the opened file's own
/// metadata is checked again, and the read is bounded, so a replaced path can at worst block
/// the reader, never make it read an unbounded stream.
pub fn read_model_file(path: &Path) -> Result<String, SourceError> {
    let io_error = |error| SourceError::Io {
        path: path.to_path_buf(),
        error,
    };
    let not_a_file = |file_type| SourceError::NotAFile {
        path: path.to_path_buf(),
        kind: kind_of(file_type),
    };
    let too_large = || SourceError::TooLarge {
        path: path.to_path_buf(),
        limit: MAX_MODEL_FILE_BYTES,
    };
    let metadata = std::fs::metadata(path).map_err(io_error)?;
    if !metadata.is_file() {
        return Err(not_a_file(metadata.file_type()));
    }
    if metadata.len() > MAX_MODEL_FILE_BYTES {
        return Err(too_large());
    }
    let file = std::fs::File::open(path).map_err(io_error)?;
    let opened = file.metadata().map_err(io_error)?;
    if !opened.is_file() {
        return Err(not_a_file(opened.file_type()));
    }
    // One byte more than the limit tells a file that grew past it since the metadata was read.
    let capacity = usize::try_from(opened.len().min(MAX_MODEL_FILE_BYTES) + 1).unwrap_or(0);
    let mut bytes = Vec::with_capacity(capacity);
    file.take(MAX_MODEL_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(io_error)?;
    if bytes.len() as u64 > MAX_MODEL_FILE_BYTES {
        return Err(too_large());
    }
    String::from_utf8(bytes).map_err(|e| {
        let valid = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        let (line, column) = line_and_column(&bytes[..valid]);
        SourceError::NotUtf8 {
            path: path.to_path_buf(),
            byte: bytes[valid],
            line,
            column,
        }
    })
}

/// The 1-based line and column just after `prefix` (valid UTF-8): lines end at LF, CR LF or a
/// lone CR, and columns count characters.
fn line_and_column(prefix: &[u8]) -> (usize, usize) {
    let text = std::str::from_utf8(prefix).unwrap_or("");
    let mut line = 1;
    let mut column = 1;
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\r' if chars.peek() == Some(&'\n') => {}
            '\n' | '\r' => {
                line += 1;
                column = 1;
            }
            _ => column += 1,
        }
    }
    (line, column)
}

/// Whether `c` is shown escaped by [`escape_hidden`]: every control character (line breaks and
/// tabs included), the line and paragraph separators and the text-direction controls.
pub fn is_hidden(c: char) -> bool {
    c.is_control() || crate::syntax::hidden_character(c).is_some()
}

/// `text` with every hidden character (see [`is_hidden`]) written as `\u{XXXX}`, so that the
/// result is one line that displays as it reads: safe in a message, a `//` comment or a doc
/// comment of generated code. Text without hidden characters is returned as it is.
pub fn escape_hidden(text: &str) -> Cow<'_, str> {
    if !text.chars().any(is_hidden) {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        if is_hidden(c) {
            let _ = write!(out, "\\u{{{:04X}}}", u32::from(c));
        } else {
            out.push(c);
        }
    }
    Cow::Owned(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh scratch folder in the system's temporary folder.
    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("model-dsl-source-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("a scratch folder");
        dir
    }

    #[test]
    fn reads_a_model_file() {
        let dir = scratch("ok");
        let path = dir.join("m.lm");
        std::fs::write(&path, "model m\n").expect("written");
        assert_eq!(read_model_file(&path).expect("readable"), "model m\n");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn refuses_what_is_not_a_regular_file_without_blocking() {
        let dir = scratch("kinds");
        let error = read_model_file(&dir).expect_err("a directory");
        assert!(matches!(
            error,
            SourceError::NotAFile {
                kind: "a directory",
                ..
            }
        ));
        let message = error.to_string();
        assert!(
            message.contains("is a directory, not a model file"),
            "{message}"
        );
        assert!(
            message.contains("model-dsl-source-"),
            "names the path: {message}"
        );
        #[cfg(unix)]
        {
            // Reading /dev/zero would never end; it is refused from its metadata.
            let error = read_model_file(Path::new("/dev/zero")).expect_err("a device");
            assert!(
                matches!(
                    error,
                    SourceError::NotAFile {
                        kind: "a character device",
                        ..
                    }
                ),
                "{error}"
            );
        }
        // A FIFO with no writer: opening it would block this test forever.
        let fifo = dir.join("fifo.lm");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            let error = read_model_file(&fifo).expect_err("a FIFO");
            assert!(
                matches!(
                    error,
                    SourceError::NotAFile {
                        kind: "a FIFO (named pipe)",
                        ..
                    }
                ),
                "{error}"
            );
        }
        let missing = dir.join("missing.lm");
        let message = read_model_file(&missing).expect_err("missing").to_string();
        assert!(
            message.starts_with("cannot read the model file `"),
            "{message}"
        );
        assert!(message.contains("missing.lm"), "{message}");
        assert_eq!(message.lines().count(), 1, "{message}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn refuses_a_file_above_the_limit() {
        let dir = scratch("large");
        let path = dir.join("large.lm");
        let file = std::fs::File::create(&path).expect("created");
        // A sparse file: no disk space is used.
        file.set_len(MAX_MODEL_FILE_BYTES + 1).expect("sized");
        let error = read_model_file(&path).expect_err("too large");
        assert!(matches!(error, SourceError::TooLarge { .. }));
        assert!(error.to_string().contains("larger than 16 MiB"), "{error}");
        file.set_len(MAX_MODEL_FILE_BYTES).expect("sized");
        // At the limit, the file is read (its NUL bytes are valid UTF-8; the lexer refuses
        // them later, with positions).
        assert_eq!(
            read_model_file(&path).expect("at the limit").len() as u64,
            MAX_MODEL_FILE_BYTES
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn invalid_utf8_is_located() {
        let dir = scratch("utf8");
        let path = dir.join("latin1.lm");
        std::fs::write(&path, b"model m\r\nparam a = 1\rlet \xe9t\xe9 = a\n").expect("written");
        let error = read_model_file(&path).expect_err("not UTF-8");
        assert!(
            matches!(
                error,
                SourceError::NotUtf8 {
                    byte: 0xE9,
                    line: 3,
                    column: 5,
                    ..
                }
            ),
            "{error:?}"
        );
        let message = error.to_string();
        assert!(
            message.contains("invalid byte 0xE9 at line 3, column 5"),
            "{message}"
        );
        assert!(message.ends_with("save the file as UTF-8"), "{message}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn hidden_characters_are_escaped() {
        assert!(matches!(escape_hidden("plain θ text"), Cow::Borrowed(_)));
        assert_eq!(
            escape_hidden("a\nb\rc\u{2028}d\u{202e}e\u{1b}f\tg"),
            "a\\u{000A}b\\u{000D}c\\u{2028}d\\u{202E}e\\u{001B}f\\u{0009}g"
        );
    }
}
