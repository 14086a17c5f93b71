//! Checkpoints on disk. A run's folder holds:
//!
//! ```text
//! OUT/config.toml                      the run's config, for people
//! OUT/losses.csv                       phase,epoch,train_loss,val_loss,val_box_hits,val_peak_f1,steps,val_rgb_fault (one row per epoch)
//! OUT/checkpoints/latest               name of the newest complete checkpoint
//! OUT/checkpoints/box-0003/            after 3 epochs of phase 1 (or presence-NNNN for phase 2)
//!     model.bpk                        weights (burnpack, with parameter ids)
//!     optimizer.bpk                    Adam state of the current phase
//!     state.json                       config, seed, phase, epochs done, revision, loss history
//! OUT/model/{model.bpk,state.json}     the final model, written when training ends
//! ```
//!
//! Every checkpoint folder is built under a temporary name, fsynced and renamed
//! ([`uavsafe_fs::PendingDir`]), then `latest` is replaced atomically ([`uavsafe_fs::write_atomic`]),
//! so a run killed at any moment leaves the previous checkpoint intact. What resume reads is
//! checked: `latest` must name a folder that exists, `state.json` must parse with its format
//! version, the weights must load; otherwise the error names the file.

use std::fs;
use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::optim::ModuleOptimizer;
use burn::tensor::Device;
use serde::{Deserialize, Serialize};

use crate::config::{Phase, TrainConfig};
use crate::error::{NnError, Result};
use crate::model::Model;

/// Version of `state.json`.
pub const FORMAT_VERSION: u32 = 1;

/// Losses of one epoch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochLoss {
    /// Phase.
    pub phase: Phase,
    /// Epoch within the phase, 0-based.
    pub epoch: usize,
    /// Mean training loss (berHu in phase 1, cross-entropy in phase 2), weighted by batch size.
    /// f32, the precision the losses are computed in (and one that JSON round-trips exactly).
    pub train_loss: f32,
    /// The same loss on the validation source, if one was given.
    pub val_loss: Option<f32>,
    /// Share of the validation frames with a person whose predicted box has IoU ≥ 0.5 with the
    /// label: the recall a perfect presence head would reach, the box phase's selection metric.
    #[serde(default)]
    pub val_box_hits: Option<f32>,
    /// Peak F1 at IoU 0.5 over the validation frames (presence phase only: before it the presence
    /// head is untrained), the presence phase's selection metric.
    #[serde(default)]
    pub val_peak_f1: Option<f32>,
    /// The phase's selection metric (boxed share, then peak F1) on the same validation frames
    /// with the RGB channels zeroed, the test's `rgb_fault`: for the variants that read RGB and
    /// another sensor (cross and early fusion), so that a curve shows what the camera's failure
    /// would cost at every epoch.
    #[serde(default)]
    pub val_rgb_fault: Option<f32>,
    /// Optimizer steps taken.
    pub steps: usize,
}

/// `state.json`: where a run stands.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    /// [`FORMAT_VERSION`].
    pub format_version: u32,
    /// The run's configuration.
    pub config: TrainConfig,
    /// The run's seed (also in `config`; repeated for readers of the file).
    pub seed: u64,
    /// Phase of the last completed epoch.
    pub phase: Phase,
    /// Epochs of that phase completed.
    pub epochs_done: usize,
    /// Source revision of the program that trained (passed in by the caller).
    pub revision: String,
    /// Every completed epoch, in order.
    pub history: Vec<EpochLoss>,
    /// The epoch (0-based) of each phase (box, presence) whose weights the model keeps, chosen on
    /// the validation source; `None` where no validation source was given (the last epoch).
    #[serde(default)]
    pub selected: [Option<usize>; 2],
}

pub(crate) const MODEL_FILE: &str = "model.bpk";
pub(crate) const OPTIM_FILE: &str = "optimizer.bpk";
pub(crate) const STATE_FILE: &str = "state.json";
pub(crate) const LATEST: &str = "latest";

fn store_err(path: &Path, e: impl std::fmt::Display) -> NnError {
    NnError::Store {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

fn write_json(path: &Path, state: &TrainState) -> Result<()> {
    let text = serde_json::to_string_pretty(state).map_err(|source| NnError::Json {
        path: path.into(),
        source,
    })?;
    fs::write(path, text).map_err(|e| NnError::io(path, e))
}

/// Reads a `state.json`.
pub fn read_state(path: &Path) -> Result<TrainState> {
    let text = fs::read_to_string(path).map_err(|e| NnError::io(path, e))?;
    let state: TrainState = serde_json::from_str(&text).map_err(|source| NnError::Json {
        path: path.into(),
        source,
    })?;
    if state.format_version != FORMAT_VERSION {
        return Err(NnError::Store {
            path: path.into(),
            message: format!(
                "format_version {} (expected {FORMAT_VERSION})",
                state.format_version
            ),
        });
    }
    state.config.validate()?;
    Ok(state)
}

/// Writes model (+ optimizer) + state into `dir` atomically (a temporary folder, fsynced, put in
/// the place of `dir` in one step).
pub(crate) fn write_dir(
    dir: &Path,
    model: &Model,
    optim: Option<&ModuleOptimizer>,
    state: &TrainState,
) -> Result<()> {
    let pending = uavsafe_fs::PendingDir::create(dir)?;
    let tmp = pending.temporary_path();
    let mpath = tmp.join(MODEL_FILE);
    model
        .clone()
        .save_file(&mpath)
        .map_err(|e| store_err(&mpath, e))?;
    if let Some(o) = optim {
        let opath = tmp.join(OPTIM_FILE);
        o.save(&opath).map_err(|e| store_err(&opath, e))?;
    }
    write_json(&tmp.join(STATE_FILE), state)?;
    Ok(pending.publish()?)
}

/// Name of the checkpoint after `epochs_done` epochs of `phase`.
pub(crate) fn name(phase: Phase, epochs_done: usize) -> String {
    let p = match phase {
        Phase::Box => "box",
        Phase::Presence => "presence",
    };
    format!("{p}-{epochs_done:04}")
}

/// Writes a checkpoint under `out/checkpoints`, points `latest` at it and removes the previous one.
pub(crate) fn save(
    out: &Path,
    model: &Model,
    optim: &ModuleOptimizer,
    state: &TrainState,
) -> Result<PathBuf> {
    let root = out.join("checkpoints");
    uavsafe_fs::create_dir_all(&root)?;
    let previous = latest(out)?;
    let n = name(state.phase, state.epochs_done);
    let dir = root.join(&n);
    write_dir(&dir, model, Some(optim), state)?;
    uavsafe_fs::write_atomic(&root.join(LATEST), n.as_bytes())?;
    if let Some(prev) = previous.filter(|p| *p != dir && p.exists()) {
        fs::remove_dir_all(&prev).map_err(|e| NnError::io(&prev, e))?;
    }
    Ok(dir)
}

/// The newest complete checkpoint of the run in `out`, if any.
pub fn latest(out: &Path) -> Result<Option<PathBuf>> {
    let root = out.join("checkpoints");
    let p = root.join(LATEST);
    if !p.exists() {
        return Ok(None);
    }
    let n = fs::read_to_string(&p).map_err(|e| NnError::io(&p, e))?;
    let n = n.trim();
    if let Some(why) = uavsafe_fs::name::name_problem(n) {
        return Err(NnError::Store {
            path: p,
            message: format!("checkpoint name {n:?} {why}; expected a folder name in checkpoints/"),
        });
    }
    let dir = root.join(n);
    if !dir.join(STATE_FILE).is_file() {
        return Err(NnError::Store {
            path: p,
            message: format!(
                "names checkpoint {n:?}, but {} has no {STATE_FILE}; expected a complete checkpoint folder",
                dir.display()
            ),
        });
    }
    Ok(Some(dir))
}

/// Resolves `path` to a folder with `state.json` + `model.bpk`: the folder itself, a run folder's
/// final `model/`, or its latest checkpoint.
pub fn resolve(path: &Path) -> Result<PathBuf> {
    if path.join(STATE_FILE).exists() {
        return Ok(path.to_path_buf());
    }
    if path.join("model").join(STATE_FILE).exists() {
        return Ok(path.join("model"));
    }
    if let Some(dir) = latest(path)? {
        return Ok(dir);
    }
    Err(NnError::Store {
        path: path.to_path_buf(),
        message: "no state.json here, nor model/ nor checkpoints/latest".into(),
    })
}

/// Loads the weights of `dir/model.bpk` into a model built from `config` on `device`.
pub(crate) fn load_weights(dir: &Path, config: &TrainConfig, device: &Device) -> Result<Model> {
    let model = config.model.init(config.seed, device)?;
    let p = dir.join(MODEL_FILE);
    model.try_load_file(&p).map_err(|e| store_err(&p, e))
}

/// Loads the optimizer state of `dir/optimizer.bpk` into `optim`.
pub(crate) fn load_optimizer(dir: &Path, optim: ModuleOptimizer) -> Result<ModuleOptimizer> {
    let p = dir.join(OPTIM_FILE);
    optim.load(&p).map_err(|e| store_err(&p, e))
}

/// A trained model (or a checkpoint) and the state it was saved with. `path` is a checkpoint or
/// model folder, or a run folder (its final model, else its latest checkpoint).
pub fn load_model_with_state(path: &Path, device: &Device) -> Result<(Model, TrainState)> {
    let dir = resolve(path)?;
    let state = read_state(&dir.join(STATE_FILE))?;
    let model = load_weights(&dir, &state.config, device)?;
    Ok((model, state))
}

/// A trained model, for evaluation, on `device` (see [`load_model_with_state`]).
pub fn load_model(path: &Path, device: &Device) -> Result<Model> {
    Ok(load_model_with_state(path, device)?.0)
}
