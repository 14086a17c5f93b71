//! The live sensor-health monitor's verdict on test recordings: for the test conditions evaluated
//! through it, which channels `uavsafe detect` zeroes at each frame (the recording replayed as
//! sensor streams, as [`uavsafe_live::detect`] does), applied to the experiment's own tensors.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use uavsafe_data::Recording;
use uavsafe_data::calibration::Calibration;
use uavsafe_data::frame_dataset::FrameDataset;
use uavsafe_data::tensor::TensorSpec;
use uavsafe_live::{HealthConfig, Replay, Zeroing};

use crate::error::ExperimentError;

/// How many frames had each modality zeroed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub(crate) struct ZeroCounts {
    /// Frames of the recordings.
    pub frames: usize,
    /// Frames with RGB zeroed.
    pub rgb: usize,
    /// Frames with DVS zeroed (wholly or at hot pixels).
    pub dvs: usize,
    /// Frames with the radar channel zeroed.
    pub radar: usize,
}

/// The monitor's zeroing of every frame of some recordings.
pub(crate) struct MonitorZeroing {
    /// Recording name → frame ordinal → zeroing.
    by_frame: BTreeMap<String, BTreeMap<u32, Zeroing>>,
    spec: TensorSpec,
    dims: (usize, usize),
    /// Totals over the recordings.
    pub counts: ZeroCounts,
}

impl MonitorZeroing {
    /// Replays each of `dirs` through the monitor with its default thresholds (those of
    /// `uavsafe detect`) and keeps each APS frame's zeroing; every sample of `dataset` (the
    /// same recordings) must have one.
    pub(crate) fn replay(
        dirs: &[PathBuf],
        dataset: &FrameDataset,
        calibration: Option<&Calibration>,
    ) -> Result<Self, ExperimentError> {
        let spec = dataset.spec();
        let mut by_frame = BTreeMap::new();
        let mut dims = (0, 0);
        for dir in dirs {
            let rec = Recording::open(dir)?;
            let projector = calibration.map(|c| c.projector(rec.meta().radar.d_max_m));
            let mut replay = Replay::open(&rec, spec, projector, HealthConfig::default())?;
            dims = replay.tensorizer().dims();
            let frames: &mut BTreeMap<u32, Zeroing> =
                by_frame.entry(rec.meta().name.clone()).or_default();
            while let Some(f) = replay.next_frame()? {
                // A missing frame is the watchdog's output for a period without one: the
                // dataset has no sample for it.
                if !f.missing {
                    frames.insert(f.index, f.health.zeroing);
                }
                replay.recycle(f.tensor);
            }
        }
        let mut counts = ZeroCounts::default();
        for (name, frame) in dataset.frame_ids() {
            let z = by_frame
                .get(name)
                .and_then(|r| r.get(&frame))
                .ok_or_else(|| {
                    ExperimentError::Plan(format!(
                        "{name} frame {frame}: the live replay gave no output for this frame"
                    ))
                })?;
            counts.frames += 1;
            counts.rgb += z.rgb as usize;
            counts.dvs += (z.dvs || !z.hot_pixels.is_empty()) as usize;
            counts.radar += z.radar as usize;
        }
        Ok(MonitorZeroing {
            by_frame,
            spec,
            dims,
            counts,
        })
    }

    /// `"RGB on 612 of 720 test frames, DVS on 0, radar on 3"`, summed over `counts`.
    pub(crate) fn describe(counts: impl IntoIterator<Item = ZeroCounts>) -> String {
        let t = counts
            .into_iter()
            .fold(ZeroCounts::default(), |a, c| ZeroCounts {
                frames: a.frames + c.frames,
                rgb: a.rgb + c.rgb,
                dvs: a.dvs + c.dvs,
                radar: a.radar + c.radar,
            });
        format!(
            "RGB on {} of {} test frames, DVS on {}, radar on {}",
            t.rgb, t.frames, t.dvs, t.radar
        )
    }

    /// Zeroes in `tensor` (frame `frame` of `recording`) what the monitor zeroed there.
    pub(crate) fn apply(&self, recording: &str, frame: u32, tensor: &mut [f32]) {
        if let Some(z) = self.by_frame.get(recording).and_then(|r| r.get(&frame)) {
            let (h, w) = self.dims;
            z.apply(tensor, h, w, self.spec.downscale as usize);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use uavsafe_data::tensor::MODALITY_CHANNELS;

    /// A camera that freezes at 0.6 s: the monitor zeroes RGB on the frames after the onset and on
    /// none before, and the zeroing leaves the DVS and radar channels as they were.
    #[test]
    fn a_frozen_camera_is_zeroed_from_its_onset_and_nothing_else_is() {
        let tmp = tempfile::tempdir().unwrap();
        let spec = uavsafe_sim::table::acquisitions(1)
            .into_iter()
            .find(|a| a.name == "h-wall-1")
            .unwrap();
        let opts = uavsafe_sim::SimOptions {
            duration_s: 1.2,
            seed: 1,
            conditions: vec!["frozen@0.6".parse().unwrap()],
            calibration: false,
            config: uavsafe_sim::SimConfig::quarter_resolution(),
            ..uavsafe_sim::SimOptions::default()
        };
        let dir = tmp.path().join("h-wall-1");
        uavsafe_sim::dataset::simulate_recording(&spec, &opts, &dir, &|_| {}).unwrap();
        let dirs = [dir];
        let ds = FrameDataset::new(&dirs, TensorSpec { downscale: 2 }, None, None).unwrap();
        let m = MonitorZeroing::replay(&dirs, &ds, None).unwrap();
        assert_eq!(m.counts.frames, ds.len());
        // 30 frames per second: frame 18 starts at 0.6 s.
        let frozen: Vec<u32> = ds
            .frame_ids()
            .filter(|(r, f)| m.by_frame[*r][f].rgb)
            .map(|(_, f)| f)
            .collect();
        assert!(frozen.iter().all(|&f| f >= 18), "{frozen:?}");
        let after = ds.frame_ids().filter(|(_, f)| *f >= 20).count();
        assert!(frozen.len() >= after, "{frozen:?} of {} frames", ds.len());
        assert_eq!((m.counts.dvs, m.counts.radar), (0, 0));

        let i = ds.len() - 1;
        let s = ds.get(i).unwrap();
        let mut t = s.tensor.clone();
        m.apply(&s.recording, s.frame, &mut t);
        let plane = s.height * s.width;
        let [rgb, dvs, radar] = MODALITY_CHANNELS;
        assert!(
            t[rgb.start * plane..rgb.end * plane]
                .iter()
                .all(|&v| v == 0.0)
        );
        assert!(
            s.tensor[rgb.start * plane..rgb.end * plane]
                .iter()
                .any(|&v| v > 0.0)
        );
        let rest = dvs.start * plane..radar.end * plane;
        assert_eq!(t[rest.clone()], s.tensor[rest]);
    }
}
