//! Elementary f32 functions in plain arithmetic that the compiler vectorises, where the libm
//! calls would keep a loop scalar (and may differ between platforms): the logarithm, cosine and
//! sine of a fraction of a turn, and standard normal draws in bulk; and `with_avx2!`, which gives
//! such a loop an AVX2 build chosen at run time.

use rand::Rng;

/// Defines `fn $name(args) -> R` that runs `$generic(args)` compiled for AVX2 where the CPU has
/// it, else as built. The AVX2 build has wider vectors only (Rust does not contract `a * b + c`
/// into FMAs), so both give the same values: a recording does not depend on the CPU. `$generic`
/// is `#[inline(always)]`, so that its body is compiled inside each build.
macro_rules! with_avx2 {
    ($(#[$attr:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? = $generic:path;) => {
        $(#[$attr])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                fn avx2($($arg: $ty),*) $(-> $ret)? {
                    $generic($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2 (checked just above); `avx2` is otherwise safe.
                    return unsafe { avx2($($arg),*) };
                }
            }
            $generic($($arg),*)
        }
    };
}
pub(crate) use with_avx2;

/// The natural logarithm of a positive, normal, finite `x`, within one unit in the last place:
/// the reduction and polynomial of musl's `logf` (x = 2^k·m with m in [√½, √2), then
/// ln m = f − f²/2 + s·(f²/2 + R(s²)) with f = m − 1, s = f / (2 + f)).
#[inline(always)]
pub fn ln(x: f32) -> f32 {
    const LN2_HI: f32 = 0.693_138_1;
    const LN2_LO: f32 = 9.058_001e-6;
    const LG1: f32 = 0.666_666_6;
    const LG2: f32 = 0.400_009_72;
    const LG3: f32 = 0.284_987_87;
    const LG4: f32 = 0.242_790_79;
    // Shift the exponent so that the mantissa lands in [√½, √2).
    let ix = x.to_bits().wrapping_add(0x3f80_0000 - 0x3f35_04f3);
    let k = ((ix >> 23) as i32 - 0x7f) as f32;
    let m = f32::from_bits((ix & 0x007f_ffff) + 0x3f35_04f3);
    let f = m - 1.0;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let r = z * (LG1 + w * LG3) + w * (LG2 + w * LG4);
    let hfsq = 0.5 * f * f;
    s * (hfsq + r) + k * LN2_LO - hfsq + f + k * LN2_HI
}

/// `(cos 2πt, sin 2πt)` for `t` in [0, 1), within 1e-6: the nearest quarter turn, then Taylor
/// polynomials over the remaining ±π/4 (their first neglected terms are below 4e-7 there).
#[inline(always)]
pub fn cos_sin_turns(t: f32) -> (f32, f32) {
    const S: [f32; 3] = [-1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0];
    const C: [f32; 4] = [-0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0];
    let x = 4.0 * t;
    // The nearest quarter turn, 0..=4 (4 is a whole turn).
    #[allow(clippy::manual_clamp)] // `max` and `min` also take a NaN to a number
    let h = (x + 0.5).max(0.0).min(4.5);
    // SAFETY: `h` is a number in [0, 4.5], so its truncation fits an i32.
    let q: i32 = unsafe { h.to_int_unchecked() };
    let a = (x - q as f32) * std::f32::consts::FRAC_PI_2;
    let a2 = a * a;
    let s = a * (1.0 + a2 * (S[0] + a2 * (S[1] + a2 * S[2])));
    let c = 1.0 + a2 * (C[0] + a2 * (C[1] + a2 * (C[2] + a2 * C[3])));
    // Turned by q quarter turns: (c, s), (−s, c), (−c, −s), (s, −c).
    let (odd, back) = (q & 1 == 1, q & 2 == 2);
    let (c, s) = if odd { (-s, c) } else { (c, s) };
    if back { (-c, -s) } else { (c, s) }
}

/// Fills `out` with independent standard normal draws from `rng`: Box–Muller on pairs of 24-bit
/// uniforms, `√(−2 ln u₁)·(cos 2πu₂, sin 2πu₂)` with u₁ in (0, 1] and u₂ in [0, 1), the pair's
/// two draws going to the two halves of `out`. `bits` is scratch. The random words are drawn in one
/// call and the transform runs in lanes, 8 wide where the CPU has AVX2, with the same values on
/// every CPU.
pub fn standard_normals_into(rng: &mut impl Rng, out: &mut [f32], bits: &mut Vec<u32>) {
    let half = out.len().div_ceil(2);
    bits.resize(2 * half, 0);
    rng.fill(&mut bits[..]);
    box_muller_lanes(bits, out);
}

with_avx2! {
    fn box_muller_lanes(bits: &[u32], out: &mut [f32]) = box_muller_generic;
}

/// The transform of [`standard_normals_into`]: words `bits[i]` and `bits[half + i]` give
/// `out[i]` and, where it exists, `out[half + i]`.
#[inline(always)]
fn box_muller_generic(bits: &[u32], out: &mut [f32]) {
    const UNIT: f32 = 1.0 / (1u32 << 24) as f32;
    let half = bits.len() / 2;
    let (b1, b2) = bits.split_at(half);
    let (lo, hi) = out.split_at_mut(half);
    // The last pair of an odd count has its cosine half only.
    let paired = hi.len();
    for (((z0, z1), &w1), &w2) in lo.iter_mut().zip(hi.iter_mut()).zip(b1).zip(b2) {
        (*z0, *z1) = box_muller(w1, w2, UNIT);
    }
    if paired < half {
        lo[half - 1] = box_muller(b1[half - 1], b2[half - 1], UNIT).0;
    }
}

#[inline(always)]
fn box_muller(w1: u32, w2: u32, unit: f32) -> (f32, f32) {
    let u1 = ((w1 >> 8) + 1) as i32 as f32 * unit;
    let u2 = (w2 >> 8) as i32 as f32 * unit;
    let r = (-2.0 * ln(u1)).sqrt();
    let (c, s) = cos_sin_turns(u2);
    (r * c, r * s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn ln_is_the_logarithm_within_an_ulp() {
        // Every 97th f32 from 0.001 to 1e4, and powers of two down to 2⁻²⁴.
        let (mut x, mut worst) = (0.001f32, 0.0f64);
        while x < 1e4 {
            let want = (x as f64).ln();
            let ulp = ((want as f32).abs().max(f32::MIN_POSITIVE) as f64) * f32::EPSILON as f64;
            worst = worst.max((ln(x) as f64 - want).abs() / ulp);
            x = f32::from_bits(x.to_bits() + 97);
        }
        assert!(worst <= 1.0, "{worst} ulp");
        for e in -24..14 {
            let p = 2f32.powi(e);
            assert!((ln(p) as f64 - (p as f64).ln()).abs() <= 1e-6 * (e as f64).abs().max(1.0));
        }
        assert_eq!(ln(1.0), 0.0);
    }

    #[test]
    fn cos_sin_turns_are_the_cosine_and_sine() {
        for i in 0..100_000 {
            let t = i as f32 / 100_000.0;
            let (c, s) = cos_sin_turns(t);
            let a = std::f64::consts::TAU * t as f64;
            assert!((c as f64 - a.cos()).abs() < 1e-6, "cos at {t}");
            assert!((s as f64 - a.sin()).abs() < 1e-6, "sin at {t}");
        }
    }

    #[test]
    fn normals_have_the_standard_normal_law() {
        // A million draws: mean 0, variance 1, no skew, kurtosis 3, and the share within 1, 2
        // and 3 σ of the normal law (68.27 %, 95.45 %, 99.73 %).
        let mut z = vec![0.0f32; 1_000_001];
        standard_normals_into(&mut ChaCha8Rng::seed_from_u64(4), &mut z, &mut Vec::new());
        let n = z.len() as f64;
        let m = |k: i32| z.iter().map(|&x| (x as f64).powi(k)).sum::<f64>() / n;
        let (mean, var, skew, kurt) = (m(1), m(2), m(3), m(4));
        assert!(
            mean.abs() < 0.003 && (var - 1.0).abs() < 0.005,
            "{mean} {var}"
        );
        assert!(
            skew.abs() < 0.01 && (kurt - 3.0).abs() < 0.03,
            "{skew} {kurt}"
        );
        for (k, share) in [(1.0, 0.682_689), (2.0, 0.954_500), (3.0, 0.997_300)] {
            let inside = z.iter().filter(|x| x.abs() < k).count() as f64 / n;
            assert!((inside - share).abs() < 0.002, "{k} σ: {inside}");
        }
        // The two halves (cosines, sines) are uncorrelated.
        let h = z.len() / 2;
        let c = z[..h]
            .iter()
            .zip(&z[h..])
            .map(|(&a, &b)| a as f64 * b as f64)
            .sum::<f64>();
        assert!((c / h as f64).abs() < 0.005);
        // The vector build and the scalar transform agree to the bit.
        let mut bits = Vec::new();
        let mut a = vec![0.0f32; 999];
        standard_normals_into(&mut ChaCha8Rng::seed_from_u64(5), &mut a, &mut bits);
        let mut b = vec![0.0f32; 999];
        box_muller_generic(&bits, &mut b);
        assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
    }
}
