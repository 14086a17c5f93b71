//! Streaming replay: a recording's sensor streams in time order, as a live system receives them
//! ([`LiveStream`]), and the input tensor T built at each RGB frame from what has arrived so far
//! ([`LiveTensorizer`], never looking ahead), with the sensor-health verdict ([`Replay`]).
//!
//! The replay is driven by its clock ([`crate::watchdog`]), not by the APS frames: every item is
//! checked for time running backwards or ahead of the clock, and when no APS frame comes by its
//! deadline the replay emits a degraded [`LiveFrame`] (`missing = true`, RGB zeroed) with the
//! other sensors' verdicts, so a stopped camera still gives one output per frame period.
//!
//! The tensor is built by the same [`TensorBuilder`] as training
//! (`uavsafe_data::FrameDataset::get`) from the same inputs: the DVS events of
//! `[t − ΔT, t)` (a rolling buffer), the latest radar frame at or before `t` no older than 1.5
//! radar periods (as `Recording::radar_frame_at`) after the same causal static-clutter filter
//! (`uavsafe_data::clutter`, run on every radar frame as it completes), and the altimeter. The one
//! difference: training
//! interpolates the height between the altimeter samples around `t` (the one after `t` is in the
//! future), the live path holds the latest sample at or before `t`. Channels 0–4 are therefore
//! bit-identical to training, channel 5 too wherever the height did not change between samples.

use std::iter::Peekable;

use uavsafe_data::clutter::ClutterFilter;
use uavsafe_data::convert::EXTERNAL_TRIGGER_SOURCES;
use uavsafe_data::dvs::DVS_WINDOW_US;
use uavsafe_data::projection::RadarProjector;
use uavsafe_data::tables::AltitudeSample;
use uavsafe_data::tensor::TensorStats;
use uavsafe_data::{Merged, Recording, SensorItem, TensorBuilder, TensorSpec};
use uavsafe_sensors::aedat::{AedatReader, Packet, StreamKind};
use uavsafe_sensors::{Detection, Event, Frame, PixelFormat};

use crate::error::LiveError;
use crate::health::{HealthConfig, HealthMonitor, HealthReport};
use crate::watchdog::{Stream, Verdict, Watchdog};

/// Most DVS events the rolling buffer holds: the DAVIS346's 12 Mev/s read-out limit (datasheet)
/// over 60 ms, the 10 ms tensor window plus the longest wait for an output (the watchdog's 1.5
/// APS periods of 33.3 ms, rounded up to 50 ms). Beyond it the oldest events are dropped and
/// counted ([`LiveTensorizer::events_dropped`]): only a sensor flooding beyond its read-out (which
/// the health monitor flags) can fill it. 720 000 events of 16 bytes: 11.5 MB.
pub const EVENT_BUFFER_CAP: usize = 720_000;

/// Most detections kept for one radar frame: ten times the 100 that the on-chip chain outputs at
/// most (`uavsafe_radar::detect::DetectorConfig::max_detections`, as the TI demo); extra ones of
/// the same frame stamp (a stuck timestamp) are dropped and counted.
pub const RADAR_DETECTIONS_CAP: usize = 1_000;

/// One item of the live sensor stream.
#[derive(Debug, Clone, PartialEq)]
pub enum LiveItem {
    /// A sensor item of the recording.
    Sensor(SensorItem),
    /// The radar's frame-start pulse on the camera's sync input (an AEDAT external trigger).
    RadarSync(i64),
    /// The clock reads this time and nothing else arrived: a live system's wall clock on the
    /// sensors' time base, or the replay's own clock ([`LiveStream`] ticks once per APS period).
    Tick(i64),
}

impl LiveItem {
    /// Timestamp.
    pub fn t_us(&self) -> i64 {
        match self {
            LiveItem::Sensor(s) => s.t_us(),
            LiveItem::RadarSync(t) | LiveItem::Tick(t) => *t,
        }
    }
}

type TriggerIter = Box<dyn Iterator<Item = Result<i64, LiveError>>>;

/// A recording's streams merged in time order ([`Recording::merged`]) plus the radar sync pulses
/// of the AEDAT trigger stream; a pulse goes before sensor items of the same timestamp. Clock
/// ticks ([`LiveItem::Tick`]) are interleaved once per APS period, from `min(0, first item)`
/// (t = 0 is the recording's start, DESIGN §3) for the recording's `duration_s`, ahead of items
/// of the same time: the replay's clock, so that sensors silent at the end, or all at once, are
/// still noticed.
pub struct LiveStream {
    merged: Peekable<Merged>,
    triggers: Peekable<TriggerIter>,
    has_triggers: bool,
    tick_us: f64,
    tick_origin: Option<i64>,
    tick_k: u64,
    duration_us: i64,
}

impl LiveStream {
    /// Opens the streams of `rec`, ticking at the default APS rate (30 Hz).
    pub fn open(rec: &Recording) -> Result<Self, LiveError> {
        Self::open_ticking(rec, HealthConfig::default().aps_rate_hz)
    }

    /// Opens the streams of `rec`, ticking at `tick_hz` (0: no ticks).
    pub fn open_ticking(rec: &Recording, tick_hz: f64) -> Result<Self, LiveError> {
        let reader = AedatReader::open(rec.aedat_path())?;
        let has_triggers = reader
            .streams()
            .iter()
            .any(|s| s.kind == StreamKind::Triggers);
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
            has_triggers,
            tick_us: if tick_hz > 0.0 { 1e6 / tick_hz } else { 0.0 },
            tick_origin: None,
            tick_k: 0,
            duration_us: (rec.meta().duration_s * 1e6).round() as i64,
        })
    }

    /// Whether the AEDAT file has a trigger stream (the sync input is recorded).
    pub fn has_trigger_stream(&self) -> bool {
        self.has_triggers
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
        let next = match (tm, tt) {
            (Some(m), Some(t)) => Some(m.min(t)),
            (m, t) => m.or(t),
        };
        if self.tick_us > 0.0 {
            let origin = *self.tick_origin.get_or_insert(next.unwrap_or(0).min(0));
            let tick = origin + (self.tick_k as f64 * self.tick_us).round() as i64;
            if tick <= origin.saturating_add(self.duration_us) && next.is_none_or(|t| tick <= t) {
                self.tick_k += 1;
                return Some(Ok(LiveItem::Tick(tick)));
            }
        }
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
    /// The static-clutter filter of the projector's settings, and the current frame through it
    /// (`None` until that frame is complete), as `FrameDataset` applies it offline.
    clutter: Option<ClutterFilter>,
    radar_kept: Option<Vec<Detection>>,
    altitude: Option<AltitudeSample>,
    event_cap: usize,
    events_dropped: u64,
    detections_dropped: u64,
}

impl LiveTensorizer {
    /// For `rec`'s camera at `spec`, drawing radar columns with `projector` (none: channel 5 zero).
    pub fn new(
        rec: &Recording,
        spec: TensorSpec,
        projector: Option<RadarProjector>,
    ) -> Result<Self, LiveError> {
        let clutter = projector
            .as_ref()
            .and_then(|p| p.static_clutter.config().copied())
            .map(|c| ClutterFilter::new(c, rec.meta().radar.velocity_resolution_mps));
        Ok(LiveTensorizer {
            builder: TensorBuilder::new(spec, &rec.meta().intrinsics, projector)?,
            downscale: spec.downscale.max(1) as usize,
            events: Vec::new(),
            ev_start: 0,
            radar: Vec::new(),
            radar_t: None,
            radar_max_age_us: (1.5e6 / rec.meta().radar.frame_rate_hz) as i64,
            clutter,
            radar_kept: None,
            altitude: None,
            event_cap: EVENT_BUFFER_CAP,
            events_dropped: 0,
            detections_dropped: 0,
        })
    }

    /// The same with the event buffer capped at `cap` events (at least 1) instead of
    /// [`EVENT_BUFFER_CAP`].
    pub fn with_event_cap(mut self, cap: usize) -> Self {
        self.event_cap = cap.max(1);
        self
    }

    /// Events in the rolling buffer (not yet known to be too old).
    pub fn buffered_events(&self) -> usize {
        self.events.len() - self.ev_start
    }

    /// Events dropped (oldest first) because the buffer was full.
    pub fn events_dropped(&self) -> u64 {
        self.events_dropped
    }

    /// Radar detections dropped beyond [`RADAR_DETECTIONS_CAP`] in one frame.
    pub fn detections_dropped(&self) -> u64 {
        self.detections_dropped
    }

    /// Takes in DVS events (in time order); beyond the cap the oldest go.
    pub fn push_events(&mut self, events: &[Event]) {
        self.events.extend_from_slice(events);
        let live = self.events.len() - self.ev_start;
        if live > self.event_cap {
            let drop = live - self.event_cap;
            self.ev_start += drop;
            self.events_dropped += drop as u64;
        }
        self.compact();
    }

    /// Frees the events before `ev_start` once they are most of the vector, so memory stays
    /// within twice the live events (amortised O(1) per event).
    fn compact(&mut self) {
        if self.ev_start > 4096 && self.ev_start * 2 > self.events.len() {
            self.events.drain(..self.ev_start);
            self.ev_start = 0;
        }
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
            SensorItem::Events(e) => self.push_events(e),
            SensorItem::Detection(d) => {
                if self.radar_t != Some(d.t_us) {
                    // The previous frame is complete: the filter sees every frame, used or not.
                    self.finish_radar_frame();
                    self.radar.clear();
                    self.radar_t = Some(d.t_us);
                }
                self.radar_kept = None;
                if self.radar.len() < RADAR_DETECTIONS_CAP {
                    self.radar.push(*d);
                } else {
                    self.detections_dropped += 1;
                }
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
        self.compact();
        &self.events[self.ev_start..]
    }

    /// Runs the current radar frame through the static-clutter filter once it is complete (its
    /// time reached by another item); without a filter the frame is used as it came.
    fn finish_radar_frame(&mut self) {
        if let (Some(f), Some(t), None) = (&mut self.clutter, self.radar_t, &self.radar_kept) {
            self.radar_kept = Some(f.push(t, &self.radar).0);
        }
    }

    /// The current frame's detections after the filter (as they came without one, or while the
    /// frame is not finished).
    fn radar_frame(&self) -> &[Detection] {
        match &self.radar_kept {
            Some(k) if self.clutter.is_some() => k,
            _ => &self.radar,
        }
    }

    /// The detections of the radar frame in use at `t_us` (after the static-clutter filter once
    /// a frame is built from it).
    pub fn radar_at(&self, t_us: i64) -> &[Detection] {
        match self.radar_t {
            Some(t) if t <= t_us && t_us - t <= self.radar_max_age_us => self.radar_frame(),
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
        if self.radar_t.is_some_and(|rt| rt <= t) {
            // Items come in time order, so the frame at or before `t` is complete.
            self.finish_radar_frame();
        }
        let events = &self.events[self.ev_start..];
        let dets = match self.radar_t {
            Some(rt) if rt <= t && t - rt <= self.radar_max_age_us => match &self.radar_kept {
                Some(k) if self.clutter.is_some() => &k[..],
                _ => &self.radar[..],
            },
            _ => &[],
        };
        Ok(self.builder.build(frame, events, dets, h, out)?)
    }
}

/// One RGB frame of the replay.
#[derive(Debug, Clone)]
pub struct LiveFrame {
    /// Index of the frame in the frames stream (= `Label::frame`); for a missing frame, the
    /// index the next APS frame will have.
    pub index: u32,
    /// `true`: no APS frame came by the deadline; this is the watchdog's degraded output at the
    /// deadline, `frame` is black and RGB is zeroed.
    pub missing: bool,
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

/// An item the watchdog accepted, waiting to be used.
#[derive(Debug)]
enum Admitted {
    Tick(i64),
    Frame(Frame),
    Events(Vec<Event>),
    Sync(i64),
    Detection(Detection),
    Altitude(AltitudeSample),
}

impl Admitted {
    /// The latest time the item carries (an event run: its last event).
    fn last_t_us(&self) -> i64 {
        match self {
            Admitted::Tick(t) | Admitted::Sync(t) => *t,
            Admitted::Frame(f) => f.t_us,
            Admitted::Events(e) => e.last().map_or(i64::MIN, |e| e.t_us),
            Admitted::Detection(d) => d.t_us,
            Admitted::Altitude(a) => a.t_us,
        }
    }
}

/// The replay of one recording: one [`LiveFrame`] per RGB frame, in time order, and one per
/// APS period in which no frame came (`missing`).
pub struct Replay<I> {
    items: I,
    tensorizer: LiveTensorizer,
    monitor: HealthMonitor,
    watchdog: Watchdog,
    frames: u32,
    missing: u32,
    pending: Option<Admitted>,
    width: u32,
    height: u32,
    /// A tensor handed back by [`Replay::recycle`], filled again by the next output: building
    /// overwrites every element, and a fresh 2 MiB buffer per frame costs a zeroing pass (or, where
    /// the allocator maps large blocks, a page fault per 4 KiB).
    spare: Option<Vec<f32>>,
}

impl Replay<LiveStream> {
    /// Replays `rec` from its files, ticking once per APS period; the radar's dead-from-start
    /// check is on where the AEDAT file has a trigger stream.
    pub fn open(
        rec: &Recording,
        spec: TensorSpec,
        projector: Option<RadarProjector>,
        mut health: HealthConfig,
    ) -> Result<Self, LiveError> {
        let stream = LiveStream::open_ticking(rec, health.aps_rate_hz)?;
        health.radar_sync_expected &= stream.has_trigger_stream();
        Replay::new(stream, rec, spec, projector, health)
    }
}

impl<I: Iterator<Item = Result<LiveItem, LiveError>>> Replay<I> {
    /// Replays the items `items` (in arrival order) of `rec`; the radar rate of the health check
    /// is taken from `rec`'s metadata.
    pub fn new(
        items: I,
        rec: &Recording,
        spec: TensorSpec,
        projector: Option<RadarProjector>,
        mut health: HealthConfig,
    ) -> Result<Self, LiveError> {
        let i = &rec.meta().intrinsics;
        health.radar_rate_hz = rec.meta().radar.frame_rate_hz;
        if !(health.aps_rate_hz > 0.0 && health.aps_rate_hz.is_finite()) {
            return Err(LiveError::Invalid {
                what: "aps_rate_hz".into(),
                message: format!("{}: expected a positive frame rate", health.aps_rate_hz),
            });
        }
        Ok(Replay {
            items,
            tensorizer: LiveTensorizer::new(rec, spec, projector)?,
            monitor: HealthMonitor::new(health, i.width as usize, i.height as usize),
            watchdog: Watchdog::new(&health),
            frames: 0,
            missing: 0,
            pending: None,
            width: i.width,
            height: i.height,
            spare: None,
        })
    }

    /// The same with the DVS buffer capped at `cap` events ([`LiveTensorizer::with_event_cap`]).
    pub fn with_event_cap(mut self, cap: usize) -> Self {
        self.tensorizer = self.tensorizer.with_event_cap(cap);
        self
    }

    /// The tensor builder.
    pub fn tensorizer(&self) -> &LiveTensorizer {
        &self.tensorizer
    }

    /// The health monitor.
    pub fn monitor(&self) -> &HealthMonitor {
        &self.monitor
    }

    /// The watchdog (clock, deadlines, timing checks).
    pub fn watchdog(&self) -> &Watchdog {
        &self.watchdog
    }

    /// Outputs that stood in for a missing APS frame so far.
    pub fn missing_frames(&self) -> u32 {
        self.missing
    }

    /// Passes `item` through the watchdog: `None` when it is dropped (bad timing) or unused.
    fn admit(&mut self, item: LiveItem) -> Option<Admitted> {
        let ok = |w: &mut Watchdog, s, t| w.check(s, t) == Verdict::Accept;
        match item {
            LiveItem::Tick(t) => {
                self.watchdog.tick(t);
                self.monitor.on_tick(t);
                Some(Admitted::Tick(t))
            }
            LiveItem::RadarSync(t) => {
                ok(&mut self.watchdog, Stream::RadarSync, t).then_some(Admitted::Sync(t))
            }
            LiveItem::Sensor(SensorItem::Frame(f)) => {
                ok(&mut self.watchdog, Stream::Frames, f.t_us).then_some(Admitted::Frame(f))
            }
            LiveItem::Sensor(SensorItem::Events(mut e)) => {
                self.watchdog.filter_events(&mut e);
                (!e.is_empty()).then_some(Admitted::Events(e))
            }
            LiveItem::Sensor(SensorItem::Detection(d)) => {
                ok(&mut self.watchdog, Stream::Detections, d.t_us).then_some(Admitted::Detection(d))
            }
            LiveItem::Sensor(SensorItem::Altitude(a)) => {
                ok(&mut self.watchdog, Stream::Altimeter, a.t_us).then_some(Admitted::Altitude(a))
            }
            // Neither goes into T nor has a health check.
            LiveItem::Sensor(SensorItem::Imu(_) | SensorItem::Label(_)) => None,
        }
    }

    /// Feeds an accepted non-frame item to the monitor and the tensor builder.
    fn take_in(&mut self, item: Admitted) {
        match item {
            Admitted::Tick(_) | Admitted::Frame(_) => {}
            Admitted::Sync(t) => self.monitor.on_radar_sync(t),
            Admitted::Events(e) => {
                self.monitor.on_events(&e);
                self.tensorizer.push_events(&e);
            }
            Admitted::Detection(d) => {
                self.monitor.on_detection(d.t_us);
                self.tensorizer.push(&SensorItem::Detection(d));
            }
            Admitted::Altitude(a) => {
                self.monitor.on_altitude(a);
                self.tensorizer.push(&SensorItem::Altitude(a));
            }
        }
    }

    /// Builds the output for `frame` (a real one, or the black stand-in of a missing one).
    fn output(&mut self, frame: Frame, missing: bool) -> Result<LiveFrame, LiveError> {
        let t0 = std::time::Instant::now();
        let len = self.tensorizer.len();
        let mut tensor = match self.spare.take() {
            Some(t) if t.len() == len => t,
            _ => vec![0.0f32; len],
        };
        let stats = self.tensorizer.build(&frame, &mut tensor)?;
        let window = self.tensorizer.window(frame.t_us);
        let mut health = if missing {
            self.monitor.on_missing_frame(frame.t_us, window)
        } else {
            self.monitor.on_frame(&frame, window)
        };
        for f in self.watchdog.take_faults() {
            health.push_zeroing(f);
        }
        let index = self.frames;
        if missing {
            self.watchdog.missing_output();
            self.missing += 1;
        } else {
            self.watchdog.frame_output(frame.t_us);
            self.frames += 1;
        }
        Ok(LiveFrame {
            index,
            missing,
            frame,
            tensor,
            stats,
            health,
            preprocess_s: t0.elapsed().as_secs_f64(),
        })
    }

    /// Hands back a tensor of an earlier output (once the model has read it), for the next output
    /// to be built into instead of a new allocation.
    pub fn recycle(&mut self, tensor: Vec<f32>) {
        self.spare = Some(tensor);
    }

    /// The black frame that stands in for a missing one at `t_us`.
    fn black(&self, t_us: i64) -> Frame {
        Frame {
            t_us,
            exposure_begin_us: t_us,
            exposure_end_us: t_us,
            width: self.width as u16,
            height: self.height as u16,
            format: PixelFormat::Gray,
            pixels: vec![0; self.width as usize * self.height as usize],
        }
    }

    /// The next output, or `None` at the end of the streams: an APS frame, or, when the clock
    /// passes a deadline with no frame, a missing one at the deadline.
    pub fn next_frame(&mut self) -> Result<Option<LiveFrame>, LiveError> {
        loop {
            let item = match self.pending.take() {
                Some(a) => a,
                None => match self.items.next() {
                    None => return Ok(None),
                    Some(r) => match self.admit(r?) {
                        Some(a) => a,
                        None => continue,
                    },
                },
            };
            if let Some(due) = self.watchdog.due_us()
                && item.last_t_us() > due
            {
                // Everything up to the deadline goes in first, the rest after the output.
                let rest = match item {
                    Admitted::Events(mut e) => {
                        let tail = e.split_off(e.partition_point(|e| e.t_us <= due));
                        if !e.is_empty() {
                            self.take_in(Admitted::Events(e));
                        }
                        Admitted::Events(tail)
                    }
                    other => other,
                };
                self.pending = Some(rest);
                let black = self.black(due);
                return self.output(black, true).map(Some);
            }
            match item {
                Admitted::Frame(f) => return self.output(f, false).map(Some),
                other => self.take_in(other),
            }
        }
    }
}

impl<I: Iterator<Item = Result<LiveItem, LiveError>>> Iterator for Replay<I> {
    type Item = Result<LiveFrame, LiveError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_frame().transpose()
    }
}
