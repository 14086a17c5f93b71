//! The training stage of a fold: which runs are still to do, their configs, and training them
//! (or resuming them from their checkpoints) on the [`scheduler`](super::scheduler)'s workers.

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Instant;

use uavsafe_data::folds::Fold;
use uavsafe_data::frame_dataset::FrameDataset;
use uavsafe_eval::StageTime;
use uavsafe_nn::{ModelConfig, Progress, SqueezeNetVersion, TrainConfig, checkpoint};

use super::dataset::FoldDatasets;
use super::layout::Layout;
use super::predict::predictions_complete;
use super::scheduler::{self, Message};
use super::{Context, Event};
use crate::error::ExperimentError;
use crate::plan::ModelKind;
use crate::plan::TestCondition;
use crate::source::DatasetSource;
use crate::timing;

/// A training run of a fold that has no predictions yet.
pub(crate) struct PendingRun {
    /// The model trained.
    pub model: ModelKind,
    /// Its seed.
    pub seed: u64,
    /// MODEL/seed-S/FOLD.
    pub label: String,
    /// Its folder.
    pub run_dir: PathBuf,
    /// Position among all runs of the experiment (0-based).
    pub index: usize,
    /// The final model folder of the run whose weights start this one (the plan's
    /// `warm_start`): the RGB-only run of the same seed and fold.
    pub warm_from: Option<PathBuf>,
}

/// The runs of `fold` still to do, in plan order; a run whose predictions are complete (every
/// sensor set and every one of `conditions`) is announced as cached and skipped. `index` counts
/// every run of the experiment, done or not.
pub(crate) fn pending_runs(
    ctx: &Context,
    layout: &Layout,
    fold: &Fold,
    conditions: &[TestCondition],
    index: &mut usize,
    total: usize,
    on_event: &mut dyn FnMut(Event<'_>) -> ControlFlow<()>,
) -> Result<Vec<PendingRun>, ExperimentError> {
    let mut pending = Vec::new();
    for &model in &ctx.plan.models {
        for &seed in &ctx.plan.seeds {
            let label = Layout::run_label(model, seed, &fold.name);
            let run_dir = layout.run_dir(model, seed, &fold.name);
            if predictions_complete(&Layout::predictions_in(&run_dir), &ctx.plan, conditions) {
                let flow = on_event(Event::Run {
                    label: label.clone(),
                    index: *index,
                    total,
                    cached: true,
                });
                if flow.is_break() {
                    return Err(ExperimentError::Stopped);
                }
            } else {
                let warm_from = (ctx.plan.warm_start && model.warm_starts()).then(|| {
                    layout
                        .run_dir(ModelKind::RgbOnly, seed, &fold.name)
                        .join("model")
                });
                pending.push(PendingRun {
                    model,
                    seed,
                    label,
                    run_dir,
                    index: *index,
                    warm_from,
                });
            }
            *index += 1;
        }
    }
    Ok(pending)
}

/// The training config of `model` with `seed` under the plan, at the input size of the fold's
/// tensors.
fn train_config(
    ctx: &Context,
    run: &PendingRun,
    train: &FrameDataset,
) -> Result<TrainConfig, ExperimentError> {
    let (model, seed) = (run.model, run.seed);
    let first = train.get(0)?;
    let config = TrainConfig {
        model: ModelConfig {
            variant: model.variant(),
            squeezenet: SqueezeNetVersion::V1_1,
            height: first.height,
            width: first.width,
            head: Default::default(),
        },
        epochs_box: ctx.plan.epochs_box,
        epochs_presence: ctx.plan.epochs_presence,
        batch_size: ctx.plan.batch_size,
        learning_rate: ctx.plan.learning_rate_for(run.warm_from.is_some()),
        adam_epsilon: 1e-8,
        seed,
        curriculum: model.curriculum(),
        frame_stride: ctx.plan.frame_stride,
        augment: ctx.plan.augment,
        lr_schedule: ctx.plan.lr_schedule,
        lr_warmup: ctx.plan.lr_warmup,
        warm_start: run.warm_from.clone(),
        selection: ctx.plan.selection,
        backend: ctx.backend,
    };
    config.validate()?;
    Ok(config)
}

/// Trains (or resumes) every pending run of a fold and returns each run's final model folder, in
/// `pending` order. Runs that warm-start from another run of the fold train after every run that
/// does not, so that their source model exists when they start.
pub(crate) fn train_fold(
    ctx: &Context,
    data: &FoldDatasets,
    pending: &[PendingRun],
    total: usize,
    stages: &mut BTreeMap<String, StageTime>,
    on_event: &mut dyn FnMut(Event<'_>) -> ControlFlow<()>,
) -> Result<Vec<PathBuf>, ExperimentError> {
    let mut models: Vec<Option<PathBuf>> = vec![None; pending.len()];
    for warm in [false, true] {
        let wave: Vec<usize> = (0..pending.len())
            .filter(|&i| pending[i].warm_from.is_some() == warm)
            .collect();
        if wave.is_empty() {
            continue;
        }
        let runs: Vec<&PendingRun> = wave.iter().map(|&i| &pending[i]).collect();
        for (i, m) in wave
            .into_iter()
            .zip(train_wave(ctx, data, &runs, total, stages, on_event)?)
        {
            models[i] = Some(m);
        }
    }
    Ok(models.into_iter().flatten().collect())
}

/// Trains (or resumes) `pending` runs, up to [`concurrency`](scheduler::concurrency) at a time;
/// returns each run's final model folder, in `pending` order, and adds the block's time to `stages` (`train`, and per model `train MODEL`:
/// the wall time of its runs, which overlap when several train at once, and the block's CPU time
/// shared out in proportion). Events reach `on_event` from this thread; a `Break` stops every run
/// after its current epoch (checkpointed, resumable).
fn train_wave(
    ctx: &Context,
    data: &FoldDatasets,
    pending: &[&PendingRun],
    total: usize,
    stages: &mut BTreeMap<String, StageTime>,
    on_event: &mut dyn FnMut(Event<'_>) -> ControlFlow<()>,
) -> Result<Vec<PathBuf>, ExperimentError> {
    let mut configs = Vec::with_capacity(pending.len());
    for r in pending {
        configs.push(train_config(ctx, r, &data.train)?);
    }
    let clock = timing::Clock::start();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let (workers, threads) =
        scheduler::concurrency(ctx.jobs, ctx.backend.kind, pending.len(), cores);
    let on_worker = || {
        if ctx.backend.kind == uavsafe_nn::BackendKind::Tch {
            uavsafe_nn::set_libtorch_threads(threads);
        }
    };
    let task = |i: usize, progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>| {
        let t = Instant::now();
        train_or_resume(
            &configs[i],
            data,
            &pending[i].run_dir,
            &ctx.revision,
            progress,
        )
        .map(|m| (m, t.elapsed().as_secs_f64()))
    };
    let mut on_message = |m: Message<'_, Progress>| match m {
        Message::Started(i) => on_event(Event::Run {
            label: pending[i].label.clone(),
            index: pending[i].index,
            total,
            cached: false,
        }),
        Message::Progress(i, p) => on_event(Event::Train {
            label: &pending[i].label,
            progress: p,
        }),
    };
    let trained = scheduler::run_tasks(
        pending.len(),
        (workers, threads),
        &on_worker,
        &task,
        &mut on_message,
    )?;
    let block = clock.elapsed();
    timing::add(stages, "train", block);
    let run_walls: f64 = trained.iter().map(|(_, w)| w).sum();
    for (r, (_, wall)) in pending.iter().zip(&trained) {
        let share = if run_walls > 0.0 {
            wall / run_walls
        } else {
            0.0
        };
        timing::add(
            stages,
            &format!("train {}", r.model.key()),
            StageTime {
                wall_s: *wall,
                cpu_s: block.cpu_s * share,
            },
        );
    }
    Ok(trained.into_iter().map(|(m, _)| m).collect())
}

/// Trains the run in `dir` (or resumes it) and returns the final model folder.
fn train_or_resume(
    config: &TrainConfig,
    data: &FoldDatasets,
    dir: &Path,
    revision: &str,
    progress: uavsafe_nn::train::ProgressFn<'_>,
) -> Result<PathBuf, ExperimentError> {
    let final_dir = dir.join("model");
    if final_dir.join("model.bpk").exists() {
        return Ok(final_dir);
    }
    let source = DatasetSource::new(&data.train);
    let val = data.validation.as_ref().map(DatasetSource::new);
    let report = if checkpoint::latest(dir)?.is_some() {
        uavsafe_nn::resume(dir, &source, val.as_ref(), progress)?
    } else {
        uavsafe_nn::train(config, &source, val.as_ref(), dir, revision, progress)?
    };
    report.model_dir.ok_or(ExperimentError::Stopped)
}
