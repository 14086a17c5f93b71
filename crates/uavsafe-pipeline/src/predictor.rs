//! The one [`Predictor`] trait: a model that gives a box and a presence score per input frame,
//! and its implementation for the burn model.

use uavsafe_eval::Prediction;
use uavsafe_nn::model::INPUT_CHANNELS;
use uavsafe_nn::{Model, TrainSample};

use crate::error::PipelineError;

/// A loaded model that scores batches of the 6-channel input tensor T (DESIGN.md §6): the burn
/// model ([`uavsafe_nn::Model`], here) and every inference engine of uavsafe-deploy.
pub trait Predictor {
    /// (height, width) of the input the model takes.
    fn input_dims(&self) -> (usize, usize);

    /// Predictions for the `n` samples of `batch` (NCHW f32, 6 channels of
    /// [`Predictor::input_dims`] each), in order: presence score in [0, 1] and box.
    fn predict(&mut self, batch: &[f32], n: usize) -> Result<Vec<Prediction>, PipelineError>;
}

impl<P: Predictor + ?Sized> Predictor for &mut P {
    fn input_dims(&self) -> (usize, usize) {
        (**self).input_dims()
    }

    fn predict(&mut self, batch: &[f32], n: usize) -> Result<Vec<Prediction>, PipelineError> {
        (**self).predict(batch, n)
    }
}

impl<P: Predictor + ?Sized> Predictor for Box<P> {
    fn input_dims(&self) -> (usize, usize) {
        (**self).input_dims()
    }

    fn predict(&mut self, batch: &[f32], n: usize) -> Result<Vec<Prediction>, PipelineError> {
        (**self).predict(batch, n)
    }
}

/// The burn model on its own device, through [`uavsafe_nn::predict`] (inference mode, the checks
/// of [`TrainSample::check`]): what the experiment runner and `uavsafe eval --model` score.
impl Predictor for Model {
    fn input_dims(&self) -> (usize, usize) {
        let c = self.config();
        (c.height, c.width)
    }

    fn predict(&mut self, batch: &[f32], n: usize) -> Result<Vec<Prediction>, PipelineError> {
        let (height, width) = Predictor::input_dims(self);
        let size = INPUT_CHANNELS * height * width;
        if batch.len() != n * size {
            return Err(PipelineError::Input(format!(
                "{} values for batch {n}; expected {n}×{INPUT_CHANNELS}×{height}×{width} = {}",
                batch.len(),
                n * size
            )));
        }
        let samples: Vec<TrainSample> = batch
            .chunks_exact(size.max(1))
            .map(|t| TrainSample {
                tensor: t.to_vec(),
                height,
                width,
                // Labels are not read by inference.
                present: false,
                bbox: [0.0; 4],
            })
            .collect();
        let preds = uavsafe_nn::predict(self, &samples)?;
        Ok(preds
            .into_iter()
            .map(|p| Prediction {
                score: p.presence,
                bbox: p.bbox,
            })
            .collect())
    }
}
