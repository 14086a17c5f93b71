//! Max pooling without padding (SqueezeNet's 3×3, stride 2, ceil mode; the highway's stem pool) as
//! an operation of burn's flex backend, through burn's backend-extension mechanism as
//! [`crate::fire_op`] is: a separable, branch-free pass per plane that keeps each window's argmax,
//! and a backward pass that adds each output gradient at its argmax; without autodiff (inference)
//! a pass that keeps the values only. burn 0.22's flex pool walks
//! every window through its general 3-D path with a data-dependent branch per comparison.
//!
//! The value is torch's: the window is clipped to the input, a NaN in it wins, ties go to the
//! first maximum in row-major order.

use std::sync::Arc;

use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::FlexTensor;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Backend, Flex, backend_extension};
use burn::nn::PaddingConfig2d;
use burn::nn::pool::MaxPool2d;
use burn::tensor::{DType, Device, Tensor};
use rayon::prelude::*;

use crate::flex_tensor::{tensor, unary_backward, values};

/// Output length of a window of `k` at stride `s` over `l` values without padding; in ceil mode a
/// last partial window counts unless it would start past the input (torch's rule). `None` when
/// not even one window fits.
pub fn out_len(l: usize, k: usize, s: usize, ceil: bool) -> Option<usize> {
    if l < k || s == 0 {
        return None;
    }
    let mut out = if ceil {
        (l - k).div_ceil(s)
    } else {
        (l - k) / s
    } + 1;
    if ceil && (out - 1) * s >= l {
        out -= 1;
    }
    Some(out)
}

/// Sizes of one pooling call.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PoolShape {
    /// Planes (batch × channels).
    pub planes: usize,
    /// Input height.
    pub h: usize,
    /// Input width.
    pub w: usize,
    /// Window side.
    pub k: usize,
    /// Stride.
    pub s: usize,
    /// Output height ([`out_len`] of `h`).
    pub oh: usize,
    /// Output width ([`out_len`] of `w`).
    pub ow: usize,
}

/// The max of every window of `x` (`planes × h × w`) and where in its plane it was. Separable:
/// each input row's maximum over every window's columns first, then over the window's rows, in
/// row-major order with strict comparisons, so the first maximum wins as in one scan. The
/// comparisons are selects, not branches: on real activations a branch here is mispredicted
/// about half the time, which cost more than the arithmetic. A plane with a NaN takes
/// [`plane_with_nan`], where the first NaN of a window wins (torch's rule).
pub fn forward(p: &PoolShape, x: &[f32]) -> (Vec<f32>, Vec<u32>) {
    assert_eq!(x.len(), p.planes * p.h * p.w, "max pool: input length");
    assert!(p.h * p.w <= u32::MAX as usize, "max pool: plane too large");
    let (op, ip) = (p.oh * p.ow, p.h * p.w);
    let mut out = vec![0.0; p.planes * op];
    let mut arg = vec![0u32; p.planes * op];
    out.par_chunks_mut(op.max(1))
        .zip(arg.par_chunks_mut(op.max(1)))
        .zip(x.par_chunks(ip.max(1)))
        .for_each_init(
            || (vec![0.0f32; p.h * p.ow], vec![0u32; p.h * p.ow]),
            |(row_max, row_arg), ((out, arg), x)| {
                // A fold rather than `any`: it vectorises (no early exit), and NaN is rare.
                if x.iter().fold(false, |nan, v| nan | v.is_nan()) {
                    plane_with_nan(p, x, out, arg);
                } else {
                    plane(p, x, out, arg, row_max, row_arg);
                }
            },
        );
    (out, arg)
}

/// One plane without NaN: row maxima over each window's columns into `row_max`/`row_arg`, then
/// the maxima of those over each window's rows.
fn plane(
    p: &PoolShape,
    x: &[f32],
    out: &mut [f32],
    arg: &mut [u32],
    row_max: &mut [f32],
    row_arg: &mut [u32],
) {
    for y in 0..p.h {
        let line = &x[y * p.w..(y + 1) * p.w];
        let base = (y * p.w) as u32;
        let m = &mut row_max[y * p.ow..(y + 1) * p.ow];
        let a = &mut row_arg[y * p.ow..(y + 1) * p.ow];
        let mut whole = 0;
        if p.k == 3 && p.s == 2 {
            // SqueezeNet's windows as chunks of two (the window's first two columns, then the
            // next chunk's first): no index to bound-check, so the loop vectorises. The zip
            // reaches window `ox` while 2·ox + 3 ≤ w; the windows after it take the general
            // loop below.
            whole = ((p.w - 2) / 2).min(p.ow);
            let pairs = line.chunks_exact(2).zip(line[2..].chunks_exact(2));
            for (ox, ((m, a), (v, next))) in m.iter_mut().zip(a.iter_mut()).zip(pairs).enumerate() {
                let x0 = base + 2 * ox as u32;
                let w1 = v[1] > v[0];
                let (b, i) = (if w1 { v[1] } else { v[0] }, x0 + w1 as u32);
                let w2 = next[0] > b;
                *m = if w2 { next[0] } else { b };
                *a = if w2 { x0 + 2 } else { i };
            }
        } else if p.k == 3 {
            // 3-wide windows at another stride, unrolled where the window is whole.
            whole = (p.w - 3) / p.s + 1;
            for (ox, (m, a)) in m.iter_mut().zip(a.iter_mut()).take(whole).enumerate() {
                let x0 = ox * p.s;
                let [v0, v1, v2] = [line[x0], line[x0 + 1], line[x0 + 2]];
                let w1 = v1 > v0;
                let (b, i) = (if w1 { v1 } else { v0 }, x0 as u32 + w1 as u32);
                let w2 = v2 > b;
                *m = if w2 { v2 } else { b };
                *a = base + if w2 { x0 as u32 + 2 } else { i };
            }
        }
        for ox in whole..p.ow {
            let x0 = ox * p.s;
            let window = &line[x0..(x0 + p.k).min(p.w)];
            let (mut best, mut at) = (window[0], x0 as u32);
            for (i, &v) in window.iter().enumerate().skip(1) {
                let w = v > best;
                at = if w { (x0 + i) as u32 } else { at };
                best = if w { v } else { best };
            }
            m[ox] = best;
            a[ox] = base + at;
        }
    }
    for oy in 0..p.oh {
        let y0 = oy * p.s;
        let out = &mut out[oy * p.ow..(oy + 1) * p.ow];
        let arg = &mut arg[oy * p.ow..(oy + 1) * p.ow];
        out.copy_from_slice(&row_max[y0 * p.ow..(y0 + 1) * p.ow]);
        arg.copy_from_slice(&row_arg[y0 * p.ow..(y0 + 1) * p.ow]);
        for y in y0 + 1..(y0 + p.k).min(p.h) {
            let m = &row_max[y * p.ow..(y + 1) * p.ow];
            let a = &row_arg[y * p.ow..(y + 1) * p.ow];
            for (((o, g), &v), &i) in out.iter_mut().zip(arg.iter_mut()).zip(m).zip(a) {
                let w = v > *o;
                *g = if w { i } else { *g };
                *o = if w { v } else { *o };
            }
        }
    }
}

/// The max of every window of `x` (`planes × h × w`) without where it was: [`forward`]'s values,
/// for inference, where no gradient will ask for the argmax. The window's rows first (whole rows
/// at a time, which vectorises), then its columns.
pub fn forward_values(p: &PoolShape, x: &[f32]) -> Vec<f32> {
    assert_eq!(x.len(), p.planes * p.h * p.w, "max pool: input length");
    let (op, ip) = (p.oh * p.ow, p.h * p.w);
    let mut out = vec![0.0; p.planes * op];
    out.par_chunks_mut(op.max(1))
        .zip(x.par_chunks(ip.max(1)))
        .for_each_init(
            || vec![0.0f32; p.w],
            |col_max, (out, x)| {
                if x.iter().fold(false, |nan, v| nan | v.is_nan()) {
                    let mut arg = vec![0u32; op];
                    plane_with_nan(p, x, out, &mut arg);
                    return;
                }
                for (oy, out) in out.chunks_exact_mut(p.ow).enumerate() {
                    let y0 = oy * p.s;
                    col_max.copy_from_slice(&x[y0 * p.w..(y0 + 1) * p.w]);
                    for y in y0 + 1..(y0 + p.k).min(p.h) {
                        for (m, &v) in col_max.iter_mut().zip(&x[y * p.w..(y + 1) * p.w]) {
                            *m = if v > *m { v } else { *m };
                        }
                    }
                    let mut first = 0;
                    if p.k == 3 && p.s == 2 {
                        // SqueezeNet's windows as chunks of two (the window's first two
                        // columns, then the next chunk's first): no index to bound-check, so the
                        // loop vectorises. The zip reaches window `ox` while 2·ox + 3 ≤ w; the
                        // windows after it take the general loop below.
                        let whole = ((p.w - 2) / 2).min(p.ow);
                        for ((o, a), b) in out[..whole]
                            .iter_mut()
                            .zip(col_max.chunks_exact(2))
                            .zip(col_max[2..].chunks_exact(2))
                        {
                            let m = if a[1] > a[0] { a[1] } else { a[0] };
                            *o = if b[0] > m { b[0] } else { m };
                        }
                        first = whole;
                    }
                    for (ox, o) in out.iter_mut().enumerate().skip(first) {
                        let x0 = ox * p.s;
                        let window = &col_max[x0..(x0 + p.k).min(p.w)];
                        *o = window[1..]
                            .iter()
                            .fold(window[0], |b, &v| if v > b { v } else { b });
                    }
                }
            },
        );
    out
}

/// One plane that holds a NaN, window by window in row-major order: the first NaN, else the
/// first maximum.
fn plane_with_nan(p: &PoolShape, x: &[f32], out: &mut [f32], arg: &mut [u32]) {
    for oy in 0..p.oh {
        let (y0, y1) = (oy * p.s, (oy * p.s + p.k).min(p.h));
        for ox in 0..p.ow {
            let (x0, x1) = (ox * p.s, (ox * p.s + p.k).min(p.w));
            let (mut best, mut at) = (f32::NEG_INFINITY, y0 * p.w + x0);
            'window: for y in y0..y1 {
                for (i, &v) in x[y * p.w + x0..y * p.w + x1].iter().enumerate() {
                    if v.is_nan() {
                        (best, at) = (v, y * p.w + x0 + i);
                        break 'window;
                    }
                    if v > best {
                        (best, at) = (v, y * p.w + x0 + i);
                    }
                }
            }
            out[oy * p.ow + ox] = best;
            arg[oy * p.ow + ox] = at as u32;
        }
    }
}

/// The input gradient of [`forward`]: each output gradient added at its window's argmax.
pub fn backward(p: &PoolShape, arg: &[u32], grad: &[f32]) -> Vec<f32> {
    let (op, ip) = (p.oh * p.ow, p.h * p.w);
    assert!(
        arg.len() == p.planes * op && grad.len() == arg.len(),
        "max pool: gradient length"
    );
    let mut dx = vec![0.0; p.planes * ip];
    dx.par_chunks_mut(ip.max(1))
        .zip(arg.par_chunks(op.max(1)))
        .zip(grad.par_chunks(op.max(1)))
        .for_each(|((dx, arg), grad)| {
            for (&a, &g) in arg.iter().zip(grad) {
                dx[a as usize] += g;
            }
        });
    dx
}

/// Backends with this max pool: `x` `[n, c, h, w]` `f32`, square window `k`, stride `s`.
#[backend_extension(Flex, Autodiff)]
pub trait MaxPoolBackend: Backend {
    /// `[n, c, oh, ow]`, the window's maximum.
    fn max_pool_nopad(x: FloatTensor<Self>, k: usize, s: usize, ceil: bool) -> FloatTensor<Self>;
}

fn pool_shape(x: &FlexTensor, k: usize, s: usize, ceil: bool) -> PoolShape {
    let d = x.layout().shape().to_vec();
    assert!(d.len() == 4, "max pool: 4-d input");
    let (oh, ow) = match (out_len(d[2], k, s, ceil), out_len(d[3], k, s, ceil)) {
        (Some(oh), Some(ow)) => (oh, ow),
        _ => panic!("max pool: input {d:?} smaller than the {k}×{k} window"),
    };
    PoolShape {
        planes: d[0] * d[1],
        h: d[2],
        w: d[3],
        k,
        s,
        oh,
        ow,
    }
}

/// The pooled tensor of `x` by `pass` ([`forward`], or [`forward_values`] with nothing kept),
/// with what the pass kept and the shape.
fn run<R>(
    x: &FlexTensor,
    k: usize,
    s: usize,
    ceil: bool,
    pass: impl FnOnce(&PoolShape, &[f32]) -> (Vec<f32>, R),
) -> (FlexTensor, R, PoolShape) {
    let x = values(x);
    let d = x.layout().shape().to_vec();
    let p = pool_shape(&x, k, s, ceil);
    let (out, kept) = pass(&p, x.storage::<f32>());
    (tensor(out, [d[0], d[1], p.oh, p.ow]), kept, p)
}

impl MaxPoolBackend for Flex {
    fn max_pool_nopad(x: FlexTensor, k: usize, s: usize, ceil: bool) -> FlexTensor {
        run(&x, k, s, ceil, |p, v| (forward_values(p, v), ())).0
    }
}

/// The graph node of one pooling call: the argmaxes and the input's shape.
#[derive(Debug)]
struct MaxPoolNode;

impl Backward<Flex, 1> for MaxPoolNode {
    type State = (Arc<Vec<u32>>, PoolShape, [usize; 4]);

    fn backward(
        self,
        ops: Ops<Self::State, 1>,
        grads: &mut Gradients,
        _checkpointer: &mut Checkpointer,
    ) {
        unary_backward(ops, grads, |(arg, p, dims), grad| {
            tensor(backward(p, arg, grad), *dims)
        });
    }
}

impl<C: CheckpointStrategy> MaxPoolBackend for Autodiff<Flex, C> {
    fn max_pool_nopad(x: FloatTensor<Self>, k: usize, s: usize, ceil: bool) -> FloatTensor<Self> {
        let primitive = x.primitive().clone();
        match MaxPoolNode
            .prepare::<C>([x.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let d = primitive.layout().shape().to_vec();
                let (out, arg, p) = run(&primitive, k, s, ceil, forward);
                prep.finish((Arc::new(arg), p, [d[0], d[1], d[2], d[3]]), out)
            }
            OpsKind::UnTracked(prep) => prep.finish(Flex::max_pool_nopad(primitive, k, s, ceil)),
        }
    }
}

/// `pool.forward(x)`: on a flex device with an `f32` input and a square, unpadded, undilated
/// window, this module's operation; elsewhere burn's.
pub fn max_pool(pool: &MaxPool2d, x: Tensor<4>) -> Tensor<4> {
    let [k, kw] = pool.kernel_size;
    let [s, sw] = pool.stride;
    let [_, _, h, w] = x.dims();
    let ours = k == kw
        && s == sw
        && pool.dilation == [1, 1]
        && matches!(pool.padding, PaddingConfig2d::Valid)
        && out_len(h, k, s, pool.ceil_mode).is_some()
        && out_len(w, k, s, pool.ceil_mode).is_some()
        && x.dtype() == DType::F32
        && x.device().without_autodiff() == Device::flex();
    if !ours {
        return pool.forward(x);
    }
    let out = <burn::backend::Dispatch as MaxPoolBackend>::max_pool_nopad(
        x.into_dispatch(),
        k,
        s,
        pool.ceil_mode,
    );
    Tensor::from_dispatch(out)
}

#[cfg(test)]
mod tests {
    use burn::nn::pool::MaxPool2dConfig;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;

    #[test]
    fn output_lengths_follow_torch() {
        // torch.nn.MaxPool2d(3, 2, ceil_mode=True): ceil((L − 3) / 2) + 1, minus one if the last
        // window starts past L; floor mode on 65.
        assert_eq!(out_len(31, 3, 2, true), Some(15));
        assert_eq!(out_len(39, 3, 2, true), Some(19));
        assert_eq!(out_len(32, 3, 2, true), Some(16));
        assert_eq!(out_len(33, 3, 2, true), Some(16));
        assert_eq!(out_len(4, 3, 2, true), Some(2));
        assert_eq!(out_len(3, 3, 2, true), Some(1));
        assert_eq!(out_len(65, 3, 2, false), Some(32));
        assert_eq!(out_len(2, 3, 2, true), None);
    }

    fn grads_of(
        pool: &MaxPool2d,
        x: &Tensor<4>,
        r: &Tensor<4>,
        ours: bool,
    ) -> (Vec<f32>, Vec<f32>) {
        let x = x.clone().require_grad();
        let y = if ours {
            max_pool(pool, x.clone())
        } else {
            pool.forward(x.clone())
        };
        let g = (y.clone() * r.clone()).sum().backward();
        let v = |t: Tensor<4>| t.into_data().convert::<f32>().try_to_vec::<f32>().unwrap();
        (v(y.inner()), v(x.grad(&g).unwrap()))
    }

    #[test]
    fn values_and_gradients_are_burns() {
        let device = Device::flex().autodiff();
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        for (k, s, ceil, h, w) in [
            (3, 2, true, 32, 42),
            (3, 2, true, 9, 4),
            (3, 2, false, 65, 86),
            (3, 2, true, 15, 43),
            (3, 2, false, 16, 21),
            (3, 2, true, 7, 3),
            (2, 2, false, 6, 7),
            (3, 1, false, 5, 8),
        ] {
            let pool = MaxPool2dConfig::new([k, k])
                .with_strides([s, s])
                .with_ceil_mode(ceil)
                .init();
            // Continuous values: no ties, so both must pick the same argmax.
            let x = crate::init::uniform(&mut rng, [2, 3, h, w], 1.0, &device).val();
            let [_, _, oh, ow] = pool.forward(x.clone()).dims();
            let r = crate::init::uniform(&mut rng, [2, 3, oh, ow], 1.0, &device).val();
            let ours = grads_of(&pool, &x, &r, true);
            let burn = grads_of(&pool, &x, &r, false);
            assert_eq!(ours, burn, "k {k} s {s} ceil {ceil} {h}×{w}");
        }
    }

    #[test]
    fn a_view_inside_a_larger_tensor_is_read_where_it_lies() {
        // The highway pools channels 3–5 of the input: for one sample that slice is contiguous
        // but starts 3 planes into the buffer (and for channels 0–2 it stops short of its end).
        let device = Device::flex();
        let mut rng = ChaCha8Rng::seed_from_u64(22);
        let pool = MaxPool2dConfig::new([3, 3]).with_strides([2, 2]).init();
        let x = crate::init::uniform(&mut rng, [1, 6, 9, 11], 1.0, &device).val();
        for first in [0, 3] {
            let view = x.clone().narrow(1, first, 3);
            let copy = Tensor::<4>::from_data(view.clone().into_data(), &device);
            assert_eq!(
                max_pool(&pool, view).into_data(),
                pool.forward(copy).into_data(),
                "channels {first}.."
            );
        }
    }

    #[test]
    fn nan_wins_and_ties_go_to_the_first_maximum() {
        let p = PoolShape {
            planes: 1,
            h: 2,
            w: 3,
            k: 2,
            s: 1,
            oh: 1,
            ow: 2,
        };
        let (out, arg) = forward(&p, &[1.0, 5.0, 5.0, 2.0, f32::NAN, 0.0]);
        assert!(out[0].is_nan() && out[1].is_nan());
        assert_eq!(arg, [4, 4]);
        let (out, arg) = forward(&p, &[1.0, 5.0, 5.0, 2.0, 3.0, 5.0]);
        assert_eq!((out, arg), (vec![5.0, 5.0], vec![1, 1]));
        // Both windows chose element 1: its gradient is the sum of theirs.
        assert_eq!(
            backward(&p, &[1, 1], &[0.5, 2.0]),
            [0.0, 2.5, 0.0, 0.0, 0.0, 0.0]
        );
    }

    #[test]
    fn ties_go_to_the_first_maximum_in_row_major_order() {
        // Values from {0, 1, 2}: most windows hold a tie. The oracle scans each window row by
        // row and keeps the first strict maximum.
        let mut rng = ChaCha8Rng::seed_from_u64(24);
        for (k, s, h, w) in [(3, 2, 9, 12), (3, 2, 8, 11), (3, 2, 3, 3), (3, 1, 6, 7)] {
            let (oh, ow) = (
                out_len(h, k, s, true).unwrap(),
                out_len(w, k, s, true).unwrap(),
            );
            let p = PoolShape {
                planes: 3,
                h,
                w,
                k,
                s,
                oh,
                ow,
            };
            let x: Vec<f32> = (0..3 * h * w)
                .map(|_| rand::Rng::random_range(&mut rng, 0..3) as f32)
                .collect();
            let mut want = Vec::new();
            for plane in x.chunks_exact(h * w) {
                for oy in 0..oh {
                    for ox in 0..ow {
                        let mut at = oy * s * w + ox * s;
                        for y in oy * s..(oy * s + k).min(h) {
                            for x in ox * s..(ox * s + k).min(w) {
                                if plane[y * w + x] > plane[at] {
                                    at = y * w + x;
                                }
                            }
                        }
                        want.push(at as u32);
                    }
                }
            }
            assert_eq!(forward(&p, &x).1, want, "k {k} s {s} {h}×{w}");
        }
    }

    #[test]
    fn inference_values_are_burns_and_the_tracked_passes() {
        // Without autodiff the pool takes the values-only pass: burn's pool is its oracle, on
        // whole and partial (ceil-mode) windows, and the tracked pass's values on a NaN plane.
        let device = Device::flex();
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        for (k, s, ceil, h, w) in [
            (3, 2, true, 32, 42),
            (3, 2, true, 9, 4),
            (3, 2, false, 65, 86),
            (3, 2, true, 15, 43),
            (3, 2, false, 16, 21),
            (3, 2, true, 7, 3),
            (2, 2, false, 6, 7),
            (3, 1, false, 5, 8),
        ] {
            let pool = MaxPool2dConfig::new([k, k])
                .with_strides([s, s])
                .with_ceil_mode(ceil)
                .init();
            let x = crate::init::uniform(&mut rng, [2, 3, h, w], 1.0, &device).val();
            assert_eq!(
                max_pool(&pool, x.clone()).into_data(),
                pool.forward(x).into_data(),
                "k {k} s {s} ceil {ceil} {h}×{w}"
            );
        }
        let p = PoolShape {
            planes: 2,
            h: 3,
            w: 4,
            k: 2,
            s: 2,
            oh: 1,
            ow: 2,
        };
        let mut x: Vec<f32> = (0..24).map(|i| (i * 7 % 11) as f32).collect();
        x[13] = f32::NAN;
        let (want, _) = forward(&p, &x);
        let got = forward_values(&p, &x);
        assert_eq!(format!("{got:?}"), format!("{want:?}"));
    }

    #[test]
    fn a_window_burn_keeps_is_not_taken() {
        let device = Device::flex();
        let x = Tensor::<4>::zeros([1, 1, 5, 5], &device);
        let padded = MaxPool2dConfig::new([3, 3])
            .with_strides([1, 1])
            .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
            .init();
        // Not ours (padding): burn's result, which keeps the input size.
        assert_eq!(max_pool(&padded, x).dims(), [1, 1, 5, 5]);
    }
}
