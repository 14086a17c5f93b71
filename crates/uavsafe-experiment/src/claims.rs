//! The paper's five comparisons (DESIGN.md §8) as claims judged by the paired block bootstrap of
//! `uavsafe_eval::bootstrap`, the 95 % interval of every (model, sensor set) peak F1, and the PR
//! figures of the report. uavsafe-eval resamples whatever it is given; what is compared with what
//! is this experiment's vocabulary ([`ModelKind`], [`SensorSet`]) and lives here.

use std::collections::{BTreeMap, HashMap};

use uavsafe_data::folds::Fold;
use uavsafe_eval::report::PrFigure;
use uavsafe_eval::{Arm, BootstrapConfig, Claim, Prediction, Replicates, Results, Truth};

use crate::error::ExperimentError;
use crate::names::model_name;
use crate::plan::{ExperimentPlan, ModelKind, TestCondition};
use crate::runner::predict::RunPredictions;
use crate::sensor_set::SensorSet;

/// One side of a comparison: the (model, sensor set) arms whose peak F1 are averaged.
pub type Side = Vec<(ModelKind, SensorSet)>;

/// The model that stands for cross-fusion in the architecture comparisons: cross-fusion trained
/// with SAUL, the paper's proposal.
pub const FUSION: ModelKind = ModelKind::Saul;

/// A published comparison: side A beats side B by `paper_pct` % in peak F1.
#[derive(Debug, Clone, PartialEq)]
pub struct ClaimSpec {
    /// Key in results.json.
    pub name: &'static str,
    /// What is compared, in words.
    pub what: String,
    /// The paper's relative gain of A over B, percent.
    pub paper_pct: f64,
    /// Side A.
    pub a: Side,
    /// Side B.
    pub b: Side,
}

/// The paper's five comparisons over the experiment's sensor combinations `sets` (§V):
/// SAUL vs BlackIn on average over the combinations (+15 %) and under RGB fault (+17 %), and
/// cross-fusion vs early fusion (+21 %), vs the RGB-only CNN (+21 %) and vs the DVS-only CNN
/// (+37 %), all sensors on.
pub fn paper_claims(sets: &[SensorSet]) -> Vec<ClaimSpec> {
    use ModelKind::{Blackin, DvsOnly, EarlyFusion, RgbOnly, Saul};
    let at = |m: ModelKind, sets: &[SensorSet]| -> Side { sets.iter().map(|&s| (m, s)).collect() };
    let pair = |name, a: ModelKind, b: ModelKind, set: SensorSet, paper_pct| ClaimSpec {
        name,
        what: format!(
            "{} vs {}, {}",
            model_name(a),
            model_name(b),
            set.display_name()
        ),
        paper_pct,
        a: vec![(a, set)],
        b: vec![(b, set)],
    };
    vec![
        ClaimSpec {
            name: "saul_vs_blackin_all",
            what: format!(
                "SAUL vs BlackIn, mean over {} sensor combinations",
                sets.len()
            ),
            paper_pct: 15.0,
            a: at(Saul, sets),
            b: at(Blackin, sets),
        },
        pair(
            "saul_vs_blackin_rgb_fault",
            Saul,
            Blackin,
            SensorSet::RgbFault,
            17.0,
        ),
        pair(
            "cross_vs_early_fusion",
            FUSION,
            EarlyFusion,
            SensorSet::All,
            21.0,
        ),
        pair("fusion_vs_rgb_only", FUSION, RgbOnly, SensorSet::All, 21.0),
        pair("fusion_vs_dvs_only", FUSION, DvsOnly, SensorSet::All, 37.0),
    ]
}

/// The report's PR figures: the curricula (BlackIn, SAUL) and the architectures (cross-fusion,
/// early fusion, single modalities), each one panel per sensor set and condition, so that no
/// panel holds more than four curves.
pub fn figures() -> Vec<PrFigure> {
    let keys = |m: &[ModelKind]| m.iter().map(|m| m.key().to_owned()).collect();
    vec![
        PrFigure {
            stem: "pr_curriculum".into(),
            title: "SAUL vs BlackIn per sensor set and fault".into(),
            models: keys(&[ModelKind::Blackin, ModelKind::Saul]),
            sensors: Vec::new(),
        },
        PrFigure {
            stem: "pr_architecture".into(),
            title: "Cross-fusion (SAUL) vs early fusion and single modalities".into(),
            models: keys(&[
                FUSION,
                ModelKind::EarlyFusion,
                ModelKind::RgbOnly,
                ModelKind::DvsOnly,
            ]),
            sensors: Vec::new(),
        },
    ]
}

/// Test predictions of every (model, seed): one per fold, in fold order.
pub(crate) type RunTable = BTreeMap<(ModelKind, u64), Vec<RunPredictions>>;

/// One frame set's arms, with owned predictions (folds concatenated) per arm and seed.
struct FrameSet {
    truths: Vec<Truth>,
    recordings: Vec<usize>,
    /// Arm key → predictions per seed.
    arms: Vec<(String, Vec<Vec<Prediction>>)>,
}

impl FrameSet {
    fn bootstrap(
        &self,
        context: &str,
        config: &BootstrapConfig,
    ) -> Result<Replicates, ExperimentError> {
        let arms: Vec<Arm<'_>> = self
            .arms
            .iter()
            .map(|(name, seeds)| Arm {
                name: name.clone(),
                seeds: seeds.iter().map(Vec::as_slice).collect(),
            })
            .collect();
        Ok(uavsafe_eval::bootstrap(
            context,
            &self.truths,
            &self.recordings,
            &arms,
            config,
        )?)
    }
}

fn label(model: ModelKind, seed: u64, fold: &Fold) -> String {
    crate::runner::layout::Layout::run_label(model, seed, &fold.name)
}

fn stale(what: &str, this: String, first: String) -> ExperimentError {
    ExperimentError::Plan(format!(
        "the {what} of {this} differ from those of {first}; remove {this}/predictions.json to redo it"
    ))
}

/// Fills `results.peak_f1_ci95`, `results.claims` and `results.bootstrap` from the predictions of
/// every run, with one bootstrap of the clean test frames (all sensor combinations, so that every
/// claim is paired) and one per test condition (its own re-simulated frames). Returns a note for
/// each claim this experiment cannot measure (a model or sensor set it does not have).
pub(crate) fn add_statistics(
    results: &mut Results,
    plan: &ExperimentPlan,
    folds: &[Fold],
    runs: &RunTable,
    conditions: &[TestCondition],
    config: &BootstrapConfig,
) -> Result<Vec<String>, ExperimentError> {
    let Some((&(m0, s0), first)) = runs.iter().next() else {
        return Ok(Vec::new());
    };
    // Clean test frames; a block never crosses a recording (nor a fold).
    let mut ids: HashMap<(usize, &str), usize> = HashMap::new();
    let mut clean = FrameSet {
        truths: Vec::new(),
        recordings: Vec::new(),
        arms: Vec::new(),
    };
    for (f, p) in first.iter().enumerate() {
        clean.truths.extend_from_slice(&p.truths);
        for (rec, _) in &p.frames {
            let next = ids.len();
            clean
                .recordings
                .push(*ids.entry((f, rec.as_str())).or_insert(next));
        }
    }
    for (&(model, seed), preds) in runs {
        for ((p, p0), fold) in preds.iter().zip(first).zip(folds) {
            if p.truths != p0.truths {
                return Err(stale(
                    "test labels",
                    label(model, seed, fold),
                    label(m0, s0, fold),
                ));
            }
        }
    }
    // Every seed of the plan, or None (the model has no arm) when one is missing.
    let seeds_of = |model: ModelKind| -> Option<Vec<(u64, &Vec<RunPredictions>)>> {
        plan.seeds
            .iter()
            .map(|&s| runs.get(&(model, s)).map(|p| (s, p)))
            .collect()
    };
    let mut arm_index = BTreeMap::new();
    for &model in &plan.models {
        let Some(seed_runs) = seeds_of(model) else {
            continue;
        };
        for &set in &plan.sensor_sets {
            let mut seeds = Vec::new();
            for &(seed, preds) in &seed_runs {
                let mut all = Vec::with_capacity(clean.truths.len());
                for (p, fold) in preds.iter().zip(folds) {
                    let Some(s) = p.sensors.get(set.key()) else {
                        return Err(ExperimentError::Plan(format!(
                            "the predictions of {} have no sensor set {:?}; remove that run's predictions.json to redo them",
                            label(model, seed, fold),
                            set.key()
                        )));
                    };
                    all.extend_from_slice(s);
                }
                seeds.push(all);
            }
            arm_index.insert((model, set), clean.arms.len());
            clean
                .arms
                .push((format!("{}/{}", model.key(), set.key()), seeds));
        }
    }
    let rep = clean.bootstrap("test frames", config)?;
    for (&(model, set), &i) in &arm_index {
        if let Some(ci) = rep.interval(i) {
            results
                .peak_f1_ci95
                .entry(model.key().to_owned())
                .or_default()
                .insert(set.key().to_owned(), ci);
        }
    }
    let mut notes = Vec::new();
    for spec in paper_claims(&plan.sensor_sets) {
        let side = |s: &Side| -> Option<Vec<usize>> {
            s.iter().map(|k| arm_index.get(k).copied()).collect()
        };
        match (side(&spec.a), side(&spec.b)) {
            (Some(a), Some(b)) if !a.is_empty() && !b.is_empty() => {
                let c = rep.contrast(spec.name, &a, &b)?;
                results.claims.push(Claim::new(
                    spec.name,
                    &spec.what,
                    spec.paper_pct,
                    &c,
                    &rep.sample,
                ));
            }
            _ => notes.push(format!(
                "Claim {} ({}) was not measured: this experiment lacks a model or sensor set it compares.",
                spec.name, spec.what
            )),
        }
    }
    // Each condition: its own frames (re-simulated), one arm per model, its own RNG stream.
    for (k, c) in conditions.iter().enumerate() {
        let mut set = FrameSet {
            truths: Vec::new(),
            recordings: Vec::new(),
            arms: Vec::new(),
        };
        let mut ids: HashMap<(usize, &str), usize> = HashMap::new();
        for (f, (p, fold)) in first.iter().zip(folds).enumerate() {
            let Some(cp) = p.conditions.get(&c.key) else {
                return Err(ExperimentError::Plan(format!(
                    "the predictions of {} have no test condition {:?}; remove that run's predictions.json to redo them",
                    label(m0, s0, fold),
                    c.key
                )));
            };
            set.truths.extend_from_slice(&cp.truths);
            // The condition's frames are the clean test frames simulated again; where their
            // number differs, blocks are only kept within the fold.
            let same = cp.truths.len() == p.frames.len();
            for i in 0..cp.truths.len() {
                let rec = if same { p.frames[i].0.as_str() } else { "" };
                let next = ids.len();
                set.recordings.push(*ids.entry((f, rec)).or_insert(next));
            }
        }
        let mut models = Vec::new();
        for &model in &plan.models {
            let Some(seed_runs) = seeds_of(model) else {
                continue;
            };
            let mut seeds = Vec::new();
            for &(seed, preds) in &seed_runs {
                let mut all = Vec::with_capacity(set.truths.len());
                for ((p, p0), fold) in preds.iter().zip(first).zip(folds) {
                    match (p.conditions.get(&c.key), p0.conditions.get(&c.key)) {
                        (Some(cp), Some(cp0)) if cp.truths == cp0.truths => {
                            all.extend_from_slice(&cp.predictions)
                        }
                        _ => {
                            return Err(stale(
                                &format!("{:?} test labels", c.key),
                                label(model, seed, fold),
                                label(m0, s0, fold),
                            ));
                        }
                    }
                }
                seeds.push(all);
            }
            models.push(model);
            set.arms.push((format!("{}/{}", model.key(), c.key), seeds));
        }
        let cfg = BootstrapConfig {
            rng_seed: config.rng_seed.wrapping_add(1 + k as u64),
            ..*config
        };
        let rep = set.bootstrap(&c.key, &cfg)?;
        for (i, model) in models.iter().enumerate() {
            if let Some(ci) = rep.interval(i) {
                results
                    .peak_f1_ci95
                    .entry(model.key().to_owned())
                    .or_default()
                    .insert(c.key.clone(), ci);
            }
        }
    }
    results.bootstrap = Some(*config);
    Ok(notes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runner::predict::ConditionPredictions;

    const BOX: [f32; 4] = [0.2, 0.2, 0.6, 0.8];
    const OFF: [f32; 4] = [0.4, 0.2, 0.8, 0.8];

    /// Predictions right on the first `right` of `n` present frames (score 0.9 everywhere): peak
    /// F1 = right / n (2·TP / (2·TP + FP + FN) with FP = FN = n − right).
    fn preds(right: usize, n: usize) -> Vec<Prediction> {
        (0..n)
            .map(|i| Prediction {
                score: 0.9,
                bbox: if i < right { BOX } else { OFF },
            })
            .collect()
    }

    fn run(n: usize, sets: &[(SensorSet, usize)]) -> RunPredictions {
        RunPredictions {
            truths: vec![
                Truth {
                    present: true,
                    bbox: BOX
                };
                n
            ],
            frames: (0..n).map(|i| ("rec".to_owned(), i as u32)).collect(),
            sensors: sets
                .iter()
                .map(|&(s, right)| (s.key().to_owned(), preds(right, n)))
                .collect(),
            conditions: BTreeMap::from([(
                "low_light".to_owned(),
                ConditionPredictions {
                    truths: vec![
                        Truth {
                            present: true,
                            bbox: BOX
                        };
                        n
                    ],
                    predictions: preds(n / 2, n),
                    zeroed: None,
                },
            )]),
        }
    }

    fn plan(models: &[ModelKind], sets: &[SensorSet]) -> ExperimentPlan {
        ExperimentPlan {
            models: models.to_vec(),
            sensor_sets: sets.to_vec(),
            seeds: vec![0],
            conditions: vec![TestCondition {
                key: "low_light".into(),
                condition: "low-light:0.1".into(),
                health_monitor: false,
            }],
            ..ExperimentPlan::tiny()
        }
    }

    fn fold() -> Fold {
        Fold {
            name: "quick".into(),
            train: vec![],
            validation: vec![],
            test: vec!["rec".into()],
        }
    }

    /// On one combination BlackIn is near 0, so a mean of per-combination ratios would be
    /// dominated by it; the claim is (mean SAUL − mean BlackIn) / mean BlackIn.
    #[test]
    fn the_average_gain_is_a_ratio_of_means_not_a_mean_of_ratios() {
        use SensorSet::{All, RgbFault};
        let n = 300;
        let runs: RunTable = BTreeMap::from([
            (
                (ModelKind::Saul, 0),
                vec![run(n, &[(All, 180), (RgbFault, 60)])],
            ),
            (
                (ModelKind::Blackin, 0),
                vec![run(n, &[(All, 150), (RgbFault, 3)])],
            ),
        ]);
        let p = plan(&[ModelKind::Blackin, ModelKind::Saul], &[All, RgbFault]);
        let mut r = Results::from_runs(0.0, Vec::new()).unwrap();
        let cfg = BootstrapConfig {
            resamples: 200,
            ..BootstrapConfig::default()
        };
        let notes = add_statistics(&mut r, &p, &[fold()], &runs, &p.conditions, &cfg).unwrap();
        // Peak F1: SAUL 0.6 and 0.2, BlackIn 0.5 and 0.01.
        let avg = r
            .claims
            .iter()
            .find(|c| c.name == "saul_vs_blackin_all")
            .unwrap();
        let (sa, sb) = ((0.6 + 0.2) / 2.0, (0.5 + 0.01) / 2.0);
        assert!((avg.a_peak_f1 - sa).abs() < 1e-12 && (avg.b_peak_f1 - sb).abs() < 1e-12);
        assert!((avg.ours - (sa - sb)).abs() < 1e-12);
        let rel = avg.ours_rel_pct.unwrap();
        assert!((rel - 100.0 * (sa - sb) / sb).abs() < 1e-9, "{rel}");
        // The mean of ratios would be (20 % + 1900 %) / 2 = 960 %.
        assert!(rel < 60.0);
        assert_eq!((avg.seeds, avg.test_frames, avg.blocks), (1, n, 10));
        let fault = r
            .claims
            .iter()
            .find(|c| c.name == "saul_vs_blackin_rgb_fault")
            .unwrap();
        assert!((fault.ours - 0.19).abs() < 1e-12);
        assert!((fault.ours_rel_pct.unwrap() - 1900.0).abs() < 1e-9);
        // The architecture claims need models this experiment lacks.
        assert_eq!(notes.len(), 3, "{notes:?}");
        assert!(notes[0].contains("cross_vs_early_fusion"));
        // Every cell has an interval around its point estimate, conditions too.
        let [lo, hi] = r.peak_f1_ci95["saul"]["all"];
        assert!(lo < 0.6 && 0.6 < hi);
        let [lo, hi] = r.peak_f1_ci95["blackin"]["low_light"];
        assert!(lo < 0.5 && 0.5 < hi, "{lo} {hi}");
        assert_eq!(r.bootstrap, Some(cfg));
    }

    #[test]
    fn labels_that_differ_between_runs_are_an_error() {
        use SensorSet::All;
        let mut other = run(60, &[(All, 30)]);
        other.truths[3].present = false;
        let runs: RunTable = BTreeMap::from([
            ((ModelKind::Blackin, 0), vec![run(60, &[(All, 30)])]),
            ((ModelKind::Saul, 0), vec![other]),
        ]);
        let p = plan(&[ModelKind::Blackin, ModelKind::Saul], &[All]);
        let mut r = Results::from_runs(0.0, Vec::new()).unwrap();
        let e = add_statistics(
            &mut r,
            &p,
            &[fold()],
            &runs,
            &[],
            &BootstrapConfig::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("saul/seed-0/quick") && e.contains("test labels"),
            "{e}"
        );
    }

    #[test]
    fn the_five_claims_name_their_arms() {
        let c = paper_claims(&SensorSet::EVERY);
        let names: Vec<&str> = c.iter().map(|c| c.name).collect();
        assert_eq!(
            names,
            [
                "saul_vs_blackin_all",
                "saul_vs_blackin_rgb_fault",
                "cross_vs_early_fusion",
                "fusion_vs_rgb_only",
                "fusion_vs_dvs_only"
            ]
        );
        assert_eq!(c[0].a.len(), 7);
        assert!(c[0].a.iter().all(|&(m, _)| m == ModelKind::Saul));
        assert_eq!(c[1].b, vec![(ModelKind::Blackin, SensorSet::RgbFault)]);
        assert_eq!(c[4].b, vec![(ModelKind::DvsOnly, SensorSet::All)]);
        assert_eq!(
            c.iter().map(|c| c.paper_pct).collect::<Vec<_>>(),
            [15.0, 17.0, 21.0, 21.0, 37.0]
        );
    }
}
