//! The aggregation stage: every run's predictions read back, evaluated per (model, sensor set
//! or condition, seed) on the pooled test frames of all folds, then over seeds (mean ± sample
//! std, [`Results::from_runs`]), with the bootstrap intervals and the paper's claims
//! ([`crate::claims`]), the prior baseline and the report's notes.

use std::path::Path;

use uavsafe_data::Recording;
use uavsafe_data::calibration::Calibration;
use uavsafe_data::folds::Fold;
use uavsafe_eval::{FoldData, Results, RunResult};

use super::Context;
use super::layout::Layout;
use super::predict::{RunPredictions, read_predictions};
use crate::claims::RunTable;
use crate::error::ExperimentError;
use crate::plan::{ExperimentPlan, TestCondition};

/// Peak F1 / AP per (model, sensors, seed), pooled over folds, then mean ± std over seeds; the
/// bootstrap intervals and the paper's claims ([`crate::claims`]); the PR figures. Also the prior
/// baseline ([`prior_baseline`]) on the test labels of the predictions. The wall time is the
/// caller's to set, once the report is done.
pub(crate) fn aggregate(
    ctx: &Context,
    layout: &Layout,
    data: &Path,
    folds: &[Fold],
    conditions: &[TestCondition],
) -> Result<Results, ExperimentError> {
    let mut kept = RunTable::new();
    for &model in &ctx.plan.models {
        for &seed in &ctx.plan.seeds {
            let preds: Vec<RunPredictions> = folds
                .iter()
                .map(|f| read_predictions(&layout.predictions(model, seed, &f.name)))
                .collect::<Result<_, _>>()?;
            kept.insert((model, seed), preds);
        }
    }
    let runs = run_results(&ctx.plan, folds, conditions, &kept)?;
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
    results.notes.extend(blind_sensor_notes(&ctx.plan, &kept));
    // The test labels are those of any run (the claims checked that they agree): the first's.
    let first = ctx.plan.models.first().zip(ctx.plan.seeds.first());
    if let Some(preds) = first.and_then(|(&m, &s)| kept.get(&(m, s))) {
        let truths: Vec<Vec<uavsafe_eval::Truth>> =
            preds.iter().map(|p| p.truths.clone()).collect();
        results.prior_peak_f1 = Some(prior_baseline(data, folds, &truths)?);
    }
    Ok(results)
}

/// One [`RunResult`] per (model, sensor set, seed) and (model, condition, seed), in plan order
/// (models, then seeds, then the sensor sets followed by the conditions), each the evaluation of
/// the run's predictions on the test frames of every fold (`runs[(model, seed)][i]` is fold
/// `folds[i]`).
pub(crate) fn run_results(
    plan: &ExperimentPlan,
    folds: &[Fold],
    conditions: &[TestCondition],
    runs: &RunTable,
) -> Result<Vec<RunResult>, ExperimentError> {
    let mut out = Vec::new();
    for &model in &plan.models {
        for &seed in &plan.seeds {
            let Some(preds) = runs.get(&(model, seed)) else {
                return Err(ExperimentError::Plan(format!(
                    "no predictions of {} seed {seed}",
                    model.key()
                )));
            };
            let missing = |f: &Fold, what: &str, key: &str| {
                ExperimentError::Plan(format!(
                    "the predictions of {} have no {what} {key:?}; remove that run's predictions.json to redo them",
                    Layout::run_label(model, seed, &f.name),
                ))
            };
            for &set in &plan.sensor_sets {
                let mut data = Vec::with_capacity(folds.len());
                for (f, p) in folds.iter().zip(preds) {
                    let Some(predictions) = p.sensors.get(set.key()) else {
                        return Err(missing(f, "sensor set", set.key()));
                    };
                    data.push(FoldData {
                        name: &f.name,
                        predictions,
                        truths: &p.truths,
                    });
                }
                let eval = uavsafe_eval::evaluate_folds(&data)?;
                out.push(RunResult::new(model.key(), set.key(), seed, &eval));
            }
            for c in conditions {
                let mut data = Vec::with_capacity(folds.len());
                for (f, p) in folds.iter().zip(preds) {
                    let Some(cp) = p.conditions.get(&c.key) else {
                        return Err(missing(f, "test condition", &c.key));
                    };
                    data.push(FoldData {
                        name: &f.name,
                        predictions: &cp.predictions,
                        truths: &cp.truths,
                    });
                }
                let eval = uavsafe_eval::evaluate_folds(&data)?;
                out.push(RunResult::new(model.key(), &c.key, seed, &eval));
            }
        }
    }
    Ok(out)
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

/// Share of test frames at or above which a model whose predictions do not change when a sensor
/// it reads fails is said to ignore that sensor: a model that uses a sensor changes its score or
/// box on nearly every frame when the sensor's channels become zero.
const BLIND_SHARE: f64 = 0.95;

/// One line per (model, sensor) where the model reads the sensor's channels but its predictions
/// with that sensor alone failed are those with every sensor working on at least [`BLIND_SHARE`]
/// of the test frames, for some seed: such a model has learned to do without the sensor, and its
/// figures under that fault are its all-sensor figures. Single-sensor models are not listed for
/// the sensors they never see.
pub(crate) fn blind_sensor_notes(plan: &ExperimentPlan, runs: &RunTable) -> Vec<String> {
    const NAMES: [&str; 3] = ["RGB camera", "event camera", "radar"];
    let all = crate::sensor_set::SensorSet::All;
    let mut notes = Vec::new();
    for &model in &plan.models {
        let (first, count) = model.variant().input_channels();
        for &set in &plan.sensor_sets {
            let failed: Vec<usize> = (0..3).filter(|&m| !set.working()[m]).collect();
            let [m] = failed[..] else { continue };
            let range = &uavsafe_data::tensor::MODALITY_CHANNELS[m];
            if range.end <= first || range.start >= first + count {
                continue;
            }
            let mut per_seed = Vec::new();
            for &seed in &plan.seeds {
                let Some(preds) = runs.get(&(model, seed)) else {
                    continue;
                };
                let (mut same, mut total) = (0usize, 0usize);
                for p in preds {
                    if let (Some(a), Some(b)) = (p.sensors.get(all.key()), p.sensors.get(set.key()))
                    {
                        same += a.iter().zip(b).filter(|(a, b)| a == b).count();
                        total += a.len().min(b.len());
                    }
                }
                per_seed.push((seed, same, total));
            }
            let blind: Vec<String> = per_seed
                .iter()
                .filter(|&&(_, same, total)| total > 0 && same as f64 >= BLIND_SHARE * total as f64)
                .map(|(seed, ..)| seed.to_string())
                .collect();
            if !blind.is_empty() {
                let counts: Vec<String> = per_seed
                    .iter()
                    .map(|(seed, same, total)| format!("{same} of {total} (seed {seed})"))
                    .collect();
                notes.push(format!(
                    "{} ignores the {} with {} {}: with that sensor failed, its predictions are those with every sensor working on {} test frames, so its `{}` figures there are its all-sensor figures.",
                    model.key(),
                    NAMES[m],
                    if blind.len() == 1 { "seed" } else { "seeds" },
                    blind.join(" and "),
                    counts.join(", "),
                    set.key()
                ));
            }
        }
    }
    notes
}

/// The report's first notes: the preset's settings, how the tables aggregate, the radar
/// calibration.
pub(crate) fn notes(ctx: &Context, data: &Path, calibration: Option<&Calibration>) -> Vec<String> {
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

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use uavsafe_eval::{Prediction, Truth};

    use super::*;
    use crate::plan::ModelKind;
    use crate::runner::predict::ConditionPredictions;
    use crate::sensor_set::SensorSet;

    const BOX: [f32; 4] = [0.2, 0.2, 0.6, 0.8];
    /// Overlaps BOX at IoU 1/3, under the 0.5 of a hit.
    const OFF: [f32; 4] = [0.4, 0.2, 0.8, 0.8];

    /// `n` present frames, every one scored 0.9, the first `right` boxed right: at threshold 0.9
    /// TP = right and FP = FN = n − right (a wrong box is both), so F1 = 2·right / 2n; below
    /// every score nothing is predicted (F1 0). Peak F1 = right / n.
    fn fold_preds(right: usize, n: usize) -> (Vec<Truth>, Vec<Prediction>) {
        let truths = vec![
            Truth {
                present: true,
                bbox: BOX
            };
            n
        ];
        let preds = (0..n)
            .map(|i| Prediction {
                score: 0.9,
                bbox: if i < right { BOX } else { OFF },
            })
            .collect();
        (truths, preds)
    }

    /// A run's predictions on one fold: `right` of 10 under every sensor set, `cond` of 10 under
    /// the condition `low_light`.
    fn run(sets: &[SensorSet], right: usize, cond: usize) -> RunPredictions {
        let (truths, preds) = fold_preds(right, 10);
        let (ctruths, cpreds) = fold_preds(cond, 10);
        RunPredictions {
            frames: (0..10).map(|i| ("rec".to_owned(), i)).collect(),
            truths,
            sensors: sets
                .iter()
                .map(|s| (s.key().to_owned(), preds.clone()))
                .collect(),
            conditions: BTreeMap::from([(
                "low_light".to_owned(),
                ConditionPredictions {
                    truths: ctruths,
                    predictions: cpreds,
                    zeroed: None,
                },
            )]),
        }
    }

    fn plan(seeds: &[u64]) -> ExperimentPlan {
        ExperimentPlan {
            models: vec![ModelKind::Saul],
            sensor_sets: vec![SensorSet::All],
            seeds: seeds.to_vec(),
            ..ExperimentPlan::tiny()
        }
    }

    fn folds() -> Vec<Fold> {
        ["a", "b"]
            .map(|name| Fold {
                name: name.into(),
                train: vec![],
                validation: vec![],
                test: vec![format!("rec-{name}")],
            })
            .to_vec()
    }

    fn low_light() -> TestCondition {
        TestCondition {
            key: "low_light".into(),
            condition: "low-light:0.1".into(),
            health_monitor: false,
        }
    }

    /// Mean and sample standard deviation (divisor n − 1), from their definitions.
    fn mean_std(v: &[f64]) -> (f64, f64) {
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
        (mean, var.sqrt())
    }

    #[test]
    fn a_model_whose_predictions_do_not_change_without_a_sensor_is_said_to_ignore_it() {
        let sets = [SensorSet::All, SensorSet::RgbFault, SensorSet::NoDvs];
        let mut p = plan(&[0, 1]);
        p.models = vec![ModelKind::Saul, ModelKind::RgbOnly];
        p.sensor_sets = sets.to_vec();
        let mut runs = RunTable::new();
        for model in [ModelKind::Saul, ModelKind::RgbOnly] {
            for seed in [0, 1] {
                // Every set gives the same predictions: blind to RGB and DVS alike, except
                // SAUL seed 1 under the RGB fault, which changes 2 of 10 scores (80 %).
                let mut r = run(&sets, 5, 5);
                if model == ModelKind::Saul && seed == 1 {
                    let v = r.sensors.get_mut(SensorSet::RgbFault.key()).unwrap();
                    v[0].score = 0.1;
                    v[1].score = 0.2;
                }
                runs.insert((model, seed), vec![r]);
            }
        }
        let notes = blind_sensor_notes(&p, &runs);
        assert_eq!(notes.len(), 3, "{notes:?}");
        assert!(
            notes[0].starts_with("saul ignores the RGB camera with seed 0:")
                && notes[0].contains("10 of 10 (seed 0), 8 of 10 (seed 1)"),
            "{}",
            notes[0]
        );
        assert!(
            notes[1].starts_with("saul ignores the event camera"),
            "{}",
            notes[1]
        );
        // RGB-only reads its camera (and is listed while its predictions do not change), never
        // the event camera (never listed for it).
        assert!(
            notes[2].starts_with("rgb_only ignores the RGB camera"),
            "{}",
            notes[2]
        );
        let mut changed = runs.clone();
        for seed in [0, 1] {
            let r = &mut changed.get_mut(&(ModelKind::RgbOnly, seed)).unwrap()[0];
            for v in r.sensors.get_mut(SensorSet::RgbFault.key()).unwrap() {
                v.score = 0.0;
            }
        }
        assert_eq!(blind_sensor_notes(&p, &changed), notes[..2]);
        // Both seeds changing on most frames: nothing to say.
        for seed in [0, 1] {
            for key in [SensorSet::RgbFault.key(), SensorSet::NoDvs.key()] {
                let r = &mut changed.get_mut(&(ModelKind::Saul, seed)).unwrap()[0];
                for v in r.sensors.get_mut(key).unwrap() {
                    v.score *= 0.5;
                }
            }
        }
        assert!(blind_sensor_notes(&p, &changed).is_empty());
    }

    #[test]
    fn peak_f1_is_pooled_over_folds_then_mean_and_std_over_seeds() {
        // (right of 10 in fold a, in fold b) per seed; pooled peak F1 = (a + b) / 20.
        let per_seed = [(1, (8, 6)), (2, (10, 8)), (3, (5, 7))];
        let sets = [SensorSet::All];
        let runs: RunTable = per_seed
            .iter()
            .map(|&(seed, (a, b))| {
                (
                    (ModelKind::Saul, seed),
                    vec![run(&sets, a, 5), run(&sets, b, 5)],
                )
            })
            .collect();
        let plan = plan(&[1, 2, 3]);
        let out = run_results(&plan, &folds(), &[], &runs).unwrap();
        assert_eq!(out.len(), 3);
        for (r, &(seed, (a, b))) in out.iter().zip(&per_seed) {
            assert_eq!(
                (r.model.as_str(), r.sensors.as_str(), r.seed),
                ("saul", "all", seed)
            );
            assert!((r.pooled.peak_f1.f1 - (a + b) as f64 / 20.0).abs() < 1e-12);
            assert!((r.folds[0].peak_f1.f1 - a as f64 / 10.0).abs() < 1e-12);
            assert!((r.folds[1].peak_f1.f1 - b as f64 / 10.0).abs() < 1e-12);
        }

        let results = Results::from_runs(0.0, out).unwrap();
        let f1 = &results.peak_f1["saul"]["all"];
        let (mean, std) = mean_std(&[14.0 / 20.0, 18.0 / 20.0, 12.0 / 20.0]);
        assert_eq!(f1.n, 3);
        assert!((f1.mean - mean).abs() < 1e-12, "{f1:?}");
        assert!((f1.std - std).abs() < 1e-12, "{f1:?}");
        // Per fold: every (seed, fold) value counts once.
        let fold = &results.fold_peak_f1["saul"]["all"];
        let (mean, std) = mean_std(&[0.8, 0.6, 1.0, 0.8, 0.5, 0.7]);
        assert_eq!(fold.n, 6);
        assert!((fold.mean - mean).abs() < 1e-12, "{fold:?}");
        assert!((fold.std - std).abs() < 1e-12, "{fold:?}");
    }

    #[test]
    fn conditions_follow_the_sensor_sets_of_each_seed() {
        let sets = [SensorSet::All, SensorSet::RgbFault];
        let runs: RunTable = [1, 2]
            .map(|seed| {
                (
                    (ModelKind::Saul, seed),
                    vec![run(&sets, 10, 4), run(&sets, 10, 6)],
                )
            })
            .into_iter()
            .collect();
        let mut plan = plan(&[1, 2]);
        plan.sensor_sets = sets.to_vec();
        let out = run_results(&plan, &folds(), &[low_light()], &runs).unwrap();
        let order: Vec<(&str, u64)> = out.iter().map(|r| (r.sensors.as_str(), r.seed)).collect();
        assert_eq!(
            order,
            [
                ("all", 1),
                ("rgb_fault", 1),
                ("low_light", 1),
                ("all", 2),
                ("rgb_fault", 2),
                ("low_light", 2)
            ]
        );
        // The condition's own predictions and labels: (4 + 6) of 20 right.
        assert!((out[2].pooled.peak_f1.f1 - 0.5).abs() < 1e-12);
    }

    #[test]
    fn a_missing_sensor_set_or_condition_is_an_error_not_a_panic() {
        let runs: RunTable = BTreeMap::from([(
            (ModelKind::Saul, 1),
            vec![run(&[SensorSet::RgbFault], 5, 5), run(&[], 5, 5)],
        )]);
        let plan = plan(&[1]);
        let e = run_results(&plan, &folds(), &[], &runs).unwrap_err();
        assert!(
            e.to_string()
                .contains("saul/seed-1/a have no sensor set \"all\""),
            "{e}"
        );

        let mut runs = runs;
        for p in runs.values_mut().flatten() {
            p.sensors.insert(
                "all".into(),
                p.sensors
                    .values()
                    .next()
                    .cloned()
                    .unwrap_or_else(|| fold_preds(5, 10).1),
            );
            p.conditions.clear();
        }
        let e = run_results(&plan, &folds(), &[low_light()], &runs).unwrap_err();
        assert!(
            e.to_string().contains("no test condition \"low_light\""),
            "{e}"
        );
    }
}
