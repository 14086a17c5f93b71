//! What an experiment runs: the presets `tiny` (CI), `quick` (the README's main job) and `paper`
//! (the full protocol, for a GPU), and the five trained models of the paper's comparisons.

use serde::{Deserialize, Serialize};
use uavsafe_nn::{Curriculum, Variant};

use crate::error::ExperimentError;
use crate::sensor_set::SensorSet;

/// One of the models the paper compares (results.json key in brackets).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    /// Cross-fusion trained with BlackIn (`blackin`).
    Blackin,
    /// Cross-fusion trained with SAUL (`saul`).
    Saul,
    /// Early fusion (6 channels, no highway), trained with SAUL (`early_fusion`).
    EarlyFusion,
    /// RGB channels only, no modality dropout (`rgb_only`).
    RgbOnly,
    /// DVS channels only, no modality dropout (`dvs_only`).
    DvsOnly,
}

impl ModelKind {
    /// All five, in report order.
    pub const ALL: [ModelKind; 5] = [
        ModelKind::Blackin,
        ModelKind::Saul,
        ModelKind::EarlyFusion,
        ModelKind::RgbOnly,
        ModelKind::DvsOnly,
    ];

    /// The key in results.json.
    pub fn key(self) -> &'static str {
        match self {
            ModelKind::Blackin => "blackin",
            ModelKind::Saul => "saul",
            ModelKind::EarlyFusion => "early_fusion",
            ModelKind::RgbOnly => "rgb_only",
            ModelKind::DvsOnly => "dvs_only",
        }
    }

    /// Network variant.
    pub fn variant(self) -> Variant {
        match self {
            ModelKind::Blackin | ModelKind::Saul => Variant::CrossFusion,
            ModelKind::EarlyFusion => Variant::EarlyFusion,
            ModelKind::RgbOnly => Variant::RgbOnly,
            ModelKind::DvsOnly => Variant::DvsOnly,
        }
    }

    /// Training curriculum. A single-modality network gets none: dropping its only input would
    /// only teach it to output the prior.
    pub fn curriculum(self) -> Curriculum {
        match self {
            ModelKind::Blackin => Curriculum::BlackIn,
            ModelKind::Saul | ModelKind::EarlyFusion => Curriculum::Saul,
            ModelKind::RgbOnly | ModelKind::DvsOnly => Curriculum::None,
        }
    }
}

/// Which train/test splits to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FoldPlan {
    /// The paper's 5 folds (each tests on one challenging fly acquisition).
    Paper,
    /// One small split for quick runs.
    Quick,
}

/// Simulated data to make when no dataset is given.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimPlan {
    /// Acquisitions to simulate (names of the acquisition table); `None` = the whole table.
    pub only: Option<Vec<String>>,
    /// Seconds per acquisition.
    pub duration_s: f64,
    /// Simulation seed.
    pub seed: u64,
}

/// A whole experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExperimentPlan {
    /// Preset name.
    pub preset: String,
    /// Data to simulate when `--data` is not given.
    pub sim: SimPlan,
    /// Integer downscale of the input tensor (1 = 6×260×346).
    pub downscale: u32,
    /// Phase-1 (box) epochs.
    pub epochs_box: usize,
    /// Phase-2 (presence) epochs.
    pub epochs_presence: usize,
    /// Batch size.
    pub batch_size: usize,
    /// Adam learning rate.
    pub learning_rate: f64,
    /// Training seeds: every model is trained once per seed and fold.
    pub seeds: Vec<u64>,
    /// Splits.
    pub folds: FoldPlan,
    /// Models to train.
    pub models: Vec<ModelKind>,
    /// Test-time sensor combinations.
    pub sensor_sets: Vec<SensorSet>,
}

impl ExperimentPlan {
    /// A preset by name: `tiny`, `quick` or `paper`.
    pub fn preset(name: &str) -> Result<Self, ExperimentError> {
        match name {
            "tiny" => Ok(Self::tiny()),
            "quick" => Ok(Self::quick()),
            "paper" => Ok(Self::paper()),
            other => Err(ExperimentError::Plan(format!(
                "unknown preset {other:?}: expected tiny, quick or paper"
            ))),
        }
    }

    /// The smallest end-to-end run (CI): a few seconds of a few acquisitions, one epoch per phase.
    pub fn tiny() -> Self {
        ExperimentPlan {
            preset: "tiny".into(),
            sim: SimPlan {
                only: Some(
                    ["h-wall-1", "f-wall-1", "f-aisles-1"]
                        .map(String::from)
                        .to_vec(),
                ),
                duration_s: 1.0,
                seed: 1,
            },
            downscale: 4,
            epochs_box: 1,
            epochs_presence: 1,
            batch_size: 8,
            learning_rate: 5e-4,
            seeds: vec![0],
            folds: FoldPlan::Quick,
            models: ModelKind::ALL.to_vec(),
            sensor_sets: SensorSet::EVERY.to_vec(),
        }
    }

    /// The README's main job: ≤ 30 minutes on 2 cores from a fresh machine.
    pub fn quick() -> Self {
        ExperimentPlan {
            preset: "quick".into(),
            sim: SimPlan {
                only: Some(
                    [
                        "h-wall-1",
                        "h-benches-1",
                        "h-shelves-1",
                        "h-aisles-1",
                        "h-aisles-2",
                        "f-wall-1",
                        "f-wall-2",
                        "f-shelves-benches-1",
                        "f-gate-1",
                        "f-aisles-1",
                        "f-aisles-2",
                        "f-aisles-gate-1",
                    ]
                    .map(String::from)
                    .to_vec(),
                ),
                duration_s: 6.0,
                seed: 1,
            },
            downscale: 4,
            epochs_box: 4,
            epochs_presence: 2,
            batch_size: 32,
            learning_rate: 5e-4,
            seeds: vec![0, 1, 2],
            folds: FoldPlan::Quick,
            models: ModelKind::ALL.to_vec(),
            sensor_sets: SensorSet::EVERY.to_vec(),
        }
    }

    /// The paper's protocol: the whole table, full resolution, 300 + 40 epochs, 5 folds, 3 seeds.
    pub fn paper() -> Self {
        ExperimentPlan {
            preset: "paper".into(),
            sim: SimPlan {
                only: None,
                duration_s: 20.0,
                seed: 1,
            },
            downscale: 1,
            epochs_box: 300,
            epochs_presence: 40,
            batch_size: 32,
            learning_rate: 5e-5,
            seeds: vec![0, 1, 2],
            folds: FoldPlan::Paper,
            models: ModelKind::ALL.to_vec(),
            sensor_sets: SensorSet::EVERY.to_vec(),
        }
    }
}
