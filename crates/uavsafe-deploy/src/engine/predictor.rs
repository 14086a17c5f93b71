//! Every engine, as `dyn Engine`, a [`Predictor`] of the pipeline crate, so that `uavsafe eval --onnx` runs the
//! same prediction loop as `uavsafe eval --model` and the experiment runner.

use uavsafe_eval::Prediction;
use uavsafe_pipeline::{PipelineError, Predictor};

use super::{Engine, EngineOutput};

impl EngineOutput {
    /// One [`Prediction`] per sample: the presence probability as the score, and the box.
    pub fn predictions(&self) -> Vec<Prediction> {
        self.boxes
            .iter()
            .zip(&self.presence)
            .map(|(b, p)| Prediction {
                score: *p,
                bbox: *b,
            })
            .collect()
    }
}

/// [`Engine::infer`] as [`Predictor::predict`], for every engine behind `dyn Engine`; a
/// [`crate::DeployError`] travels boxed in [`PipelineError::Predictor`] (`DeployError`'s
/// `From<PipelineError>` unboxes it).
impl Predictor for dyn Engine + '_ {
    fn input_dims(&self) -> (usize, usize) {
        Engine::input_dims(self)
    }

    fn predict(&mut self, batch: &[f32], n: usize) -> Result<Vec<Prediction>, PipelineError> {
        self.infer(batch, n)
            .map(|out| out.predictions())
            .map_err(PipelineError::predictor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn engine_output_becomes_one_prediction_per_sample() {
        let out = EngineOutput {
            boxes: vec![[0.1, 0.2, 0.3, 0.4], [0.5, 0.6, 0.7, 0.8]],
            presence: vec![0.25, 0.75],
        };
        let p = out.predictions();
        assert_eq!(p.len(), 2);
        assert_eq!(p[1].score, 0.75);
        assert_eq!(p[1].bbox, [0.5, 0.6, 0.7, 0.8]);
    }

    #[test]
    fn an_engine_error_comes_back_as_itself() {
        let e = crate::DeployError::Input("x".into());
        let back: crate::DeployError = PipelineError::predictor(e).into();
        assert!(matches!(back, crate::DeployError::Input(m) if m == "x"));
    }
}
