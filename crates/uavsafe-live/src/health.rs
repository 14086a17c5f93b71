//! The sensor-health monitor: watches the live sensor streams and, at each RGB frame, says which
//! sensors have failed, why, and which channels of the input tensor T to zero (a zeroed modality
//! is what the model saw for a dropped sensor in training, DESIGN.md §6/§8).
//!
//! Every threshold comes from a sensor or physics fact, not from the test recordings:
//!
//! | check | threshold | why |
//! |---|---|---|
//! | RGB blackout | no pixel above [`HealthConfig::black_dn`] = 2 DN | a lit scene always has a pixel above the read-noise floor (DAVIS346 APS read noise < 1 DN) |
//! | RGB frozen | every byte equal to the previous frame | photon shot noise makes two independent exposures of a working sensor differ |
//! | RGB saturated | ≥ [`HealthConfig::saturated_fraction`] = 90 % of pixels at 255 in every channel | the frame holds no scene information |
//! | DVS silence | no event for [`HealthConfig::dvs_silence_us`] = 20 ms | the DAVIS346's background activity alone is ≥ 0.012 ev/px/s (isolated-event rate of the real capture in `shared/data/dvs`, see `examples/dvs_real_stats.rs`; total rate there ≥ 26 000 ev/s), i.e. ≥ 1 080 ev/s over the array: P(no event in 20 ms) ≤ e^−21.6 ≈ 4·10⁻¹⁰ |
//! | DVS hot pixel | a pixel with ≥ [`HealthConfig::hot_pixel_events`] = 6 events in the 10 ms window and none in its 8 neighbours, at [`HealthConfig::hot_pixel_frames`] = 3 consecutive frames | the real capture's isolated pixels fire at most 3 events per 10 ms (8 of 5 543 isolated pixel-windows); 6 is twice that. A hot pixel is a defect of the pixel and persists, while scene activity at one pixel lasts only as long as an edge stays on it: 3 frames (100 ms) |
//! | DVS flooding | > [`HealthConfig::dvs_max_events`] = 120 000 events in the 10 ms window | the DAVIS346 read-out peaks at 12 Mev/s (datasheet) |
//! | radar missing | no radar frame-start pulse for [`HealthConfig::radar_max_gap_periods`] = 1.5 frame periods | the radar frames at its configured rate (30 Hz, DESIGN §4); 1.5 periods is also the staleness bound of `Recording::radar_frame_at` |
//! | altimeter dropout | no reading for 1.5 periods of [`HealthConfig::altimeter_rate_hz`] = 20 Hz (+ 2 ms jitter) | the TF-Mini reads at ~20 Hz (DESIGN §3) |
//! | altimeter out of range | reading outside [0.3, 12] m | the TF-Mini's measuring range (datasheet) |
//! | altimeter jump | consecutive readings differ by > [`HealthConfig::altimeter_max_step_m`] = 3 m | the drone flies 1–2.5 m above the floor (DESIGN / simulator flight envelope): passing onto or off furniture changes the floor distance by less than the flight height, and vertical motion adds < 0.25 m per reading (5 m/s × 50 ms) |
//! | APS missing | no APS frame for [`HealthConfig::aps_max_gap_periods`] = 1.5 periods of [`HealthConfig::aps_rate_hz`] = 30 Hz | checked at the watchdog's degraded outputs ([`HealthMonitor::on_missing_frame`], [`crate::watchdog`]), one per period while no frame comes |
//! | dead since power-on | a sensor that has sent nothing once its own threshold above (APS 50 ms, DVS 20 ms, radar 50 ms, altimeter 77 ms) plus [`HealthConfig::startup_grace_us`] = 0 has passed since start-up (the clock's first reading) | the format's t = 0 is the first AEDAT packet and the radar's frame 0 is at its start pulse (DESIGN §5, `convert`), so every sensor is due within its own period of t = 0; the grace is for rigs whose sensors start later |
//! | backwards / ahead | see [`crate::watchdog`] | the item is dropped; its modality is zeroed at the output that reports it |
//!
//! Zeroing: an RGB fault zeroes channels 0–2; DVS silence or flooding zeroes 3–4, a hot pixel
//! only its own (coarse) pixel in 3–4 (an event-free pixel is 0 in eq. 8); missing radar frames
//! zero channel 5, and so does an implausible altimeter reading or a height older than
//! [`uavsafe_data::recording::ALTIMETER_MAX_GAP_US`] (the radar columns are drawn at the measured
//! height); a shorter altimeter dropout is reported but the last height is held.
//!
//! Radar frames are noticed by the radar's frame-start pulse on the camera's sync input (AEDAT
//! external triggers): radar detections alone cannot tell an empty frame from a lost one. The
//! missing-frame check arms at the first pulse (see [`HealthMonitor::radar_checked`]); before
//! it, a radar that has sent neither a pulse nor a detection is dead since power-on, where the
//! AEDAT file records the sync input ([`HealthConfig::radar_sync_expected`]). A rig without the
//! sync wire gets no radar check: there no detection is also what an empty scene gives.
//!
//! Gaps are measured only forward (`max(t − last, 0)`): the watchdog drops items stamped
//! backwards or ahead of the clock before they reach the monitor, so `last` is never a future
//! time that would hide a silence.

use serde::Serialize;
use uavsafe_data::recording::ALTIMETER_MAX_GAP_US;
use uavsafe_data::tables::AltitudeSample;
use uavsafe_sensors::{Event, Frame, PixelFormat};

/// A sensor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Modality {
    /// The APS frames (channels 0–2).
    Rgb,
    /// The event camera (channels 3–4).
    Dvs,
    /// The radar (channel 5).
    Radar,
    /// The altimeter (needed for channel 5).
    Altimeter,
    /// The model's output (not a sensor: flagged when the inference step gives non-finite values).
    Model,
}

impl Modality {
    /// The name serde writes (`rgb`, `dvs`, `radar`, `altimeter`).
    pub fn key(self) -> &'static str {
        match self {
            Modality::Rgb => "rgb",
            Modality::Dvs => "dvs",
            Modality::Radar => "radar",
            Modality::Altimeter => "altimeter",
            Modality::Model => "model",
        }
    }
}

/// What is wrong with a sensor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// RGB frame black.
    Blackout,
    /// RGB frame identical to the previous one.
    Frozen,
    /// RGB frame saturated.
    Saturated,
    /// No DVS events.
    Silence,
    /// DVS pixels firing alone at a high rate.
    HotPixels,
    /// More DVS events than the sensor can read out.
    Flooding,
    /// Radar frames missing.
    MissingFrames,
    /// Altimeter readings missing.
    Dropout,
    /// Altimeter reading outside the sensor's range.
    OutOfRange,
    /// Altimeter reading jumped more than physically possible.
    Jump,
    /// Nothing received from the sensor since start-up.
    Dead,
    /// An item stamped before the previous item of its stream (dropped).
    Backwards,
    /// An item stamped too far ahead of the clock (dropped).
    Ahead,
    /// The model returned a non-finite box or presence.
    NonFinite,
}

impl FaultKind {
    /// The name serde writes (`blackout`, `frozen`, ...).
    pub fn key(self) -> &'static str {
        match self {
            FaultKind::Blackout => "blackout",
            FaultKind::Frozen => "frozen",
            FaultKind::Saturated => "saturated",
            FaultKind::Silence => "silence",
            FaultKind::HotPixels => "hot_pixels",
            FaultKind::Flooding => "flooding",
            FaultKind::MissingFrames => "missing_frames",
            FaultKind::Dropout => "dropout",
            FaultKind::OutOfRange => "out_of_range",
            FaultKind::Jump => "jump",
            FaultKind::Dead => "dead",
            FaultKind::Backwards => "backwards",
            FaultKind::Ahead => "ahead",
            FaultKind::NonFinite => "non_finite",
        }
    }
}

/// One flag.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fault {
    /// The sensor.
    pub modality: Modality,
    /// What is wrong.
    pub kind: FaultKind,
    /// Why, with the measured numbers.
    pub reason: String,
}

/// Which modalities of T are zeroed (whole channels), and hot pixels masked in the DVS channels.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Zeroing {
    /// Channels 0–2.
    pub rgb: bool,
    /// Channels 3–4.
    pub dvs: bool,
    /// Channel 5.
    pub radar: bool,
    /// Full-resolution (x, y) of hot pixels zeroed in channels 3–4.
    #[serde(skip)]
    pub hot_pixels: Vec<(u16, u16)>,
}

impl Zeroing {
    /// Zeroes, in a CHW tensor of 6 planes of `height` × `width` built at integer `downscale`,
    /// what this says.
    pub fn apply(&self, tensor: &mut [f32], height: usize, width: usize, downscale: usize) {
        let plane = height * width;
        let s = downscale.max(1);
        for (on, range) in [self.rgb, self.dvs, self.radar]
            .into_iter()
            .zip(uavsafe_data::tensor::MODALITY_CHANNELS)
        {
            if on {
                tensor[range.start * plane..range.end * plane].fill(0.0);
            }
        }
        if !self.dvs {
            for &(x, y) in &self.hot_pixels {
                let (cx, cy) = (x as usize / s, y as usize / s);
                if cx < width && cy < height {
                    tensor[3 * plane + cy * width + cx] = 0.0;
                    tensor[4 * plane + cy * width + cx] = 0.0;
                }
            }
        }
    }

    /// `true` when nothing is zeroed.
    pub fn is_empty(&self) -> bool {
        !self.rgb && !self.dvs && !self.radar && self.hot_pixels.is_empty()
    }
}

/// The monitor's verdict at one RGB frame.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct HealthReport {
    /// Active flags.
    pub faults: Vec<Fault>,
    /// What to zero in T.
    pub zeroing: Zeroing,
}

impl HealthReport {
    /// Adds `fault` and zeroes what a fault of its modality makes unusable: RGB → channels 0–2,
    /// DVS → 3–4, radar or altimeter → 5 (the columns are drawn at the measured height); a
    /// model fault zeroes nothing (it is about the output).
    pub fn push_zeroing(&mut self, fault: Fault) {
        match fault.modality {
            Modality::Rgb => self.zeroing.rgb = true,
            Modality::Dvs => self.zeroing.dvs = true,
            Modality::Radar | Modality::Altimeter => self.zeroing.radar = true,
            Modality::Model => {}
        }
        self.faults.push(fault);
    }

    /// The flagged modalities, sorted, without repeats.
    pub fn degraded(&self) -> Vec<Modality> {
        let mut m: Vec<Modality> = self.faults.iter().map(|f| f.modality).collect();
        m.sort();
        m.dedup();
        m
    }
}

/// Thresholds (see the module documentation for where each comes from).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HealthConfig {
    /// Blackout: no pixel brighter than this, DN.
    pub black_dn: u8,
    /// Saturated: at least this fraction of pixels at 255 in every channel.
    pub saturated_fraction: f64,
    /// DVS silence: no event for this long, µs.
    pub dvs_silence_us: i64,
    /// Hot pixel: at least this many events in the 10 ms window, none in the 8 neighbours ...
    pub hot_pixel_events: u32,
    /// ... at this many consecutive frames.
    pub hot_pixel_frames: u8,
    /// Flooding: more events than this in the 10 ms window.
    pub dvs_max_events: usize,
    /// Radar frame rate, Hz (from `recording.toml`).
    pub radar_rate_hz: f64,
    /// Missing radar frames: no frame-start pulse for this many periods.
    pub radar_max_gap_periods: f64,
    /// Altimeter reading rate, Hz.
    pub altimeter_rate_hz: f64,
    /// Jitter of the altimeter period, µs.
    pub altimeter_jitter_us: i64,
    /// Altimeter measuring range, m.
    pub altimeter_range_m: (f32, f32),
    /// Largest plausible change between consecutive altimeter readings, m.
    pub altimeter_max_step_m: f32,
    /// APS frame rate, Hz: the watchdog's output period (DESIGN §6: 30 FPS).
    pub aps_rate_hz: f64,
    /// Missing APS frames: no frame for this many APS periods (then one output per period).
    pub aps_max_gap_periods: f64,
    /// An item stamped more than this many APS periods ahead of the clock is dropped and flagged.
    pub max_lead_periods: f64,
    /// Start-up grace, µs: a sensor that has sent nothing is flagged dead once its own silence
    /// threshold plus this has passed since the clock's first reading.
    pub startup_grace_us: i64,
    /// Whether the radar's frame-start pulse is wired to the camera's sync input (set from the
    /// AEDAT header by [`crate::Replay::open`]); without it a radar silent since start-up cannot
    /// be told from an empty scene.
    pub radar_sync_expected: bool,
}

impl Default for HealthConfig {
    fn default() -> Self {
        HealthConfig {
            black_dn: 2,
            saturated_fraction: 0.9,
            dvs_silence_us: 20_000,
            hot_pixel_events: 6,
            hot_pixel_frames: 3,
            dvs_max_events: 120_000,
            radar_rate_hz: 30.0,
            radar_max_gap_periods: 1.5,
            altimeter_rate_hz: 20.0,
            altimeter_jitter_us: 2_000,
            altimeter_range_m: (0.3, 12.0),
            altimeter_max_step_m: 3.0,
            aps_rate_hz: 30.0,
            aps_max_gap_periods: 1.5,
            max_lead_periods: 1.5,
            startup_grace_us: 0,
            radar_sync_expected: true,
        }
    }
}

/// The monitor's state across frames. Feed it the clock and every sensor item in time order
/// (`on_tick`, `on_events`, `on_radar_sync`, `on_detection`, `on_altitude`; the replay passes only
/// what the [`crate::watchdog`] accepted), then call [`HealthMonitor::on_frame`] at each RGB
/// frame and [`HealthMonitor::on_missing_frame`] at each deadline that passed without one.
#[derive(Debug, Clone)]
pub struct HealthMonitor {
    cfg: HealthConfig,
    width: usize,
    height: usize,
    prev_pixels: Option<Vec<u8>>,
    last_event_us: Option<i64>,
    start_us: Option<i64>,
    last_sync_us: Option<i64>,
    last_detection_us: Option<i64>,
    last_frame_us: Option<i64>,
    last_alt: Option<AltitudeSample>,
    /// The last plausible altimeter reading.
    last_good_alt: Option<AltitudeSample>,
    alt_bad: Option<Fault>,
    counts: Vec<u16>,
    touched: Vec<u32>,
    /// Per pixel: consecutive frames it has been an isolated burst (non-zero only for `streaks`).
    streak: Vec<u8>,
    streaks: Vec<u32>,
}

/// The `C`-byte pixels of `px` with every byte at 255, counted with the pixel size a constant (a
/// loop the compiler can unroll and vectorise).
fn saturated_pixels<const C: usize>(px: &[u8]) -> usize {
    px.chunks_exact(C)
        .map(|p| (p.iter().fold(255u8, |a, &v| a & v) == 255) as usize)
        .sum()
}

impl HealthMonitor {
    /// A monitor for a `width` × `height` camera.
    pub fn new(cfg: HealthConfig, width: usize, height: usize) -> Self {
        HealthMonitor {
            cfg,
            width,
            height,
            prev_pixels: None,
            last_event_us: None,
            start_us: None,
            last_sync_us: None,
            last_detection_us: None,
            last_frame_us: None,
            last_alt: None,
            last_good_alt: None,
            alt_bad: None,
            counts: vec![0; width * height],
            touched: Vec::new(),
            streak: vec![0; width * height],
            streaks: Vec::new(),
        }
    }

    /// The thresholds.
    pub fn config(&self) -> &HealthConfig {
        &self.cfg
    }

    /// Whether the radar check is armed (a frame-start pulse has been seen).
    pub fn radar_checked(&self) -> bool {
        self.last_sync_us.is_some()
    }

    fn started(&mut self, t_us: i64) {
        if self.start_us.is_none() {
            self.start_us = Some(t_us);
        }
    }

    /// The clock read `t_us` (the first reading is start-up, from which a sensor that never
    /// sends anything is timed).
    pub fn on_tick(&mut self, t_us: i64) {
        self.started(t_us);
    }

    /// A radar detection arrived: the radar is alive even where its frame-start pulse is not
    /// wired (missing frames are still only noticed from the pulse).
    pub fn on_detection(&mut self, t_us: i64) {
        self.started(t_us);
        self.last_detection_us = Some(self.last_detection_us.map_or(t_us, |t| t.max(t_us)));
    }

    /// `t − since`, never negative: a gap is only measured when time moved forward (an item
    /// stamped slightly after the output time is inside the watchdog's lead, not a gap).
    fn gap(t: i64, since: i64) -> i64 {
        t.saturating_sub(since).max(0)
    }

    /// A never-heard sensor is dead once `threshold` plus the start-up grace has passed since
    /// start-up.
    fn dead(&self, t: i64, threshold_us: i64, what: &str) -> Option<String> {
        let up = Self::gap(t, self.start_us.unwrap_or(t));
        (up > threshold_us.saturating_add(self.cfg.startup_grace_us)).then(|| {
            format!(
                "no {what} since start-up {:.1} ms ago (due within {:.1} ms)",
                up as f64 * 1e-3,
                (threshold_us + self.cfg.startup_grace_us) as f64 * 1e-3
            )
        })
    }

    /// DVS events arrived (in time order).
    pub fn on_events(&mut self, events: &[Event]) {
        if let Some(latest) = events.iter().map(|e| e.t_us).max() {
            self.started(events[0].t_us);
            self.last_event_us = Some(self.last_event_us.map_or(latest, |t| t.max(latest)));
        }
    }

    /// A radar frame-start pulse arrived.
    pub fn on_radar_sync(&mut self, t_us: i64) {
        self.started(t_us);
        self.last_sync_us = Some(t_us);
    }

    /// An altimeter reading arrived: checked against the range and the previous plausible reading.
    pub fn on_altitude(&mut self, s: AltitudeSample) {
        self.started(s.t_us);
        let (lo, hi) = self.cfg.altimeter_range_m;
        self.alt_bad = if !(lo..=hi).contains(&s.height_m) {
            Some(Fault {
                modality: Modality::Altimeter,
                kind: FaultKind::OutOfRange,
                reason: format!(
                    "reading {:.2} m at t_us = {} outside the sensor's range {lo}–{hi} m",
                    s.height_m, s.t_us
                ),
            })
        } else {
            match self.last_good_alt {
                Some(p) if (s.height_m - p.height_m).abs() > self.cfg.altimeter_max_step_m => {
                    Some(Fault {
                        modality: Modality::Altimeter,
                        kind: FaultKind::Jump,
                        reason: format!(
                            "reading {:.2} m at t_us = {} is {:.2} m from the last plausible one \
                             ({:.2} m, {:.0} ms before): more than {} m",
                            s.height_m,
                            s.t_us,
                            (s.height_m - p.height_m).abs(),
                            p.height_m,
                            (s.t_us - p.t_us) as f64 * 1e-3,
                            self.cfg.altimeter_max_step_m
                        ),
                    })
                }
                _ => None,
            }
        };
        if self.alt_bad.is_none() {
            self.last_good_alt = Some(s);
        }
        self.last_alt = Some(s);
    }

    /// Assesses the sensors at the RGB frame `frame`, with `window` the DVS events the tensor
    /// uses (those in `[t − 10 ms, t)` count; others are ignored).
    pub fn on_frame(&mut self, frame: &Frame, window: &[Event]) -> HealthReport {
        let t = frame.t_us;
        self.started(t);
        let mut r = HealthReport::default();
        self.check_rgb(frame, &mut r);
        self.last_frame_us = Some(t);
        self.check_dvs(t, window, &mut r);
        self.check_radar(t, &mut r);
        self.check_altimeter(t, &mut r);
        r
    }

    /// Assesses the sensors at `t_us`, a deadline at which no APS frame arrived (the watchdog's
    /// degraded output): RGB is flagged missing (dead if no frame ever came) and zeroed, the
    /// other sensors are checked as at a frame.
    pub fn on_missing_frame(&mut self, t_us: i64, window: &[Event]) -> HealthReport {
        self.started(t_us);
        let mut r = HealthReport::default();
        let period = 1e6 / self.cfg.aps_rate_hz;
        let threshold = (self.cfg.aps_max_gap_periods * period).round() as i64;
        let fault = match self.last_frame_us {
            Some(last) => Fault {
                modality: Modality::Rgb,
                kind: FaultKind::MissingFrames,
                reason: format!(
                    "no APS frame for {:.1} ms (frames every {:.1} ms)",
                    Self::gap(t_us, last) as f64 * 1e-3,
                    period * 1e-3
                ),
            },
            None => Fault {
                modality: Modality::Rgb,
                kind: FaultKind::Dead,
                reason: self
                    .dead(t_us, threshold, "APS frame")
                    .unwrap_or_else(|| "no APS frame since start-up".to_string()),
            },
        };
        r.push_zeroing(fault);
        self.check_dvs(t_us, window, &mut r);
        self.check_radar(t_us, &mut r);
        self.check_altimeter(t_us, &mut r);
        r
    }

    fn check_rgb(&mut self, frame: &Frame, r: &mut HealthReport) {
        let px = &frame.pixels;
        let max = px.iter().copied().max().unwrap_or(0);
        let c = frame.format.channels().max(1);
        let n = px.len() / c;
        // Only a frame with a byte at 255 can have a saturated pixel.
        let saturated = match frame.format {
            _ if max < 255 => 0,
            PixelFormat::Gray => saturated_pixels::<1>(px),
            PixelFormat::Bgr => saturated_pixels::<3>(px),
            PixelFormat::Bgra => saturated_pixels::<4>(px),
        };
        let mut fault = |kind, reason: String| {
            r.faults.push(Fault {
                modality: Modality::Rgb,
                kind,
                reason,
            });
            r.zeroing.rgb = true;
        };
        if max <= self.cfg.black_dn {
            fault(
                FaultKind::Blackout,
                format!(
                    "brightest pixel {max} DN <= {} DN: no light reaches the sensor",
                    self.cfg.black_dn
                ),
            );
        } else if n > 0 && saturated as f64 >= self.cfg.saturated_fraction * n as f64 {
            fault(
                FaultKind::Saturated,
                format!(
                    "{:.1} % of pixels at 255 (threshold {:.0} %)",
                    100.0 * saturated as f64 / n as f64,
                    100.0 * self.cfg.saturated_fraction
                ),
            );
        } else if self.prev_pixels.as_deref() == Some(&px[..]) {
            fault(
                FaultKind::Frozen,
                "frame identical to the previous one byte for byte (a live sensor's shot noise \
                 always changes some pixel)"
                    .to_string(),
            );
        }
        match &mut self.prev_pixels {
            Some(p) if p.len() == px.len() => p.copy_from_slice(px),
            p => *p = Some(px.clone()),
        }
    }

    fn check_dvs(&mut self, t: i64, window: &[Event], r: &mut HealthReport) {
        let t0 = t - uavsafe_data::dvs::DVS_WINDOW_US;
        if self.last_event_us.is_none()
            && let Some(reason) = self.dead(t, self.cfg.dvs_silence_us, "DVS event")
        {
            r.push_zeroing(Fault {
                modality: Modality::Dvs,
                kind: FaultKind::Dead,
                reason,
            });
            self.reset_streaks();
            return;
        }
        let since = Self::gap(t, self.last_event_us.unwrap_or(t));
        if since > self.cfg.dvs_silence_us {
            r.faults.push(Fault {
                modality: Modality::Dvs,
                kind: FaultKind::Silence,
                reason: format!(
                    "no event for {:.1} ms (a working sensor's background activity gives one \
                     within {:.0} ms)",
                    since as f64 * 1e-3,
                    self.cfg.dvs_silence_us as f64 * 1e-3
                ),
            });
            r.zeroing.dvs = true;
            self.reset_streaks();
            return;
        }
        let (w, h) = (self.width, self.height);
        let mut used = 0usize;
        for e in window {
            if e.t_us < t0 || e.t_us >= t || e.x as usize >= w || e.y as usize >= h {
                continue;
            }
            used += 1;
            let i = e.y as usize * w + e.x as usize;
            if self.counts[i] == 0 {
                self.touched.push(i as u32);
            }
            self.counts[i] = self.counts[i].saturating_add(1);
        }
        if used > self.cfg.dvs_max_events {
            r.faults.push(Fault {
                modality: Modality::Dvs,
                kind: FaultKind::Flooding,
                reason: format!(
                    "{used} events in 10 ms: more than the sensor can read out ({} per 10 ms)",
                    self.cfg.dvs_max_events
                ),
            });
            r.zeroing.dvs = true;
            self.reset_streaks();
        } else {
            let k = self.cfg.hot_pixel_events.min(u16::MAX as u32) as u16;
            let mut hot = Vec::new();
            let mut bursts = Vec::new();
            for &i in &self.touched {
                let i = i as usize;
                if self.counts[i] < k {
                    continue;
                }
                let (x, y) = ((i % w) as i64, (i / w) as i64);
                let mut neighbours = 0u32;
                for dy in -1..=1i64 {
                    for dx in -1..=1i64 {
                        let (xx, yy) = (x + dx, y + dy);
                        if (dx, dy) != (0, 0)
                            && xx >= 0
                            && yy >= 0
                            && (xx as usize) < w
                            && (yy as usize) < h
                        {
                            neighbours += self.counts[yy as usize * w + xx as usize] as u32;
                        }
                    }
                }
                if neighbours == 0 {
                    // `streak` still holds the previous frame's values here.
                    let st = self.streak[i].saturating_add(1);
                    bursts.push((i as u32, st));
                    if st >= self.cfg.hot_pixel_frames {
                        hot.push((x as u16, y as u16, self.counts[i]));
                    }
                }
            }
            self.reset_streaks();
            for &(i, st) in &bursts {
                self.streak[i as usize] = st;
                self.streaks.push(i);
            }
            if !hot.is_empty() {
                hot.sort_unstable();
                let (x, y, c) = hot[0];
                r.faults.push(Fault {
                    modality: Modality::Dvs,
                    kind: FaultKind::HotPixels,
                    reason: format!(
                        "{} pixel(s) fire alone at >= {k} events per 10 ms for {} frames (e.g. \
                         ({x}, {y}): {c}); masked",
                        hot.len(),
                        self.cfg.hot_pixel_frames
                    ),
                });
                r.zeroing.hot_pixels = hot.iter().map(|&(x, y, _)| (x, y)).collect();
            }
        }
        for &i in &self.touched {
            self.counts[i as usize] = 0;
        }
        self.touched.clear();
    }

    fn reset_streaks(&mut self) {
        for &i in &self.streaks {
            self.streak[i as usize] = 0;
        }
        self.streaks.clear();
    }

    fn check_radar(&mut self, t: i64, r: &mut HealthReport) {
        let max_gap = self.cfg.radar_max_gap_periods * 1e6 / self.cfg.radar_rate_hz;
        let Some(last) = self.last_sync_us else {
            // Dead from power-on: neither a pulse nor a detection. Only where the pulse is wired:
            // without it, no detection is also what an empty scene gives.
            if self.cfg.radar_sync_expected
                && self.last_detection_us.is_none()
                && let Some(reason) = self.dead(
                    t,
                    max_gap.round() as i64,
                    "radar frame-start pulse or detection",
                )
            {
                r.push_zeroing(Fault {
                    modality: Modality::Radar,
                    kind: FaultKind::Dead,
                    reason,
                });
            }
            return;
        };
        let gap = Self::gap(t, last) as f64;
        if gap > max_gap {
            r.faults.push(Fault {
                modality: Modality::Radar,
                kind: FaultKind::MissingFrames,
                reason: format!(
                    "no radar frame for {:.1} ms (frames every {:.1} ms)",
                    gap * 1e-3,
                    1e3 / self.cfg.radar_rate_hz
                ),
            });
            r.zeroing.radar = true;
        }
    }

    fn check_altimeter(&mut self, t: i64, r: &mut HealthReport) {
        if let Some(f) = &self.alt_bad {
            r.faults.push(f.clone());
            r.zeroing.radar = true;
            return;
        }
        let max_gap = (1.5e6 / self.cfg.altimeter_rate_hz) as i64 + self.cfg.altimeter_jitter_us;
        let Some(last) = self.last_alt.map(|s| s.t_us) else {
            if let Some(reason) = self.dead(t, max_gap, "altimeter reading") {
                r.push_zeroing(Fault {
                    modality: Modality::Altimeter,
                    kind: FaultKind::Dead,
                    reason,
                });
            }
            return;
        };
        let gap = Self::gap(t, last);
        if gap > max_gap {
            r.faults.push(Fault {
                modality: Modality::Altimeter,
                kind: FaultKind::Dropout,
                reason: format!(
                    "no reading for {:.1} ms (readings every {:.0} ms)",
                    gap as f64 * 1e-3,
                    1e3 / self.cfg.altimeter_rate_hz
                ),
            });
            if gap > ALTIMETER_MAX_GAP_US {
                r.zeroing.radar = true;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use uavsafe_sensors::PixelFormat;

    fn frame(t_us: i64, f: impl Fn(usize) -> u8) -> Frame {
        Frame {
            t_us,
            exposure_begin_us: t_us,
            exposure_end_us: t_us + 10_000,
            width: 8,
            height: 4,
            format: PixelFormat::Bgr,
            pixels: (0..8 * 4 * 3).map(f).collect(),
        }
    }

    fn ev(t_us: i64, x: u16, y: u16) -> Event {
        Event {
            t_us,
            x,
            y,
            on: true,
        }
    }

    fn kinds(r: &HealthReport) -> Vec<FaultKind> {
        r.faults.iter().map(|f| f.kind).collect()
    }

    #[test]
    fn rgb_blackout_saturation_and_frozen_frames_are_told_apart() {
        let mut m = HealthMonitor::new(HealthConfig::default(), 8, 4);
        let noisy = |k: usize| (k * 37 % 200) as u8;
        m.on_events(&[ev(0, 1, 1)]);
        assert!(m.on_frame(&frame(5_000, noisy), &[]).faults.is_empty());
        let r = m.on_frame(&frame(15_000, noisy), &[]);
        assert_eq!(kinds(&r), [FaultKind::Frozen]);
        assert!(r.zeroing.rgb && !r.zeroing.dvs);
        let r = m.on_frame(&frame(20_000, |k| (k % 3) as u8), &[]);
        assert_eq!(kinds(&r), [FaultKind::Blackout]);
        m.on_events(&[ev(20_500, 1, 1)]);
        let r = m.on_frame(&frame(21_000, |k| if k < 90 { 255 } else { 7 }), &[]);
        assert_eq!(kinds(&r), [FaultKind::Saturated]);
        // 30 of 32 pixels saturated (93.8 %) is flagged, 28 of 32 (87.5 %) is not.
        let r = m.on_frame(&frame(22_000, |k| if k < 84 { 255 } else { 7 }), &[]);
        assert!(r.faults.is_empty(), "{r:?}");
        // Two of each pixel's three bytes at 255 is no saturated pixel.
        let r = m.on_frame(&frame(23_000, |k| if k % 3 == 1 { 7 } else { 255 }), &[]);
        assert!(r.faults.is_empty(), "{r:?}");
    }

    #[test]
    fn dvs_silence_hot_pixel_and_zeroing() {
        // No radar in this test (else it is dead from start-up after 50 ms).
        let cfg = HealthConfig {
            radar_sync_expected: false,
            ..HealthConfig::default()
        };
        let mut m = HealthMonitor::new(cfg, 8, 4);
        let lit = |k: usize| (k * 13 % 250) as u8;
        m.on_events(&[ev(100, 0, 0)]);
        assert!(m.on_frame(&frame(20_000, lit), &[]).faults.is_empty());
        let r = m.on_frame(&frame(20_101, |k| lit(k + 1)), &[]);
        assert_eq!(kinds(&r), [FaultKind::Silence]);
        assert!(r.zeroing.dvs);
        // Six events of pixel (5, 2) in each frame's window, none around it: a hot pixel from the
        // third such frame on; six events of (1, 1) with a neighbour active: never.
        let burst = |t0: i64| {
            let mut w: Vec<Event> = (0..6).map(|k| ev(t0 + k * 1000, 5, 2)).collect();
            w.extend((0..6).map(|k| ev(t0 + k * 1000, 1, 1)));
            w.push(ev(t0 + 1500, 2, 1));
            w.push(ev(t0 - 20_000, 7, 3)); // outside the window
            w
        };
        let mut last = HealthReport::default();
        for (n, t) in [30_000i64, 40_000, 50_000].into_iter().enumerate() {
            let window = burst(t - 9_000);
            m.on_events(&window);
            last = m.on_frame(&frame(t, |k| lit(k + 2 + n)), &window);
            if n < 2 {
                assert!(last.faults.is_empty(), "frame {n}: {last:?}");
            }
        }
        assert_eq!(kinds(&last), [FaultKind::HotPixels]);
        assert_eq!(last.zeroing.hot_pixels, vec![(5, 2)]);
        let mut t = vec![1.0f32; 6 * 32];
        last.zeroing.apply(&mut t, 4, 8, 1);
        assert_eq!(t.iter().filter(|v| **v == 0.0).count(), 2);
        assert_eq!((t[3 * 32 + 2 * 8 + 5], t[4 * 32 + 2 * 8 + 5]), (0.0, 0.0));
        // Five events are below the threshold: the streak ends, the flag with it.
        let window: Vec<Event> = (0..5).map(|k| ev(51_000 + k * 1000, 5, 2)).collect();
        m.on_events(&window);
        assert!(
            m.on_frame(&frame(60_000, |k| lit(k + 9)), &window)
                .faults
                .is_empty()
        );
    }

    #[test]
    fn radar_gap_and_altimeter_dropout_range_and_jump() {
        let cfg = HealthConfig::default();
        let mut m = HealthMonitor::new(cfg, 8, 4);
        let lit = |s: usize| move |k: usize| ((k + s) * 13 % 250) as u8;
        m.on_events(&[ev(0, 0, 0)]);
        m.on_radar_sync(0);
        m.on_altitude(AltitudeSample {
            t_us: 0,
            height_m: 1.5,
        });
        m.on_events(&[ev(49_000, 0, 0)]);
        // 50 ms after the last pulse: 1.5 periods of 33.3 ms is exceeded.
        let r = m.on_frame(&frame(50_001, lit(1)), &[]);
        assert_eq!(kinds(&r), [FaultKind::MissingFrames]);
        assert!(r.zeroing.radar);
        m.on_radar_sync(50_002);
        m.on_events(&[ev(75_000, 0, 0)]);
        // 77 ms = 1.5 × 50 ms + 2 ms jitter after the last reading: still fine; then a dropout.
        assert!(m.on_frame(&frame(77_000, lit(2)), &[]).faults.is_empty());
        m.on_events(&[ev(77_001, 0, 0)]);
        m.on_radar_sync(77_001);
        let r = m.on_frame(&frame(77_002, lit(3)), &[]);
        assert_eq!(kinds(&r), [FaultKind::Dropout]);
        assert!(!r.zeroing.radar, "a short dropout holds the height");
        m.on_altitude(AltitudeSample {
            t_us: 78_000,
            height_m: 0.1,
        });
        let r = m.on_frame(&frame(78_001, lit(4)), &[]);
        assert_eq!(kinds(&r), [FaultKind::OutOfRange]);
        assert!(r.zeroing.radar);
        m.on_altitude(AltitudeSample {
            t_us: 100_000,
            height_m: 4.6,
        });
        m.on_events(&[ev(99_000, 0, 0)]);
        m.on_radar_sync(99_000);
        let r = m.on_frame(&frame(100_001, lit(5)), &[]);
        assert_eq!(kinds(&r), [FaultKind::Jump], "{r:?}");
        m.on_altitude(AltitudeSample {
            t_us: 101_000,
            height_m: 1.6,
        });
        assert!(m.on_frame(&frame(101_001, lit(6)), &[]).faults.is_empty());
    }
}
