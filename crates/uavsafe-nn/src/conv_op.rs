//! A convolution with bias and optional ReLU as one operation of burn's flex backend
//! ([`crate::conv_kernel`]), for inference: `Flex` only, so a tensor tracked by autodiff keeps
//! [`crate::gemm_conv`]'s path, whose gradients are burn's.

use burn::backend::flex::FlexTensor;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Flex, backend_extension};
use burn::nn::conv::Conv2d;
use burn::tensor::activation::relu;
use burn::tensor::{DType, Device, Tensor};

use crate::conv_kernel::{self, ConvShape};
use crate::flex_tensor::{tensor, values};

/// Backends with a fused convolution: `x` `[n, c, h, w]`, `weight` `[o, c, kh, kw]`, `bias` `[o]`,
/// all `f32`; groups and dilation 1.
#[backend_extension(Flex)]
pub trait ConvBackend: Backend {
    /// `[n, o, oh, ow]`: the convolution plus bias, ReLU applied if `relu`.
    #[allow(clippy::too_many_arguments)]
    fn conv2d_bias(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        stride_h: usize,
        stride_w: usize,
        pad_top_left: [usize; 2],
        pad_bottom_right: [usize; 2],
        relu: bool,
    ) -> FloatTensor<Self>;
}

impl ConvBackend for Flex {
    fn conv2d_bias(
        x: FlexTensor,
        weight: FlexTensor,
        bias: FlexTensor,
        stride_h: usize,
        stride_w: usize,
        pad_top_left: [usize; 2],
        pad_bottom_right: [usize; 2],
        relu: bool,
    ) -> FlexTensor {
        let (x, weight, bias) = (values(&x), values(&weight), values(&bias));
        let d = x.layout().shape().to_vec();
        let wd = weight.layout().shape().to_vec();
        assert!(
            d.len() == 4 && wd.len() == 4 && wd[1] == d[1],
            "conv op: input {d:?} and weight {wd:?}"
        );
        let shape = ConvShape {
            n: d[0],
            c: d[1],
            h: d[2],
            w: d[3],
            o: wd[0],
            kernel: [wd[2], wd[3]],
            stride: [stride_h, stride_w],
            padding: [
                pad_top_left[0],
                pad_top_left[1],
                pad_bottom_right[0],
                pad_bottom_right[1],
            ],
        };
        let [oh, ow] = shape
            .out_hw()
            .unwrap_or_else(|| panic!("conv op: input {d:?} smaller than the kernel {wd:?}"));
        let out = conv_kernel::forward(
            &shape,
            x.storage::<f32>(),
            weight.storage::<f32>(),
            bias.storage::<f32>(),
            relu,
        );
        tensor(out, [shape.n, shape.o, oh, ow])
    }
}

/// `relu(conv.forward(x))` (or without the ReLU): on a flex device without autodiff, with an
/// `f32` input, a bias, groups and dilation 1 and explicit padding, this module's operation;
/// elsewhere [`crate::gemm_conv::conv2d`].
pub fn conv2d(conv: &Conv2d, x: Tensor<4>, with_relu: bool) -> Tensor<4> {
    // Device equality ignores autodiff, so it is asked for apart.
    let ours = x.device() == Device::flex()
        && !x.is_autodiff()
        && !conv.weight.val().is_autodiff()
        && x.dtype() == DType::F32
        && conv.groups == 1
        && conv.dilation == [1, 1];
    let padding = crate::gemm_conv::explicit_padding(conv);
    let (true, Some([top, left, bottom, right]), Some(bias)) = (ours, padding, conv.bias.as_ref())
    else {
        let y = crate::gemm_conv::conv2d(conv, x);
        return if with_relu { relu(y) } else { y };
    };
    let out = <burn::backend::Dispatch as ConvBackend>::conv2d_bias(
        x.into_dispatch(),
        conv.weight.val().into_dispatch(),
        bias.val().into_dispatch(),
        conv.stride[0],
        conv.stride[1],
        [top, left],
        [bottom, right],
        with_relu,
    );
    Tensor::from_dispatch(out)
}

#[cfg(test)]
mod tests {
    use burn::nn::PaddingConfig2d;
    use burn::nn::conv::Conv2dConfig;
    use burn::tensor::{Distribution, Tolerance};

    use super::*;

    /// The operation gives burn's own convolution (and ReLU) on the stem's and the heads' shapes.
    #[test]
    fn gives_the_values_of_burns_convolution() {
        let device = Device::flex();
        let cases = [
            ([6, 64], 3, 2, 0, [2, 6, 33, 41]),
            ([515, 16], 1, 1, 0, [1, 515, 4, 5]),
            ([4, 8], 3, 1, 1, [1, 4, 10, 12]),
            ([3, 5], 7, 2, 3, [2, 3, 20, 19]),
        ];
        for (channels, k, stride, pad, dims) in cases {
            let conv = Conv2dConfig::new(channels, [k, k])
                .with_stride([stride, stride])
                .with_padding(PaddingConfig2d::Explicit(pad, pad, pad, pad))
                .init(&device);
            let x = Tensor::<4>::random(dims, Distribution::Normal(0.0, 1.0), &device);
            for with_relu in [false, true] {
                let want = conv.forward(x.clone());
                let want = if with_relu { relu(want) } else { want };
                let got = conv2d(&conv, x.clone(), with_relu);
                assert_eq!(got.dims(), want.dims());
                got.into_data()
                    .assert_approx_eq::<f32>(&want.into_data(), Tolerance::rel_abs(1e-4, 1e-4));
            }
        }
    }

    /// On an autodiff device the operation is not taken, so gradients still flow.
    #[test]
    fn autodiff_keeps_burns_gradients() {
        let device = Device::flex().autodiff();
        let conv = Conv2dConfig::new([2, 3], [3, 3])
            .with_stride([2, 2])
            .init(&device);
        let x = Tensor::<4>::random([1, 2, 9, 9], Distribution::Normal(0.0, 1.0), &device)
            .require_grad();
        let grads = conv2d(&conv, x.clone(), true).sum().backward();
        assert!(x.grad(&grads).is_some());
    }
}
