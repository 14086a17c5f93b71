//! The 6-channel input tensor T (DESIGN.md §6, paper eq. 10): R, G, B of the APS frame / 255, the
//! eq. 8 DVS frames (positive, negative) and the radar columns, CHW f32 in [0, 1], at full
//! resolution or an integer downscale s (RGB box-averaged over s×s, DVS events binned into the
//! coarse pixels, radar columns drawn at the coarse resolution). Gray APS frames go to all three
//! colour channels.

use serde::{Deserialize, Serialize};
use uavsafe_sensors::camera::Intrinsics;
use uavsafe_sensors::{Detection, Event, Frame, PixelFormat};

use crate::dvs::{AccumStats, DVS_WINDOW_US, DvsAccumulator};
use crate::error::DataError;
use crate::projection::RadarProjector;

/// Number of channels of T.
pub const CHANNELS: usize = 6;

/// Channel ranges of the three modalities in T: RGB, DVS, radar.
pub const MODALITY_CHANNELS: [std::ops::Range<usize>; 3] = [0..3, 3..5, 5..6];

/// Resolution of T.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct TensorSpec {
    /// Integer downscale ≥ 1 (1 = 6×260×346).
    pub downscale: u32,
}

impl Default for TensorSpec {
    fn default() -> Self {
        TensorSpec { downscale: 1 }
    }
}

impl TensorSpec {
    /// (height, width) of each channel for a camera of `intrinsics`.
    pub fn dims(&self, intrinsics: &Intrinsics) -> (usize, usize) {
        let s = self.downscale.max(1) as usize;
        (
            intrinsics.height as usize / s,
            intrinsics.width as usize / s,
        )
    }

    /// The one rule that matches a model's input to a recording: the spec whose tensor for a
    /// camera of `intrinsics` is `input` = (height, width), i.e. the integer downscale `s ≥ 1`
    /// with [`TensorSpec::dims`] equal to `input`. Training, `uavsafe detect`, `uavsafe eval`,
    /// the int8 calibration and the experiment all size their tensors by it.
    pub fn for_input(
        intrinsics: &Intrinsics,
        input: (usize, usize),
    ) -> Result<TensorSpec, DataError> {
        let largest = intrinsics.height.min(intrinsics.width).max(1);
        (1..=largest)
            .map(|downscale| TensorSpec { downscale })
            .find(|spec| spec.dims(intrinsics) == input)
            .ok_or_else(|| {
                DataError::invalid(
                    "model input",
                    format!(
                        "{}×{} is no integer downscale of the {}×{} camera",
                        input.0, input.1, intrinsics.height, intrinsics.width
                    ),
                )
            })
    }
}

/// What went into one tensor.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TensorStats {
    /// DVS accumulation counts.
    pub dvs: AccumStats,
    /// Radar columns drawn.
    pub columns: usize,
    /// `true` when the radar channel is empty because the altitude is unknown or no calibration is set.
    pub radar_skipped: bool,
}

/// Builds tensors; keeps its buffers between frames.
#[derive(Debug, Clone)]
pub struct TensorBuilder {
    spec: TensorSpec,
    width: usize,
    height: usize,
    out_w: usize,
    out_h: usize,
    dvs: DvsAccumulator,
    projector: Option<RadarProjector>,
}

impl TensorBuilder {
    /// For a camera of `intrinsics`; without a projector the radar channel stays zero.
    pub fn new(
        spec: TensorSpec,
        intrinsics: &Intrinsics,
        projector: Option<RadarProjector>,
    ) -> Result<Self, DataError> {
        let s = spec.downscale as usize;
        let (out_h, out_w) = spec.dims(intrinsics);
        if s == 0 || out_h == 0 || out_w == 0 {
            return Err(DataError::invalid(
                "TensorSpec",
                format!(
                    "downscale {} of a {}x{} camera: expected 1 ..= the image size",
                    spec.downscale, intrinsics.width, intrinsics.height
                ),
            ));
        }
        let (width, height) = (intrinsics.width as usize, intrinsics.height as usize);
        Ok(TensorBuilder {
            spec,
            width,
            height,
            out_w,
            out_h,
            dvs: DvsAccumulator::new(width, height, s),
            projector,
        })
    }

    /// (height, width) of each channel.
    pub fn dims(&self) -> (usize, usize) {
        (self.out_h, self.out_w)
    }

    /// Length of one tensor: 6·H·W.
    pub fn len(&self) -> usize {
        CHANNELS * self.out_h * self.out_w
    }

    /// Always `false` (a tensor has at least one element per channel).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Fills `out` (length [`TensorBuilder::len`]) with T for `frame`: DVS over the events of
    /// `events` in `[frame.t_us − ΔT, frame.t_us)` (others ignored), radar columns of `detections`
    /// at camera height `height_m` (none drawn when `None`).
    pub fn build(
        &mut self,
        frame: &Frame,
        events: &[Event],
        detections: &[Detection],
        height_m: Option<f64>,
        out: &mut [f32],
    ) -> Result<TensorStats, DataError> {
        if (frame.width as usize, frame.height as usize) != (self.width, self.height)
            || frame.pixels.len() != self.width * self.height * frame.format.channels()
        {
            return Err(DataError::invalid(
                format!("frame at t_us = {}", frame.t_us),
                format!(
                    "{}x{} {:?} with {} bytes: expected {}x{}",
                    frame.width,
                    frame.height,
                    frame.format,
                    frame.pixels.len(),
                    self.width,
                    self.height
                ),
            ));
        }
        if out.len() != self.len() {
            return Err(DataError::invalid(
                "tensor buffer",
                format!("length {}: expected {}", out.len(), self.len()),
            ));
        }
        let n = self.out_h * self.out_w;
        let (rgb, rest) = out.split_at_mut(3 * n);
        self.rgb(frame, rgb);
        let (pos, rest) = rest.split_at_mut(n);
        let (neg, radar) = rest.split_at_mut(n);
        let t0 = frame.t_us.saturating_sub(DVS_WINDOW_US);
        let dvs = self.dvs.accumulate(events, t0, DVS_WINDOW_US);
        self.dvs.finish(DVS_WINDOW_US, pos, neg);
        radar.fill(0.0);
        let mut stats = TensorStats {
            dvs,
            ..TensorStats::default()
        };
        match (&self.projector, height_m) {
            (Some(p), Some(h)) if h.is_finite() => {
                stats.columns = p.draw(
                    detections,
                    h,
                    self.out_w,
                    self.out_h,
                    self.spec.downscale as usize,
                    radar,
                );
            }
            _ => stats.radar_skipped = !detections.is_empty(),
        }
        Ok(stats)
    }

    fn rgb(&self, frame: &Frame, out: &mut [f32]) {
        let n = self.out_h * self.out_w;
        let c = frame.format.channels();
        let px = &frame.pixels;
        // Source byte offsets of R, G, B within a pixel.
        let (ro, go, bo) = match frame.format {
            PixelFormat::Gray => (0, 0, 0),
            PixelFormat::Bgr | PixelFormat::Bgra => (2, 1, 0),
        };
        let (r_out, rest) = out.split_at_mut(n);
        let (g_out, b_out) = rest.split_at_mut(n);
        let s = self.spec.downscale as usize;
        if s == 1 {
            // The pixel's layout as constants, so that the loop compiles without index checks.
            match frame.format {
                PixelFormat::Gray => planes::<1, 0, 0, 0>(px, r_out, g_out, b_out),
                PixelFormat::Bgr => planes::<3, 2, 1, 0>(px, r_out, g_out, b_out),
                PixelFormat::Bgra => planes::<4, 2, 1, 0>(px, r_out, g_out, b_out),
            }
            return;
        }
        let inv = 1.0 / (255.0 * (s * s) as f32);
        let mut acc = vec![[0u32; 3]; self.out_w];
        for oy in 0..self.out_h {
            acc.iter_mut().for_each(|a| *a = [0; 3]);
            for y in oy * s..(oy + 1) * s {
                let row = &px[y * self.width * c..(y * self.width + self.out_w * s) * c];
                for (x, p) in row.chunks_exact(c).enumerate() {
                    let a = &mut acc[x / s];
                    a[0] += p[ro] as u32;
                    a[1] += p[go] as u32;
                    a[2] += p[bo] as u32;
                }
            }
            for (ox, a) in acc.iter().enumerate() {
                let i = oy * self.out_w + ox;
                r_out[i] = a[0] as f32 * inv;
                g_out[i] = a[1] as f32 * inv;
                b_out[i] = a[2] as f32 * inv;
            }
        }
    }
}

/// R, G and B of `C`-byte pixels (R at byte `R` of a pixel, G at `G`, B at `B`) as v / 255, each
/// exactly the quotient, into three planes.
fn planes<const C: usize, const R: usize, const G: usize, const B: usize>(
    px: &[u8],
    r_out: &mut [f32],
    g_out: &mut [f32],
    b_out: &mut [f32],
) {
    let lut: [f32; 256] = std::array::from_fn(|v| v as f32 / 255.0);
    let planes = r_out.iter_mut().zip(g_out.iter_mut()).zip(b_out.iter_mut());
    for (p, ((r, g), b)) in px.chunks_exact(C).zip(planes) {
        *r = lut[p[R] as usize];
        *g = lut[p[G] as usize];
        *b = lut[p[B] as usize];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(w: u16, h: u16, format: PixelFormat, f: impl Fn(usize, usize, usize) -> u8) -> Frame {
        let c = format.channels();
        let mut pixels = Vec::new();
        for y in 0..h as usize {
            for x in 0..w as usize {
                for k in 0..c {
                    pixels.push(f(x, y, k));
                }
            }
        }
        Frame {
            t_us: 20_000,
            exposure_begin_us: 15_000,
            exposure_end_us: 19_000,
            width: w,
            height: h,
            format,
            pixels,
        }
    }

    fn intr(w: u32, h: u32) -> Intrinsics {
        Intrinsics {
            width: w,
            height: h,
            ..Intrinsics::default()
        }
    }

    #[test]
    fn the_spec_for_an_input_is_the_downscale_that_gives_it() {
        let davis = intr(346, 260);
        for (input, s) in [
            ((260, 346), 1),
            ((130, 173), 2),
            ((65, 86), 4),
            ((52, 69), 5),
        ] {
            let spec = TensorSpec::for_input(&davis, input).unwrap();
            assert_eq!(spec.downscale, s, "{input:?}");
            assert_eq!(spec.dims(&davis), input);
        }
        // The height alone is not enough: 65 rows is s = 4, whose width is 86, not 80.
        assert!(TensorSpec::for_input(&davis, (65, 80)).is_err());
        assert!(TensorSpec::for_input(&davis, (100, 133)).is_err());
        assert!(TensorSpec::for_input(&davis, (0, 0)).is_err());
    }

    #[test]
    fn bgr_goes_to_rgb_channels_and_downscale_box_averages() {
        // Blue byte = 10, green = 20·x, red = 255.
        let f = frame(4, 2, PixelFormat::Bgr, |x, _, k| [10, 20 * x as u8, 255][k]);
        let mut b = TensorBuilder::new(TensorSpec { downscale: 1 }, &intr(4, 2), None).unwrap();
        let mut t = vec![f32::NAN; b.len()];
        b.build(&f, &[], &[], None, &mut t).unwrap();
        assert_eq!(&t[0..8], &[1.0; 8]);
        assert!((t[8 + 3] - 60.0 / 255.0).abs() < 1e-7);
        assert!((t[16] - 10.0 / 255.0).abs() < 1e-7);
        assert!(t[24..].iter().all(|v| *v == 0.0));

        let mut b = TensorBuilder::new(TensorSpec { downscale: 2 }, &intr(4, 2), None).unwrap();
        let mut t = vec![f32::NAN; b.len()];
        b.build(&f, &[], &[], None, &mut t).unwrap();
        // Green of coarse pixel 1: mean of 40, 60, 40, 60 = 50.
        assert!((t[2 + 1] - 50.0 / 255.0).abs() < 1e-6, "{t:?}");
    }

    #[test]
    fn gray_goes_to_all_three_channels() {
        let f = frame(3, 2, PixelFormat::Gray, |x, y, _| (x * 50 + y * 7) as u8);
        let mut b = TensorBuilder::new(TensorSpec::default(), &intr(3, 2), None).unwrap();
        let mut t = vec![0.0; b.len()];
        b.build(&f, &[], &[], None, &mut t).unwrap();
        for i in 0..6 {
            let v = f.pixels[i] as f32 / 255.0;
            assert_eq!((t[i], t[6 + i], t[12 + i]), (v, v, v));
        }
    }

    #[test]
    fn bgra_drops_alpha_and_every_value_is_the_quotient() {
        // Every byte value in each of B, G and R; alpha (byte 3) never reaches T.
        let f = frame(16, 16, PixelFormat::Bgra, |x, y, k| {
            [
                (x * 16 + y) as u8,
                (255 - x * 16 - y) as u8,
                (y * 16 + x) as u8,
                77,
            ][k]
        });
        let mut b = TensorBuilder::new(TensorSpec::default(), &intr(16, 16), None).unwrap();
        // A buffer of an earlier tensor: building overwrites every element.
        let mut t = vec![f32::NAN; b.len()];
        b.build(&f, &[], &[], None, &mut t).unwrap();
        for (i, p) in f.pixels.chunks_exact(4).enumerate() {
            let q = |v: u8| v as f32 / 255.0;
            assert_eq!((t[i], t[256 + i], t[512 + i]), (q(p[2]), q(p[1]), q(p[0])));
        }
        assert!(t[768..].iter().all(|v| *v == 0.0));
    }

    #[test]
    fn wrong_frame_size_is_an_error_not_a_panic() {
        let f = frame(3, 2, PixelFormat::Gray, |_, _, _| 0);
        let mut b = TensorBuilder::new(TensorSpec::default(), &intr(4, 2), None).unwrap();
        let mut t = vec![0.0; b.len()];
        assert!(b.build(&f, &[], &[], None, &mut t).is_err());
        assert!(TensorBuilder::new(TensorSpec { downscale: 0 }, &intr(4, 2), None).is_err());
    }
}
