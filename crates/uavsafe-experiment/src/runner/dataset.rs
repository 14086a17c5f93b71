//! The data a run trains and tests on: the dataset folder (given, or simulated into `OUT/data`)
//! and the frame datasets of one fold, their tensors cached before training starts.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use uavsafe_data::DatasetManifest;
use uavsafe_data::calibration::Calibration;
use uavsafe_data::folds::Fold;
use uavsafe_data::frame_dataset::{CacheConfig, CacheDtype, FrameDataset};
use uavsafe_data::tensor::TensorSpec;

use super::layout::Layout;
use super::monitor::MonitorZeroing;
use super::{Context, Event};
use crate::error::ExperimentError;
use crate::plan::TestCondition;

/// The dataset folder: `--data`, or `OUT/data` simulated (resumably) from the plan.
pub(crate) fn ensure_data(
    ctx: &Context,
    layout: &Layout,
    on_event: &mut dyn FnMut(Event<'_>) -> ControlFlow<()>,
) -> Result<PathBuf, ExperimentError> {
    if let Some(d) = &ctx.data {
        if !d.join("dataset.toml").exists() {
            return Err(ExperimentError::Plan(format!(
                "{}: not a dataset (no dataset.toml); run `uavsafe simulate --out {}` or convert your recordings",
                d.display(),
                d.display()
            )));
        }
        return Ok(d.clone());
    }
    let dir = layout.data();
    if dir.join("dataset.toml").exists() {
        match DatasetManifest::load(&dir) {
            Ok(_) => return Ok(dir),
            // Ours to rebuild: the simulator keeps the complete recordings and lists them again.
            Err(e) => {
                let _ = on_event(Event::Stage(format!("{e}; writing it again")));
            }
        }
    }
    let _ = on_event(Event::Stage(format!(
        "simulating {} acquisitions × {} s into {}",
        ctx.plan.sim.only.as_ref().map_or(30, Vec::len),
        ctx.plan.sim.duration_s,
        dir.display()
    )));
    let opts = uavsafe_sim::SimOptions {
        out: dir.clone(),
        duration_s: ctx.plan.sim.duration_s,
        only: ctx.plan.sim.only.clone(),
        seed: ctx.plan.sim.seed,
        ..uavsafe_sim::SimOptions::default()
    };
    let summary = uavsafe_sim::simulate_dataset(&opts, &|_| {})?;
    let n = summary.simulated.len() + summary.skipped.len();
    let _ = on_event(Event::Sim { done: n, total: n });
    Ok(dir)
}

/// The datasets of one fold: training, test, and the test acquisitions under each condition.
pub(crate) struct FoldDatasets {
    /// The training acquisitions.
    pub train: FrameDataset,
    /// Held-out training acquisitions that pick each run's epochs.
    pub validation: Option<FrameDataset>,
    /// The test acquisitions, clean.
    pub test: FrameDataset,
    /// The test acquisitions simulated again under each test condition.
    pub conditions: Vec<ConditionSet>,
}

/// The test acquisitions of one test condition.
pub(crate) struct ConditionSet {
    /// The condition's key.
    pub key: String,
    /// Its recordings.
    pub data: FrameDataset,
    /// What the live sensor-health monitor zeroes at each frame, for a condition evaluated
    /// through it.
    pub monitor: Option<MonitorZeroing>,
}

impl FoldDatasets {
    /// Opens the fold's datasets at the plan's input size, with the shared tensor cache.
    pub(crate) fn open(
        ctx: &Context,
        layout: &Layout,
        data_dir: &Path,
        fold: &Fold,
        conditions: &[TestCondition],
        calibration: Option<&Calibration>,
    ) -> Result<Self, ExperimentError> {
        let spec = TensorSpec {
            downscale: ctx.plan.downscale,
        };
        let cache = cache_config(layout);
        let open = |dirs: &[PathBuf]| FrameDataset::new(dirs, spec, calibration, Some(&cache));
        let paths =
            |names: &[String]| -> Vec<PathBuf> { names.iter().map(|n| data_dir.join(n)).collect() };
        let mut faulted = Vec::new();
        for c in conditions {
            let dirs: Vec<PathBuf> = fold
                .test
                .iter()
                .map(|n| {
                    layout
                        .condition(c.recordings_key(&ctx.plan.conditions))
                        .join(n)
                })
                .collect();
            let data = open(&dirs)?;
            let monitor = if c.health_monitor {
                Some(MonitorZeroing::replay(&dirs, &data, calibration)?)
            } else {
                None
            };
            faulted.push(ConditionSet {
                key: c.key.clone(),
                data,
                monitor,
            });
        }
        Ok(Self {
            train: open(&paths(&fold.train))?,
            validation: if fold.validation.is_empty() {
                None
            } else {
                Some(open(&paths(&fold.validation))?)
            },
            test: open(&paths(&fold.test))?,
            conditions: faulted,
        })
    }

    /// Builds every tensor of the fold now (into the cache), so that training times are those
    /// of training.
    pub(crate) fn fill_cache(&self) -> Result<(), ExperimentError> {
        for ds in [&self.train, &self.test]
            .into_iter()
            .chain(self.validation.as_ref())
            .chain(self.conditions.iter().map(|c| &c.data))
        {
            (0..ds.len())
                .into_par_iter()
                .try_for_each(|i| ds.get(i).map(|_| ()))?;
        }
        Ok(())
    }
}

/// The tensor cache of the experiment (u8 tensors in `OUT/cache`, shared by all runs).
pub(crate) fn cache_config(layout: &Layout) -> CacheConfig {
    CacheConfig {
        dir: layout.cache(),
        dtype: CacheDtype::U8,
    }
}
