//! The cross-fusion highway (paper Fig. 4, after Nobis et al. 2019): the DVS and radar channels
//! (3–5 of the input tensor) max-pooled alongside every down-sampling step of the backbone, one
//! map per resolution level, for concatenation to the backbone's feature maps.
//!
//! The stem convolution (stride 2) is the first down-sampling step: the highway follows it with a
//! max pool of the same kernel and stride, so both land on the same grid. The backbone has no layer
//! at the stem's resolution other than the pool that ends it, and max pooling commutes with
//! channel concatenation, so the first concatenation happens after that pool, at the entry of the
//! first Fire level; this is the same network as concatenating before it.

use burn::module::Module;
use burn::nn::pool::{MaxPool2d, MaxPool2dConfig};
use burn::tensor::Tensor;

use crate::squeezenet::{LEVELS, SqueezeNetVersion, level_pool};

/// Channels the highway carries: DVS positive, DVS negative, radar.
pub const HIGHWAY_CHANNELS: usize = 3;

/// Max pools that follow the backbone's down-sampling steps. No parameters.
#[derive(Module, Debug)]
pub struct CrossFusionHighway {
    stem: MaxPool2d,
    pool: MaxPool2d,
}

impl CrossFusionHighway {
    /// The highway that matches the backbone `version`.
    pub fn new(version: SqueezeNetVersion) -> Self {
        let (_, k) = version.stem();
        CrossFusionHighway {
            stem: MaxPool2dConfig::new([k, k]).with_strides([2, 2]).init(),
            pool: level_pool(),
        }
    }

    /// `[N, 3, H, W]` → one map per resolution level (after each of the backbone's pools).
    pub fn forward(&self, x: Tensor<4>) -> [Tensor<4>; LEVELS] {
        let pool = |p: &MaxPool2d, x| crate::max_pool::max_pool(p, x);
        let h0 = pool(&self.pool, pool(&self.stem, x));
        let h1 = pool(&self.pool, h0.clone());
        let h2 = pool(&self.pool, h1.clone());
        [h0, h1, h2]
    }
}
