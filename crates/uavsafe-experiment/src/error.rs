//! The experiment's error type: one variant per stage, each naming what failed.

use std::path::PathBuf;

/// Why an experiment stopped.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// The plan or the command line is inconsistent.
    #[error("experiment plan: {0}")]
    Plan(String),
    /// Reading or writing a file.
    #[error("{}: I/O error", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A JSON/TOML file of the experiment could not be read or written.
    #[error("{}: {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What was wrong.
        message: String,
    },
    /// Simulation failed.
    #[error(transparent)]
    Sim(#[from] uavsafe_sim::SimError),
    /// An atomic write failed (it names the path).
    #[error(transparent)]
    Fs(#[from] uavsafe_fs::FsError),
    /// Data loading or preprocessing failed.
    #[error(transparent)]
    Data(#[from] uavsafe_data::DataError),
    /// Training or inference failed.
    #[error(transparent)]
    Nn(#[from] uavsafe_nn::NnError),
    /// Metrics or report failed.
    #[error(transparent)]
    Eval(#[from] uavsafe_eval::EvalError),
    /// Opening the test data or predicting on it failed (other than in data, nn or eval, which
    /// keep their own variants above).
    #[error(transparent)]
    Pipeline(uavsafe_pipeline::PipelineError),
    /// Replaying a test recording through the live sensor-health monitor failed.
    #[error(transparent)]
    Live(#[from] uavsafe_live::LiveError),
    /// The user stopped the run (it resumes where it stopped).
    #[error("stopped; run the same command again to resume")]
    Stopped,
}

impl From<uavsafe_pipeline::PipelineError> for ExperimentError {
    /// The data, model and metrics errors the pipeline wraps keep this enum's variants for them.
    fn from(e: uavsafe_pipeline::PipelineError) -> Self {
        use uavsafe_pipeline::PipelineError as P;
        match e {
            P::Data(e) => ExperimentError::Data(e),
            P::Nn(e) => ExperimentError::Nn(e),
            P::Eval(e) => ExperimentError::Eval(e),
            e => ExperimentError::Pipeline(e),
        }
    }
}

impl ExperimentError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        ExperimentError::Io {
            path: path.into(),
            source,
        }
    }
}
