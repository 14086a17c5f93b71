//! FMCW chirp / frame parameters of a TI-style TDM-MIMO radar and the quantities derived from them.

use serde::{Deserialize, Serialize};

use crate::error::RadarError;

/// Speed of light in vacuum, m/s.
pub const SPEED_OF_LIGHT_MPS: f64 = 299_792_458.0;

/// Raw chirp configuration as a TI mmWave profile states it (the inputs of [`RadarParams::from_chirp`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ChirpConfig {
    /// Chirp start frequency, Hz.
    pub start_freq_hz: f64,
    /// Frequency slope, Hz/s (TI profiles state MHz/µs: 1 MHz/µs = 1e12 Hz/s).
    pub slope_hz_per_s: f64,
    /// Complex ADC sample rate, samples/s.
    pub sample_rate_sps: f64,
    /// Complex ADC samples per chirp.
    pub samples_per_chirp: usize,
    /// Chirps per frame for each TX (= Doppler FFT length, TI's "loops").
    pub chirps_per_tx: usize,
    /// Repetition interval of one TX's chirps, s (TDM: `num_tx` × (idle + ramp end time)).
    pub chirp_repetition_s: f64,
}

/// Parameters of the radar: chirp, TDM-MIMO array, frame timing, antenna pattern and link budget.
///
/// Conventions (DESIGN.md §3): x right, y boresight, z up. The `num_tx × num_rx` virtual antennas lie
/// on the x axis at `λ/2` spacing, virtual antenna `m = tx · num_rx + rx` at `x = m · λ/2`; TX `t`
/// transmits its chirp of loop `q` at `q · T_c + t · T_c / num_tx` (TDM), `T_c` = `chirp_repetition_s`.
///
/// Link budget: a scatterer of RCS σ at range R gives, per virtual antenna, a complex IF amplitude
/// `A = A_ref · sqrt(σ / σ_ref) · (R_ref / R)² · G(az, el)` (radar equation, received power ∝ σ/R⁴),
/// where `A_ref` is set so that the reference target (`ref_rcs_m2` at `ref_range_m`, on boresight)
/// has `ref_snr_db` after the range and Doppler FFTs with rectangular windows, i.e.
/// `A_ref² · N_samples · N_chirps / noise_power = 10^(ref_snr_db/10)`. The default, 28 dB for 1 m² at
/// 5 m, puts a person (≈ 0.5–1 m² at 79 GHz) at 9 m about 15–18 dB above the noise, as the paper's
/// detections of people across the 9 m range suggest. `noise_power` is the variance of the complex
/// white thermal noise per ADC sample (arbitrary ADC units).
///
/// Antenna pattern: the two-way power gain is `G² = 10^(−2.4 · ((az/bw_az)² + (el/bw_el)²))`, i.e.
/// −12 dB·(θ/θ_3dB)² one way (the parabolic main-lobe approximation), floored at −40 dB two-way;
/// scatterers behind the radar (y ≤ 0) are not seen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RadarParams {
    /// Chirp start frequency, Hz (the carrier `f_c` of eq. 2).
    pub start_freq_hz: f64,
    /// Frequency slope `α`, Hz/s.
    pub slope_hz_per_s: f64,
    /// Complex ADC sample rate, samples/s.
    pub sample_rate_sps: f64,
    /// Complex ADC samples per chirp (range FFT length).
    pub samples_per_chirp: usize,
    /// Chirps per frame per TX (Doppler FFT length).
    pub chirps_per_tx: usize,
    /// Number of TDM transmitters.
    pub num_tx: usize,
    /// Number of receivers.
    pub num_rx: usize,
    /// Repetition interval of one TX's chirps `T_c`, s.
    pub chirp_repetition_s: f64,
    /// Frames per second.
    pub frame_rate_hz: f64,
    /// Fraction of the unambiguous IF band the IF filter passes (TI: 0.8); sets [`Self::max_range_m`].
    pub if_bandwidth_fraction: f64,
    /// Full one-way 3 dB beamwidth in azimuth, degrees.
    pub beamwidth_az_deg: f64,
    /// Full one-way 3 dB beamwidth in elevation, degrees.
    pub beamwidth_el_deg: f64,
    /// SNR (dB) of the reference target after range + Doppler FFTs (rectangular windows).
    pub ref_snr_db: f64,
    /// Range of the reference target, m.
    pub ref_range_m: f64,
    /// RCS of the reference target, m².
    pub ref_rcs_m2: f64,
    /// Variance of the complex thermal noise per ADC sample.
    pub noise_power: f64,
}

impl Default for RadarParams {
    fn default() -> Self {
        Self::awr1443_paper()
    }
}

impl RadarParams {
    /// The paper's AWR1443 configuration (Table I, DESIGN.md §4): 79 GHz, B = 842 MHz (17.8 cm),
    /// 64 complex samples, 64 chirps per TX, 2 TX × 4 RX, `T_c` = λ/(4·3.84 m/s) = 247 µs, 30 FPS.
    ///
    /// The paper does not give the ADC rate; 2.5 Msps is assumed (as in the OpenRadar capture), which
    /// makes the slope `B·fs/N` = 32.9 MHz/µs and the sampling window 25.6 µs.
    pub fn awr1443_paper() -> Self {
        let start_freq_hz = 79.0e9;
        let bandwidth_hz = SPEED_OF_LIGHT_MPS / (2.0 * 0.178);
        let sample_rate_sps = 2.5e6;
        let samples_per_chirp = 64;
        let wavelength = SPEED_OF_LIGHT_MPS / start_freq_hz;
        let chirp = ChirpConfig {
            start_freq_hz,
            slope_hz_per_s: bandwidth_hz * sample_rate_sps / samples_per_chirp as f64,
            sample_rate_sps,
            samples_per_chirp,
            chirps_per_tx: 64,
            chirp_repetition_s: wavelength / (4.0 * 3.84),
        };
        Self::from_chirp(chirp, 2, 4)
    }

    /// Parameters of the real OpenRadar capture in `shared/data/radar` (DESIGN.md §9): 128 loops × 8
    /// virtual antennas (2 TX × 4 RX) × 128 samples, 2500 ksps, 60.012 MHz/µs. Not stated by the
    /// capture and assumed here, as OpenRadar's `doppler_resolution` defaults: start 77 GHz, idle
    /// 100 µs + ramp end 62 µs per chirp, so `T_c` = 2 × 162 µs.
    pub fn openradar_capture() -> Self {
        let chirp = ChirpConfig {
            start_freq_hz: 77.0e9,
            slope_hz_per_s: 60.012e12,
            sample_rate_sps: 2.5e6,
            samples_per_chirp: 128,
            chirps_per_tx: 128,
            chirp_repetition_s: 2.0 * 162e-6,
        };
        Self::from_chirp(chirp, 2, 4)
    }

    /// Parameters from a raw chirp configuration and the TDM array size. The rest takes defaults:
    /// frame rate 30 FPS, IF band fraction 0.8, beamwidths 100° (azimuth) × 40° (elevation, both
    /// assumed for a patch-array EVM, not datasheet values), link budget 28 dB for 1 m² at 5 m,
    /// noise power 1.
    pub fn from_chirp(chirp: ChirpConfig, num_tx: usize, num_rx: usize) -> Self {
        Self {
            start_freq_hz: chirp.start_freq_hz,
            slope_hz_per_s: chirp.slope_hz_per_s,
            sample_rate_sps: chirp.sample_rate_sps,
            samples_per_chirp: chirp.samples_per_chirp,
            chirps_per_tx: chirp.chirps_per_tx,
            num_tx,
            num_rx,
            chirp_repetition_s: chirp.chirp_repetition_s,
            frame_rate_hz: 30.0,
            if_bandwidth_fraction: 0.8,
            beamwidth_az_deg: 100.0,
            beamwidth_el_deg: 40.0,
            ref_snr_db: 28.0,
            ref_range_m: 5.0,
            ref_rcs_m2: 1.0,
            noise_power: 1.0,
        }
    }

    /// Checks every field for a physically meaningful, supported value.
    pub fn validate(&self) -> Result<(), RadarError> {
        fn pos(name: &'static str, v: f64) -> Result<(), RadarError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(RadarError::InvalidParams {
                    name,
                    value: v.to_string(),
                    expected: "a finite value > 0",
                })
            }
        }
        fn count(name: &'static str, v: usize, max: usize) -> Result<(), RadarError> {
            if (2..=max).contains(&v) {
                Ok(())
            } else {
                Err(RadarError::InvalidParams {
                    name,
                    value: v.to_string(),
                    expected: "a count in 2..=4096",
                })
            }
        }
        pos("start_freq_hz", self.start_freq_hz)?;
        pos("slope_hz_per_s", self.slope_hz_per_s)?;
        pos("sample_rate_sps", self.sample_rate_sps)?;
        pos("chirp_repetition_s", self.chirp_repetition_s)?;
        pos("frame_rate_hz", self.frame_rate_hz)?;
        pos("beamwidth_az_deg", self.beamwidth_az_deg)?;
        pos("beamwidth_el_deg", self.beamwidth_el_deg)?;
        pos("ref_range_m", self.ref_range_m)?;
        pos("ref_rcs_m2", self.ref_rcs_m2)?;
        count("samples_per_chirp", self.samples_per_chirp, 4096)?;
        count("chirps_per_tx", self.chirps_per_tx, 4096)?;
        if !(1..=4).contains(&self.num_tx) || !(1..=16).contains(&self.num_rx) {
            return Err(RadarError::InvalidParams {
                name: "num_tx/num_rx",
                value: format!("{}/{}", self.num_tx, self.num_rx),
                expected: "1..=4 transmitters and 1..=16 receivers",
            });
        }
        if !(self.if_bandwidth_fraction > 0.0 && self.if_bandwidth_fraction <= 1.0) {
            return Err(RadarError::InvalidParams {
                name: "if_bandwidth_fraction",
                value: self.if_bandwidth_fraction.to_string(),
                expected: "a fraction in (0, 1]",
            });
        }
        if !(self.ref_snr_db.is_finite() && self.noise_power.is_finite() && self.noise_power >= 0.0)
        {
            return Err(RadarError::InvalidParams {
                name: "ref_snr_db/noise_power",
                value: format!("{}/{}", self.ref_snr_db, self.noise_power),
                expected: "a finite SNR and a finite noise power >= 0",
            });
        }
        if self.sampling_time_s() >= self.chirp_repetition_s / self.num_tx as f64 {
            return Err(RadarError::InvalidParams {
                name: "chirp_repetition_s",
                value: self.chirp_repetition_s.to_string(),
                expected: "room for num_tx chirps of samples_per_chirp / sample_rate each",
            });
        }
        Ok(())
    }

    /// Carrier wavelength `λ = c / f_c`, m.
    pub fn wavelength_m(&self) -> f64 {
        SPEED_OF_LIGHT_MPS / self.start_freq_hz
    }

    /// Duration of the ADC sampling window of one chirp, s.
    pub fn sampling_time_s(&self) -> f64 {
        self.samples_per_chirp as f64 / self.sample_rate_sps
    }

    /// Bandwidth swept during the sampling window `B = α · N / fs`, Hz.
    pub fn bandwidth_hz(&self) -> f64 {
        self.slope_hz_per_s * self.sampling_time_s()
    }

    /// Range resolution = size of one range bin `c / (2B)`, m.
    pub fn range_resolution_m(&self) -> f64 {
        SPEED_OF_LIGHT_MPS / (2.0 * self.bandwidth_hz())
    }

    /// Range of the complex IF band edge `fs · c / (2α)` = `N · d_res`, m (beat frequencies alias above).
    pub fn unambiguous_range_m(&self) -> f64 {
        self.sample_rate_sps * SPEED_OF_LIGHT_MPS / (2.0 * self.slope_hz_per_s)
    }

    /// Maximum range the IF filter passes, `if_bandwidth_fraction ×` [`Self::unambiguous_range_m`], m.
    pub fn max_range_m(&self) -> f64 {
        self.if_bandwidth_fraction * self.unambiguous_range_m()
    }

    /// Velocity resolution = size of one Doppler bin `λ / (2 · N_chirps · T_c)`, m/s.
    pub fn velocity_resolution_mps(&self) -> f64 {
        self.wavelength_m() / (2.0 * self.chirps_per_tx as f64 * self.chirp_repetition_s)
    }

    /// Maximum unambiguous radial speed `λ / (4 T_c)`, m/s.
    pub fn max_velocity_mps(&self) -> f64 {
        self.wavelength_m() / (4.0 * self.chirp_repetition_s)
    }

    /// Number of virtual antennas `num_tx · num_rx`.
    pub fn virtual_antennas(&self) -> usize {
        self.num_tx * self.num_rx
    }

    /// Angle resolution at boresight of the λ/2 virtual array, `2 / N_virtual` rad (≈ 14.3° for 8).
    pub fn angle_resolution_rad(&self) -> f64 {
        2.0 / self.virtual_antennas() as f64
    }

    /// Beat frequency of a target at `range_m`, `α · 2R / c`, Hz.
    pub fn beat_frequency_hz(&self, range_m: f64) -> f64 {
        self.slope_hz_per_s * 2.0 * range_m / SPEED_OF_LIGHT_MPS
    }

    /// Time spanned by one frame's chirps `N_chirps · T_c`, s.
    pub fn frame_active_time_s(&self) -> f64 {
        self.chirps_per_tx as f64 * self.chirp_repetition_s
    }

    /// Frame period `1 / frame_rate`, µs (rounded).
    pub fn frame_period_us(&self) -> i64 {
        (1e6 / self.frame_rate_hz).round() as i64
    }

    /// Complex IF amplitude of a target of `rcs_m2` at `range_m` on boresight (see the type's docs).
    pub fn amplitude(&self, range_m: f64, rcs_m2: f64) -> f64 {
        let n = (self.samples_per_chirp * self.chirps_per_tx) as f64;
        let a_ref = (10f64.powf(self.ref_snr_db / 10.0) * self.noise_power.max(1e-30) / n).sqrt();
        a_ref * (rcs_m2.max(0.0) / self.ref_rcs_m2).sqrt() * (self.ref_range_m / range_m).powi(2)
    }

    /// Two-way amplitude gain of the antenna pattern at azimuth `az_rad`, elevation `el_rad`.
    pub fn antenna_gain(&self, az_rad: f64, el_rad: f64) -> f64 {
        let a = az_rad.to_degrees() / self.beamwidth_az_deg;
        let e = el_rad.to_degrees() / self.beamwidth_el_deg;
        // Two-way power -24 dB (θ/θ3dB)², as amplitude: 10^(-1.2 (..)), floored at -40 dB power.
        10f64.powf((-1.2 * (a * a + e * e)).max(-2.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_parameters_match_table_one() {
        let p = RadarParams::awr1443_paper();
        p.validate().unwrap();
        assert!((p.wavelength_m() - 3.795e-3).abs() < 1e-6);
        assert!((p.range_resolution_m() - 0.178).abs() < 1e-9);
        assert!((p.bandwidth_hz() - 842e6).abs() < 1e6);
        assert!((p.max_range_m() - 9.11).abs() < 0.01);
        assert!((p.velocity_resolution_mps() - 0.12).abs() < 1e-4);
        assert!((p.max_velocity_mps() - 3.84).abs() < 1e-9);
        assert!((p.chirp_repetition_s - 247e-6).abs() < 0.2e-6);
        assert_eq!(p.virtual_antennas(), 8);
        // Paper: 15° AoA resolution; 2/N rad for an 8-element λ/2 array.
        assert!((p.angle_resolution_rad().to_degrees() - 15.0).abs() < 1.0);
    }

    #[test]
    fn openradar_capture_parameters() {
        let p = RadarParams::openradar_capture();
        p.validate().unwrap();
        // OpenRadar's range_resolution(128, 2500, 60.012): c / (2 · 60.012 MHz/µs · 51.2 µs) = 4.88 cm.
        assert!((p.range_resolution_m() - 0.04878).abs() < 1e-4);
    }

    #[test]
    fn amplitude_follows_radar_equation() {
        let p = RadarParams::awr1443_paper();
        let a5 = p.amplitude(5.0, 1.0);
        // Received power ∝ σ / R⁴: doubling range costs 12.04 dB, quadrupling RCS gains 6.02 dB.
        assert!((20.0 * (a5 / p.amplitude(10.0, 1.0)).log10() - 12.04).abs() < 0.01);
        assert!((20.0 * (p.amplitude(5.0, 4.0) / a5).log10() - 6.02).abs() < 0.01);
        let snr = a5 * a5 * 4096.0 / p.noise_power;
        assert!((10.0 * snr.log10() - p.ref_snr_db).abs() < 1e-9);
    }

    #[test]
    fn validate_rejects_nonsense() {
        let mut p = RadarParams::awr1443_paper();
        p.samples_per_chirp = 0;
        assert!(p.validate().is_err());
        let mut p = RadarParams::awr1443_paper();
        p.slope_hz_per_s = f64::NAN;
        assert!(p.validate().is_err());
        let mut p = RadarParams::awr1443_paper();
        p.chirp_repetition_s = 10e-6;
        assert!(p.validate().is_err());
    }

    #[test]
    fn serde_round_trip() {
        let p = RadarParams::openradar_capture();
        let s = serde_json::to_string(&p).unwrap();
        let q: RadarParams = serde_json::from_str(&s).unwrap();
        assert_eq!(p, q);
    }
}
