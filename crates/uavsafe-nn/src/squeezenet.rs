//! The SqueezeNet backbone: torchvision's `features` of `squeezenet1_0` and `squeezenet1_1`,
//! layer for layer, with a configurable number of input channels and optional extra channels
//! (the cross-fusion highway's) concatenated at the entry of every resolution level and at the end.

use burn::module::Module;
use burn::nn::conv::Conv2d;
use burn::nn::pool::{MaxPool2d, MaxPool2dConfig};
use burn::tensor::{Device, Tensor};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::fire::{Fire, FireSpec, MapVisitor, conv};

/// Which SqueezeNet layout (Iandola et al. 2016; torchvision `squeezenet1_0` / `squeezenet1_1`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum SqueezeNetVersion {
    /// v1.0: 7×7/2 stem with 96 channels, pools after Fire 4 and Fire 8.
    #[serde(rename = "1.0")]
    V1_0,
    /// v1.1: 3×3/2 stem with 64 channels, pools after Fire 3 and Fire 5 (2.4× less compute).
    #[default]
    #[serde(rename = "1.1")]
    V1_1,
}

/// Number of down-sampling max pools after the stem; each starts a resolution level.
pub const LEVELS: usize = 3;
/// Channels of the backbone's last feature map (before any highway channels).
pub const OUT_CHANNELS: usize = 512;

impl SqueezeNetVersion {
    /// Stem convolution: (output channels, kernel size); stride is 2 and padding 0 in both.
    pub fn stem(self) -> (usize, usize) {
        match self {
            SqueezeNetVersion::V1_0 => (96, 7),
            SqueezeNetVersion::V1_1 => (64, 3),
        }
    }

    /// (squeeze, expand1x1, expand3x3) of the Fire modules of each resolution level.
    pub fn stages(self) -> [&'static [(usize, usize, usize)]; LEVELS] {
        match self {
            SqueezeNetVersion::V1_0 => [
                &[(16, 64, 64), (16, 64, 64), (32, 128, 128)],
                &[
                    (32, 128, 128),
                    (48, 192, 192),
                    (48, 192, 192),
                    (64, 256, 256),
                ],
                &[(64, 256, 256)],
            ],
            SqueezeNetVersion::V1_1 => [
                &[(16, 64, 64), (16, 64, 64)],
                &[(32, 128, 128), (32, 128, 128)],
                &[
                    (48, 192, 192),
                    (48, 192, 192),
                    (64, 256, 256),
                    (64, 256, 256),
                ],
            ],
        }
    }

    /// torchvision's index in `features` of the stem (0) and of every Fire module, in order.
    pub fn torchvision_fire_indices(self) -> Vec<usize> {
        let mut out = Vec::new();
        let mut idx = 3; // 0 conv, 1 ReLU, 2 MaxPool
        for stage in self.stages() {
            for _ in stage.iter() {
                out.push(idx);
                idx += 1;
            }
            idx += 1; // the MaxPool that ends the level
        }
        out
    }

    /// Spatial size of every resolution level for an input of `height × width`: the stem's
    /// output, then the output of each of the [`LEVELS`] pools. `None` if the input is too small.
    pub fn level_sizes(self, height: usize, width: usize) -> Option<[[usize; 2]; LEVELS + 1]> {
        let (_, k) = self.stem();
        let conv = |l: usize| (l >= k).then(|| (l - k) / 2 + 1);
        let mut sizes = [[0; 2]; LEVELS + 1];
        sizes[0] = [conv(height)?, conv(width)?];
        for i in 1..=LEVELS {
            let pool = |l: usize| crate::max_pool::out_len(l, 3, 2, true);
            sizes[i] = [pool(sizes[i - 1][0])?, pool(sizes[i - 1][1])?];
        }
        Some(sizes)
    }
}

/// The `MaxPool2d(3, stride 2, ceil_mode)` that ends each SqueezeNet resolution level.
pub(crate) fn level_pool() -> MaxPool2d {
    MaxPool2dConfig::new([3, 3])
        .with_strides([2, 2])
        .with_ceil_mode(true)
        .init()
}

/// The SqueezeNet `features`: stem conv + ReLU, then per resolution level a max pool and Fire modules.
#[derive(Module, Debug)]
pub struct SqueezeNet {
    /// Stem convolution (torchvision `features.0`).
    pub conv1: Conv2d,
    /// All Fire modules in order (torchvision `features.3`, `.4`, …, skipping the pools).
    pub fires: Vec<Fire>,
    pool: MaxPool2d,
    /// Number of Fire modules in each resolution level.
    stage_lens: [usize; LEVELS],
    /// Channels concatenated at the entry of each level and at the end (0 without highway).
    extra: usize,
}

impl SqueezeNet {
    /// A backbone with seeded weights. `extra` channels (the highway's) are concatenated at the
    /// entry of every resolution level, so the first Fire of each level takes them as input.
    pub fn new(
        version: SqueezeNetVersion,
        in_channels: usize,
        extra: usize,
        rng: &mut ChaCha8Rng,
        device: &Device,
    ) -> Self {
        let (stem_out, k) = version.stem();
        let conv1 = conv(rng, [in_channels, stem_out], k, 2, 0, device);
        let mut fires = Vec::new();
        let mut channels = stem_out;
        let mut stage_lens = [0; LEVELS];
        for (level, stage) in version.stages().iter().enumerate() {
            stage_lens[level] = stage.len();
            for (j, &(squeeze, expand1x1, expand3x3)) in stage.iter().enumerate() {
                let inplanes = if j == 0 { channels + extra } else { channels };
                let spec = FireSpec {
                    inplanes,
                    squeeze,
                    expand1x1,
                    expand3x3,
                };
                fires.push(Fire::new(spec, rng, device));
                channels = spec.out_channels();
            }
        }
        SqueezeNet {
            conv1,
            fires,
            pool: level_pool(),
            stage_lens,
            extra,
        }
    }

    /// Channels of the output: 512 plus the highway's channels.
    pub fn out_channels(&self) -> usize {
        OUT_CHANNELS + self.extra
    }

    /// The plain backbone, identical to torchvision's `features(x)`.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        self.forward_fused(x, None)
    }

    /// The backbone with the highway's maps `taps[level]` (each at that level's resolution,
    /// `extra` channels) concatenated at the entry of each level and to the final output.
    pub fn forward_fused(&self, x: Tensor<4>, taps: Option<&[Tensor<4>; LEVELS]>) -> Tensor<4> {
        self.run(x, taps, None)
    }

    /// [`SqueezeNet::forward_fused`], showing `visit` every map after its ReLU: `conv1`, then
    /// each Fire's squeeze and expands by their torchvision names (`fire2.squeeze`, …; see
    /// [`Fire::forward_traced`]). For looking inside a trained network (dead channels, say);
    /// the Fire modules run as burn's convolutions, whatever the device.
    pub fn forward_traced(
        &self,
        x: Tensor<4>,
        taps: Option<&[Tensor<4>; LEVELS]>,
        visit: &mut MapVisitor<'_>,
    ) -> Tensor<4> {
        self.run(x, taps, Some(visit))
    }

    fn run(
        &self,
        x: Tensor<4>,
        taps: Option<&[Tensor<4>; LEVELS]>,
        mut visit: Option<&mut MapVisitor<'_>>,
    ) -> Tensor<4> {
        let mut x = crate::conv_op::conv2d(&self.conv1, x, true);
        if let Some(v) = visit.as_mut() {
            v("conv1", &x);
        }
        let mut fires = self.fires.iter().enumerate();
        for level in 0..LEVELS {
            x = crate::max_pool::max_pool(&self.pool, x);
            if let Some(t) = taps {
                x = Tensor::cat(vec![x, t[level].clone()], 1);
            }
            for (i, fire) in fires.by_ref().take(self.stage_lens[level]) {
                x = match visit.as_mut() {
                    // torchvision counts the Fire modules from 2.
                    Some(v) => fire.forward_traced(x, &format!("fire{}", i + 2), *v),
                    None => fire.forward(x),
                };
            }
        }
        if let Some(t) = taps {
            x = Tensor::cat(vec![x, t[LEVELS - 1].clone()], 1);
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_resolution_level_sizes() {
        // 260×346 through a 3×3/2 stem: 129×172, then 64×86, 32×43, 16×21.
        let s = SqueezeNetVersion::V1_1.level_sizes(260, 346).unwrap();
        assert_eq!(s, [[129, 172], [64, 86], [32, 43], [16, 21]]);
        // 7×7/2 stem: 127×170, then 63×85, 31×42, 15×21.
        let s = SqueezeNetVersion::V1_0.level_sizes(260, 346).unwrap();
        assert_eq!(s, [[127, 170], [63, 85], [31, 42], [15, 21]]);
        assert!(SqueezeNetVersion::V1_1.level_sizes(10, 10).is_none());
        // The published 13×13 last feature map of both versions at 224×224.
        for v in [SqueezeNetVersion::V1_0, SqueezeNetVersion::V1_1] {
            assert_eq!(v.level_sizes(224, 224).unwrap()[LEVELS], [13, 13]);
        }
    }

    #[test]
    fn torchvision_indices() {
        assert_eq!(
            SqueezeNetVersion::V1_1.torchvision_fire_indices(),
            vec![3, 4, 6, 7, 9, 10, 11, 12]
        );
        assert_eq!(
            SqueezeNetVersion::V1_0.torchvision_fire_indices(),
            vec![3, 4, 5, 7, 8, 9, 10, 12]
        );
    }
}
