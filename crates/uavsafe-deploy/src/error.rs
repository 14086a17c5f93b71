//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong in export, quantisation and inference.
#[derive(Debug, thiserror::Error)]
pub enum DeployError {
    /// A file could not be read, written or renamed.
    #[error("{path}: I/O error")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The model (checkpoint) could not be loaded.
    #[error(transparent)]
    Nn(#[from] uavsafe_nn::NnError),
    /// The calibration dataset could not be read.
    #[error(transparent)]
    Data(#[from] uavsafe_data::DataError),
    /// The test or calibration dataset could not be opened at the model's input size, or the
    /// prediction loop failed (other than in data, nn, eval or an engine, which keep their own
    /// variants).
    #[error(transparent)]
    Pipeline(uavsafe_pipeline::PipelineError),
    /// An atomic write failed (it names the path).
    #[error(transparent)]
    Fs(#[from] uavsafe_fs::FsError),
    /// Metrics could not be computed.
    #[error(transparent)]
    Eval(#[from] uavsafe_eval::EvalError),
    /// An ONNX file is not what this crate expects (wrong inputs/outputs, unparsable protobuf).
    #[error("{path}: {message}")]
    Model {
        /// The file.
        path: PathBuf,
        /// What was expected.
        message: String,
    },
    /// The input passed to an engine does not have the shape the model expects.
    #[error("input: {0}")]
    Input(String),
    /// burn-onnx could not capture or lower the forward pass.
    #[error("ONNX export: {0}")]
    Export(String),
    /// tract failed to load, optimise or run a model.
    #[error("tract: {0}")]
    Tract(String),
    /// onnxruntime could not be found, loaded or run.
    #[error("onnxruntime: {0}")]
    OnnxRuntime(String),
    /// The engine name is not one of burn, tract, onnxruntime, auto.
    #[error("unknown engine {0:?} (expected burn, tract, onnxruntime or auto)")]
    UnknownEngine(String),
    /// Quantisation failed.
    #[error("int8: {0}")]
    Quantize(String),
}

impl From<uavsafe_pipeline::PipelineError> for DeployError {
    /// The errors the pipeline wraps come back as this enum's variants for them; an engine's
    /// own error, passed through the pipeline's prediction loop, comes back unchanged.
    fn from(e: uavsafe_pipeline::PipelineError) -> Self {
        use uavsafe_pipeline::PipelineError as P;
        match e {
            P::Data(e) => DeployError::Data(e),
            P::Nn(e) => DeployError::Nn(e),
            P::Eval(e) => DeployError::Eval(e),
            P::Predictor(e) => match e.downcast::<DeployError>() {
                Ok(e) => *e,
                Err(e) => DeployError::Pipeline(P::Predictor(e)),
            },
            e => DeployError::Pipeline(e),
        }
    }
}

impl DeployError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        DeployError::Io {
            path: path.into(),
            source,
        }
    }
}

/// Result alias for this crate.
pub type Result<T, E = DeployError> = std::result::Result<T, E>;
