//! `uavsafe eval --onnx`: an exported model scored on a dataset exactly as `uavsafe eval --model`
//! scores a checkpoint (same tensors, same sensor ablations, same PR curves), through any engine.

use std::collections::BTreeMap;
use std::path::Path;

use uavsafe_eval::{Prediction, Truth};
use uavsafe_experiment::{ModelEvaluation, SensorSet, open_test_dataset, summarize};

use crate::engine::Engine;
use crate::error::DeployError;

/// Samples per engine call.
const BATCH: usize = 32;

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
    let (h, w) = engine.input_dims();
    let (names, test) = open_test_dataset(data, recordings, h, scratch)?;
    let mut truths = Vec::with_capacity(test.len());
    let mut preds: BTreeMap<String, Vec<Prediction>> = sets
        .iter()
        .map(|s| (s.key().to_string(), Vec::new()))
        .collect();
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
    Ok(summarize(label.to_string(), names, &preds, &truths)?)
}
