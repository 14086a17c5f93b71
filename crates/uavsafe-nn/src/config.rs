//! The training configuration, read from TOML (see `examples/train.toml`).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::backend::BackendConfig;
use crate::dropout::Curriculum;
use crate::error::{NnError, Result};
use crate::model::ModelConfig;

/// The paper's phase lengths (§V): 300 box epochs, then 40 presence epochs.
pub const PAPER_EPOCHS: [usize; 2] = [300, 40];

/// The two training phases (§IV-C).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Phase {
    /// Backbone + highway + box head, berHu on present frames.
    Box,
    /// Presence head alone, cross-entropy; everything else frozen.
    Presence,
}

impl Phase {
    /// Index 0 or 1.
    pub fn index(self) -> usize {
        match self {
            Phase::Box => 0,
            Phase::Presence => 1,
        }
    }
}

/// A training run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Network.
    pub model: ModelConfig,
    /// Epochs of phase 1 (box regression).
    #[serde(default = "default_box_epochs")]
    pub epochs_box: usize,
    /// Epochs of phase 2 (presence).
    #[serde(default = "default_presence_epochs")]
    pub epochs_presence: usize,
    /// Samples per optimizer step.
    #[serde(default = "default_batch")]
    pub batch_size: usize,
    /// Adam learning rate (both phases).
    #[serde(default = "default_lr")]
    pub learning_rate: f64,
    /// Adam epsilon (burn's default is 1e-5; PyTorch's is 1e-8, the value used here).
    #[serde(default = "default_eps")]
    pub adam_epsilon: f32,
    /// Seed of weight init, data order and dropout.
    #[serde(default)]
    pub seed: u64,
    /// Modality dropout curriculum.
    #[serde(default)]
    pub curriculum: Curriculum,
    /// Backend.
    #[serde(default)]
    pub backend: BackendConfig,
}

fn default_box_epochs() -> usize {
    PAPER_EPOCHS[0]
}
fn default_presence_epochs() -> usize {
    PAPER_EPOCHS[1]
}
fn default_batch() -> usize {
    32
}
fn default_lr() -> f64 {
    5e-5
}
fn default_eps() -> f32 {
    1e-8
}

impl TrainConfig {
    /// The paper's run (§V) for `model`: 300 + 40 epochs, batch 32, Adam lr 5e-5, SAUL.
    pub fn paper(model: ModelConfig) -> Self {
        TrainConfig {
            model,
            epochs_box: default_box_epochs(),
            epochs_presence: default_presence_epochs(),
            batch_size: default_batch(),
            learning_rate: default_lr(),
            adam_epsilon: default_eps(),
            seed: 0,
            curriculum: Curriculum::Saul,
            backend: BackendConfig::default(),
        }
    }

    /// Epochs of `phase`.
    pub fn epochs(&self, phase: Phase) -> usize {
        match phase {
            Phase::Box => self.epochs_box,
            Phase::Presence => self.epochs_presence,
        }
    }

    /// Parses TOML text; `name` is used in errors.
    pub fn from_toml(text: &str, name: &Path) -> Result<Self> {
        let cfg: TrainConfig = toml::from_str(text).map_err(|source| NnError::ConfigParse {
            path: name.to_path_buf(),
            source,
        })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Reads a TOML file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| NnError::io(path, e))?;
        Self::from_toml(&text, path)
    }

    /// TOML text of this config.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("a TrainConfig always serializes")
    }

    /// Checks ranges.
    pub fn validate(&self) -> Result<()> {
        self.model.validate()?;
        if self.batch_size == 0 {
            return Err(NnError::Config("batch_size must be at least 1".into()));
        }
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return Err(NnError::Config(format!(
                "learning_rate {} must be positive",
                self.learning_rate
            )));
        }
        if !(self.adam_epsilon > 0.0 && self.adam_epsilon.is_finite()) {
            return Err(NnError::Config(format!(
                "adam_epsilon {} must be positive",
                self.adam_epsilon
            )));
        }
        self.backend.validate()?;
        self.curriculum.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::BackendKind;
    use crate::dropout::DropoutSchedule;

    #[test]
    fn example_config_parses_to_the_paper_run() {
        let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/train.toml"));
        let cfg = TrainConfig::load(path).unwrap();
        assert_eq!(
            cfg,
            TrainConfig {
                seed: cfg.seed,
                // The example names flex, whichever backend is this build's default.
                backend: BackendConfig {
                    kind: BackendKind::Flex,
                    ..BackendConfig::default()
                },
                ..TrainConfig::paper(ModelConfig::paper())
            }
        );
        assert_eq!(cfg.adam_epsilon, 1e-8);
        let back = TrainConfig::from_toml(&cfg.to_toml(), Path::new("roundtrip")).unwrap();
        assert_eq!(back, cfg);
    }

    #[test]
    fn custom_curriculum_from_toml() {
        let text = r#"
            seed = 3
            [model]
            height = 64
            width = 80
            [curriculum.custom]
            box_phase = { stages = [{ start_epoch = 0, end_epoch = 2, p = [0.5, 0.0, 0.0] }] }
            presence_phase = { stages = [] }
        "#;
        let cfg = TrainConfig::from_toml(text, Path::new("t.toml")).unwrap();
        let Curriculum::Custom {
            box_phase,
            presence_phase,
        } = &cfg.curriculum
        else {
            panic!()
        };
        assert_eq!(box_phase.probabilities(1), [0.5, 0.0, 0.0]);
        assert_eq!(presence_phase, &DropoutSchedule::default());
    }

    #[test]
    fn errors_name_the_file_and_line() {
        let err = TrainConfig::from_toml(
            "[model]\nheight = 64\nwidth = 80\nbatch = 3\n",
            Path::new("bad.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("bad.toml") && err.contains("line 4"), "{err}");
        let err = TrainConfig::from_toml(
            "batch_size = 0\n[model]\nheight = 64\nwidth = 80\n",
            Path::new("z.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("batch_size"), "{err}");
        let err = TrainConfig::from_toml("[model]\nheight = 8\nwidth = 8\n", Path::new("s.toml"))
            .unwrap_err();
        assert!(err.to_string().contains("too small"), "{err}");
    }
}
