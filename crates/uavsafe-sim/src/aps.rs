//! The DAVIS346 APS (RGB) frames: 30 FPS global-shutter exposures integrating the rendered sub-steps
//! (motion blur), photon shot noise and read noise, 8-bit BGR; hard RGB faults (blackout, frozen
//! frame) from the acquisition's conditions.

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use uavsafe_sensors::{Frame, PixelFormat};

use crate::condition::Condition;
use crate::lanes::{standard_normals_into, with_avx2};
use crate::render::Image;

/// Parameters of the APS model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ApsConfig {
    /// Frame rate, Hz.
    pub fps: f64,
    /// Exposure time, microseconds.
    pub exposure_us: i64,
    /// Linear scene intensity that saturates the pixel at the nominal 10 ms exposure.
    pub full_scale: f64,
    /// Full-well capacity, electrons (sets the shot noise).
    pub full_well_e: f64,
    /// Read noise, electrons RMS.
    pub read_noise_e: f64,
}

impl Default for ApsConfig {
    fn default() -> Self {
        ApsConfig {
            fps: 30.0,
            exposure_us: 10_000,
            full_scale: 0.5,
            full_well_e: 6000.0,
            read_noise_e: 8.0,
        }
    }
}

/// Accumulates one exposure and turns it into a frame.
#[derive(Debug, Clone)]
pub struct ApsSensor {
    cfg: ApsConfig,
    acc: Vec<[f32; 3]>,
    acc_s: f64,
    last: Option<Vec<u8>>,
    rng: ChaCha8Rng,
    /// One standard normal per pixel and channel of a frame, and the random words they come from.
    noise: Vec<f32>,
    bits: Vec<u32>,
    width: usize,
    height: usize,
}

impl ApsSensor {
    /// A sensor of `width` × `height` pixels.
    pub fn new(width: usize, height: usize, cfg: ApsConfig, rng: ChaCha8Rng) -> Self {
        ApsSensor {
            cfg,
            acc: vec![[0.0; 3]; width * height],
            acc_s: 0.0,
            last: None,
            rng,
            noise: vec![0.0; width * height * 3],
            bits: Vec::new(),
            width,
            height,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &ApsConfig {
        &self.cfg
    }

    /// Adds `img` with weight `dt_s` (seconds of exposure it stands for; trapezoidal integration).
    pub fn add(&mut self, img: &Image, dt_s: f64) {
        add_scaled(
            self.acc.as_flattened_mut(),
            img.rgb.as_flattened(),
            dt_s as f32,
        );
        self.acc_s += dt_s;
    }

    /// Ends the exposure `[begin_us, end_us)`: converts the integrated light to electrons with shot and
    /// read noise, quantises to 8 bits and applies the faults active at `begin_us`.
    pub fn finish(&mut self, begin_us: i64, end_us: i64, conditions: &[Condition]) -> Frame {
        let t_s = begin_us as f64 * 1e-6;
        let exposure_s = (end_us - begin_us) as f64 * 1e-6;
        let mean = if self.acc_s > 0.0 {
            1.0 / self.acc_s
        } else {
            0.0
        };
        // Electrons per unit of linear intensity at this exposure (10 ms nominal).
        let gain = self.cfg.full_well_e / self.cfg.full_scale * exposure_s / 0.01;
        let to_dn = 255.0 / self.cfg.full_well_e;
        let read_var = self.cfg.read_noise_e * self.cfg.read_noise_e;
        // Shot noise (variance e) and read noise are independent normals, so their sum is one
        // normal of the summed variance: one draw per pixel and channel, all drawn at once.
        standard_normals_into(&mut self.rng, &mut self.noise, &mut self.bits);
        let mut pixels = vec![0u8; self.width * self.height * 3];
        to_dn_into(
            self.acc.as_flattened(),
            &self.noise,
            [(mean * gain) as f32, read_var as f32, to_dn as f32],
            &mut pixels,
        );
        // RGB to the frame's BGR.
        for px in pixels.chunks_exact_mut(3) {
            px.swap(0, 2);
        }
        self.acc.iter_mut().for_each(|a| *a = [0.0; 3]);
        self.acc_s = 0.0;
        let active =
            |f: fn(&Condition) -> bool| conditions.iter().any(|c| f(c) && c.span().contains(t_s));
        if active(|c| matches!(c, Condition::FrozenFrame { .. })) {
            if let Some(last) = &self.last {
                pixels.clone_from(last);
            }
        } else if active(|c| matches!(c, Condition::Blackout { .. })) {
            pixels.iter_mut().for_each(|p| *p = 0);
        } else {
            self.last = Some(pixels.clone());
        }
        Frame {
            t_us: begin_us,
            exposure_begin_us: begin_us,
            exposure_end_us: end_us,
            width: self.width as u16,
            height: self.height as u16,
            format: PixelFormat::Bgr,
            pixels,
        }
    }
}

with_avx2! {
    /// `acc += w · x`, element by element, in lanes.
    fn add_scaled(acc: &mut [f32], x: &[f32], w: f32) = add_scaled_generic;
}

/// See [`add_scaled`].
#[inline(always)]
fn add_scaled_generic(acc: &mut [f32], x: &[f32], w: f32) {
    for (a, &x) in acc.iter_mut().zip(x) {
        *a += w * x;
    }
}

with_avx2! {
    /// The digital numbers of one exposure: for each linear level `a` (the exposure's mean image,
    /// R, G, B per pixel) its electrons e = a·k (k = `scale[0]`), plus `z`·√(e + σ²_read) for the
    /// standard normal `z` of that pixel and channel (σ²_read = `scale[1]`), times `scale[2]` DN per
    /// electron, rounded to the nearest DN in 0..=255. In lanes, the same on every CPU.
    fn to_dn_into(levels: &[f32], noise: &[f32], scale: [f32; 3], out: &mut [u8]) = to_dn_generic;
}

#[inline(always)]
fn to_dn_generic(levels: &[f32], noise: &[f32], [k, read_var, to_dn]: [f32; 3], out: &mut [u8]) {
    for ((o, &a), &z) in out.iter_mut().zip(levels).zip(noise) {
        let e = (a * k).max(0.0);
        let v = (e + (e + read_var).sqrt() * z) * to_dn;
        // Rounded to the nearest DN: for v ≥ 0 the truncation of v + ½; below zero 0. `max` and
        // `min` also take a NaN to a number.
        #[allow(clippy::manual_clamp)]
        let dn = (v + 0.5).max(0.0).min(255.0);
        // SAFETY: `dn` is a number in [0, 255], so its truncation fits an i32.
        *o = unsafe { dn.to_int_unchecked::<i32>() } as u8;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::condition::TimeSpan;
    use rand::SeedableRng;

    fn grey(v: f32) -> Image {
        let mut img = Image::new(64, 48);
        img.rgb.iter_mut().for_each(|p| *p = [v, v, v]);
        img
    }

    #[test]
    fn the_avx2_build_gives_the_same_numbers() {
        // Levels from black to past saturation, with and without noise: the dispatched lanes
        // and the generic build agree, and a noiseless level lands on its nearest DN.
        let levels: Vec<f32> = (0..3000).map(|i| i as f32 * 2e-4 - 0.01).collect();
        let noise: Vec<f32> = (0..3000)
            .map(|i| ((i * 7919) % 201) as f32 / 50.0 - 2.0)
            .collect();
        let scale = [12_000.0, 64.0, 255.0 / 6000.0];
        let (mut a, mut b) = (vec![0u8; 3000], vec![0u8; 3000]);
        to_dn_into(&levels, &noise, scale, &mut a);
        to_dn_generic(&levels, &noise, scale, &mut b);
        assert_eq!(a, b);
        to_dn_into(&levels, &vec![0.0; 3000], scale, &mut a);
        for (&l, &dn) in levels.iter().zip(&a) {
            let want = (l.max(0.0) as f64 * 12_000.0 * 255.0 / 6000.0)
                .round()
                .min(255.0);
            assert!(
                (dn as f64 - want).abs() <= 1.0 && (l < 0.0) <= (dn == 0),
                "{l}: {dn}"
            );
        }
    }

    #[test]
    fn noise_follows_photon_statistics() {
        let cfg = ApsConfig::default();
        let mut s = ApsSensor::new(64, 48, cfg, ChaCha8Rng::seed_from_u64(1));
        s.add(&grey(0.125), 0.01);
        let f = s.finish(0, 10_000, &[]);
        let vals: Vec<f64> = f.pixels.iter().map(|&p| p as f64).collect();
        let m = vals.iter().sum::<f64>() / vals.len() as f64;
        let var = vals.iter().map(|v| (v - m).powi(2)).sum::<f64>() / vals.len() as f64;
        // A quarter of full scale: 1500 e⁻ → 63.75 DN; σ² = (1500 + 64) e⁻² · (255/6000)² ≈ 2.8 DN²
        // plus 1/12 DN² of quantisation.
        assert!((m - 63.75).abs() < 0.3, "mean {m}");
        assert!((var - 2.91).abs() < 0.5, "variance {var}");
    }

    #[test]
    fn exposure_averages_sub_steps_and_faults_apply() {
        let cfg = ApsConfig {
            read_noise_e: 0.0,
            full_well_e: 1e9,
            ..ApsConfig::default()
        };
        let mut s = ApsSensor::new(64, 48, cfg, ChaCha8Rng::seed_from_u64(1));
        s.add(&grey(0.1), 0.005);
        s.add(&grey(0.3), 0.005);
        let f = s.finish(0, 10_000, &[]);
        assert_eq!(f.pixels[0], 102); // mean 0.2 of full scale 0.5 → 0.4·255
        let frozen = [Condition::FrozenFrame {
            span: TimeSpan {
                from_s: 0.03,
                to_s: None,
            },
        }];
        s.add(&grey(0.5), 0.01);
        let g = s.finish(33_333, 43_333, &frozen);
        assert_eq!(g.pixels, f.pixels);
        s.add(&grey(0.5), 0.01);
        let b = s.finish(
            66_666,
            76_666,
            &[Condition::Blackout {
                span: TimeSpan::ALWAYS,
            }],
        );
        assert!(b.pixels.iter().all(|&p| p == 0));
        assert_eq!(b.width, 64);
    }
}
