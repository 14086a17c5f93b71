//! Paired bootstrap of peak F1 over training seeds and blocks of test frames.
//!
//! A figure such as "peak F1 of model A under sensor set X" varies with two things a reader cares
//! about: which seeds trained the model, and which test frames happened to be recorded. Mean ±
//! std over seeds sees only the first. Consecutive frames of a 30 FPS camera are nearly the same
//! picture, so resampling frames one by one would treat 30 near-copies as 30 independent
//! observations and claim an interval far too narrow (Künsch 1989). Each resample here therefore:
//!
//! 1. draws the seeds with replacement (the same draw for every arm);
//! 2. within each test recording, draws ⌈m / L⌉ circular blocks of L consecutive frames (the
//!    circular block bootstrap of Politis & Romano 1992: every frame has the same expected weight,
//!    which the moving-block bootstrap does not give the ends of a recording), truncated to the
//!    recording's m frames; the same draw for every arm and seed;
//! 3. computes, per arm, the mean over the drawn seeds of the peak F1 of each seed's predictions on
//!    the drawn frames (a frame drawn k times counts k times in TP, FP and FN).
//!
//! Because every arm sees the same resample, a difference of arms is a paired difference: what
//! the arms share (hard frames, an easy recording) cancels. Intervals are percentile intervals.
//!
//! The peak F1 of a resample needs no sort: each (arm, seed) is sorted by score once, and a
//! resample is one weighted sweep over that order, O(frames).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::EvalError;
use crate::metrics::{FrameKind, IOU_THRESHOLD, Prediction, Truth, frame_kind, validate};

/// Frames per block: one second of the 30 FPS RGB camera, past which consecutive frames of these
/// recordings no longer show nearly the same picture.
pub const DEFAULT_BLOCK_FRAMES: usize = 30;
/// Resamples: enough that the 2.5 % and 97.5 % quantiles move by well under their own width when
/// the RNG seed changes (Efron & Tibshirani 1993 recommend ≥ 1000 for percentile intervals).
pub const DEFAULT_RESAMPLES: usize = 2000;
/// RNG seed of the resamples: fixed, so that a report is the same each time it is written.
pub const DEFAULT_RNG_SEED: u64 = 0x5eed_b007;

/// How the bootstrap resamples.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BootstrapConfig {
    /// Number of resamples B.
    pub resamples: usize,
    /// Frames per block L (1 = an iid bootstrap of frames).
    pub block_frames: usize,
    /// Seed of the ChaCha8 RNG; resample r uses stream r, so results do not depend on threads.
    pub rng_seed: u64,
    /// Two-sided coverage of the intervals (0.95).
    pub level: f64,
}

impl Default for BootstrapConfig {
    fn default() -> Self {
        Self {
            resamples: DEFAULT_RESAMPLES,
            block_frames: DEFAULT_BLOCK_FRAMES,
            rng_seed: DEFAULT_RNG_SEED,
            level: 0.95,
        }
    }
}

/// One arm of a bootstrap: a model under one test-time setting, one prediction list per training
/// seed, each with one prediction per frame of the frame set.
#[derive(Clone, Debug)]
pub struct Arm<'a> {
    /// Names the arm in error messages.
    pub name: String,
    /// Predictions per seed (seed i of every arm is resampled together).
    pub seeds: Vec<&'a [Prediction]>,
}

/// How much data an interval rests on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SampleSize {
    /// Training seeds per arm.
    pub seeds: usize,
    /// Test frames.
    pub test_frames: usize,
    /// Test recordings (blocks never cross one).
    pub recordings: usize,
    /// Blocks drawn per resample, summed over recordings.
    pub blocks: usize,
    /// Frames per block (a recording shorter than this is one block).
    pub block_frames: usize,
    /// Resamples.
    pub resamples: usize,
}

/// The frames of one arm and seed in order of decreasing score, packed as
/// `frame << 2 | hit << 1 | last_of_its_score`.
struct Sweep {
    codes: Vec<u32>,
}

impl Sweep {
    fn new(predictions: &[Prediction], truths: &[Truth]) -> Self {
        let mut order: Vec<(f32, u32, bool)> = predictions
            .iter()
            .zip(truths)
            .enumerate()
            .map(|(i, (p, t))| {
                let hit = frame_kind(p, t, IOU_THRESHOLD) == FrameKind::Hit;
                (p.score, i as u32, hit)
            })
            .collect();
        // As PrCurve: decreasing score, frames of equal score enter together as one threshold.
        order.sort_by(|a, b| b.0.total_cmp(&a.0));
        let codes = (0..order.len())
            .map(|i| {
                let (score, frame, hit) = order[i];
                let last = order.get(i + 1).is_none_or(|next| next.0 != score);
                frame << 2 | u32::from(hit) << 1 | u32::from(last)
            })
            .collect();
        Self { codes }
    }

    /// Peak F1 with frame i counted `weights[i]` times; `positives` = weighted present frames.
    /// F1 = 2·TP / (TP + FP + positives) (= 2·TP / (2·TP + FP + FN)), maximised over thresholds
    /// in exact integer arithmetic, so unit weights give PrCurve's peak F1 to the bit.
    fn peak_f1(&self, weights: &[u32], positives: u64) -> f64 {
        let (mut tp, mut fp) = (0u64, 0u64);
        // Best F1 so far as num / den; nothing predicted gives 0.
        let (mut num, mut den) = (0u64, 1u64);
        for &c in &self.codes {
            let w = u64::from(weights[(c >> 2) as usize]);
            if c & 2 != 0 {
                tp += w;
            } else {
                fp += w;
            }
            if c & 1 != 0 {
                let (n, d) = (2 * tp, tp + fp + positives);
                if n * den > num * d {
                    (num, den) = (n, d);
                }
            }
        }
        num as f64 / den as f64
    }
}

/// The per-arm statistic (mean over seeds of peak F1) on every resample.
#[derive(Clone, Debug, PartialEq)]
pub struct Replicates {
    /// Per arm: mean over seeds of the peak F1 on all frames (the point estimate).
    pub estimates: Vec<f64>,
    /// Resample r, arm a at `values[r * arms + a]`.
    values: Vec<f64>,
    arms: usize,
    /// What the resamples were drawn from.
    pub sample: SampleSize,
    /// Two-sided coverage of the intervals.
    pub level: f64,
}

/// A paired comparison of two groups of arms: mean of group A − mean of group B.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Contrast {
    /// Mean statistic of group A (point estimate).
    pub a: f64,
    /// Mean statistic of group B (point estimate).
    pub b: f64,
    /// A − B.
    pub diff: f64,
    /// Percentile interval of A − B.
    pub ci: [f64; 2],
    /// 100·(A − B)/B; `None` when B is 0.
    pub rel_pct: Option<f64>,
    /// Percentile interval of the relative difference; `None` when B is 0 in some resample.
    pub ci_rel_pct: Option<[f64; 2]>,
}

/// The percentile interval of `values` at two-sided `level` (quantiles by linear interpolation
/// between order statistics, Hyndman & Fan type 7). `values` must not be empty.
pub fn percentile_interval(values: &[f64], level: f64) -> [f64; 2] {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let q = |p: f64| {
        let h = p * (v.len() - 1) as f64;
        let (i, frac) = (h.floor() as usize, h - h.floor());
        let j = (i + 1).min(v.len() - 1);
        v[i] + frac * (v[j] - v[i])
    };
    let tail = (1.0 - level) / 2.0;
    [q(tail), q(1.0 - tail)]
}

/// Resamples `arms` on the frames `truths`, of which frame i belongs to recording
/// `recordings[i]` (ids need not be contiguous; a recording's frames are taken in the order they
/// appear, which must be their order in time). `context` names the frame set in errors.
pub fn bootstrap(
    context: &str,
    truths: &[Truth],
    recordings: &[usize],
    arms: &[Arm<'_>],
    config: &BootstrapConfig,
) -> Result<Replicates, EvalError> {
    let bad = |message: String| EvalError::Bootstrap {
        context: context.to_owned(),
        message,
    };
    if config.resamples == 0 || config.block_frames == 0 {
        return Err(bad(format!(
            "{} resamples of blocks of {} frames; expected at least one of each",
            config.resamples, config.block_frames
        )));
    }
    if !(config.level > 0.0 && config.level < 1.0) {
        return Err(bad(format!(
            "interval level {}; expected a number in (0, 1)",
            config.level
        )));
    }
    if recordings.len() != truths.len() {
        return Err(bad(format!(
            "{} recording ids for {} frames; expected one per frame",
            recordings.len(),
            truths.len()
        )));
    }
    if truths.len() >= 1 << 30 {
        return Err(bad(format!(
            "{} frames; at most 2^30 are supported",
            truths.len()
        )));
    }
    let seeds = arms.first().map_or(0, |a| a.seeds.len());
    if arms.is_empty() || seeds == 0 {
        return Err(bad("no arm, or an arm without seeds".to_owned()));
    }
    let mut sweeps = Vec::with_capacity(arms.len() * seeds);
    for arm in arms {
        if arm.seeds.len() != seeds {
            return Err(bad(format!(
                "arm {} has {} seeds; expected {} like arm {}",
                arm.name,
                arm.seeds.len(),
                seeds,
                arms[0].name
            )));
        }
        for (s, p) in arm.seeds.iter().enumerate() {
            validate(&format!("{context}: {} seed {s}", arm.name), p, truths)?;
            sweeps.push(Sweep::new(p, truths));
        }
    }
    // Frames of each recording, in order of appearance.
    let mut strata: Vec<Vec<u32>> = Vec::new();
    let mut index_of = std::collections::HashMap::new();
    for (i, id) in recordings.iter().enumerate() {
        let k = *index_of.entry(id).or_insert_with(|| {
            strata.push(Vec::new());
            strata.len() - 1
        });
        strata[k].push(i as u32);
    }
    let blocks = strata
        .iter()
        .map(|s| s.len().div_ceil(config.block_frames.min(s.len())))
        .sum();
    let n_arms = arms.len();
    let statistic = |weights: &[u32], seed_counts: &[u32]| -> Vec<f64> {
        let positives: u64 = truths
            .iter()
            .zip(weights)
            .filter(|(t, _)| t.present)
            .map(|(_, &w)| u64::from(w))
            .sum();
        (0..n_arms)
            .map(|a| {
                let total: f64 = (0..seeds)
                    .filter(|&s| seed_counts[s] > 0)
                    .map(|s| {
                        f64::from(seed_counts[s])
                            * sweeps[a * seeds + s].peak_f1(weights, positives)
                    })
                    .sum();
                total / seeds as f64
            })
            .collect()
    };
    let estimates = statistic(&vec![1; truths.len()], &vec![1; seeds]);
    let rows: Vec<Vec<f64>> = (0..config.resamples)
        .into_par_iter()
        .map_init(
            || (vec![0u32; truths.len()], vec![0u32; seeds]),
            |(weights, seed_counts), r| {
                let mut rng = ChaCha8Rng::seed_from_u64(config.rng_seed);
                rng.set_stream(r as u64);
                seed_counts.fill(0);
                for _ in 0..seeds {
                    seed_counts[rng.random_range(0..seeds)] += 1;
                }
                weights.fill(0);
                for frames in &strata {
                    let m = frames.len();
                    let len = config.block_frames.min(m);
                    let mut left = m;
                    while left > 0 {
                        let start = rng.random_range(0..m);
                        for j in 0..len.min(left) {
                            weights[frames[(start + j) % m] as usize] += 1;
                        }
                        left = left.saturating_sub(len);
                    }
                }
                statistic(weights, seed_counts)
            },
        )
        .collect();
    Ok(Replicates {
        estimates,
        values: rows.into_iter().flatten().collect(),
        arms: n_arms,
        sample: SampleSize {
            seeds,
            test_frames: truths.len(),
            recordings: strata.len(),
            blocks,
            block_frames: config.block_frames,
            resamples: config.resamples,
        },
        level: config.level,
    })
}

impl Replicates {
    /// Number of arms.
    pub fn arms(&self) -> usize {
        self.arms
    }

    /// The statistic of `arm` on every resample.
    pub fn resampled(&self, arm: usize) -> Vec<f64> {
        self.values
            .iter()
            .skip(arm)
            .step_by(self.arms)
            .copied()
            .collect()
    }

    /// Percentile interval of one arm's statistic; `None` for an arm index out of range.
    pub fn interval(&self, arm: usize) -> Option<[f64; 2]> {
        (arm < self.arms).then(|| percentile_interval(&self.resampled(arm), self.level))
    }

    /// Mean of arms `a` − mean of arms `b`, resample by resample (paired); `context` names the
    /// comparison in errors. Fails on an empty group or an arm index out of range.
    pub fn contrast(&self, context: &str, a: &[usize], b: &[usize]) -> Result<Contrast, EvalError> {
        if a.is_empty() || b.is_empty() {
            return Err(EvalError::Bootstrap {
                context: context.to_owned(),
                message: "a side of the comparison has no arm".to_owned(),
            });
        }
        if let Some(&i) = a.iter().chain(b).find(|&&i| i >= self.arms) {
            return Err(EvalError::Bootstrap {
                context: context.to_owned(),
                message: format!("arm {i} out of range; there are {} arms", self.arms),
            });
        }
        let mean = |row: &[f64], side: &[usize]| {
            side.iter().map(|&i| row[i]).sum::<f64>() / side.len() as f64
        };
        let rel = |ma: f64, mb: f64| (mb > 0.0).then(|| 100.0 * (ma - mb) / mb);
        let (pa, pb) = (mean(&self.estimates, a), mean(&self.estimates, b));
        let mut diffs = Vec::with_capacity(self.values.len() / self.arms);
        let mut rels = Vec::with_capacity(diffs.capacity());
        for row in self.values.chunks_exact(self.arms) {
            let (ma, mb) = (mean(row, a), mean(row, b));
            diffs.push(ma - mb);
            rels.push(rel(ma, mb));
        }
        let rels: Option<Vec<f64>> = rels.into_iter().collect();
        Ok(Contrast {
            a: pa,
            b: pb,
            diff: pa - pb,
            ci: percentile_interval(&diffs, self.level),
            rel_pct: rel(pa, pb),
            ci_rel_pct: rels.map(|r| percentile_interval(&r, self.level)),
        })
    }
}

/// What our interval says about a published effect.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The interval excludes 0 on the side of the published effect.
    Reproduced,
    /// The interval excludes 0 on the other side.
    Contradicted,
    /// The interval contains 0: this experiment cannot tell.
    Inconclusive,
}

impl Verdict {
    /// The verdict of interval `ci` on an effect the paper reports as `paper` (its sign is what
    /// counts; 0 counts as positive).
    pub fn of(ci: [f64; 2], paper: f64) -> Self {
        let (lo, hi) = if paper >= 0.0 {
            (ci[0], ci[1])
        } else {
            (-ci[1], -ci[0])
        };
        if lo > 0.0 {
            Verdict::Reproduced
        } else if hi < 0.0 {
            Verdict::Contradicted
        } else {
            Verdict::Inconclusive
        }
    }

    /// The word used in results.json and report.md.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Reproduced => "reproduced",
            Verdict::Contradicted => "contradicted",
            Verdict::Inconclusive => "inconclusive",
        }
    }
}

/// A published effect tested against a paired bootstrap: the difference in peak F1 of side A over
/// side B, absolute and relative, with its interval and verdict.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Claim {
    /// Short key.
    pub name: String,
    /// What is compared, in words.
    pub what: String,
    /// Peak F1 of side A (mean over its arms of the mean over seeds).
    pub a_peak_f1: f64,
    /// Peak F1 of side B.
    pub b_peak_f1: f64,
    /// Our absolute difference A − B in peak F1.
    pub ours: f64,
    /// Its interval.
    pub ci95: [f64; 2],
    /// Our relative difference 100·(A − B)/B in percent; `None` when B is 0.
    pub ours_rel_pct: Option<f64>,
    /// Its interval; `None` when B is 0 in some resample.
    pub ci95_rel_pct: Option<[f64; 2]>,
    /// The paper's relative gain in percent.
    pub paper: f64,
    /// Whether the paper's sign holds here.
    pub verdict: Verdict,
    /// Whether the paper's figure lies inside our relative interval.
    pub paper_in_ci: Option<bool>,
    /// Seeds per arm.
    pub seeds: usize,
    /// Test frames.
    pub test_frames: usize,
    /// Test recordings.
    pub recordings: usize,
    /// Blocks per resample.
    pub blocks: usize,
    /// Frames per block.
    pub block_frames: usize,
    /// Resamples.
    pub resamples: usize,
}

impl Claim {
    /// The claim `name` (`what` in words) that side A beats side B by `paper` %, judged by `c`
    /// drawn from resamples of `sample`.
    pub fn new(name: &str, what: &str, paper: f64, c: &Contrast, sample: &SampleSize) -> Self {
        Self {
            name: name.to_owned(),
            what: what.to_owned(),
            a_peak_f1: c.a,
            b_peak_f1: c.b,
            ours: c.diff,
            ci95: c.ci,
            ours_rel_pct: c.rel_pct,
            ci95_rel_pct: c.ci_rel_pct,
            paper,
            verdict: Verdict::of(c.ci, paper),
            paper_in_ci: c.ci_rel_pct.map(|[lo, hi]| (lo..=hi).contains(&paper)),
            seeds: sample.seeds,
            test_frames: sample.test_frames,
            recordings: sample.recordings,
            blocks: sample.blocks,
            block_frames: sample.block_frames,
            resamples: sample.resamples,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pr::PrCurve;

    const BOX: [f32; 4] = [0.2, 0.2, 0.6, 0.8];
    /// IoU 1/3 with BOX: a wrong box.
    const OFF: [f32; 4] = [0.4, 0.2, 0.8, 0.8];

    /// Every frame present, every score 0.9: peak F1 = 2k / (2k + 2(n − k)) = k/n, the fraction
    /// of frames whose box is right (the threshold 0.9 and 0 coincide).
    fn scored(correct: &[bool]) -> (Vec<Prediction>, Vec<Truth>) {
        correct
            .iter()
            .map(|&c| {
                (
                    Prediction {
                        score: 0.9,
                        bbox: if c { BOX } else { OFF },
                    },
                    Truth {
                        present: true,
                        bbox: BOX,
                    },
                )
            })
            .unzip()
    }

    fn config(resamples: usize, block_frames: usize) -> BootstrapConfig {
        BootstrapConfig {
            resamples,
            block_frames,
            ..BootstrapConfig::default()
        }
    }

    #[test]
    fn unit_weights_give_the_pr_curve_peak_f1_exactly() {
        let (p, t) = crate::bench::synthetic_frames(3000, 7);
        // Ties: round scores to 1/20 so that many frames share a threshold.
        let p: Vec<Prediction> = p
            .into_iter()
            .map(|x| Prediction {
                score: (x.score * 20.0).round() / 20.0,
                ..x
            })
            .collect();
        for preds in [&p[..], &p[..100], &p[..0]] {
            let truths = &t[..preds.len()];
            let sweep = Sweep::new(preds, truths);
            let ones = vec![1; preds.len()];
            let positives = truths.iter().filter(|t| t.present).count() as u64;
            let curve = PrCurve::compute("x", preds, truths).unwrap();
            assert_eq!(sweep.peak_f1(&ones, positives), curve.peak_f1().f1);
        }
        // Weight 2 on every frame is the same set twice: the same F1.
        let twos = vec![2; p.len()];
        let positives = 2 * t.iter().filter(|t| t.present).count() as u64;
        let curve = PrCurve::compute("x", &p, &t).unwrap();
        assert_eq!(
            Sweep::new(&p, &t).peak_f1(&twos, positives),
            curve.peak_f1().f1
        );
        // Weights are multiplicities: frames listed twice in a plain curve.
        let w: Vec<u32> = (0..p.len()).map(|i| (i % 3) as u32).collect();
        let (mut pw, mut tw) = (Vec::new(), Vec::new());
        for (i, &k) in w.iter().enumerate() {
            for _ in 0..k {
                pw.push(p[i]);
                tw.push(t[i]);
            }
        }
        let positives = tw.iter().filter(|t| t.present).count() as u64;
        let curve = PrCurve::compute("x", &pw, &tw).unwrap();
        assert_eq!(
            Sweep::new(&p, &t).peak_f1(&w, positives),
            curve.peak_f1().f1
        );
    }

    #[test]
    fn a_model_right_on_every_frame_beats_one_right_on_half() {
        let n = 600;
        let (good, truths) = scored(&vec![true; n]);
        // Right on alternate seconds: half the frames, in blocks of 30 as real errors come.
        let (half, _) = scored(&(0..n).map(|i| (i / 30) % 2 == 0).collect::<Vec<_>>());
        let recordings: Vec<usize> = (0..n).map(|i| i / 300).collect();
        let arms = [
            Arm {
                name: "good".into(),
                seeds: vec![&good, &good],
            },
            Arm {
                name: "half".into(),
                seeds: vec![&half, &half],
            },
        ];
        let r = bootstrap("t", &truths, &recordings, &arms, &config(500, 30)).unwrap();
        assert_eq!(r.estimates, vec![1.0, 0.5]);
        assert_eq!(r.interval(0), Some([1.0, 1.0]));
        let c = r.contrast("good vs half", &[0], &[1]).unwrap();
        assert_eq!(c.diff, 0.5);
        assert!(
            c.ci[0] > 0.0 && c.ci[1] <= 1.0 && c.ci[0] < 0.5 && c.ci[1] > 0.5,
            "{c:?}"
        );
        assert_eq!(Verdict::of(c.ci, 15.0), Verdict::Reproduced);
        assert_eq!(c.rel_pct, Some(100.0));
        let back = r.contrast("half vs good", &[1], &[0]).unwrap();
        assert_eq!(back.diff, -0.5);
        assert!(back.ci[1] < 0.0);
        assert_eq!(Verdict::of(back.ci, 15.0), Verdict::Contradicted);
        assert_eq!(Verdict::of(back.ci, -15.0), Verdict::Reproduced);
        assert_eq!(
            r.sample,
            SampleSize {
                seeds: 2,
                test_frames: n,
                recordings: 2,
                blocks: 20,
                block_frames: 30,
                resamples: 500
            }
        );
    }

    #[test]
    fn identical_models_differ_by_exactly_zero() {
        let n = 300;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (a, truths) = scored(&(0..n).map(|_| rng.random_bool(0.6)).collect::<Vec<_>>());
        let (b, _) = scored(&(0..n).map(|_| rng.random_bool(0.6)).collect::<Vec<_>>());
        let recordings = vec![0; n];
        let arms = [
            Arm {
                name: "a".into(),
                seeds: vec![&a, &b],
            },
            Arm {
                name: "a again".into(),
                seeds: vec![&a, &b],
            },
        ];
        let r = bootstrap("t", &truths, &recordings, &arms, &config(300, 30)).unwrap();
        let c = r.contrast("a vs a", &[0], &[1]).unwrap();
        assert_eq!(c.diff, 0.0);
        assert_eq!(c.ci, [0.0, 0.0]);
        assert_eq!(Verdict::of(c.ci, 21.0), Verdict::Inconclusive);
        // Each side alone does vary: the seeds differ and the frames are resampled.
        let [lo, hi] = r.interval(0).unwrap();
        assert!(lo < r.estimates[0] && r.estimates[0] < hi, "{lo} {hi}");
    }

    /// Frames of a two-state Markov chain that switches with probability q: lag-k
    /// autocorrelation ρ^k with ρ = 1 − 2q. For the mean of n frames, an iid bootstrap estimates
    /// the variance σ²/n; the block bootstrap with blocks of L estimates (σ²/n) · Σ_{|k|<L}
    /// (1 − |k|/L) ρ^|k| (Künsch 1989, Thm 3.1; Politis & Romano 1992 for circular blocks), which
    /// approaches the true (σ²/n)(1 + ρ)/(1 − ρ) as L grows past the correlation length.
    #[test]
    fn blocks_widen_the_interval_of_autocorrelated_frames_as_theory_says() {
        let (n, q, l) = (30_000, 0.05, 30);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut state = rng.random_bool(0.5);
        let correct: Vec<bool> = (0..n)
            .map(|_| {
                if rng.random_bool(q) {
                    state = !state;
                }
                state
            })
            .collect();
        let (p, truths) = scored(&correct);
        let recordings = vec![0; n];
        let arms = [Arm {
            name: "markov".into(),
            seeds: vec![&p],
        }];
        let width = |block| {
            let r = bootstrap("t", &truths, &recordings, &arms, &config(2000, block)).unwrap();
            let [lo, hi] = r.interval(0).unwrap();
            hi - lo
        };
        let (iid, blocked) = (width(1), width(l));
        let mean = correct.iter().filter(|&&c| c).count() as f64 / n as f64;
        // The iid interval is the binomial one: 2 · 1.96 · sqrt(p(1 − p)/n).
        let binomial = 2.0 * 1.96 * (mean * (1.0 - mean) / n as f64).sqrt();
        assert!((iid / binomial - 1.0).abs() < 0.1, "{iid} vs {binomial}");
        let rho: f64 = 1.0 - 2.0 * q;
        let bartlett: f64 = 1.0
            + 2.0
                * (1..l)
                    .map(|k| (1.0 - k as f64 / l as f64) * rho.powi(k as i32))
                    .sum::<f64>();
        let ratio = blocked / iid;
        assert!(
            (ratio / bartlett.sqrt() - 1.0).abs() < 0.15,
            "width ratio {ratio}, theory {}",
            bartlett.sqrt()
        );
        // Near 3.6 times wider: the iid interval would claim a precision the data do not have.
        assert!(ratio > 3.0);
    }

    /// Coverage: on many simulated test sets of iid frames right with probability 0.7 (peak F1 =
    /// the fraction right), the 95 % interval should contain 0.7 about 95 % of the time. The
    /// percentile interval of a binomial mean at n = 400 covers 94–95 % (its known slight
    /// undercoverage); 300 trials give a binomial sd of 1.3 points on the observed rate.
    #[test]
    fn interval_covers_the_true_value_about_95_percent_of_the_time() {
        let (trials, n, truth) = (300, 400, 0.7);
        let mut covered = 0;
        for trial in 0..trials {
            let mut rng = ChaCha8Rng::seed_from_u64(1000 + trial);
            let (p, truths) = scored(&(0..n).map(|_| rng.random_bool(truth)).collect::<Vec<_>>());
            let arms = [Arm {
                name: "m".into(),
                seeds: vec![&p],
            }];
            let c = BootstrapConfig {
                rng_seed: trial,
                ..config(400, 1)
            };
            let r = bootstrap("t", &truths, &vec![0; n], &arms, &c).unwrap();
            let [lo, hi] = r.interval(0).unwrap();
            if lo <= truth && truth <= hi {
                covered += 1;
            }
        }
        let rate = covered as f64 / trials as f64;
        assert!((0.90..=0.985).contains(&rate), "coverage {rate}");
    }

    #[test]
    fn same_seed_same_replicates_and_bad_input_is_an_error() {
        let (p, t) = crate::bench::synthetic_frames(200, 1);
        let rec: Vec<usize> = (0..200).map(|i| i / 70).collect();
        let arms = [Arm {
            name: "m".into(),
            seeds: vec![&p],
        }];
        let a = bootstrap("t", &t, &rec, &arms, &config(50, 30)).unwrap();
        let b = bootstrap("t", &t, &rec, &arms, &config(50, 30)).unwrap();
        assert_eq!(a, b);
        // 70 + 70 + 60 frames: 3 + 3 + 2 blocks of 30.
        assert_eq!((a.sample.recordings, a.sample.blocks), (3, 8));
        let e = bootstrap("fold-a", &t, &rec[1..], &arms, &config(50, 30)).unwrap_err();
        assert!(
            e.to_string().contains("fold-a") && e.to_string().contains("199"),
            "{e}"
        );
        let two = [
            arms[0].clone(),
            Arm {
                name: "two".into(),
                seeds: vec![&p, &p],
            },
        ];
        let e = bootstrap("t", &t, &rec, &two, &config(50, 30)).unwrap_err();
        assert!(e.to_string().contains("arm two has 2 seeds"), "{e}");
        assert!(bootstrap("t", &t, &rec, &arms, &config(0, 30)).is_err());
        assert!(a.contrast("c", &[0], &[]).is_err());
        assert!(a.contrast("c", &[0], &[1]).is_err());
        let short = [Arm {
            name: "short".into(),
            seeds: vec![&p[..10]],
        }];
        let e = bootstrap("t", &t, &rec, &short, &config(5, 30)).unwrap_err();
        assert!(e.to_string().contains("short seed 0"), "{e}");
    }

    #[test]
    fn percentile_interval_interpolates_order_statistics() {
        let v: Vec<f64> = (0..=100).rev().map(f64::from).collect();
        // (1 − 0.95)/2 is not exact in binary: 2.5 up to rounding.
        let [lo, hi] = percentile_interval(&v, 0.95);
        assert!(
            (lo - 2.5).abs() < 1e-9 && (hi - 97.5).abs() < 1e-9,
            "{lo} {hi}"
        );
        assert_eq!(percentile_interval(&[3.0], 0.95), [3.0, 3.0]);
        assert_eq!(percentile_interval(&[0.0, 1.0], 0.5), [0.25, 0.75]);
    }
}
