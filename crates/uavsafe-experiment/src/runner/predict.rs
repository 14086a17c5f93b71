//! The prediction stage: each trained run's test predictions under every sensor set and test
//! condition, saved as its `predictions.json` (the file whose presence marks a run done).

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use uavsafe_data::frame_dataset::FrameDataset;
use uavsafe_eval::StageTime;

use super::Context;
use super::dataset::FoldDatasets;
use super::files::{write_json_atomic, write_timings};
use super::layout::Layout;
use super::monitor::ZeroCounts;
use super::train::PendingRun;
use crate::error::ExperimentError;
use crate::plan::{ExperimentPlan, TestCondition};
use crate::sensor_set::SensorSet;
use crate::timing::{self, Clock};

/// One run's test predictions under every sensor set.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct RunPredictions {
    /// Labels of the test frames, in dataset order.
    pub truths: Vec<uavsafe_eval::Truth>,
    /// (recording, frame) of each test frame.
    pub frames: Vec<(String, u32)>,
    /// Sensor-set key → one prediction per test frame.
    pub sensors: BTreeMap<String, Vec<uavsafe_eval::Prediction>>,
    /// Test-condition key → predictions (all sensors on) on the test acquisitions simulated again
    /// under that condition, with their own labels.
    #[serde(default)]
    pub conditions: BTreeMap<String, ConditionPredictions>,
}

/// Predictions on the test acquisitions of one test condition.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct ConditionPredictions {
    /// Labels of the condition's test frames, in dataset order.
    pub truths: Vec<uavsafe_eval::Truth>,
    /// One prediction per frame.
    pub predictions: Vec<uavsafe_eval::Prediction>,
    /// For a condition evaluated through the health monitor: how many frames it zeroed what.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zeroed: Option<ZeroCounts>,
}

/// Predicts with every trained model of a fold (`models[i]` is the final model folder of
/// `pending[i]`) and writes each run's `predictions.json`; the time goes to the `predict` stage,
/// saved after each run.
pub(crate) fn predict_fold(
    ctx: &Context,
    layout: &Layout,
    data: &FoldDatasets,
    pending: &[PendingRun],
    models: &[PathBuf],
    stages: &mut BTreeMap<String, StageTime>,
) -> Result<(), ExperimentError> {
    for (r, model_path) in pending.iter().zip(models) {
        let clock = Clock::start();
        let device = ctx.backend.device()?;
        let mut net = uavsafe_nn::load_model(model_path, &device)?;
        let mut predictions = predict_sets(&mut net, &data.test, &ctx.plan.sensor_sets)?;
        for c in &data.conditions {
            // What the monitor zeroed at each frame, for a condition evaluated through it.
            let prepare = |rec: &str, frame: u32, t: &mut [f32]| {
                if let Some(m) = &c.monitor {
                    m.apply(rec, frame, t);
                }
            };
            let p = uavsafe_pipeline::predict_dataset_with(
                &mut net,
                &c.data,
                &[SensorSet::All],
                &prepare,
            )?;
            let predictions_all = p.sensors.into_values().next().unwrap_or_default();
            predictions.conditions.insert(
                c.key.clone(),
                ConditionPredictions {
                    truths: p.truths,
                    predictions: predictions_all,
                    zeroed: c.monitor.as_ref().map(|m| m.counts),
                },
            );
        }
        write_json_atomic(&Layout::predictions_in(&r.run_dir), &predictions)?;
        timing::add(stages, "predict", clock.elapsed());
        write_timings(layout, stages)?;
    }
    Ok(())
}

/// Predictions of `model` on every frame of `test` under every sensor set (no conditions), by
/// the one prediction loop ([`uavsafe_pipeline::predict_dataset`]).
fn predict_sets(
    model: &mut uavsafe_nn::Model,
    test: &FrameDataset,
    sets: &[SensorSet],
) -> Result<RunPredictions, ExperimentError> {
    let p = uavsafe_pipeline::predict_dataset(model, test, sets)?;
    Ok(RunPredictions {
        truths: p.truths,
        frames: p.frames,
        sensors: p.sensors,
        conditions: BTreeMap::new(),
    })
}

/// Reads a run's `predictions.json`.
pub(crate) fn read_predictions(path: &Path) -> Result<RunPredictions, ExperimentError> {
    let text = fs::read_to_string(path).map_err(|e| ExperimentError::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| ExperimentError::Format {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// `true` when `path` holds a run's predictions that parse and cover the plan's sensor sets and
/// `conditions`: only then is the run kept on resume (anything else, from a version without
/// atomic writes or one that had fewer test conditions, or from a bad disk, is predicted again
/// and replaced).
pub(crate) fn predictions_complete(
    path: &Path,
    plan: &ExperimentPlan,
    conditions: &[TestCondition],
) -> bool {
    read_predictions(path).is_ok_and(|p| {
        plan.sensor_sets.iter().all(|s| {
            p.sensors
                .get(s.key())
                .is_some_and(|v| v.len() == p.truths.len())
        }) && p.frames.len() == p.truths.len()
            && conditions.iter().all(|c| p.conditions.contains_key(&c.key))
    })
}
