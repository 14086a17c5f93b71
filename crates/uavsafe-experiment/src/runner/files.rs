//! The runner's small state files (plan.toml, timings.json, wall_s) and its one JSON writer:
//! what lets a killed or finished experiment be resumed and its times add up over invocations.

use std::collections::BTreeMap;
use std::fs;
use std::path::Path;

use serde::Serialize;
use uavsafe_eval::StageTime;
use uavsafe_fs::write_atomic;

use super::layout::Layout;
use crate::error::ExperimentError;
use crate::plan::ExperimentPlan;

/// Writes `value` as compact JSON, atomically ([`uavsafe_fs`]'s rule).
pub(crate) fn write_json_atomic<T: Serialize>(
    path: &Path,
    value: &T,
) -> Result<(), ExperimentError> {
    let text = serde_json::to_vec(value).map_err(|e| ExperimentError::Format {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    Ok(write_atomic(path, &text)?)
}

/// The stage times of earlier invocations; none when the file is missing or unreadable (times
/// are a report, not a result: losing them must not stop a run).
pub(crate) fn read_timings(layout: &Layout) -> BTreeMap<String, StageTime> {
    fs::read_to_string(layout.timings())
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok())
        .unwrap_or_default()
}

/// Saves the stage times (after each stage, so that a killed run keeps what it measured).
pub(crate) fn write_timings(
    layout: &Layout,
    t: &BTreeMap<String, StageTime>,
) -> Result<(), ExperimentError> {
    write_json_atomic(&layout.timings(), t)
}

/// The plan a folder was started with must be the plan it is resumed with: the first invocation
/// writes it, later ones compare. Only the test conditions may change (they decide what the
/// trained models are evaluated on, not what they are trained on): the plan is then rewritten,
/// and the runs whose predictions lack a condition are predicted again, not trained again.
/// Returns a note when the conditions changed.
pub(crate) fn check_plan(
    layout: &Layout,
    plan: &ExperimentPlan,
) -> Result<Option<String>, ExperimentError> {
    let path = layout.plan();
    let to_text = |p: &ExperimentPlan| {
        toml::to_string_pretty(p).map_err(|e| ExperimentError::Format {
            path: path.clone(),
            message: e.to_string(),
        })
    };
    let text = to_text(plan)?;
    match fs::read_to_string(&path) {
        Ok(old) if old == text => Ok(None),
        Ok(old) => {
            let differs = || {
                ExperimentError::Plan(format!(
                    "{} holds a different experiment (its plan.toml differs); use another --out",
                    layout.out().display()
                ))
            };
            let mut before: ExperimentPlan = toml::from_str(&old).map_err(|_| differs())?;
            let keys = |p: &ExperimentPlan| {
                p.conditions
                    .iter()
                    .map(|c| c.key.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let note = format!(
                "test conditions changed from [{}] to [{}]: the trained runs are kept and predicted again",
                keys(&before),
                keys(plan)
            );
            before.conditions.clone_from(&plan.conditions);
            if to_text(&before)? != text {
                return Err(differs());
            }
            write_atomic(&path, text.as_bytes())?;
            Ok(Some(note))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            write_atomic(&path, text.as_bytes())?;
            Ok(None)
        }
        Err(e) => Err(ExperimentError::io(&path, e)),
    }
}

/// Wall seconds of the earlier invocations (0 for a new folder).
pub(crate) fn read_wall(layout: &Layout) -> f64 {
    fs::read_to_string(layout.wall())
        .ok()
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or(0.0)
}

/// Saves the wall seconds of all invocations so far.
pub(crate) fn write_wall(layout: &Layout, wall_s: f64) -> Result<(), ExperimentError> {
    Ok(write_atomic(
        &layout.wall(),
        format!("{wall_s}\n").as_bytes(),
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_resumed_folder_takes_new_test_conditions_but_no_other_change() {
        let tmp = tempfile::tempdir().unwrap();
        let layout = Layout::new(tmp.path());
        let mut plan = ExperimentPlan::tiny();
        plan.conditions.truncate(1);
        assert_eq!(check_plan(&layout, &plan).unwrap(), None);
        assert_eq!(check_plan(&layout, &plan).unwrap(), None);

        let mut more = plan.clone();
        more.conditions = crate::plan::TestCondition::standard();
        let note = check_plan(&layout, &more).unwrap().expect("a note");
        assert!(note.contains("rgb_frozen_monitored"), "{note}");
        // The folder now holds the new plan.
        assert_eq!(ExperimentPlan::load(&layout.plan()).unwrap(), more);

        let mut longer = more.clone();
        longer.epochs_box += 1;
        let err = check_plan(&layout, &longer).unwrap_err().to_string();
        assert!(err.contains("different experiment"), "{err}");
        assert_eq!(ExperimentPlan::load(&layout.plan()).unwrap(), more);
    }
}
