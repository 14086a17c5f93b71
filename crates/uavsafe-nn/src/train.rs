//! The two-phase training loop (paper §IV-C): phase 1 trains backbone + highway + box head with
//! berHu on present frames, phase 2 the presence head alone with cross-entropy, everything else
//! frozen. Adam (explicit eps), one checkpoint per epoch, `losses.csv`, resumable.
//!
//! Determinism: weights come from the config's seed; the data order and the modality-dropout draws
//! of an epoch are pure functions of (seed, phase, epoch), so a run resumed from a checkpoint takes
//! exactly the steps an unbroken run takes.
//!
//! Phase 1 iterates over the present frames only (absent frames carry no box loss), in batches of
//! `batch_size` present frames; phase 2 over all frames. With `frame_stride` n > 1 an epoch takes
//! every n-th frame, starting one frame later each epoch.
//!
//! Model selection: given a validation source (frames of acquisitions the run does not train on),
//! each epoch is scored on it — the box phase by the share of its person frames boxed at IoU ≥ 0.5,
//! the presence phase by peak F1 — and the best epoch of each phase is kept (`OUT/best-box`,
//! `OUT/best-presence`): the presence phase starts from the best box epoch, and the final model is
//! the best presence epoch. Ties go to the earlier epoch.
//!
//! With `backend.data_parallel` > 1 each batch is split across that many devices
//! ([`crate::data_parallel`]); the data order, dropout draws and optimizer are the same.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::optim::{AdamConfig, ModuleOptimizer};
use burn::tensor::activation::sigmoid;
use burn::tensor::{Device, Tensor, TensorData};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use crate::berhu::{berhu, presence_cross_entropy, present_rows};
use crate::checkpoint::{self, EpochLoss, FORMAT_VERSION, TrainState};
use crate::config::{Phase, Selection, TrainConfig};
use crate::data_parallel;
use crate::dropout;
use crate::error::{NnError, Result};
use crate::model::{INPUT_CHANNELS, Model};
use crate::sample::{SampleSource, TrainSample, fetch};

/// What the progress callback is told.
#[derive(Debug, Clone, PartialEq)]
pub enum Progress {
    /// A batch is done.
    Batch {
        /// Phase.
        phase: Phase,
        /// Epoch within the phase, 0-based.
        epoch: usize,
        /// Epochs of the phase.
        epochs: usize,
        /// Batches done in this epoch.
        batch: usize,
        /// Batches in this epoch.
        batches: usize,
        /// This batch's loss.
        loss: f64,
    },
    /// An epoch is done and checkpointed. Returning `ControlFlow::Break` stops the run here.
    Epoch(EpochLoss),
}

/// The outcome of [`train`] or [`resume`].
#[derive(Debug, Clone, PartialEq)]
pub struct TrainReport {
    /// The run folder.
    pub out_dir: PathBuf,
    /// `OUT/model` when both phases finished; `None` if the callback stopped the run.
    pub model_dir: Option<PathBuf>,
    /// The newest checkpoint.
    pub checkpoint: Option<PathBuf>,
    /// Every completed epoch of the run (including those before a resume).
    pub history: Vec<EpochLoss>,
}

/// The progress callback. Its return value is honoured after each epoch (after the checkpoint):
/// `ControlFlow::Break` stops the run there, resumable with [`resume`]; after a batch it is ignored.
pub type ProgressFn<'a> = &'a mut dyn FnMut(&Progress) -> ControlFlow<()>;

const ORDER_STREAM: u64 = 1;
const DROPOUT_STREAM: u64 = 2;
const AUGMENT_STREAM: u64 = 3;

/// The RNG of one purpose in one epoch: a pure function of (seed, phase, epoch, purpose).
pub fn epoch_rng(seed: u64, phase: Phase, epoch: usize, purpose: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream((purpose << 56) | ((phase.index() as u64) << 48) | epoch as u64);
    rng
}

/// The Adam of the paper with the config's lr-independent settings (eps explicit).
pub fn optimizer(config: &TrainConfig) -> ModuleOptimizer {
    AdamConfig::new().with_epsilon(config.adam_epsilon).init()
}

pub(crate) fn scalar(t: Tensor<1>) -> Result<f64> {
    let v = t
        .into_data()
        .convert::<f32>()
        .try_to_vec::<f32>()
        .map_err(|e| NnError::Tensor(format!("{e:?}")))?;
    Ok(v[0] as f64)
}

/// Stacks samples into a `[N, 6, H, W]` buffer.
pub(crate) fn stack(samples: &[TrainSample]) -> Vec<f32> {
    let mut v = Vec::with_capacity(samples.iter().map(|s| s.tensor.len()).sum());
    for s in samples {
        v.extend_from_slice(&s.tensor);
    }
    v
}

pub(crate) fn input_tensor(
    buf: Vec<f32>,
    n: usize,
    h: usize,
    w: usize,
    device: &Device,
) -> Tensor<4> {
    Tensor::from_data(TensorData::new(buf, [n, INPUT_CHANNELS, h, w]), device)
}

fn box_tensor(samples: &[TrainSample], device: &Device) -> Tensor<2> {
    let v: Vec<f32> = samples.iter().flat_map(|s| s.bbox).collect();
    Tensor::from_data(TensorData::new(v, [samples.len(), 4]), device)
}

/// One phase-1 loss: berHu of the box head on (present) `samples`.
fn box_loss(model: &Model, x: Tensor<4>, samples: &[TrainSample]) -> Tensor<1> {
    let device = x.device();
    let pred = sigmoid(model.box_head.forward(model.features(x)));
    berhu(pred, box_tensor(samples, &device))
}

/// One phase-2 loss: cross-entropy of the presence head.
fn presence_loss(model: &Model, x: Tensor<4>, samples: &[TrainSample]) -> Tensor<1> {
    let present: Vec<bool> = samples.iter().map(|s| s.present).collect();
    presence_cross_entropy(model.presence_head.forward(model.features(x)), &present)
}

struct Run<'a, S: SampleSource> {
    config: &'a TrainConfig,
    train: &'a S,
    val: Option<&'a S>,
    out: &'a Path,
    /// The training devices, main device first (several for data-parallel training).
    devices: Vec<Device>,
    revision: String,
    history: Vec<EpochLoss>,
    present_train: Option<Vec<usize>>,
}

fn present_indices<S: SampleSource>(source: &S) -> Result<Vec<usize>> {
    let mut out = Vec::new();
    for i in 0..source.len() {
        let (present, _) = source.label(i).map_err(|e| NnError::Source {
            index: i,
            source: Box::new(e),
        })?;
        if present {
            out.push(i);
        }
    }
    Ok(out)
}

/// Where the best epoch of `phase` is kept.
fn best_dir(out: &Path, phase: Phase) -> PathBuf {
    out.join(match phase {
        Phase::Box => "best-box",
        Phase::Presence => "best-presence",
    })
}

/// The selection metric of an epoch: box hits in phase 1, peak F1 in phase 2, with all sensors,
/// or under [`Selection::AllAndRgbFault`] the mean of that and the same metric with the RGB
/// camera failed (where it was measured).
fn selection_metric(e: &EpochLoss, selection: Selection) -> Option<f32> {
    let all = match e.phase {
        Phase::Box => e.val_box_hits,
        Phase::Presence => e.val_peak_f1,
    }
    .filter(|v| v.is_finite())?;
    match (selection, e.val_rgb_fault.filter(|v| v.is_finite())) {
        (Selection::AllAndRgbFault, Some(fault)) => Some(0.5 * (all + fault)),
        _ => Some(all),
    }
}

/// The best epoch of `phase` in `history` (earliest among equals).
fn best_epoch(history: &[EpochLoss], phase: Phase, selection: Selection) -> Option<(usize, f32)> {
    let mut best: Option<(usize, f32)> = None;
    for e in history.iter().filter(|e| e.phase == phase) {
        if let Some(v) = selection_metric(e, selection)
            && best.is_none_or(|(_, b)| v > b)
        {
            best = Some((e.epoch, v));
        }
    }
    best
}

/// What a validation pass measures.
struct Validation {
    loss: Option<f32>,
    box_hits: Option<f32>,
    peak_f1: Option<f32>,
    rgb_fault: Option<f32>,
}

/// A forward pass's boxes and presence scores, one prediction per sample.
fn predictions_of(out: crate::model::ModelOutput) -> Result<Vec<uavsafe_eval::Prediction>> {
    crate::predict::predictions(
        out.boxes,
        crate::model::presence_probability(out.presence_logits),
    )
}

/// The share of person frames boxed at IoU ≥ 0.5 and, in the presence phase (before it the
/// presence head is untrained), the peak F1.
fn scores(
    predictions: &[uavsafe_eval::Prediction],
    truths: &[uavsafe_eval::Truth],
    phase: Phase,
) -> Result<(Option<f32>, Option<f32>)> {
    let positives = truths.iter().filter(|t| t.present).count();
    let hits = predictions
        .iter()
        .zip(truths)
        .filter(|(p, t)| {
            t.present && uavsafe_eval::iou(p.bbox, t.bbox) >= uavsafe_eval::IOU_THRESHOLD
        })
        .count();
    let peak_f1 = match phase {
        Phase::Box => None,
        Phase::Presence => Some(
            uavsafe_eval::PrCurve::compute("validation", predictions, truths)
                .map_err(|e| NnError::Config(format!("validation metrics: {e}")))?
                .peak_f1()
                .f1 as f32,
        ),
    };
    Ok((
        (positives > 0).then(|| hits as f32 / positives as f32),
        peak_f1,
    ))
}

impl<S: SampleSource> Run<'_, S> {
    fn indices(&mut self, phase: Phase, epoch: usize) -> Result<Vec<usize>> {
        let all = match phase {
            Phase::Box => {
                if self.present_train.is_none() {
                    self.present_train = Some(present_indices(self.train)?);
                }
                self.present_train.clone().unwrap_or_default()
            }
            Phase::Presence => (0..self.train.len()).collect(),
        };
        let n = self.config.frame_stride.max(1);
        if n == 1 {
            return Ok(all);
        }
        let offset = epoch % n;
        Ok(all.into_iter().filter(|i| i % n == offset).collect())
    }

    fn load(&self, source: &S, idx: &[usize]) -> Result<Vec<TrainSample>> {
        let (h, w) = (self.config.model.height, self.config.model.width);
        idx.iter().map(|&i| fetch(source, i, h, w)).collect()
    }

    /// One pass over the validation source (no dropout, no augmentation): the loss of `phase`
    /// (weighted by batch size), the share of person frames boxed at IoU ≥ 0.5, and, in the
    /// presence phase, peak F1.
    fn validate(&self, model: &Model, phase: Phase) -> Result<Validation> {
        let none = Validation {
            loss: None,
            box_hits: None,
            peak_f1: None,
            rgb_fault: None,
        };
        let Some(val) = self.val else {
            return Ok(none);
        };
        if val.is_empty() {
            return Ok(none);
        }
        let plain = self.devices[0].clone().without_autodiff();
        let m = model.valid();
        let (h, w) = (self.config.model.height, self.config.model.width);
        let fusion = self.config.model.variant.fuses_rgb();
        let (mut sum, mut n) = (0.0, 0usize);
        let mut predictions = Vec::with_capacity(val.len());
        let mut fault_predictions = Vec::new();
        let mut truths = Vec::with_capacity(val.len());
        // Every `frame_stride`-th frame, the same ones each epoch so that epochs compare: at
        // 30 FPS neighbouring frames are near-duplicates and add cost, not information.
        let all: Vec<usize> = (0..val.len())
            .step_by(self.config.frame_stride.max(1))
            .collect();
        for chunk in all.chunks(self.config.batch_size) {
            let samples = self.load(val, chunk)?;
            let buf = stack(&samples);
            if fusion {
                // The same frames with the RGB camera failed, as the test's `rgb_fault` fails it.
                let mut failed = buf.clone();
                for sample in failed.chunks_mut(INPUT_CHANNELS * h * w) {
                    dropout::zero(sample, h * w, 0);
                }
                let out = m.forward(input_tensor(failed, samples.len(), h, w, &plain));
                fault_predictions.extend(predictions_of(out)?);
            }
            let x = input_tensor(buf, samples.len(), h, w, &plain);
            let out = m.forward(x);
            let present: Vec<bool> = samples.iter().map(|s| s.present).collect();
            let loss = match phase {
                Phase::Box => present_rows(out.boxes.clone(), &present).map(|pred| {
                    let kept: Vec<TrainSample> =
                        samples.iter().filter(|s| s.present).cloned().collect();
                    (berhu(pred, box_tensor(&kept, &plain)), kept.len())
                }),
                Phase::Presence => Some((
                    presence_cross_entropy(out.presence_logits.clone(), &present),
                    samples.len(),
                )),
            };
            if let Some((l, k)) = loss {
                sum += scalar(l)? * k as f64;
                n += k;
            }
            predictions.extend(predictions_of(out)?);
            truths.extend(samples.iter().map(|s| uavsafe_eval::Truth {
                present: s.present,
                bbox: s.bbox,
            }));
        }
        let (box_hits, peak_f1) = scores(&predictions, &truths, phase)?;
        let rgb_fault = if fusion {
            let (hits, f1) = scores(&fault_predictions, &truths, phase)?;
            match phase {
                Phase::Box => hits,
                Phase::Presence => f1,
            }
        } else {
            None
        };
        Ok(Validation {
            loss: (n > 0).then(|| (sum / n as f64) as f32),
            box_hits,
            peak_f1,
            rgb_fault,
        })
    }

    /// The weights kept for `phase`: its best validation epoch, when selection ran, else `model`.
    fn selected(&self, model: Model, phase: Phase) -> Result<Model> {
        if best_epoch(&self.history, phase, self.config.selection).is_none() {
            return Ok(model);
        }
        let dir = best_dir(self.out, phase);
        checkpoint::load_weights(&dir, self.config, &self.devices[0])
    }

    /// Writes `losses.csv` whole (atomically) from the history: after every epoch, so that it
    /// never holds half a row.
    fn write_losses_csv(&self) -> Result<()> {
        let p = self.out.join("losses.csv");
        let mut text = String::from(
            "phase,epoch,train_loss,val_loss,val_box_hits,val_peak_f1,steps,val_rgb_fault\n",
        );
        for e in &self.history {
            text.push_str(&csv_row(e));
        }
        Ok(uavsafe_fs::write_atomic(&p, text.as_bytes())?)
    }

    /// Runs from (`phase`, `start_epoch`) to the end, with `resumed` optimizer state for that phase.
    fn run(
        mut self,
        mut model: Model,
        mut phase: Phase,
        mut start_epoch: usize,
        mut resumed: Option<ModuleOptimizer>,
        progress: ProgressFn,
    ) -> Result<TrainReport> {
        let cfg = self.config;
        let (h, w) = (cfg.model.height, cfg.model.width);
        let mut last_ckpt = checkpoint::latest(self.out)?;
        loop {
            if phase == Phase::Presence {
                if start_epoch == 0 {
                    model = self.selected(model, Phase::Box)?;
                }
                model = model.freeze_for_presence();
            }
            let mut optim = resumed.take().unwrap_or_else(|| optimizer(cfg));
            let epochs = cfg.epochs(phase);
            let schedule = cfg.curriculum.schedule(phase == Phase::Presence);
            let stages: Vec<(f32, f32)> = schedule.stages.iter().map(|s| (s.from, s.to)).collect();
            for epoch in start_epoch..epochs {
                let mut order = self.indices(phase, epoch)?;
                if order.is_empty() {
                    return Err(NnError::Config(match phase {
                        Phase::Box => "the box phase has no training sample with a person in it \
                                       (set epochs_box = 0 to train the presence head alone)"
                            .into(),
                        Phase::Presence => "the training set is empty".into(),
                    }));
                }
                order.shuffle(&mut epoch_rng(cfg.seed, phase, epoch, ORDER_STREAM));
                let mut drop_rng = epoch_rng(cfg.seed, phase, epoch, DROPOUT_STREAM);
                let mut aug_rng = epoch_rng(cfg.seed, phase, epoch, AUGMENT_STREAM);
                let batches = order.len().div_ceil(cfg.batch_size);
                let (mut sum, mut n, mut steps) = (0.0, 0usize, 0usize);
                for (b, chunk) in order.chunks(cfg.batch_size).enumerate() {
                    // Stages are fractions of the phase's steps (a 1-epoch phase has both).
                    let done = (epoch as f64 + b as f64 / batches as f64) / epochs as f64;
                    let p = schedule.probabilities(done as f32);
                    let lr = cfg
                        .lr_schedule
                        .at(cfg.learning_rate, done, &stages, cfg.lr_warmup);
                    let mut samples = self.load(self.train, chunk)?;
                    cfg.augment.apply(&mut samples, &mut aug_rng);
                    let mut buf = stack(&samples);
                    dropout::apply(&mut buf, h * w, p, &mut drop_rng);
                    let loss_fn = match phase {
                        Phase::Box => box_loss,
                        Phase::Presence => presence_loss,
                    };
                    let (value, grads) = data_parallel::gradients(
                        &model,
                        &self.devices,
                        buf,
                        &samples,
                        (h, w),
                        &loss_fn,
                    )?;
                    model = optim.step(lr, model, grads);
                    steps += 1;
                    sum += value * samples.len() as f64;
                    n += samples.len();
                    let _ = progress(&Progress::Batch {
                        phase,
                        epoch,
                        epochs,
                        batch: b + 1,
                        batches,
                        loss: value,
                    });
                }
                let v = self.validate(&model, phase)?;
                let e = EpochLoss {
                    phase,
                    epoch,
                    train_loss: if n > 0 {
                        (sum / n as f64) as f32
                    } else {
                        f32::NAN
                    },
                    val_loss: v.loss,
                    val_box_hits: v.box_hits,
                    val_peak_f1: v.peak_f1,
                    val_rgb_fault: v.rgb_fault,
                    steps,
                };
                let improved = selection_metric(&e, cfg.selection).is_some_and(|m| {
                    best_epoch(&self.history, phase, cfg.selection).is_none_or(|(_, b)| m > b)
                });
                self.history.push(e.clone());
                if improved {
                    let state = self.state(phase, epoch + 1);
                    checkpoint::write_dir(&best_dir(self.out, phase), &model, None, &state)?;
                }
                let state = self.state(phase, epoch + 1);
                last_ckpt = Some(checkpoint::save(self.out, &model, &optim, &state)?);
                self.write_losses_csv()?;
                if progress(&Progress::Epoch(e)).is_break() {
                    return Ok(TrainReport {
                        out_dir: self.out.to_path_buf(),
                        model_dir: None,
                        checkpoint: last_ckpt,
                        history: self.history,
                    });
                }
            }
            match phase {
                Phase::Box => {
                    phase = Phase::Presence;
                    start_epoch = 0;
                }
                Phase::Presence => break,
            }
        }
        let model = self.selected(model, Phase::Presence)?;
        let dir = self.out.join("model");
        let state = self.state(Phase::Presence, cfg.epochs_presence);
        checkpoint::write_dir(&dir, &model, None, &state)?;
        Ok(TrainReport {
            out_dir: self.out.to_path_buf(),
            model_dir: Some(dir),
            checkpoint: last_ckpt,
            history: self.history,
        })
    }

    fn state(&self, phase: Phase, epochs_done: usize) -> TrainState {
        TrainState {
            format_version: FORMAT_VERSION,
            config: self.config.clone(),
            seed: self.config.seed,
            phase,
            epochs_done,
            revision: self.revision.clone(),
            history: self.history.clone(),
            selected: [
                best_epoch(&self.history, Phase::Box, self.config.selection).map(|b| b.0),
                best_epoch(&self.history, Phase::Presence, self.config.selection).map(|b| b.0),
            ],
        }
    }
}

fn csv_row(e: &EpochLoss) -> String {
    let phase = match e.phase {
        Phase::Box => "box",
        Phase::Presence => "presence",
    };
    let opt = |v: Option<f32>| v.map_or(String::new(), |v| format!("{v}"));
    format!(
        "{phase},{},{},{},{},{},{},{}\n",
        e.epoch,
        e.train_loss,
        opt(e.val_loss),
        opt(e.val_box_hits),
        opt(e.val_peak_f1),
        e.steps,
        opt(e.val_rgb_fault)
    )
}

/// The autodiff devices of the config's backend, main device first.
fn autodiff_devices(config: &TrainConfig) -> Result<Vec<Device>> {
    Ok(config
        .backend
        .devices()?
        .into_iter()
        .map(|d| d.autodiff())
        .collect())
}

/// Trains a new run into `out_dir` (created; it must not hold a run already: see [`resume`]).
/// `revision` (the program's source revision) is stored in every checkpoint.
pub fn train<S: SampleSource>(
    config: &TrainConfig,
    train: &S,
    val: Option<&S>,
    out_dir: &Path,
    revision: &str,
    progress: ProgressFn,
) -> Result<TrainReport> {
    config.validate()?;
    if checkpoint::latest(out_dir)?.is_some() {
        return Err(NnError::Store {
            path: out_dir.to_path_buf(),
            message: "already holds a run (checkpoints/latest); resume it or pick another folder"
                .into(),
        });
    }
    let devices = autodiff_devices(config)?;
    let mut model = config.model.init(config.seed, &devices[0])?;
    // The source is read before anything is written, so a wrong path leaves no run folder.
    if let Some(from) = &config.warm_start {
        model = model.warm_started_from(&checkpoint::load_model(from, &devices[0])?)?;
    }
    uavsafe_fs::create_dir_all(out_dir)?;
    uavsafe_fs::write_atomic(&out_dir.join("config.toml"), config.to_toml().as_bytes())?;
    let run = Run {
        config,
        train,
        val,
        out: out_dir,
        devices,
        revision: revision.to_string(),
        history: Vec::new(),
        present_train: None,
    };
    run.write_losses_csv()?;
    run.run(model, Phase::Box, 0, None, progress)
}

/// Continues the run in `out_dir` from its latest checkpoint, to the same result an unbroken run
/// gives (same sources required).
pub fn resume<S: SampleSource>(
    out_dir: &Path,
    train: &S,
    val: Option<&S>,
    progress: ProgressFn,
) -> Result<TrainReport> {
    let dir = checkpoint::latest(out_dir)?.ok_or_else(|| NnError::Store {
        path: out_dir.to_path_buf(),
        message: "no checkpoint to resume (checkpoints/latest missing)".into(),
    })?;
    let state = checkpoint::read_state(&dir.join(checkpoint::STATE_FILE))?;
    let config = &state.config;
    let devices = autodiff_devices(config)?;
    let model = checkpoint::load_weights(&dir, config, &devices[0])?;
    let (phase, start, optim) = match state.phase {
        Phase::Box if state.epochs_done < config.epochs_box => (
            Phase::Box,
            state.epochs_done,
            Some(checkpoint::load_optimizer(&dir, optimizer(config))?),
        ),
        Phase::Box => (Phase::Presence, 0, None),
        Phase::Presence => (
            Phase::Presence,
            state.epochs_done,
            Some(checkpoint::load_optimizer(&dir, optimizer(config))?),
        ),
    };
    let run = Run {
        config,
        train,
        val,
        out: out_dir,
        devices,
        revision: state.revision.clone(),
        history: state.history.clone(),
        present_train: None,
    };
    run.write_losses_csv()?;
    run.run(model, phase, start, optim, progress)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn epoch(phase: Phase, epoch: usize, all: f32, rgb_fault: Option<f32>) -> EpochLoss {
        let (box_hits, peak_f1) = match phase {
            Phase::Box => (Some(all), None),
            Phase::Presence => (Some(0.5), Some(all)),
        };
        EpochLoss {
            phase,
            epoch,
            train_loss: 0.1,
            val_loss: Some(0.2),
            val_box_hits: box_hits,
            val_peak_f1: peak_f1,
            val_rgb_fault: rgb_fault,
            steps: 10,
        }
    }

    #[test]
    fn the_two_selections_keep_different_epochs_where_the_rgb_fault_score_disagrees() {
        // Epoch 1 is best with every sensor (0.8) but collapses without the camera (0.2);
        // epoch 2 is a little worse with it (0.7) and holds without it (0.6): means 0.5 and 0.65.
        let history = [
            epoch(Phase::Box, 0, 0.5, Some(0.4)),
            epoch(Phase::Box, 1, 0.8, Some(0.2)),
            epoch(Phase::Box, 2, 0.7, Some(0.6)),
            epoch(Phase::Presence, 0, 0.9, Some(0.1)),
            epoch(Phase::Presence, 1, 0.6, Some(0.5)),
        ];
        let pick = |phase, s| best_epoch(&history, phase, s).map(|b| b.0);
        assert_eq!(pick(Phase::Box, Selection::AllSensors), Some(1));
        assert_eq!(pick(Phase::Box, Selection::AllAndRgbFault), Some(2));
        assert_eq!(pick(Phase::Presence, Selection::AllSensors), Some(0));
        assert_eq!(pick(Phase::Presence, Selection::AllAndRgbFault), Some(1));
        // A network with no RGB-fault score (single-sensor) is judged on every sensor alone.
        let single = [
            epoch(Phase::Box, 0, 0.3, None),
            epoch(Phase::Box, 1, 0.6, None),
        ];
        assert_eq!(
            best_epoch(&single, Phase::Box, Selection::AllAndRgbFault),
            Some((1, 0.6))
        );
    }
}
