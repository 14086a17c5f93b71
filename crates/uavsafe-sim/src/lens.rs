//! Lens contamination seen by both the APS and the DVS (they share the DAVIS346 lens): dirt blotches
//! that hide the scene behind a grey veil of scattered light, and water drops that each show a small
//! inverted, blurred image of their surroundings.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::condition::{Condition, TimeSpan};
use crate::render::Image;

/// Precomputed per-pixel maps of the lens conditions of one acquisition.
#[derive(Debug, Clone, Default)]
pub struct LensEffects {
    dirt: Option<(Vec<f32>, TimeSpan)>,
    drops: Option<(Vec<u32>, TimeSpan)>,
}

const NO_DROP: u32 = u32::MAX;

impl LensEffects {
    /// Draws blotch and drop positions for the lens conditions among `conditions`.
    pub fn new(
        width: usize,
        height: usize,
        conditions: &[Condition],
        rng: &mut ChaCha8Rng,
    ) -> Self {
        let mut fx = LensEffects::default();
        for c in conditions {
            match *c {
                Condition::LensDirt { coverage, span } if coverage > 0.0 => {
                    let mut alpha = vec![0.0f32; width * height];
                    let target = (coverage.min(1.0) * (width * height) as f64) as usize;
                    let mut covered = 0usize;
                    let mut guard = 0;
                    while covered < target && guard < 10_000 {
                        guard += 1;
                        let cx = rng.random_range(0.0..width as f64);
                        let cy = rng.random_range(0.0..height as f64);
                        let r = rng.random_range(8.0..40.0f64);
                        let opacity = rng.random_range(0.6..0.95f32);
                        blot(&mut alpha, width, height, cx, cy, r, opacity);
                        covered = alpha.iter().filter(|&&a| a > 0.5).count();
                    }
                    fx.dirt = Some((alpha, span));
                }
                Condition::WaterDrops { drops, span } if drops > 0 => {
                    let mut src = vec![NO_DROP; width * height];
                    for _ in 0..drops {
                        let cx = rng.random_range(0.0..width as f64);
                        let cy = rng.random_range(0.0..height as f64);
                        let r = rng.random_range(6.0..22.0f64);
                        let k = rng.random_range(1.5..3.0f64);
                        for y in (cy - r).max(0.0) as usize..((cy + r).ceil() as usize).min(height)
                        {
                            for x in
                                (cx - r).max(0.0) as usize..((cx + r).ceil() as usize).min(width)
                            {
                                let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
                                if dx * dx + dy * dy < r * r {
                                    // Inverted and minified through the drop.
                                    let sx = (cx - k * dx).clamp(0.0, width as f64 - 1.0) as usize;
                                    let sy = (cy - k * dy).clamp(0.0, height as f64 - 1.0) as usize;
                                    src[y * width + x] = (sy * width + sx) as u32;
                                }
                            }
                        }
                    }
                    fx.drops = Some((src, span));
                }
                _ => {}
            }
        }
        fx
    }

    /// `true` when no lens condition is configured.
    pub fn is_empty(&self) -> bool {
        self.dirt.is_none() && self.drops.is_none()
    }

    /// Applies the conditions active at `t_s` to `img` (colour only; the person mask is ground truth
    /// and stays).
    pub fn apply(&self, img: &mut Image, t_s: f64) {
        if let Some((src, span)) = &self.drops
            && span.contains(t_s)
        {
            let orig = img.rgb.clone();
            let w = img.width;
            for (i, &s) in src.iter().enumerate() {
                if s != NO_DROP {
                    // 3×3 blur around the source pixel, a little darker (absorption).
                    let (sx, sy) = ((s as usize) % w, (s as usize) / w);
                    let mut acc = [0.0f32; 3];
                    let mut n = 0.0;
                    for yy in sy.saturating_sub(1)..(sy + 2).min(img.height) {
                        for xx in sx.saturating_sub(1)..(sx + 2).min(w) {
                            let c = orig[yy * w + xx];
                            acc = [acc[0] + c[0], acc[1] + c[1], acc[2] + c[2]];
                            n += 1.0;
                        }
                    }
                    img.rgb[i] = [0.85 * acc[0] / n, 0.85 * acc[1] / n, 0.85 * acc[2] / n];
                }
            }
        }
        if let Some((alpha, span)) = &self.dirt
            && span.contains(t_s)
        {
            let n = img.rgb.len() as f32;
            let mean = img
                .rgb
                .iter()
                .fold([0.0f32; 3], |a, c| [a[0] + c[0], a[1] + c[1], a[2] + c[2]]);
            let veil = [0.7 * mean[0] / n, 0.7 * mean[1] / n, 0.7 * mean[2] / n];
            for (c, &a) in img.rgb.iter_mut().zip(alpha) {
                if a > 0.0 {
                    for k in 0..3 {
                        c[k] = (1.0 - a) * c[k] + a * veil[k];
                    }
                }
            }
        }
    }
}

fn blot(alpha: &mut [f32], w: usize, h: usize, cx: f64, cy: f64, r: f64, opacity: f32) {
    for y in (cy - r).max(0.0) as usize..((cy + r).ceil() as usize).min(h) {
        for x in (cx - r).max(0.0) as usize..((cx + r).ceil() as usize).min(w) {
            let d = ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2)).sqrt() / r;
            if d < 1.0 {
                // Soft edge over the outer 30 % of the radius.
                let a = opacity * ((1.0 - d) / 0.3).min(1.0) as f32;
                let p = &mut alpha[y * w + x];
                *p = 1.0 - (1.0 - *p) * (1.0 - a);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn dirt_covers_about_the_requested_fraction_and_flattens_contrast() {
        let c = [Condition::LensDirt {
            coverage: 0.3,
            span: TimeSpan::ALWAYS,
        }];
        let fx = LensEffects::new(100, 80, &c, &mut ChaCha8Rng::seed_from_u64(2));
        let mut img = Image::new(100, 80);
        for (i, p) in img.rgb.iter_mut().enumerate() {
            *p = [if i % 2 == 0 { 1.0 } else { 0.0 }; 3];
        }
        fx.apply(&mut img, 0.0);
        let (alpha, _) = fx.dirt.as_ref().unwrap();
        let covered = alpha.iter().filter(|&&a| a > 0.5).count() as f64 / 8000.0;
        assert!((0.3..0.45).contains(&covered), "{covered}");
        // Under a dense blotch, neighbouring pixels of the checker look nearly alike.
        let i = alpha.iter().position(|&a| a > 0.9).unwrap() & !1;
        assert!((img.rgb[i][0] - img.rgb[i + 1][0]).abs() < 0.15);
        // Outside a condition's span nothing changes.
        let mut img2 = Image::new(100, 80);
        let fx2 = LensEffects::new(
            100,
            80,
            &[Condition::LensDirt {
                coverage: 0.3,
                span: TimeSpan {
                    from_s: 5.0,
                    to_s: None,
                },
            }],
            &mut ChaCha8Rng::seed_from_u64(2),
        );
        img2.rgb.iter_mut().for_each(|p| *p = [0.5; 3]);
        fx2.apply(&mut img2, 1.0);
        assert!(img2.rgb.iter().all(|p| p[0] == 0.5));
    }
}
