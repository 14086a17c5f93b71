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

use std::collections::BTreeMap;
use std::fs;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};
use uavsafe_data::calibration::Calibration;
use uavsafe_data::folds::Fold;
use uavsafe_data::frame_dataset::{CacheConfig, CacheDtype, FrameDataset};
use uavsafe_data::tensor::TensorSpec;
use uavsafe_data::{DatasetManifest, Recording};
use uavsafe_eval::report::SampleFrame;
use uavsafe_eval::{FoldData, Results, RunResult};
use uavsafe_fs::write_atomic;
use uavsafe_nn::{
    BackendConfig, ModelConfig, Progress, SqueezeNetVersion, TrainConfig, checkpoint,
};

use rayon::prelude::*;
use uavsafe_eval::StageTime;

use crate::error::ExperimentError;
use crate::plan::{ExperimentPlan, ModelKind, TestCondition};
use crate::sensor_set::SensorSet;
use crate::source::DatasetSource;
use crate::timing::{self, Clock};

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
}

/// What became of the plan's test conditions.
struct ConditionData {
    /// Keys whose test recordings all exist (in plan order).
    ready: Vec<TestCondition>,
    /// Lines for the report (skipped conditions, reproducibility checks).
    notes: Vec<String>,
}

/// Runs (or resumes) the whole experiment and returns its results.
pub fn run(
    ctx: &Context,
    on_event: &mut dyn FnMut(Event<'_>) -> ControlFlow<()>,
) -> Result<Results, ExperimentError> {
    let started = Instant::now();
    let out = &ctx.out;
    uavsafe_fs::create_dir_all(out)?;
    check_plan(out, &ctx.plan)?;
    ctx.plan.validate()?;
    let previous_wall = read_wall(out);
    let mut stages = read_timings(out);

    let clock = Clock::start();
    let data_dir = ensure_data(ctx, on_event)?;
    let manifest = DatasetManifest::load(&data_dir)?;
    let calibration = ensure_calibration(&data_dir, out, on_event)?;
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
    let conditions = ensure_conditions(ctx, &data_dir, &folds, on_event)?;
    timing::add(&mut stages, "simulate_conditions", clock.elapsed());
    write_timings(out, &stages)?;

    let spec = TensorSpec {
        downscale: ctx.plan.downscale,
    };
    let cache = CacheConfig {
        dir: out.join("cache"),
        dtype: CacheDtype::U8,
    };
    let total = ctx.plan.models.len() * ctx.plan.seeds.len() * folds.len();
    let mut index = 0;
    for fold in &folds {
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
        let paths =
            |names: &[String]| -> Vec<PathBuf> { names.iter().map(|n| data_dir.join(n)).collect() };
        // Runs of this fold still to do, in plan order.
        let mut pending: Vec<PendingRun> = Vec::new();
        for &model in &ctx.plan.models {
            for &seed in &ctx.plan.seeds {
                let label = format!("{}/seed-{seed}/{}", model.key(), fold.name);
                let run_dir = out.join("runs").join(&label);
                if predictions_complete(&run_dir.join("predictions.json"), &ctx.plan) {
                    if on_event(Event::Run {
                        label: label.clone(),
                        index,
                        total,
                        cached: true,
                    })
                    .is_break()
                    {
                        return Err(ExperimentError::Stopped);
                    }
                } else {
                    pending.push(PendingRun {
                        model,
                        seed,
                        label,
                        run_dir,
                        index,
                    });
                }
                index += 1;
            }
        }
        if pending.is_empty() {
            continue;
        }
        let _ = on_event(Event::Stage(format!("indexing fold {}", fold.name)));
        let clock = Clock::start();
        let open =
            |dirs: &[PathBuf]| FrameDataset::new(dirs, spec, calibration.as_ref(), Some(&cache));
        let mut faulted = Vec::new();
        for c in &conditions.ready {
            let dirs: Vec<PathBuf> = fold
                .test
                .iter()
                .map(|n| condition_dir(out, &c.key).join(n))
                .collect();
            faulted.push((c.key.clone(), open(&dirs)?));
        }
        let d = FoldDatasets {
            train: open(&paths(&fold.train))?,
            validation: if fold.validation.is_empty() {
                None
            } else {
                Some(open(&paths(&fold.validation))?)
            },
            test: open(&paths(&fold.test))?,
            conditions: faulted,
        };
        // Fill the tensor cache now, so that training times are those of training.
        let _ = on_event(Event::Stage(format!(
            "building the input tensors of fold {} (cached in {})",
            fold.name,
            cache.dir.display()
        )));
        for ds in [&d.train, &d.test]
            .into_iter()
            .chain(d.validation.as_ref())
            .chain(d.conditions.iter().map(|(_, ds)| ds))
        {
            (0..ds.len())
                .into_par_iter()
                .try_for_each(|i| ds.get(i).map(|_| ()))?;
        }
        timing::add(&mut stages, "index_and_tensors", clock.elapsed());

        let mut configs = Vec::with_capacity(pending.len());
        for r in &pending {
            configs.push(train_config(ctx, r.model, r.seed, &d.train)?);
        }
        let clock = Clock::start();
        let trained = train_concurrently(ctx, &d, &pending, &configs, total, on_event)?;
        let block = clock.elapsed();
        timing::add(&mut stages, "train", block);
        // Per model: the wall time of its runs (they overlap when several train at once), and
        // the block's CPU time shared out in proportion.
        let run_walls: f64 = trained.iter().map(|(_, w)| w).sum();
        for (r, (_, wall)) in pending.iter().zip(&trained) {
            let share = if run_walls > 0.0 {
                wall / run_walls
            } else {
                0.0
            };
            timing::add(
                &mut stages,
                &format!("train {}", r.model.key()),
                StageTime {
                    wall_s: *wall,
                    cpu_s: block.cpu_s * share,
                },
            );
        }
        write_timings(out, &stages)?;

        for (r, (model_path, _)) in pending.iter().zip(&trained) {
            let clock = Clock::start();
            let device = ctx.backend.device()?;
            let mut net = uavsafe_nn::load_model(model_path, &device)?;
            let mut predictions = predict_sets(&mut net, &d.test, &ctx.plan.sensor_sets)?;
            for (key, test) in &d.conditions {
                let p = predict_sets(&mut net, test, &[SensorSet::All])?;
                let predictions_all = p.sensors.into_values().next().unwrap_or_default();
                predictions.conditions.insert(
                    key.clone(),
                    ConditionPredictions {
                        truths: p.truths,
                        predictions: predictions_all,
                    },
                );
            }
            write_json_atomic(&r.run_dir.join("predictions.json"), &predictions)?;
            timing::add(&mut stages, "predict", clock.elapsed());
            write_timings(out, &stages)?;
        }
    }

    let _ = on_event(Event::Stage("aggregating".into()));
    let clock = Clock::start();
    let mut results = aggregate(ctx, &data_dir, &folds, &conditions.ready)?;
    results.learning_curves = crate::learning::write_learning_curves(out, &ctx.plan, &folds)?
        .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()));
    results.sample_frames = sample_frames(ctx, &data_dir, &folds)?;
    results
        .notes
        .splice(0..0, notes(ctx, &data_dir, calibration.as_ref()));
    results.notes.extend(conditions.notes.iter().cloned());
    results.deviations = ctx.plan.deviations();
    results.conditions = conditions
        .ready
        .iter()
        .map(|c| (c.key.clone(), c.describe()))
        .collect();
    timing::add(&mut stages, "report", clock.elapsed());
    results.stages = stages.clone();
    results.wall_s = previous_wall + started.elapsed().as_secs_f64();
    results.save_json(&out.join("results.json"))?;
    uavsafe_eval::write_report(out, &results)?;
    write_wall(out, results.wall_s)?;
    write_timings(out, &stages)?;
    Ok(results)
}

/// The datasets of one fold: training, test, and the test acquisitions under each condition.
struct FoldDatasets {
    train: FrameDataset,
    /// Held-out training acquisitions that pick each run's epochs.
    validation: Option<FrameDataset>,
    test: FrameDataset,
    conditions: Vec<(String, FrameDataset)>,
}

fn condition_dir(out: &Path, key: &str) -> PathBuf {
    out.join("conditions").join(key)
}

/// Simulates every test acquisition of every fold again under each of the plan's test conditions
/// (resumable: a complete recording folder is kept). A recording can be simulated again only
/// when the simulator made it with its default sensor models (its `recording.toml` names the
/// simulator, and its camera and mount are the defaults); otherwise the conditions are skipped
/// with a note.
fn ensure_conditions(
    ctx: &Context,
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
        let condition = c.parse()?;
        for (spec, duration_s, own) in &sources {
            let dir = condition_dir(&ctx.out, &c.key).join(&spec.name);
            if dir.join("recording.toml").is_file() {
                continue;
            }
            let mut conditions = own.clone();
            conditions.push(condition);
            let opts = uavsafe_sim::SimOptions {
                out: condition_dir(&ctx.out, &c.key),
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
    for c in &ctx.plan.conditions {
        let mut differ = Vec::new();
        for name in &tests {
            let a = fs::read(data.join(name).join(uavsafe_data::recording::LABELS_FILE));
            let b = fs::read(
                condition_dir(&ctx.out, &c.key)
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
    Ok(result)
}

fn keys(conditions: &[TestCondition]) -> String {
    conditions
        .iter()
        .map(|c| c.key.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

fn read_timings(out: &Path) -> BTreeMap<String, StageTime> {
    fs::read_to_string(out.join("timings.json"))
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok())
        .unwrap_or_default()
}

fn write_timings(out: &Path, t: &BTreeMap<String, StageTime>) -> Result<(), ExperimentError> {
    write_json_atomic(&out.join("timings.json"), t)
}

/// The plan a folder was started with must be the plan it is resumed with.
fn check_plan(out: &Path, plan: &ExperimentPlan) -> Result<(), ExperimentError> {
    let path = out.join("plan.toml");
    let text = toml::to_string_pretty(plan).map_err(|e| ExperimentError::Format {
        path: path.clone(),
        message: e.to_string(),
    })?;
    match fs::read_to_string(&path) {
        Ok(old) if old == text => Ok(()),
        Ok(_) => Err(ExperimentError::Plan(format!(
            "{} holds a different experiment (its plan.toml differs); use another --out",
            out.display()
        ))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            Ok(write_atomic(&path, text.as_bytes())?)
        }
        Err(e) => Err(ExperimentError::io(&path, e)),
    }
}

fn read_wall(out: &Path) -> f64 {
    fs::read_to_string(out.join("wall_s"))
        .ok()
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or(0.0)
}

fn write_wall(out: &Path, wall_s: f64) -> Result<(), ExperimentError> {
    Ok(write_atomic(
        &out.join("wall_s"),
        format!("{wall_s}\n").as_bytes(),
    )?)
}

/// The dataset folder: `--data`, or `OUT/data` simulated (resumably) from the plan.
fn ensure_data(
    ctx: &Context,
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
    let dir = ctx.out.join("data");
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

/// DATA/calibration.toml, else OUT/calibration.toml, else a homography estimated from
/// DATA/calibration/ into OUT/calibration.toml, else none (the radar channel stays zero, with a
/// note in the report): [`uavsafe_pipeline::ensure_calibration`], its notes as [`Event::Stage`].
pub fn ensure_calibration(
    data: &Path,
    out: &Path,
    on_event: &mut dyn FnMut(Event<'_>) -> ControlFlow<()>,
) -> Result<Option<Calibration>, ExperimentError> {
    let mut note = |line: String| {
        let _ = on_event(Event::Stage(line));
    };
    Ok(uavsafe_pipeline::ensure_calibration(data, out, &mut note)?)
}

fn train_config(
    ctx: &Context,
    model: ModelKind,
    seed: u64,
    train: &FrameDataset,
) -> Result<TrainConfig, ExperimentError> {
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
        learning_rate: ctx.plan.learning_rate,
        adam_epsilon: 1e-8,
        seed,
        curriculum: model.curriculum(),
        frame_stride: ctx.plan.frame_stride,
        augment: ctx.plan.augment,
        lr_schedule: ctx.plan.lr_schedule,
        backend: ctx.backend,
    };
    config.validate()?;
    Ok(config)
}

/// A training run of a fold that has no predictions yet.
struct PendingRun {
    model: ModelKind,
    seed: u64,
    /// MODEL/seed-S/FOLD.
    label: String,
    run_dir: PathBuf,
    /// Position among all runs of the experiment (0-based).
    index: usize,
}

/// What a training worker tells the thread that owns the event callback.
enum WorkerMessage {
    Started(usize),
    Progress(usize, Progress),
    Finished(usize, Result<(PathBuf, f64), ExperimentError>),
}

/// How many runs train at once and with how many threads each: on the CPU backends one run per
/// core, capped by `Context::jobs` when set; on a GPU one run at a time. A run of this small
/// network keeps about 1.3 of 2 cores busy on flex; on tch two one-thread runs trained 317
/// samples/s together where one two-thread run trained 276 (`uavsafe bench train --batch 16
/// --height 65 --width 86`, 2 cores).
fn concurrency(ctx: &Context, runs: usize) -> (usize, usize) {
    use uavsafe_nn::BackendKind;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = match (ctx.jobs, ctx.backend.kind) {
        (Some(j), _) => j.max(1),
        (None, BackendKind::Flex | BackendKind::Tch) => cores,
        (None, _) => 1,
    }
    .min(runs.max(1));
    (jobs, (cores / jobs).max(1))
}

/// Trains (or resumes) every pending run, up to [`concurrency`] at a time, each in its own rayon
/// pool; returns each run's final model folder and training wall time, in `pending` order.
/// Events reach `on_event` from this thread; a `Break` stops every run after its current epoch
/// (checkpointed, resumable).
fn train_concurrently(
    ctx: &Context,
    data: &FoldDatasets,
    pending: &[PendingRun],
    configs: &[TrainConfig],
    total: usize,
    on_event: &mut dyn FnMut(Event<'_>) -> ControlFlow<()>,
) -> Result<Vec<(PathBuf, f64)>, ExperimentError> {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    use std::sync::mpsc;

    let (jobs, threads) = concurrency(ctx, pending.len());
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let (tx, rx) = mpsc::channel::<WorkerMessage>();
    let mut results: Vec<Option<Result<(PathBuf, f64), ExperimentError>>> =
        (0..pending.len()).map(|_| None).collect();
    std::thread::scope(|scope| -> Result<(), ExperimentError> {
        for _ in 0..jobs {
            let tx = tx.clone();
            let (next, stop) = (&next, &stop);
            scope.spawn(move || {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build();
                if ctx.backend.kind == uavsafe_nn::BackendKind::Tch {
                    uavsafe_nn::set_libtorch_threads(threads);
                }
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    if i >= pending.len() || stop.load(Ordering::SeqCst) {
                        break;
                    }
                    let _ = tx.send(WorkerMessage::Started(i));
                    let run = || {
                        let t = Instant::now();
                        let mut progress = |p: &Progress| {
                            let _ = tx.send(WorkerMessage::Progress(i, p.clone()));
                            if stop.load(Ordering::SeqCst) {
                                ControlFlow::Break(())
                            } else {
                                ControlFlow::Continue(())
                            }
                        };
                        train_or_resume(
                            &configs[i],
                            data,
                            &pending[i].run_dir,
                            &ctx.revision,
                            &mut progress,
                        )
                        .map(|m| (m, t.elapsed().as_secs_f64()))
                    };
                    let r = match &pool {
                        Ok(pool) => pool.install(run),
                        Err(e) => Err(ExperimentError::Plan(format!(
                            "cannot start a training thread pool: {e}"
                        ))),
                    };
                    let _ = tx.send(WorkerMessage::Finished(i, r));
                }
            });
        }
        drop(tx);
        for msg in rx {
            let flow = match msg {
                WorkerMessage::Started(i) => on_event(Event::Run {
                    label: pending[i].label.clone(),
                    index: pending[i].index,
                    total,
                    cached: false,
                }),
                WorkerMessage::Progress(i, p) => on_event(Event::Train {
                    label: &pending[i].label,
                    progress: &p,
                }),
                WorkerMessage::Finished(i, r) => {
                    let failed = r.is_err();
                    results[i] = Some(r);
                    if failed {
                        ControlFlow::Break(())
                    } else {
                        ControlFlow::Continue(())
                    }
                }
            };
            if flow.is_break() {
                stop.store(true, Ordering::SeqCst);
            }
        }
        Ok(())
    })?;
    let mut out = Vec::with_capacity(pending.len());
    for r in results {
        match r {
            Some(Ok(v)) => out.push(v),
            Some(Err(e)) => return Err(e),
            None => return Err(ExperimentError::Stopped),
        }
    }
    Ok(out)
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

fn read_predictions(path: &Path) -> Result<RunPredictions, ExperimentError> {
    let text = fs::read_to_string(path).map_err(|e| ExperimentError::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| ExperimentError::Format {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Peak F1 / AP per (model, sensors, seed), pooled over folds, then mean ± std over seeds; the
/// bootstrap intervals and the paper's claims ([`crate::claims`]); the PR figures. Also the prior
/// baseline ([`prior_baseline`]) on the test labels of the predictions.
fn aggregate(
    ctx: &Context,
    data: &Path,
    folds: &[Fold],
    conditions: &[TestCondition],
) -> Result<Results, ExperimentError> {
    let mut runs = Vec::new();
    let mut kept = crate::claims::RunTable::new();
    let mut fold_truths: Option<Vec<Vec<uavsafe_eval::Truth>>> = None;
    for &model in &ctx.plan.models {
        for &seed in &ctx.plan.seeds {
            let preds: Vec<RunPredictions> = folds
                .iter()
                .map(|f| {
                    let p = ctx
                        .out
                        .join("runs")
                        .join(model.key())
                        .join(format!("seed-{seed}"))
                        .join(&f.name)
                        .join("predictions.json");
                    read_predictions(&p)
                })
                .collect::<Result<_, _>>()?;
            if fold_truths.is_none() {
                fold_truths = Some(preds.iter().map(|p| p.truths.clone()).collect());
            }
            for &set in &ctx.plan.sensor_sets {
                let data: Vec<FoldData<'_>> = folds
                    .iter()
                    .zip(&preds)
                    .map(|(f, p)| FoldData {
                        name: &f.name,
                        predictions: &p.sensors[set.key()],
                        truths: &p.truths,
                    })
                    .collect();
                let eval = uavsafe_eval::evaluate_folds(&data)?;
                runs.push(RunResult::new(model.key(), set.key(), seed, &eval));
            }
            for c in conditions {
                let mut data = Vec::new();
                for (f, p) in folds.iter().zip(&preds) {
                    let Some(cp) = p.conditions.get(&c.key) else {
                        return Err(ExperimentError::Plan(format!(
                            "the predictions of {}/seed-{seed}/{} have no test condition {:?}; remove that run's predictions.json to redo them",
                            model.key(),
                            f.name,
                            c.key
                        )));
                    };
                    data.push(FoldData {
                        name: &f.name,
                        predictions: &cp.predictions,
                        truths: &cp.truths,
                    });
                }
                let eval = uavsafe_eval::evaluate_folds(&data)?;
                runs.push(RunResult::new(model.key(), &c.key, seed, &eval));
            }
            kept.insert((model, seed), preds);
        }
    }
    // The caller sets the wall time once the report is done.
    let mut results = Results::from_runs(0.0, runs)?;
    results.figures = crate::claims::figures();
    results.notes = crate::claims::add_statistics(
        &mut results,
        &ctx.plan,
        folds,
        &kept,
        conditions,
        &uavsafe_eval::BootstrapConfig::default(),
    )?;
    if let Some(truths) = fold_truths {
        results.prior_peak_f1 = Some(prior_baseline(data, folds, &truths)?);
    }
    Ok(results)
}

/// Pooled peak F1 of the prior baseline: every test frame called present with the mean box of the
/// fold's training frames (what a detector that ignores its input can reach; the floor the trained
/// models must clear).
fn prior_baseline(
    data: &Path,
    folds: &[Fold],
    truths: &[Vec<uavsafe_eval::Truth>],
) -> Result<f64, ExperimentError> {
    let mut fold_preds = Vec::with_capacity(folds.len());
    for (f, t) in folds.iter().zip(truths) {
        let (mut sum, mut n) = ([0f64; 4], 0usize);
        for name in &f.train {
            for l in Recording::open(&data.join(name))?.labels() {
                if l.present {
                    for (s, v) in sum.iter_mut().zip(l.bbox) {
                        *s += v as f64;
                    }
                    n += 1;
                }
            }
        }
        let mean = sum.map(|s| (s / n.max(1) as f64) as f32);
        fold_preds.push(vec![
            uavsafe_eval::Prediction {
                score: 1.0,
                bbox: mean
            };
            t.len()
        ]);
    }
    let data: Vec<FoldData<'_>> = folds
        .iter()
        .zip(&fold_preds)
        .zip(truths)
        .map(|((f, p), t)| FoldData {
            name: &f.name,
            predictions: p,
            truths: t,
        })
        .collect();
    Ok(uavsafe_eval::evaluate_folds(&data)?.pooled.peak_f1.f1)
}

/// A few test frames of the first fold with SAUL's boxes (all sensors and RGB fault) and the truth.
fn sample_frames(
    ctx: &Context,
    data: &Path,
    folds: &[Fold],
) -> Result<Vec<SampleFrame>, ExperimentError> {
    let model = if ctx.plan.models.contains(&ModelKind::Saul) {
        ModelKind::Saul
    } else {
        match ctx.plan.models.first() {
            Some(&m) => m,
            None => return Ok(Vec::new()),
        }
    };
    let (Some(fold), Some(&seed)) = (folds.first(), ctx.plan.seeds.first()) else {
        return Ok(Vec::new());
    };
    let run = ctx
        .out
        .join("runs")
        .join(model.key())
        .join(format!("seed-{seed}"))
        .join(&fold.name);
    let preds = read_predictions(&run.join("predictions.json"))?;
    let present: Vec<usize> = (0..preds.truths.len())
        .filter(|&i| preds.truths[i].present)
        .collect();
    let absent: Vec<usize> = (0..preds.truths.len())
        .filter(|&i| !preds.truths[i].present)
        .collect();
    let mut picks: Vec<usize> = Vec::new();
    for k in 1..=3 {
        if let Some(&i) = present.get(present.len() * k / 4) {
            picks.push(i);
        }
    }
    if let Some(&i) = absent.get(absent.len() / 2) {
        picks.push(i);
    }
    let dir = ctx.out.join("samples");
    let mut written = Vec::new();
    for i in picks {
        let (rec_name, frame_no) = &preds.frames[i];
        let rec = Recording::open(&data.join(rec_name))?;
        let Some(frame) = rec.frames()?.nth(*frame_no as usize).transpose()? else {
            continue;
        };
        let (w, h) = (frame.width as usize, frame.height as usize);
        let mut rgb = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            for x in 0..w {
                rgb.extend_from_slice(&frame.rgb(x, y));
            }
        }
        let truth = preds.truths[i].present.then_some(preds.truths[i].bbox);
        for set in [SensorSet::All, SensorSet::RgbFault] {
            let Some(p) = preds.sensors.get(set.key()).and_then(|v| v.get(i)) else {
                continue;
            };
            let name = format!("{rec_name}-{frame_no:05}-{}.png", set.key());
            let path = dir.join(&name);
            let shown = (p.score >= 0.5).then_some(p.bbox);
            uavsafe_eval::plot::write_sample_frame(&path, w as u32, h as u32, &rgb, shown, truth)?;
            written.push(SampleFrame {
                path: format!("samples/{name}"),
                caption: format!(
                    "{} frame {frame_no}, {} model, sensors {}: presence {:.2} (box drawn when ≥ 0.5); truth {}",
                    rec_name,
                    model.key(),
                    set.key(),
                    p.score,
                    if truth.is_some() { "present" } else { "absent" }
                ),
            });
        }
    }
    Ok(written)
}

fn notes(ctx: &Context, data: &Path, calibration: Option<&Calibration>) -> Vec<String> {
    let p = &ctx.plan;
    let mut n = vec![
        format!(
            "Preset `{}`: input downscale {} , {} + {} epochs, batch {}, Adam lr {}, seeds {:?}, {:?} folds; data {}.",
            p.preset,
            p.downscale,
            p.epochs_box,
            p.epochs_presence,
            p.batch_size,
            p.learning_rate,
            p.seeds,
            p.folds,
            data.display()
        ),
        "Peak F1 per (model, sensors, seed) is computed on the pooled test frames of all folds; the tables give mean ± sample std over seeds (n = seeds) and a 95 % bootstrap interval over seeds and 1 s blocks of test frames.".into(),
    ];
    match calibration {
        Some(c) => n.push(format!(
            "Radar homography: reprojection error median {:.2} px, max {:.2} px.",
            c.reprojection_px_median, c.reprojection_px_max
        )),
        None => n.push(
            "No radar calibration was found: the radar channel is zero in every tensor.".into(),
        ),
    }
    n
}

fn write_json_atomic<T: Serialize>(path: &Path, value: &T) -> Result<(), ExperimentError> {
    let text = serde_json::to_vec(value).map_err(|e| ExperimentError::Format {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    Ok(write_atomic(path, &text)?)
}

/// `true` when `path` holds a run's predictions that parse and cover the plan's sensor sets: only
/// then is the run kept on resume (anything else, from a version without atomic writes or a bad
/// disk, is predicted again and replaced).
fn predictions_complete(path: &Path, plan: &ExperimentPlan) -> bool {
    read_predictions(path).is_ok_and(|p| {
        plan.sensor_sets.iter().all(|s| {
            p.sensors
                .get(s.key())
                .is_some_and(|v| v.len() == p.truths.len())
        }) && p.frames.len() == p.truths.len()
    })
}
