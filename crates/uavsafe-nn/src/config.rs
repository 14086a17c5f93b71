//! The training configuration, read from TOML (see `examples/train.toml`).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::augment::Augment;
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

/// Which validation score picks the epoch a phase keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Selection {
    /// The phase's metric (boxed share, then peak F1) with every sensor working.
    #[default]
    AllSensors,
    /// The mean of that and the same metric with the RGB camera failed, for the networks that
    /// read RGB and another sensor (the others: with every sensor working). A fail-safe
    /// detector is judged on both: an epoch that gains a little with the camera and loses much
    /// without it is not the better one.
    AllAndRgbFault,
}

/// The learning rate over a phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LrSchedule {
    /// `learning_rate` throughout (the paper).
    #[default]
    Constant,
    /// Half a cosine from `learning_rate` down to 1 % of it over each phase's steps (Loshchilov &
    /// Hutter 2017, without restarts): a short schedule ends on small steps instead of stopping
    /// mid-stride.
    Cosine,
    /// The same half cosine over each stage of the phase's modality-dropout curriculum, from
    /// `learning_rate` again at the start of every stage (a warm restart, Loshchilov & Hutter
    /// 2017): a curriculum's later stage, which shows the network inputs the earlier one hid,
    /// starts on full steps instead of the tail of a decayed schedule. Without stages it is
    /// [`LrSchedule::Cosine`].
    CosinePerStage,
}

impl LrSchedule {
    /// The rate at `progress` (fraction of the phase done) for base rate `lr`; `stages` are the
    /// phase's curriculum stages as (from, to) fractions, used by [`LrSchedule::CosinePerStage`].
    /// `warmup` (a fraction of the phase, 0 = none) scales the rate by a linear ramp from 1 % to
    /// 100 % over the start of every segment: the phase, or under [`LrSchedule::CosinePerStage`]
    /// each stage, where the rate restarts.
    pub fn at(self, lr: f64, progress: f64, stages: &[(f32, f32)], warmup: f64) -> f64 {
        let x = progress.clamp(0.0, 1.0);
        let (start, rate) = self.segment_rate(lr, x, stages);
        if warmup > 0.0 {
            rate * ((x - start) / warmup).clamp(0.01, 1.0)
        } else {
            rate
        }
    }

    /// The start of the segment holding `x`, and the rate there before any warm-up.
    fn segment_rate(self, lr: f64, x: f64, stages: &[(f32, f32)]) -> (f64, f64) {
        match self {
            LrSchedule::Constant => (0.0, lr),
            LrSchedule::Cosine => (0.0, half_cosine(lr, x)),
            LrSchedule::CosinePerStage => {
                // Stage boundaries cut the phase into segments (gaps between stages count as
                // segments of their own), each with its own half cosine.
                let mut cuts: Vec<f64> = vec![0.0, 1.0];
                for &(a, b) in stages {
                    cuts.extend([a as f64, b as f64]);
                }
                cuts.retain(|c| (0.0..=1.0).contains(c));
                cuts.sort_by(f64::total_cmp);
                cuts.dedup();
                // Compared in f32, the precision of the stage bounds and of the curriculum's
                // own look-up, so that the rate restarts on the step the stage starts.
                let xf = x as f32;
                let k = cuts
                    .partition_point(|&c| c as f32 <= xf)
                    .clamp(1, cuts.len() - 1);
                let (a, b) = (cuts[k - 1], cuts[k]);
                (a, half_cosine(lr, ((x - a) / (b - a)).clamp(0.0, 1.0)))
            }
        }
    }
}

/// Half a cosine from `lr` at `x` = 0 down to 1 % of it at `x` = 1.
fn half_cosine(lr: f64, x: f64) -> f64 {
    let floor = 0.01 * lr;
    floor + (lr - floor) * 0.5 * (1.0 + (std::f64::consts::PI * x).cos())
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
    /// Train on every `frame_stride`-th frame in each epoch, the offset moving by one each epoch,
    /// so consecutive near-duplicate frames (30 FPS) are spread over epochs rather than repeated
    /// within one; 1 = every frame every epoch. Validation scores every `frame_stride`-th frame
    /// (the same frames each epoch).
    #[serde(default = "default_stride")]
    pub frame_stride: usize,
    /// Augmentation (off by default, as in the paper).
    #[serde(default)]
    pub augment: Augment,
    /// How the learning rate changes over each phase (constant by default, as in the paper).
    #[serde(default)]
    pub lr_schedule: LrSchedule,
    /// Linear learning-rate warm-up at the start of every schedule segment, as a fraction of the
    /// phase (0 = none, the paper). Adam's first steps move every weight by about the full rate
    /// whatever its gradient; without batch normalisation that can push a whole squeeze layer
    /// below zero for every input, and the network then routes around it.
    #[serde(default)]
    pub lr_warmup: f64,
    /// A trained model (run folder, `model/` or checkpoint folder) whose weights start this run
    /// instead of random ones (see `warm_start`): none by default, as in the paper.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warm_start: Option<std::path::PathBuf>,
    /// The validation score that picks each phase's kept epoch (with a validation source).
    #[serde(default)]
    pub selection: Selection,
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
fn default_stride() -> usize {
    1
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
            frame_stride: 1,
            augment: Augment::NONE,
            lr_schedule: LrSchedule::Constant,
            lr_warmup: 0.0,
            warm_start: None,
            selection: Selection::AllSensors,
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

    /// Checks an `lr_warmup` value: a fraction of the phase in [0, 1) (1 would leave no step at
    /// the full rate). Also what an experiment plan's `lr_warmup` is checked by.
    pub fn check_lr_warmup(warmup: f64) -> Result<()> {
        if (0.0..1.0).contains(&warmup) {
            Ok(())
        } else {
            Err(NnError::Config(format!(
                "lr_warmup {warmup} must be a fraction of the phase in [0, 1)"
            )))
        }
    }

    /// Checks ranges.
    pub fn validate(&self) -> Result<()> {
        self.model.validate()?;
        if self.frame_stride == 0 {
            return Err(NnError::Config("frame_stride must be at least 1".into()));
        }
        self.augment.validate()?;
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
        Self::check_lr_warmup(self.lr_warmup)?;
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
    fn cosine_schedule_starts_at_the_rate_and_ends_at_one_percent() {
        let lr = 1e-3;
        assert_eq!(LrSchedule::Constant.at(lr, 0.7, &[], 0.0), lr);
        let c = LrSchedule::Cosine;
        assert!((c.at(lr, 0.0, &[], 0.0) - lr).abs() < 1e-15);
        assert!((c.at(lr, 1.0, &[], 0.0) - 0.01 * lr).abs() < 1e-15);
        // Half way down the cosine: the mean of the two ends.
        assert!((c.at(lr, 0.5, &[], 0.0) - 0.505 * lr).abs() < 1e-12);
        let steps: Vec<f64> = (0..=10)
            .map(|k| c.at(lr, k as f64 / 10.0, &[], 0.0))
            .collect();
        assert!(steps.windows(2).all(|w| w[1] < w[0]));
    }

    #[test]
    fn cosine_per_stage_restarts_at_every_stage() {
        let lr = 1e-3;
        let c = LrSchedule::CosinePerStage;
        let halves = [(0.0, 0.5), (0.5, 1.0)];
        // Each half is a whole cosine of its own: full at its start, the midpoint value half way,
        // 1 % at its end.
        assert!((c.at(lr, 0.0, &halves, 0.0) - lr).abs() < 1e-15);
        assert!((c.at(lr, 0.25, &halves, 0.0) - 0.505 * lr).abs() < 1e-12);
        assert!((c.at(lr, 0.5, &halves, 0.0) - lr).abs() < 1e-15);
        assert!((c.at(lr, 0.75, &halves, 0.0) - 0.505 * lr).abs() < 1e-12);
        assert!((c.at(lr, 1.0, &halves, 0.0) - 0.01 * lr).abs() < 1e-15);
        assert!(c.at(lr, 0.499, &halves, 0.0) < 0.02 * lr);
        // Without stages, or with one stage over the phase, it is the plain cosine.
        for x in [0.0, 0.3, 0.5, 0.9, 1.0] {
            let plain = LrSchedule::Cosine.at(lr, x, &[], 0.0);
            assert!((c.at(lr, x, &[], 0.0) - plain).abs() < 1e-15);
            assert!((c.at(lr, x, &[(0.0, 1.0)], 0.0) - plain).abs() < 1e-15);
        }
        // A gap between stages is a segment of its own.
        assert!((c.at(lr, 0.6, &[(0.0, 0.6), (0.8, 1.0)], 0.0) - lr).abs() < 1e-15);
    }

    #[test]
    fn warm_up_ramps_every_segment_from_one_percent() {
        let lr = 1e-3;
        let halves = [(0.0, 0.5), (0.5, 1.0)];
        for c in [
            LrSchedule::Constant,
            LrSchedule::Cosine,
            LrSchedule::CosinePerStage,
        ] {
            // The first step of the phase runs at 1 %, half way up the ramp at half the rate of
            // the schedule without warm-up, and from the end of the ramp on at that rate.
            assert!(
                (c.at(lr, 0.0, &halves, 0.1) - 0.01 * c.at(lr, 0.0, &halves, 0.0)).abs() < 1e-15
            );
            let half = c.at(lr, 0.05, &halves, 0.1) / c.at(lr, 0.05, &halves, 0.0);
            assert!((half - 0.5).abs() < 1e-12, "{c:?}: {half}");
            for x in [0.1, 0.3, 0.9] {
                assert_eq!(
                    c.at(lr, x, &halves, 0.1),
                    c.at(lr, x, &halves, 0.0),
                    "{c:?} at {x}"
                );
            }
        }
        // Only where the rate restarts does the ramp start again.
        let c = LrSchedule::CosinePerStage;
        assert!((c.at(lr, 0.5, &halves, 0.1) - 0.01 * lr).abs() < 1e-15);
        assert!((c.at(lr, 0.55, &halves, 0.1) / c.at(lr, 0.55, &halves, 0.0) - 0.5).abs() < 1e-12);
        assert_eq!(
            LrSchedule::Cosine.at(lr, 0.55, &halves, 0.1),
            LrSchedule::Cosine.at(lr, 0.55, &halves, 0.0)
        );
    }

    #[test]
    fn custom_curriculum_from_toml() {
        let text = r#"
            seed = 3
            [model]
            height = 64
            width = 80
            [curriculum.custom]
            box_phase = { stages = [{ from = 0.0, to = 0.5, p = [0.5, 0.0, 0.0] }] }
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
        assert_eq!(box_phase.probabilities(0.25), [0.5, 0.0, 0.0]);
        assert_eq!(box_phase.probabilities(0.75), [0.0; 3]);
        assert_eq!(presence_phase, &DropoutSchedule::default());
    }

    #[test]
    fn errors_name_the_file_and_line() {
        let err = TrainConfig::from_toml(
            "[model]\nheight = 64\nwidth = 80\nbatch = 3\n",
            Path::new("bad.toml"),
        )
        .unwrap_err();
        // The file is in the message, the line in its cause (the parser's error, from source()).
        let cause = std::error::Error::source(&err).map(|c| c.to_string());
        assert!(err.to_string().contains("bad.toml"), "{err}");
        assert!(
            cause.as_ref().is_some_and(|c| c.contains("line 4")),
            "{cause:?}"
        );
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
