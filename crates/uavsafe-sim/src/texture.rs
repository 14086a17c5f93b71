//! Procedural surface textures (value noise, floor tiles, wall panels, cardboard) so that a moving
//! camera sees edges everywhere, as the event camera needs: at a point, and averaged over a pixel's
//! footprint.

use serde::{Deserialize, Serialize};

/// How the albedo of a material varies over its surface.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Pattern {
    /// Uniform colour.
    Plain,
    /// Two-octave value noise with the given feature size in metres.
    Noise { size_m: f64 },
    /// Square tiles of the given side with dark joints, plus fine noise (floors).
    Tiles { size_m: f64 },
    /// Vertical panels of the given width with dark seams, plus noise (walls, gates).
    Panels { width_m: f64 },
    /// Cardboard: fine noise plus a horizontal tape band (boxes on shelves).
    Cardboard,
}

/// A surface material: base colour (linear RGB reflectance in [0, 1]), pattern and its contrast.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Linear reflectance (R, G, B).
    pub albedo: [f32; 3],
    /// Spatial pattern.
    pub pattern: Pattern,
    /// Relative amplitude of the pattern, 0 = plain, 1 = from black to twice the albedo.
    pub contrast: f32,
    /// Seed of the pattern's noise.
    pub seed: u32,
}

impl Material {
    /// A material of one colour without pattern.
    pub fn plain(albedo: [f32; 3]) -> Self {
        Material {
            albedo,
            pattern: Pattern::Plain,
            contrast: 0.0,
            seed: 0,
        }
    }

    /// Reflectance at surface coordinates `(u, v)` (metres in the plane of the face; `v` vertical on
    /// vertical faces).
    pub fn albedo_at(&self, u: f64, v: f64) -> [f32; 3] {
        let m = match self.pattern {
            Pattern::Plain => return self.albedo,
            Pattern::Noise { size_m } => fbm(u / size_m, v / size_m, self.seed),
            Pattern::Tiles { size_m } => {
                let (tu, tv) = (floor(u / size_m), floor(v / size_m));
                let (fu, fv) = (u / size_m - tu, v / size_m - tv);
                let joint = 0.02 / size_m;
                if fu < joint || fv < joint {
                    0.0
                } else {
                    let n = 0.5 + 0.6 * (fbm(u * 4.0, v * 4.0, self.seed) - 0.5);
                    // Value noise on its own lattice points is the lattice hash.
                    let tile = hash(tu as i64, tv as i64, self.seed ^ 7);
                    0.75 * n + 0.25 * tile
                }
            }
            Pattern::Panels { width_m } => {
                let fu = frac(u / width_m);
                if fu < 0.03 {
                    0.0
                } else {
                    fbm(u * 2.0, v * 2.0, self.seed)
                }
            }
            Pattern::Cardboard => {
                let band = (v.rem_euclid(0.4) - 0.2).abs() < 0.025;
                let n = fbm(u * 10.0, v * 10.0, self.seed);
                if band { 0.95 } else { 0.35 + 0.3 * n }
            }
        } as f32;
        let k = 1.0 - self.contrast + 2.0 * self.contrast * m;
        [self.albedo[0] * k, self.albedo[1] * k, self.albedo[2] * k]
    }

    /// Reflectance averaged over a pixel's footprint: the box of `wu × wv` metres around
    /// `(u, v)` (see [`Material::albedo_at`] for the coordinates). A pixel integrates the light over
    /// its area, so a pattern finer than the footprint shows as its mean, not as one of its values
    /// picked at random: without this, texture detail below a pixel flickers as the camera moves a
    /// fraction of a pixel, and the DVS fires on the flicker. Joints, seams and bands are averaged
    /// exactly (the covered fraction of the box); each noise octave, and the floor tiles' own shade,
    /// keep the contrast a box of that many lattice cells leaves ([`octave_gain`]). A zero
    /// footprint gives [`Material::albedo_at`].
    #[inline]
    pub fn albedo_filtered(&self, u: f64, v: f64, wu: f64, wv: f64) -> [f32; 3] {
        if wu <= 0.0 && wv <= 0.0 {
            return self.albedo_at(u, v);
        }
        let m = match self.pattern {
            Pattern::Plain => return self.albedo,
            Pattern::Noise { size_m } => {
                let k = 1.0 / size_m;
                fbm_filtered(u * k, v * k, self.seed, wu * k, wv * k)
            }
            Pattern::Tiles { size_m } => {
                let k = 1.0 / size_m;
                let (su, sv) = (u * k, v * k);
                let (ku, kv) = (wu * k, wv * k);
                let joint = 0.02 * k;
                let (cu, cv) = (stripe_cover(su, joint, ku), stripe_cover(sv, joint, kv));
                let cover = cu + cv - cu * cv;
                let n = 0.5
                    + 0.6 * (fbm_filtered(u * 4.0, v * 4.0, self.seed, wu * 4.0, wv * 4.0) - 0.5);
                let tile = 0.5
                    + (hash(floor(su) as i64, floor(sv) as i64, self.seed ^ 7) - 0.5)
                        * octave_gain(ku, kv);
                (1.0 - cover) * (0.75 * n + 0.25 * tile)
            }
            Pattern::Panels { width_m } => {
                let k = 1.0 / width_m;
                let cover = stripe_cover(u * k, 0.03, wu * k);
                (1.0 - cover) * fbm_filtered(u * 2.0, v * 2.0, self.seed, wu * 2.0, wv * 2.0)
            }
            Pattern::Cardboard => {
                // The tape: |v mod 0.4 − 0.2| < 0.025, i.e. 0.4375..0.5625 of each 0.4 m period.
                let band = stripe_cover(v * 2.5 - 0.4375, 0.125, wv * 2.5);
                let n = fbm_filtered(u * 10.0, v * 10.0, self.seed, wu * 10.0, wv * 10.0);
                band * 0.95 + (1.0 - band) * (0.35 + 0.3 * n)
            }
        } as f32;
        let k = 1.0 - self.contrast + 2.0 * self.contrast * m;
        [self.albedo[0] * k, self.albedo[1] * k, self.albedo[2] * k]
    }
}

/// The fraction of the interval of length `w` centred on `x` that lies in the stripes
/// `[k, k + width)` of unit period (`0 < width < 1`); a point test when `w` is 0.
#[inline]
fn stripe_cover(x: f64, width: f64, w: f64) -> f64 {
    if w <= 0.0 {
        return (frac(x) < width) as u8 as f64;
    }
    // The covered length from 0 to `y`: whole periods, then the part of this one.
    let covered = |y: f64| {
        let f = floor(y);
        f * width + (y - f).min(width)
    };
    ((covered(x + 0.5 * w) - covered(x - 0.5 * w)) / w).clamp(0.0, 1.0)
}

/// The contrast left in value noise averaged over a box of `wu × wv` lattice cells, relative to
/// the noise at a point: per axis (1 + (w / 1.25)²)^(−1/4), which falls as 1.12/√w once the box
/// spans many cells (the mean of that many independent lattice values along the axis); the two axes
/// multiply. The 1.25 is this noise's own: measured, the spread of its box averages follows the
/// form within 2 % from 0.25 to 8 cells along one axis
/// (`octave_gain_is_the_spread_of_box_averaged_noise` holds it to 10 % over 400 boxes, 1-D and 2-D).
#[inline]
pub fn octave_gain(wu: f64, wv: f64) -> f64 {
    const K: f32 = 1.0 / (1.25 * 1.25);
    // In f32: a shading factor needs no more, and its square roots cost half as much.
    let (wu, wv) = (wu as f32, wv as f32);
    (1.0 / ((1.0 + K * wu * wu) * (1.0 + K * wv * wv)).sqrt().sqrt()) as f64
}

/// [`fbm`] averaged over a box of `wx × wy` lattice cells of the first octave: each octave around
/// its mean (1/2) with the contrast [`octave_gain`] leaves it; an octave left with under a
/// hundredth of its contrast is not evaluated.
#[inline]
fn fbm_filtered(x: f64, y: f64, seed: u32, wx: f64, wy: f64) -> f64 {
    let g1 = octave_gain(wx, wy);
    let first = if g1 < 0.01 {
        0.5
    } else {
        0.5 + (value_noise(x, y, seed) - 0.5) * g1
    };
    let g2 = octave_gain(2.03 * wx, 2.03 * wy);
    let second = if g2 < 0.01 {
        0.5
    } else {
        0.5 + (value_noise(2.03 * x + 17.1, 2.03 * y - 3.7, seed ^ 0x5bd1) - 0.5) * g2
    };
    (2.0 * first + second) / 3.0
}

#[inline]
fn hash(ix: i64, iy: i64, seed: u32) -> f64 {
    mix((ix as u64).wrapping_mul(HX)
        ^ (iy as u64).wrapping_mul(HY)
        ^ (seed as u64).wrapping_mul(HS))
}

const HX: u64 = 0x9E37_79B9_7F4A_7C15;
const HY: u64 = 0xC2B2_AE3D_27D4_EB4F;
const HS: u64 = 0x1656_67B1_9E37_79F9;

/// The finaliser of [`hash`]: a lattice key to [0, 1).
#[inline(always)]
fn mix(mut h: u64) -> f64 {
    h ^= h >> 29;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 32;
    (h >> 40) as f64 / (1u64 << 24) as f64
}

/// `x.floor()`, without the libm call that `f64::floor` is on the default x86-64 target (no SSE4.1
/// rounding instruction); the same value for every `x`.
#[inline(always)]
fn floor(x: f64) -> f64 {
    if x.abs() < 4.5e15 {
        let t = x as i64 as f64;
        if t > x { t - 1.0 } else { t }
    } else {
        x.floor()
    }
}

/// `x.rem_euclid(1.0)` without `fmod`: both are `x + n` for the integer `n` that brings it into
/// [0, 1), rounded once, so the values are the same.
#[inline(always)]
fn frac(x: f64) -> f64 {
    x - floor(x)
}

/// Smooth value noise in [0, 1) on a unit lattice.
pub fn value_noise(x: f64, y: f64, seed: u32) -> f64 {
    let (x0, y0) = (floor(x), floor(y));
    let (fx, fy) = (x - x0, y - y0);
    let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
    let (ix, iy) = (x0 as i64, y0 as i64);
    // The four corners' keys of `hash`, sharing its products ((i + 1)·K = i·K + K, wrapping).
    let (kx, ky, ks) = (
        (ix as u64).wrapping_mul(HX),
        (iy as u64).wrapping_mul(HY),
        (seed as u64).wrapping_mul(HS),
    );
    let (kx1, ky1) = (kx.wrapping_add(HX), ky.wrapping_add(HY));
    let a = mix(kx ^ ky ^ ks);
    let b = mix(kx1 ^ ky ^ ks);
    let c = mix(kx ^ ky1 ^ ks);
    let d = mix(kx1 ^ ky1 ^ ks);
    let top = a + (b - a) * sx;
    let bottom = c + (d - c) * sx;
    top + (bottom - top) * sy
}

/// Two octaves of value noise, in [0, 1).
pub fn fbm(x: f64, y: f64, seed: u32) -> f64 {
    (2.0 * value_noise(x, y, seed) + value_noise(2.03 * x + 17.1, 2.03 * y - 3.7, seed ^ 0x5bd1))
        / 3.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_bounded_continuous_and_varied() {
        let mut lo = 1.0f64;
        let mut hi = 0.0f64;
        for i in 0..2000 {
            let x = i as f64 * 0.173;
            let n = fbm(x, 0.5 * x, 3);
            assert!((0.0..1.0).contains(&n));
            // A small step changes the value a little (continuity).
            assert!((fbm(x + 1e-4, 0.5 * x, 3) - n).abs() < 1e-2);
            lo = lo.min(n);
            hi = hi.max(n);
        }
        assert!(hi - lo > 0.4, "noise spans only {lo}..{hi}");
    }

    /// The textbook forms the fast ones stand for.
    fn value_noise_ref(x: f64, y: f64, seed: u32) -> f64 {
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
        let (ix, iy) = (x0 as i64, y0 as i64);
        let (a, b) = (hash(ix, iy, seed), hash(ix + 1, iy, seed));
        let (c, d) = (hash(ix, iy + 1, seed), hash(ix + 1, iy + 1, seed));
        let top = a + (b - a) * sx;
        top + (c + (d - c) * sx - top) * sy
    }

    #[test]
    fn fast_forms_give_the_textbook_values() {
        let mut rng = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || {
            rng = rng
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..100_000 {
            let (x, y) = (400.0 * next() - 200.0, 400.0 * next() - 200.0);
            assert_eq!(floor(x), x.floor(), "{x}");
            assert_eq!(frac(x), x.rem_euclid(1.0), "{x}");
            assert_eq!(value_noise(x, y, 7), value_noise_ref(x, y, 7));
            let (i, j) = (x.floor(), y.floor());
            assert_eq!(value_noise_ref(i, j, 9), hash(i as i64, j as i64, 9));
        }
        for x in [-2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 1e15, -1e15, 1e17, -1e17] {
            assert_eq!(floor(x), x.floor());
            assert_eq!(frac(x), x.rem_euclid(1.0));
        }
        assert!(floor(f64::NAN).is_nan());
    }

    /// The mean of `f` over an `n × n` grid of sample points filling the box `w × h` around (u, v).
    fn box_mean(f: impl Fn(f64, f64) -> f64, u: f64, v: f64, w: f64, h: f64, n: usize) -> f64 {
        let mut sum = 0.0;
        for i in 0..n {
            for j in 0..n {
                let x = u + w * ((i as f64 + 0.5) / n as f64 - 0.5);
                let y = v + h * ((j as f64 + 0.5) / n as f64 - 0.5);
                sum += f(x, y);
            }
        }
        sum / (n * n) as f64
    }

    #[test]
    fn stripe_cover_is_the_covered_fraction() {
        // Against counting fine samples of the interval: inside one stripe, across a stripe's
        // edge, over several periods, and at negative positions.
        for (x, width, w) in [
            (0.01, 0.03, 0.004),
            (0.02, 0.03, 0.05),
            (0.5, 0.03, 0.2),
            (-3.3, 0.125, 2.7),
            (7.9, 0.02, 13.0),
        ] {
            let n = 200_000;
            let inside = (0..n)
                .filter(|&i| frac(x + w * ((i as f64 + 0.5) / n as f64 - 0.5)) < width)
                .count() as f64
                / n as f64;
            let c = stripe_cover(x, width, w);
            assert!(
                (c - inside).abs() < 1e-4,
                "({x}, {width}, {w}): {c} vs {inside}"
            );
        }
        assert_eq!(stripe_cover(3.01, 0.03, 0.0), 1.0);
        assert_eq!(stripe_cover(3.05, 0.03, 0.0), 0.0);
    }

    #[test]
    fn filtered_albedo_is_the_point_value_for_a_point_and_the_area_mean_for_a_wide_box() {
        let material = |albedo, pattern, contrast, seed| Material {
            albedo,
            pattern,
            contrast,
            seed,
        };
        let materials = [
            material([0.32, 0.31, 0.29], Pattern::Tiles { size_m: 1.0 }, 0.45, 3),
            material(
                [0.55, 0.56, 0.52],
                Pattern::Panels { width_m: 1.2 },
                0.35,
                4,
            ),
            material([0.5, 0.4, 0.3], Pattern::Cardboard, 0.5, 5),
            material([0.3, 0.5, 0.3], Pattern::Noise { size_m: 0.3 }, 0.6, 6),
        ];
        for m in &materials {
            for (u, v) in [(0.37, 1.21), (-2.6, 0.8), (5.004, 3.3)] {
                assert_eq!(m.albedo_filtered(u, v, 0.0, 0.0), m.albedo_at(u, v));
                // A footprint far below the pattern's detail changes little.
                let tiny = m.albedo_filtered(u, v, 1e-5, 1e-5)[0];
                assert!(
                    (tiny - m.albedo_at(u, v)[0]).abs() < 0.02 * m.albedo[0],
                    "{m:?}"
                );
            }
            // A box of many periods and lattice cells: the mean of the pattern over the box
            // (dense point samples), within 5 % of the albedo.
            let (u, v, w) = (1.3, 2.1, 6.0);
            let want = box_mean(|x, y| m.albedo_at(x, y)[0] as f64, u, v, w, w, 600);
            let got = m.albedo_filtered(u, v, w, w)[0] as f64;
            assert!(
                (got - want).abs() < 0.05 * m.albedo[0] as f64,
                "{m:?}: {got} vs {want}"
            );
        }
    }

    #[test]
    fn octave_gain_is_the_spread_of_box_averaged_noise() {
        // Over many boxes of w × w lattice cells, the spread of the noise's true box average
        // (dense samples) against the spread the gain gives the value at the centre.
        let std = |v: &[f64]| {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / v.len() as f64).sqrt()
        };
        for (wu, wv) in [(1.0, 1.0), (3.0, 3.0), (8.0, 8.0), (4.0, 0.02), (0.5, 2.0)] {
            let (mut truth, mut model) = (Vec::new(), Vec::new());
            for k in 0..400 {
                let (u, v) = (k as f64 * 7.31 + 0.2, k as f64 * 3.17 - 50.0);
                let n = 64;
                let mut sum = 0.0;
                for i in 0..n {
                    for j in 0..n {
                        let x = u + wu * ((i as f64 + 0.5) / n as f64 - 0.5);
                        let y = v + wv * ((j as f64 + 0.5) / n as f64 - 0.5);
                        sum += value_noise(x, y, 11);
                    }
                }
                truth.push(sum / (n * n) as f64);
                model.push(0.5 + (value_noise(u, v, 11) - 0.5) * octave_gain(wu, wv));
            }
            let (t, m) = (std(&truth), std(&model));
            assert!(
                (m / t - 1.0).abs() < 0.1,
                "{wu} × {wv}: model {m} vs box average {t}"
            );
        }
    }

    #[test]
    fn tile_joints_are_dark() {
        let m = Material {
            albedo: [0.5; 3],
            pattern: Pattern::Tiles { size_m: 1.0 },
            contrast: 0.5,
            seed: 1,
        };
        let joint = m.albedo_at(3.005, 0.5)[0];
        let tile = m.albedo_at(3.5, 0.5)[0];
        assert!(joint < 0.5 * tile, "joint {joint} tile {tile}");
    }
}
