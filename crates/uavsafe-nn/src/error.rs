//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong in model building, loading, training and prediction.
#[derive(Debug, thiserror::Error)]
pub enum NnError {
    /// A configuration value is out of range or inconsistent.
    #[error("invalid config: {0}")]
    Config(String),
    /// A TOML config file could not be parsed.
    #[error("{path}: not a valid training config")]
    ConfigParse {
        /// The file.
        path: PathBuf,
        /// The parser's error (names line and column).
        source: toml::de::Error,
    },
    /// A file could not be read, written or renamed.
    #[error("{path}: I/O error")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// An atomic write or folder publication failed (it names the path).
    #[error(transparent)]
    Fs(#[from] uavsafe_fs::FsError),
    /// A JSON file (checkpoint state) could not be parsed or written.
    #[error("{path}: cannot encode or decode the checkpoint state (JSON)")]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's error (names line and column).
        source: serde_json::Error,
    },
    /// Weights or optimizer state could not be stored or loaded.
    #[error("{path}: {message}")]
    Store {
        /// The file.
        path: PathBuf,
        /// What the store reported.
        message: String,
    },
    /// A sample does not have the shape the model was configured for.
    #[error("sample {index}: {message}")]
    Sample {
        /// Index of the sample in its source.
        index: usize,
        /// What was expected.
        message: String,
    },
    /// The sample source failed.
    #[error("sample {index}: the sample source failed")]
    Source {
        /// Index of the sample in its source.
        index: usize,
        /// The source's error.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The requested backend is not compiled in.
    #[error(
        "backend {0} is not available in this build (enable the cargo feature of the same name)"
    )]
    Backend(String),
    /// A tensor read back from the device failed.
    #[error("tensor data: {0}")]
    Tensor(String),
}

impl NnError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        NnError::Io {
            path: path.into(),
            source,
        }
    }
}

/// Result alias for this crate.
pub type Result<T, E = NnError> = std::result::Result<T, E>;
