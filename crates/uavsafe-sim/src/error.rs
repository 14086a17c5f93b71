//! The error type of the simulator.

use std::path::PathBuf;

/// What can go wrong while simulating a dataset.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// Writing a recording failed (the data crate names the file and what was expected).
    #[error("writing recording {name}")]
    Data {
        /// Recording name.
        name: String,
        /// The underlying error.
        #[source]
        source: uavsafe_data::DataError,
    },
    /// The radar chain rejected its configuration or input.
    #[error("radar chain in recording {name}")]
    Radar {
        /// Recording name.
        name: String,
        /// The underlying error.
        #[source]
        source: uavsafe_radar::RadarError,
    },
    /// A file-system operation failed.
    #[error("{path}: I/O error")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// An option is out of range.
    #[error("bad simulator option `{name}` = {value}: expected {expected}")]
    Option {
        /// Option name.
        name: &'static str,
        /// The value given.
        value: String,
        /// What is accepted.
        expected: String,
    },
    /// `only` names an acquisition that the table does not have.
    #[error("unknown acquisition `{name}`; expected one of: {known}")]
    UnknownAcquisition {
        /// The name given.
        name: String,
        /// The table's names, comma-separated.
        known: String,
    },
}

impl SimError {
    /// An [`SimError::Option`].
    pub fn option(name: &'static str, value: impl ToString, expected: impl Into<String>) -> Self {
        SimError::Option {
            name,
            value: value.to_string(),
            expected: expected.into(),
        }
    }
}
