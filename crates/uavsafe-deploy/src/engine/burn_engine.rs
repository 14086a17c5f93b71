//! The burn flex engine: the checkpoint's model, run as in training code.

use std::path::Path;

use burn::tensor::{Device, Tensor, TensorData};
use uavsafe_nn::Model;

use super::{Engine, EngineOutput, check_input};
use crate::error::DeployError;

/// A checkpoint run by burn's flex CPU backend.
pub struct BurnEngine {
    model: Model,
    device: Device,
}

impl BurnEngine {
    /// Loads the checkpoint at `path` (see `uavsafe_nn::checkpoint::resolve`).
    pub fn open(path: &Path) -> Result<Self, DeployError> {
        let device = Device::flex();
        let model = uavsafe_nn::load_model(path, &device)?;
        Ok(BurnEngine { model, device })
    }

    /// Wraps a model already in memory.
    pub fn from_model(model: Model, device: Device) -> Self {
        BurnEngine { model, device }
    }
}

impl Engine for BurnEngine {
    fn name(&self) -> &'static str {
        "burn-flex"
    }

    fn input_dims(&self) -> (usize, usize) {
        let c = self.model.config();
        (c.height, c.width)
    }

    fn infer(&mut self, input: &[f32], batch: usize) -> Result<EngineOutput, DeployError> {
        let (h, w) = self.input_dims();
        check_input(input, batch, (h, w))?;
        let x = Tensor::<4>::from_data(
            TensorData::new(
                input.to_vec(),
                [batch, uavsafe_nn::model::INPUT_CHANNELS, h, w],
            ),
            &self.device,
        );
        let (b, p) = self.model.infer(x);
        let b: Vec<f32> = b
            .into_data()
            .convert::<f32>()
            .try_into_vec::<f32>()
            .map_err(|e| DeployError::Input(format!("{e:?}")))?;
        let p: Vec<f32> = p
            .into_data()
            .convert::<f32>()
            .try_into_vec::<f32>()
            .map_err(|e| DeployError::Input(format!("{e:?}")))?;
        Ok(EngineOutput {
            boxes: b
                .chunks_exact(4)
                .map(|c| [c[0], c[1], c[2], c[3]])
                .collect(),
            presence: p,
        })
    }
}
