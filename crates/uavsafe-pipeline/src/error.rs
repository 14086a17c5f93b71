//! The pipeline's error type: the errors of the crates it wraps, and bad input.

/// Why opening a dataset or predicting on it failed.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// The dataset has nothing to evaluate.
    #[error("test data: {0}")]
    Dataset(String),
    /// A model's input size does not fit the dataset's tensors.
    #[error("model input: {0}")]
    Input(String),
    /// Data loading, calibration or preprocessing failed.
    #[error(transparent)]
    Data(#[from] uavsafe_data::DataError),
    /// The burn model could not be loaded or run.
    #[error(transparent)]
    Nn(#[from] uavsafe_nn::NnError),
    /// Metrics could not be computed.
    #[error(transparent)]
    Eval(#[from] uavsafe_eval::EvalError),
    /// A [`crate::Predictor`] of another crate failed (its own error, unchanged).
    #[error(transparent)]
    Predictor(Box<dyn std::error::Error + Send + Sync + 'static>),
}

impl PipelineError {
    /// Wraps the error of a [`crate::Predictor`] implemented outside this crate.
    pub fn predictor(e: impl std::error::Error + Send + Sync + 'static) -> Self {
        PipelineError::Predictor(Box::new(e))
    }
}
