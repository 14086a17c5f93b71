//! uavsafe-pipeline: the plumbing shared by the experiment runner, the deployment crate and the
//! command line, below all three and above the data, model and metrics crates.
//!
//! - [`sensor_set`]: test-time sensor ablations (which modalities are zeroed).
//! - [`dataset`]: a dataset's calibration look-up and its test frames at a model's input size.
//! - [`predictor`]: the one [`Predictor`] trait (the burn model implements it here, the deploy
//!   engines in uavsafe-deploy).
//! - [`evaluate`]: the one prediction loop over a dataset under sensor sets, and its summary.

pub mod dataset;
pub mod error;
pub mod evaluate;
pub mod predictor;
pub mod sensor_set;

pub use dataset::{
    calibration_for_recording, ensure_calibration, open_test_dataset, spec_for_recording,
};
pub use error::PipelineError;
pub use evaluate::{
    BATCH, ModelEvaluation, SetPredictions, evaluate, evaluate_model, predict_dataset,
    predict_dataset_with, summarize,
};
pub use predictor::Predictor;
pub use sensor_set::SensorSet;
