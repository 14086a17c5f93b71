//! The crate's error type: every variant names the path and what was being done to it.

use std::path::{Path, PathBuf};

/// An error of an atomic write or folder publication.
#[derive(Debug, thiserror::Error)]
pub enum FsError {
    /// An operating-system error while doing `action` on `path`.
    #[error("{path}: {action}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What was being done (e.g. "writing the temporary file", "fsync").
        action: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A path that cannot be written atomically (no file name, e.g. `/` or `..`).
    #[error("{path}: {msg}")]
    Path {
        /// The path given.
        path: PathBuf,
        /// What is wrong and what was expected.
        msg: &'static str,
    },
}

impl FsError {
    /// An [`FsError::Io`] on `path`.
    pub fn io(path: impl AsRef<Path>, action: impl Into<String>, source: std::io::Error) -> Self {
        FsError::Io {
            path: path.as_ref().to_path_buf(),
            action: action.into(),
            source,
        }
    }
}
