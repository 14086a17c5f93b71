//! Synthetic training data with the structure of real T tensors: a bright person-sized rectangle
//! in the RGB channels, DVS events on its vertical edges (positive on the left, negative on the
//! right, as for a subject moving left), a radar column at its horizontal centre from its foot
//! upward, and sparse noise everywhere. Presence is random; absent frames show background and noise
//! only. Sample `i` is a pure function of (seed, i).

use std::convert::Infallible;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::sample::{SampleSource, TrainSample};

/// A deterministic synthetic data set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SyntheticSource {
    /// Number of samples.
    pub len: usize,
    /// Rows.
    pub height: usize,
    /// Columns.
    pub width: usize,
    /// Probability that a sample shows a person.
    pub p_present: f64,
    /// Seed; sample i uses stream i of `ChaCha8Rng::seed_from_u64(seed)`.
    pub seed: u64,
}

impl SyntheticSource {
    /// `len` samples of `height × width`, half of them with a person.
    pub fn new(len: usize, height: usize, width: usize, seed: u64) -> Self {
        SyntheticSource {
            len,
            height,
            width,
            p_present: 0.5,
            seed,
        }
    }

    /// Sample `i`.
    pub fn sample(&self, i: usize) -> TrainSample {
        let (h, w) = (self.height, self.width);
        let plane = h * w;
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(i as u64);
        let mut t = vec![0f32; 6 * plane];
        // Background: dark, slightly textured RGB.
        let base: [f32; 3] = [
            rng.random_range(0.05..0.3),
            rng.random_range(0.05..0.3),
            rng.random_range(0.05..0.3),
        ];
        for c in 0..3 {
            for v in &mut t[c * plane..(c + 1) * plane] {
                *v = (base[c] + rng.random_range(-0.05..0.05f32)).clamp(0.0, 1.0);
            }
        }
        // Sparse DVS noise.
        for _ in 0..plane / 100 {
            let c = 3 + rng.random_range(0..2usize);
            t[c * plane + rng.random_range(0..plane)] = rng.random_range(0.05..1.0);
        }
        let present = rng.random_bool(self.p_present);
        let mut bbox = [0f32; 4];
        if present {
            let bw = rng.random_range(0.15..0.35f32);
            let bh = rng.random_range(0.3..0.6f32);
            let x1 = rng.random_range(0.0..1.0 - bw);
            let y1 = rng.random_range(0.0..1.0 - bh);
            bbox = [x1, y1, x1 + bw, y1 + bh];
            let px = |x: f32| ((x * w as f32) as usize).min(w - 1);
            let py = |y: f32| ((y * h as f32) as usize).min(h - 1);
            let (c1, r1, c2, r2) = (px(bbox[0]), py(bbox[1]), px(bbox[2]), py(bbox[3]));
            let color: [f32; 3] = [
                rng.random_range(0.7..1.0),
                rng.random_range(0.6..1.0),
                rng.random_range(0.5..1.0),
            ];
            for r in r1..=r2 {
                for c in c1..=c2 {
                    for (ch, col) in color.iter().enumerate() {
                        t[ch * plane + r * w + c] = *col;
                    }
                }
                t[3 * plane + r * w + c1] = rng.random_range(0.3..1.0);
                t[4 * plane + r * w + c2] = rng.random_range(0.3..1.0);
            }
            let depth = rng.random_range(0.2..0.9f32);
            let cx = (c1 + c2) / 2;
            for r in r1..=r2 {
                t[5 * plane + r * w + cx] = depth;
            }
        }
        TrainSample {
            tensor: t,
            height: h,
            width: w,
            present,
            bbox,
        }
    }
}

impl SampleSource for SyntheticSource {
    type Error = Infallible;
    fn len(&self) -> usize {
        self.len
    }
    fn get(&self, i: usize) -> Result<TrainSample, Infallible> {
        Ok(self.sample(i))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_are_valid_deterministic_and_mixed() {
        let src = SyntheticSource::new(64, 32, 40, 9);
        let mut present = 0;
        for i in 0..src.len {
            let s = src.sample(i);
            s.check(i, 32, 40).unwrap();
            assert_eq!(s, src.sample(i));
            if s.present {
                present += 1;
                // The radar column sits at the box's centre column, inside the box rows.
                let plane = 32 * 40;
                let cols: Vec<usize> = (0..plane)
                    .filter(|&k| s.tensor[5 * plane + k] > 0.0)
                    .map(|k| k % 40)
                    .collect();
                let cx = (s.bbox[0] + s.bbox[2]) / 2.0 * 40.0;
                assert!(
                    cols.iter().all(|&c| (c as f32 - cx).abs() <= 1.5),
                    "{cols:?} vs {cx}"
                );
            } else {
                assert!(s.tensor[5 * 32 * 40..].iter().all(|&v| v == 0.0));
            }
        }
        assert!((16..=48).contains(&present), "{present}");
        assert_ne!(src.sample(0), src.sample(1));
    }
}
