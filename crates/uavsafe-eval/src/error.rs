//! The crate's error type: every failure names what was wrong and where.

use std::path::PathBuf;

/// Errors of the evaluation crate.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// Predictions and labels do not describe the same frames.
    #[error(
        "{context}: {predictions} predictions but {labels} labels; expected one prediction per labelled frame"
    )]
    LengthMismatch {
        /// Which evaluation (e.g. a fold name).
        context: String,
        /// Number of predictions given.
        predictions: usize,
        /// Number of labels given.
        labels: usize,
    },
    /// A presence score outside [0, 1] or not a number.
    #[error("{context}: frame {frame}: presence score {score} is not a number in [0, 1]")]
    InvalidScore {
        /// Which evaluation (e.g. a fold name).
        context: String,
        /// Index of the frame in the prediction list.
        frame: usize,
        /// The offending score.
        score: f32,
    },
    /// A bounding box with a coordinate that is not finite, or a labelled box of a present frame
    /// that is not ordered (x1 <= x2, y1 <= y2).
    #[error(
        "{context}: frame {frame}: {which} box {bbox:?} is invalid; expected finite x1,y1,x2,y2{order}"
    )]
    InvalidBox {
        /// Which evaluation (e.g. a fold name).
        context: String,
        /// Index of the frame.
        frame: usize,
        /// "predicted" or "labelled".
        which: &'static str,
        /// The offending box.
        bbox: [f32; 4],
        /// Extra expectation text (empty or ", with x1 <= x2 and y1 <= y2").
        order: &'static str,
    },
    /// An aggregate over zero samples was asked for.
    #[error("{what}: no samples to aggregate; expected at least one")]
    NoSamples {
        /// What was being aggregated.
        what: String,
    },
    /// A sample value that is not finite.
    #[error("{what}: sample {index} is {value}; expected a finite number")]
    NonFiniteSample {
        /// What was being aggregated.
        what: String,
        /// Index of the sample.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// A bootstrap was asked of inconsistent arms, frames or settings.
    #[error("{context}: bootstrap: {message}")]
    Bootstrap {
        /// Which frame set or comparison.
        context: String,
        /// What was inconsistent.
        message: String,
    },
    /// An RGB image buffer whose size does not match its width and height.
    #[error(
        "{path}: RGB buffer holds {len} bytes; expected width {width} x height {height} x 3 = {expected}"
    )]
    ImageSize {
        /// The file that was to be written.
        path: PathBuf,
        /// Image width in pixels.
        width: u32,
        /// Image height in pixels.
        height: u32,
        /// Bytes given.
        len: usize,
        /// Bytes expected (None when width x height x 3 overflows).
        expected: String,
    },
    /// An atomic write failed (it names the path and what was being done).
    #[error(transparent)]
    Fs(#[from] uavsafe_fs::FsError),
    /// Reading or writing a file failed.
    #[error("{path}: I/O error")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// results.json could not be encoded or decoded.
    #[error("{path}: cannot encode or decode the results (JSON)")]
    Json {
        /// The file.
        path: PathBuf,
        /// The underlying error (its message holds line and column).
        #[source]
        source: serde_json::Error,
    },
    /// The benchmark's Python peer could not be run or answered something unexpected.
    #[error("peer {program}: {message}")]
    Peer {
        /// The interpreter that was run.
        program: PathBuf,
        /// What went wrong (its stderr, or what was expected of its stdout).
        message: String,
    },
    /// Drawing or encoding a plot or an image failed.
    #[error("{path}: drawing failed: {message}")]
    Draw {
        /// The file that was to be written.
        path: PathBuf,
        /// What the drawing library said.
        message: String,
    },
}
