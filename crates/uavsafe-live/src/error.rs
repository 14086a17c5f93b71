//! [`LiveError`]: what can go wrong in the live path.

use std::path::PathBuf;

/// Errors of the live path. Reading errors name the file (through [`uavsafe_data::DataError`]).
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// Reading or decoding the recording.
    #[error(transparent)]
    Data(#[from] uavsafe_data::DataError),
    /// Reading the AEDAT file's trigger stream.
    #[error(transparent)]
    Aedat(#[from] uavsafe_sensors::aedat::AedatError),
    /// The inference step failed on a frame.
    #[error("inference on frame {frame} (t_us = {t_us}): {message}")]
    Inference {
        /// Frame index.
        frame: u32,
        /// Frame time, µs.
        t_us: i64,
        /// What the engine said.
        message: String,
    },
    /// An atomic write failed (it names the path).
    #[error(transparent)]
    Fs(#[from] uavsafe_fs::FsError),
    /// Writing an output file.
    #[error("{}: cannot write", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// Encoding the GIF.
    #[error("{}: GIF encoding: {message}", path.display())]
    Gif {
        /// The file.
        path: PathBuf,
        /// What the encoder said.
        message: String,
    },
    /// A bad argument.
    #[error("{what}: {message}")]
    Invalid {
        /// The argument.
        what: String,
        /// What was wrong and what was expected.
        message: String,
    },
}
