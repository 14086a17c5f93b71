//! What an experiment runs: the presets `tiny` (CI), `quick` (the README's main job) and `paper`
//! (the full protocol, for a GPU), and the five trained models of the paper's comparisons.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use uavsafe_nn::{Augment, Curriculum, LrSchedule, Selection, Variant};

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

    /// Whether the plan's `warm_start` starts this model from the RGB-only one: the models whose
    /// network reads the RGB channels and more ([`Variant::fuses_rgb`]).
    pub fn warm_starts(self) -> bool {
        self.variant().fuses_rgb()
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

/// A test-time fault that is not a zeroed modality: the test acquisitions are simulated again
/// under a recording condition (same scene, same seed: only the condition differs) and every
/// trained model is evaluated on them with all sensors on, either as the network sees them or
/// through the live sensor-health monitor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TestCondition {
    /// Key in results.json and report.md (`rgb_frozen`, `low_light`, `lens_dirt`).
    pub key: String,
    /// The simulator's condition in its own syntax (`frozen@1`, `low-light:0.1`, `lens-dirt:0.3`;
    /// see `uavsafe_sim::Condition`).
    pub condition: String,
    /// Evaluate as `uavsafe detect` flies: each frame's tensor goes through the live
    /// sensor-health monitor (`uavsafe_live::HealthMonitor`), which zeroes the channels of every
    /// sensor it flags at that frame, before the model sees it. Off: the tensor as recorded.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub health_monitor: bool,
}

impl TestCondition {
    /// The three faults of issue 6, at values a user would recognise, and the frozen frame once
    /// more through the health monitor:
    /// - `rgb_frozen` = `frozen@1`: the RGB camera keeps delivering the frame it took just before
    ///   1 s after the start (a hung driver); DVS and radar keep working.
    /// - `rgb_frozen_monitored`: the same recordings, each tensor through the live sensor-health
    ///   monitor first, which flags a frame identical to the previous one byte for byte and zeroes
    ///   RGB (the network alone cannot tell a frozen frame from a still scene).
    /// - `low_light` = `low-light:0.1`: the hall lit at a tenth of its normal level (most ceiling
    ///   lights off) for the whole recording, at the same fixed exposure, so the RGB frames are
    ///   about 10× darker and noisier; the DVS sees the same dimmed scene.
    /// - `lens_dirt` = `lens-dirt:0.3`: dirt blotches over about 30 % of the shared lens view, a
    ///   grey veil that hides what lies behind them, for both APS and DVS.
    pub fn standard() -> Vec<TestCondition> {
        [
            ("rgb_frozen", "frozen@1", false),
            ("low_light", "low-light:0.1", false),
            ("lens_dirt", "lens-dirt:0.3", false),
            ("rgb_frozen_monitored", "frozen@1", true),
        ]
        .map(|(key, condition, health_monitor)| TestCondition {
            key: key.into(),
            condition: condition.into(),
            health_monitor,
        })
        .to_vec()
    }

    /// The key whose folder holds this condition's recordings: that of the first of `all` (the
    /// plan's conditions) with the same simulator condition, so that a condition evaluated twice
    /// (as recorded and through the monitor) is simulated once.
    pub fn recordings_key<'a>(&'a self, all: &'a [TestCondition]) -> &'a str {
        all.iter()
            .find(|c| c.condition == self.condition)
            .map_or(&self.key, |c| &c.key)
    }

    /// The parsed simulator condition.
    pub fn parse(&self) -> Result<uavsafe_sim::Condition, ExperimentError> {
        self.condition
            .parse()
            .map_err(|e| ExperimentError::Plan(format!("test condition {:?}: {e}", self.key)))
    }

    /// One sentence for the report: what the key means.
    pub fn describe(&self) -> String {
        use uavsafe_sim::Condition as C;
        let what = match self.parse() {
            Ok(C::FrozenFrame { span }) => format!(
                "the RGB camera repeats the frame taken just before {} s from the start{} (DVS and radar work)",
                span.from_s,
                span.to_s.map_or(String::new(), |e| format!(" until {e} s"))
            ),
            Ok(C::LowLight { factor, .. }) => format!(
                "scene illumination × {factor} (a dim hall, same fixed exposure: RGB frames about {:.0}× darker and noisier; the DVS sees the dimmed scene too)",
                1.0 / factor
            ),
            Ok(C::LensDirt { coverage, .. }) => format!(
                "dirt over about {:.0} % of the lens, a grey veil hiding what lies behind it, for both RGB and DVS",
                coverage * 100.0
            ),
            Ok(C::WaterDrops { drops, .. }) => format!("{drops} water drops on the lens"),
            Ok(C::Blackout { .. }) => {
                "the RGB frames are black (a real blackout, not zeroed channels)".into()
            }
            Ok(other) => format!("simulator condition {other}"),
            Err(e) => e.to_string(),
        };
        let how = if self.health_monitor {
            "evaluated with all sensors on through the live sensor-health monitor of `uavsafe detect`, which zeroes the channels of each sensor it flags at that frame (a frame identical to the previous one flags RGB)"
        } else {
            "evaluated with all sensors on"
        };
        format!(
            "`{}` = simulator condition `{}`: {what}; the test acquisitions are simulated again with the same scene and seed, and {how}.",
            self.key, self.condition
        )
    }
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
    /// Test recordings of the quick split (the first paper test candidates, round-robin over the
    /// challenging fly sets); the paper's folds test on one each.
    #[serde(default = "one")]
    pub quick_tests: usize,
    /// Training recordings of each fold held out for validation (epoch selection); 0 = none.
    #[serde(default)]
    pub validation: usize,
    /// Train on every n-th frame per epoch, the offset rotating each epoch (see `TrainConfig`).
    #[serde(default = "one")]
    pub frame_stride: usize,
    /// Training augmentation (see `uavsafe_nn::Augment`).
    #[serde(default)]
    pub augment: Augment,
    /// Learning rate over each phase.
    #[serde(default)]
    pub lr_schedule: LrSchedule,
    /// Learning-rate warm-up at the start of each schedule segment, a fraction of the phase (see
    /// `TrainConfig::lr_warmup`).
    #[serde(default)]
    pub lr_warmup: f64,
    /// Start every fusion model (BlackIn, SAUL, early fusion) from the RGB-only model of the same
    /// seed and fold instead of random weights (`uavsafe_nn::warm_start`); needs `rgb_only` among
    /// the models, whose runs then train first.
    #[serde(default)]
    pub warm_start: bool,
    /// Adam learning rate of the warm-started runs (`warm_start`); `None`: `learning_rate`. A
    /// fine-tuned network takes a smaller step than one trained from random weights.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warm_start_learning_rate: Option<f64>,
    /// The validation score that picks each run's kept epochs (see `uavsafe_nn::Selection`).
    #[serde(default)]
    pub selection: Selection,
    /// Models to train.
    pub models: Vec<ModelKind>,
    /// Test-time sensor combinations.
    pub sensor_sets: Vec<SensorSet>,
    /// Test-time recording conditions (test acquisitions simulated again under each).
    #[serde(default)]
    pub conditions: Vec<TestCondition>,
}

fn one() -> usize {
    1
}

/// Training samples (forward, berHu, backward, Adam step) per CPU-second and input pixel ×
/// pixels, end to end: the quick preset's training stage with 3 seeds (a 2-core AMD EPYC with
/// AVX-512, Zen 5; the build of commit 48d02bb, `timings.json`) took 1 599 CPU-s for 3.525e5 box
/// and 1.296e5 presence sample-epochs and 0.810e5 validation passes, 264 samples per CPU-second
/// at 65×86. `uavsafe bench train --height 65 --width 86 --steps 20` gave 300 on the same machine
/// just before (median of 294, 300 and 368): it leaves out reading the tensors, augmentation,
/// modality dropout, validation bookkeeping and checkpoints. The cost scales with the pixel count.
const TRAIN_SAMPLE_PIXELS_PER_CPU_S: f64 = 264.0 * 65.0 * 86.0;
/// `uavsafe bench train --height 65 --width 86` (batch 16, flex, 2 threads) on the machine whose
/// rates the cost model holds (see [`TRAIN_SAMPLE_PIXELS_PER_CPU_S`]), samples per second. A
/// machine's own figure scales the whole estimate ([`PlanEstimate::on_machine`]): between two
/// machines of this project that gave 182 and 261, every stage of the quick preset (simulation,
/// training, prediction) took 1.26–1.35× as long on the slower.
pub const REFERENCE_BENCH_SAMPLES_PER_S: f64 = 300.0;
/// The input of that benchmark, height × width.
pub const REFERENCE_BENCH_INPUT: (usize, usize) = (65, 86);
/// The share of frames with a person in view in a simulated acquisition of the quick preset's
/// length (`cargo run -p uavsafe-sim --example label_share -- 8 1`: 67.7 % at 8 s); the box phase
/// trains on those frames alone.
const PRESENT_SHARE: f64 = 0.68;
/// A phase-2 (presence) or test sample costs a forward pass, about a third of a training step.
const FORWARD_FRACTION: f64 = 1.0 / 3.0;
/// Simulator CPU-seconds per simulated second of one acquisition, on the machine and build of
/// [`TRAIN_SAMPLE_PIXELS_PER_CPU_S`]: the quick preset simulated 30 × 8 s and the 24 s
/// calibration in 124 CPU-s (0.47 per second), its test conditions 3 × 24 s in 42 (0.58).
const SIM_CPU_S_PER_S: f64 = 0.5;
/// Seconds the calibration recording lasts (4 heights × 6 spots × 1 s hold).
const CALIBRATION_S: f64 = 24.0;
/// Frames per second of the RGB camera (DESIGN.md: 30 FPS APS).
const FPS: f64 = 30.0;

/// A dataset that a plan reads instead of simulating one: its manifest and the duration of each
/// recording, which is all [`ExperimentPlan::estimate`] needs of it.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetSummary {
    /// `dataset.toml`.
    pub manifest: uavsafe_data::DatasetManifest,
    /// Seconds of each recording (its `recording.toml`'s `duration_s`), by name.
    pub duration_s: BTreeMap<String, f64>,
}

impl DatasetSummary {
    /// Reads `<dir>/dataset.toml` and the `recording.toml` of every recording it lists.
    pub fn load(dir: &std::path::Path) -> Result<Self, ExperimentError> {
        let manifest = uavsafe_data::DatasetManifest::load(dir)?;
        let duration_s = manifest.durations_s(dir)?;
        Ok(DatasetSummary {
            manifest,
            duration_s,
        })
    }
}

/// What a plan will do and roughly cost, without doing it (`uavsafe experiment --dry-run`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanEstimate {
    /// Preset name.
    pub preset: String,
    /// Recordings of the dataset (simulated or given).
    pub recordings: usize,
    /// Folds: (name, training recordings, test recordings).
    pub folds: Vec<(String, usize, Vec<String>)>,
    /// Training runs: models × seeds × folds.
    pub runs: usize,
    /// Input tensor height × width.
    pub input: (usize, usize),
    /// Box + presence epochs per run.
    pub epochs: (usize, usize),
    /// Sample-epochs of training over all runs (box phase, presence phase).
    pub sample_epochs: (f64, f64),
    /// Validation forward passes during training (every `frame_stride`-th validation frame per
    /// epoch, over all runs).
    pub validation_forwards: f64,
    /// Test evaluations (frames × sensor sets and conditions, over all runs).
    pub test_forwards: f64,
    /// Estimated CPU-seconds: simulation (dataset, test conditions), training, prediction.
    pub cpu_s: BTreeMap<String, f64>,
    /// Estimated total CPU-hours.
    pub cpu_hours: f64,
    /// Estimated wall-clock hours on 2 unloaded cores: CPU time / 1.85, the measured CPU/wall
    /// ratio of the quick preset with one training run per core at once (a single run keeps only
    /// about 1.3 of 2 cores busy).
    pub wall_hours_2_cores: f64,
}

/// A [`PlanEstimate`] scaled to the machine it is printed on (`uavsafe experiment --dry-run
/// --measure`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MachineEstimate {
    /// `uavsafe bench train` here at [`REFERENCE_BENCH_INPUT`], samples per second.
    pub bench_samples_per_s: f64,
    /// The same on the machine of the cost model ([`REFERENCE_BENCH_SAMPLES_PER_S`]).
    pub reference_samples_per_s: f64,
    /// reference / here: how much longer than the estimate every stage takes here.
    pub factor: f64,
    /// Estimated CPU-hours here.
    pub cpu_hours: f64,
    /// Estimated wall-clock hours on 2 unloaded cores here.
    pub wall_hours_2_cores: f64,
}

impl MachineEstimate {
    /// One line.
    pub fn to_text(&self) -> String {
        format!(
            "on this machine: `bench train` gives {:.0} samples/s at 6×{}×{} against {:.0} on the cost model's, so about {:.2} CPU-hours, {:.2} h wall on 2 unloaded cores",
            self.bench_samples_per_s,
            REFERENCE_BENCH_INPUT.0,
            REFERENCE_BENCH_INPUT.1,
            self.reference_samples_per_s,
            self.cpu_hours,
            self.wall_hours_2_cores
        )
    }
}

impl PlanEstimate {
    /// The estimate scaled to a machine on which `uavsafe bench train` at
    /// [`REFERENCE_BENCH_INPUT`] gives `bench_samples_per_s`: every stage's CPU time by the ratio
    /// of the reference figure to it.
    pub fn on_machine(&self, bench_samples_per_s: f64) -> MachineEstimate {
        let factor = if bench_samples_per_s > 0.0 {
            REFERENCE_BENCH_SAMPLES_PER_S / bench_samples_per_s
        } else {
            f64::INFINITY
        };
        MachineEstimate {
            bench_samples_per_s,
            reference_samples_per_s: REFERENCE_BENCH_SAMPLES_PER_S,
            factor,
            cpu_hours: self.cpu_hours * factor,
            wall_hours_2_cores: self.wall_hours_2_cores * factor,
        }
    }

    /// Human-readable lines.
    pub fn to_text(&self) -> String {
        use std::fmt::Write as _;
        let mut o = String::new();
        let _ = writeln!(o, "preset {}: {} recordings", self.preset, self.recordings);
        for (name, train, test) in &self.folds {
            let _ = writeln!(
                o,
                "  fold {name}: train on {train} recordings, test on {}",
                test.join(", ")
            );
        }
        let _ = writeln!(
            o,
            "{} training runs (models × seeds × folds), input 6×{}×{}, {} + {} epochs",
            self.runs, self.input.0, self.input.1, self.epochs.0, self.epochs.1
        );
        let _ = writeln!(
            o,
            "training: {:.3e} box + {:.3e} presence sample-epochs, {:.3e} validation passes; test: {:.3e} forward passes",
            self.sample_epochs.0,
            self.sample_epochs.1,
            self.validation_forwards,
            self.test_forwards
        );
        for (k, v) in &self.cpu_s {
            let _ = writeln!(
                o,
                "  estimated {k}: {:.0} CPU-s ({:.2} CPU-h)",
                v,
                v / 3600.0
            );
        }
        let _ = writeln!(
            o,
            "estimated total: {:.2} CPU-hours, about {:.2} h wall on 2 unloaded CPU cores (burn flex); a GPU backend is far faster",
            self.cpu_hours, self.wall_hours_2_cores
        );
        o
    }
}

impl ExperimentPlan {
    /// Checks the plan: seeds, models and test-condition keys.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        if self.seeds.is_empty() || self.models.is_empty() {
            return Err(ExperimentError::Plan(
                "the plan needs at least one seed and one model".into(),
            ));
        }
        if self.warm_start && !self.models.contains(&ModelKind::RgbOnly) {
            return Err(ExperimentError::Plan(
                "warm_start starts the fusion models from the RGB-only ones: add \"rgb_only\" to models"
                    .into(),
            ));
        }
        uavsafe_nn::TrainConfig::check_lr_warmup(self.lr_warmup)?;
        if let Some(lr) = self.warm_start_learning_rate
            && !(lr.is_finite() && lr > 0.0)
        {
            return Err(ExperimentError::Plan(format!(
                "warm_start_learning_rate = {lr}: expected a positive learning rate"
            )));
        }
        let mut keys: Vec<&str> = self.sensor_sets.iter().map(|s| s.key()).collect();
        for c in &self.conditions {
            c.parse()?;
            if keys.contains(&c.key.as_str()) {
                return Err(ExperimentError::Plan(format!(
                    "test condition key {:?} is used twice (or is a sensor-set key)",
                    c.key
                )));
            }
            keys.push(&c.key);
        }
        Ok(())
    }

    /// The Adam learning rate of a run: `warm_start_learning_rate` for one that starts from the
    /// RGB-only model, where set, else `learning_rate`.
    pub fn learning_rate_for(&self, warm_started: bool) -> f64 {
        match self.warm_start_learning_rate {
            Some(lr) if warm_started => lr,
            _ => self.learning_rate,
        }
    }

    /// Where this plan departs from the paper's protocol (300 + 40 epochs, Adam lr 5e-5,
    /// batch 32, full resolution, 5 folds over the 30 acquisitions of 20 s or more), one line each.
    pub fn deviations(&self) -> Vec<String> {
        let mut d = Vec::new();
        if self.epochs_box != 300 || self.epochs_presence != 40 {
            d.push(format!(
                "{} + {} epochs instead of the paper's 300 + 40.",
                self.epochs_box, self.epochs_presence
            ));
        }
        if self.learning_rate != 5e-5 {
            d.push(format!(
                "Adam learning rate {} instead of the paper's 5e-5: a schedule this short needs a larger step.",
                self.learning_rate
            ));
        }
        match self.lr_schedule {
            LrSchedule::Constant => {}
            LrSchedule::Cosine => d.push("The learning rate falls along half a cosine to 1 % of its start over each phase (the paper keeps it constant).".into()),
            LrSchedule::CosinePerStage => d.push("The learning rate falls along half a cosine to 1 % of its start over each stage of the modality-dropout curriculum, restarting at every stage (SAUL: each half of a phase; the paper keeps it constant).".into()),
        }
        if self.warm_start {
            d.push("BlackIn, SAUL and early fusion start from the weights of the RGB-only model of the same seed and fold (the extra input channels at zero), not from random ones, so they train for its epochs and their own; the paper does not say how its models were initialised.".into());
            if let Some(lr) = self.warm_start_learning_rate {
                d.push(format!(
                    "The warm-started models train at Adam learning rate {lr}, the others at {}.",
                    self.learning_rate
                ));
            }
        }
        if self.selection == Selection::AllAndRgbFault && self.validation > 0 {
            d.push("The kept epoch of each phase is the one with the best mean of its validation score with every sensor and with the RGB camera failed (for the models that read RGB and another sensor; the others: with every sensor).".into());
        }
        if self.lr_warmup > 0.0 {
            d.push(format!(
                "The learning rate rises linearly from 1 % over the first {:.0} % of each phase, and again wherever the schedule restarts (the paper has no warm-up).",
                100.0 * self.lr_warmup
            ));
        }
        if self.batch_size != 32 {
            d.push(format!(
                "Batch {} instead of the paper's 32: on a CPU a sample costs the same at batch 16 and 32 (measured), so a smaller batch gives twice the optimizer steps for the same time.",
                self.batch_size
            ));
        }
        if self.downscale != 1 {
            d.push(format!(
                "Input downscaled {}× per side ({}×{} instead of 260×346).",
                self.downscale,
                260 / self.downscale,
                346 / self.downscale
            ));
        }
        if self.folds != FoldPlan::Paper {
            d.push(format!(
                "One train/test split ({} test acquisition{}) instead of the paper's 5 folds.",
                self.quick_tests,
                if self.quick_tests == 1 { "" } else { "s" }
            ));
        }
        if self.validation > 0 {
            d.push(format!(
                "{} training acquisitions per fold held out for validation: each run keeps the epoch of each phase that scores best on them (box phase: share of person frames boxed at IoU ≥ 0.5; presence phase: peak F1). The paper names no validation set.",
                self.validation
            ));
        }
        if self.frame_stride > 1 {
            let n = self.frame_stride;
            let suffix = match (n % 10, n % 100) {
                (1, r) if r != 11 => "st",
                (2, r) if r != 12 => "nd",
                (3, r) if r != 13 => "rd",
                _ => "th",
            };
            d.push(format!(
                "Each epoch trains on every {n}{suffix} frame (the offset moves each epoch), so an epoch is {n}× shorter than a pass over every frame."
            ));
        }
        if !self.augment.is_none() {
            d.push(format!(
                "Training augmentation, the same for every channel and the box: left–right mirror with p = {}, translation up to {} % of the image, RGB gain ×{}–{}. The paper names none.",
                self.augment.hflip,
                self.augment.shift * 100.0,
                self.augment.rgb_gain[0],
                self.augment.rgb_gain[1]
            ));
            if self.augment.zoom_out > 0.0 {
                d.push(format!(
                    "Zoom-out augmentation: with p = {} every channel and the box shrink by ×{}–{} into a random place of the frame (RGB around it at its mean colour, DVS and radar at 0), to show the network far people. The paper names none.",
                    self.augment.zoom_out, self.augment.zoom_scale[0], self.augment.zoom_scale[1]
                ));
            }
        }
        d.push("Radar detections that the drone's own motion explains (static clutter, its velocity fitted on the detections) are dropped before the columns are drawn, by default (`calibration.toml` `[static_clutter]`, DESIGN.md §6); the paper draws every on-chip detection.".into());
        if self.epochs_box % 2 == 1 || self.epochs_presence % 2 == 1 {
            d.push("SAUL's two stages are halves of each phase's optimizer steps (the paper: of its epochs), so a phase of any length has both.".into());
        }
        let n = self.sim.only.as_ref().map_or(30, Vec::len);
        if n != 30 {
            d.push(format!(
                "When simulated: {n} of the 30 acquisitions of Table II, {} s each.",
                self.sim.duration_s
            ));
        }
        d.push("The data are simulated (uavsafe-sim), not the KUL-UAVSAFE recordings; figures are not comparable in size with the paper's.".into());
        d
    }

    /// What the plan will do and roughly cost on the CPU, with the dataset `data` (or the one the
    /// plan would simulate when `None`).
    pub fn estimate(&self, data: Option<&DatasetSummary>) -> Result<PlanEstimate, ExperimentError> {
        self.validate()?;
        let simulated;
        let (manifest, simulating) = match data {
            Some(d) => (&d.manifest, false),
            None => {
                simulated = self.simulated_manifest()?;
                (&simulated, true)
            }
        };
        let folds = self.make_folds(manifest)?;
        // Frames of a recording: the plan's duration when simulating, else the recording's own
        // (the paper's 20 s where it states none).
        let frames_of = |name: &String| -> f64 {
            let s = match data {
                None => self.sim.duration_s,
                Some(d) => d
                    .duration_s
                    .get(name)
                    .copied()
                    .filter(|s| *s > 0.0)
                    .unwrap_or(20.0),
            };
            s * FPS
        };
        let frames = |names: &[String]| names.iter().map(frames_of).sum::<f64>();
        let (h, w) = (
            (260 / self.downscale) as usize,
            (346 / self.downscale) as usize,
        );
        let per_run = self.models.len() * self.seeds.len();
        let (mut box_se, mut pres_se, mut val_fw, mut test_fw) = (0.0, 0.0, 0.0, 0.0);
        let epochs = (self.epochs_box + self.epochs_presence) as f64;
        let mut test_frames = 0.0;
        for f in &folds {
            let train = frames(&f.train) / self.frame_stride.max(1) as f64;
            let test = frames(&f.test);
            test_frames += test;
            box_se += per_run as f64 * train * PRESENT_SHARE * self.epochs_box as f64;
            pres_se += per_run as f64 * train * self.epochs_presence as f64;
            // Validation: one forward pass per `frame_stride`-th frame and epoch.
            val_fw +=
                per_run as f64 * frames(&f.validation) * epochs / self.frame_stride.max(1) as f64;
            test_fw +=
                per_run as f64 * test * (self.sensor_sets.len() + self.conditions.len()) as f64;
        }
        let sample_cpu_s = (h * w) as f64 / TRAIN_SAMPLE_PIXELS_PER_CPU_S;
        let mut cpu_s = BTreeMap::new();
        if simulating {
            let n = manifest.recordings.len() as f64;
            cpu_s.insert(
                "simulate".to_string(),
                (n * self.sim.duration_s + CALIBRATION_S) * SIM_CPU_S_PER_S,
            );
        }
        let simulated = self
            .conditions
            .iter()
            .filter(|c| c.recordings_key(&self.conditions) == c.key)
            .count();
        cpu_s.insert(
            "simulate_conditions".to_string(),
            simulated as f64 * test_frames / FPS * SIM_CPU_S_PER_S,
        );
        cpu_s.insert(
            "train".to_string(),
            (box_se + (pres_se + val_fw) * FORWARD_FRACTION) * sample_cpu_s,
        );
        cpu_s.insert(
            "predict".to_string(),
            test_fw * FORWARD_FRACTION * sample_cpu_s,
        );
        let total: f64 = cpu_s.values().sum();
        Ok(PlanEstimate {
            preset: self.preset.clone(),
            recordings: manifest.recordings.len(),
            folds: folds
                .iter()
                .map(|f| (f.name.clone(), f.train.len(), f.test.clone()))
                .collect(),
            runs: per_run * folds.len(),
            input: (h, w),
            epochs: (self.epochs_box, self.epochs_presence),
            sample_epochs: (box_se, pres_se),
            validation_forwards: val_fw,
            test_forwards: test_fw,
            cpu_s,
            cpu_hours: total / 3600.0,
            wall_hours_2_cores: total / 3600.0 / 1.85,
        })
    }

    /// The plan's train / validation / test splits of the recordings in `manifest`: the paper's
    /// folds or the quick split, then [`ExperimentPlan::validation`] training recordings of each
    /// moved to its validation set (`uavsafe_data::folds::Fold::with_validation`).
    pub fn make_folds(
        &self,
        manifest: &uavsafe_data::DatasetManifest,
    ) -> Result<Vec<uavsafe_data::folds::Fold>, ExperimentError> {
        let folds = match self.folds {
            FoldPlan::Paper => uavsafe_data::folds::paper_folds(manifest)?,
            FoldPlan::Quick => vec![uavsafe_data::folds::quick_split(
                manifest,
                usize::MAX,
                self.quick_tests,
            )?],
        };
        Ok(folds
            .into_iter()
            .map(|f| f.with_validation(manifest, self.validation))
            .collect())
    }

    /// The dataset manifest the simulator would write for this plan (from the acquisition table,
    /// nothing simulated).
    pub fn simulated_manifest(&self) -> Result<uavsafe_data::DatasetManifest, ExperimentError> {
        let opts = uavsafe_sim::SimOptions {
            duration_s: self.sim.duration_s,
            seed: self.sim.seed,
            ..uavsafe_sim::SimOptions::default()
        };
        let table = uavsafe_sim::table::acquisitions(self.sim.seed);
        let mut recordings = Vec::new();
        for spec in &table {
            if self
                .sim
                .only
                .as_ref()
                .is_some_and(|o| !o.contains(&spec.name))
            {
                continue;
            }
            let m = uavsafe_sim::dataset::meta_for(spec, &opts);
            recordings.push(uavsafe_data::DatasetEntry {
                name: spec.name.clone(),
                path: spec.name.clone().into(),
                set: spec.set.clone(),
                difficulty: m.difficulty,
                mode: m.mode,
            });
        }
        if let Some(only) = &self.sim.only
            && let Some(bad) = only.iter().find(|n| !table.iter().any(|a| &a.name == *n))
        {
            return Err(ExperimentError::Plan(format!(
                "acquisition {bad:?} is not in the simulator's table"
            )));
        }
        Ok(uavsafe_data::DatasetManifest { recordings })
    }

    /// A plan from a TOML file (the layout of `OUT/plan.toml`), validated; errors name the file.
    pub fn load(path: &std::path::Path) -> Result<Self, ExperimentError> {
        let text = std::fs::read_to_string(path).map_err(|e| ExperimentError::io(path, e))?;
        let plan: ExperimentPlan = toml::from_str(&text).map_err(|e| ExperimentError::Format {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        plan.validate()?;
        Ok(plan)
    }

    /// A preset by name: `tiny`, `quick`, `study` or `paper`.
    pub fn preset(name: &str) -> Result<Self, ExperimentError> {
        match name {
            "tiny" => Ok(Self::tiny()),
            "quick" => Ok(Self::quick()),
            "study" => Ok(Self::study()),
            "paper" => Ok(Self::paper()),
            other => Err(ExperimentError::Plan(format!(
                "unknown preset {other:?}: expected tiny, quick, study or paper"
            ))),
        }
    }

    /// The augmentation of the CPU presets: a left–right mirror, a translation of up to 6 % of
    /// the image and an RGB gain of ×0.7–1.3, all applied to every channel and the box alike.
    pub fn cpu_augment() -> Augment {
        Augment {
            hflip: 0.5,
            shift: 0.06,
            rgb_gain: [0.7, 1.3],
            ..Augment::NONE
        }
    }

    /// The smallest end-to-end run (CI): a few seconds of a few acquisitions, one epoch per phase.
    pub fn tiny() -> Self {
        ExperimentPlan {
            preset: "tiny".into(),
            sim: SimPlan {
                only: Some(
                    ["h-wall-1", "f-wall-1", "f-wall-2", "f-aisles-1"]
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
            quick_tests: 1,
            validation: 1,
            frame_stride: 1,
            augment: Self::cpu_augment(),
            lr_schedule: LrSchedule::Cosine,
            lr_warmup: 0.05,
            warm_start: true,
            warm_start_learning_rate: None,
            selection: Selection::AllSensors,
            models: ModelKind::ALL.to_vec(),
            sensor_sets: SensorSet::EVERY.to_vec(),
            conditions: TestCondition::standard(),
        }
    }

    /// The README's main job: ≤ 30 minutes on 2 cores with the default (flex) backend, from a
    /// fresh machine. Every choice below was made on the validation acquisitions (held out of
    /// training), never on the test ones:
    /// - Data: all 30 acquisitions of Table II, 8 s each. Consecutive 30 FPS frames are
    ///   near-duplicates, so a new scene teaches more than another second of the same one; 8 s
    ///   rather than 4 because every acquisition holds an out-of-view episode, and in 4 s the
    ///   walk out of view and back (a person cut by the image edge) is half of what is seen. Three
    ///   challenging fly acquisitions are the test set (one per test background, so a claim's
    ///   interval rests on three acquisitions, not one), three more are validation.
    /// - 24 box + 6 presence epochs over every 4th frame (another quarter the next epoch), with
    ///   augmentation that keeps the channels aligned ([`ExperimentPlan::cpu_augment`]). The
    ///   models trained with modality dropout learn slowest: on the validation acquisitions
    ///   (seed 0) SAUL boxed 0.31 of the person frames at IoU ≥ 0.5 after 12 + 2 epochs and 0.40
    ///   after 24 + 6, its validation peak F1 rising from 0.36 to 0.47 (BlackIn 0.29 to 0.49),
    ///   while RGB-only was at 0.55 and 0.64 already after 12 + 2; at 48 + 8 SAUL's best
    ///   validation peak F1 rose further (seeds 0 and 1: 0.40 and 0.51 at 16 + 4, 0.48 and 0.52).
    ///   So the preset trains about as long as the 30-minute budget held with two seeds, with
    ///   minutes to spare for a slower machine: 24 + 6 on flex's Fire and pool operations.
    /// - One half cosine over each phase ([`LrSchedule::Cosine`]). Restarting it at SAUL's second
    ///   stage ([`LrSchedule::CosinePerStage`]) helped models trained from random weights (seed 0,
    ///   18 + 4 epochs: validation peak F1 0.39 against 0.35), but a warm-started SAUL lost at the
    ///   restart what its first stage had learnt: its validation boxed share fell from 0.60 and
    ///   0.56 to 0.31 and 0.23 in the epoch after it, and with the RGB camera failed it never came
    ///   back (0.45 and 0.48 at the end of the first stage, 0.34 and 0.38 at the end). With one
    ///   cosine its validation peak F1 was 0.76 and 0.75 with all sensors (restarting: 0.72 and
    ///   0.72) and 0.46 and 0.57 with the camera failed (0.57 and 0.40).
    /// - Each phase keeps the epoch with the best mean of its validation score with all sensors
    ///   and with the RGB camera failed ([`Selection::AllAndRgbFault`]): a fail-safe detector is
    ///   judged on both.
    /// - Batch 16 instead of the paper's 32: on a CPU a sample costs the same at batch 16 and 32,
    ///   so the smaller batch gives twice the Adam steps for the same time (batch 8 was no better
    ///   on validation).
    /// - Adam lr 1e-3 (2e-3 trained worse on validation), input downscale 4
    ///   (6×65×86: 16× fewer pixels than the paper's 6×260×346).
    /// - The warm-started models at lr 3e-4 (`warm_start_learning_rate`): at 1e-3 SAUL, which
    ///   starts with the RGB channels zeroed on 70 % of its samples, lost a whole squeeze layer
    ///   (fire5's 32 channels zero on every validation frame from its second epoch on) with seed
    ///   0, so that nothing past it depended on the input and it ignored the camera. At 3e-4,
    ///   the mean over the two seeds of the kept validation score (all sensors and RGB fault):
    ///   SAUL 0.497 → 0.589, BlackIn 0.595 → 0.587, early fusion 0.619 → 0.603; over the three
    ///   0.570 → 0.593.
    /// - 3 seeds, 5 models, 7 sensor combinations and the 3 test conditions of
    ///   [`TestCondition::standard`]. Three because the bootstrap draws the seeds with
    ///   replacement, and two give it only three distinct draws (DESIGN.md §8). The third
    ///   seed adds half the training and prediction again: the whole job took 17 min 16 s on a
    ///   2-core Zen 5 with AVX-512; with two seeds it had taken 16 min 39 s on the 2-core AVX2
    ///   EPYC, where three should take about 24.
    pub fn quick() -> Self {
        ExperimentPlan {
            preset: "quick".into(),
            sim: SimPlan {
                only: None,
                duration_s: 8.0,
                seed: 1,
            },
            downscale: 4,
            epochs_box: 24,
            epochs_presence: 6,
            batch_size: 16,
            learning_rate: 1e-3,
            seeds: vec![0, 1, 2],
            folds: FoldPlan::Quick,
            quick_tests: 3,
            validation: 3,
            frame_stride: 4,
            augment: Self::cpu_augment(),
            lr_schedule: LrSchedule::Cosine,
            lr_warmup: 0.05,
            warm_start: true,
            warm_start_learning_rate: Some(3e-4),
            selection: Selection::AllAndRgbFault,
            models: ModelKind::ALL.to_vec(),
            sensor_sets: SensorSet::EVERY.to_vec(),
            conditions: TestCondition::standard(),
        }
    }

    /// The paper's comparisons with the power to test them, overnight on 2 CPU cores: the whole
    /// table at 10 s per acquisition, the paper's 5 folds (each tests on one challenging fly
    /// acquisition and validates on three others), 3 seeds, the five models: 75 runs, each with
    /// the quick preset's recipe over more data (every 3rd frame of 26 acquisitions × 10 s
    /// instead of every 4th of 24 × 8 s, 24 + 6 epochs, the warm-started models at lr 3e-4:
    /// chosen on the quick preset's validation split, not on this one's). `--dry-run` prints its
    /// cost.
    pub fn study() -> Self {
        ExperimentPlan {
            preset: "study".into(),
            sim: SimPlan {
                only: None,
                duration_s: 10.0,
                seed: 1,
            },
            downscale: 4,
            epochs_box: 24,
            epochs_presence: 6,
            batch_size: 16,
            learning_rate: 1e-3,
            seeds: vec![0, 1, 2],
            folds: FoldPlan::Paper,
            quick_tests: 1,
            validation: 3,
            frame_stride: 3,
            augment: Self::cpu_augment(),
            lr_schedule: LrSchedule::Cosine,
            lr_warmup: 0.05,
            warm_start: true,
            warm_start_learning_rate: Some(3e-4),
            selection: Selection::AllAndRgbFault,
            models: ModelKind::ALL.to_vec(),
            sensor_sets: SensorSet::EVERY.to_vec(),
            conditions: TestCondition::standard(),
        }
    }

    /// The paper's protocol: the whole table, full resolution, 300 + 40 epochs, 5 folds, 3 seeds;
    /// no validation split, stride or augmentation (the paper names none).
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
            quick_tests: 1,
            validation: 0,
            frame_stride: 1,
            augment: Augment::NONE,
            lr_schedule: LrSchedule::Constant,
            lr_warmup: 0.0,
            warm_start: false,
            warm_start_learning_rate: None,
            selection: Selection::AllSensors,
            models: ModelKind::ALL.to_vec(),
            sensor_sets: SensorSet::EVERY.to_vec(),
            conditions: TestCondition::standard(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_validate_and_their_conditions_parse() {
        for name in ["tiny", "quick", "study", "paper"] {
            let p = ExperimentPlan::preset(name).unwrap();
            p.validate().unwrap();
            let keys: Vec<&str> = p.conditions.iter().map(|c| c.key.as_str()).collect();
            assert_eq!(
                keys,
                [
                    "rgb_frozen",
                    "low_light",
                    "lens_dirt",
                    "rgb_frozen_monitored"
                ]
            );
        }
        let c = TestCondition::standard();
        assert!(matches!(
            c[0].parse().unwrap(),
            uavsafe_sim::Condition::FrozenFrame { span } if span.from_s == 1.0 && span.to_s.is_none()
        ));
        assert!(
            c[1].describe().contains("10× darker"),
            "{}",
            c[1].describe()
        );
        assert!(c[2].describe().contains("30 %"), "{}", c[2].describe());
        // The monitored frozen frame reads the recordings of the plain one.
        assert!(c[3].health_monitor && !c[0].health_monitor);
        assert_eq!(c[3].recordings_key(&c), "rgb_frozen");
        assert_eq!(c[1].recordings_key(&c), "low_light");
        assert!(c[3].describe().contains("health monitor"));
        assert!(ExperimentPlan::preset("huge").is_err());
    }

    #[test]
    fn a_condition_key_may_not_shadow_a_sensor_set_or_repeat() {
        let mut p = ExperimentPlan::tiny();
        p.conditions.push(TestCondition {
            key: "rgb_fault".into(),
            condition: "blackout".into(),
            health_monitor: false,
        });
        assert!(p.validate().unwrap_err().to_string().contains("rgb_fault"));
        let mut p = ExperimentPlan::tiny();
        p.conditions[1].condition = "fog".into();
        assert!(p.validate().unwrap_err().to_string().contains("fog"));
    }

    #[test]
    fn paper_preset_estimate_is_the_papers_protocol() {
        let p = ExperimentPlan::paper();
        // Validation, and the static-clutter filter of the radar channel.
        assert_eq!(p.deviations().len(), 2, "{:?}", p.deviations());
        assert!(p.deviations().iter().any(|d| d.contains("static clutter")));
        let e = p.estimate(None).unwrap();
        assert_eq!(e.recordings, 30);
        assert_eq!(e.folds.len(), 5);
        assert!(
            e.folds
                .iter()
                .all(|(_, train, test)| *train == 29 && test.len() == 1)
        );
        assert_eq!(e.runs, 75);
        assert_eq!(e.input, (260, 346));
        // 75 runs × 29 recordings × 600 frames × 300 epochs, of which the frames with a person.
        let expected = 75.0 * 29.0 * 600.0 * PRESENT_SHARE * 300.0;
        assert!((e.sample_epochs.0 / expected - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_plan_file_loads_as_written_and_a_bad_one_names_its_file() {
        let dir = std::env::temp_dir().join(format!("uavsafe-plan-load-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut plan = ExperimentPlan::quick();
        plan.epochs_presence = 7;
        plan.models = vec![ModelKind::Saul, ModelKind::RgbOnly];
        let good = dir.join("plan.toml");
        std::fs::write(&good, toml::to_string_pretty(&plan).unwrap()).unwrap();
        assert_eq!(ExperimentPlan::load(&good).unwrap(), plan);

        let bad = dir.join("bad.toml");
        std::fs::write(&bad, "preset = \"quick\"\nepochs_box = \"twelve\"\n").unwrap();
        let e = ExperimentPlan::load(&bad).unwrap_err().to_string();
        assert!(e.contains("bad.toml"), "{e}");
        plan.models.clear();
        std::fs::write(&bad, toml::to_string_pretty(&plan).unwrap()).unwrap();
        let e = ExperimentPlan::load(&bad).unwrap_err().to_string();
        assert!(e.contains("one model"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn quick_preset_estimate_fits_its_budget_and_lists_its_deviations() {
        let p = ExperimentPlan::quick();
        let e = p.estimate(None).unwrap();
        let f = &e.folds[0];
        assert_eq!(
            f.2,
            ["f-aisles-1", "f-aisles-gate-1", "f-aisles-wall-1"].map(String::from)
        );
        // 30 acquisitions: 3 test, 3 validation, 24 training.
        assert_eq!(f.1, 24);
        assert_eq!(e.runs, 15);
        // The README promises 30 minutes on 2 cores; the plan aims at 28 by its own cost model.
        assert!(e.wall_hours_2_cores * 60.0 <= 28.0, "{}", e.to_text());
        let d = p.deviations().join("\n");
        assert!(
            d.contains("learning rate 0.001") && d.contains("Batch 16") && d.contains("validation"),
            "{d}"
        );
        assert!(
            d.contains("start from the weights of the RGB-only model"),
            "{d}"
        );
        assert!(d.contains("rises linearly"), "{d}");
    }

    #[test]
    fn a_given_dataset_is_costed_at_its_recordings_own_durations() {
        let p = ExperimentPlan::quick();
        let simulated = p.estimate(None).unwrap();
        let manifest = p.simulated_manifest().unwrap();
        let at = |s: f64| DatasetSummary {
            duration_s: manifest
                .recordings
                .iter()
                .map(|r| (r.name.clone(), s))
                .collect(),
            manifest: manifest.clone(),
        };
        // The plan's own duration: the same training, validation and test work, nothing to simulate.
        let same = p.estimate(Some(&at(p.sim.duration_s))).unwrap();
        assert_eq!(same.cpu_s["train"], simulated.cpu_s["train"]);
        assert_eq!(same.test_forwards, simulated.test_forwards);
        assert!(!same.cpu_s.contains_key("simulate"));
        // Recordings twice as long: every count of frames doubles.
        let double = p.estimate(Some(&at(2.0 * p.sim.duration_s))).unwrap();
        assert!((double.cpu_s["train"] / same.cpu_s["train"] - 2.0).abs() < 1e-9);
        assert!((double.test_forwards / same.test_forwards - 2.0).abs() < 1e-9);
        assert!(
            (double.cpu_s["simulate_conditions"] / same.cpu_s["simulate_conditions"] - 2.0).abs()
                < 1e-9
        );
    }

    #[test]
    fn a_machine_half_as_fast_as_the_cost_models_doubles_the_estimate() {
        let e = ExperimentPlan::quick().estimate(None).unwrap();
        let same = e.on_machine(REFERENCE_BENCH_SAMPLES_PER_S);
        assert_eq!(same.factor, 1.0);
        assert_eq!(same.wall_hours_2_cores, e.wall_hours_2_cores);
        let slow = e.on_machine(REFERENCE_BENCH_SAMPLES_PER_S / 2.0);
        assert!((slow.cpu_hours / e.cpu_hours - 2.0).abs() < 1e-12);
        assert!((slow.wall_hours_2_cores / e.wall_hours_2_cores - 2.0).abs() < 1e-12);
        assert!(
            slow.to_text().contains(&format!(
                "{:.0} samples/s",
                REFERENCE_BENCH_SAMPLES_PER_S / 2.0
            )),
            "{}",
            slow.to_text()
        );
        assert!(e.on_machine(0.0).factor.is_infinite());
    }

    #[test]
    fn a_warm_start_without_its_rgb_only_source_is_refused() {
        let mut p = ExperimentPlan::quick();
        p.models.retain(|m| *m != ModelKind::RgbOnly);
        let err = p.validate().unwrap_err().to_string();
        assert!(err.contains("rgb_only"), "{err}");
        p.warm_start = false;
        p.validate().unwrap();
        p.lr_warmup = 1.5;
        assert!(p.validate().unwrap_err().to_string().contains("lr_warmup"));
    }

    #[test]
    fn a_warm_start_learning_rate_must_be_positive_and_is_listed_as_a_deviation() {
        let mut p = ExperimentPlan::quick();
        for bad in [0.0, -1e-4, f64::NAN, f64::INFINITY] {
            p.warm_start_learning_rate = Some(bad);
            let err = p.validate().unwrap_err().to_string();
            assert!(err.contains("warm_start_learning_rate"), "{err}");
        }
        p.warm_start_learning_rate = Some(2e-4);
        p.validate().unwrap();
        assert!(p.deviations().iter().any(|d| d.contains("0.0002")));
        assert_eq!(p.learning_rate_for(true), 2e-4);
        assert_eq!(p.learning_rate_for(false), p.learning_rate);
        // Unset, it leaves a plan file as it was and every run at `learning_rate`.
        p.warm_start_learning_rate = None;
        assert_eq!(p.learning_rate_for(true), p.learning_rate);
        let text = toml::to_string(&p).unwrap();
        assert!(!text.contains("warm_start_learning_rate"), "{text}");
        let back: ExperimentPlan = toml::from_str(&text).unwrap();
        assert_eq!(back, p);
    }

    #[test]
    fn study_preset_runs_the_papers_folds_overnight() {
        let p = ExperimentPlan::study();
        let e = p.estimate(None).unwrap();
        assert_eq!(e.folds.len(), 5);
        assert_eq!(e.runs, 75);
        assert!(p.seeds.len() >= 3);
        assert!(
            e.folds
                .iter()
                .all(|(_, train, test)| *train == 26 && test.len() == 1),
            "{:?}",
            e.folds
        );
        assert!(e.wall_hours_2_cores <= 8.0, "{}", e.to_text());
    }
}
