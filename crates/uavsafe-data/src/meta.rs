//! `recording.toml`: the metadata of one recording (DESIGN.md §5), format version 1.

use std::path::Path;

use serde::{Deserialize, Serialize};
use uavsafe_sensors::camera::{Intrinsics, Mount};

use crate::error::DataError;

/// The recording folder format this crate reads and writes.
pub const FORMAT_VERSION: u32 = 1;

/// How the drone moves during an acquisition (paper Table II: h = hover, f = fly); the
/// simulator flies by the same type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FlightMode {
    /// The drone hovers in place with light movements.
    Hover,
    /// The drone flies straight forward, slowly.
    Fly,
}

impl FlightMode {
    /// `"hover"` or `"fly"` (its spelling in `recording.toml`).
    pub fn name(self) -> &'static str {
        match self {
            FlightMode::Hover => "hover",
            FlightMode::Fly => "fly",
        }
    }
}

/// The old name of [`FlightMode`], kept for one release.
#[deprecated(note = "renamed FlightMode (one name with the simulator's)")]
pub type Mode = FlightMode;

/// Background difficulty (paper Table II); the simulator's acquisition table uses the same type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Difficulty {
    /// E.g. a plain wall.
    Easy,
    /// E.g. benches, shelves, a gate.
    Medium,
    /// E.g. aisles of shelves.
    Challenging,
}

/// Summary of the radar configuration that the preprocessing needs (DESIGN.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RadarSummary {
    /// Range resolution, metres.
    pub range_resolution_m: f64,
    /// Velocity resolution, m/s.
    pub velocity_resolution_mps: f64,
    /// Maximum range d_max, metres; radar column values are depth / d_max.
    pub d_max_m: f64,
    /// Doppler threshold v_min: detections with |v| < v_min are rejected on the radar, m/s.
    pub v_min_mps: f64,
    /// Radar frame rate, frames per second.
    pub frame_rate_hz: f64,
}

impl Default for RadarSummary {
    /// The paper's AWR1443 configuration (Table I).
    fn default() -> Self {
        RadarSummary {
            range_resolution_m: 0.178,
            velocity_resolution_mps: 0.12,
            d_max_m: 9.11,
            v_min_mps: 0.36,
            frame_rate_hz: 30.0,
        }
    }
}

/// Contents of `recording.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordingMeta {
    /// Must be [`FORMAT_VERSION`].
    pub format_version: u32,
    /// Unique name, e.g. `f-aisles-1`.
    pub name: String,
    /// Acquisition set, e.g. `f-aisles` (paper Table II).
    pub set: String,
    /// Background description, e.g. `aisles`.
    pub background: String,
    /// Background difficulty.
    pub difficulty: Difficulty,
    /// Hover or fly.
    pub mode: FlightMode,
    /// Walking subject id (0 when unknown or nobody).
    pub subject: u32,
    /// Simulator seed (0 for real recordings).
    pub seed: u64,
    /// Duration in seconds.
    pub duration_s: f64,
    /// Camera intrinsics.
    pub intrinsics: Intrinsics,
    /// Camera pitch and radar position on the drone.
    pub mount: Mount,
    /// Radar parameters.
    pub radar: RadarSummary,
    /// Conditions, e.g. `low-light`, `lens-dirt`.
    #[serde(default)]
    pub conditions: Vec<String>,
    /// Free-form fields (real recordings: rig, operator, source files, ...).
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub extra: toml::Table,
}

impl RecordingMeta {
    /// A meta with the DAVIS346 / paper defaults and the given name, set and mode.
    pub fn new(name: &str, set: &str, mode: FlightMode, difficulty: Difficulty) -> Self {
        RecordingMeta {
            format_version: FORMAT_VERSION,
            name: name.to_string(),
            set: set.to_string(),
            background: String::new(),
            difficulty,
            mode,
            subject: 0,
            seed: 0,
            duration_s: 0.0,
            intrinsics: Intrinsics::default(),
            mount: Mount::default(),
            radar: RadarSummary::default(),
            conditions: Vec::new(),
            extra: toml::Table::new(),
        }
    }

    /// Reads and validates `path` (a `recording.toml`).
    pub fn load(path: &Path) -> Result<Self, DataError> {
        let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
        let meta: RecordingMeta = toml::from_str(&text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].lines().count().max(1) as u64)
                .unwrap_or(0);
            DataError::parse(path, line, e.message().to_string())
        })?;
        meta.validate(path)?;
        Ok(meta)
    }

    /// Checks the version and that the numbers are usable.
    pub fn validate(&self, path: &Path) -> Result<(), DataError> {
        let bad = |msg: String| Err(DataError::parse(path, 0, msg));
        if let Some(why) = uavsafe_fs::name::name_problem(&self.name) {
            return bad(format!(
                "name = {:?} {why}; expected one folder name (it names output files)",
                self.name
            ));
        }
        if self.format_version != FORMAT_VERSION {
            return bad(format!(
                "format_version = {}, expected {FORMAT_VERSION}",
                self.format_version
            ));
        }
        let k = &self.intrinsics;
        if k.width == 0
            || k.height == 0
            || k.fx.is_nan()
            || k.fx <= 0.0
            || k.fy.is_nan()
            || k.fy <= 0.0
        {
            return bad(format!(
                "intrinsics {}x{} fx={} fy={}: expected positive size and focal lengths",
                k.width, k.height, k.fx, k.fy
            ));
        }
        let (d, f) = (self.radar.d_max_m, self.radar.frame_rate_hz);
        if d.is_nan() || d <= 0.0 || f.is_nan() || f <= 0.0 {
            return bad(format!(
                "radar.d_max_m = {}, radar.frame_rate_hz = {}: expected positive values",
                self.radar.d_max_m, self.radar.frame_rate_hz
            ));
        }
        Ok(())
    }

    /// Serialises to TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("RecordingMeta serialises")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_name_that_leaves_its_folder_is_an_error_naming_the_file() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("recording.toml");
        let mut m = RecordingMeta::new("x", "h-wall", FlightMode::Hover, Difficulty::Easy);
        m.name = "../../outside".into();
        std::fs::write(&p, m.to_toml()).unwrap();
        let err = RecordingMeta::load(&p).unwrap_err().to_string();
        assert!(
            err.contains("recording.toml") && err.contains("path separator"),
            "{err}"
        );
    }

    #[test]
    fn toml_round_trip_keeps_every_field() {
        let mut m = RecordingMeta::new(
            "f-aisles-1",
            "f-aisles",
            FlightMode::Fly,
            Difficulty::Challenging,
        );
        m.conditions.push("low-light".into());
        m.extra
            .insert("rig".into(), toml::Value::String("hovergames".into()));
        let text = m.to_toml();
        assert!(text.contains("format_version = 1"), "{text}");
        let back: RecordingMeta = toml::from_str(&text).unwrap();
        assert_eq!(back, m);
    }

    #[test]
    fn wrong_version_is_an_error_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("recording.toml");
        let mut m = RecordingMeta::new("a", "h-wall", FlightMode::Hover, Difficulty::Easy);
        m.format_version = 2;
        std::fs::write(&p, m.to_toml()).unwrap();
        let e = RecordingMeta::load(&p).unwrap_err().to_string();
        assert!(
            e.contains("recording.toml") && e.contains("expected 1"),
            "{e}"
        );
    }
}
