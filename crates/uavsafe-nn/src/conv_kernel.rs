//! A convolution's forward pass for inference as matrix products on the `gemm` crate's kernels,
//! over plain NCHW `f32` slices: im2col of a tile of output rows, one product per tile written
//! straight into the output, bias and ReLU fused.
//!
//! burn 0.22's flex convolution takes the stem of this network (6→64 channels, 3×3, stride 2, on
//! 260×346) 7.8 ms at batch 1 at best, about as long as four Fire modules; this kernel 2.3 ms.
//! Tiles of output rows ([`crate::tile`]) are the unit of parallel work, so one frame spreads
//! over every thread, and a tile's column matrix stays in the core's cache.

use rayon::prelude::*;

use crate::tile::{SharedOut, bias_gemm_rows, filled_by, rows_per_tile, with_scratch};

/// Output columns one tile aims at (whole output rows, at least one).
const TILE_COLUMNS: usize = 2048;

/// Sizes of one convolution call.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConvShape {
    /// Batch.
    pub n: usize,
    /// Input channels.
    pub c: usize,
    /// Input height.
    pub h: usize,
    /// Input width.
    pub w: usize,
    /// Output channels.
    pub o: usize,
    /// Kernel `[height, width]`.
    pub kernel: [usize; 2],
    /// Stride `[rows, columns]`.
    pub stride: [usize; 2],
    /// Zero padding `[top, left, bottom, right]`.
    pub padding: [usize; 4],
}

impl ConvShape {
    /// Output `[height, width]`, `None` when the padded input is smaller than the kernel or a
    /// stride is 0.
    pub fn out_hw(&self) -> Option<[usize; 2]> {
        let [top, left, bottom, right] = self.padding;
        let len =
            |l: usize, k: usize, s: usize| (s > 0 && k > 0 && l >= k).then(|| (l - k) / s + 1);
        Some([
            len(self.h + top + bottom, self.kernel[0], self.stride[0])?,
            len(self.w + left + right, self.kernel[1], self.stride[1])?,
        ])
    }

    /// Rows of the column matrix: `c · kh · kw`.
    fn taps(&self) -> usize {
        self.c * self.kernel[0] * self.kernel[1]
    }
}

/// `[n, o, oh, ow]`: the cross-correlation of `x` (`[n, c, h, w]`) with `weight`
/// (`[o, c, kh, kw]`, row-major as burn stores it) plus `bias`, ReLU applied if `relu`.
///
/// # Panics
/// If a slice's length does not match `shape` or the output would be empty.
pub fn forward(shape: &ConvShape, x: &[f32], weight: &[f32], bias: &[f32], relu: bool) -> Vec<f32> {
    let [oh, ow] = shape
        .out_hw()
        .expect("conv kernel: input smaller than the kernel");
    let ConvShape { n, c, h, w, o, .. } = *shape;
    let k = shape.taps();
    assert_eq!(x.len(), n * c * h * w, "conv kernel: input length");
    assert_eq!(weight.len(), o * k, "conv kernel: weight length");
    assert_eq!(bias.len(), o, "conv kernel: bias length");
    // A 1×1 convolution without stride or padding reads its input as the column matrix itself.
    let pointwise = shape.kernel == [1, 1] && shape.stride == [1, 1] && shape.padding == [0; 4];
    let phases = Phases::new(shape);
    let planes = if pointwise {
        Vec::new()
    } else {
        let mut planes = vec![0.0f32; n * c * phases.per_channel()];
        planes
            .par_chunks_mut(phases.per_channel())
            .zip(x.par_chunks(h * w))
            .for_each(|(dst, src)| phases.split(src, dst));
        planes
    };
    let p = oh * ow;
    let rows_per_tile = rows_per_tile(oh, ow, TILE_COLUMNS);
    let tiles = oh.div_ceil(rows_per_tile);
    // One tile: rows `oy0..oy0 + rows` of every channel of one sample.
    let tile_job = |dst: SharedOut, item: usize| {
        let (sample, tile) = (item / tiles, item % tiles);
        let oy0 = tile * rows_per_tile;
        let rows = rows_per_tile.min(oh - oy0);
        let cols = rows * ow;
        let write = |rhs: *const f32, rhs_rs: usize| {
            // SAFETY: `dst` points at the n·o·p outputs, alive for the loop. This tile writes
            // rows `oy0..oy0 + rows` of every channel of `sample`: the elements
            // `sample·o·p + ch·p + oy0·ow + j` for `ch < o`, `j < cols`, which lie inside the
            // output (oy0 + rows ≤ oh) and which no other tile writes. `rhs` holds `k` rows of
            // `cols` values at stride `rhs_rs` (checked by the callers below); nothing read
            // aliases the output.
            unsafe {
                bias_gemm_rows(
                    dst.get().add(sample * o * p + oy0 * ow),
                    p,
                    (o, cols, k),
                    weight.as_ptr(),
                    k,
                    rhs,
                    rhs_rs,
                    bias,
                    relu,
                );
            }
        };
        if pointwise {
            // Columns `oy0·ow..` of the sample's `c × p` input: the last row ends at
            // (c − 1)·p + oy0·ow + cols ≤ c·p.
            let x = &x[sample * c * p..][..c * p];
            write(x[oy0 * ow..].as_ptr(), p);
        } else {
            with_scratch(k * cols, |col| {
                let planes =
                    &planes[sample * c * phases.per_channel()..][..c * phases.per_channel()];
                phases.im2col(planes, oy0, rows, ow, col);
                write(col.as_ptr(), cols);
            });
        }
    };
    // SAFETY: the tiles cover every row of every channel of every sample, and each writes its
    // rows whole (`bias_gemm_rows` sets them to the bias before it accumulates).
    unsafe {
        filled_by(n * o * p, |dst| {
            (0..n * tiles)
                .into_par_iter()
                .for_each(|item| tile_job(dst, item))
        })
    }
}

/// The padded input of one channel split by stride phase: plane `(py, px)` holds the padded
/// input's rows `py, py + sh, …` and columns `px, px + sw, …`. A kernel tap `(ky, kx)` then reads
/// plane `(ky mod sh, kx mod sw)` at offset `(ky / sh, kx / sw)`: every row of the column matrix is
/// a run of contiguous copies, whatever the stride and padding. Without stride this is just the
/// padded input.
struct Phases {
    shape: ConvShape,
    /// Rows and columns of every phase plane (the largest phase's; the others are zero-padded).
    ph: usize,
    pw: usize,
}

impl Phases {
    fn new(shape: &ConvShape) -> Self {
        let [top, left, bottom, right] = shape.padding;
        Phases {
            shape: *shape,
            ph: (shape.h + top + bottom).div_ceil(shape.stride[0]),
            pw: (shape.w + left + right).div_ceil(shape.stride[1]),
        }
    }

    fn per_channel(&self) -> usize {
        self.shape.stride[0] * self.shape.stride[1] * self.ph * self.pw
    }

    /// One channel's `h × w` plane `src` into its phase planes `dst` (zeroed beforehand).
    fn split(&self, src: &[f32], dst: &mut [f32]) {
        let ConvShape { h, w, .. } = self.shape;
        let [sh, sw] = self.shape.stride;
        let [top, left, ..] = self.shape.padding;
        for (y, line) in src.chunks_exact(w).enumerate().take(h) {
            let (py, i) = ((y + top) % sh, (y + top) / sh);
            for px in 0..sw {
                // Input columns x ≡ px − left (mod sw) land in this phase at (x + left) / sw.
                let x0 = (px + sw - left % sw) % sw;
                if x0 >= w {
                    continue;
                }
                let j0 = (x0 + left) / sw;
                let plane = &mut dst[(py * sw + px) * self.ph * self.pw..][..self.ph * self.pw];
                let row = &mut plane[i * self.pw + j0..(i + 1) * self.pw];
                match sw {
                    1 => row[..w].copy_from_slice(line),
                    2 => gather::<2>(&mut row[..(w - x0).div_ceil(2)], &line[x0..]),
                    _ => gather_strided(&mut row[..(w - x0).div_ceil(sw)], &line[x0..], sw),
                }
            }
        }
    }

    /// The patches of output rows `oy0..oy0 + rows` of one sample (its channels' phase planes
    /// `planes`) as a `(c·kh·kw) × (rows·ow)` matrix, row `(ch·kh + ky)·kw + kx` holding the
    /// padded input at `(oy·sh + ky, ox·sw + kx)`.
    fn im2col(&self, planes: &[f32], oy0: usize, rows: usize, ow: usize, col: &mut [f32]) {
        let [kh, kw] = self.shape.kernel;
        let [sh, sw] = self.shape.stride;
        let cols = rows * ow;
        for (ch, phases) in planes.chunks_exact(self.per_channel()).enumerate() {
            for ky in 0..kh {
                for kx in 0..kw {
                    let plane = &phases[((ky % sh) * sw + kx % sw) * self.ph * self.pw..];
                    let (dy, dx) = (ky / sh, kx / sw);
                    let row = &mut col[((ch * kh + ky) * kw + kx) * cols..][..cols];
                    for (r, dst) in row.chunks_exact_mut(ow).enumerate() {
                        let at = (oy0 + r + dy) * self.pw + dx;
                        dst.copy_from_slice(&plane[at..at + ow]);
                    }
                }
            }
        }
    }
}

/// `dst[j] = src[j·S]`, as chunks of `S` so that the loop vectorises (no index to bound-check).
fn gather<const S: usize>(dst: &mut [f32], src: &[f32]) {
    let whole = (src.len() / S).min(dst.len());
    let (head, tail) = dst.split_at_mut(whole);
    for (d, chunk) in head.iter_mut().zip(src.chunks_exact(S)) {
        *d = chunk[0];
    }
    for (j, d) in tail.iter_mut().enumerate() {
        *d = src[(whole + j) * S];
    }
}

/// `dst[j] = src[j·stride]`.
fn gather_strided(dst: &mut [f32], src: &[f32], stride: usize) {
    for (d, s) in dst.iter_mut().zip(src.iter().step_by(stride)) {
        *d = *s;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The convolution by its definition, one output value at a time.
    fn direct(shape: &ConvShape, x: &[f32], weight: &[f32], bias: &[f32]) -> Vec<f32> {
        let [oh, ow] = shape.out_hw().unwrap();
        let ConvShape { n, c, h, w, o, .. } = *shape;
        let [kh, kw] = shape.kernel;
        let [top, left, ..] = shape.padding;
        let mut out = vec![0.0f32; n * o * oh * ow];
        for s in 0..n {
            for oc in 0..o {
                for oy in 0..oh {
                    for ox in 0..ow {
                        let mut acc = bias[oc] as f64;
                        for ic in 0..c {
                            for ky in 0..kh {
                                for kx in 0..kw {
                                    let iy = (oy * shape.stride[0] + ky) as isize - top as isize;
                                    let ix = (ox * shape.stride[1] + kx) as isize - left as isize;
                                    if iy < 0 || ix < 0 || iy >= h as isize || ix >= w as isize {
                                        continue;
                                    }
                                    let xi = ((s * c + ic) * h + iy as usize) * w + ix as usize;
                                    let wi = ((oc * c + ic) * kh + ky) * kw + kx;
                                    acc += x[xi] as f64 * weight[wi] as f64;
                                }
                            }
                        }
                        out[((s * o + oc) * oh + oy) * ow + ox] = acc as f32;
                    }
                }
            }
        }
        out
    }

    fn values(len: usize, seed: u32) -> Vec<f32> {
        // A fixed, sign-changing sequence; the oracle is the definition, not these numbers.
        (0..len as u32)
            .map(|i| {
                ((i.wrapping_mul(2_654_435_761).wrapping_add(seed) >> 8) % 2001) as f32 / 1000.0
                    - 1.0
            })
            .collect()
    }

    fn check(shape: ConvShape) {
        let k = shape.c * shape.kernel[0] * shape.kernel[1];
        let x = values(shape.n * shape.c * shape.h * shape.w, 1);
        let wt = values(shape.o * k, 2);
        let b = values(shape.o, 3);
        let want = direct(&shape, &x, &wt, &b);
        for relu in [false, true] {
            let got = forward(&shape, &x, &wt, &b, relu);
            assert_eq!(got.len(), want.len());
            for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                let w = if relu { w.max(0.0) } else { *w };
                assert!(
                    (g - w).abs() <= 1e-4 * (1.0 + w.abs()),
                    "{shape:?} at {i}: {g} vs {w}"
                );
            }
        }
    }

    #[test]
    fn matches_the_definition_for_strides_paddings_and_tiles() {
        let base = ConvShape {
            n: 2,
            c: 3,
            h: 9,
            w: 11,
            o: 5,
            kernel: [3, 3],
            stride: [2, 2],
            padding: [0; 4],
        };
        check(base);
        check(ConvShape {
            padding: [1, 2, 0, 1],
            ..base
        });
        check(ConvShape {
            stride: [1, 1],
            padding: [1; 4],
            ..base
        });
        check(ConvShape {
            kernel: [1, 1],
            stride: [1, 1],
            ..base
        });
        check(ConvShape {
            kernel: [7, 7],
            h: 16,
            w: 17,
            ..base
        });
        check(ConvShape {
            stride: [1, 3],
            kernel: [2, 3],
            ..base
        });
        // Wide rows: one output row per tile, and a last tile shorter than the others.
        check(ConvShape {
            n: 1,
            h: 7,
            w: 2 * TILE_COLUMNS + 9,
            stride: [1, 1],
            ..base
        });
        // Many rows per tile and a partial last tile.
        check(ConvShape {
            n: 1,
            c: 1,
            o: 2,
            h: 301,
            w: 20,
            stride: [1, 1],
            ..base
        });
    }

    #[test]
    fn the_thread_count_does_not_change_a_value() {
        let shape = ConvShape {
            n: 1,
            c: 6,
            h: 60,
            w: 90,
            o: 16,
            kernel: [3, 3],
            stride: [2, 2],
            padding: [0; 4],
        };
        let x = values(6 * 60 * 90, 4);
        let wt = values(16 * 54, 5);
        let b = values(16, 6);
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| forward(&shape, &x, &wt, &b, true))
        };
        assert_eq!(run(1), run(3));
    }
}
