//! The one prediction loop: a [`Predictor`] over every frame of a dataset under test-time sensor
//! sets, and the PR summary of what it predicted (`uavsafe eval`, `--model` and `--onnx` alike,
//! and the experiment runner's predictions).

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;
use uavsafe_data::frame_dataset::FrameDataset;
use uavsafe_eval::{PrCurve, Prediction, Summary, Truth};
use uavsafe_nn::BackendConfig;
use uavsafe_nn::model::INPUT_CHANNELS;

use crate::dataset::open_test_dataset;
use crate::error::PipelineError;
use crate::predictor::Predictor;
use crate::sensor_set::SensorSet;

/// Samples per [`Predictor::predict`] call.
pub const BATCH: usize = 32;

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

/// A predictor's answers on every frame of a dataset under every sensor set.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SetPredictions {
    /// Labels of the frames, in dataset order.
    pub truths: Vec<Truth>,
    /// (recording, frame) of each frame.
    pub frames: Vec<(String, u32)>,
    /// Sensor-set key → one prediction per frame.
    pub sensors: BTreeMap<String, Vec<Prediction>>,
}

/// Predictions of `predictor` on every frame of `test` under every set in `sets`, in batches of
/// [`BATCH`] frames; each set zeroes its failed modalities of a copy of the batch.
pub fn predict_dataset<P: Predictor + ?Sized>(
    predictor: &mut P,
    test: &FrameDataset,
    sets: &[SensorSet],
) -> Result<SetPredictions, PipelineError> {
    predict_dataset_with(predictor, test, sets, &|_, _, _| {})
}

/// [`predict_dataset`] with `prepare(recording, frame, tensor)` applied to each frame's tensor
/// before the sets zero theirs: e.g. the zeroing a sensor-health monitor decided for that frame.
pub fn predict_dataset_with<P: Predictor + ?Sized>(
    predictor: &mut P,
    test: &FrameDataset,
    sets: &[SensorSet],
    prepare: &dyn Fn(&str, u32, &mut [f32]),
) -> Result<SetPredictions, PipelineError> {
    let (h, w) = predictor.input_dims();
    let size = INPUT_CHANNELS * h * w;
    let mut out = SetPredictions {
        truths: Vec::with_capacity(test.len()),
        frames: Vec::with_capacity(test.len()),
        sensors: sets
            .iter()
            .map(|s| (s.key().to_string(), Vec::new()))
            .collect(),
    };
    let mut start = 0;
    while start < test.len() {
        let end = (start + BATCH).min(test.len());
        let n = end - start;
        let mut base = Vec::with_capacity(n * size);
        for i in start..end {
            let s = test.get(i)?;
            if s.height != h || s.width != w || s.tensor.len() != size {
                return Err(PipelineError::Input(format!(
                    "{} frame {}: tensor {}×{}, model takes {h}×{w}",
                    s.recording, s.frame, s.height, s.width
                )));
            }
            out.truths.push(Truth {
                present: s.present,
                bbox: s.bbox,
            });
            let mut tensor = s.tensor;
            prepare(&s.recording, s.frame, &mut tensor);
            out.frames.push((s.recording, s.frame));
            base.extend_from_slice(&tensor);
        }
        for &set in sets {
            let mut batch = base.clone();
            for t in batch.chunks_exact_mut(size.max(1)) {
                set.apply(t, h * w);
            }
            let preds = predictor.predict(&batch, n)?;
            if preds.len() != n {
                return Err(PipelineError::Input(format!(
                    "the model gave {} predictions for a batch of {n}",
                    preds.len()
                )));
            }
            if let Some(dst) = out.sensors.get_mut(set.key()) {
                dst.extend(preds);
            }
        }
        start = end;
    }
    Ok(out)
}

/// Peak F1, operating point and AP per sensor set from the predictions of each set against
/// `truths`.
pub fn summarize(
    model: String,
    recordings: Vec<String>,
    preds: &BTreeMap<String, Vec<Prediction>>,
    truths: &[Truth],
) -> Result<ModelEvaluation, PipelineError> {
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

/// Evaluates `predictor` on `recordings` of the dataset in `data` (all of its recordings when
/// `None`) under every set in `sets`, at the predictor's input size; `label` names the model in
/// the result. A tensor cache (and an estimated calibration) goes to `scratch`.
pub fn evaluate<P: Predictor + ?Sized>(
    predictor: &mut P,
    label: &str,
    data: &Path,
    recordings: Option<&[String]>,
    sets: &[SensorSet],
    scratch: &Path,
) -> Result<ModelEvaluation, PipelineError> {
    let (names, test) = open_test_dataset(data, recordings, predictor.input_dims(), scratch)?;
    let preds = predict_dataset(predictor, &test, sets)?;
    summarize(label.to_string(), names, &preds.sensors, &preds.truths)
}

/// Evaluates the burn model in `model` (a run, model or checkpoint folder) on `backend` with
/// [`evaluate`] (`uavsafe eval --model`).
pub fn evaluate_model(
    model: &Path,
    data: &Path,
    recordings: Option<&[String]>,
    sets: &[SensorSet],
    backend: &BackendConfig,
    scratch: &Path,
) -> Result<ModelEvaluation, PipelineError> {
    let mut net = uavsafe_nn::load_model(model, &backend.device()?)?;
    evaluate(
        &mut net,
        &model.display().to_string(),
        data,
        recordings,
        sets,
        scratch,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use uavsafe_eval::BBox;

    /// Scores each frame by the mean of its first channel, so a blacked-out RGB scores 0.
    struct MeanOfRed {
        dims: (usize, usize),
    }

    impl Predictor for MeanOfRed {
        fn input_dims(&self) -> (usize, usize) {
            self.dims
        }
        fn predict(&mut self, batch: &[f32], n: usize) -> Result<Vec<Prediction>, PipelineError> {
            let (h, w) = self.dims;
            let size = INPUT_CHANNELS * h * w;
            assert_eq!(batch.len(), n * size);
            Ok(batch
                .chunks_exact(size)
                .map(|t| Prediction {
                    score: t[..h * w].iter().sum::<f32>() / (h * w) as f32,
                    bbox: [0.0, 0.0, 1.0, 1.0],
                })
                .collect())
        }
    }

    #[test]
    fn the_predictor_trait_is_object_safe_and_forwards() {
        let mut p = MeanOfRed { dims: (2, 3) };
        let d: &mut dyn Predictor = &mut p;
        assert_eq!(d.input_dims(), (2, 3));
        let out = d.predict(&[1.0; 2 * 36], 2).unwrap();
        assert_eq!(out.len(), 2);
        assert_eq!(out[0].score, 1.0);
        let mut b: Box<dyn Predictor> = Box::new(MeanOfRed { dims: (1, 1) });
        assert_eq!(b.predict(&[0.5; 6], 1).unwrap()[0].score, 0.5);
    }

    #[test]
    fn summary_per_set_counts_every_frame() {
        let boxed: BBox = [0.1, 0.1, 0.5, 0.5];
        let truths = vec![
            Truth {
                present: true,
                bbox: boxed,
            },
            Truth {
                present: false,
                bbox: [0.0; 4],
            },
        ];
        let good = vec![
            Prediction {
                score: 0.9,
                bbox: boxed,
            },
            Prediction {
                score: 0.1,
                bbox: boxed,
            },
        ];
        let preds = BTreeMap::from([(SensorSet::All.key().to_string(), good)]);
        let e = summarize("m".into(), vec!["r".into()], &preds, &truths).unwrap();
        assert_eq!(e.frames, 2);
        assert_eq!(e.sensors.len(), 1);
        assert!((e.sensors["all"].peak_f1.f1 - 1.0).abs() < 1e-6);
    }
}
