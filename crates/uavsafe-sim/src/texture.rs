//! Procedural surface textures (value noise, floor tiles, wall panels, cardboard) so that a moving
//! camera sees edges everywhere, as the event camera needs.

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
