//! Training-time augmentation that keeps the six channels of T aligned: a left–right mirror and
//! a translation move RGB, both DVS polarities and the radar columns together (the columns are
//! already in image coordinates), and the box with them; a brightness gain touches RGB only,
//! since the DVS responds to log-intensity *changes* and the radar not to light at all. A zoom-out
//! (SSD's "expand") shrinks all six channels and the box together into a random place of the
//! frame, so that a training set with few far people still shows the network small ones: the radar
//! columns shrink with the person, as a farther reflector's do.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::dropout::MODALITY_CHANNELS;
use crate::error::{NnError, Result};
use crate::model::INPUT_CHANNELS;
use crate::sample::TrainSample;

/// What augmentation a training run applies (all off by default, as in the paper).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Augment {
    /// Probability of mirroring a sample left–right.
    pub hflip: f32,
    /// Largest translation, as a fraction of the width (and of the height); each sample is moved
    /// by a whole number of pixels drawn uniformly in ±shift·size, uncovered pixels are zero.
    pub shift: f32,
    /// Range of the factor that multiplies the RGB channels (then clamped to 1); `[1, 1]` is off.
    pub rgb_gain: [f32; 2],
    /// Probability of a zoom-out: the whole sample shrunk by a factor drawn from `zoom_scale` and
    /// placed uniformly in the frame; RGB around it is filled with the sample's mean colour, the
    /// DVS and radar planes with 0 (no events, no detections).
    pub zoom_out: f32,
    /// Range of the zoom-out's linear scale factor, `0 < low ≤ high ≤ 1`.
    pub zoom_scale: [f32; 2],
}

impl Default for Augment {
    fn default() -> Self {
        Augment::NONE
    }
}

impl Augment {
    /// No augmentation.
    pub const NONE: Augment = Augment {
        hflip: 0.0,
        shift: 0.0,
        rgb_gain: [1.0, 1.0],
        zoom_out: 0.0,
        zoom_scale: [1.0, 1.0],
    };

    /// Whether anything is applied.
    pub fn is_none(&self) -> bool {
        *self == Augment::NONE
    }

    /// Ranges: probabilities in [0, 1], shift in [0, 0.5), 0 < gain low ≤ high, 0 < zoom scale
    /// low ≤ high ≤ 1.
    pub fn validate(&self) -> Result<()> {
        if !(0.0..=1.0).contains(&self.hflip) {
            return Err(NnError::Config(format!(
                "augment.hflip {} is not a probability",
                self.hflip
            )));
        }
        if !(0.0..0.5).contains(&self.shift) {
            return Err(NnError::Config(format!(
                "augment.shift {} must be in [0, 0.5)",
                self.shift
            )));
        }
        let [lo, hi] = self.rgb_gain;
        if !(lo > 0.0 && lo <= hi && hi.is_finite()) {
            return Err(NnError::Config(format!(
                "augment.rgb_gain [{lo}, {hi}] must satisfy 0 < low <= high"
            )));
        }
        if !(0.0..=1.0).contains(&self.zoom_out) {
            return Err(NnError::Config(format!(
                "augment.zoom_out {} is not a probability",
                self.zoom_out
            )));
        }
        let [lo, hi] = self.zoom_scale;
        if !(lo > 0.0 && lo <= hi && hi <= 1.0) {
            return Err(NnError::Config(format!(
                "augment.zoom_scale [{lo}, {hi}] must satisfy 0 < low <= high <= 1"
            )));
        }
        Ok(())
    }

    /// Augments `samples` in place (tensor and box), drawing exactly four numbers per sample from
    /// `rng` whatever the settings, so the stream does not depend on them, and four more when
    /// `zoom_out` is above 0 (so that runs without it draw what they drew before it existed). A box
    /// pushed partly out
    /// of the image is clipped to it, as a labeller would box the visible part; a shift that would
    /// push a present box out entirely is not applied, so a sample's presence never changes.
    pub fn apply(&self, samples: &mut [TrainSample], rng: &mut ChaCha8Rng) {
        for s in samples {
            let u: [f32; 4] = std::array::from_fn(|_| rng.random());
            if self.is_none() {
                continue;
            }
            let (h, w) = (s.height, s.width);
            if u[0] < self.hflip {
                mirror(&mut s.tensor, h, w);
                let [x1, y1, x2, y2] = s.bbox;
                s.bbox = [1.0 - x2, y1, 1.0 - x1, y2];
            }
            let max_dx = (self.shift * w as f32).floor() as i64;
            let max_dy = (self.shift * h as f32).floor() as i64;
            let pick = |u: f32, m: i64| ((u * (2 * m + 1) as f32).floor() as i64 - m).clamp(-m, m);
            let (dx, dy) = (pick(u[1], max_dx), pick(u[2], max_dy));
            if dx != 0 || dy != 0 {
                let [x1, y1, x2, y2] = s.bbox;
                let (fx, fy) = (dx as f32 / w as f32, dy as f32 / h as f32);
                let b = [
                    (x1 + fx).clamp(0.0, 1.0),
                    (y1 + fy).clamp(0.0, 1.0),
                    (x2 + fx).clamp(0.0, 1.0),
                    (y2 + fy).clamp(0.0, 1.0),
                ];
                if !s.present || (b[2] > b[0] && b[3] > b[1]) {
                    translate(&mut s.tensor, h, w, dx, dy);
                    s.bbox = b;
                }
            }
            let [lo, hi] = self.rgb_gain;
            if hi > lo || lo != 1.0 {
                let g = lo + (hi - lo) * u[3];
                for v in &mut s.tensor[..3 * h * w] {
                    *v = (*v * g).min(1.0);
                }
            }
            if self.zoom_out > 0.0 {
                let z: [f32; 4] = std::array::from_fn(|_| rng.random());
                if z[0] < self.zoom_out {
                    let [lo, hi] = self.zoom_scale;
                    let k = lo + (hi - lo) * z[1];
                    let nh = ((k * h as f32).round() as usize).clamp(1, h);
                    let nw = ((k * w as f32).round() as usize).clamp(1, w);
                    let oy = ((z[2] * (h - nh + 1) as f32) as usize).min(h - nh);
                    let ox = ((z[3] * (w - nw + 1) as f32) as usize).min(w - nw);
                    shrink(&mut s.tensor, h, w, (nh, nw), (oy, ox));
                    let [x1, y1, x2, y2] = s.bbox;
                    let (sx, sy) = (nw as f32 / w as f32, nh as f32 / h as f32);
                    let (fx, fy) = (ox as f32 / w as f32, oy as f32 / h as f32);
                    s.bbox = [fx + x1 * sx, fy + y1 * sy, fx + x2 * sx, fy + y2 * sy];
                }
            }
        }
    }
}

/// Shrinks every channel of a `6 × h × w` CHW tensor to `nh × nw` by area averaging (each output
/// pixel is the mean of the input area it covers) and places it with its top-left corner at
/// `(oy, ox)`; around it, the RGB channels take their own mean and the others 0.
fn shrink(t: &mut [f32], h: usize, w: usize, (nh, nw): (usize, usize), (oy, ox): (usize, usize)) {
    let rows = area_weights(h, nh);
    let cols = area_weights(w, nw);
    let plane = h * w;
    let mut narrow = vec![0.0f32; h * nw];
    for c in 0..INPUT_CHANNELS {
        let src = &t[c * plane..(c + 1) * plane];
        let fill = if MODALITY_CHANNELS[0].contains(&c) {
            src.iter().sum::<f32>() / plane as f32
        } else {
            0.0
        };
        for (y, row) in src.chunks(w).enumerate() {
            for (x, taps) in cols.iter().enumerate() {
                narrow[y * nw + x] = taps.iter().map(|&(i, wt)| row[i] * wt).sum();
            }
        }
        let dst = &mut t[c * plane..(c + 1) * plane];
        dst.fill(fill);
        for (y, taps) in rows.iter().enumerate() {
            let out = &mut dst[(oy + y) * w + ox..(oy + y) * w + ox + nw];
            out.fill(0.0);
            for &(i, wt) in taps {
                for (o, v) in out.iter_mut().zip(&narrow[i * nw..(i + 1) * nw]) {
                    *o += wt * v;
                }
            }
        }
    }
}

/// For each of the `m` output cells of a length-`n` axis shrunk to `m ≤ n`, the input cells it
/// covers and their weights (the covered share of each, over the cell's width `n / m`; they sum
/// to 1).
fn area_weights(n: usize, m: usize) -> Vec<Vec<(usize, f32)>> {
    let step = n as f64 / m as f64;
    (0..m)
        .map(|j| {
            let (a, b) = (j as f64 * step, (j + 1) as f64 * step);
            let first = a.floor() as usize;
            let last = (b.ceil() as usize).min(n);
            (first..last)
                .filter_map(|i| {
                    let cover = (b.min(i as f64 + 1.0) - a.max(i as f64)).max(0.0);
                    (cover > 1e-9).then(|| (i, (cover / step) as f32))
                })
                .collect()
        })
        .collect()
}

/// Mirrors every row of every channel of a `6 × h × w` CHW tensor.
fn mirror(t: &mut [f32], h: usize, w: usize) {
    for row in t.chunks_mut(w).take(INPUT_CHANNELS * h) {
        row.reverse();
    }
}

/// Moves every channel of a `6 × h × w` CHW tensor by (dx, dy) pixels; uncovered pixels are 0.
fn translate(t: &mut [f32], h: usize, w: usize, dx: i64, dy: i64) {
    let mut out = vec![0.0f32; t.len()];
    let (h, w) = (h as i64, w as i64);
    for c in 0..INPUT_CHANNELS as i64 {
        for y in 0..h {
            let sy = y - dy;
            if !(0..h).contains(&sy) {
                continue;
            }
            let x0 = dx.max(0);
            let x1 = (w + dx).min(w);
            if x1 <= x0 {
                continue;
            }
            let dst = ((c * h + y) * w + x0) as usize;
            let src = ((c * h + sy) * w + (x0 - dx)) as usize;
            let n = (x1 - x0) as usize;
            out[dst..dst + n].copy_from_slice(&t[src..src + n]);
        }
    }
    t.copy_from_slice(&out);
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// A sample with a bright rectangle on every channel exactly where its box says.
    fn boxed_sample(h: usize, w: usize, px: [usize; 4]) -> TrainSample {
        let mut tensor = vec![0.0f32; INPUT_CHANNELS * h * w];
        let [x1, y1, x2, y2] = px;
        for c in 0..INPUT_CHANNELS {
            for y in y1..y2 {
                for x in x1..x2 {
                    tensor[(c * h + y) * w + x] = 0.5;
                }
            }
        }
        TrainSample {
            tensor,
            height: h,
            width: w,
            present: true,
            bbox: [
                x1 as f32 / w as f32,
                y1 as f32 / h as f32,
                x2 as f32 / w as f32,
                y2 as f32 / h as f32,
            ],
        }
    }

    /// The box (normalised) of the non-zero pixels of channel `c`.
    fn extent(s: &TrainSample, c: usize) -> [f32; 4] {
        let (h, w) = (s.height, s.width);
        let (mut x1, mut y1, mut x2, mut y2) = (w, h, 0, 0);
        for y in 0..h {
            for x in 0..w {
                if s.tensor[(c * h + y) * w + x] > 0.0 {
                    x1 = x1.min(x);
                    y1 = y1.min(y);
                    x2 = x2.max(x + 1);
                    y2 = y2.max(y + 1);
                }
            }
        }
        [
            x1 as f32 / w as f32,
            y1 as f32 / h as f32,
            x2 as f32 / w as f32,
            y2 as f32 / h as f32,
        ]
    }

    #[test]
    fn the_box_follows_what_every_channel_shows() {
        let aug = Augment {
            hflip: 0.5,
            shift: 0.2,
            ..Augment::NONE
        };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut flipped_or_moved = 0;
        for k in 0..40 {
            let mut s = vec![boxed_sample(20, 30, [8 + k % 5, 4, 14 + k % 5, 15])];
            let before = s[0].bbox;
            aug.apply(&mut s, &mut rng);
            if s[0].bbox != before {
                flipped_or_moved += 1;
            }
            assert!(s[0].present);
            for c in 0..INPUT_CHANNELS {
                let e = extent(&s[0], c);
                for (a, b) in e.iter().zip(s[0].bbox) {
                    assert!(
                        (a - b).abs() < 1e-6,
                        "channel {c}: {e:?} vs {:?}",
                        s[0].bbox
                    );
                }
            }
        }
        assert!(flipped_or_moved > 20, "{flipped_or_moved}");
    }

    /// The mass and the centre of mass of channel `c`.
    fn moments(s: &TrainSample, c: usize) -> (f64, f64, f64) {
        let (h, w) = (s.height, s.width);
        let (mut m, mut mx, mut my) = (0.0, 0.0, 0.0);
        for y in 0..h {
            for x in 0..w {
                let v = s.tensor[(c * h + y) * w + x] as f64;
                m += v;
                mx += v * (x as f64 + 0.5);
                my += v * (y as f64 + 0.5);
            }
        }
        (m, mx / m, my / m)
    }

    #[test]
    fn a_zoom_out_by_half_shrinks_every_channel_onto_the_box() {
        let aug = Augment {
            zoom_out: 1.0,
            zoom_scale: [0.5, 0.5],
            ..Augment::NONE
        };
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..20 {
            let mut s = vec![boxed_sample(20, 30, [8, 4, 16, 14])];
            aug.apply(&mut s, &mut rng);
            let b = s[0].bbox;
            // A 4 × 5 pixel person (half of 8 × 10), on whole pixels.
            assert!(((b[2] - b[0]) * 30.0 - 4.0).abs() < 1e-4, "{b:?}");
            assert!(((b[3] - b[1]) * 20.0 - 5.0).abs() < 1e-4, "{b:?}");
            for c in 3..INPUT_CHANNELS {
                let e = extent(&s[0], c);
                for (a, b) in e.iter().zip(b) {
                    assert!((a - b).abs() < 1e-6, "channel {c}: {e:?} vs {b:?}");
                }
            }
            // RGB: the person's value inside the box, the frame's mean colour around it.
            let mean = 0.5 * 80.0 / 600.0;
            let (x, y) = ((b[0] * 30.0) as usize, (b[1] * 20.0) as usize);
            assert!((s[0].tensor[y * 30 + x] - 0.5).abs() < 1e-6);
            let outside = if y > 0 { 0 } else { 19 * 30 + 29 };
            assert!((s[0].tensor[outside] - mean).abs() < 1e-6);
        }
    }

    #[test]
    fn any_zoom_out_keeps_the_mass_on_the_box_and_draws_only_when_on() {
        let aug = Augment {
            zoom_out: 0.7,
            zoom_scale: [0.3, 1.0],
            ..Augment::NONE
        };
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut zoomed = 0;
        for k in 0..60 {
            let orig = boxed_sample(26, 35, [5 + k % 7, 3, 17 + k % 7, 21]);
            let mut s = vec![orig.clone()];
            aug.apply(&mut s, &mut rng);
            let b = s[0].bbox;
            assert!(s[0].present && b.iter().all(|v| (0.0..=1.0).contains(v)));
            assert!(s[0].tensor.iter().all(|v| (0.0..=1.0).contains(v)));
            let area = |b: [f32; 4]| ((b[2] - b[0]) * (b[3] - b[1])) as f64;
            let ratio = area(b) / area(orig.bbox);
            if ratio < 0.999 {
                zoomed += 1;
            }
            for c in 3..INPUT_CHANNELS {
                // Area averaging keeps the mass in proportion to the area, centred on the box
                // (to within the half pixel that gathering into output cells moves it).
                let (m0, _, _) = moments(&orig, c);
                let (m, cx, cy) = moments(&s[0], c);
                assert!((m / m0 - ratio).abs() < 1e-3, "{m} {m0} {ratio}");
                let (bx, by) = (0.5 * (b[0] + b[2]) * 35.0, 0.5 * (b[1] + b[3]) * 26.0);
                assert!((cx - bx as f64).abs() <= 0.5 && (cy - by as f64).abs() <= 0.5);
            }
        }
        assert!((30..55).contains(&zoomed), "{zoomed} of 60 zoomed out");
        // Off, it draws the four numbers it always drew.
        let (mut a, mut b) = (ChaCha8Rng::seed_from_u64(1), ChaCha8Rng::seed_from_u64(1));
        let mut s = vec![boxed_sample(10, 12, [2, 2, 6, 8])];
        Augment::NONE.apply(&mut s, &mut a);
        let _: [f32; 4] = std::array::from_fn(|_| b.random());
        assert_eq!(a.random::<u64>(), b.random::<u64>());
    }

    #[test]
    fn gain_changes_rgb_only_and_none_changes_nothing() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let orig = boxed_sample(10, 12, [2, 2, 6, 8]);
        let mut s = vec![orig.clone()];
        Augment::NONE.apply(&mut s, &mut rng);
        assert_eq!(s[0], orig);
        let gain = Augment {
            rgb_gain: [1.5, 1.5],
            ..Augment::NONE
        };
        gain.apply(&mut s, &mut rng);
        let plane = 10 * 12;
        let max = |c: usize| {
            s[0].tensor[c * plane..(c + 1) * plane]
                .iter()
                .cloned()
                .fold(0.0, f32::max)
        };
        assert_eq!(max(0), 0.75);
        assert_eq!(max(3), 0.5);
        assert_eq!(max(5), 0.5);
        assert_eq!(s[0].bbox, orig.bbox);
    }

    #[test]
    fn rejects_bad_settings() {
        for bad in [
            Augment {
                hflip: 1.5,
                ..Augment::NONE
            },
            Augment {
                shift: 0.7,
                ..Augment::NONE
            },
            Augment {
                rgb_gain: [1.2, 0.8],
                ..Augment::NONE
            },
            Augment {
                zoom_out: -0.1,
                ..Augment::NONE
            },
            Augment {
                zoom_scale: [0.5, 1.2],
                ..Augment::NONE
            },
            Augment {
                zoom_scale: [0.0, 0.5],
                ..Augment::NONE
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }
}
