//! The FMCW IF signal model (paper eq. 2) for point scatterers, with thermal noise.
//!
//! Sign convention: the IF is formed as TX · conj(RX) (TI's complex-baseband convention, the complex
//! conjugate of eq. 2 as printed), so a target at range R appears at the positive beat frequency
//! `α · 2R/c`, its carrier phase `2π f_c · 2R/c` grows with range, and a receding target therefore
//! has a positive Doppler frequency. Virtual antenna `m` sits at `x = m · λ/2`; a target at direction
//! cosine `u = x/R` (= sin θ in the horizontal plane) shortens the round trip to antenna `m` by
//! `m · (λ/2) · u`, so the antenna phase is `−m π u` (eq. 2's `m φ_i` with `φ_i = −π sin θ_i`).
//! The residual video phase `π α T_d²` is kept, evaluated at the frame's start range.

use num_complex::Complex32;
use rand::Rng;
use rand_distr::StandardNormal;

use crate::cube::AdcCube;
use crate::params::{RadarParams, SPEED_OF_LIGHT_MPS};

/// A point scatterer in the radar frame (x right, y boresight, z up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scatterer {
    /// Position at the start of the frame, m.
    pub pos: [f64; 3],
    /// Velocity relative to the radar, m/s (a static object seen from a radar flying forward at
    /// `v` has `vel = [0, -v, 0]`).
    pub vel: [f64; 3],
    /// Radar cross-section, m².
    pub rcs_m2: f64,
}

impl Scatterer {
    /// Slant range `|pos|`, m.
    pub fn range_m(&self) -> f64 {
        norm(self.pos)
    }

    /// Radial velocity `pos · vel / |pos|`, m/s, positive moving away.
    pub fn radial_velocity_mps(&self) -> f64 {
        let r = self.range_m();
        if r > 0.0 {
            (self.pos[0] * self.vel[0] + self.pos[1] * self.vel[1] + self.pos[2] * self.vel[2]) / r
        } else {
            0.0
        }
    }

    /// Azimuth `atan2(x, y)`, rad, positive to the right.
    pub fn azimuth_rad(&self) -> f64 {
        self.pos[0].atan2(self.pos[1])
    }

    /// Elevation above the radar's horizontal plane, rad.
    pub fn elevation_rad(&self) -> f64 {
        self.pos[2].atan2(self.pos[0].hypot(self.pos[1]))
    }
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Synthesizes one frame of IF samples: eq. 2 for every scatterer plus complex white thermal noise
/// of variance `params.noise_power` per sample, drawn from `rng` in sample order.
///
/// Per scatterer, chirp slot `s` (loop `q = s / num_tx`, TX `s % num_tx`, starting at
/// `s · T_c / num_tx`) and sample `n` (at `n / fs` into the chirp), the phase is
/// `2π f_c · 2R(t)/c + 2π α · 2R(t_s)/c · n/fs − π α T_d²` with `R(t) = R_0 + v_r t`: the beat
/// frequency migrates with range across the frame and the carrier phase carries the Doppler shift,
/// both inside and between chirps. The amplitude is [`RadarParams::amplitude`] times
/// [`RadarParams::antenna_gain`]. Scatterers behind the radar (y ≤ 0), closer than 1 cm, or beyond
/// the unambiguous IF band (the IF filter removes them) contribute nothing. `params` should pass
/// [`RadarParams::validate`]; the cube has the shape it describes.
pub fn synthesize(params: &RadarParams, scatterers: &[Scatterer], rng: &mut impl Rng) -> AdcCube {
    let mut acc = Accumulator::new(params);
    acc.add_all(params, scatterers);
    acc.add_noise(params, rng);
    acc.into_cube(params)
}

/// As [`synthesize`] without thermal noise (for tests and plots).
pub fn synthesize_clean(params: &RadarParams, scatterers: &[Scatterer]) -> AdcCube {
    let mut acc = Accumulator::new(params);
    acc.add_all(params, scatterers);
    acc.into_cube(params)
}

/// Scatterers accumulated together per pass over the output (amortizes its loads and stores).
const CHUNK: usize = 4;

/// Split real / imaginary accumulation buffers in cube order, so the inner loops vectorize.
struct Accumulator {
    re: Vec<f32>,
    im: Vec<f32>,
    /// Current chirp-slot phasor rows of the chunk's scatterers, `[CHUNK][samples]`.
    row_re: Vec<f32>,
    row_im: Vec<f32>,
    /// Per-slot rotation of each row, `[CHUNK][samples]`.
    w_re: Vec<f32>,
    w_im: Vec<f32>,
    /// Complex amplitude of each virtual antenna, `[CHUNK][antenna]`.
    ant_re: Vec<f32>,
    ant_im: Vec<f32>,
}

impl Accumulator {
    fn new(params: &RadarParams) -> Self {
        let n = params.samples_per_chirp;
        let len = params.chirps_per_tx * params.virtual_antennas() * n;
        let na = params.virtual_antennas();
        Self {
            re: vec![0.0; len],
            im: vec![0.0; len],
            row_re: vec![0.0; CHUNK * n],
            row_im: vec![0.0; CHUNK * n],
            w_re: vec![0.0; CHUNK * n],
            w_im: vec![0.0; CHUNK * n],
            ant_re: vec![0.0; CHUNK * na],
            ant_im: vec![0.0; CHUNK * na],
        }
    }

    fn add_all(&mut self, p: &RadarParams, scatterers: &[Scatterer]) {
        let mut filled = 0;
        for s in scatterers {
            if self.prepare(p, s, filled) {
                filled += 1;
                if filled == CHUNK {
                    self.accumulate_chunk(p);
                    filled = 0;
                }
            }
        }
        if filled > 0 {
            for j in filled..CHUNK {
                self.silence(p, j);
            }
            self.accumulate_chunk(p);
        }
    }

    /// Zero amplitude in chunk slot `j`.
    fn silence(&mut self, p: &RadarParams, j: usize) {
        let (n, na) = (p.samples_per_chirp, p.virtual_antennas());
        self.ant_re[j * na..(j + 1) * na].fill(0.0);
        self.ant_im[j * na..(j + 1) * na].fill(0.0);
        self.row_re[j * n..(j + 1) * n].fill(0.0);
        self.row_im[j * n..(j + 1) * n].fill(0.0);
        self.w_re[j * n..(j + 1) * n].fill(0.0);
        self.w_im[j * n..(j + 1) * n].fill(0.0);
    }

    /// Sets up scatterer `s` in chunk slot `j`; false if it is not seen.
    fn prepare(&mut self, p: &RadarParams, s: &Scatterer, j: usize) -> bool {
        let r0 = s.range_m();
        if s.pos[1] <= 0.0 || r0 < 0.01 || r0 >= p.unambiguous_range_m() || !r0.is_finite() {
            return false;
        }
        let amp = p.amplitude(r0, s.rcs_m2) * p.antenna_gain(s.azimuth_rad(), s.elevation_rad());
        let v = s.radial_velocity_mps();
        if !(amp.is_finite() && amp > 0.0 && v.is_finite()) {
            return false;
        }
        let u = s.pos[0] / r0;
        let n = p.samples_per_chirp;
        let fs = p.sample_rate_sps;
        let two_pi = std::f64::consts::TAU;
        let t_d = 2.0 * r0 / SPEED_OF_LIGHT_MPS;
        // Carrier phase at the frame start, with the residual video phase.
        let phi0 =
            two_pi * p.start_freq_hz * t_d - std::f64::consts::PI * p.slope_hz_per_s * t_d * t_d;
        let omega_dopp = two_pi * p.start_freq_hz * 2.0 * v / SPEED_OF_LIGHT_MPS;
        let slot_dt = p.chirp_repetition_s / p.num_tx as f64;
        // Per-sample phase step of the first chirp: beat frequency plus intra-chirp Doppler.
        let omega0 = (two_pi * p.beat_frequency_hz(r0) + omega_dopp) / fs;
        // Per-slot change: Doppler phase, and the beat-frequency migration per sample.
        let dpsi = omega_dopp * slot_dt;
        let domega = two_pi * p.slope_hz_per_s * 2.0 * v * slot_dt / SPEED_OF_LIGHT_MPS / fs;
        let rows = j * n..(j + 1) * n;
        phasor_row(
            0.0,
            omega0,
            &mut self.row_re[rows.clone()],
            &mut self.row_im[rows.clone()],
        );
        phasor_row(
            dpsi,
            domega,
            &mut self.w_re[rows.clone()],
            &mut self.w_im[rows],
        );
        let na = p.virtual_antennas();
        for m in 0..na {
            let ph = phi0 - std::f64::consts::PI * m as f64 * u;
            self.ant_re[j * na + m] = (amp * ph.cos()) as f32;
            self.ant_im[j * na + m] = (amp * ph.sin()) as f32;
        }
        true
    }

    /// Adds the chunk's scatterers to every chirp slot, advancing their rows slot by slot.
    fn accumulate_chunk(&mut self, p: &RadarParams) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2 (checked just above); the function is otherwise safe.
                unsafe { accumulate_avx2(self, p) };
                return;
            }
        }
        accumulate_generic(self, p);
    }

    fn add_noise(&mut self, p: &RadarParams, rng: &mut impl Rng) {
        let sigma = (p.noise_power / 2.0).sqrt() as f32;
        if sigma == 0.0 {
            return;
        }
        for (r, i) in self.re.iter_mut().zip(self.im.iter_mut()) {
            let nr: f32 = rng.sample(StandardNormal);
            let ni: f32 = rng.sample(StandardNormal);
            *r += sigma * nr;
            *i += sigma * ni;
        }
    }

    fn into_cube(self, p: &RadarParams) -> AdcCube {
        let data = self
            .re
            .iter()
            .zip(&self.im)
            .map(|(&r, &i)| Complex32::new(r, i))
            .collect();
        AdcCube {
            chirps: p.chirps_per_tx,
            antennas: p.virtual_antennas(),
            samples: p.samples_per_chirp,
            data,
        }
    }
}

/// The same arithmetic as [`accumulate_generic`], compiled for AVX2 (wider vectors only: Rust does
/// not contract `a * b + c` into FMAs, so the results are bit-identical).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn accumulate_avx2(acc: &mut Accumulator, p: &RadarParams) {
    accumulate_generic(acc, p);
}

#[inline(always)]
fn accumulate_generic(acc: &mut Accumulator, p: &RadarParams) {
    let n = p.samples_per_chirp;
    let (n_rx, na) = (p.num_rx, p.virtual_antennas());
    let slot_len = n_rx * n;
    let slots = p.chirps_per_tx * p.num_tx;
    for slot in 0..slots {
        let tx = slot % p.num_tx;
        let base = slot * slot_len;
        for rx in 0..n_rx {
            let m = tx * n_rx + rx;
            let o_re = &mut acc.re[base + rx * n..base + (rx + 1) * n];
            let o_im = &mut acc.im[base + rx * n..base + (rx + 1) * n];
            let a = |j: usize| (acc.ant_re[j * na + m], acc.ant_im[j * na + m]);
            let ((a0r, a0i), (a1r, a1i), (a2r, a2i), (a3r, a3i)) = (a(0), a(1), a(2), a(3));
            let (r0, i0) = (&acc.row_re[..n], &acc.row_im[..n]);
            let (r1, i1) = (&acc.row_re[n..2 * n], &acc.row_im[n..2 * n]);
            let (r2, i2) = (&acc.row_re[2 * n..3 * n], &acc.row_im[2 * n..3 * n]);
            let (r3, i3) = (&acc.row_re[3 * n..4 * n], &acc.row_im[3 * n..4 * n]);
            for k in 0..n {
                o_re[k] += (a0r * r0[k] - a0i * i0[k] + a1r * r1[k] - a1i * i1[k])
                    + (a2r * r2[k] - a2i * i2[k] + a3r * r3[k] - a3i * i3[k]);
                o_im[k] += (a0r * i0[k] + a0i * r0[k] + a1r * i1[k] + a1i * r1[k])
                    + (a2r * i2[k] + a2i * r2[k] + a3r * i3[k] + a3i * r3[k]);
            }
        }
        for (((xr, xi), &wr), &wi) in acc
            .row_re
            .iter_mut()
            .zip(acc.row_im.iter_mut())
            .zip(&acc.w_re)
            .zip(&acc.w_im)
        {
            let r = *xr * wr - *xi * wi;
            let i = *xr * wi + *xi * wr;
            *xr = r;
            *xi = i;
        }
    }
}

/// Fills `re/im[n] = exp(j (phase0 + step · n))` by a phasor recurrence in f64.
fn phasor_row(phase0: f64, step: f64, re: &mut [f32], im: &mut [f32]) {
    let (s0, c0) = phase0.sin_cos();
    let (ss, cs) = step.sin_cos();
    let (mut cr, mut ci) = (c0, s0);
    for (r, i) in re.iter_mut().zip(im.iter_mut()) {
        *r = cr as f32;
        *i = ci as f32;
        let nr = cr * cs - ci * ss;
        ci = cr * ss + ci * cs;
        cr = nr;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn target(range: f64, az_deg: f64, v: f64) -> Scatterer {
        let (s, c) = az_deg.to_radians().sin_cos();
        Scatterer {
            pos: [range * s, range * c, 0.0],
            vel: [v * s, v * c, 0.0],
            rcs_m2: 1.0,
        }
    }

    fn phase(z: Complex32) -> f64 {
        (z.im as f64).atan2(z.re as f64)
    }

    fn wrap(x: f64) -> f64 {
        (x + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
    }

    #[test]
    fn beat_frequency_antenna_phase_and_doppler_follow_physics() {
        let p = RadarParams::awr1443_paper();
        let t = target(4.0, 20.0, 1.5);
        let c = synthesize_clean(&p, &[t]);
        let fs = p.sample_rate_sps;
        // Sample-to-sample phase step = 2π (α 2R/c + 2v/λ) / fs.
        let want =
            std::f64::consts::TAU * (p.beat_frequency_hz(4.0) + 2.0 * 1.5 / p.wavelength_m()) / fs;
        let got = phase(c.at(0, 0, 1) * c.at(0, 0, 0).conj());
        assert!((wrap(got - want)).abs() < 1e-3, "{got} vs {want}");
        // Adjacent virtual antennas (same TX): −π sin θ.
        let want = -std::f64::consts::PI * 20f64.to_radians().sin();
        let got = phase(c.at(0, 1, 0) * c.at(0, 0, 0).conj());
        assert!((wrap(got - want)).abs() < 1e-4, "{got} vs {want}");
        // Same antenna, next loop: Doppler phase 4π v T_c / λ.
        let want = 2.0 * std::f64::consts::TAU * 1.5 * p.chirp_repetition_s / p.wavelength_m();
        let got = phase(c.at(1, 0, 0) * c.at(0, 0, 0).conj());
        assert!((wrap(got - want)).abs() < 1e-3, "{got} vs {want}");
        // Magnitude = radar equation amplitude times the antenna gain at 20°.
        let a = p.amplitude(4.0, 1.0) * p.antenna_gain(20f64.to_radians(), 0.0);
        assert!(((c.at(7, 3, 9).norm() as f64) / a - 1.0).abs() < 1e-4);
    }

    #[test]
    fn same_seed_same_bytes() {
        let p = RadarParams::awr1443_paper();
        let ts = [target(3.0, -10.0, 1.0), target(6.0, 25.0, -2.0)];
        let a = synthesize(&p, &ts, &mut ChaCha8Rng::seed_from_u64(7));
        let b = synthesize(&p, &ts, &mut ChaCha8Rng::seed_from_u64(7));
        let c = synthesize(&p, &ts, &mut ChaCha8Rng::seed_from_u64(8));
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn noise_has_the_configured_power() {
        let p = RadarParams::awr1443_paper();
        let c = synthesize(&p, &[], &mut ChaCha8Rng::seed_from_u64(1));
        let pw: f64 = c.data.iter().map(|z| z.norm_sqr() as f64).sum::<f64>() / c.data.len() as f64;
        // 32768 samples: the mean of |z|² has relative std 1/sqrt(32768) = 0.55 %.
        assert!((pw - 1.0).abs() < 0.03, "{pw}");
    }

    #[test]
    fn invisible_scatterers_contribute_nothing() {
        let p = RadarParams::awr1443_paper();
        let behind = Scatterer {
            pos: [0.0, -3.0, 0.0],
            vel: [0.0; 3],
            rcs_m2: 1.0,
        };
        let far = Scatterer {
            pos: [0.0, 12.0, 0.0],
            vel: [0.0; 3],
            rcs_m2: 1.0,
        };
        let c = synthesize_clean(&p, &[behind, far]);
        assert!(c.data.iter().all(|z| z.norm_sqr() == 0.0));
    }
}
