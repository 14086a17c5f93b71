//! A dataset's calibration look-up and its test frames at a model's input size.

use std::path::{Path, PathBuf};

use uavsafe_data::DatasetManifest;
use uavsafe_data::calibration::Calibration;
use uavsafe_data::frame_dataset::{CacheConfig, CacheDtype, FrameDataset};
use uavsafe_data::tensor::TensorSpec;

use crate::error::PipelineError;

/// The tensor spec that gives a model input of `input` = (height, width) for the recording in
/// `recording`'s camera: [`TensorSpec::for_input`], the one rule, with the recording's
/// intrinsics.
pub fn spec_for_recording(
    recording: &Path,
    input: (usize, usize),
) -> Result<TensorSpec, PipelineError> {
    let rec = uavsafe_data::Recording::open(recording)?;
    Ok(TensorSpec::for_input(&rec.meta().intrinsics, input)?)
}

/// DATA/calibration.toml, else OUT/calibration.toml, else a homography estimated from
/// DATA/calibration/ into OUT/calibration.toml, else none (the radar channel stays zero).
/// `on_note`, when given, hears what is being done (an estimate, its warnings, a stale file
/// estimated again); without it the look-up is quiet.
pub fn ensure_calibration(
    data: &Path,
    out: &Path,
    mut on_note: Option<&mut dyn FnMut(String)>,
) -> Result<Option<Calibration>, PipelineError> {
    let mut on_note = |line: String| {
        if let Some(f) = on_note.as_mut() {
            f(line);
        }
    };
    let given = data.join("calibration.toml");
    if given.exists() {
        return Ok(Some(Calibration::load(&given)?));
    }
    let ours = out.join("calibration.toml");
    if ours.exists() {
        match Calibration::load(&ours) {
            Ok(c) => return Ok(Some(c)),
            // Estimated by an earlier run of this folder: estimated again below.
            Err(e) if data.join("calibration").exists() => {
                on_note(format!("{e}; estimating it again"));
            }
            Err(e) => return Err(e.into()),
        }
    }
    let rec = data.join("calibration");
    if !rec.exists() {
        return Ok(None);
    }
    on_note(format!(
        "estimating the radar homography from {}",
        rec.display()
    ));
    let (cal, warnings) = uavsafe_data::calibration::calibrate_from_recording(&rec, true)?;
    for w in warnings {
        on_note(format!("calibration: {w}"));
    }
    cal.save(&out.join("calibration.toml"))?;
    Ok(Some(cal))
}

/// The calibration of a lone recording (`uavsafe detect`, `uavsafe preview`): the file `given`
/// when set, else [`ensure_calibration`] of the recording's dataset folder (its parent) with a
/// scratch folder of this call's own, so that an estimate is neither written into the dataset
/// nor read back later for another one.
pub fn calibration_for_recording(
    recording: &Path,
    given: Option<&Path>,
    on_note: Option<&mut dyn FnMut(String)>,
) -> Result<Option<Calibration>, PipelineError> {
    if let Some(p) = given {
        return Ok(Some(Calibration::load(p)?));
    }
    let data = recording.parent().unwrap_or(Path::new("."));
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    let scratch = std::env::temp_dir().join(format!(
        "uavsafe-calibration-{}-{nanos}",
        std::process::id()
    ));
    let found = ensure_calibration(data, &scratch, on_note);
    // The estimate was returned; its copy on disk is no use to anyone.
    let _ = std::fs::remove_dir_all(&scratch);
    found
}

/// Opens `recordings` of the dataset in `data` (all of its recordings when `None`) at a model
/// input of `input` = (height, width) ([`spec_for_recording`] of the first one), with a tensor cache in `scratch/cache` and the dataset's calibration
/// ([`ensure_calibration`], an estimate going to `scratch`); returns the recording names and the
/// dataset.
pub fn open_test_dataset(
    data: &Path,
    recordings: Option<&[String]>,
    input: (usize, usize),
    scratch: &Path,
) -> Result<(Vec<String>, FrameDataset), PipelineError> {
    let manifest = DatasetManifest::load(data)?;
    let names: Vec<String> = match recordings {
        Some(r) => r.to_vec(),
        None => manifest.recordings.iter().map(|e| e.name.clone()).collect(),
    };
    if names.is_empty() {
        return Err(PipelineError::Dataset(format!(
            "{}: no recordings to evaluate",
            data.display()
        )));
    }
    let paths: Vec<PathBuf> = names.iter().map(|n| data.join(n)).collect();
    let spec = spec_for_recording(&paths[0], input)?;
    let calibration = ensure_calibration(data, scratch, None)?;
    let cache = CacheConfig {
        dir: scratch.join("cache"),
        dtype: CacheDtype::U8,
    };
    let test = FrameDataset::new(&paths, spec, calibration.as_ref(), Some(&cache))?;
    Ok((names, test))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_calibration_anywhere_is_none() {
        let dir = tempfile::tempdir().unwrap();
        let mut notes = Vec::new();
        let c = ensure_calibration(dir.path(), dir.path(), Some(&mut |n| notes.push(n))).unwrap();
        assert!(c.is_none());
        assert!(notes.is_empty());
    }

    #[test]
    fn a_folder_without_a_manifest_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        assert!(matches!(
            open_test_dataset(dir.path(), None, (65, 86), dir.path()),
            Err(PipelineError::Data(_))
        ));
    }
}
