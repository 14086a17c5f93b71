//! [`Recording`]: opens and validates a recording folder v1 (DESIGN.md §5) and gives access to its
//! streams. CSV streams (small) are read and checked at open; the AEDAT file is streamed.

use std::collections::HashMap;
use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use uavsafe_sensors::aedat::{AedatReader, Packet, StreamInfo, StreamKind};
use uavsafe_sensors::{Detection, Event, Frame, Imu};

use crate::altimeter::Altimeter;
use crate::clutter::{ClutterConfig, ClutterFilter};
use crate::error::DataError;
use crate::label::Label;
use crate::merged::Merged;
use crate::meta::RecordingMeta;
use crate::tables::{read_altimeter, read_labels, read_radar};

/// `recording.toml`.
pub const META_FILE: &str = "recording.toml";
/// `davis.aedat4`.
pub const AEDAT_FILE: &str = "davis.aedat4";
/// `radar.csv`.
pub const RADAR_FILE: &str = "radar.csv";
/// `altimeter.csv`.
pub const ALTIMETER_FILE: &str = "altimeter.csv";
/// `labels.csv`.
pub const LABELS_FILE: &str = "labels.csv";

/// Altimeter gaps longer than this (the TF-Mini runs at ~20 Hz) give a warning at open.
pub const ALTIMETER_MAX_GAP_US: i64 = 500_000;

/// An opened, validated recording folder.
#[derive(Debug, Clone)]
pub struct Recording {
    dir: PathBuf,
    meta: RecordingMeta,
    streams: Vec<StreamInfo>,
    radar: Vec<Detection>,
    radar_frames: Vec<(i64, usize, usize)>,
    altimeter: Altimeter,
    labels: Vec<Label>,
    label_of_frame: HashMap<u32, usize>,
    warnings: Vec<String>,
}

impl Recording {
    /// Opens `dir`: every file of DESIGN.md §5 must be there (a missing one is
    /// [`DataError::Missing`] naming it), the CSV streams must parse (errors name file and line) and
    /// the AEDAT file must have an `events` and a `frames` stream.
    ///
    /// Defined, non-fatal conditions are collected in [`Recording::warnings`]: no radar
    /// detections, no altimeter samples (the radar channel stays empty), altimeter gaps longer
    /// than [`ALTIMETER_MAX_GAP_US`] (interpolated linearly across), duplicate label rows.
    pub fn open(dir: &Path) -> Result<Self, DataError> {
        for (name, what) in [
            (META_FILE, "recording metadata"),
            (AEDAT_FILE, "DAVIS events/frames/IMU stream"),
            (RADAR_FILE, "radar detection stream"),
            (ALTIMETER_FILE, "altimeter stream"),
            (LABELS_FILE, "frame labels"),
        ] {
            let p = dir.join(name);
            if !p.is_file() {
                return Err(DataError::Missing { path: p, what });
            }
        }
        let meta = RecordingMeta::load(&dir.join(META_FILE))?;
        let reader = AedatReader::open(dir.join(AEDAT_FILE))?;
        let streams = reader.streams().to_vec();
        for kind in [StreamKind::Events, StreamKind::Frames] {
            if !streams.iter().any(|s| s.kind == kind) {
                return Err(DataError::parse(
                    dir.join(AEDAT_FILE),
                    0,
                    format!("no {kind:?} stream; expected `events` (EVTS) and `frames` (FRME)"),
                ));
            }
        }
        let mut warnings = Vec::new();
        let radar = read_radar(&dir.join(RADAR_FILE))?;
        if radar.is_empty() {
            warnings.push(format!(
                "{}: no detections; the radar channel is empty",
                dir.join(RADAR_FILE).display()
            ));
        }
        let altimeter = Altimeter::new(read_altimeter(&dir.join(ALTIMETER_FILE))?);
        if altimeter.samples().is_empty() {
            warnings.push(format!(
                "{}: no samples; altitude unknown, the radar channel is empty",
                dir.join(ALTIMETER_FILE).display()
            ));
        }
        for (a, b) in altimeter.gaps(ALTIMETER_MAX_GAP_US) {
            warnings.push(format!(
                "{}: gap of {:.3} s from t_us = {a} to {b}; height interpolated linearly",
                dir.join(ALTIMETER_FILE).display(),
                (b as i128 - a as i128) as f64 * 1e-6
            ));
        }
        let labels = read_labels(&dir.join(LABELS_FILE))?;
        let mut label_of_frame = HashMap::with_capacity(labels.len());
        for (i, l) in labels.iter().enumerate() {
            if label_of_frame.insert(l.frame, i).is_some() {
                warnings.push(format!(
                    "{}: frame {} labelled twice; the later row is used",
                    dir.join(LABELS_FILE).display(),
                    l.frame
                ));
            }
        }
        let mut radar_frames: Vec<(i64, usize, usize)> = Vec::new();
        for (i, d) in radar.iter().enumerate() {
            match radar_frames.last_mut() {
                Some(last) if last.0 == d.t_us => last.2 = i + 1,
                _ => radar_frames.push((d.t_us, i, i + 1)),
            }
        }
        Ok(Recording {
            dir: dir.to_path_buf(),
            meta,
            streams,
            radar,
            radar_frames,
            altimeter,
            labels,
            label_of_frame,
            warnings,
        })
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// `recording.toml`.
    pub fn meta(&self) -> &RecordingMeta {
        &self.meta
    }

    /// Path of `davis.aedat4`.
    pub fn aedat_path(&self) -> PathBuf {
        self.dir.join(AEDAT_FILE)
    }

    /// Streams declared in `davis.aedat4`.
    pub fn streams(&self) -> &[StreamInfo] {
        &self.streams
    }

    /// All radar detections, in time order.
    pub fn detections(&self) -> &[Detection] {
        &self.radar
    }

    /// The altimeter.
    pub fn altimeter(&self) -> &Altimeter {
        &self.altimeter
    }

    /// All labels, in file order.
    pub fn labels(&self) -> &[Label] {
        &self.labels
    }

    /// The label of frame `frame`, if labels.csv has one.
    pub fn label(&self, frame: u32) -> Option<&Label> {
        self.label_of_frame.get(&frame).map(|&i| &self.labels[i])
    }

    /// Warnings found at open (see [`Recording::open`]).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Drops the detections that the static world explains, frame by frame in time order, with a
    /// causal [`ClutterFilter`] (the same the live path runs), and returns (detections before,
    /// removed). A frame left empty stays a frame, so [`Recording::radar_frame_at`] gives nothing
    /// for it rather than an older frame.
    pub fn reject_static_clutter(&mut self, cfg: &ClutterConfig) -> (usize, usize) {
        let mut filter = ClutterFilter::new(*cfg, self.meta.radar.velocity_resolution_mps);
        let before = self.radar.len();
        let mut radar = Vec::with_capacity(before);
        for f in &mut self.radar_frames {
            let (kept, _) = filter.push(f.0, &self.radar[f.1..f.2]);
            let a = radar.len();
            radar.extend(kept);
            (f.1, f.2) = (a, radar.len());
        }
        let removed = before - radar.len();
        self.radar = radar;
        (before, removed)
    }

    /// The detections of the latest radar frame at or before `t_us` and no older than 1.5 radar
    /// frame periods; empty when there is none (radar off, or no detections in that frame).
    pub fn radar_frame_at(&self, t_us: i64) -> &[Detection] {
        let i = self.radar_frames.partition_point(|f| f.0 <= t_us);
        if i == 0 {
            return &[];
        }
        let (t, a, b) = self.radar_frames[i - 1];
        let max_age = (1.5e6 / self.meta.radar.frame_rate_hz) as i64;
        // `t_us` (a frame time, from the .aedat4) and `t` (radar.csv) come from different files.
        if t_us.saturating_sub(t) > max_age {
            return &[];
        }
        &self.radar[a..b]
    }

    fn stream_id(&self, kind: StreamKind) -> Option<i32> {
        self.streams.iter().find(|s| s.kind == kind).map(|s| s.id)
    }

    fn packets(&self, kind: StreamKind) -> Result<StreamPackets, DataError> {
        Ok(StreamPackets {
            reader: AedatReader::open(self.aedat_path())?,
            id: self.stream_id(kind),
        })
    }

    /// APS frames in file order, streaming.
    pub fn frames(
        &self,
    ) -> Result<impl Iterator<Item = Result<Frame, DataError>> + use<>, DataError> {
        Ok(self.packets(StreamKind::Frames)?.filter_map(|p| match p {
            Ok(Packet::Frame { frame, .. }) => Some(Ok(frame)),
            Ok(_) => None,
            Err(e) => Some(Err(e)),
        }))
    }

    /// Event packets in file order, streaming (one `Vec` per AEDAT packet).
    pub fn event_batches(
        &self,
    ) -> Result<impl Iterator<Item = Result<Vec<Event>, DataError>> + use<>, DataError> {
        Ok(self.packets(StreamKind::Events)?.filter_map(|p| match p {
            Ok(Packet::Events { events, .. }) => Some(Ok(events)),
            Ok(_) => None,
            Err(e) => Some(Err(e)),
        }))
    }

    /// IMU packets in file order, streaming.
    pub fn imu_batches(
        &self,
    ) -> Result<impl Iterator<Item = Result<Vec<Imu>, DataError>> + use<>, DataError> {
        Ok(self.packets(StreamKind::Imu)?.filter_map(|p| match p {
            Ok(Packet::Imu { samples, .. }) => Some(Ok(samples)),
            Ok(_) => None,
            Err(e) => Some(Err(e)),
        }))
    }

    /// All sensor streams merged in `t_us` order, streaming (see [`Merged`]).
    pub fn merged(&self) -> Result<Merged, DataError> {
        Merged::new(self)
    }
}

/// The packets of one stream of an AEDAT file.
pub(crate) struct StreamPackets {
    reader: AedatReader<BufReader<File>>,
    id: Option<i32>,
}

impl Iterator for StreamPackets {
    type Item = Result<Packet, DataError>;
    fn next(&mut self) -> Option<Self::Item> {
        let id = self.id?;
        loop {
            match self.reader.next()? {
                Err(e) => {
                    self.id = None;
                    return Some(Err(e.into()));
                }
                Ok(p) => {
                    let s = match &p {
                        Packet::Events { stream, .. }
                        | Packet::Frame { stream, .. }
                        | Packet::Imu { stream, .. }
                        | Packet::Triggers { stream, .. }
                        | Packet::Other { stream, .. } => *stream,
                    };
                    if s == id {
                        return Some(Ok(p));
                    }
                }
            }
        }
    }
}
