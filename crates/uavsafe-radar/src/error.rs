//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong in this crate.
#[derive(Debug, thiserror::Error)]
pub enum RadarError {
    /// A radar parameter is out of its physical or supported range.
    #[error("invalid radar parameter `{name}` = {value}: expected {expected}")]
    InvalidParams {
        /// Field name.
        name: &'static str,
        /// The offending value, as text.
        value: String,
        /// What was expected.
        expected: &'static str,
    },
    /// A detector setting is out of range.
    #[error("invalid detector setting `{name}` = {value}: expected {expected}")]
    InvalidConfig {
        /// Field name.
        name: &'static str,
        /// The offending value, as text.
        value: String,
        /// What was expected.
        expected: &'static str,
    },
    /// An ADC cube whose shape disagrees with its data or with the radar parameters.
    #[error("ADC cube shape mismatch: {what}")]
    CubeShape {
        /// Which dimension disagreed, with both values.
        what: String,
    },
    /// A `.npy` file that could not be read or is not what was expected.
    #[error("{}: byte {offset}: {expected}", path.display())]
    Npy {
        /// The file.
        path: PathBuf,
        /// Byte offset where the problem was found.
        offset: u64,
        /// What was expected there.
        expected: String,
    },
    /// An I/O error while reading a file.
    #[error("{}: cannot read", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}
