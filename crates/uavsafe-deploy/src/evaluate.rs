//! `uavsafe eval --onnx`: an exported model scored on a dataset exactly as `uavsafe eval --model`
//! scores a checkpoint (same tensors, same sensor ablations, same PR curves), through any engine:
//! the engine as a [`uavsafe_pipeline::Predictor`] in the pipeline's one prediction loop.

use std::path::Path;

use uavsafe_pipeline::{ModelEvaluation, SensorSet};

use crate::engine::Engine;
use crate::error::DeployError;

/// Evaluates `engine` on `recordings` of the dataset in `data` (all when `None`) under every
/// sensor set in `sets` ([`uavsafe_pipeline::evaluate`]); `label` names the model in the result.
pub fn evaluate_engine(
    engine: &mut dyn Engine,
    label: &str,
    data: &Path,
    recordings: Option<&[String]>,
    sets: &[SensorSet],
    scratch: &Path,
) -> Result<ModelEvaluation, DeployError> {
    Ok(uavsafe_pipeline::evaluate(
        engine, label, data, recordings, sets, scratch,
    )?)
}
