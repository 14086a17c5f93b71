//! Inference for evaluation: boxes and presence probabilities for a batch of samples.

use burn::module::Module;
use burn::tensor::{Device, Tensor};

use crate::error::{NnError, Result};
use crate::model::{INPUT_CHANNELS, Model};
use crate::sample::TrainSample;
use crate::train::{input_tensor, stack};

/// The model's answer for one frame: the metrics crate's type (one box-plus-presence type for the
/// model, the metrics and the prediction loop); `score` is the softmax of the presence head.
pub use uavsafe_eval::Prediction;

/// Predictions for `samples`, run as one batch on the model's device (the model is put in
/// inference mode first, so an autodiff model builds no graph).
pub fn predict(model: &Model, samples: &[TrainSample]) -> Result<Vec<Prediction>> {
    if samples.is_empty() {
        return Ok(Vec::new());
    }
    let cfg = model.config();
    for (i, s) in samples.iter().enumerate() {
        s.check(i, cfg.height, cfg.width)?;
    }
    predict_batch(model, stack(samples), samples.len())
}

/// Predictions for the `n` frames of `batch`, NCHW with [`INPUT_CHANNELS`] channels of the
/// model's input size each, as [`predict`] gives them, without building a sample per frame.
pub fn predict_batch(model: &Model, batch: Vec<f32>, n: usize) -> Result<Vec<Prediction>> {
    let cfg = model.config();
    let expected = n * INPUT_CHANNELS * cfg.height * cfg.width;
    if batch.len() != expected {
        return Err(NnError::Sample {
            index: 0,
            message: format!(
                "{} values for a batch of {n}; expected {n}×{INPUT_CHANNELS}×{}×{} = {expected}",
                batch.len(),
                cfg.height,
                cfg.width
            ),
        });
    }
    if n == 0 {
        return Ok(Vec::new());
    }
    let m = model.valid();
    let device = m.devices().into_iter().next().unwrap_or_else(Device::flex);
    let x = input_tensor(batch, n, cfg.height, cfg.width, &device);
    let (boxes, presence) = m.infer(x);
    predictions(boxes, presence)
}

/// One [`Prediction`] per row of `boxes` [N, 4] and `presence` [N] (probabilities).
pub(crate) fn predictions(boxes: Tensor<2>, presence: Tensor<1>) -> Result<Vec<Prediction>> {
    let tensor_err = |e| NnError::Tensor(format!("{e:?}"));
    let boxes: Vec<f32> = boxes
        .into_data()
        .convert::<f32>()
        .try_to_vec()
        .map_err(tensor_err)?;
    let presence: Vec<f32> = presence
        .into_data()
        .convert::<f32>()
        .try_to_vec()
        .map_err(tensor_err)?;
    Ok(boxes
        .chunks(4)
        .zip(presence)
        .map(|(b, p)| Prediction {
            score: p,
            bbox: [b[0], b[1], b[2], b[3]],
        })
        .collect())
}
