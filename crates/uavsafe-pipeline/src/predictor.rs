//! The one [`Predictor`] trait: a model that gives a box and a presence score per input frame,
//! and its implementation for the burn model.

use uavsafe_eval::Prediction;
use uavsafe_nn::Model;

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

/// The burn model on its own device, through [`uavsafe_nn::predict_batch`] (inference mode, the
/// batch size checked): what the experiment runner and `uavsafe eval --model` score.
impl Predictor for Model {
    fn input_dims(&self) -> (usize, usize) {
        let c = self.config();
        (c.height, c.width)
    }

    fn predict(&mut self, batch: &[f32], n: usize) -> Result<Vec<Prediction>, PipelineError> {
        Ok(uavsafe_nn::predict_batch(self, batch.to_vec(), n)?)
    }
}
