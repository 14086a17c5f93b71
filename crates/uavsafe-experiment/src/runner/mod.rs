//! The experiment runner: simulate a dataset when none is given, train every (model, seed, fold),
//! predict under every test-time sensor combination, aggregate over folds and seeds, and write
//! results.json, report.md, PR plots and sample frames. Faults that are not zeros (frozen RGB
//! frame, low light, lens dirt) are evaluated on the test acquisitions simulated again under the
//! condition, with all sensors on.
//!
//! Layout of `OUT/` (every file and folder is written by [`uavsafe_fs`]'s rule, a unique temporary
//! name, fsync, rename, fsync of the folder, so a killed run never leaves a half-written file that
//! looks complete; running the same command again resumes, and what it finds is checked before it
//! is kept: a `predictions.json` or `OUT/calibration.toml` that does not parse is made again, an
//! `OUT/data/dataset.toml` that does not load is written again from the complete recordings):
//!
//! ```text
//! OUT/plan.toml                                 the plan this folder was started with
//! OUT/data/                                     the simulated dataset (only without --data)
//! OUT/calibration.toml                          homography estimated from DATA/calibration/ (if DATA has none)
//! OUT/cache/                                    tensor cache (u8) shared by all runs
//! OUT/conditions/KEY/REC/                       test acquisition REC simulated again under the
//!                                               plan's test condition KEY (same scene and seed)
//! OUT/timings.json                              wall and CPU seconds per stage, kept over resumes
//! OUT/runs/MODEL/seed-S/FOLD/                   one training run (uavsafe-nn checkpoint layout)
//! OUT/runs/MODEL/seed-S/FOLD/predictions.json   its test predictions under every sensor set
//! OUT/results.json, OUT/report.md, OUT/*.png|svg, OUT/samples/*.png
//! ```
//!
//! One module per stage, in the order [`run`] calls them: `layout` (the paths above, built in
//! one place), `files` (plan check, stage times), `dataset` (the dataset folder and a fold's
//! frame datasets), `conditions` (re-simulation of the test conditions), `train` on the
//! `scheduler`'s workers, `predict`, `aggregate` and `samples`.

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Instant;

use uavsafe_data::DatasetManifest;
use uavsafe_data::calibration::Calibration;
use uavsafe_data::folds::Fold;
use uavsafe_eval::{Results, StageTime};
use uavsafe_nn::{BackendConfig, Progress};

use crate::error::ExperimentError;
use crate::plan::{ExperimentPlan, TestCondition};
use crate::timing::{self, Clock};

mod aggregate;
mod conditions;
mod dataset;
mod files;
pub(crate) mod layout;
pub(crate) mod predict;
mod samples;
mod scheduler;
mod train;

use conditions::ConditionData;
use dataset::FoldDatasets;
use files::{read_timings, read_wall, write_timings, write_wall};
use layout::Layout;

/// What the runner reports while it works.
#[derive(Debug)]
pub enum Event<'a> {
    /// A stage starts (a human-readable line).
    Stage(String),
    /// The simulator finished `done` of `total` recordings.
    Sim {
        /// Recordings done.
        done: usize,
        /// Recordings in all.
        total: usize,
    },
    /// Training run `index` of `total` (`label` = MODEL/seed-S/FOLD) starts or is skipped.
    Run {
        /// MODEL/seed-S/FOLD.
        label: String,
        /// 0-based.
        index: usize,
        /// Runs in all.
        total: usize,
        /// `true` when the run had finished before and is not redone.
        cached: bool,
    },
    /// A training step of run `label` (several runs train at once on the CPU backend).
    Train {
        /// MODEL/seed-S/FOLD.
        label: &'a str,
        /// The step or epoch.
        progress: &'a Progress,
    },
}

/// Where an experiment runs.
#[derive(Debug, Clone)]
pub struct Context {
    /// The plan.
    pub plan: ExperimentPlan,
    /// An existing dataset (folder with dataset.toml); `None` = simulate into `OUT/data`.
    pub data: Option<PathBuf>,
    /// Output folder.
    pub out: PathBuf,
    /// Source revision stored in checkpoints.
    pub revision: String,
    /// Backend for training and inference.
    pub backend: BackendConfig,
    /// Training runs at once; `None` = one per core on the CPU backend, one on a GPU.
    pub jobs: Option<usize>,
}

/// Runs (or resumes) the whole experiment and returns its results.
pub fn run(
    ctx: &Context,
    on_event: &mut dyn FnMut(Event<'_>) -> ControlFlow<()>,
) -> Result<Results, ExperimentError> {
    let started = Instant::now();
    let layout = Layout::new(&ctx.out);
    uavsafe_fs::create_dir_all(layout.out())?;
    files::check_plan(&layout, &ctx.plan)?;
    ctx.plan.validate()?;
    let previous_wall = read_wall(&layout);
    let mut stages = read_timings(&layout);

    let clock = Clock::start();
    let data_dir = dataset::ensure_data(ctx, &layout, on_event)?;
    let manifest = DatasetManifest::load(&data_dir)?;
    let mut note = |line: String| {
        let _ = on_event(Event::Stage(line));
    };
    let calibration =
        uavsafe_pipeline::ensure_calibration(&data_dir, layout.out(), Some(&mut note))?;
    let folds = ctx.plan.make_folds(&manifest)?;
    timing::add(&mut stages, "simulate", clock.elapsed());
    if folds.is_empty() {
        return Err(ExperimentError::Plan(format!(
            "{}: the dataset has no recordings the {:?} fold plan can test on",
            data_dir.display(),
            ctx.plan.folds
        )));
    }
    let clock = Clock::start();
    let conditions = conditions::ensure_conditions(ctx, &layout, &data_dir, &folds, on_event)?;
    timing::add(&mut stages, "simulate_conditions", clock.elapsed());
    write_timings(&layout, &stages)?;

    let total = ctx.plan.models.len() * ctx.plan.seeds.len() * folds.len();
    let mut index = 0;
    for fold in &folds {
        let fold_data = FoldData {
            data_dir: &data_dir,
            fold,
            conditions: &conditions.ready,
            calibration: calibration.as_ref(),
        };
        run_fold(
            ctx,
            &layout,
            &fold_data,
            &mut index,
            total,
            &mut stages,
            on_event,
        )?;
    }

    let _ = on_event(Event::Stage("aggregating".into()));
    let clock = Clock::start();
    let mut results = report(
        ctx,
        &layout,
        &data_dir,
        &folds,
        calibration.as_ref(),
        &conditions,
    )?;
    timing::add(&mut stages, "report", clock.elapsed());
    results.stages = stages.clone();
    results.wall_s = previous_wall + started.elapsed().as_secs_f64();
    results.save_json(&layout.results())?;
    uavsafe_eval::write_report(layout.out(), &results, &crate::names::vocabulary())?;
    write_wall(&layout, results.wall_s)?;
    write_timings(&layout, &stages)?;
    Ok(results)
}

/// What one fold's stages read besides the plan.
struct FoldData<'a> {
    data_dir: &'a Path,
    fold: &'a Fold,
    /// The test conditions whose recordings exist.
    conditions: &'a [TestCondition],
    calibration: Option<&'a Calibration>,
}

/// One fold: the runs still to do are trained (after their tensors are cached), then predict.
/// `index` counts the experiment's runs so far, of `total`.
fn run_fold(
    ctx: &Context,
    layout: &Layout,
    f: &FoldData<'_>,
    index: &mut usize,
    total: usize,
    stages: &mut BTreeMap<String, StageTime>,
    on_event: &mut dyn FnMut(Event<'_>) -> ControlFlow<()>,
) -> Result<(), ExperimentError> {
    let fold = f.fold;
    let _ = on_event(Event::Stage(format!(
        "fold {}: train on {} recordings, validate on {}, test on {}",
        fold.name,
        fold.train.len(),
        if fold.validation.is_empty() {
            "none".to_string()
        } else {
            fold.validation.join(", ")
        },
        fold.test.join(", ")
    )));
    let pending = train::pending_runs(ctx, layout, fold, index, total, on_event)?;
    if pending.is_empty() {
        return Ok(());
    }
    let _ = on_event(Event::Stage(format!("indexing fold {}", fold.name)));
    let clock = Clock::start();
    let d = FoldDatasets::open(ctx, layout, f.data_dir, fold, f.conditions, f.calibration)?;
    let _ = on_event(Event::Stage(format!(
        "building the input tensors of fold {} (cached in {})",
        fold.name,
        layout.cache().display()
    )));
    d.fill_cache()?;
    timing::add(stages, "index_and_tensors", clock.elapsed());

    let models = train::train_fold(ctx, &d, &pending, total, stages, on_event)?;
    write_timings(layout, stages)?;
    predict::predict_fold(ctx, layout, &d, &pending, &models, stages)
}

/// The results of all runs with what the report shows besides them: learning curves, sample
/// frames, notes, deviations and what each test condition means.
fn report(
    ctx: &Context,
    layout: &Layout,
    data_dir: &Path,
    folds: &[Fold],
    calibration: Option<&Calibration>,
    conditions: &ConditionData,
) -> Result<Results, ExperimentError> {
    let mut results = aggregate::aggregate(ctx, layout, data_dir, folds, &conditions.ready)?;
    results.learning_curves =
        crate::learning::write_learning_curves(layout.out(), &ctx.plan, folds)?
            .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()));
    results.sample_frames = samples::sample_frames(ctx, layout, data_dir, folds)?;
    results
        .notes
        .splice(0..0, aggregate::notes(ctx, data_dir, calibration));
    results.notes.extend(conditions.notes.iter().cloned());
    results.deviations = ctx.plan.deviations();
    results.conditions = conditions
        .ready
        .iter()
        .map(|c| (c.key.clone(), c.describe()))
        .collect();
    Ok(results)
}
