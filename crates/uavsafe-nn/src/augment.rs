//! Training-time augmentation that keeps the six channels of T aligned: a left–right mirror and
//! a translation move RGB, both DVS polarities and the radar columns together (the columns are
//! already in image coordinates), and the box with them; a brightness gain touches RGB only,
//! since the DVS responds to log-intensity *changes* and the radar not to light at all.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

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
    };

    /// Whether anything is applied.
    pub fn is_none(&self) -> bool {
        *self == Augment::NONE
    }

    /// Ranges: probabilities in [0, 1], shift in [0, 0.5), 0 < gain low ≤ high.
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
        Ok(())
    }

    /// Augments `samples` in place (tensor and box), drawing exactly four numbers per sample from
    /// `rng` whatever the settings, so the stream does not depend on them. A box pushed partly out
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
        }
    }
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
            rgb_gain: [1.0, 1.0],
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
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }
}
