//! The Fire module's forward and backward passes as matrix products on the `gemm` crate's kernels,
//! over plain NCHW `f32` slices: squeeze 1×1, the two expand convolutions written straight into
//! their channel ranges of the output (no concatenation), bias and ReLU fused, and every gradient
//! of one backward call.
//!
//! The maps of this network are small (at most 16×21 after the first pool at 6×65×86), so a
//! composition of burn ops spends much of a step outside arithmetic: an allocation, a layout copy
//! and an autodiff node per op. One kernel per Fire does the same arithmetic with one scratch
//! buffer per sample. Samples run in parallel on the calling rayon pool, and one sample alone (a
//! frame at inference) is cut into bands of rows instead ([`crate::tile`]); the weight gradients
//! are summed over fixed groups of samples, then the groups in order, so the result does not
//! depend on the thread count.

use rayon::prelude::*;

use crate::tile::{SharedOut, bias_gemm_rows, filled_by, rows_per_tile, with_scratch};

/// Sizes of one Fire call: batch, input channels, map height and width, and the squeeze and expand
/// channel counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FireShape {
    /// Batch.
    pub n: usize,
    /// Input channels.
    pub c: usize,
    /// Map height.
    pub h: usize,
    /// Map width.
    pub w: usize,
    /// Squeeze channels.
    pub s: usize,
    /// 1×1 expand channels.
    pub e1: usize,
    /// 3×3 expand channels.
    pub e3: usize,
}

impl FireShape {
    fn p(&self) -> usize {
        self.h * self.w
    }

    /// Output channels, `e1 + e3`.
    pub fn out_channels(&self) -> usize {
        self.e1 + self.e3
    }

    /// Lengths of (x, squeeze weight, squeeze bias, expand 1×1 weight, its bias, expand 3×3
    /// weight, its bias), in the order of [`FireWeights`].
    pub fn lengths(&self) -> [usize; 7] {
        let Self {
            n, c, s, e1, e3, ..
        } = *self;
        [n * c * self.p(), s * c, s, e1 * s, e1, e3 * s * 9, e3]
    }
}

/// The weights of one Fire module, row-major as burn stores `[out, in, kh, kw]`.
#[derive(Debug, Clone, Copy)]
pub struct FireWeights<'a> {
    /// Squeeze `[s, c, 1, 1]`.
    pub ws: &'a [f32],
    /// Squeeze bias `[s]`.
    pub bs: &'a [f32],
    /// 1×1 expand `[e1, s, 1, 1]`.
    pub we1: &'a [f32],
    /// Its bias `[e1]`.
    pub be1: &'a [f32],
    /// 3×3 expand `[e3, s, 3, 3]`.
    pub we3: &'a [f32],
    /// Its bias `[e3]`.
    pub be3: &'a [f32],
}

/// What the forward pass gives and the backward pass reads.
#[derive(Debug, Clone, PartialEq)]
pub struct FireForward {
    /// `[n, e1 + e3, h, w]`: the module's output.
    pub out: Vec<f32>,
    /// `[n, s, h, w]`: the squeeze activation (after its ReLU).
    pub squeezed: Vec<f32>,
}

/// Every gradient of one Fire call, in the layout of its input.
#[derive(Debug, Clone, PartialEq)]
pub struct FireGrads {
    /// Of the input `[n, c, h, w]`.
    pub x: Vec<f32>,
    /// Of the squeeze weight `[s, c, 1, 1]`.
    pub ws: Vec<f32>,
    /// Of the squeeze bias `[s]`.
    pub bs: Vec<f32>,
    /// Of the 1×1 expand weight `[e1, s, 1, 1]`.
    pub we1: Vec<f32>,
    /// Of its bias `[e1]`.
    pub be1: Vec<f32>,
    /// Of the 3×3 expand weight `[e3, s, 3, 3]`.
    pub we3: Vec<f32>,
    /// Of its bias `[e3]`.
    pub be3: Vec<f32>,
}

impl FireGrads {
    /// Zero parameter gradients of `shape` and an empty input gradient.
    fn zeros(shape: &FireShape) -> Self {
        let FireShape { c, s, e1, e3, .. } = *shape;
        FireGrads {
            x: Vec::new(),
            ws: vec![0.0; s * c],
            bs: vec![0.0; s],
            we1: vec![0.0; e1 * s],
            be1: vec![0.0; e1],
            we3: vec![0.0; e3 * s * 9],
            be3: vec![0.0; e3],
        }
    }
}

/// A row-major or strided view of a matrix: its slice, row stride and column stride.
#[derive(Clone, Copy)]
struct Mat<'a> {
    data: &'a [f32],
    rs: usize,
    cs: usize,
}

impl<'a> Mat<'a> {
    fn rows(data: &'a [f32], cols: usize) -> Self {
        Mat {
            data,
            rs: cols,
            cs: 1,
        }
    }

    /// The transpose of the row-major `rows × cols` matrix in `data`.
    fn transposed(data: &'a [f32], cols: usize) -> Self {
        Mat {
            data,
            rs: 1,
            cs: cols,
        }
    }

    /// Whether every element of an `m × n` view lies inside the slice.
    fn holds(&self, m: usize, n: usize) -> bool {
        m == 0 || n == 0 || (m - 1) * self.rs + (n - 1) * self.cs < self.data.len()
    }
}

/// How many threads one matrix product may use: all of the pool's when the batch is too small to
/// spread samples over them, else one (the samples run in parallel). One sample alone takes
/// [`forward_one`]'s bands instead in the forward pass.
fn threads_per_product(batch: usize) -> usize {
    let threads = rayon::current_num_threads();
    if batch < threads { threads } else { 1 }
}

/// `dst (m × n, row-major) = [dst +] a (m × k) · b (k × n)` on `threads` threads; every view is
/// bounds-checked before the kernel runs.
#[allow(clippy::too_many_arguments)]
fn matmul(
    dst: &mut [f32],
    m: usize,
    n: usize,
    k: usize,
    a: Mat,
    b: Mat,
    accumulate: bool,
    threads: usize,
) {
    assert!(dst.len() >= m * n, "matmul: destination too short");
    assert!(a.holds(m, k) && b.holds(k, n), "matmul: operand too short");
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            dst[..m * n].fill(0.0);
        }
        return;
    }
    // SAFETY: the three views were checked above to lie inside their slices, `dst` is borrowed
    // mutably and so does not alias `a` or `b`.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            n as isize,
            accumulate,
            a.data.as_ptr(),
            a.cs as isize,
            a.rs as isize,
            b.data.as_ptr(),
            b.cs as isize,
            b.rs as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            if threads > 1 {
                gemm::Parallelism::Rayon(threads)
            } else {
                gemm::Parallelism::None
            },
        );
    }
}

/// Rows of `p` values each set to their bias.
fn fill_bias(dst: &mut [f32], bias: &[f32], p: usize) {
    for (row, &b) in dst.chunks_exact_mut(p).zip(bias) {
        row.fill(b);
    }
}

fn relu_in_place(v: &mut [f32]) {
    for x in v {
        *x = x.max(0.0);
    }
}

/// The 3×3, padding-1 patches of the `s × h × w` map `src` as `(s·9) × (h·w)` columns, row
/// `ch·9 + ky·3 + kx` holding the map shifted by `(ky − 1, kx − 1)`, zero outside.
fn im2col3(src: &[f32], s: usize, h: usize, w: usize, col: &mut [f32]) {
    im2col3_rows(src, s, h, w, 0..h, col);
}

/// [`im2col3`] for the output rows `rows` only: `(s·9) × (rows.len()·w)` columns.
fn im2col3_rows(
    src: &[f32],
    s: usize,
    h: usize,
    w: usize,
    rows: std::ops::Range<usize>,
    col: &mut [f32],
) {
    let p = h * w;
    let cols = rows.len() * w;
    for ch in 0..s {
        let plane = &src[ch * p..(ch + 1) * p];
        for ky in 0..3 {
            for kx in 0..3 {
                let row = &mut col[(ch * 9 + ky * 3 + kx) * cols..][..cols];
                for (dst, y) in row.chunks_exact_mut(w).zip(rows.clone()) {
                    let Some(yy) = (y + ky).checked_sub(1).filter(|&yy| yy < h) else {
                        dst.fill(0.0);
                        continue;
                    };
                    let line = &plane[yy * w..(yy + 1) * w];
                    match kx {
                        0 => {
                            dst[0] = 0.0;
                            dst[1..].copy_from_slice(&line[..w - 1]);
                        }
                        1 => dst.copy_from_slice(line),
                        _ => {
                            dst[..w - 1].copy_from_slice(&line[1..]);
                            dst[w - 1] = 0.0;
                        }
                    }
                }
            }
        }
    }
}

/// The adjoint of [`im2col3`]: every column value added back to the map position it came from.
fn col2im3_add(col: &[f32], s: usize, h: usize, w: usize, dst: &mut [f32]) {
    let p = h * w;
    for ch in 0..s {
        let plane = &mut dst[ch * p..(ch + 1) * p];
        for ky in 0..3 {
            for kx in 0..3 {
                let row = &col[(ch * 9 + ky * 3 + kx) * p..][..p];
                for y in 0..h {
                    let Some(yy) = (y + ky).checked_sub(1).filter(|&yy| yy < h) else {
                        continue;
                    };
                    let src = &row[y * w..(y + 1) * w];
                    let line = &mut plane[yy * w..(yy + 1) * w];
                    match kx {
                        0 => line[..w - 1]
                            .iter_mut()
                            .zip(&src[1..])
                            .for_each(|(d, v)| *d += v),
                        1 => line.iter_mut().zip(src).for_each(|(d, v)| *d += v),
                        _ => line[1..]
                            .iter_mut()
                            .zip(&src[..w - 1])
                            .for_each(|(d, v)| *d += v),
                    }
                }
            }
        }
    }
}

fn check(shape: &FireShape, x: &[f32], w: &FireWeights) {
    let l = shape.lengths();
    let got = [
        x.len(),
        w.ws.len(),
        w.bs.len(),
        w.we1.len(),
        w.be1.len(),
        w.we3.len(),
        w.be3.len(),
    ];
    assert_eq!(got, l, "Fire kernel: operand lengths for {shape:?}");
    assert!(
        shape.h > 0 && shape.w > 0,
        "Fire kernel: empty map {shape:?}"
    );
}

/// `relu(cat(relu(We1·s + be1), relu(We3 ⊛ s + be3)))` with `s = relu(Ws·x + bs)`: the Fire
/// module's output and its squeeze activation.
pub fn forward(shape: &FireShape, x: &[f32], w: &FireWeights) -> FireForward {
    check(shape, x, w);
    if shape.n == 1 {
        return forward_one(shape, x, w);
    }
    let FireShape {
        c, h, s, e1, e3, ..
    } = *shape;
    let p = shape.p();
    let e = e1 + e3;
    let t = threads_per_product(shape.n);
    let mut out = vec![0.0; shape.n * e * p];
    let mut squeezed = vec![0.0; shape.n * s * p];
    out.par_chunks_mut(e * p)
        .zip(squeezed.par_chunks_mut(s * p))
        .zip(x.par_chunks(c * p))
        .for_each_init(
            || vec![0.0; s * 9 * p],
            |col, ((out, sq), x)| {
                fill_bias(sq, w.bs, p);
                matmul(sq, s, p, c, Mat::rows(w.ws, c), Mat::rows(x, p), true, t);
                relu_in_place(sq);
                let (o1, o3) = out.split_at_mut(e1 * p);
                fill_bias(o1, w.be1, p);
                matmul(o1, e1, p, s, Mat::rows(w.we1, s), Mat::rows(sq, p), true, t);
                im2col3(sq, s, h, shape.w, col);
                fill_bias(o3, w.be3, p);
                matmul(
                    o3,
                    e3,
                    p,
                    s * 9,
                    Mat::rows(w.we3, s * 9),
                    Mat::rows(col, p),
                    true,
                    t,
                );
                relu_in_place(out);
            },
        );
    FireForward { out, squeezed }
}

/// Output positions one tile of [`forward_one`] aims at.
const TILE_COLUMNS: usize = 1024;

/// [`forward`] for one sample (a frame at inference), cut into bands of rows ([`crate::tile`]):
/// first the squeeze of every band, then both expands of every band, each band on one thread.
fn forward_one(shape: &FireShape, x: &[f32], w: &FireWeights) -> FireForward {
    let FireShape {
        c, h, s, e1, e3, ..
    } = *shape;
    let (p, width) = (shape.p(), shape.w);
    let e = e1 + e3;
    let rows_per_tile = rows_per_tile(h, width, TILE_COLUMNS);
    let tiles = h.div_ceil(rows_per_tile);
    let band = |t: usize| {
        let y0 = t * rows_per_tile;
        y0..(y0 + rows_per_tile).min(h)
    };
    let squeeze_band = |sq: SharedOut, t: usize| {
        let rows = band(t);
        let (j0, cols) = (rows.start * width, rows.len() * width);
        // SAFETY: `sq` points at the s·p squeeze values and `x` holds c·p, both alive for the
        // loop; this band writes columns `j0..j0 + cols` of every squeeze row, which no other
        // band writes, and reads the same columns of `x`.
        unsafe {
            bias_gemm_rows(
                sq.get().add(j0),
                p,
                (s, cols, c),
                w.ws.as_ptr(),
                c,
                x.as_ptr().add(j0),
                p,
                w.bs,
                true,
            )
        };
    };
    // SAFETY: the bands cover every column, and each writes its columns of every row whole
    // (`bias_gemm_rows` sets them to the bias before it accumulates).
    let squeezed = unsafe {
        filled_by(s * p, |sq| {
            (0..tiles).into_par_iter().for_each(|t| squeeze_band(sq, t))
        })
    };
    let squeezed_ref = &squeezed;
    let expand_band = |dst: SharedOut, t: usize| {
        let rows = band(t);
        let (j0, cols) = (rows.start * width, rows.len() * width);
        with_scratch(s * 9 * cols, |col| {
            im2col3_rows(squeezed_ref, s, h, width, rows.clone(), col);
            // SAFETY: `dst` points at the e·p outputs, alive for the loop; this band writes
            // columns `j0..j0 + cols` of every output row, which no other band writes.
            // `squeezed` is only read now, and `col` is this thread's own.
            unsafe {
                bias_gemm_rows(
                    dst.get().add(j0),
                    p,
                    (e1, cols, s),
                    w.we1.as_ptr(),
                    s,
                    squeezed_ref.as_ptr().add(j0),
                    p,
                    w.be1,
                    true,
                );
                bias_gemm_rows(
                    dst.get().add(e1 * p + j0),
                    p,
                    (e3, cols, s * 9),
                    w.we3.as_ptr(),
                    s * 9,
                    col.as_ptr(),
                    cols,
                    w.be3,
                    true,
                );
            }
        });
    };
    // SAFETY: the bands cover every column, and each writes its columns of both expands' rows
    // whole (`bias_gemm_rows` sets them to the bias before it accumulates).
    let out = unsafe {
        filled_by(e * p, |dst| {
            (0..tiles).into_par_iter().for_each(|t| expand_band(dst, t))
        })
    };
    FireForward { out, squeezed }
}

/// Groups of samples whose weight gradients are summed in sample order, then the groups in order:
/// a fixed split, so that the sums do not depend on how many threads run them.
const GROUPS: usize = 4;

/// Every gradient of [`forward`] given the gradient `grad` of its output, from the output and
/// squeeze activation that [`forward`] gave (the fields of [`FireForward`]).
pub fn backward(
    shape: &FireShape,
    x: &[f32],
    w: &FireWeights,
    (out, squeezed): (&[f32], &[f32]),
    grad: &[f32],
) -> FireGrads {
    check(shape, x, w);
    let FireShape {
        n, c, h, s, e1, e3, ..
    } = *shape;
    let p = shape.p();
    let e = e1 + e3;
    assert_eq!(grad.len(), n * e * p, "Fire kernel: output gradient length");
    assert_eq!(out.len(), n * e * p, "Fire kernel: saved output length");
    assert_eq!(
        squeezed.len(),
        n * s * p,
        "Fire kernel: saved squeeze length"
    );
    if n == 0 {
        return FireGrads::zeros(shape);
    }

    // Per sample: the output gradient through the ReLUs (kept for the weight gradients), the
    // squeeze gradient through its ReLU, and the input gradient.
    let t = threads_per_product(n);
    let mut g = vec![0.0; n * e * p];
    let mut ds = vec![0.0; n * s * p];
    let mut dx = vec![0.0; n * c * p];
    g.par_chunks_mut(e * p)
        .zip(ds.par_chunks_mut(s * p))
        .zip(dx.par_chunks_mut(c * p))
        .zip(grad.par_chunks(e * p))
        .zip(out.par_chunks(e * p))
        .zip(squeezed.par_chunks(s * p))
        .for_each_init(
            || vec![0.0; s * 9 * p],
            |dcol, (((((g, ds), dx), grad), out), sq)| {
                for ((g, &d), &o) in g.iter_mut().zip(grad).zip(out) {
                    *g = if o > 0.0 { d } else { 0.0 };
                }
                let (g1, g3) = g.split_at(e1 * p);
                matmul(
                    ds,
                    s,
                    p,
                    e1,
                    Mat::transposed(w.we1, s),
                    Mat::rows(g1, p),
                    false,
                    t,
                );
                matmul(
                    dcol,
                    s * 9,
                    p,
                    e3,
                    Mat::transposed(w.we3, s * 9),
                    Mat::rows(g3, p),
                    false,
                    t,
                );
                col2im3_add(dcol, s, h, shape.w, ds);
                for (d, &v) in ds.iter_mut().zip(sq) {
                    if v <= 0.0 {
                        *d = 0.0;
                    }
                }
                matmul(
                    dx,
                    c,
                    p,
                    s,
                    Mat::transposed(w.ws, c),
                    Mat::rows(ds, p),
                    false,
                    t,
                );
            },
        );

    // Weight and bias gradients: sums over samples of products with the layer inputs. The 3×3
    // patches are built again rather than kept from the forward pass: kept, they would hold nine
    // copies of every squeeze map per sample until the backward pass (some 50 MB per Fire at full
    // resolution, batch 16), against about 1.5 % of a step to rebuild them.
    let per_group = n.div_ceil(GROUPS).max(1);
    let groups = n.div_ceil(per_group);
    let wt = threads_per_product(groups);
    let parts: Vec<FireGrads> = (0..groups)
        .into_par_iter()
        .map(|gi| {
            let mut acc = FireGrads::zeros(shape);
            let mut col = vec![0.0; s * 9 * p];
            for i in gi * per_group..((gi + 1) * per_group).min(n) {
                let g = &g[i * e * p..(i + 1) * e * p];
                let (g1, g3) = g.split_at(e1 * p);
                let sq = &squeezed[i * s * p..(i + 1) * s * p];
                let ds = &ds[i * s * p..(i + 1) * s * p];
                let x = &x[i * c * p..(i + 1) * c * p];
                matmul(
                    &mut acc.we1,
                    e1,
                    s,
                    p,
                    Mat::rows(g1, p),
                    Mat::transposed(sq, p),
                    true,
                    wt,
                );
                im2col3(sq, s, h, shape.w, &mut col);
                let k = s * 9;
                matmul(
                    &mut acc.we3,
                    e3,
                    k,
                    p,
                    Mat::rows(g3, p),
                    Mat::transposed(&col, p),
                    true,
                    wt,
                );
                matmul(
                    &mut acc.ws,
                    s,
                    c,
                    p,
                    Mat::rows(ds, p),
                    Mat::transposed(x, p),
                    true,
                    wt,
                );
                for (b, row) in acc.be1.iter_mut().zip(g1.chunks_exact(p)) {
                    *b += row.iter().sum::<f32>();
                }
                for (b, row) in acc.be3.iter_mut().zip(g3.chunks_exact(p)) {
                    *b += row.iter().sum::<f32>();
                }
                for (b, row) in acc.bs.iter_mut().zip(ds.chunks_exact(p)) {
                    *b += row.iter().sum::<f32>();
                }
            }
            acc
        })
        .collect();
    let mut it = parts.into_iter();
    let mut total = it.next().expect("a batch of at least one sample");
    for part in it {
        for (a, b) in [
            (&mut total.ws, &part.ws),
            (&mut total.bs, &part.bs),
            (&mut total.we1, &part.we1),
            (&mut total.be1, &part.be1),
            (&mut total.we3, &part.we3),
            (&mut total.be3, &part.be3),
        ] {
            a.iter_mut().zip(b).for_each(|(a, b)| *a += b);
        }
    }
    total.x = dx;
    total
}
