//! `uavsafe eval --onnx`: an exported model scored on a dataset exactly as `uavsafe eval --model`
//! scores a checkpoint (same tensors, same sensor ablations, same PR curves), through any engine.

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use uavsafe_data::DatasetManifest;
use uavsafe_data::frame_dataset::{CacheConfig, CacheDtype, FrameDataset};
use uavsafe_data::tensor::TensorSpec;
use uavsafe_eval::{PrCurve, Prediction, Summary, Truth};
use uavsafe_experiment::runner::{Event, ensure_calibration};
use uavsafe_experiment::{ModelEvaluation, SensorSet};

use crate::engine::Engine;
use crate::error::DeployError;

/// Samples per engine call.
const BATCH: usize = 32;

/// The tensor downscale factor of a model whose input is `height` rows (260 / factor).
pub fn downscale_for_height(height: usize) -> Result<u32, DeployError> {
    (1..=8u32)
        .find(|&s| 260 / s as usize == height)
        .ok_or_else(|| {
            DeployError::Input(format!(
                "the model's input height {height} is not 260 / an integer"
            ))
        })
}

/// Opens the recordings `names` of the dataset in `data` at the engine's input size (a tensor
/// cache in `scratch/cache`, the calibration as `uavsafe eval` finds it).
pub fn open_dataset(
    data: &Path,
    names: &[String],
    height: usize,
    scratch: &Path,
) -> Result<FrameDataset, DeployError> {
    let downscale = downscale_for_height(height)?;
    let mut quiet = |_: Event<'_>| ControlFlow::Continue(());
    let calibration = ensure_calibration(data, scratch, &mut quiet)?;
    let paths: Vec<PathBuf> = names.iter().map(|n| data.join(n)).collect();
    let cache = CacheConfig {
        dir: scratch.join("cache"),
        dtype: CacheDtype::U8,
    };
    Ok(FrameDataset::new(
        &paths,
        TensorSpec { downscale },
        calibration.as_ref(),
        Some(&cache),
    )?)
}

/// Evaluates `engine` on `recordings` of the dataset in `data` (all when `None`) under every
/// sensor set in `sets`; `label` names the model in the result.
pub fn evaluate_engine(
    engine: &mut dyn Engine,
    label: &str,
    data: &Path,
    recordings: Option<&[String]>,
    sets: &[SensorSet],
    scratch: &Path,
) -> Result<ModelEvaluation, DeployError> {
    let manifest = DatasetManifest::load(data)?;
    let names: Vec<String> = match recordings {
        Some(r) => r.to_vec(),
        None => manifest.recordings.iter().map(|e| e.name.clone()).collect(),
    };
    if names.is_empty() {
        return Err(DeployError::Input(format!(
            "{}: no recordings to evaluate",
            data.display()
        )));
    }
    let (h, w) = engine.input_dims();
    let test = open_dataset(data, &names, h, scratch)?;
    let mut truths = Vec::with_capacity(test.len());
    let mut preds: BTreeMap<&'static str, Vec<Prediction>> =
        sets.iter().map(|s| (s.key(), Vec::new())).collect();
    let mut start = 0;
    while start < test.len() {
        let end = (start + BATCH).min(test.len());
        let mut base = Vec::with_capacity((end - start) * 6 * h * w);
        for i in start..end {
            let s = test.get(i)?;
            if s.height != h || s.width != w {
                return Err(DeployError::Input(format!(
                    "{} frame {}: tensor {}×{}, model takes {h}×{w}",
                    s.recording, s.frame, s.height, s.width
                )));
            }
            truths.push(Truth {
                present: s.present,
                bbox: s.bbox,
            });
            base.extend_from_slice(&s.tensor);
        }
        for &set in sets {
            let mut batch = base.clone();
            for t in batch.chunks_exact_mut(6 * h * w) {
                set.apply(t, h * w);
            }
            let out = engine.infer(&batch, end - start)?;
            let dst = preds.get_mut(set.key()).expect("inserted above");
            dst.extend(
                out.boxes
                    .iter()
                    .zip(&out.presence)
                    .map(|(b, p)| Prediction {
                        score: *p,
                        bbox: *b,
                    }),
            );
        }
        start = end;
    }
    let mut sensors = BTreeMap::new();
    for (key, p) in &preds {
        let curve = PrCurve::compute(key, p, &truths)?;
        sensors.insert(key.to_string(), Summary::of(key, &curve));
    }
    Ok(ModelEvaluation {
        model: label.to_string(),
        recordings: names,
        frames: truths.len(),
        sensors,
    })
}
