//! The detector: backbone, optional cross-fusion highway and the two heads, in the four variants
//! of the paper's ablations. Every variant takes the full 6-channel tensor T (DESIGN.md §6) and
//! picks its channels itself, so data, dropout and evaluation code are the same for all.

use burn::module::Module;
use burn::tensor::activation::{sigmoid, softmax};
use burn::tensor::{Device, Tensor};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{NnError, Result};
use crate::fire::MapVisitor;
use crate::heads::{HeadConfig, MlpHead};
use crate::highway::{CrossFusionHighway, HIGHWAY_CHANNELS};
use crate::squeezenet::{LEVELS, SqueezeNet, SqueezeNetVersion};

/// Channels of the input tensor T: R, G, B, DVS+, DVS−, radar.
pub const INPUT_CHANNELS: usize = 6;

/// Which network (paper §V ablations).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    /// All 6 channels into the backbone, channels 3–5 also through the highway (the paper's model).
    #[default]
    CrossFusion,
    /// All 6 channels into the backbone, no highway.
    EarlyFusion,
    /// Channels 0–2 only.
    RgbOnly,
    /// Channels 3–4 only.
    DvsOnly,
}

impl Variant {
    /// (first channel, channel count) of T that the backbone reads.
    pub fn input_channels(self) -> (usize, usize) {
        match self {
            Variant::CrossFusion | Variant::EarlyFusion => (0, INPUT_CHANNELS),
            Variant::RgbOnly => (0, 3),
            Variant::DvsOnly => (3, 2),
        }
    }

    /// Whether the network reads the RGB channels and another sensor's (cross and early fusion):
    /// the variants whose answer an RGB fault changes without silencing it.
    pub fn fuses_rgb(self) -> bool {
        matches!(self, Variant::CrossFusion | Variant::EarlyFusion)
    }

    /// Whether the cross-fusion highway is present.
    pub fn has_highway(self) -> bool {
        self == Variant::CrossFusion
    }
}

/// Everything that fixes the network's shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// Network variant.
    #[serde(default)]
    pub variant: Variant,
    /// Backbone layout.
    #[serde(default)]
    pub squeezenet: SqueezeNetVersion,
    /// Input height in pixels.
    pub height: usize,
    /// Input width in pixels.
    pub width: usize,
    /// Head sizes (both heads).
    #[serde(default)]
    pub head: HeadConfig,
}

impl ModelConfig {
    /// The paper's model at full resolution, 6×260×346.
    pub fn paper() -> Self {
        ModelConfig {
            variant: Variant::CrossFusion,
            squeezenet: SqueezeNetVersion::V1_1,
            height: 260,
            width: 346,
            head: HeadConfig::default(),
        }
    }

    /// Spatial size of the last feature map; an error if the input is too small for the backbone.
    pub fn feature_size(&self) -> Result<[usize; 2]> {
        let sizes = self
            .squeezenet
            .level_sizes(self.height, self.width)
            .ok_or_else(|| {
                NnError::Config(format!(
                    "input {}×{} is too small for SqueezeNet {:?}",
                    self.height, self.width, self.squeezenet
                ))
            })?;
        Ok(sizes[LEVELS])
    }

    /// Checks sizes.
    pub fn validate(&self) -> Result<()> {
        self.feature_size()?;
        if self.head.reduce_channels == 0 || self.head.hidden == 0 {
            return Err(NnError::Config("head sizes must be positive".into()));
        }
        Ok(())
    }

    /// A model with weights drawn from `ChaCha8Rng::seed_from_u64(seed)` on `device`.
    pub fn init(&self, seed: u64, device: &Device) -> Result<Model> {
        self.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let extra = if self.variant.has_highway() {
            HIGHWAY_CHANNELS
        } else {
            0
        };
        let backbone = SqueezeNet::new(
            self.squeezenet,
            self.variant.input_channels().1,
            extra,
            &mut rng,
            device,
        );
        let fhw = self.feature_size()?;
        let c = backbone.out_channels();
        let box_head = MlpHead::new(self.head, c, fhw, 4, &mut rng, device);
        let presence_head = MlpHead::new(self.head, c, fhw, 2, &mut rng, device);
        Ok(Model {
            backbone,
            highway: self
                .variant
                .has_highway()
                .then(|| CrossFusionHighway::new(self.squeezenet)),
            box_head,
            presence_head,
            config: *self,
        })
    }
}

/// The detector network.
#[derive(Module, Debug)]
pub struct Model {
    /// SqueezeNet features.
    pub backbone: SqueezeNet,
    /// Cross-fusion highway (CrossFusion only).
    pub highway: Option<CrossFusionHighway>,
    /// Bounding-box head (4 sigmoid outputs).
    pub box_head: MlpHead,
    /// Presence head (2 logits: absent, present).
    pub presence_head: MlpHead,
    #[module(skip)]
    config: ModelConfig,
}

#[derive(Default)]
struct ParamCollector {
    path: Vec<String>,
    out: Vec<(String, Vec<f32>)>,
}

impl burn::module::ModuleVisitor for ParamCollector {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }
    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }
    fn visit_float<const D: usize>(&mut self, param: &burn::module::Param<Tensor<D>>) {
        let values = param
            .val()
            .into_data()
            .convert::<f32>()
            .try_into_vec()
            .unwrap_or_default();
        self.out.push((self.path.join("."), values));
    }
}

/// What a forward pass gives.
#[derive(Debug, Clone)]
pub struct ModelOutput {
    /// `[N, 4]` box (x1, y1, x2, y2), each in [0, 1].
    pub boxes: Tensor<2>,
    /// `[N, 2]` presence logits (absent, present).
    pub presence_logits: Tensor<2>,
}

impl Model {
    /// The configuration the model was built from.
    pub fn config(&self) -> &ModelConfig {
        &self.config
    }

    /// The model for training phase 2: every parameter but the presence head's stops requiring
    /// gradients, so no gradient reaches the backbone or the box head.
    pub fn freeze_for_presence(mut self) -> Self {
        self.backbone = self.backbone.no_grad();
        self.box_head = self.box_head.no_grad();
        self
    }

    /// Every float parameter as (module path, values), in module order.
    pub fn parameters(&self) -> Vec<(String, Vec<f32>)> {
        let mut c = ParamCollector::default();
        self.visit(&mut c);
        c.out
    }

    /// Last feature map `[N, C, h, w]` for the 6-channel input `[N, 6, H, W]`.
    pub fn features(&self, input: Tensor<4>) -> Tensor<4> {
        self.features_with(input, None)
    }

    /// [`Model::features`], showing `visit` every map of the backbone after its ReLU (see
    /// [`SqueezeNet::forward_traced`]).
    pub fn features_traced(&self, input: Tensor<4>, visit: &mut MapVisitor<'_>) -> Tensor<4> {
        self.features_with(input, Some(visit))
    }

    fn features_with(&self, input: Tensor<4>, visit: Option<&mut MapVisitor<'_>>) -> Tensor<4> {
        let (first, count) = self.config.variant.input_channels();
        let x = if count == INPUT_CHANNELS {
            input.clone()
        } else {
            input.clone().narrow(1, first, count)
        };
        let taps = self
            .highway
            .as_ref()
            .map(|h| h.forward(input.narrow(1, 3, HIGHWAY_CHANNELS)));
        match visit {
            Some(v) => self.backbone.forward_traced(x, taps.as_ref(), v),
            None => self.backbone.forward_fused(x, taps.as_ref()),
        }
    }

    /// Both heads on `[N, 6, H, W]`.
    pub fn forward(&self, input: Tensor<4>) -> ModelOutput {
        let f = self.features(input);
        ModelOutput {
            boxes: sigmoid(self.box_head.forward(f.clone())),
            presence_logits: self.presence_head.forward(f),
        }
    }

    /// Boxes `[N, 4]` and presence probability `[N]` (softmax of the presence logits, class 1).
    pub fn infer(&self, input: Tensor<4>) -> (Tensor<2>, Tensor<1>) {
        let out = self.forward(input);
        (out.boxes, presence_probability(out.presence_logits))
    }
}

/// P(person) per sample, [N], from the presence head's logits [N, 2] (class 1 = present): the
/// score every caller (inference, validation, export) reads.
pub fn presence_probability(logits: Tensor<2>) -> Tensor<1> {
    let n = logits.dims()[0];
    softmax(logits, 1).narrow(1, 1, 1).reshape([n])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(variant: Variant) -> ModelConfig {
        ModelConfig {
            variant,
            height: 64,
            width: 80,
            ..ModelConfig::paper()
        }
    }

    #[test]
    fn traced_features_are_the_features_and_show_every_layer_after_its_relu() {
        let device = Device::flex();
        let model = cfg(Variant::CrossFusion).init(3, &device).unwrap();
        let x = Tensor::<4>::random(
            [1, 6, 64, 80],
            burn::tensor::Distribution::Uniform(0.0, 1.0),
            &device,
        );
        let mut seen = Vec::new();
        let traced = model.features_traced(x.clone(), &mut |name, t| {
            let v: Vec<f32> = t.clone().into_data().try_to_vec().unwrap();
            assert!(v.iter().all(|a| *a >= 0.0), "{name} has negative values");
            seen.push((name.to_string(), t.dims()[1]));
        });
        let plain = model.features(x);
        let (a, b): (Vec<f32>, Vec<f32>) = (
            traced.into_data().try_to_vec().unwrap(),
            plain.into_data().try_to_vec().unwrap(),
        );
        let err = a
            .iter()
            .zip(&b)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f32::max);
        assert!(err < 1e-4, "traced and fused features differ by {err}");
        // v1.1: the 64-channel stem, then Fire 2–9 with the squeeze widths of Iandola et al.
        assert_eq!(seen.len(), 1 + 8 * 3);
        assert_eq!(seen[0], ("conv1".to_string(), 64));
        assert_eq!(seen[1], ("fire2.squeeze".to_string(), 16));
        assert_eq!(seen[24], ("fire9.expand3x3".to_string(), 256));
    }

    #[test]
    fn every_variant_gives_boxes_in_unit_range_and_probabilities() {
        let device = Device::flex();
        for v in [
            Variant::CrossFusion,
            Variant::EarlyFusion,
            Variant::RgbOnly,
            Variant::DvsOnly,
        ] {
            let model = cfg(v).init(1, &device).unwrap();
            let x = Tensor::<4>::ones([2, 6, 64, 80], &device).mul_scalar(0.5);
            let (b, p) = model.infer(x);
            assert_eq!(b.dims(), [2, 4]);
            assert_eq!(p.dims(), [2]);
            let b: Vec<f32> = b.into_data().try_to_vec().unwrap();
            let p: Vec<f32> = p.into_data().try_to_vec().unwrap();
            assert!(b.iter().all(|v| (0.0..=1.0).contains(v)), "{v:?}: {b:?}");
            assert!(p.iter().all(|v| (0.0..=1.0).contains(v)), "{v:?}: {p:?}");
        }
    }

    #[test]
    fn variants_read_only_their_channels() {
        let device = Device::flex();
        // Changing a channel a variant does not read leaves its output unchanged; changing one it
        // reads changes it.
        let base = Tensor::<4>::ones([1, 6, 64, 80], &device).mul_scalar(0.5);
        let bump = |ch: usize| {
            let mut v = vec![0.5f32; 6 * 64 * 80];
            v[ch * 64 * 80..(ch + 1) * 64 * 80]
                .iter_mut()
                .for_each(|x| *x = 1.0);
            Tensor::<4>::from_data(burn::tensor::TensorData::new(v, [1, 6, 64, 80]), &device)
        };
        let cases = [
            (Variant::RgbOnly, vec![0, 1, 2], vec![3, 4, 5]),
            (Variant::DvsOnly, vec![3, 4], vec![0, 1, 2, 5]),
            (Variant::EarlyFusion, vec![0, 3, 5], vec![]),
            (Variant::CrossFusion, vec![0, 4, 5], vec![]),
        ];
        for (v, reads, ignores) in cases {
            let model = cfg(v).init(3, &device).unwrap();
            let f0: Vec<f32> = model
                .features(base.clone())
                .into_data()
                .try_to_vec()
                .unwrap();
            for ch in reads {
                let f: Vec<f32> = model.features(bump(ch)).into_data().try_to_vec().unwrap();
                assert!(
                    f0.iter().zip(&f).any(|(a, b)| a != b),
                    "{v:?} ignores channel {ch}"
                );
            }
            for ch in ignores {
                let f: Vec<f32> = model.features(bump(ch)).into_data().try_to_vec().unwrap();
                assert_eq!(f0, f, "{v:?} reads channel {ch}");
            }
        }
    }

    #[test]
    fn highway_adds_three_channels_at_every_level() {
        let device = Device::flex();
        let model = cfg(Variant::CrossFusion).init(1, &device).unwrap();
        // The first Fire of each level takes 3 more channels than its predecessor gives.
        let first_fires = [0, 2, 4];
        let prev_out = [64, 128, 256];
        for (i, c) in first_fires.iter().zip(prev_out) {
            assert_eq!(model.backbone.fires[*i].squeeze.weight.dims()[1], c + 3);
        }
        let f = model.features(Tensor::zeros([1, 6, 64, 80], &device));
        assert_eq!(f.dims(), [1, 515, 3, 4]);
        let plain = cfg(Variant::EarlyFusion).init(1, &device).unwrap();
        assert_eq!(
            plain
                .features(Tensor::zeros([1, 6, 64, 80], &device))
                .dims(),
            [1, 512, 3, 4]
        );
    }
}
