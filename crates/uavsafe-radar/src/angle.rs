//! Angle of arrival across the TDM-MIMO virtual array: Doppler-induced phase compensation of the
//! later transmitters and a zero-padded angle FFT.

use std::sync::Arc;

use num_complex::Complex32;
use rustfft::{Fft, FftPlanner};

/// Removes the Doppler phase that TDM adds to the later transmitters' virtual antennas.
///
/// TX `t` fires `t · T_c / num_tx` after TX 0, so a target in signed Doppler bin `k` (of
/// `doppler_bins`) has rotated by `2π k t / (doppler_bins · num_tx)` on its antennas
/// `t · num_rx .. (t+1) · num_rx`; this multiplies them by the inverse rotation. Assumes the target's
/// speed is within ±v_max (no Doppler aliasing).
pub fn compensate_tdm(
    values: &mut [Complex32],
    num_tx: usize,
    num_rx: usize,
    doppler_bin: i64,
    doppler_bins: usize,
) {
    for t in 1..num_tx {
        let ph =
            -std::f64::consts::TAU * doppler_bin as f64 * t as f64 / (doppler_bins * num_tx) as f64;
        let rot = Complex32::new(ph.cos() as f32, ph.sin() as f32);
        for z in values.iter_mut().skip(t * num_rx).take(num_rx) {
            *z *= rot;
        }
    }
}

/// Zero-padded angle FFT over a uniform λ/2 array.
pub struct AngleEstimator {
    size: usize,
    fft: Arc<dyn Fft<f32>>,
    buf: Vec<Complex32>,
    scratch: Vec<Complex32>,
}

impl AngleEstimator {
    /// An estimator with an FFT of `size` points (the antennas are zero-padded to it).
    pub fn new(size: usize) -> Self {
        let fft = FftPlanner::new().plan_fft_forward(size.max(1));
        let scratch = vec![Complex32::new(0.0, 0.0); fft.get_inplace_scratch_len()];
        Self {
            size: size.max(1),
            fft,
            buf: vec![Complex32::new(0.0, 0.0); size.max(1)],
            scratch,
        }
    }

    /// Direction cosine `u = sin θ` of the strongest arrival across `antennas` (element `m` at
    /// `x = m · λ/2`, phase `−m π u` as [`crate::synth`] models it), from the angle-FFT peak refined
    /// by parabolic interpolation of the magnitude; clamped to [−1, 1].
    pub fn direction_cosine(&mut self, antennas: &[Complex32]) -> f64 {
        self.buf
            .iter_mut()
            .for_each(|z| *z = Complex32::new(0.0, 0.0));
        for (b, a) in self.buf.iter_mut().zip(antennas) {
            *b = *a;
        }
        self.fft
            .process_with_scratch(&mut self.buf, &mut self.scratch);
        let m = self.size;
        let mag = |i: usize| self.buf[i % m].norm() as f64;
        let (imax, _) = (0..m).fold((0usize, -1.0f64), |best, i| {
            let v = mag(i);
            if v > best.1 { (i, v) } else { best }
        });
        let (a, b, c) = (mag(imax + m - 1), mag(imax), mag(imax + 1));
        let den = a - 2.0 * b + c;
        let delta = if den < 0.0 {
            (0.5 * (a - c) / den).clamp(-0.5, 0.5)
        } else {
            0.0
        };
        let mut k = imax as f64 + delta;
        if k >= m as f64 / 2.0 {
            k -= m as f64;
        }
        (-2.0 * k / m as f64).clamp(-1.0, 1.0)
    }

    /// Azimuth `asin(u)` of the strongest arrival, rad, positive to the right.
    pub fn azimuth_rad(&mut self, antennas: &[Complex32]) -> f64 {
        self.direction_cosine(antennas).asin()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn steering(u: f64, n: usize) -> Vec<Complex32> {
        (0..n)
            .map(|m| {
                let ph = -std::f64::consts::PI * m as f64 * u;
                Complex32::new(ph.cos() as f32, ph.sin() as f32)
            })
            .collect()
    }

    #[test]
    fn plane_wave_direction_is_recovered() {
        let mut est = AngleEstimator::new(64);
        for deg in [-50.0f64, -20.0, 0.0, 7.0, 33.0, 60.0] {
            let u = deg.to_radians().sin();
            let got = est.azimuth_rad(&steering(u, 8)).to_degrees();
            // Parabolic interpolation on a 64-point grid: well inside one 15° resolution cell.
            assert!((got - deg).abs() < 2.0, "{deg}: {got}");
        }
    }

    #[test]
    fn tdm_compensation_undoes_the_half_period_rotation() {
        // Doppler bin 20 of 64 with 2 TX: the second TX's antennas lag by 2π·20/128.
        let mut v = steering(0.3, 8);
        let lag = std::f64::consts::TAU * 20.0 / 128.0;
        let rot = Complex32::new(lag.cos() as f32, lag.sin() as f32);
        for z in &mut v[4..] {
            *z *= rot;
        }
        compensate_tdm(&mut v, 2, 4, 20, 64);
        let want = steering(0.3, 8);
        for (a, b) in v.iter().zip(&want) {
            assert!((a - b).norm() < 1e-5);
        }
    }
}
