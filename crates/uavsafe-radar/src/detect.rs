//! The on-chip detection chain (DESIGN.md §4): range FFT → Doppler FFT → non-coherent integration →
//! CA-CFAR → peak grouping → angle FFT (TDM-compensated) → rejection of |v| < v_min.
//!
//! The same code runs on synthetic cubes and on real ADC samples. Non-coherent integration is the
//! power sum `Σ_m |X_m|²` over the virtual antennas (see [`crate::cfar::ca_cfar_pfa`] for the
//! resulting design false-alarm rate); the reported SNR is `10 log10(P_CUT / noise estimate)` of
//! the range CFAR on that map.

use num_complex::Complex32;
use serde::{Deserialize, Serialize};
use uavsafe_sensors::Detection;

use crate::angle::{AngleEstimator, compensate_tdm};
use crate::cfar::{Averaging, ca_noise_line, line_fits, threshold_factor};
use crate::cube::AdcCube;
use crate::error::RadarError;
use crate::params::RadarParams;
use crate::spectrum::{RangeDoppler, RangeDopplerProcessor};
use crate::window::Window;

/// Settings of the detection chain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DetectorConfig {
    /// Window before the range FFT.
    pub range_window: Window,
    /// Window before the Doppler FFT.
    pub doppler_window: Window,
    /// Range CFAR guard cells on each side.
    pub guard_range: usize,
    /// Range CFAR training cells on each side.
    pub train_range: usize,
    /// Range CFAR threshold above the noise estimate, dB.
    pub threshold_db: f64,
    /// How the range CFAR combines its two training windows.
    pub range_averaging: Averaging,
    /// Also require a (cyclic) CA-CFAR pass along Doppler, as TI's two-pass CFAR.
    pub doppler_cfar: bool,
    /// Doppler CFAR guard cells on each side.
    pub guard_doppler: usize,
    /// Doppler CFAR training cells on each side.
    pub train_doppler: usize,
    /// Doppler CFAR threshold, dB.
    pub doppler_threshold_db: f64,
    /// How the Doppler CFAR combines its two training windows.
    pub doppler_averaging: Averaging,
    /// Keep only detections that are local maxima of the map in their 3×3 range–Doppler neighbourhood.
    pub peak_grouping: bool,
    /// Reject detections with |v| < v_min, m/s (paper: 0.36 m/s = 3 Doppler bins).
    pub v_min_mps: f64,
    /// First range bin searched (bin 0 holds the TX→RX leakage on a real radar).
    pub min_range_bin: usize,
    /// Angle FFT length (the virtual antennas are zero-padded to it).
    pub angle_fft_size: usize,
    /// At most this many detections per frame (the strongest are kept; TI: 100).
    pub max_detections: usize,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self::paper()
    }
}

impl DetectorConfig {
    /// The defaults: Hann windows; range CASO-CFAR (as TI's demo) with 2 guard + 8 training cells
    /// per side and a 10 dB threshold (design Pfa ≈ 1.6·10⁻¹⁵ per cell for 8 integrated antennas
    /// on white noise, by numerical integration; plain CA would give 2·10⁻¹⁹: margin for the
    /// window's correlation of neighbouring cells and for sidelobes); Doppler pass (CA, 2 guard +
    /// 4 training cells, cyclic, 10 dB) off; peak grouping on; v_min = 0.36 m/s; range bins from 1; 64-point angle FFT.
    pub fn paper() -> Self {
        Self {
            range_window: Window::Hann,
            doppler_window: Window::Hann,
            guard_range: 2,
            train_range: 8,
            threshold_db: 10.0,
            range_averaging: Averaging::Caso,
            doppler_cfar: false,
            guard_doppler: 2,
            train_doppler: 4,
            doppler_threshold_db: 10.0,
            doppler_averaging: Averaging::Ca,
            peak_grouping: true,
            v_min_mps: 0.36,
            min_range_bin: 1,
            angle_fft_size: 64,
            max_detections: 100,
        }
    }

    /// Checks the settings against the radar's cube shape.
    pub fn validate(&self, params: &RadarParams) -> Result<(), RadarError> {
        let bad = |name: &'static str, value: String, expected: &'static str| {
            Err(RadarError::InvalidConfig {
                name,
                value,
                expected,
            })
        };
        if self.train_range == 0
            || !line_fits(
                params.samples_per_chirp,
                self.guard_range,
                self.train_range,
                false,
            )
        {
            return bad(
                "guard_range/train_range",
                format!("{}/{}", self.guard_range, self.train_range),
                "train >= 1 and 2·guard + 3·train <= samples per chirp",
            );
        }
        if self.doppler_cfar
            && (self.train_doppler == 0
                || !line_fits(
                    params.chirps_per_tx,
                    self.guard_doppler,
                    self.train_doppler,
                    true,
                ))
        {
            return bad(
                "guard_doppler/train_doppler",
                format!("{}/{}", self.guard_doppler, self.train_doppler),
                "train >= 1 and 2·guard + 2·train < chirps per TX",
            );
        }
        if !self.threshold_db.is_finite() || !self.doppler_threshold_db.is_finite() {
            return bad(
                "threshold_db",
                self.threshold_db.to_string(),
                "a finite threshold in dB",
            );
        }
        if !(self.v_min_mps.is_finite() && self.v_min_mps >= 0.0) {
            return bad(
                "v_min_mps",
                self.v_min_mps.to_string(),
                "a finite speed >= 0",
            );
        }
        if self.angle_fft_size < params.virtual_antennas() || self.angle_fft_size > 4096 {
            return bad(
                "angle_fft_size",
                self.angle_fft_size.to_string(),
                "at least the number of virtual antennas, at most 4096",
            );
        }
        Ok(())
    }
}

/// A cell that passed the CFAR stage(s), before peak grouping and the Doppler threshold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CfarHit {
    /// Range bin.
    pub range_bin: usize,
    /// Doppler column in the shifted map (signed bin = column − chirps/2).
    pub doppler_column: usize,
    /// Integrated power of the cell.
    pub power: f32,
    /// Range CFAR noise estimate of the cell.
    pub noise: f32,
}

/// The detection chain with its FFT plans and buffers, for repeated frames of one radar.
pub struct Detector {
    params: RadarParams,
    cfg: DetectorConfig,
    rdp: RangeDopplerProcessor,
    angle: AngleEstimator,
    rd: RangeDoppler,
    power: Vec<f32>,
    line: Vec<f32>,
    noise_line: Vec<f32>,
    range_noise: Vec<f32>,
    antennas: Vec<Complex32>,
}

impl Detector {
    /// A detector for `params`, checking both.
    pub fn new(params: &RadarParams, cfg: &DetectorConfig) -> Result<Self, RadarError> {
        params.validate()?;
        cfg.validate(params)?;
        Ok(Self {
            params: params.clone(),
            cfg: cfg.clone(),
            rdp: RangeDopplerProcessor::new(
                params.chirps_per_tx,
                params.samples_per_chirp,
                cfg.range_window,
                cfg.doppler_window,
            ),
            angle: AngleEstimator::new(cfg.angle_fft_size),
            rd: RangeDoppler {
                range_bins: 0,
                doppler_bins: 0,
                antennas: 0,
                spectrum: Vec::new(),
            },
            power: Vec::new(),
            line: Vec::new(),
            noise_line: Vec::new(),
            range_noise: Vec::new(),
            antennas: Vec::new(),
        })
    }

    /// Range bins searched for detections: `min_range_bin` up to the last bin within
    /// [`RadarParams::max_range_m`].
    pub fn searched_range_bins(&self) -> std::ops::Range<usize> {
        let last = (self.params.max_range_m() / self.params.range_resolution_m()).floor() as usize;
        let end = (last + 1).min(self.params.samples_per_chirp);
        self.cfg.min_range_bin.min(end)..end
    }

    /// The complex spectrum of the last processed frame.
    pub fn range_doppler(&self) -> &RangeDoppler {
        &self.rd
    }

    /// The integrated power map `Σ_m |X_m|²` of the last processed frame, `[range][doppler_column]`.
    pub fn power_map(&self) -> &[f32] {
        &self.power
    }

    /// Runs the FFTs and the CFAR stage(s) on `cube`; the cells that pass, in range-major order.
    pub fn cfar_hits(&mut self, cube: &AdcCube) -> Result<Vec<CfarHit>, RadarError> {
        cube.check_against(&self.params)?;
        self.rdp.process_into(cube, &mut self.rd)?;
        self.power = self.rd.power();
        let (nr, nd) = (self.rd.range_bins, self.rd.doppler_bins);
        self.range_noise.resize(nr * nd, 0.0);
        self.line.resize(nr, 0.0);
        self.noise_line.resize(nr, 0.0);
        for d in 0..nd {
            for r in 0..nr {
                self.line[r] = self.power[r * nd + d];
            }
            ca_noise_line(
                &self.line,
                self.cfg.guard_range,
                self.cfg.train_range,
                false,
                self.cfg.range_averaging,
                &mut self.noise_line,
            );
            for r in 0..nr {
                self.range_noise[r * nd + d] = self.noise_line[r];
            }
        }
        let alpha = threshold_factor(self.cfg.threshold_db) as f32;
        let mut hits = Vec::new();
        for r in self.searched_range_bins() {
            for d in 0..nd {
                let (p, n) = (self.power[r * nd + d], self.range_noise[r * nd + d]);
                if p > alpha * n {
                    hits.push(CfarHit {
                        range_bin: r,
                        doppler_column: d,
                        power: p,
                        noise: n,
                    });
                }
            }
        }
        if self.cfg.doppler_cfar && !hits.is_empty() {
            let alpha_d = threshold_factor(self.cfg.doppler_threshold_db) as f32;
            let mut dnoise = vec![0f32; nd];
            let mut row_done = usize::MAX;
            hits.retain(|h| {
                if row_done != h.range_bin {
                    let row = &self.power[h.range_bin * nd..(h.range_bin + 1) * nd];
                    ca_noise_line(
                        row,
                        self.cfg.guard_doppler,
                        self.cfg.train_doppler,
                        true,
                        self.cfg.doppler_averaging,
                        &mut dnoise,
                    );
                    row_done = h.range_bin;
                }
                h.power > alpha_d * dnoise[h.doppler_column]
            });
        }
        Ok(hits)
    }

    /// Detections of one frame taken at `t_us`, frame number `frame`, strongest first truncated to
    /// `max_detections`, then ordered by range bin and Doppler.
    pub fn detect(
        &mut self,
        cube: &AdcCube,
        t_us: i64,
        frame: u32,
    ) -> Result<Vec<Detection>, RadarError> {
        let hits = self.cfar_hits(cube)?;
        let (nr, nd) = (self.rd.range_bins, self.rd.doppler_bins);
        let d_res = self.params.range_resolution_m();
        let v_res = self.params.velocity_resolution_mps();
        let min_bin = (self.cfg.v_min_mps / v_res - 1e-6).ceil().max(0.0) as i64;
        let mut kept: Vec<(CfarHit, i64)> = Vec::new();
        for h in hits {
            let k = self.rd.doppler_bin(h.doppler_column);
            if k.abs() < min_bin {
                continue;
            }
            if self.cfg.peak_grouping
                && !is_local_max(&self.power, nr, nd, h.range_bin, h.doppler_column)
            {
                continue;
            }
            kept.push((h, k));
        }
        kept.sort_by(|a, b| (b.0.power / b.0.noise).total_cmp(&(a.0.power / a.0.noise)));
        kept.truncate(self.cfg.max_detections);
        kept.sort_by_key(|(h, _)| (h.range_bin, h.doppler_column));
        let na = self.rd.antennas;
        let mut out = Vec::with_capacity(kept.len());
        for (h, k) in kept {
            self.antennas.clear();
            for m in 0..na {
                self.antennas
                    .push(self.rd.spectrum[self.rd.index(m, h.range_bin, h.doppler_column)]);
            }
            compensate_tdm(
                &mut self.antennas,
                self.params.num_tx,
                self.params.num_rx,
                k,
                nd,
            );
            let az = self.angle.azimuth_rad(&self.antennas);
            out.push(Detection {
                t_us,
                frame,
                range_m: (h.range_bin as f64 * d_res) as f32,
                azimuth_rad: az as f32,
                doppler_mps: (k as f64 * v_res) as f32,
                snr_db: 10.0 * (h.power / h.noise.max(f32::MIN_POSITIVE)).log10(),
            });
        }
        Ok(out)
    }
}

/// Whether cell `(r, d)` is at least as large as its 8 neighbours (Doppler wraps, range does not).
fn is_local_max(power: &[f32], nr: usize, nd: usize, r: usize, d: usize) -> bool {
    let p = power[r * nd + d];
    for dr in [-1i64, 0, 1] {
        let rr = r as i64 + dr;
        if rr < 0 || rr >= nr as i64 {
            continue;
        }
        for dd in [-1i64, 0, 1] {
            if dr == 0 && dd == 0 {
                continue;
            }
            let c = (d as i64 + dd).rem_euclid(nd as i64) as usize;
            if power[rr as usize * nd + c] > p {
                return false;
            }
        }
    }
    true
}

/// Detections of one frame (see [`Detector::detect`]); builds a [`Detector`] each call, so prefer
/// a [`Detector`] for a stream of frames.
///
/// # Panics
/// If `params` or `cfg` are invalid or `cube` does not have the shape `params` describes; use
/// [`try_detect`] to get these as errors.
pub fn detect(
    params: &RadarParams,
    cfg: &DetectorConfig,
    cube: &AdcCube,
    t_us: i64,
    frame: u32,
) -> Vec<Detection> {
    match try_detect(params, cfg, cube, t_us, frame) {
        Ok(d) => d,
        Err(e) => panic!("uavsafe_radar::detect: {e}"),
    }
}

/// As [`detect`], returning invalid parameters or a misshapen cube as an error.
pub fn try_detect(
    params: &RadarParams,
    cfg: &DetectorConfig,
    cube: &AdcCube,
    t_us: i64,
    frame: u32,
) -> Result<Vec<Detection>, RadarError> {
    Detector::new(params, cfg)?.detect(cube, t_us, frame)
}
