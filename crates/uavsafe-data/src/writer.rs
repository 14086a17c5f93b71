//! [`RecordingWriter`]: writes a recording folder v1 atomically (into a temporary folder beside
//! `<dir>`, fsynced and renamed to `<dir>` by [`RecordingWriter::finish`],
//! [`uavsafe_fs::PendingDir`]), so a killed run never leaves a half recording that looks whole.

use std::path::{Path, PathBuf};

use uavsafe_fs::PendingDir;
use uavsafe_sensors::aedat::{AedatWriter, Compression, StreamKind, StreamSpec};
use uavsafe_sensors::{Detection, Event, Frame, Imu, Trigger};

use crate::error::DataError;
use crate::label::Label;
use crate::meta::RecordingMeta;
use crate::recording::{AEDAT_FILE, ALTIMETER_FILE, LABELS_FILE, META_FILE, RADAR_FILE};
use crate::tables::{ALTIMETER_COLUMNS, CsvWriter, LABEL_COLUMNS, RADAR_COLUMNS};

/// Stream ids of the `davis.aedat4` that [`RecordingWriter`] writes.
pub mod stream_id {
    /// `events` (EVTS).
    pub const EVENTS: i32 = 0;
    /// `frames` (FRME).
    pub const FRAMES: i32 = 1;
    /// `imu` (IMUS).
    pub const IMU: i32 = 2;
    /// `triggers` (TRIG).
    pub const TRIGGERS: i32 = 3;
}

/// Writes one recording folder. Rows of each CSV stream must come in non-decreasing time
/// (an earlier row is an error, so that the reader never has to reject the file).
pub struct RecordingWriter {
    pending: PendingDir,
    partial: PathBuf,
    meta: RecordingMeta,
    aedat: AedatWriter<std::io::BufWriter<std::fs::File>>,
    radar: CsvWriter,
    altimeter: CsvWriter,
    labels: CsvWriter,
    last: [Option<i64>; 3],
}

/// The `<dir>.partial` folder that versions before [`uavsafe_fs`] wrote a recording into.
fn legacy_partial_path(dir: &Path) -> PathBuf {
    let mut name = dir.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    dir.with_file_name(name)
}

impl RecordingWriter {
    /// Starts writing `dir`. Fails if `dir` already exists; the temporary folders of killed
    /// writers of `dir` are removed first.
    pub fn create(dir: &Path, meta: &RecordingMeta) -> Result<Self, DataError> {
        meta.validate(&dir.join(META_FILE))?;
        if dir.exists() {
            return Err(DataError::invalid(
                dir.display().to_string(),
                "recording folder already exists; remove it first",
            ));
        }
        let legacy = legacy_partial_path(dir);
        if legacy.exists() {
            std::fs::remove_dir_all(&legacy).map_err(|e| DataError::io(&legacy, e))?;
        }
        let pending = PendingDir::create(dir)?;
        let partial = pending.temporary_path().to_path_buf();
        let size = Some((meta.intrinsics.width as u16, meta.intrinsics.height as u16));
        let spec = |name: &str, kind| StreamSpec {
            name: name.to_string(),
            kind,
            size,
        };
        let streams = [
            spec("events", StreamKind::Events),
            spec("frames", StreamKind::Frames),
            spec("imu", StreamKind::Imu),
            spec("triggers", StreamKind::Triggers),
        ];
        let aedat = AedatWriter::create(partial.join(AEDAT_FILE), &streams, Compression::Lz4)?;
        Ok(RecordingWriter {
            pending,
            radar: CsvWriter::create(&partial.join(RADAR_FILE), &RADAR_COLUMNS)?,
            altimeter: CsvWriter::create(&partial.join(ALTIMETER_FILE), &ALTIMETER_COLUMNS)?,
            labels: CsvWriter::create(&partial.join(LABELS_FILE), &LABEL_COLUMNS)?,
            partial,
            meta: meta.clone(),
            aedat,
            last: [None; 3],
        })
    }

    /// The metadata being written (e.g. to update `duration_s` before finishing).
    pub fn meta_mut(&mut self) -> &mut RecordingMeta {
        &mut self.meta
    }

    fn check_order(&mut self, k: usize, t: i64, what: &str) -> Result<(), DataError> {
        if let Some(prev) = self.last[k]
            && t < prev
        {
            return Err(DataError::invalid(
                self.partial.display().to_string(),
                format!("{what} at t_us = {t} after one at {prev}: expected non-decreasing time"),
            ));
        }
        self.last[k] = Some(t);
        Ok(())
    }

    /// Appends DVS events (one AEDAT packet).
    pub fn write_events(&mut self, ev: &[Event]) -> Result<(), DataError> {
        if ev.is_empty() {
            return Ok(());
        }
        Ok(self.aedat.write_events(stream_id::EVENTS, ev)?)
    }

    /// Appends an APS frame; its size must be the intrinsics' size.
    pub fn write_frame(&mut self, f: &Frame) -> Result<(), DataError> {
        let k = &self.meta.intrinsics;
        if (f.width as u32, f.height as u32) != (k.width, k.height)
            || f.pixels.len() != f.width as usize * f.height as usize * f.format.channels()
        {
            return Err(DataError::invalid(
                self.partial.join(AEDAT_FILE).display().to_string(),
                format!(
                    "frame at t_us = {} is {}x{} with {} bytes: expected {}x{} {:?}",
                    f.t_us,
                    f.width,
                    f.height,
                    f.pixels.len(),
                    k.width,
                    k.height,
                    f.format
                ),
            ));
        }
        Ok(self.aedat.write_frame(stream_id::FRAMES, f)?)
    }

    /// Appends IMU samples.
    pub fn write_imu(&mut self, s: &[Imu]) -> Result<(), DataError> {
        if s.is_empty() {
            return Ok(());
        }
        Ok(self.aedat.write_imu(stream_id::IMU, s)?)
    }

    /// Appends triggers.
    pub fn write_triggers(&mut self, t: &[Trigger]) -> Result<(), DataError> {
        if t.is_empty() {
            return Ok(());
        }
        Ok(self.aedat.write_triggers(stream_id::TRIGGERS, t)?)
    }

    /// Appends radar detections to `radar.csv`.
    pub fn write_detections(&mut self, d: &[Detection]) -> Result<(), DataError> {
        for det in d {
            if !(det.range_m.is_finite()
                && det.azimuth_rad.is_finite()
                && det.doppler_mps.is_finite()
                && det.snr_db.is_finite()
                && det.range_m >= 0.0)
            {
                return Err(DataError::invalid(
                    self.partial.join(RADAR_FILE).display().to_string(),
                    format!("detection {det:?}: expected finite values and range >= 0"),
                ));
            }
            self.check_order(0, det.t_us, "detection")?;
            self.radar.detection(det)?;
        }
        Ok(())
    }

    /// Appends one altimeter sample to `altimeter.csv`.
    pub fn write_altitude(&mut self, t_us: i64, height_m: f32) -> Result<(), DataError> {
        if !height_m.is_finite() {
            return Err(DataError::invalid(
                self.partial.join(ALTIMETER_FILE).display().to_string(),
                format!("height {height_m} at t_us = {t_us}: expected a finite number"),
            ));
        }
        self.check_order(1, t_us, "altitude")?;
        self.altimeter.altitude(t_us, height_m)
    }

    /// Appends one frame label to `labels.csv`.
    pub fn write_label(&mut self, l: &Label) -> Result<(), DataError> {
        l.validate().map_err(|msg| {
            DataError::invalid(self.partial.join(LABELS_FILE).display().to_string(), msg)
        })?;
        self.check_order(2, l.t_us, "label")?;
        self.labels.label(l)
    }

    /// Adds a file `name` that is not part of format v1 (e.g. a calibration recording's
    /// `reflector.csv`), published with the folder.
    pub fn add_file(&mut self, name: &str, bytes: &[u8]) -> Result<(), DataError> {
        let path = self.partial.join(name);
        if let Some(why) = uavsafe_fs::name::name_problem(name).or(matches!(
            name,
            META_FILE | AEDAT_FILE | RADAR_FILE | ALTIMETER_FILE | LABELS_FILE
        )
        .then_some("is a file of format v1"))
        {
            return Err(DataError::invalid(
                path.display().to_string(),
                format!("file name {name:?} {why}; expected another plain file name"),
            ));
        }
        std::fs::write(&path, bytes).map_err(|e| DataError::io(&path, e))
    }

    /// Completes the AEDAT file and the CSVs, writes `recording.toml` and publishes the folder
    /// (every file fsynced, renamed to `<dir>`, the parent fsynced).
    pub fn finish(self) -> Result<(), DataError> {
        let aedat = self.aedat.finish()?;
        let file = aedat
            .into_inner()
            .map_err(|e| DataError::io(self.partial.join(AEDAT_FILE), e.into_error()))?;
        file.sync_all()
            .map_err(|e| DataError::io(self.partial.join(AEDAT_FILE), e))?;
        self.radar.finish()?;
        self.altimeter.finish()?;
        self.labels.finish()?;
        let meta_path = self.partial.join(META_FILE);
        std::fs::write(&meta_path, self.meta.to_toml())
            .map_err(|e| DataError::io(&meta_path, e))?;
        Ok(self.pending.publish()?)
    }
}
