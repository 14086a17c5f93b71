//! Re-simulation of the test conditions: the faults that are not zeros (a frozen RGB frame, low
//! light, lens dirt) are evaluated on the test acquisitions simulated again under the condition
//! (same scene and seed), into `OUT/conditions/KEY/REC/`.

use std::fs;
use std::ops::ControlFlow;
use std::path::Path;

use rayon::prelude::*;
use uavsafe_data::Recording;
use uavsafe_data::folds::Fold;

use super::layout::Layout;
use super::{Context, Event};
use crate::error::ExperimentError;
use crate::plan::TestCondition;

/// What became of the plan's test conditions.
pub(crate) struct ConditionData {
    /// Keys whose test recordings all exist (in plan order).
    pub ready: Vec<TestCondition>,
    /// Lines for the report (skipped conditions, reproducibility checks).
    pub notes: Vec<String>,
}

/// Simulates every test acquisition of every fold again under each of the plan's test conditions
/// (resumable: a complete recording folder is kept). A recording can be simulated again only
/// when the simulator made it with its default sensor models (its `recording.toml` names the
/// simulator, and its camera and mount are the defaults); otherwise the conditions are skipped
/// with a note.
pub(crate) fn ensure_conditions(
    ctx: &Context,
    layout: &Layout,
    data: &Path,
    folds: &[Fold],
    on_event: &mut dyn FnMut(Event<'_>) -> ControlFlow<()>,
) -> Result<ConditionData, ExperimentError> {
    let mut result = ConditionData {
        ready: Vec::new(),
        notes: Vec::new(),
    };
    if ctx.plan.conditions.is_empty() {
        return Ok(result);
    }
    let mut tests: Vec<&String> = folds.iter().flat_map(|f| &f.test).collect();
    tests.sort();
    tests.dedup();
    let config = uavsafe_sim::SimConfig::default();
    let table = uavsafe_sim::table::acquisitions(ctx.plan.sim.seed);
    let mut sources = Vec::new();
    for name in &tests {
        let meta = Recording::open(&data.join(name))?.meta().clone();
        let spec = table.iter().find(|a| a.name == meta.name);
        let why_not = if !meta.extra.contains_key("simulator") {
            Some("it was not made by the simulator")
        } else if spec.is_none() {
            Some("its name is not in the simulator's acquisition table")
        } else if meta.intrinsics != config.intrinsics || meta.mount != config.mount {
            Some("it was simulated with another camera or mount than the default")
        } else {
            None
        };
        if let Some(why) = why_not {
            result.notes.push(format!(
                "Test conditions ({}) were not evaluated: test recording {name} cannot be simulated again ({why}).",
                keys(&ctx.plan.conditions)
            ));
            return Ok(result);
        }
        let mut spec = spec.expect("checked above").clone();
        spec.seed = meta.seed;
        let mut own = Vec::new();
        for c in &meta.conditions {
            match c.parse::<uavsafe_sim::Condition>() {
                Ok(c) => own.push(c),
                Err(e) => {
                    result.notes.push(format!(
                        "Test conditions were not evaluated: test recording {name} has a condition the simulator cannot read ({e})."
                    ));
                    return Ok(result);
                }
            }
        }
        sources.push((spec, meta.duration_s, own));
    }
    let mut jobs = Vec::new();
    for c in &ctx.plan.conditions {
        if c.recordings_key(&ctx.plan.conditions) != c.key {
            continue;
        }
        let condition = c.parse()?;
        for (spec, duration_s, own) in &sources {
            let dir = layout.condition(&c.key).join(&spec.name);
            if dir.join("recording.toml").is_file() {
                continue;
            }
            let mut conditions = own.clone();
            conditions.push(condition);
            let opts = uavsafe_sim::SimOptions {
                out: layout.condition(&c.key),
                duration_s: *duration_s,
                seed: ctx.plan.sim.seed,
                conditions,
                calibration: false,
                config: config.clone(),
                ..uavsafe_sim::SimOptions::default()
            };
            jobs.push((c.key.clone(), spec.clone(), opts, dir));
        }
    }
    if !jobs.is_empty() {
        let _ = on_event(Event::Stage(format!(
            "simulating {} test recording(s) again under {}",
            jobs.len(),
            ctx.plan
                .conditions
                .iter()
                .map(|c| format!("{} ({})", c.key, c.condition))
                .collect::<Vec<_>>()
                .join(", ")
        )));
        jobs.par_iter()
            .map(|(_, spec, opts, dir)| {
                uavsafe_fs::create_dir_all(&opts.out)?;
                uavsafe_sim::dataset::simulate_recording(spec, opts, dir, &|_| {})?;
                Ok(())
            })
            .collect::<Result<Vec<()>, ExperimentError>>()?;
    }
    check_labels(
        &ctx.plan.conditions,
        &ctx.plan.conditions,
        layout,
        data,
        &tests,
        &mut result,
    );
    Ok(result)
}

/// The plan's test conditions whose recordings of the test acquisitions of `folds` exist, checked
/// as [`ensure_conditions`] checks them, with nothing simulated: for a report of an experiment
/// that is still running. A condition not simulated yet is left out, with a note.
pub(crate) fn ready_conditions(
    ctx: &Context,
    layout: &Layout,
    data: &Path,
    folds: &[Fold],
) -> Result<ConditionData, ExperimentError> {
    let mut result = ConditionData {
        ready: Vec::new(),
        notes: Vec::new(),
    };
    let mut tests: Vec<&String> = folds.iter().flat_map(|f| &f.test).collect();
    tests.sort();
    tests.dedup();
    let simulated: Vec<TestCondition> = ctx
        .plan
        .conditions
        .iter()
        .filter(|c| {
            let done = tests.iter().all(|name| {
                layout
                    .condition(c.recordings_key(&ctx.plan.conditions))
                    .join(name)
                    .join("recording.toml")
                    .is_file()
            });
            if !done {
                result.notes.push(format!(
                    "Test condition `{}` is not in this report: its test recordings are not all simulated yet.",
                    c.key
                ));
            }
            done
        })
        .cloned()
        .collect();
    check_labels(
        &simulated,
        &ctx.plan.conditions,
        layout,
        data,
        &tests,
        &mut result,
    );
    Ok(result)
}

/// Adds every one of `conditions` (of the plan's `all`) to `result.ready`, with a note for each
/// whose labels differ from the clean recordings' on some of `tests`.
fn check_labels(
    conditions: &[TestCondition],
    all: &[TestCondition],
    layout: &Layout,
    data: &Path,
    tests: &[&String],
    result: &mut ConditionData,
) {
    for c in conditions {
        let mut differ = Vec::new();
        for name in tests {
            let a = fs::read(data.join(name).join(uavsafe_data::recording::LABELS_FILE));
            let b = fs::read(
                layout
                    .condition(c.recordings_key(all))
                    .join(name)
                    .join(uavsafe_data::recording::LABELS_FILE),
            );
            if !matches!((a, b), (Ok(a), Ok(b)) if a == b) {
                differ.push(name.as_str());
            }
        }
        if !differ.is_empty() {
            result.notes.push(format!(
                "Under `{}` the labels of {} differ from the clean recording's: that condition's figures use their own labels.",
                c.key,
                differ.join(", ")
            ));
        }
        result.ready.push(c.clone());
    }
}

/// The conditions' keys, comma separated, for a note.
fn keys(conditions: &[TestCondition]) -> String {
    conditions
        .iter()
        .map(|c| c.key.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}
