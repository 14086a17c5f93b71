//! Range FFT and Doppler FFT of an ADC cube: the complex range–Doppler spectrum per virtual antenna
//! and the non-coherently integrated range–Doppler map.
//!
//! Layout of every map here: `[range_bin][doppler_column]`, row-major, `samples × chirps`. Range bin
//! `k` is at `k · d_res` (complex baseband: all bins are positive ranges). Doppler column `j` holds the
//! signed Doppler bin `j − chirps/2` (the FFT output shifted so zero velocity is in the middle); bin
//! `k` is `k · v_res` m/s, positive moving away.

use std::sync::Arc;

use num_complex::Complex32;
use rustfft::{Fft, FftPlanner};

use crate::cube::AdcCube;
use crate::error::RadarError;
use crate::params::RadarParams;
use crate::window::Window;

/// The complex range–Doppler spectrum of every virtual antenna of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct RangeDoppler {
    /// Range bins (= samples per chirp).
    pub range_bins: usize,
    /// Doppler bins (= chirps per TX).
    pub doppler_bins: usize,
    /// Virtual antennas.
    pub antennas: usize,
    /// `[antenna][range_bin][doppler_column]`, Doppler shifted as in the module docs.
    pub spectrum: Vec<Complex32>,
}

impl RangeDoppler {
    /// Signed Doppler bin of column `j`.
    pub fn doppler_bin(&self, column: usize) -> i64 {
        column as i64 - (self.doppler_bins / 2) as i64
    }

    /// Index into `spectrum` of antenna `m`, range bin `r`, Doppler column `d`.
    #[inline]
    pub fn index(&self, m: usize, r: usize, d: usize) -> usize {
        (m * self.range_bins + r) * self.doppler_bins + d
    }

    /// Non-coherent integration: `Σ_m |X_m|²` per cell, `[range][doppler_column]`, linear power.
    pub fn power(&self) -> Vec<f32> {
        let cells = self.range_bins * self.doppler_bins;
        let mut out = vec![0f32; cells];
        for m in 0..self.antennas {
            for (o, z) in out
                .iter_mut()
                .zip(&self.spectrum[m * cells..(m + 1) * cells])
            {
                *o += z.norm_sqr();
            }
        }
        out
    }

    /// TI / OpenRadar-style integration: `Σ_m log2 |X_m|` per cell, `[range][doppler_column]`.
    pub fn log2_magnitude_sum(&self) -> Vec<f32> {
        let cells = self.range_bins * self.doppler_bins;
        let mut out = vec![0f32; cells];
        for m in 0..self.antennas {
            for (o, z) in out
                .iter_mut()
                .zip(&self.spectrum[m * cells..(m + 1) * cells])
            {
                *o += z.norm().log2();
            }
        }
        out
    }
}

/// Reusable range + Doppler FFT stage (plans and windows made once).
pub struct RangeDopplerProcessor {
    samples: usize,
    chirps: usize,
    range_fft: Arc<dyn Fft<f32>>,
    doppler_fft: Arc<dyn Fft<f32>>,
    range_win: Vec<f32>,
    doppler_win: Vec<f32>,
    scratch: Vec<Complex32>,
    buf: Vec<Complex32>,
}

impl RangeDopplerProcessor {
    /// A processor for cubes of `chirps × _ × samples` with the given windows.
    pub fn new(
        chirps: usize,
        samples: usize,
        range_window: Window,
        doppler_window: Window,
    ) -> Self {
        let mut planner = FftPlanner::new();
        let range_fft = planner.plan_fft_forward(samples);
        let doppler_fft = planner.plan_fft_forward(chirps);
        let scratch_len = range_fft
            .get_inplace_scratch_len()
            .max(doppler_fft.get_inplace_scratch_len());
        Self {
            samples,
            chirps,
            range_fft,
            doppler_fft,
            range_win: range_window.coefficients(samples),
            doppler_win: doppler_window.coefficients(chirps),
            scratch: vec![Complex32::new(0.0, 0.0); scratch_len],
            buf: Vec::new(),
        }
    }

    /// Range FFT along samples, then Doppler FFT along chirps, per virtual antenna.
    pub fn process(&mut self, cube: &AdcCube) -> Result<RangeDoppler, RadarError> {
        let mut out = RangeDoppler {
            range_bins: 0,
            doppler_bins: 0,
            antennas: 0,
            spectrum: Vec::new(),
        };
        self.process_into(cube, &mut out)?;
        Ok(out)
    }

    /// As [`Self::process`], reusing `out`'s allocation.
    pub fn process_into(
        &mut self,
        cube: &AdcCube,
        out: &mut RangeDoppler,
    ) -> Result<(), RadarError> {
        cube.check()?;
        if cube.samples != self.samples || cube.chirps != self.chirps {
            return Err(RadarError::CubeShape {
                what: format!(
                    "processor planned for {} chirps × {} samples, cube has {} × {}",
                    self.chirps, self.samples, cube.chirps, cube.samples
                ),
            });
        }
        let (nq, na, ns) = (cube.chirps, cube.antennas, cube.samples);
        // Range FFT over every (chirp, antenna) row at once.
        self.buf.clear();
        self.buf.extend(
            cube.data
                .chunks_exact(ns)
                .flat_map(|row| row.iter().zip(&self.range_win).map(|(z, &w)| z * w)),
        );
        if ns > 0 && !self.buf.is_empty() {
            self.range_fft
                .process_with_scratch(&mut self.buf, &mut self.scratch);
        }
        // Transpose to [antenna][range][chirp] with the Doppler window, then FFT over chirps.
        out.range_bins = ns;
        out.doppler_bins = nq;
        out.antennas = na;
        out.spectrum.clear();
        out.spectrum.resize(na * ns * nq, Complex32::new(0.0, 0.0));
        for q in 0..nq {
            let w = self.doppler_win[q];
            for m in 0..na {
                let row = &self.buf[(q * na + m) * ns..(q * na + m + 1) * ns];
                for (r, z) in row.iter().enumerate() {
                    out.spectrum[(m * ns + r) * nq + q] = z * w;
                }
            }
        }
        if nq > 0 && !out.spectrum.is_empty() {
            self.doppler_fft
                .process_with_scratch(&mut out.spectrum, &mut self.scratch);
            let half = nq / 2;
            for seq in out.spectrum.chunks_exact_mut(nq) {
                seq.rotate_right(half);
            }
        }
        Ok(())
    }
}

/// The integrated range–Doppler map `Σ_m |X_m|²` in dB (`10 log10`), `[range][doppler_column]`,
/// with Hann windows in range and Doppler (see the module docs for the layout). The cube must have
/// the shape `params` describes.
pub fn range_doppler_map(params: &RadarParams, cube: &AdcCube) -> Result<Vec<f32>, RadarError> {
    cube.check_against(params)?;
    range_doppler_map_with(cube, Window::Hann, Window::Hann)
}

/// As [`range_doppler_map`] with the given windows.
pub fn range_doppler_map_with(
    cube: &AdcCube,
    range_window: Window,
    doppler_window: Window,
) -> Result<Vec<f32>, RadarError> {
    let mut proc =
        RangeDopplerProcessor::new(cube.chirps, cube.samples, range_window, doppler_window);
    let rd = proc.process(cube)?;
    Ok(rd
        .power()
        .iter()
        .map(|&p| 10.0 * p.max(1e-30).log10())
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pure tone at range bin `kr` and Doppler bin `kd` on every antenna.
    fn tone(chirps: usize, antennas: usize, samples: usize, kr: f64, kd: f64) -> AdcCube {
        let mut c = AdcCube::zeros(chirps, antennas, samples);
        for q in 0..chirps {
            for m in 0..antennas {
                for n in 0..samples {
                    let ph = std::f64::consts::TAU
                        * (kr * n as f64 / samples as f64 + kd * q as f64 / chirps as f64);
                    let i = c.index(q, m, n);
                    c.data[i] = Complex32::new(ph.cos() as f32, ph.sin() as f32);
                }
            }
        }
        c
    }

    #[test]
    fn tone_lands_in_its_cell_with_full_coherent_gain() {
        let c = tone(32, 4, 16, 5.0, -3.0);
        let mut p = RangeDopplerProcessor::new(32, 16, Window::Rectangular, Window::Rectangular);
        let rd = p.process(&c).unwrap();
        let pw = rd.power();
        let (imax, &vmax) = pw
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap();
        assert_eq!(imax / 32, 5);
        assert_eq!(rd.doppler_bin(imax % 32), -3);
        // Coherent gain N_s · N_c per antenna, power summed over 4 antennas.
        let want = 4.0 * (16.0 * 32.0f32).powi(2);
        assert!((vmax / want - 1.0).abs() < 1e-4);
        // Everything else is (numerically) empty.
        let rest: f32 = pw.iter().sum::<f32>() - vmax;
        assert!(rest < 1e-6 * vmax);
    }

    #[test]
    fn wrong_shape_is_an_error() {
        let c = tone(32, 4, 16, 1.0, 1.0);
        let mut p = RangeDopplerProcessor::new(64, 16, Window::Hann, Window::Hann);
        assert!(p.process(&c).is_err());
    }
}
