//! `convert`: a real rig's logs into a recording folder v1 — a DV `.aedat4` (events, frames, IMU,
//! triggers), a TI mmWave UART log (SDK auto-detected by `uavsafe_sensors::ti_uart`) and an
//! altimeter CSV (`t_us,height_m`).
//!
//! Time: every stream is rebased so that t = 0 is the first timestamp of the first AEDAT packet
//! (the DV clock's value of that instant is kept as `extra.dv_time_origin_us`). The paper's rig
//! pulses the camera's sync input when the radar starts, so radar frame k is at
//! t = (first external trigger) + k / fps, k counted from the log's first frame number; without a
//! trigger the radar starts at t = 0 and a warning says so. Frames keep their pixel format.

use std::path::{Path, PathBuf};

use uavsafe_sensors::aedat::{AedatReader, Packet, StreamKind};
use uavsafe_sensors::ti_uart::{UartItem, UartOptions, UartReader};

use crate::error::DataError;
use crate::label::{Label, import_yolo};
use crate::meta::RecordingMeta;
use crate::tables::CsvRows;
use crate::writer::RecordingWriter;

/// AEDAT trigger sources that are an external signal on the sync input (rising edge, falling
/// edge, pulse).
pub const EXTERNAL_TRIGGER_SOURCES: [i8; 3] = [1, 2, 3];

/// Which clock the altimeter CSV's `t_us` is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AltimeterClock {
    /// The DV camera clock (the raw timestamps of the .aedat4).
    Dv,
    /// Microseconds since the radar start (the sync pulse).
    RadarStart,
}

/// Inputs and options of [`convert`].
#[derive(Debug, Clone)]
pub struct ConvertOptions {
    /// Metadata of the new recording (its intrinsics' size is taken from the AEDAT stream).
    pub meta: RecordingMeta,
    /// TI UART parser options.
    pub uart: UartOptions,
    /// Clock of the altimeter CSV.
    pub altimeter_clock: AltimeterClock,
    /// Optional folder of YOLO label files (one per frame); without it every frame is labelled absent.
    pub yolo_labels: Option<PathBuf>,
    /// YOLO class id of a person.
    pub person_class: u32,
}

/// What [`convert`] wrote.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ConvertReport {
    /// APS frames.
    pub frames: u64,
    /// DVS events.
    pub events: u64,
    /// Radar frames.
    pub radar_frames: u64,
    /// Radar detections.
    pub detections: u64,
    /// Altimeter samples.
    pub altitude_samples: u64,
    /// Time of the first external trigger, µs on the recording clock.
    pub trigger_us: Option<i64>,
    /// Non-fatal findings (no trigger, UART issues, no labels).
    pub warnings: Vec<String>,
}

/// `t - origin`, or an error naming the AEDAT file and the packet at byte `at` when it wraps.
fn rebase(t: i64, origin: i64, aedat: &Path, at: u64, what: &str) -> Result<i64, DataError> {
    t.checked_sub(origin).ok_or_else(|| {
        DataError::at(
            aedat,
            at,
            format!(
                "{what} at t = {t} µs, {origin} µs being the first packet's time: expected a \
                 time within i64 µs of it"
            ),
        )
    })
}

/// Builds the recording folder `out` from the three logs (see the module docs).
pub fn convert(
    aedat: &Path,
    uart: &Path,
    altimeter: &Path,
    out: &Path,
    opts: &ConvertOptions,
) -> Result<ConvertReport, DataError> {
    let mut report = ConvertReport::default();
    let mut reader = AedatReader::open(aedat)?;
    let streams = reader.streams().to_vec();
    let size = streams
        .iter()
        .filter(|s| matches!(s.kind, StreamKind::Events | StreamKind::Frames))
        .find_map(|s| s.size)
        .ok_or_else(|| {
            DataError::parse(
                aedat,
                0,
                "no events or frames stream with a size (sizeX, sizeY)",
            )
        })?;
    let first_of = |kind| streams.iter().find(|s| s.kind == kind).map(|s| s.id);
    let (ev_id, fr_id, imu_id, tr_id) = (
        first_of(StreamKind::Events),
        first_of(StreamKind::Frames),
        first_of(StreamKind::Imu),
        first_of(StreamKind::Triggers),
    );
    let mut meta = opts.meta.clone();
    meta.intrinsics.width = size.0 as u32;
    meta.intrinsics.height = size.1 as u32;
    let mut w = RecordingWriter::create(out, &meta)?;
    let mut origin: Option<i64> = None;
    let mut trigger: Option<i64> = None;
    let mut frame_times = Vec::new();
    let (mut t_min, mut t_max) = (i64::MAX, i64::MIN);
    // Not `for p in reader.by_ref()`: the loop asks the reader where each packet was.
    #[allow(clippy::while_let_on_iterator)]
    while let Some(p) = reader.next() {
        let p = p?;
        // Timestamps are rebased on the first packet's: checked, a wrapped time would put a
        // packet anywhere in the recording.
        let at = reader.packet_offset();
        let first_t = match &p {
            Packet::Events { events, .. } => events.first().map(|e| e.t_us),
            Packet::Frame { frame, .. } => Some(frame.t_us),
            Packet::Imu { samples, .. } => samples.first().map(|s| s.t_us),
            Packet::Triggers { triggers, .. } => triggers.first().map(|t| t.t_us),
            Packet::Other { .. } => None,
        };
        let Some(first_t) = first_t else { continue };
        let o = *origin.get_or_insert(first_t);
        let rebase = |t: i64, what: &str| rebase(t, o, aedat, at, what);
        match p {
            Packet::Events { stream, mut events } if Some(stream) == ev_id => {
                for e in &mut events {
                    e.t_us = rebase(e.t_us, "an event")?;
                    t_min = t_min.min(e.t_us);
                    t_max = t_max.max(e.t_us);
                }
                report.events += events.len() as u64;
                w.write_events(&events)?;
            }
            Packet::Frame { stream, mut frame } if Some(stream) == fr_id => {
                frame.t_us = rebase(frame.t_us, "a frame")?;
                frame.exposure_begin_us = rebase(frame.exposure_begin_us, "a frame's exposure")?;
                frame.exposure_end_us = rebase(frame.exposure_end_us, "a frame's exposure")?;
                frame_times.push((frame.t_us, report.frames as u32));
                report.frames += 1;
                w.write_frame(&frame)?;
            }
            Packet::Imu {
                stream,
                mut samples,
            } if Some(stream) == imu_id => {
                for s in &mut samples {
                    s.t_us = rebase(s.t_us, "an IMU sample")?;
                }
                w.write_imu(&samples)?;
            }
            Packet::Triggers {
                stream,
                mut triggers,
            } if Some(stream) == tr_id => {
                for t in &mut triggers {
                    t.t_us = rebase(t.t_us, "a trigger")?;
                }
                if trigger.is_none() {
                    trigger = triggers
                        .iter()
                        .find(|t| EXTERNAL_TRIGGER_SOURCES.contains(&t.source))
                        .map(|t| t.t_us);
                }
                w.write_triggers(&triggers)?;
            }
            _ => {}
        }
    }
    let origin = origin.unwrap_or(0);
    meta.extra
        .insert("dv_time_origin_us".into(), toml::Value::Integer(origin));
    meta.extra.insert(
        "source_aedat".into(),
        toml::Value::String(aedat.display().to_string()),
    );
    meta.extra.insert(
        "source_uart".into(),
        toml::Value::String(uart.display().to_string()),
    );
    if t_max >= t_min {
        meta.duration_s = (t_max as i128 - t_min as i128) as f64 * 1e-6;
    }
    report.trigger_us = trigger;
    let t_radar = trigger.unwrap_or_else(|| {
        report.warnings.push(format!(
            "{}: no external trigger; the radar is taken to start at t = 0",
            aedat.display()
        ));
        0
    });

    // Radar.
    let fps = meta.radar.frame_rate_hz;
    let mut first_fn: Option<u32> = None;
    for item in UartReader::open(uart, opts.uart)? {
        match item? {
            UartItem::Issue(i) => report.warnings.push(format!("{}: {i}", uart.display())),
            UartItem::Frame(f) => {
                let k0 = *first_fn.get_or_insert(f.frame_number);
                let Some(k) = f.frame_number.checked_sub(k0) else {
                    report.warnings.push(format!(
                        "{}: at byte {}: frame number {} before the first {k0}; frame skipped",
                        uart.display(),
                        f.offset,
                        f.frame_number
                    ));
                    continue;
                };
                let t = t_radar
                    .checked_add((k as f64 * 1e6 / fps).round() as i64)
                    .ok_or_else(|| {
                        DataError::at(
                            uart,
                            f.offset,
                            format!(
                                "radar frame {k} after the trigger at t = {t_radar} µs: a time \
                                 that fits i64 µs at {fps} frames/s"
                            ),
                        )
                    })?;
                let dets: Vec<_> = f.points.iter().map(|p| p.to_detection(t, k)).collect();
                report.radar_frames += 1;
                report.detections += dets.len() as u64;
                w.write_detections(&dets)?;
            }
        }
    }

    // Altimeter.
    let shift = match opts.altimeter_clock {
        // origin = i64::MIN has no negation; then every altimeter time overflows below anyway.
        AltimeterClock::Dv => origin.checked_neg().unwrap_or(i64::MAX),
        AltimeterClock::RadarStart => t_radar,
    };
    let mut rows = CsvRows::open(altimeter, ["t_us", "height_m"])?;
    while let Some(line) = rows.next_row()? {
        let t: i64 = rows.field(line, 0)?;
        let h = rows.finite(line, 1)?;
        rows.check_time(line, t)?;
        let shifted = t.checked_add(shift).ok_or_else(|| {
            DataError::parse(
                altimeter,
                line,
                format!(
                    "t_us = {t} moved by {shift} µs onto the recording clock: expected a time \
                     that fits i64 µs"
                ),
            )
        })?;
        w.write_altitude(shifted, h)?;
        report.altitude_samples += 1;
    }

    // Labels.
    let labels = match &opts.yolo_labels {
        Some(dir) => import_yolo(dir, &frame_times, opts.person_class)?,
        None => {
            report.warnings.push(
                "no YOLO labels given: every frame is labelled absent (import them with label::import_yolo)"
                    .into(),
            );
            frame_times
                .iter()
                .map(|&(t_us, frame)| Label {
                    t_us,
                    frame,
                    present: false,
                    bbox: [0.0; 4],
                })
                .collect()
        }
    };
    for l in &labels {
        w.write_label(l)?;
    }
    *w.meta_mut() = meta;
    w.finish()?;
    Ok(report)
}
