//! The two MLP heads on the last feature map (paper Fig. 4): a 1×1 convolution that reduces the
//! channels while keeping the spatial layout (a box needs to know *where*), flatten, Linear, ReLU,
//! Linear. The box head ends in 4 sigmoids (x1, y1, x2, y2 in [0, 1]), the presence head in 2
//! logits (absent, present) that a softmax turns into probabilities at inference.

use burn::module::Module;
use burn::nn::conv::Conv2d;
use burn::nn::{Initializer, Linear, LinearConfig};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::fire::conv;
use crate::init;

/// Sizes of a head.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HeadConfig {
    /// Channels after the 1×1 reduction.
    pub reduce_channels: usize,
    /// Width of the hidden Linear layer.
    pub hidden: usize,
}

impl Default for HeadConfig {
    fn default() -> Self {
        HeadConfig {
            reduce_channels: 16,
            hidden: 128,
        }
    }
}

/// 1×1 conv + ReLU → flatten → Linear → ReLU → Linear.
#[derive(Module, Debug)]
pub struct MlpHead {
    /// Channel reduction.
    pub reduce: Conv2d,
    /// Hidden layer.
    pub fc1: Linear,
    /// Output layer.
    pub fc2: Linear,
}

fn linear(rng: &mut ChaCha8Rng, d_in: usize, d_out: usize, last: bool, device: &Device) -> Linear {
    let mut l = LinearConfig::new(d_in, d_out)
        .with_initializer(Initializer::Zeros)
        .init(device);
    l.weight = if last {
        // torch's default Linear bound, 1/sqrt(fan_in): small initial outputs.
        init::uniform(rng, [d_in, d_out], 1.0 / (d_in as f32).sqrt(), device)
    } else {
        init::he_uniform(rng, [d_in, d_out], d_in, device)
    };
    l.bias = Some(init::zeros(d_out, device));
    l
}

impl MlpHead {
    /// A head over a `[N, in_channels, feature_hw[0], feature_hw[1]]` map with `outputs` outputs.
    pub fn new(
        cfg: HeadConfig,
        in_channels: usize,
        feature_hw: [usize; 2],
        outputs: usize,
        rng: &mut ChaCha8Rng,
        device: &Device,
    ) -> Self {
        let flat = cfg.reduce_channels * feature_hw[0] * feature_hw[1];
        MlpHead {
            reduce: conv(rng, [in_channels, cfg.reduce_channels], 1, 1, 0, device),
            fc1: linear(rng, flat, cfg.hidden, false, device),
            fc2: linear(rng, cfg.hidden, outputs, true, device),
        }
    }

    /// Raw outputs `[N, outputs]` (no final activation).
    pub fn forward(&self, features: Tensor<4>) -> Tensor<2> {
        let x = crate::conv_op::conv2d(&self.reduce, features, true);
        let x: Tensor<2> = x.flatten(1, 3);
        self.fc2.forward(relu(self.fc1.forward(x)))
    }
}
