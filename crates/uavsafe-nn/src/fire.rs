//! The Fire module of SqueezeNet (Iandola et al. 2016): a 1×1 "squeeze" convolution followed by
//! parallel 1×1 and 3×3 "expand" convolutions whose outputs are concatenated, each with a ReLU.

use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{Initializer, PaddingConfig2d};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor};
use rand_chacha::ChaCha8Rng;

use crate::gemm_conv::conv2d;
use crate::init;

/// What sees the maps of a traced forward pass: a layer's name and its output after the ReLU.
pub type MapVisitor<'a> = dyn FnMut(&str, &Tensor<4>) + 'a;

/// Channel counts of one Fire module, in torchvision's order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FireSpec {
    /// Input channels.
    pub inplanes: usize,
    /// Output channels of the squeeze 1×1 convolution.
    pub squeeze: usize,
    /// Output channels of the 1×1 expand convolution.
    pub expand1x1: usize,
    /// Output channels of the 3×3 expand convolution.
    pub expand3x3: usize,
}

impl FireSpec {
    /// Output channels: the two expand branches concatenated.
    pub fn out_channels(&self) -> usize {
        self.expand1x1 + self.expand3x3
    }
}

/// A Fire module. Field names match torchvision's so that weights map one to one.
#[derive(Module, Debug)]
pub struct Fire {
    /// 1×1 squeeze convolution.
    pub squeeze: Conv2d,
    /// 1×1 expand convolution.
    pub expand1x1: Conv2d,
    /// 3×3 expand convolution, padding 1.
    pub expand3x3: Conv2d,
}

pub(crate) fn conv(
    rng: &mut ChaCha8Rng,
    channels: [usize; 2],
    kernel: usize,
    stride: usize,
    padding: usize,
    device: &Device,
) -> Conv2d {
    let mut c = Conv2dConfig::new(channels, [kernel, kernel])
        .with_stride([stride, stride])
        .with_padding(PaddingConfig2d::Explicit(
            padding, padding, padding, padding,
        ))
        .with_initializer(Initializer::Zeros)
        .init(device);
    c.weight = init::he_uniform(
        rng,
        [channels[1], channels[0], kernel, kernel],
        channels[0] * kernel * kernel,
        device,
    );
    c.bias = Some(init::zeros(channels[1], device));
    c
}

impl Fire {
    /// A Fire module with seeded He-uniform weights and zero biases.
    pub fn new(spec: FireSpec, rng: &mut ChaCha8Rng, device: &Device) -> Self {
        Fire {
            squeeze: conv(rng, [spec.inplanes, spec.squeeze], 1, 1, 0, device),
            expand1x1: conv(rng, [spec.squeeze, spec.expand1x1], 1, 1, 0, device),
            expand3x3: conv(rng, [spec.squeeze, spec.expand3x3], 3, 1, 1, device),
        }
    }

    /// `[N, inplanes, H, W]` → `[N, expand1x1 + expand3x3, H, W]`: on a flex device one
    /// operation of the backend ([`crate::fire_op`]), elsewhere burn's convolutions.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        if self.takes_fire_op(&x) {
            let wb = |c: &Conv2d| {
                let b = c.bias.as_ref().expect("takes_fire_op checked the biases");
                (c.weight.val(), b.val())
            };
            return crate::fire_op::fire(
                x,
                wb(&self.squeeze),
                wb(&self.expand1x1),
                wb(&self.expand3x3),
            );
        }
        self.forward_composed(x)
    }

    /// [`Fire::forward`] as burn's convolutions, ReLUs and a concatenation on every backend.
    pub fn forward_composed(&self, x: Tensor<4>) -> Tensor<4> {
        self.forward_traced(x, "", &mut |_, _| {})
    }

    /// [`Fire::forward_composed`], showing `visit` each of its maps after its ReLU, named
    /// `{name}.squeeze`, `{name}.expand1x1` and `{name}.expand3x3`.
    pub fn forward_traced(
        &self,
        x: Tensor<4>,
        name: &str,
        visit: &mut MapVisitor<'_>,
    ) -> Tensor<4> {
        let s = relu(conv2d(&self.squeeze, x));
        visit(&format!("{name}.squeeze"), &s);
        let a = relu(conv2d(&self.expand1x1, s.clone()));
        visit(&format!("{name}.expand1x1"), &a);
        let b = relu(conv2d(&self.expand3x3, s));
        visit(&format!("{name}.expand3x3"), &b);
        Tensor::cat(vec![a, b], 1)
    }

    /// Whether [`Fire::forward`] runs as the flex backend's Fire operation: an `f32` input on a
    /// flex device (with or without autodiff) and the layers the operation computes (1×1 squeeze
    /// and expand, 3×3 expand with padding 1, stride 1, biases).
    pub fn takes_fire_op(&self, x: &Tensor<4>) -> bool {
        let plain = |c: &Conv2d, k: usize, pad: usize| {
            c.kernel_size == [k, k]
                && c.stride == [1, 1]
                && c.dilation == [1, 1]
                && c.groups == 1
                && c.bias.is_some()
                && crate::gemm_conv::explicit_padding(c) == Some([pad; 4])
        };
        x.device().without_autodiff() == Device::flex()
            && x.dtype() == burn::tensor::DType::F32
            && plain(&self.squeeze, 1, 0)
            && plain(&self.expand1x1, 1, 0)
            && plain(&self.expand3x3, 3, 1)
    }
}
