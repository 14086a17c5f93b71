//! im2col for [`crate::gemm_conv`]'s training convolutions as an operation of burn's flex backend,
//! through burn's backend-extension mechanism as [`crate::max_pool`] is: one pass that writes
//! each column row from the input plane, and a backward pass (col2im) that adds each column
//! gradient back where it was read.
//!
//! burn 0.22's flex builds the same matrix from nine strided slices and a concatenation, each
//! slice copied element by element through its general strided iterator: at 6×65×86, batch 16,
//! that copy was about 6 % of a training step for the stem alone.

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::FlexTensor;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Backend, Flex, backend_extension};
use burn::tensor::{DType, Device, Tensor};
use rayon::prelude::*;

use crate::flex_tensor::{tensor, unary_backward, values};

/// Sizes of one im2col call: input `[n, c, h, w]`, a `kh × kw` kernel at `stride`, zero
/// padding `[top, left, bottom, right]`, output `ho × wo`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ColShape {
    /// Batch.
    pub n: usize,
    /// Input channels.
    pub c: usize,
    /// Input height.
    pub h: usize,
    /// Input width.
    pub w: usize,
    /// Kernel height and width.
    pub kernel: [usize; 2],
    /// Stride (rows, columns).
    pub stride: [usize; 2],
    /// Zero padding `[top, left, bottom, right]`.
    pub padding: [usize; 4],
    /// Output height.
    pub ho: usize,
    /// Output width.
    pub wo: usize,
}

impl ColShape {
    /// The shape of `x` `[n, c, h, w]` under `kernel`, `stride` and `padding`; `None` where the
    /// padded input is smaller than the kernel or a stride is zero.
    pub fn new(
        [n, c, h, w]: [usize; 4],
        kernel: [usize; 2],
        stride: [usize; 2],
        padding: [usize; 4],
    ) -> Option<Self> {
        let [top, left, bottom, right] = padding;
        let (ph, pw) = (h + top + bottom, w + left + right);
        if ph < kernel[0] || pw < kernel[1] || stride.contains(&0) {
            return None;
        }
        Some(ColShape {
            n,
            c,
            h,
            w,
            kernel,
            stride,
            padding,
            ho: (ph - kernel[0]) / stride[0] + 1,
            wo: (pw - kernel[1]) / stride[1] + 1,
        })
    }

    /// Rows of one sample's column matrix: `kh · kw · c`, ordered (kernel row, kernel column,
    /// channel).
    pub fn rows(&self) -> usize {
        self.kernel[0] * self.kernel[1] * self.c
    }

    /// The input index `(y, x)` read by output `(oy, ox)` at kernel tap `(i, j)`, or `None` in
    /// the padding.
    fn source(&self, oy: usize, ox: usize, i: usize, j: usize) -> Option<(usize, usize)> {
        let y = (oy * self.stride[0] + i).checked_sub(self.padding[0])?;
        let x = (ox * self.stride[1] + j).checked_sub(self.padding[1])?;
        (y < self.h && x < self.w).then_some((y, x))
    }

    /// The output columns `ox` whose tap at kernel column `j` reads inside the input: the run
    /// `first..end` (empty when none does).
    fn columns(&self, j: usize) -> std::ops::Range<usize> {
        let (s, left) = (self.stride[1], self.padding[1]);
        // ox·s + j ≥ left and ox·s + j < left + w.
        let first = left.saturating_sub(j).div_ceil(s);
        let end = (left + self.w).saturating_sub(j).div_ceil(s).min(self.wo);
        first.min(end)..end
    }
}

/// The column matrix `[n, kh·kw·c, ho·wo]` of `x` (`n × c × h × w`, row-major): row
/// `(i·kw + j)·c + ch` holds, for every output position, the input value under kernel tap `(i, j)`
/// of channel `ch`, 0 in the padding.
pub fn forward(p: &ColShape, x: &[f32]) -> Vec<f32> {
    assert_eq!(x.len(), p.n * p.c * p.h * p.w, "im2col: input length");
    let (plane, cols) = (p.h * p.w, p.ho * p.wo);
    let mut out = vec![0.0; p.n * p.rows() * cols];
    // One (sample, row) per task: a row is a whole strided read of one input plane.
    out.par_chunks_mut(cols.max(1))
        .enumerate()
        .for_each(|(r, row)| {
            let (sample, r) = (r / p.rows(), r % p.rows());
            let (tap, ch) = (r / p.c, r % p.c);
            let (i, j) = (tap / p.kernel[1], tap % p.kernel[1]);
            let src = &x[(sample * p.c + ch) * plane..][..plane];
            let run = p.columns(j);
            for (oy, out) in row.chunks_exact_mut(p.wo).enumerate() {
                let Some((y, x0)) = p.source(oy, run.start, i, j) else {
                    continue;
                };
                let line = &src[y * p.w..(y + 1) * p.w];
                let s = p.stride[1];
                for (o, v) in out[run.clone()]
                    .iter_mut()
                    .zip(line[x0..].iter().step_by(s))
                {
                    *o = *v;
                }
            }
        });
    out
}

/// The input gradient of [`forward`]: each column gradient added at the input element it read.
pub fn backward(p: &ColShape, grad: &[f32]) -> Vec<f32> {
    let (plane, cols) = (p.h * p.w, p.ho * p.wo);
    assert_eq!(grad.len(), p.n * p.rows() * cols, "im2col: gradient length");
    let mut dx = vec![0.0; p.n * p.c * plane];
    // One input plane per task: the taps that read it are its only writers.
    dx.par_chunks_mut(plane.max(1))
        .enumerate()
        .for_each(|(k, dx)| {
            let (sample, ch) = (k / p.c, k % p.c);
            for tap in 0..p.kernel[0] * p.kernel[1] {
                let (i, j) = (tap / p.kernel[1], tap % p.kernel[1]);
                let r = sample * p.rows() + tap * p.c + ch;
                let row = &grad[r * cols..(r + 1) * cols];
                let run = p.columns(j);
                for (oy, g) in row.chunks_exact(p.wo).enumerate() {
                    let Some((y, x0)) = p.source(oy, run.start, i, j) else {
                        continue;
                    };
                    let line = &mut dx[y * p.w..(y + 1) * p.w];
                    let s = p.stride[1];
                    for (d, v) in line[x0..].iter_mut().step_by(s).zip(&g[run.clone()]) {
                        *d += *v;
                    }
                }
            }
        });
    dx
}

/// Backends with this im2col: `x` `[n, c, h, w]` `f32`.
#[backend_extension(Flex, Autodiff)]
pub trait Im2colBackend: Backend {
    /// `[n, kh·kw·c, ho·wo]`, [`forward`]'s matrix.
    fn im2col(
        x: FloatTensor<Self>,
        kernel: [usize; 2],
        stride: [usize; 2],
        padding: [usize; 4],
    ) -> FloatTensor<Self>;
}

fn col_shape(x: &FlexTensor, kernel: [usize; 2], stride: [usize; 2], pad: [usize; 4]) -> ColShape {
    let d = x.layout().shape().to_vec();
    assert!(d.len() == 4, "im2col: 4-d input");
    ColShape::new([d[0], d[1], d[2], d[3]], kernel, stride, pad)
        .unwrap_or_else(|| panic!("im2col: input {d:?} smaller than the kernel {kernel:?}"))
}

/// The column matrix of `x` by [`forward`], with its shape.
fn run(
    x: &FlexTensor,
    kernel: [usize; 2],
    stride: [usize; 2],
    pad: [usize; 4],
) -> (FlexTensor, ColShape) {
    let x = values(x);
    let p = col_shape(&x, kernel, stride, pad);
    let out = forward(&p, x.storage::<f32>());
    (tensor(out, [p.n, p.rows(), p.ho * p.wo]), p)
}

impl Im2colBackend for Flex {
    fn im2col(
        x: FlexTensor,
        kernel: [usize; 2],
        stride: [usize; 2],
        padding: [usize; 4],
    ) -> FlexTensor {
        run(&x, kernel, stride, padding).0
    }
}

/// The graph node of one im2col call: its shape.
#[derive(Debug)]
struct Im2colNode;

impl Backward<Flex, 1> for Im2colNode {
    type State = ColShape;

    fn backward(
        self,
        ops: Ops<Self::State, 1>,
        grads: &mut Gradients,
        _checkpointer: &mut Checkpointer,
    ) {
        unary_backward(ops, grads, |p, grad| {
            tensor(backward(p, grad), [p.n, p.c, p.h, p.w])
        });
    }
}

impl<C: CheckpointStrategy> Im2colBackend for Autodiff<Flex, C> {
    fn im2col(
        x: FloatTensor<Self>,
        kernel: [usize; 2],
        stride: [usize; 2],
        padding: [usize; 4],
    ) -> FloatTensor<Self> {
        let primitive = x.primitive().clone();
        match Im2colNode
            .prepare::<C>([x.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let (out, p) = run(&primitive, kernel, stride, padding);
                prep.finish(p, out)
            }
            OpsKind::UnTracked(prep) => {
                prep.finish(Flex::im2col(primitive, kernel, stride, padding))
            }
        }
    }
}

/// `x`'s column matrix by this module's operation where `x` is an `f32` tensor on a flex device
/// (with or without autodiff); `None` elsewhere.
pub fn im2col(
    x: &Tensor<4>,
    kernel: [usize; 2],
    stride: [usize; 2],
    padding: [usize; 4],
) -> Option<Tensor<3>> {
    let ours = x.dtype() == DType::F32
        && x.device().without_autodiff() == Device::flex()
        && ColShape::new(x.dims(), kernel, stride, padding).is_some();
    ours.then(|| {
        let out = <burn::backend::Dispatch as Im2colBackend>::im2col(
            x.clone().into_dispatch(),
            kernel,
            stride,
            padding,
        );
        Tensor::from_dispatch(out)
    })
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;

    /// Shapes: the stem's (3×3/2, unpadded), a Fire expand's (3×3/1, padded), uneven padding
    /// and strides, a 7×7/2 stem, a 1×1.
    /// Input dims, kernel, stride, padding.
    type Case = ([usize; 4], [usize; 2], [usize; 2], [usize; 4]);

    const CASES: [Case; 6] = [
        ([2, 6, 13, 17], [3, 3], [2, 2], [0; 4]),
        ([1, 4, 7, 9], [3, 3], [1, 1], [1; 4]),
        ([2, 3, 8, 11], [3, 2], [2, 3], [2, 0, 1, 3]),
        ([1, 3, 20, 19], [7, 7], [2, 2], [3; 4]),
        ([2, 5, 4, 6], [1, 1], [1, 1], [0; 4]),
        ([1, 2, 3, 3], [3, 3], [3, 3], [1, 1, 2, 2]),
    ];

    fn random(rng: &mut ChaCha8Rng, n: usize) -> Vec<f32> {
        (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()
    }

    #[test]
    fn columns_hold_the_input_under_each_tap_and_zero_in_the_padding() {
        let mut rng = ChaCha8Rng::seed_from_u64(31);
        for (dims, kernel, stride, padding) in CASES {
            let p = ColShape::new(dims, kernel, stride, padding).unwrap();
            let [n, c, h, w] = dims;
            let x = random(&mut rng, n * c * h * w);
            let got = forward(&p, &x);
            // The definition: padded input at (oy·s + i, ox·s + j).
            let [top, left, ..] = padding;
            let mut want = Vec::new();
            for b in 0..n {
                for i in 0..kernel[0] {
                    for j in 0..kernel[1] {
                        for ch in 0..c {
                            for oy in 0..p.ho {
                                for ox in 0..p.wo {
                                    let y = (oy * stride[0] + i) as isize - top as isize;
                                    let xx = (ox * stride[1] + j) as isize - left as isize;
                                    let inside = (0..h as isize).contains(&y)
                                        && (0..w as isize).contains(&xx);
                                    want.push(if inside {
                                        x[((b * c + ch) * h + y as usize) * w + xx as usize]
                                    } else {
                                        0.0
                                    });
                                }
                            }
                        }
                    }
                }
            }
            assert_eq!(
                got, want,
                "{dims:?} k {kernel:?} s {stride:?} pad {padding:?}"
            );
        }
    }

    #[test]
    fn the_gradient_is_the_adjoint() {
        // <im2col(x), g> = <x, col2im(g)> for every x and g: col2im is im2col's transpose.
        let mut rng = ChaCha8Rng::seed_from_u64(32);
        for (dims, kernel, stride, padding) in CASES {
            let p = ColShape::new(dims, kernel, stride, padding).unwrap();
            let x = random(&mut rng, dims.iter().product());
            let g = random(&mut rng, p.n * p.rows() * p.ho * p.wo);
            let dot = |a: &[f32], b: &[f32]| -> f64 {
                a.iter().zip(b).map(|(a, b)| *a as f64 * *b as f64).sum()
            };
            let (lhs, rhs) = (dot(&forward(&p, &x), &g), dot(&x, &backward(&p, &g)));
            // col2im sums up to kh·kw values per element in f32.
            assert!(
                (lhs - rhs).abs() < 1e-5 * lhs.abs().max(1.0),
                "{lhs} against {rhs}"
            );
        }
    }

    #[test]
    fn a_kernel_larger_than_the_padded_input_is_refused() {
        assert!(ColShape::new([1, 1, 2, 5], [3, 3], [1, 1], [0; 4]).is_none());
        assert!(ColShape::new([1, 1, 2, 5], [3, 3], [1, 1], [1, 0, 0, 0]).is_some());
        assert!(ColShape::new([1, 1, 4, 4], [3, 3], [0, 1], [0; 4]).is_none());
    }
}
