//! Procedural surface textures (value noise, floor tiles, wall panels, cardboard) so that a moving
//! camera sees edges everywhere, as the event camera needs: at a point, and averaged over a pixel's
//! footprint; over many points at once, in f32 lanes the compiler vectorises.

use serde::{Deserialize, Serialize};

use crate::lanes::with_avx2;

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
    /// vertical faces): [`Material::albedo_filtered`] over a footprint of zero.
    pub fn albedo_at(&self, u: f64, v: f64) -> [f32; 3] {
        self.albedo_filtered(u, v, 0.0, 0.0)
    }

    /// Reflectance averaged over a pixel's footprint: the box of `wu × wv` metres around
    /// `(u, v)` (see [`Material::albedo_at`] for the coordinates). A pixel integrates the light over
    /// its area, so a pattern finer than the footprint shows as its mean, not as one of its values
    /// picked at random: without this, texture detail below a pixel flickers as the camera moves a
    /// fraction of a pixel, and the DVS fires on the flicker. Joints, seams and bands are averaged
    /// exactly (the covered fraction of the box); each noise octave, and the floor tiles' own shade,
    /// keep the contrast a box of that many lattice cells leaves ([`octave_gain`]). A zero
    /// footprint is a point sample. One point of [`Material::shade_into`].
    pub fn albedo_filtered(&self, u: f64, v: f64, wu: f64, wv: f64) -> [f32; 3] {
        let mut k = [0.0];
        self.shade_into(
            &[u as f32],
            &[v as f32],
            &[wu.max(0.0) as f32],
            &[wv.max(0.0) as f32],
            &mut k,
        );
        [
            self.albedo[0] * k[0],
            self.albedo[1] * k[0],
            self.albedo[2] * k[0],
        ]
    }

    /// For each surface point `(u[i], v[i])` with footprint `wu[i] × wv[i]` (metres, ≥ 0; zero for
    /// a point sample), the factor `k[i]` of [`Material::albedo`] that gives its filtered
    /// reflectance (see [`Material::albedo_filtered`]). The renderer shades a row's points of one
    /// material in one call: the loops run in f32 lanes, 8 wide where the CPU has AVX2, with the
    /// same values on every CPU.
    ///
    /// # Panics
    /// When the slices' lengths differ.
    pub fn shade_into(&self, u: &[f32], v: &[f32], wu: &[f32], wv: &[f32], k: &mut [f32]) {
        let n = k.len();
        assert!(
            u.len() == n && v.len() == n && wu.len() == n && wv.len() == n,
            "shade_into: slices of different lengths"
        );
        shade_lanes(self, u, v, wu, wv, k);
    }
}

with_avx2! {
    fn shade_lanes(m: &Material, u: &[f32], v: &[f32], wu: &[f32], wv: &[f32], k: &mut [f32]) =
        shade_generic;
}

/// The pattern's value in [0, 1] at every point, then the material's factor `1 − c + 2·c·value`:
/// one branch-free loop per pattern, so that the compiler vectorises it.
#[inline(always)]
fn shade_generic(m: &Material, u: &[f32], v: &[f32], wu: &[f32], wv: &[f32], k: &mut [f32]) {
    let seed = m.seed;
    let points = u.iter().zip(v).zip(wu.iter().zip(wv)).zip(k.iter_mut());
    match m.pattern {
        Pattern::Plain => {
            k.fill(1.0);
            return;
        }
        Pattern::Noise { size_m } => {
            let s = (1.0 / size_m) as f32;
            for (((&u, &v), (&wu, &wv)), k) in points {
                *k = fbm_filtered(u * s, v * s, seed, wu * s, wv * s);
            }
        }
        Pattern::Tiles { size_m } => {
            let s = (1.0 / size_m) as f32;
            let joint = (0.02 / size_m) as f32;
            for (((&u, &v), (&wu, &wv)), k) in points {
                let (su, sv) = (u * s, v * s);
                let (ku, kv) = (wu * s, wv * s);
                let (cu, cv) = (stripe_cover(su, joint, ku), stripe_cover(sv, joint, kv));
                let cover = cu + cv - cu * cv;
                let n =
                    0.5 + 0.6 * (fbm_filtered(u * 4.0, v * 4.0, seed, wu * 4.0, wv * 4.0) - 0.5);
                // Value noise on its own lattice points is the lattice hash.
                let tile = 0.5
                    + (hash(trunc_i32(floor(su)), trunc_i32(floor(sv)), seed ^ 7) - 0.5)
                        * octave_gain(ku, kv);
                *k = (1.0 - cover) * (0.75 * n + 0.25 * tile);
            }
        }
        Pattern::Panels { width_m } => {
            let s = (1.0 / width_m) as f32;
            for (((&u, &v), (&wu, &wv)), k) in points {
                let cover = stripe_cover(u * s, 0.03, wu * s);
                *k = (1.0 - cover) * fbm_filtered(u * 2.0, v * 2.0, seed, wu * 2.0, wv * 2.0);
            }
        }
        Pattern::Cardboard => {
            for (((&u, &v), (&wu, &wv)), k) in points {
                // The tape: |v mod 0.4 − 0.2| < 0.025, i.e. 0.4375..0.5625 of each 0.4 m period.
                let band = stripe_cover(v * 2.5 - 0.4375, 0.125, wv * 2.5);
                let n = fbm_filtered(u * 10.0, v * 10.0, seed, wu * 10.0, wv * 10.0);
                *k = band * 0.95 + (1.0 - band) * (0.35 + 0.3 * n);
            }
        }
    }
    let (a, b) = (1.0 - m.contrast, 2.0 * m.contrast);
    for k in k.iter_mut() {
        *k = a + b * *k;
    }
}

/// The fraction of the interval of length `w` centred on `x` that lies in the stripes
/// `[k, k + width)` of unit period (`0 < width < 1`); a point test when `w` is 0. Taken from the
/// start of `x`'s own period, so that f32 keeps its precision for a footprint far below a period.
#[inline(always)]
fn stripe_cover(x: f32, width: f32, w: f32) -> f32 {
    let x = frac(x);
    // The covered length from 0 to `y`: whole periods, then the part of this one.
    let covered = |y: f32| {
        let f = floor(y);
        f * width + (y - f).min(width)
    };
    let spread = ((covered(x + 0.5 * w) - covered(x - 0.5 * w)) / w).clamp(0.0, 1.0);
    let point = if x < width { 1.0 } else { 0.0 };
    if w > 0.0 { spread } else { point }
}

/// The contrast left in value noise averaged over a box of `wu × wv` lattice cells, relative to
/// the noise at a point: per axis (1 + (w / 1.25)²)^(−1/4), which falls as 1.12/√w once the box
/// spans many cells (the mean of that many independent lattice values along the axis); the two axes
/// multiply. The 1.25 is this noise's own: measured, the spread of its box averages follows the
/// form within 2 % from 0.25 to 8 cells along one axis
/// (`octave_gain_is_the_spread_of_box_averaged_noise` holds it to 10 % over 1 500 boxes, 1-D and 2-D).
#[inline(always)]
pub fn octave_gain(wu: f32, wv: f32) -> f32 {
    const K: f32 = 1.0 / (1.25 * 1.25);
    1.0 / ((1.0 + K * wu * wu) * (1.0 + K * wv * wv)).sqrt().sqrt()
}

/// Two octaves of value noise in [0, 1), averaged over a box of `wx × wy` lattice cells of the
/// first octave (zero for a point): each octave around
/// its mean (1/2) with the contrast [`octave_gain`] leaves it; an octave left with under a
/// hundredth of its contrast is its mean.
#[inline(always)]
fn fbm_filtered(x: f32, y: f32, seed: u32, wx: f32, wy: f32) -> f32 {
    let g1 = octave_gain(wx, wy);
    let g1 = if g1 < 0.01 { 0.0 } else { g1 };
    let first = 0.5 + (value_noise(x, y, seed) - 0.5) * g1;
    let g2 = octave_gain(2.03 * wx, 2.03 * wy);
    let g2 = if g2 < 0.01 { 0.0 } else { g2 };
    let second = 0.5 + (value_noise(2.03 * x + 17.1, 2.03 * y - 3.7, seed ^ 0x5bd1) - 0.5) * g2;
    (2.0 * first + second) / 3.0
}

/// The lattice value at `(ix, iy)`: uniform in [0, 1), independent between points and seeds.
#[inline(always)]
fn hash(ix: i32, iy: i32, seed: u32) -> f32 {
    mix((ix as u32).wrapping_mul(HX) ^ (iy as u32).wrapping_mul(HY) ^ seed.wrapping_mul(HS))
}

const HX: u32 = 0x8DA6_B343;
const HY: u32 = 0xD816_3841;
const HS: u32 = 0xCB1A_B31F;

/// The finaliser of [`hash`] (the `lowbias32` integer hash): a lattice key to [0, 1). 32-bit, so
/// that eight keys fit one AVX2 multiply.
#[inline(always)]
fn mix(mut h: u32) -> f32 {
    h ^= h >> 16;
    h = h.wrapping_mul(0x7FEB_352D);
    h ^= h >> 15;
    h = h.wrapping_mul(0x846C_A68B);
    h ^= h >> 16;
    ((h >> 8) as i32) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// `x.floor()` from a conversion to an integer, which vectorises where `floor` is a libm call (the
/// default x86-64 target has no SSE4.1 rounding instruction); the same value for every `x` (from
/// 2²³ on every f32 is an integer).
#[inline(always)]
fn floor(x: f32) -> f32 {
    let t = trunc_i32(x) as f32;
    let t = if t > x { t - 1.0 } else { t };
    if x.abs() < 8_388_608.0 { t } else { x }
}

/// `x` truncated to an integer, for `|x| < 2²³`; other values give some integer of that range.
/// Unlike `x as i32` (saturating, and NaN to 0), a plain conversion, which vectorises.
#[inline(always)]
fn trunc_i32(x: f32) -> i32 {
    // `max` and `min` take the number where the other operand is NaN (`clamp` keeps a NaN).
    #[allow(clippy::manual_clamp)]
    let x = x.max(-8_388_608.0).min(8_388_608.0);
    // SAFETY: `x` is a number in [−2²³, 2²³], so its truncation fits an i32.
    unsafe { x.to_int_unchecked() }
}

/// `x.rem_euclid(1.0)`: `x − floor(x)`, exact in floating point.
#[inline(always)]
fn frac(x: f32) -> f32 {
    x - floor(x)
}

/// Smooth value noise in [0, 1) on a unit lattice.
#[inline(always)]
pub fn value_noise(x: f32, y: f32, seed: u32) -> f32 {
    let (x0, y0) = (floor(x), floor(y));
    let (fx, fy) = (x - x0, y - y0);
    let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
    let (ix, iy) = (trunc_i32(x0), trunc_i32(y0));
    // The four corners' keys of `hash`, sharing its products ((i + 1)·K = i·K + K, wrapping).
    let (kx, ky, ks) = (
        (ix as u32).wrapping_mul(HX),
        (iy as u32).wrapping_mul(HY),
        seed.wrapping_mul(HS),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_bounded_continuous_and_varied() {
        let mut lo = 1.0f32;
        let mut hi = 0.0f32;
        for i in 0..2000 {
            let x = i as f32 * 0.173;
            // The two octaves at a point: a zero footprint.
            let n = fbm_filtered(x, 0.5 * x, 3, 0.0, 0.0);
            assert!((0.0..1.0).contains(&n));
            // A small step changes the value a little (continuity).
            assert!((fbm_filtered(x + 1e-3, 0.5 * x, 3, 0.0, 0.0) - n).abs() < 1e-2);
            lo = lo.min(n);
            hi = hi.max(n);
        }
        assert!(hi - lo > 0.4, "noise spans only {lo}..{hi}");
    }

    /// The textbook forms the fast ones stand for.
    fn value_noise_ref(x: f32, y: f32, seed: u32) -> f32 {
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
        let (ix, iy) = (x0 as i32, y0 as i32);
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
            (rng >> 40) as f32 / (1u64 << 24) as f32
        };
        for _ in 0..100_000 {
            let (x, y) = (400.0 * next() - 200.0, 400.0 * next() - 200.0);
            assert_eq!(floor(x), x.floor(), "{x}");
            assert_eq!(frac(x), x.rem_euclid(1.0), "{x}");
            assert_eq!(value_noise(x, y, 7), value_noise_ref(x, y, 7));
            let (i, j) = (x.floor(), y.floor());
            assert_eq!(value_noise_ref(i, j, 9), hash(i as i32, j as i32, 9));
        }
        for x in [
            -2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 8.3e6, -8.3e6, 1e15, -1e15, 1e38, -1e38,
        ] {
            assert_eq!(floor(x), x.floor());
            assert_eq!(frac(x), x.rem_euclid(1.0));
        }
        assert!(floor(f32::NAN).is_nan());
    }

    #[test]
    fn lattice_values_are_uniform_and_independent() {
        // 100 000 lattice points: the mean and variance of U(0, 1), and no correlation between
        // neighbours along either axis or between seeds.
        let n = 100_000;
        let at =
            |i: i32, dx: i32, dy: i32, seed: u32| hash(i % 317 + dx, i / 317 + dy, seed) as f64;
        let mean = (0..n).map(|i| at(i, 0, 0, 5)).sum::<f64>() / n as f64;
        let var = (0..n).map(|i| (at(i, 0, 0, 5) - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(
            (mean - 0.5).abs() < 0.005 && (var - 1.0 / 12.0).abs() < 0.002,
            "{mean} {var}"
        );
        for (dx, dy, seed) in [(1, 0, 5), (0, 1, 5), (0, 0, 6)] {
            let cov = (0..n)
                .map(|i| (at(i, 0, 0, 5) - 0.5) * (at(i, dx, dy, seed) - 0.5))
                .sum::<f64>()
                / n as f64;
            assert!(
                (cov / var).abs() < 0.02,
                "({dx}, {dy}, {seed}): {}",
                cov / var
            );
        }
    }

    #[test]
    fn the_avx2_build_gives_the_same_values() {
        // Every pattern over points with and without footprints: the vector build and the
        // scalar one (lanes of one) agree to the bit, so recordings do not depend on the CPU.
        let n = 1000;
        let u: Vec<f32> = (0..n).map(|i| i as f32 * 0.0371 - 12.0).collect();
        let v: Vec<f32> = (0..n).map(|i| 3.0 - i as f32 * 0.0173).collect();
        let wu: Vec<f32> = (0..n).map(|i| (i % 7) as f32 * 0.003).collect();
        let wv: Vec<f32> = (0..n).map(|i| (i % 5) as f32 * 0.011).collect();
        for pattern in [
            Pattern::Plain,
            Pattern::Noise { size_m: 0.3 },
            Pattern::Tiles { size_m: 1.0 },
            Pattern::Panels { width_m: 1.2 },
            Pattern::Cardboard,
        ] {
            let m = Material {
                albedo: [0.5; 3],
                pattern,
                contrast: 0.4,
                seed: 9,
            };
            let mut all = vec![0.0; n];
            m.shade_into(&u, &v, &wu, &wv, &mut all);
            for i in 0..n {
                let mut one = [0.0];
                shade_generic(&m, &u[i..=i], &v[i..=i], &wu[i..=i], &wv[i..=i], &mut one);
                assert_eq!(one[0].to_bits(), all[i].to_bits(), "{pattern:?} at {i}");
            }
        }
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
                .filter(|&i| {
                    let y = x as f64 + w as f64 * ((i as f64 + 0.5) / n as f64 - 0.5);
                    y.rem_euclid(1.0) < width as f64
                })
                .count() as f64
                / n as f64;
            let c = stripe_cover(x, width, w) as f64;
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
            // Boxes far enough apart (more than 8 cells) to be independent samples.
            for k in 0..1500 {
                let (u, v) = (k as f64 * 19.37 + 0.2, k as f64 * 23.71 - 50.0);
                let n = 64;
                let mut sum = 0.0;
                for i in 0..n {
                    for j in 0..n {
                        let x = u + wu * ((i as f64 + 0.5) / n as f64 - 0.5);
                        let y = v + wv * ((j as f64 + 0.5) / n as f64 - 0.5);
                        sum += value_noise(x as f32, y as f32, 11) as f64;
                    }
                }
                truth.push(sum / (n * n) as f64);
                let g = octave_gain(wu as f32, wv as f32) as f64;
                model.push(0.5 + (value_noise(u as f32, v as f32, 11) as f64 - 0.5) * g);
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
