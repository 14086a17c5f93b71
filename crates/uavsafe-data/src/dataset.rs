//! `dataset.toml`: the list of recordings of a dataset folder with their set, difficulty and mode
//! (DESIGN.md §5). The file starts with `recording_count`, the number of `[[recording]]` tables
//! that follow: a file cut at a table boundary still parses as TOML, and the count tells it from a
//! smaller dataset (hand-written files may leave the count out).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::DataError;
use crate::meta::{Difficulty, FlightMode};
use crate::recording::Recording;

/// File name of the dataset manifest.
pub const DATASET_FILE: &str = "dataset.toml";

/// One recording of a dataset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatasetEntry {
    /// Recording name (unique in the dataset), e.g. `f-aisles-1`.
    pub name: String,
    /// Folder, relative to the dataset folder.
    pub path: PathBuf,
    /// Acquisition set, e.g. `f-aisles`.
    pub set: String,
    /// Background difficulty.
    pub difficulty: Difficulty,
    /// Hover or fly.
    pub mode: FlightMode,
}

/// Contents of `dataset.toml`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DatasetManifest {
    /// Recordings, in a fixed order.
    #[serde(default, rename = "recording")]
    pub recordings: Vec<DatasetEntry>,
}

/// `dataset.toml` as written: the manifest and the count that makes a cut file detectable.
#[derive(Serialize, Deserialize)]
struct ManifestFile {
    /// Number of `[[recording]]` tables (written first; absent in hand-written files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    recording_count: Option<usize>,
    #[serde(default)]
    recording: Vec<DatasetEntry>,
}

impl DatasetManifest {
    /// Reads `<dir>/dataset.toml`; a duplicate name is an error.
    pub fn load(dir: &Path) -> Result<Self, DataError> {
        let path = dir.join(DATASET_FILE);
        let text = std::fs::read_to_string(&path).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => DataError::Missing {
                path: path.clone(),
                what: "dataset manifest",
            },
            _ => DataError::io(&path, e),
        })?;
        if text.trim().is_empty() {
            return Err(DataError::parse(
                &path,
                0,
                "the file is empty: expected `recording_count` and the `[[recording]]` tables (a cut file?)",
            ));
        }
        let file: ManifestFile = toml::from_str(&text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].lines().count().max(1) as u64)
                .unwrap_or(0);
            DataError::parse(&path, line, e.message().to_string())
        })?;
        if let Some(n) = file.recording_count
            && n != file.recording.len()
        {
            return Err(DataError::parse(
                &path,
                text.lines().count() as u64,
                format!(
                    "{} `[[recording]]` tables where `recording_count` says {n}: the file is cut or was edited; expected {n}",
                    file.recording.len()
                ),
            ));
        }
        let m = DatasetManifest {
            recordings: file.recording,
        };
        let mut names = std::collections::HashSet::new();
        for r in &m.recordings {
            if let Some(why) = uavsafe_fs::name::name_problem(&r.name) {
                return Err(DataError::parse(
                    &path,
                    0,
                    format!(
                        "recording name {:?} {why}; expected one folder name (it names output files)",
                        r.name
                    ),
                ));
            }
            if let Some(why) = uavsafe_fs::name::relative_path_problem(&r.path) {
                return Err(DataError::parse(
                    &path,
                    0,
                    format!(
                        "recording `{}`: path {:?} {why}; expected a path inside the dataset folder",
                        r.name,
                        r.path.display()
                    ),
                ));
            }
            if !names.insert(r.name.as_str()) {
                return Err(DataError::parse(
                    &path,
                    0,
                    format!("recording `{}` listed twice; expected unique names", r.name),
                ));
            }
        }
        Ok(m)
    }

    /// Writes `<dir>/dataset.toml` (atomically, with its `recording_count`).
    pub fn save(&self, dir: &Path) -> Result<(), DataError> {
        let path = dir.join(DATASET_FILE);
        let file = ManifestFile {
            recording_count: Some(self.recordings.len()),
            recording: self.recordings.clone(),
        };
        let text = toml::to_string_pretty(&file).map_err(|e| {
            DataError::invalid(path.display().to_string(), format!("serialising: {e}"))
        })?;
        Ok(uavsafe_fs::write_atomic(&path, text.as_bytes())?)
    }

    /// Builds a manifest from the recording folders directly under `dir` (sorted by name).
    pub fn scan(dir: &Path) -> Result<Self, DataError> {
        let mut recordings = Vec::new();
        let entries = std::fs::read_dir(dir).map_err(|e| DataError::io(dir, e))?;
        for entry in entries {
            let entry = entry.map_err(|e| DataError::io(dir, e))?;
            // A folder being written (or left by a killed writer) is not a recording.
            if uavsafe_fs::is_temporary_name(&entry.file_name()) {
                continue;
            }
            let p = entry.path();
            if !p.join(crate::recording::META_FILE).is_file() {
                continue;
            }
            let meta = crate::meta::RecordingMeta::load(&p.join(crate::recording::META_FILE))?;
            recordings.push(DatasetEntry {
                name: meta.name.clone(),
                path: PathBuf::from(p.file_name().unwrap_or_default()),
                set: meta.set.clone(),
                difficulty: meta.difficulty,
                mode: meta.mode,
            });
        }
        recordings.sort_by(|a, b| a.name.cmp(&b.name));
        Ok(DatasetManifest { recordings })
    }

    /// The duration in seconds of every listed recording under `dir`, by name, from its
    /// `recording.toml` (nothing else is read).
    pub fn durations_s(
        &self,
        dir: &Path,
    ) -> Result<std::collections::BTreeMap<String, f64>, DataError> {
        self.recordings
            .iter()
            .map(|r| {
                let path = dir.join(&r.path).join(crate::recording::META_FILE);
                Ok((
                    r.name.clone(),
                    crate::meta::RecordingMeta::load(&path)?.duration_s,
                ))
            })
            .collect()
    }

    /// Opens every listed recording under `dir`.
    pub fn open_all(&self, dir: &Path) -> Result<Vec<Recording>, DataError> {
        self.recordings
            .iter()
            .map(|r| Recording::open(&dir.join(&r.path)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meta::RecordingMeta;

    #[test]
    fn manifest_round_trip_and_duplicate_names() {
        let d = tempfile::tempdir().unwrap();
        let e = |name: &str| DatasetEntry {
            name: name.into(),
            path: name.into(),
            set: "f-aisles".into(),
            difficulty: Difficulty::Challenging,
            mode: FlightMode::Fly,
        };
        let m = DatasetManifest {
            recordings: vec![e("f-aisles-1"), e("f-aisles-2")],
        };
        m.save(d.path()).unwrap();
        assert_eq!(DatasetManifest::load(d.path()).unwrap(), m);
        let dup = DatasetManifest {
            recordings: vec![e("a"), e("a")],
        };
        dup.save(d.path()).unwrap();
        let err = DatasetManifest::load(d.path()).unwrap_err().to_string();
        assert!(
            err.contains("dataset.toml") && err.contains("twice"),
            "{err}"
        );
    }

    #[test]
    fn durations_come_from_each_recordings_meta_and_a_missing_one_is_named() {
        let d = tempfile::tempdir().unwrap();
        let mut m = DatasetManifest::default();
        for (name, s) in [("h-wall-1", 8.0), ("f-aisles-1", 12.5)] {
            let mut meta = RecordingMeta::new(name, "x", FlightMode::Hover, Difficulty::Easy);
            meta.duration_s = s;
            std::fs::create_dir_all(d.path().join(name)).unwrap();
            std::fs::write(
                d.path().join(name).join(crate::recording::META_FILE),
                meta.to_toml(),
            )
            .unwrap();
            m.recordings.push(DatasetEntry {
                name: name.into(),
                path: name.into(),
                set: "x".into(),
                difficulty: Difficulty::Easy,
                mode: FlightMode::Hover,
            });
        }
        let s = m.durations_s(d.path()).unwrap();
        assert_eq!((s["h-wall-1"], s["f-aisles-1"]), (8.0, 12.5));
        std::fs::remove_file(
            d.path()
                .join("f-aisles-1")
                .join(crate::recording::META_FILE),
        )
        .unwrap();
        let err = m.durations_s(d.path()).unwrap_err().to_string();
        assert!(
            err.contains("f-aisles-1") && err.contains("recording.toml"),
            "{err}"
        );
    }

    /// A kill could once leave `dataset.toml` cut anywhere; a cut file cut at a `[[recording]]`
    /// boundary is still valid TOML. Every cut of a written manifest, at every byte, is now an
    /// error naming the file, or (only the final newline cut) the same manifest.
    #[test]
    fn a_cut_manifest_is_an_error_never_a_smaller_dataset() {
        let d = tempfile::tempdir().unwrap();
        let e = |name: &str, mode| DatasetEntry {
            name: name.into(),
            path: name.into(),
            set: name.rsplit_once('-').unwrap().0.into(),
            difficulty: Difficulty::Challenging,
            mode,
        };
        let m = DatasetManifest {
            recordings: vec![
                e("f-aisles-1", FlightMode::Fly),
                e("h-wall-2", FlightMode::Hover),
                e("f-gate-3", FlightMode::Fly),
            ],
        };
        m.save(d.path()).unwrap();
        let path = d.path().join(DATASET_FILE);
        let full = std::fs::read_to_string(&path).unwrap();
        assert!(full.starts_with("recording_count = 3\n"), "{full}");
        let boundaries: Vec<usize> = full
            .match_indices("[[recording]]")
            .map(|(i, _)| i)
            .collect();
        assert_eq!(boundaries.len(), 3);
        // The cut the issue describes: at a table boundary, before the last table.
        std::fs::write(&path, &full[..boundaries[2]]).unwrap();
        let err = DatasetManifest::load(d.path()).unwrap_err().to_string();
        assert!(
            err.contains("dataset.toml") && err.contains("recording_count") && err.contains("cut"),
            "{err}"
        );
        for cut in 0..full.len() {
            std::fs::write(&path, &full[..cut]).unwrap();
            match DatasetManifest::load(d.path()) {
                Ok(back) => assert_eq!(back, m, "cut at byte {cut} loaded as another dataset"),
                Err(err) => assert!(err.to_string().contains("dataset.toml"), "{err}"),
            }
        }
        // A hand-written file without the count still loads.
        std::fs::write(&path, full.replace("recording_count = 3\n", "")).unwrap();
        assert_eq!(DatasetManifest::load(d.path()).unwrap(), m);
    }

    #[test]
    fn names_and_paths_that_leave_the_dataset_folder_are_errors() {
        let d = tempfile::tempdir().unwrap();
        let entry = |name: &str, path: &str| DatasetEntry {
            name: name.into(),
            path: path.into(),
            set: "f-aisles".into(),
            difficulty: Difficulty::Challenging,
            mode: FlightMode::Fly,
        };
        for (e, want) in [
            (entry("../escape", "a"), "path separator"),
            (entry("..", "a"), "`..`"),
            (entry("ok", "../../etc"), "contains `..`"),
            (entry("ok", "/abs"), "absolute"),
        ] {
            DatasetManifest {
                recordings: vec![e],
            }
            .save(d.path())
            .unwrap();
            let err = DatasetManifest::load(d.path()).unwrap_err().to_string();
            assert!(err.contains("dataset.toml") && err.contains(want), "{err}");
        }
    }
}
