//! Convolutions written as matrix products (im2col by slicing, then one batched matmul) for
//! training.
//!
//! burn 0.22's autodiff takes a convolution's weight gradient as a second convolution with batch
//! and channels swapped, whose kernel is the whole output-gradient map (`conv2d_weight_backward`
//! in burn-backend; neither flex nor tch overrides it). That is a poor shape for im2col + gemm:
//! on this network the backward pass took 1.4–1.5 s of a 2.3 s step (batch 16, 6×260×346, flex,
//! 2 threads). Written as `weight · im2col(x)`, the same function's gradients are plain matrix
//! products. The forward values are the same convolution, summed in another order.
//!
//! [`conv2d`] takes this path only while the weight is tracked by autodiff (training); inference
//! and ONNX export keep burn's `Conv2d`, so exported graphs still contain `Conv` nodes. On flex the
//! column matrix is [`crate::im2col`]'s operation; elsewhere strided slices and a concatenation.

use burn::nn::PaddingConfig2d;
use burn::nn::conv::Conv2d;
use burn::tensor::ops::PadMode;
use burn::tensor::{Device, Tensor, s};

/// `conv.forward(x)`, as a matrix product where [`takes_matmul_path`] says so.
pub fn conv2d(conv: &Conv2d, x: Tensor<4>) -> Tensor<4> {
    match explicit_padding(conv) {
        Some(padding) if takes_matmul_path(conv, &x.device()) => matmul_conv(
            x,
            conv.weight.val(),
            conv.bias.as_ref().map(|b| b.val()),
            conv.stride,
            padding,
        ),
        _ => conv.forward(x),
    }
}

/// Whether [`conv2d`] writes `conv` as a matrix product on `device`: only while its weight is
/// tracked by autodiff (training), for groups 1, dilation 1 and explicit padding, and where that
/// was measured to be faster (batch 16, 6×260×346, 2 threads): 1×1 stride-1 convolutions (Fire
/// squeeze and expand1×1, the heads' reduce) and strided ones (the stem) on every backend; 3×3
/// stride-1 ones (Fire expand3×3) everywhere but on flex, where nine slices and a concatenation
/// cost more than they save (7.5 against 7.8 samples/s; on tch 13.9 against 12.9).
pub fn takes_matmul_path(conv: &Conv2d, device: &Device) -> bool {
    let pointwise = conv.kernel_size == [1, 1] && conv.stride == [1, 1];
    let strided = conv.stride != [1, 1];
    explicit_padding(conv).is_some()
        && conv.weight.val().is_require_grad()
        && conv.groups == 1
        && conv.dilation == [1, 1]
        && (pointwise || strided || device.clone().without_autodiff() != Device::flex())
}

/// `[top, left, bottom, right]`; `None` for `Same`, which depends on the input size.
pub(crate) fn explicit_padding(conv: &Conv2d) -> Option<[usize; 4]> {
    match conv.padding {
        PaddingConfig2d::Valid => Some([0; 4]),
        PaddingConfig2d::Explicit(top, left, bottom, right) => Some([top, left, bottom, right]),
        PaddingConfig2d::Same => None,
    }
}

/// Cross-correlation of `x` `[N, C, H, W]` with `weight` `[O, C, kh, kw]`, padding
/// `[top, left, bottom, right]`, as `weight · im2col(x)`.
pub fn matmul_conv(
    x: Tensor<4>,
    weight: Tensor<4>,
    bias: Option<Tensor<1>>,
    stride: [usize; 2],
    padding: [usize; 4],
) -> Tensor<4> {
    let [n, c, h, w] = x.dims();
    let [o, _, kh, kw] = weight.dims();
    let [top, left, bottom, right] = padding;
    let ho = (h + top + bottom - kh) / stride[0] + 1;
    let wo = (w + left + right - kw) / stride[1] + 1;
    let cols = if kh == 1 && kw == 1 && stride == [1, 1] && padding == [0; 4] {
        x.reshape([n, c, h * w])
    } else if let Some(cols) = crate::im2col::im2col(&x, [kh, kw], stride, padding) {
        cols
    } else {
        let x = if padding == [0; 4] {
            x
        } else {
            x.pad((left, right, top, bottom), PadMode::Constant(0.0))
        };
        let mut taps = Vec::with_capacity(kh * kw);
        for i in 0..kh {
            for j in 0..kw {
                let rows = i..i + stride[0] * (ho - 1) + 1;
                let columns = j..j + stride[1] * (wo - 1) + 1;
                let (sh, sw) = (stride[0] as isize, stride[1] as isize);
                taps.push(x.clone().slice(s![.., .., rows; sh, columns; sw]));
            }
        }
        // Rows ordered (i, j, channel), matching the permuted weight below.
        Tensor::cat(taps, 1).reshape([n, kh * kw * c, ho * wo])
    };
    let weight = weight.permute([0, 2, 3, 1]).reshape([1, o, kh * kw * c]);
    let y = weight.matmul(cols);
    let y = match bias {
        Some(b) => y + b.reshape([1, o, 1]),
        None => y,
    };
    y.reshape([n, o, ho, wo])
}

#[cfg(test)]
mod tests {
    use burn::nn::conv::Conv2dConfig;
    use burn::tensor::{Distribution, Int, Tolerance};

    use super::*;

    fn layer(
        kernel: usize,
        stride: usize,
        padding: usize,
        channels: [usize; 2],
        device: &Device,
    ) -> Conv2d {
        Conv2dConfig::new(channels, [kernel, kernel])
            .with_stride([stride, stride])
            .with_padding(PaddingConfig2d::Explicit(
                padding, padding, padding, padding,
            ))
            .init(device)
    }

    /// [`matmul_conv`] with `conv`'s parameters.
    fn as_matmul(conv: &Conv2d, x: Tensor<4>) -> Tensor<4> {
        matmul_conv(
            x,
            conv.weight.val(),
            conv.bias.as_ref().map(|b| b.val()),
            conv.stride,
            explicit_padding(conv).unwrap(),
        )
    }

    /// The matrix-product form gives the values of burn's convolution.
    fn check(kernel: usize, stride: usize, padding: usize, channels: [usize; 2], hw: [usize; 2]) {
        let device = Device::default();
        let conv = layer(kernel, stride, padding, channels, &device);
        let x = Tensor::<4>::random(
            [2, channels[0], hw[0], hw[1]],
            Distribution::Normal(0.0, 1.0),
            &device,
        );
        let reference = conv.forward(x.clone());
        let ours = as_matmul(&conv, x);
        assert_eq!(reference.dims(), ours.dims());
        ours.into_data()
            .assert_approx_eq::<f32>(&reference.into_data(), Tolerance::absolute(1e-4));
    }

    #[test]
    fn pointwise_matches_conv() {
        check(1, 1, 0, [5, 7], [6, 9]);
    }

    #[test]
    fn three_by_three_padded_matches_conv() {
        check(3, 1, 1, [4, 6], [7, 10]);
    }

    #[test]
    fn strided_unpadded_matches_conv() {
        check(3, 2, 0, [3, 8], [11, 14]);
    }

    #[test]
    fn strided_seven_by_seven_matches_conv() {
        check(7, 2, 0, [3, 4], [17, 20]);
    }

    /// Gradients with respect to input, weight and bias equal those of burn's convolution.
    #[test]
    fn gradients_match_burns_convolution() {
        let device = Device::flex().autodiff();
        for (kernel, stride, padding) in [(1, 1, 0), (3, 1, 1), (3, 2, 0)] {
            let conv = layer(kernel, stride, padding, [3, 5], &device);
            let x = Tensor::<4>::random([2, 3, 9, 11], Distribution::Normal(0.0, 1.0), &device);
            let grads = |y: Tensor<4>, x: &Tensor<4>| {
                // A loss whose gradient differs per output element.
                let numel = y.shape().num_elements() as i64;
                let weights: Tensor<4> = Tensor::<1, Int>::arange(0..numel, &y.device())
                    .float()
                    .sin()
                    .reshape(y.dims());
                let g = (y * weights).sum().backward();
                [
                    x.grad(&g).unwrap(),
                    conv.weight.val().grad(&g).unwrap().reshape([-1, 1, 1, 1]),
                    conv.bias
                        .as_ref()
                        .unwrap()
                        .val()
                        .grad(&g)
                        .unwrap()
                        .reshape([-1, 1, 1, 1]),
                ]
            };
            let xa = x.clone().require_grad();
            let reference = grads(conv.forward(xa.clone()), &xa);
            let xb = x.require_grad();
            let ours = grads(as_matmul(&conv, xb.clone()), &xb);
            for (a, b) in reference.into_iter().zip(ours) {
                let scale = a.clone().abs().max().into_scalar::<f32>().max(1.0);
                b.into_data()
                    .assert_approx_eq::<f32>(&a.into_data(), Tolerance::absolute(1e-4 * scale));
            }
        }
    }

    /// The path is taken for trainable weights only (never in inference or export), for 1×1 and
    /// strided layers, and for 3×3 stride-1 layers except on flex.
    #[test]
    fn matmul_path_only_while_training_and_where_measured_faster() {
        let train = Device::flex().autodiff();
        let infer = Device::flex();
        for (kernel, stride, padding, on_flex) in [
            (1, 1, 0, true),
            (3, 2, 0, true),
            (7, 2, 0, true),
            (3, 1, 1, false),
        ] {
            let trainable = layer(kernel, stride, padding, [3, 5], &train);
            assert_eq!(
                takes_matmul_path(&trainable, &train),
                on_flex,
                "{kernel}×{kernel}/{stride}"
            );
            let frozen = layer(kernel, stride, padding, [3, 5], &infer);
            assert!(
                !takes_matmul_path(&frozen, &infer),
                "{kernel}×{kernel}/{stride} in inference"
            );
        }
        let same = Conv2dConfig::new([3, 5], [1, 1])
            .with_padding(PaddingConfig2d::Same)
            .init(&train);
        assert!(!takes_matmul_path(&same, &train));
    }
}
