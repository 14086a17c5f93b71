//! Streaming replay: a recording's sensor streams in time order, as a live system receives them
//! ([`LiveStream`]), and the input tensor T built at each RGB frame from what has arrived so far
//! ([`LiveTensorizer`], never looking ahead), with the sensor-health verdict ([`Replay`]).
//!
//! The tensor is built by the same [`TensorBuilder`] as training
//! (`uavsafe_data::FrameDataset::get`) from the same inputs: the DVS events of
//! `[t − ΔT, t)` (a rolling buffer), the latest radar frame at or before `t` no older than 1.5
//! radar periods (as `Recording::radar_frame_at`), and the altimeter. The one difference: training
//! interpolates the height between the altimeter samples around `t` (the one after `t` is in the
//! future), the live path holds the latest sample at or before `t`. Channels 0–4 are therefore
//! bit-identical to training, channel 5 too wherever the height did not change between samples.

use std::iter::Peekable;

use uavsafe_data::convert::EXTERNAL_TRIGGER_SOURCES;
use uavsafe_data::dvs::DVS_WINDOW_US;
use uavsafe_data::projection::RadarProjector;
use uavsafe_data::tables::AltitudeSample;
use uavsafe_data::tensor::TensorStats;
use uavsafe_data::{Merged, Recording, SensorItem, TensorBuilder, TensorSpec};
use uavsafe_sensors::aedat::{AedatReader, Packet};
use uavsafe_sensors::{Detection, Event, Frame};

use crate::error::LiveError;
use crate::health::{HealthConfig, HealthMonitor, HealthReport};

/// One item of the live sensor stream.
#[derive(Debug, Clone, PartialEq)]
pub enum LiveItem {
    /// A sensor item of the recording.
    Sensor(SensorItem),
    /// The radar's frame-start pulse on the camera's sync input (an AEDAT external trigger).
    RadarSync(i64),
}

impl LiveItem {
    /// Timestamp.
    pub fn t_us(&self) -> i64 {
        match self {
            LiveItem::Sensor(s) => s.t_us(),
            LiveItem::RadarSync(t) => *t,
        }
    }
}

type TriggerIter = Box<dyn Iterator<Item = Result<i64, LiveError>>>;

/// A recording's streams merged in time order ([`Recording::merged`]) plus the radar sync pulses
/// of the AEDAT trigger stream; a pulse goes before sensor items of the same timestamp.
pub struct LiveStream {
    merged: Peekable<Merged>,
    triggers: Peekable<TriggerIter>,
}

impl LiveStream {
    /// Opens the streams of `rec`.
    pub fn open(rec: &Recording) -> Result<Self, LiveError> {
        let reader = AedatReader::open(rec.aedat_path())?;
        let triggers: TriggerIter = Box::new(
            reader
                .filter_map(|p| match p {
                    Ok(Packet::Triggers { triggers, .. }) => Some(Ok(triggers
                        .into_iter()
                        .filter(|t| EXTERNAL_TRIGGER_SOURCES.contains(&t.source))
                        .map(|t| t.t_us)
                        .collect::<Vec<_>>())),
                    Ok(_) => None,
                    Err(e) => Some(Err(LiveError::from(e))),
                })
                .flat_map(
                    |r: Result<Vec<i64>, LiveError>| -> Vec<Result<i64, LiveError>> {
                        match r {
                            Ok(v) => v.into_iter().map(Ok).collect(),
                            Err(e) => vec![Err(e)],
                        }
                    },
                ),
        );
        Ok(LiveStream {
            merged: rec.merged()?.peekable(),
            triggers: triggers.peekable(),
        })
    }
}

impl Iterator for LiveStream {
    type Item = Result<LiveItem, LiveError>;

    fn next(&mut self) -> Option<Self::Item> {
        let tm = match self.merged.peek() {
            Some(Ok(s)) => Some(s.t_us()),
            Some(Err(_)) => {
                return self
                    .merged
                    .next()
                    .map(|r| r.map_err(LiveError::from).map(LiveItem::Sensor));
            }
            None => None,
        };
        let tt = match self.triggers.peek() {
            Some(Ok(t)) => Some(*t),
            Some(Err(_)) => return self.triggers.next().map(|r| r.map(LiveItem::RadarSync)),
            None => None,
        };
        match (tm, tt) {
            (_, Some(t)) if tm.is_none_or(|m| t <= m) => {
                self.triggers.next().map(|r| r.map(LiveItem::RadarSync))
            }
            (Some(_), _) => self
                .merged
                .next()
                .map(|r| r.map_err(LiveError::from).map(LiveItem::Sensor)),
            _ => None,
        }
    }
}

/// Builds T at each RGB frame from the items received so far.
#[derive(Debug, Clone)]
pub struct LiveTensorizer {
    builder: TensorBuilder,
    downscale: usize,
    /// Rolling DVS buffer: `events[ev_start..]` are the ones not yet known to be too old.
    events: Vec<Event>,
    ev_start: usize,
    radar: Vec<Detection>,
    radar_t: Option<i64>,
    radar_max_age_us: i64,
    altitude: Option<AltitudeSample>,
}

impl LiveTensorizer {
    /// For `rec`'s camera at `spec`, drawing radar columns with `projector` (none: channel 5 zero).
    pub fn new(
        rec: &Recording,
        spec: TensorSpec,
        projector: Option<RadarProjector>,
    ) -> Result<Self, LiveError> {
        Ok(LiveTensorizer {
            builder: TensorBuilder::new(spec, &rec.meta().intrinsics, projector)?,
            downscale: spec.downscale.max(1) as usize,
            events: Vec::new(),
            ev_start: 0,
            radar: Vec::new(),
            radar_t: None,
            radar_max_age_us: (1.5e6 / rec.meta().radar.frame_rate_hz) as i64,
            altitude: None,
        })
    }

    /// (height, width) of each channel.
    pub fn dims(&self) -> (usize, usize) {
        self.builder.dims()
    }

    /// The integer downscale.
    pub fn downscale(&self) -> usize {
        self.downscale
    }

    /// Length of T.
    pub fn len(&self) -> usize {
        self.builder.len()
    }

    /// Always `false`.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Takes in a non-frame sensor item (frames go to [`LiveTensorizer::build`]).
    pub fn push(&mut self, item: &SensorItem) {
        match item {
            SensorItem::Events(e) => self.events.extend_from_slice(e),
            SensorItem::Detection(d) => {
                if self.radar_t != Some(d.t_us) {
                    self.radar.clear();
                    self.radar_t = Some(d.t_us);
                }
                self.radar.push(*d);
            }
            SensorItem::Altitude(a) => self.altitude = Some(*a),
            _ => {}
        }
    }

    /// Drops events older than the DVS window of a frame at `t_us` and returns those left.
    pub fn window(&mut self, t_us: i64) -> &[Event] {
        let t0 = t_us - DVS_WINDOW_US;
        let old = self.events[self.ev_start..]
            .iter()
            .take_while(|e| e.t_us < t0)
            .count();
        self.ev_start += old;
        if self.ev_start > 4096 && self.ev_start * 2 > self.events.len() {
            self.events.drain(..self.ev_start);
            self.ev_start = 0;
        }
        &self.events[self.ev_start..]
    }

    /// The detections of the radar frame in use at `t_us`.
    pub fn radar_at(&self, t_us: i64) -> &[Detection] {
        match self.radar_t {
            Some(t) if t <= t_us && t_us - t <= self.radar_max_age_us => &self.radar,
            _ => &[],
        }
    }

    /// The height used at `t_us`: the latest altimeter sample at or before it.
    pub fn height_at(&self, t_us: i64) -> Option<f64> {
        self.altitude
            .filter(|a| a.t_us <= t_us)
            .map(|a| a.height_m as f64)
    }

    /// Fills `out` with T for `frame` from what has arrived.
    pub fn build(&mut self, frame: &Frame, out: &mut [f32]) -> Result<TensorStats, LiveError> {
        let t = frame.t_us;
        let h = self.height_at(t);
        self.window(t);
        let events = &self.events[self.ev_start..];
        let dets = match self.radar_t {
            Some(rt) if rt <= t && t - rt <= self.radar_max_age_us => &self.radar[..],
            _ => &[],
        };
        Ok(self.builder.build(frame, events, dets, h, out)?)
    }
}

/// One RGB frame of the replay.
#[derive(Debug, Clone)]
pub struct LiveFrame {
    /// Index of the frame in the frames stream (= `Label::frame`).
    pub index: u32,
    /// The frame.
    pub frame: Frame,
    /// T as training builds it (nothing zeroed yet; apply `health.zeroing` for the model).
    pub tensor: Vec<f32>,
    /// What went into T.
    pub stats: TensorStats,
    /// The sensor-health verdict.
    pub health: HealthReport,
    /// Seconds spent building T and checking health.
    pub preprocess_s: f64,
}

/// The replay of one recording: one [`LiveFrame`] per RGB frame, in time order.
pub struct Replay<I> {
    items: I,
    tensorizer: LiveTensorizer,
    monitor: HealthMonitor,
    frames: u32,
}

impl Replay<LiveStream> {
    /// Replays `rec` from its files.
    pub fn open(
        rec: &Recording,
        spec: TensorSpec,
        projector: Option<RadarProjector>,
        health: HealthConfig,
    ) -> Result<Self, LiveError> {
        Replay::new(LiveStream::open(rec)?, rec, spec, projector, health)
    }
}

impl<I: Iterator<Item = Result<LiveItem, LiveError>>> Replay<I> {
    /// Replays the items `items` (in time order) of `rec`; the radar rate of the health check is
    /// taken from `rec`'s metadata.
    pub fn new(
        items: I,
        rec: &Recording,
        spec: TensorSpec,
        projector: Option<RadarProjector>,
        mut health: HealthConfig,
    ) -> Result<Self, LiveError> {
        let i = &rec.meta().intrinsics;
        health.radar_rate_hz = rec.meta().radar.frame_rate_hz;
        Ok(Replay {
            items,
            tensorizer: LiveTensorizer::new(rec, spec, projector)?,
            monitor: HealthMonitor::new(health, i.width as usize, i.height as usize),
            frames: 0,
        })
    }

    /// The tensor builder.
    pub fn tensorizer(&self) -> &LiveTensorizer {
        &self.tensorizer
    }

    /// The health monitor.
    pub fn monitor(&self) -> &HealthMonitor {
        &self.monitor
    }

    /// The next frame, or `None` at the end of the streams.
    pub fn next_frame(&mut self) -> Result<Option<LiveFrame>, LiveError> {
        for item in self.items.by_ref() {
            match item? {
                LiveItem::RadarSync(t) => self.monitor.on_radar_sync(t),
                LiveItem::Sensor(SensorItem::Frame(frame)) => {
                    let t0 = std::time::Instant::now();
                    let mut tensor = vec![0.0f32; self.tensorizer.len()];
                    let stats = self.tensorizer.build(&frame, &mut tensor)?;
                    let window = self.tensorizer.window(frame.t_us);
                    let health = self.monitor.on_frame(&frame, window);
                    let index = self.frames;
                    self.frames += 1;
                    return Ok(Some(LiveFrame {
                        index,
                        frame,
                        tensor,
                        stats,
                        health,
                        preprocess_s: t0.elapsed().as_secs_f64(),
                    }));
                }
                LiveItem::Sensor(s) => {
                    match &s {
                        SensorItem::Events(e) => self.monitor.on_events(e),
                        SensorItem::Altitude(a) => self.monitor.on_altitude(*a),
                        _ => {}
                    }
                    self.tensorizer.push(&s);
                }
            }
        }
        Ok(None)
    }
}

impl<I: Iterator<Item = Result<LiveItem, LiveError>>> Iterator for Replay<I> {
    type Item = Result<LiveFrame, LiveError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_frame().transpose()
    }
}
