//! Warm start: a fusion network begins from a trained RGB-only network's weights.
//!
//! A fusion network trained from scratch learns the radar column and the DVS edges first, the
//! cheapest cues to lower its box loss, and then barely learns the RGB features that an RGB-only
//! network of the same backbone learns on the same frames (the greedy learning of multi-modal
//! networks, Wu et al. 2022). Starting from the RGB-only weights is the same remedy as starting
//! a detector's backbone from ImageNet weights, as cross-fusion's original backbone was (Nobis et
//! al. 2019): the fusion network begins as the RGB-only detector and learns to add the others.
//!
//! The fusion variants read more input channels than the RGB-only one at two kinds of layer: the
//! stem (6 channels instead of 3, RGB first) and, with the highway, the first Fire of every level
//! and the heads' 1×1 reduction (the highway's 3 channels appended after the backbone's). Every
//! weight is copied where the shapes agree; where the target reads more input channels, the
//! source's weights fill the leading ones and the extra channels start at zero, so the warm-started
//! network computes exactly what its source computes until training moves those zeros.

use std::collections::HashMap;

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::tensor::{Tensor, TensorData};

use crate::error::{NnError, Result};
use crate::model::Model;

/// One parameter of the source: shape and values.
struct SourceParam {
    shape: Vec<usize>,
    values: Vec<f32>,
}

#[derive(Default)]
struct Collect {
    path: Vec<String>,
    out: HashMap<String, SourceParam>,
}

impl ModuleVisitor for Collect {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }
    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let t = param.val();
        let shape = t.dims().to_vec();
        let values = t
            .into_data()
            .convert::<f32>()
            .try_into_vec()
            .unwrap_or_default();
        self.out
            .insert(self.path.join("."), SourceParam { shape, values });
    }
}

struct Transplant {
    path: Vec<String>,
    source: HashMap<String, SourceParam>,
    error: Option<String>,
}

impl ModuleMapper for Transplant {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }
    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let name = self.path.join(".");
        let Some(src) = self.source.get(&name) else {
            self.error
                .get_or_insert_with(|| format!("the source model has no parameter {name}"));
            return param;
        };
        let target: Vec<usize> = param.val().dims().to_vec();
        match widen(&src.shape, &src.values, &target) {
            Ok(values) => param.map(|t| {
                let device = t.device();
                Tensor::from_data(TensorData::new(values, target.clone()), &device)
                    .set_require_grad(t.is_require_grad())
            }),
            Err(why) => {
                self.error.get_or_insert_with(|| format!("{name}: {why}"));
                param
            }
        }
    }
}

/// The source's values laid out in the `target` shape: the same shape is copied; a target with
/// more input channels (dimension 1, every other dimension equal) takes the source's values in
/// its leading channels and zeros in the rest.
fn widen(
    shape: &[usize],
    values: &[f32],
    target: &[usize],
) -> std::result::Result<Vec<f32>, String> {
    if values.len() != shape.iter().product::<usize>() {
        return Err(format!("{} values for shape {shape:?}", values.len()));
    }
    if shape == target {
        return Ok(values.to_vec());
    }
    let same_but_inputs = shape.len() == target.len()
        && shape.len() >= 2
        && shape[1] < target[1]
        && shape
            .iter()
            .zip(target)
            .enumerate()
            .all(|(d, (a, b))| d == 1 || a == b);
    if !same_but_inputs {
        return Err(format!(
            "shape {shape:?} cannot start a parameter of shape {target:?} (only extra input \
             channels can be added)"
        ));
    }
    let inner: usize = shape[2..].iter().product();
    let (src_row, dst_row) = (shape[1] * inner, target[1] * inner);
    let mut out = vec![0.0; target.iter().product()];
    for (dst, src) in out
        .chunks_exact_mut(dst_row)
        .zip(values.chunks_exact(src_row))
    {
        dst[..src_row].copy_from_slice(src);
    }
    Ok(out)
}

impl Model {
    /// This network with every weight taken from `source` (see the module docs): same shapes are
    /// copied, extra input channels start at zero. Both networks must share the backbone layout,
    /// the input size and the heads; `source` is typically an RGB-only network and `self` a fusion
    /// one of the same config otherwise.
    pub fn warm_started_from(self, source: &Model) -> Result<Model> {
        let (a, b) = (self.config(), source.config());
        if a.squeezenet != b.squeezenet
            || (a.height, a.width) != (b.height, b.width)
            || a.head != b.head
        {
            return Err(NnError::Config(format!(
                "warm start: the source network ({:?}, {}×{}) differs from this one ({:?}, {}×{}) \
                 in more than its input channels",
                b.squeezenet, b.height, b.width, a.squeezenet, a.height, a.width
            )));
        }
        let mut collect = Collect::default();
        source.visit(&mut collect);
        let mut t = Transplant {
            path: Vec::new(),
            source: collect.out,
            error: None,
        };
        let model = self.map(&mut t);
        match t.error {
            Some(e) => Err(NnError::Config(format!("warm start: {e}"))),
            None => Ok(model),
        }
    }
}

#[cfg(test)]
mod tests {
    use burn::tensor::{Device, Tensor};

    use super::*;
    use crate::model::{ModelConfig, Variant};

    fn cfg(variant: Variant) -> ModelConfig {
        ModelConfig {
            variant,
            height: 65,
            width: 86,
            ..ModelConfig::paper()
        }
    }

    /// A seeded input with every channel non-zero.
    fn input(n: usize) -> Tensor<4> {
        let device = Device::flex();
        let len = n * 6 * 65 * 86;
        let values: Vec<f32> = (0..len)
            .map(|i| ((i * 7919) % 1000) as f32 / 1000.0)
            .collect();
        Tensor::from_data(TensorData::new(values, [n, 6, 65, 86]), &device)
    }

    #[test]
    fn a_warm_started_fusion_network_computes_what_its_rgb_source_computes() {
        let device = Device::flex();
        let rgb = cfg(Variant::RgbOnly).init(3, &device).unwrap();
        for variant in [Variant::CrossFusion, Variant::EarlyFusion] {
            let fused = cfg(variant)
                .init(9, &device)
                .unwrap()
                .warm_started_from(&rgb)
                .unwrap();
            let x = input(2);
            let (a, b) = (rgb.forward(x.clone()), fused.forward(x));
            let diff = |p: Tensor<2>, q: Tensor<2>| {
                let d: Vec<f32> = (p - q).abs().into_data().try_to_vec().unwrap();
                d.into_iter().fold(0.0f32, f32::max)
            };
            // The DVS and radar channels are non-zero, and still change nothing: their weights
            // start at zero.
            assert!(diff(a.boxes, b.boxes) < 1e-5, "{variant:?}");
            assert!(
                diff(a.presence_logits, b.presence_logits) < 1e-4,
                "{variant:?}"
            );
        }
    }

    #[test]
    fn the_extra_input_channels_start_at_zero_and_the_rest_is_copied() {
        let w = widen(&[2, 1, 1, 2], &[1.0, 2.0, 3.0, 4.0], &[2, 3, 1, 2]).unwrap();
        assert_eq!(
            w,
            vec![1.0, 2.0, 0.0, 0.0, 0.0, 0.0, 3.0, 4.0, 0.0, 0.0, 0.0, 0.0]
        );
        assert_eq!(
            widen(&[3], &[1.0, 2.0, 3.0], &[3]).unwrap(),
            vec![1.0, 2.0, 3.0]
        );
        // Fewer channels, or a different output count, cannot be started from the source.
        assert!(widen(&[2, 3, 1, 1], &[0.0; 6], &[2, 1, 1, 1]).is_err());
        assert!(widen(&[2, 1, 1, 1], &[0.0; 2], &[3, 2, 1, 1]).is_err());
        assert!(widen(&[2, 2], &[0.0; 3], &[2, 2]).is_err());
    }

    #[test]
    fn a_network_of_another_size_is_refused() {
        let device = Device::flex();
        let rgb = ModelConfig {
            height: 130,
            width: 172,
            ..cfg(Variant::RgbOnly)
        }
        .init(0, &device)
        .unwrap();
        let err = cfg(Variant::CrossFusion)
            .init(0, &device)
            .unwrap()
            .warm_started_from(&rgb)
            .unwrap_err();
        assert!(err.to_string().contains("differs"), "{err}");
    }
}
