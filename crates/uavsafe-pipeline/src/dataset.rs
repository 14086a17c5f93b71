//! A dataset's calibration look-up and its test frames at a model's input size.

use std::path::{Path, PathBuf};

use uavsafe_data::DatasetManifest;
use uavsafe_data::calibration::Calibration;
use uavsafe_data::frame_dataset::{CacheConfig, CacheDtype, FrameDataset};
use uavsafe_data::tensor::TensorSpec;

use crate::error::PipelineError;

/// The tensor downscale factor of a model whose input is `height` rows (260 / factor).
pub fn downscale_for_height(height: usize) -> Result<u32, PipelineError> {
    (1..=8u32)
        .find(|&s| 260 / s as usize == height)
        .ok_or_else(|| {
            PipelineError::Input(format!(
                "the model's input height {height} is not 260 / an integer"
            ))
        })
}

/// DATA/calibration.toml, else OUT/calibration.toml, else a homography estimated from
/// DATA/calibration/ into OUT/calibration.toml, else none (the radar channel stays zero).
/// `on_note` hears what is being done (an estimate, its warnings, a stale file estimated again).
pub fn ensure_calibration(
    data: &Path,
    out: &Path,
    on_note: &mut dyn FnMut(String),
) -> Result<Option<Calibration>, PipelineError> {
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

/// Opens `recordings` of the dataset in `data` (all of its recordings when `None`) at a model
/// input of `height` rows, with a tensor cache in `scratch/cache` and the dataset's calibration
/// ([`ensure_calibration`], an estimate going to `scratch`); returns the recording names and the
/// dataset.
pub fn open_test_dataset(
    data: &Path,
    recordings: Option<&[String]>,
    height: usize,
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
    let downscale = downscale_for_height(height)?;
    let calibration = ensure_calibration(data, scratch, &mut |_| {})?;
    let paths: Vec<PathBuf> = names.iter().map(|n| data.join(n)).collect();
    let cache = CacheConfig {
        dir: scratch.join("cache"),
        dtype: CacheDtype::U8,
    };
    let test = FrameDataset::new(
        &paths,
        TensorSpec { downscale },
        calibration.as_ref(),
        Some(&cache),
    )?;
    Ok((names, test))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn downscale_follows_the_height() {
        assert_eq!(downscale_for_height(260).unwrap(), 1);
        assert_eq!(downscale_for_height(130).unwrap(), 2);
        assert_eq!(downscale_for_height(65).unwrap(), 4);
        assert!(matches!(
            downscale_for_height(100),
            Err(PipelineError::Input(_))
        ));
    }

    #[test]
    fn no_calibration_anywhere_is_none() {
        let dir = tempfile::tempdir().unwrap();
        let mut notes = Vec::new();
        let c = ensure_calibration(dir.path(), dir.path(), &mut |n| notes.push(n)).unwrap();
        assert!(c.is_none());
        assert!(notes.is_empty());
    }

    #[test]
    fn a_folder_without_a_manifest_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        assert!(matches!(
            open_test_dataset(dir.path(), None, 65, dir.path()),
            Err(PipelineError::Data(_))
        ));
    }
}
