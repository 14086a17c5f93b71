//! The live detection loop: replay a recording ([`crate::replay::Replay`]), zero what the health
//! monitor says, run the inference step on each frame's tensor, and time both; one
//! [`FrameResult`] per RGB frame (and per APS period in which the frame is missing: the
//! watchdog's degraded outputs) and a [`DetectSummary`] at the end. The inference step is a
//! closure, so this crate needs no ML framework: the CLI passes an engine's `infer`.
//!
//! A non-finite model output does not end the run: that frame's box and presence are set to 0
//! (no answer; `present = false` must then not be read as "nobody there"), a `model/non_finite`
//! fault is recorded with the values, and the next frame goes on.

use std::collections::{BTreeMap, BTreeSet};
use std::time::Instant;

use serde::Serialize;
use uavsafe_data::projection::RadarProjector;
use uavsafe_data::{Prediction, Recording, TensorSpec};

use crate::error::LiveError;
use crate::health::{Fault, FaultKind, HealthConfig, Modality};
use crate::latency::LatencyStats;
use crate::replay::{LiveFrame, LiveItem, LiveStream, Replay};

/// Options of [`detect`].
#[derive(Debug, Clone, PartialEq)]
pub struct DetectOptions {
    /// Tensor resolution (the model's).
    pub spec: TensorSpec,
    /// Radar projection (none: channel 5 stays zero).
    pub projector: Option<RadarProjector>,
    /// Health thresholds.
    pub health: HealthConfig,
    /// Presence threshold: `present = presence >= threshold`.
    pub threshold: f32,
    /// Replays of the recording (≥ 1); the sensor items are read once and replayed from memory.
    pub loops: u32,
    /// Run the health monitor's zeroing (off: the raw tensor goes to the model, flags are still reported).
    pub zero_failed: bool,
}

impl Default for DetectOptions {
    fn default() -> Self {
        DetectOptions {
            spec: TensorSpec::default(),
            projector: None,
            health: HealthConfig::default(),
            threshold: 0.5,
            loops: 1,
            zero_failed: true,
        }
    }
}

/// One line of `detect`'s JSON output.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameResult {
    /// Replay number, from 0.
    #[serde(rename = "loop")]
    pub loop_index: u32,
    /// Frame index in the recording (for a missing frame: the index the next frame will have).
    pub frame: u32,
    /// No APS frame came by the deadline: the watchdog's degraded output (RGB zeroed).
    pub missing: bool,
    /// Frame time, µs.
    pub t_us: i64,
    /// Predicted box (x1, y1, x2, y2) in [0, 1].
    #[serde(rename = "box")]
    pub bbox: [f32; 4],
    /// Presence probability.
    pub presence: f32,
    /// `presence >= threshold`.
    pub present: bool,
    /// Flagged sensors.
    pub degraded: Vec<Modality>,
    /// The flags, with reasons.
    pub faults: Vec<Fault>,
    /// Preprocessing + inference, ms.
    pub latency_ms: f64,
    /// Tensor building + health check, ms.
    pub preprocess_ms: f64,
    /// Inference step, ms.
    pub inference_ms: f64,
}

/// The last line of `detect`'s output.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DetectSummary {
    /// Engine name.
    pub engine: String,
    /// Recording name.
    pub recording: String,
    /// Frames processed (all loops).
    pub frames: usize,
    /// Replays.
    pub loops: u32,
    /// Frames per second of preprocessing + inference: frames / Σ latency.
    pub fps: f64,
    /// Mean latency (preprocessing + inference), ms.
    pub latency_ms_mean: f64,
    /// Its sample standard deviation, ms.
    pub latency_ms_std: f64,
    /// Its 99th percentile, ms.
    pub latency_ms_p99: f64,
    /// Preprocessing (tensor + health) statistics.
    pub preprocess: LatencyStats,
    /// Inference statistics.
    pub inference: LatencyStats,
    /// Wall-clock seconds of the whole run (reading and decoding the recording included).
    pub wall_s: f64,
    /// Fault episodes (a flag of one sensor and kind that was not raised at the previous frame).
    pub faults_flagged: usize,
    /// Episodes per `modality/kind`.
    pub faults: BTreeMap<String, usize>,
    /// Frames with at least one flag.
    pub degraded_frames: usize,
    /// Presence threshold used.
    pub threshold: f32,
    /// Whether the radar frame-start pulse was seen (else missing radar frames cannot be noticed).
    pub radar_sync_seen: bool,
    /// Outputs that stood in for a missing APS frame (included in `frames`).
    pub missing_frames: usize,
    /// Frames whose model output was non-finite (included in `frames`).
    pub non_finite_outputs: usize,
    /// Sensor items dropped for their timing (stamped backwards or ahead of the clock).
    pub items_rejected: u64,
    /// DVS events dropped because the event buffer was full (oldest first).
    pub events_dropped: u64,
}

fn key(f: &Fault) -> String {
    format!("{}/{}", f.modality.key(), f.kind.key())
}

/// Runs live detection over `rec`. `infer` gets T (6·H·W, CHW, failed modalities zeroed) and
/// returns the model's answer (its presence probability as `score`); `on_frame` sees each result with its frame (for JSON lines, GIFs),
/// whose `tensor` is then the one the model saw (zeroed where the monitor said).
pub fn detect(
    rec: &Recording,
    engine: &str,
    opts: &DetectOptions,
    mut infer: impl FnMut(&[f32]) -> Result<Prediction, String>,
    mut on_frame: impl FnMut(&FrameResult, &LiveFrame) -> Result<(), LiveError>,
) -> Result<DetectSummary, LiveError> {
    if opts.loops == 0 {
        return Err(LiveError::Invalid {
            what: "loops".into(),
            message: "0: expected at least one replay".into(),
        });
    }
    let wall = Instant::now();
    let mut latency = Vec::new();
    let mut pre = Vec::new();
    let mut inf = Vec::new();
    let mut episodes: BTreeMap<String, usize> = BTreeMap::new();
    let mut degraded_frames = 0usize;
    let mut radar_sync_seen = false;
    let (mut missing_frames, mut non_finite, mut rejected, mut dropped) = (0usize, 0usize, 0, 0);
    let open = || LiveStream::open_ticking(rec, opts.health.aps_rate_hz);
    let mut health = opts.health;
    // Several replays: read the files once, replay the items from memory.
    let cached: Option<Vec<LiveItem>> = if opts.loops > 1 {
        let s = open()?;
        health.radar_sync_expected &= s.has_trigger_stream();
        Some(s.collect::<Result<_, _>>()?)
    } else {
        None
    };
    for l in 0..opts.loops {
        let items: Box<dyn Iterator<Item = Result<LiveItem, LiveError>> + '_> = match &cached {
            Some(v) => Box::new(v.iter().cloned().map(Ok)),
            None => {
                let s = open()?;
                health.radar_sync_expected &= s.has_trigger_stream();
                Box::new(s)
            }
        };
        let mut replay = Replay::new(items, rec, opts.spec, opts.projector, health)?;
        let (h, w) = replay.tensorizer().dims();
        let s = replay.tensorizer().downscale();
        let mut active: BTreeSet<(Modality, FaultKind)> = BTreeSet::new();
        while let Some(mut f) = replay.next_frame()? {
            let t0 = Instant::now();
            if opts.zero_failed {
                f.health.zeroing.apply(&mut f.tensor, h, w, s);
            }
            let zero_s = t0.elapsed().as_secs_f64();
            let t1 = Instant::now();
            let out = infer(&f.tensor).map_err(|message| LiveError::Inference {
                frame: f.index,
                t_us: f.frame.t_us,
                message,
            })?;
            let inf_s = t1.elapsed().as_secs_f64();
            let out = if !out.score.is_finite() || out.bbox.iter().any(|v| !v.is_finite()) {
                non_finite += 1;
                f.health.push_zeroing(Fault {
                    modality: Modality::Model,
                    kind: FaultKind::NonFinite,
                    reason: format!(
                        "non-finite output (box {:?}, presence {}): no answer for this frame",
                        out.bbox, out.score
                    ),
                });
                Prediction {
                    score: 0.0,
                    bbox: [0.0; 4],
                }
            } else {
                out
            };
            missing_frames += f.missing as usize;
            let now: BTreeSet<(Modality, FaultKind)> = f
                .health
                .faults
                .iter()
                .map(|x| (x.modality, x.kind))
                .collect();
            for x in &f.health.faults {
                if !active.contains(&(x.modality, x.kind)) {
                    *episodes.entry(key(x)).or_default() += 1;
                }
            }
            active = now;
            if !f.health.faults.is_empty() {
                degraded_frames += 1;
            }
            let pre_ms = (f.preprocess_s + zero_s) * 1e3;
            let inf_ms = inf_s * 1e3;
            let r = FrameResult {
                loop_index: l,
                frame: f.index,
                missing: f.missing,
                t_us: f.frame.t_us,
                bbox: out.bbox,
                presence: out.score,
                present: out.score >= opts.threshold,
                degraded: f.health.degraded(),
                faults: f.health.faults.clone(),
                latency_ms: pre_ms + inf_ms,
                preprocess_ms: pre_ms,
                inference_ms: inf_ms,
            };
            latency.push(r.latency_ms);
            pre.push(pre_ms);
            inf.push(inf_ms);
            on_frame(&r, &f)?;
            replay.recycle(std::mem::take(&mut f.tensor));
        }
        radar_sync_seen |= replay.monitor().radar_checked();
        rejected += replay.watchdog().rejected();
        dropped += replay.tensorizer().events_dropped();
    }
    let lat = LatencyStats::of(&latency);
    let total_s: f64 = latency.iter().sum::<f64>() * 1e-3;
    Ok(DetectSummary {
        engine: engine.to_string(),
        recording: rec.meta().name.clone(),
        frames: latency.len(),
        loops: opts.loops,
        fps: if total_s > 0.0 {
            latency.len() as f64 / total_s
        } else {
            0.0
        },
        latency_ms_mean: lat.mean_ms,
        latency_ms_std: lat.std_ms,
        latency_ms_p99: lat.p99_ms,
        preprocess: LatencyStats::of(&pre),
        inference: LatencyStats::of(&inf),
        wall_s: wall.elapsed().as_secs_f64(),
        faults_flagged: episodes.values().sum(),
        faults: episodes,
        degraded_frames,
        threshold: opts.threshold,
        radar_sync_seen,
        missing_frames,
        non_finite_outputs: non_finite,
        items_rejected: rejected,
        events_dropped: dropped,
    })
}
