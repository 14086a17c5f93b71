//! The crate's error type: every variant names the file and the place in it.

use std::path::{Path, PathBuf};

use uavsafe_sensors::aedat::AedatError;
use uavsafe_sensors::ti_uart::UartError;

/// Errors of recording I/O and preprocessing. Each names the file and, where it applies, the line
/// (CSV, 1-based, header = line 1) or byte offset, and what was expected.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    /// An operating-system I/O error on `path`.
    #[error("{path}: I/O error")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A file that a recording or dataset needs is not there.
    #[error("{path}: missing ({what})")]
    Missing {
        /// The expected path.
        path: PathBuf,
        /// What the file holds.
        what: &'static str,
    },
    /// A CSV/TOML/text file whose content is not what was expected.
    #[error("{path}:{line}: {msg}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line (0 when the error concerns the whole file).
        line: u64,
        /// What was found and what was expected.
        msg: String,
    },
    /// A binary file (`.aedat4`, a UART log) whose content at byte `offset` cannot be used, e.g. a
    /// timestamp that does not fit the recording clock.
    #[error("{path}: at byte {offset}: {msg}")]
    At {
        /// The file.
        path: PathBuf,
        /// Byte offset of the offending packet or frame.
        offset: u64,
        /// What was found and what was expected.
        msg: String,
    },
    /// An error of the AEDAT 4.0 reader or writer (it names file and byte offset).
    #[error(transparent)]
    Aedat(#[from] AedatError),
    /// An error of the TI UART parser (it names file and byte offset).
    #[error(transparent)]
    Uart(#[from] UartError),
    /// A value that is well-formed but cannot be used (e.g. too few calibration points).
    #[error("{context}: {msg}")]
    Invalid {
        /// Where the value came from (file, function or argument).
        context: String,
        /// What is wrong and what was expected.
        msg: String,
    },
    /// An atomic write or folder publication failed (it names the path).
    #[error(transparent)]
    Fs(#[from] uavsafe_fs::FsError),
    /// Writing or encoding an image failed.
    #[error("{path}: cannot encode or write the image")]
    Image {
        /// The output file.
        path: PathBuf,
        /// The underlying error.
        source: image::ImageError,
    },
}

impl DataError {
    /// An [`DataError::Io`] for `path`.
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        DataError::Io {
            path: path.as_ref().to_path_buf(),
            source,
        }
    }

    /// A [`DataError::Parse`] for `path` at `line`.
    pub fn parse(path: impl AsRef<Path>, line: u64, msg: impl Into<String>) -> Self {
        DataError::Parse {
            path: path.as_ref().to_path_buf(),
            line,
            msg: msg.into(),
        }
    }

    /// A [`DataError::At`] for byte `offset` of `path`.
    pub fn at(path: impl AsRef<Path>, offset: u64, msg: impl Into<String>) -> Self {
        DataError::At {
            path: path.as_ref().to_path_buf(),
            offset,
            msg: msg.into(),
        }
    }

    /// A [`DataError::Invalid`].
    pub fn invalid(context: impl Into<String>, msg: impl Into<String>) -> Self {
        DataError::Invalid {
            context: context.into(),
            msg: msg.into(),
        }
    }
}
