//! Evaluation of one trained model on recordings of a dataset under test-time sensor ablations
//! (`uavsafe eval`).

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use serde::Serialize;
use uavsafe_data::DatasetManifest;
use uavsafe_data::frame_dataset::{CacheConfig, CacheDtype, FrameDataset};
use uavsafe_data::tensor::TensorSpec;
use uavsafe_eval::{PrCurve, Prediction, Summary, Truth};
use uavsafe_nn::BackendConfig;

use crate::error::ExperimentError;
use crate::runner::{Event, ensure_calibration, predict_all};
use crate::sensor_set::SensorSet;

/// What `uavsafe eval --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct ModelEvaluation {
    /// The model folder evaluated.
    pub model: String,
    /// Recordings evaluated.
    pub recordings: Vec<String>,
    /// Test frames.
    pub frames: usize,
    /// Sensor-set key → peak F1, its operating point and AP over all frames.
    pub sensors: BTreeMap<String, Summary>,
}

/// The tensor downscale factor of a model whose input is `height` rows (260 / factor).
pub fn downscale_for_height(height: usize) -> Result<u32, ExperimentError> {
    (1..=8u32)
        .find(|&s| 260 / s as usize == height)
        .ok_or_else(|| {
            ExperimentError::Plan(format!(
                "the model's input height {height} is not 260 / an integer"
            ))
        })
}

/// Opens `recordings` of the dataset in `data` (all of its recordings when `None`) at a model
/// input of `height` rows, with a tensor cache in `scratch/cache` and the dataset's calibration;
/// returns the recording names and the dataset.
pub fn open_test_dataset(
    data: &Path,
    recordings: Option<&[String]>,
    height: usize,
    scratch: &Path,
) -> Result<(Vec<String>, FrameDataset), ExperimentError> {
    let manifest = DatasetManifest::load(data)?;
    let names: Vec<String> = match recordings {
        Some(r) => r.to_vec(),
        None => manifest.recordings.iter().map(|e| e.name.clone()).collect(),
    };
    if names.is_empty() {
        return Err(ExperimentError::Plan(format!(
            "{}: no recordings to evaluate",
            data.display()
        )));
    }
    let downscale = downscale_for_height(height)?;
    let mut quiet = |_: Event<'_>| ControlFlow::Continue(());
    let calibration = ensure_calibration(data, scratch, &mut quiet)?;
    let paths: Vec<PathBuf> = names.iter().map(|n| data.join(n)).collect();
    let cache = CacheConfig {
        dir: scratch.join("cache"),
        dtype: CacheDtype::U8,
    };
    let test = FrameDataset::new(
        &paths,
        TensorSpec { downscale },
        calibration.as_ref(),
        Some(&cache),
    )?;
    Ok((names, test))
}

/// Peak F1, operating point and AP per sensor set from the predictions of each set against
/// `truths`.
pub fn summarize(
    model: String,
    recordings: Vec<String>,
    preds: &BTreeMap<String, Vec<Prediction>>,
    truths: &[Truth],
) -> Result<ModelEvaluation, ExperimentError> {
    let mut sensors = BTreeMap::new();
    for (key, p) in preds {
        let curve = PrCurve::compute(key, p, truths)?;
        sensors.insert(key.clone(), Summary::of(key, &curve));
    }
    Ok(ModelEvaluation {
        model,
        recordings,
        frames: truths.len(),
        sensors,
    })
}

/// Evaluates the model in `model` (a run, model or checkpoint folder) on `recordings` of the
/// dataset in `data` (all of its recordings when `None`) under every set in `sets`. The tensor
/// size is the model's; a tensor cache goes to `scratch/cache`.
pub fn evaluate_model(
    model: &Path,
    data: &Path,
    recordings: Option<&[String]>,
    sets: &[SensorSet],
    backend: &BackendConfig,
    scratch: &Path,
) -> Result<ModelEvaluation, ExperimentError> {
    let (_, state) = uavsafe_nn::load_model_with_state(model, &backend.device()?)?;
    let (names, test) = open_test_dataset(data, recordings, state.config.model.height, scratch)?;
    let preds = predict_all(model, backend, &test, sets)?;
    summarize(
        model.display().to_string(),
        names,
        &preds.sensors,
        &preds.truths,
    )
}
