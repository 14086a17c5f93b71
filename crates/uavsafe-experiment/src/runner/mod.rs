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
//!                                               plan's test condition KEY (same scene and seed;
//!                                               a second key with the same condition reads it)
//! OUT/timings.json                              wall and CPU seconds per stage, kept over resumes
//! OUT/runs/MODEL/seed-S/FOLD/                   one training run (uavsafe-nn checkpoint layout)
//! OUT/runs/MODEL/seed-S/FOLD/predictions.json   its test predictions under every sensor set
//! OUT/results.json, OUT/report.md, OUT/*.png|svg, OUT/samples/*.png
//!                                               the report; after each fold but the last an
//!                                               interim one over the folds done so far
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
mod monitor;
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
    if let Some(note) = files::check_plan(&layout, &ctx.plan)? {
        let _ = on_event(Event::Stage(note));
    }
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
    let reporting = Reporting {
        ctx,
        layout: &layout,
        data_dir: &data_dir,
        calibration: calibration.as_ref(),
        conditions: &conditions,
    };
    for (i, fold) in folds.iter().enumerate() {
        let fold_data = FoldData {
            data_dir: &data_dir,
            fold,
            conditions: &conditions.ready,
            calibration: calibration.as_ref(),
        };
        let trained = run_fold(
            ctx,
            &layout,
            &fold_data,
            &mut index,
            total,
            &mut stages,
            on_event,
        )?;
        // A long experiment shows what it has after each fold it finishes, so that one stopped
        // overnight still has a report; the whole one replaces it at the end.
        if trained && i + 1 < folds.len() {
            let _ = on_event(Event::Stage(format!(
                "writing the interim report of folds 1–{} of {}",
                i + 1,
                folds.len()
            )));
            reporting.write(
                &folds[..=i],
                folds.len(),
                &mut stages,
                previous_wall,
                Some(started),
            )?;
        }
    }

    let _ = on_event(Event::Stage("aggregating".into()));
    reporting.write(
        &folds,
        folds.len(),
        &mut stages,
        previous_wall,
        Some(started),
    )
}

/// Writes the report of the folds that are complete so far (every run of the fold has its test
/// predictions) without training, predicting or simulating anything: a look at an experiment
/// that is still running, or was stopped. The plan is the folder's own `plan.toml`; with every
/// fold complete this is the experiment's whole report, else an interim one
/// ([`uavsafe_eval::Interim`]). An error when the folder holds no experiment or no fold is
/// complete.
pub fn report_so_far(
    out: &Path,
    data: Option<&Path>,
    on_event: &mut dyn FnMut(Event<'_>) -> ControlFlow<()>,
) -> Result<Results, ExperimentError> {
    let layout = Layout::new(out);
    let plan_path = layout.plan();
    if !plan_path.is_file() {
        return Err(ExperimentError::Plan(format!(
            "{}: no experiment here (no plan.toml); give the --out of an experiment",
            out.display()
        )));
    }
    let plan = ExperimentPlan::load(&plan_path)?;
    plan.validate()?;
    let data_dir = match data {
        Some(d) => d.to_path_buf(),
        None => layout.data(),
    };
    let manifest = DatasetManifest::load(&data_dir)?;
    let folds = plan.make_folds(&manifest)?;
    let done: Vec<Fold> = folds
        .iter()
        .filter(|f| {
            plan.models.iter().all(|&m| {
                plan.seeds.iter().all(|&s| {
                    predict::predictions_complete(&layout.predictions(m, s, &f.name), &plan, &[])
                })
            })
        })
        .cloned()
        .collect();
    if done.is_empty() {
        return Err(ExperimentError::Plan(format!(
            "{}: no fold has the test predictions of all its {} runs yet; nothing to report",
            out.display(),
            plan.models.len() * plan.seeds.len()
        )));
    }
    let ctx = Context {
        plan,
        data: data.map(Path::to_path_buf),
        out: out.to_path_buf(),
        revision: String::new(),
        backend: BackendConfig::default(),
        jobs: None,
    };
    let mut note = |line: String| {
        let _ = on_event(Event::Stage(line));
    };
    let calibration =
        uavsafe_pipeline::ensure_calibration(&data_dir, layout.out(), Some(&mut note))?;
    let conditions = conditions::ready_conditions(&ctx, &layout, &data_dir, &done)?;
    let mut stages = read_timings(&layout);
    let _ = on_event(Event::Stage(format!(
        "writing the report of {} of {} folds",
        done.len(),
        folds.len()
    )));
    let r = Reporting {
        ctx: &ctx,
        layout: &layout,
        data_dir: &data_dir,
        calibration: calibration.as_ref(),
        conditions: &conditions,
    };
    // The times are the experiment's so far; this look adds nothing to them.
    r.write(&done, folds.len(), &mut stages, read_wall(&layout), None)
}

/// What a report is written from, besides the folds it covers.
struct Reporting<'a> {
    ctx: &'a Context,
    layout: &'a Layout,
    data_dir: &'a Path,
    calibration: Option<&'a Calibration>,
    conditions: &'a ConditionData,
}

impl Reporting<'_> {
    /// Aggregates the runs of `folds` (of `folds_total` in the plan) and writes results.json,
    /// report.md and the figures; interim when `folds` are fewer than the plan's. With
    /// `started` (this invocation's start) the report's time goes into `stages` and the wall time
    /// since into `wall_s`, both saved; without, they are reported as they are.
    fn write(
        &self,
        folds: &[Fold],
        folds_total: usize,
        stages: &mut BTreeMap<String, StageTime>,
        previous_wall: f64,
        started: Option<Instant>,
    ) -> Result<Results, ExperimentError> {
        let clock = Clock::start();
        let mut results = report(
            self.ctx,
            self.layout,
            self.data_dir,
            folds,
            self.calibration,
            self.conditions,
        )?;
        if folds.len() < folds_total {
            results.interim = Some(uavsafe_eval::Interim {
                folds_done: folds.iter().map(|f| f.name.clone()).collect(),
                folds_total,
            });
        }
        if started.is_some() {
            timing::add(stages, "report", clock.elapsed());
        }
        results.stages = stages.clone();
        results.wall_s = previous_wall + started.map_or(0.0, |t| t.elapsed().as_secs_f64());
        uavsafe_eval::write_report(self.layout.out(), &results, &crate::names::vocabulary())?;
        if started.is_some() {
            write_wall(self.layout, results.wall_s)?;
            write_timings(self.layout, stages)?;
        }
        Ok(results)
    }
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
/// `index` counts the experiment's runs so far, of `total`. `true` when it trained any run.
fn run_fold(
    ctx: &Context,
    layout: &Layout,
    f: &FoldData<'_>,
    index: &mut usize,
    total: usize,
    stages: &mut BTreeMap<String, StageTime>,
    on_event: &mut dyn FnMut(Event<'_>) -> ControlFlow<()>,
) -> Result<bool, ExperimentError> {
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
    let pending = train::pending_runs(ctx, layout, fold, f.conditions, index, total, on_event)?;
    if pending.is_empty() {
        return Ok(false);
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
    predict::predict_fold(ctx, layout, &d, &pending, &models, stages)?;
    Ok(true)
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
    results.conditions = BTreeMap::new();
    for c in &conditions.ready {
        let mut text = c.describe();
        if c.health_monitor {
            // The monitor sees the recordings alone: every run of a fold has the same counts.
            let (model, seed) = (ctx.plan.models[0], ctx.plan.seeds[0]);
            let mut counts = Vec::with_capacity(folds.len());
            for f in folds {
                let p = predict::read_predictions(&layout.predictions(model, seed, &f.name))?;
                counts.extend(p.conditions.get(&c.key).and_then(|cp| cp.zeroed));
            }
            text.push_str(&format!(
                " The monitor zeroed {}.",
                monitor::MonitorZeroing::describe(counts)
            ));
        }
        results.conditions.insert(c.key.clone(), text);
    }
    Ok(results)
}
