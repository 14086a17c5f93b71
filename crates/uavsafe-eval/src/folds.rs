//! Evaluation per cross-validation fold and pooled over folds (the frames of all folds concatenated).

use serde::{Deserialize, Serialize};

use crate::error::EvalError;
use crate::metrics::{IOU_THRESHOLD, Prediction, Truth, iou};
use crate::pr::{PeakF1, PrCurve};

/// Bins of a person's labelled box height, as a share of the image height: (key, lower bound,
/// upper bound). For a 1.7 m person seen by the DAVIS346's 250 px focal length over 260 rows, the
/// share is about 1.6 m / distance: small boxes are people beyond about 6.5 m, large ones nearer
/// than about 3.3 m (a person cut by the image border or hidden in part counts by what is seen).
pub const HEIGHT_BINS: [(&str, f64, f64); 3] = [
    ("small", 0.0, 0.25),
    ("medium", 0.25, 0.5),
    ("large", 0.5, f64::INFINITY),
];

/// The localised share of the person frames of one box-height bin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeightShare {
    /// Key of the bin in [`HEIGHT_BINS`].
    pub bin: String,
    /// Person frames whose box falls in the bin.
    pub positives: usize,
    /// Share of them boxed at IoU ≥ 0.5 whatever the presence score (0 without any).
    pub localised: f64,
}

/// [`HeightShare`] of every bin of [`HEIGHT_BINS`] over `predictions` and their `truths`.
pub fn height_shares(predictions: &[Prediction], truths: &[Truth]) -> Vec<HeightShare> {
    HEIGHT_BINS
        .iter()
        .map(|&(bin, lo, hi)| {
            let (mut n, mut hits) = (0usize, 0usize);
            for (p, t) in predictions.iter().zip(truths) {
                let h = f64::from(t.bbox[3] - t.bbox[1]);
                if t.present && h >= lo && h < hi {
                    n += 1;
                    hits += (iou(p.bbox, t.bbox) >= IOU_THRESHOLD) as usize;
                }
            }
            HeightShare {
                bin: bin.to_owned(),
                positives: n,
                localised: if n > 0 { hits as f64 / n as f64 } else { 0.0 },
            }
        })
        .collect()
}

/// The test frames of one fold: one prediction per label, in the same order.
#[derive(Clone, Copy, Debug)]
pub struct FoldData<'a> {
    /// Fold name, used in results and error messages.
    pub name: &'a str,
    /// Model outputs.
    pub predictions: &'a [Prediction],
    /// Labels.
    pub truths: &'a [Truth],
}

/// The figures of one curve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Fold name, or "pooled".
    pub name: String,
    /// Frames evaluated.
    pub frames: usize,
    /// Frames with a person present.
    pub positives: usize,
    /// Peak F1 and its operating point.
    pub peak_f1: PeakF1,
    /// Average precision (all-point interpolation).
    pub average_precision: f64,
    /// Share of person frames boxed at IoU ≥ 0.5 whatever the presence score
    /// ([`PrCurve::localised`]).
    #[serde(default)]
    pub localised: f64,
    /// The same share per box-height bin ([`HEIGHT_BINS`]); empty where not computed.
    #[serde(default)]
    pub by_height: Vec<HeightShare>,
}

impl Summary {
    /// The figures of `curve`, under `name`.
    pub fn of(name: &str, curve: &PrCurve) -> Self {
        Self {
            name: name.to_owned(),
            frames: curve.frames,
            positives: curve.positives,
            peak_f1: curve.peak_f1(),
            average_precision: curve.average_precision(),
            localised: curve.localised(),
            by_height: Vec::new(),
        }
    }
}

/// Per-fold and pooled results.
#[derive(Clone, Debug, PartialEq)]
pub struct FoldEvaluation {
    /// One summary per fold, in input order.
    pub folds: Vec<Summary>,
    /// One curve per fold, in input order.
    pub fold_curves: Vec<PrCurve>,
    /// Summary of the pooled curve (name "pooled").
    pub pooled: Summary,
    /// The curve over the frames of all folds together.
    pub pooled_curve: PrCurve,
}

/// Evaluates each fold at IoU 0.5 and the pool of all their frames.
pub fn evaluate_folds(folds: &[FoldData<'_>]) -> Result<FoldEvaluation, EvalError> {
    let mut summaries = Vec::with_capacity(folds.len());
    let mut curves = Vec::with_capacity(folds.len());
    let (mut all_p, mut all_t) = (Vec::new(), Vec::new());
    for f in folds {
        let curve = PrCurve::compute(f.name, f.predictions, f.truths)?;
        let mut summary = Summary::of(f.name, &curve);
        summary.by_height = height_shares(f.predictions, f.truths);
        summaries.push(summary);
        curves.push(curve);
        all_p.extend_from_slice(f.predictions);
        all_t.extend_from_slice(f.truths);
    }
    let pooled_curve = PrCurve::compute("pooled", &all_p, &all_t)?;
    let mut pooled = Summary::of("pooled", &pooled_curve);
    pooled.by_height = height_shares(&all_p, &all_t);
    Ok(FoldEvaluation {
        folds: summaries,
        fold_curves: curves,
        pooled,
        pooled_curve,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn height_bins_split_person_frames_by_box_height() {
        let t = |h: f32| Truth {
            present: true,
            bbox: [0.4, 0.2, 0.5, 0.2 + h],
        };
        let hit = |t: &Truth| Prediction {
            score: 0.5,
            bbox: t.bbox,
        };
        let miss = Prediction {
            score: 0.5,
            bbox: [0.0, 0.0, 0.05, 0.05],
        };
        // Two small (one boxed), one medium (missed), one large (boxed), one absent frame.
        let truths = [
            t(0.1),
            t(0.2),
            t(0.3),
            t(0.6),
            Truth {
                present: false,
                bbox: [0.0; 4],
            },
        ];
        let preds = [hit(&truths[0]), miss, miss, hit(&truths[3]), miss];
        let s = height_shares(&preds, &truths);
        let got: Vec<(&str, usize, f64)> = s
            .iter()
            .map(|b| (b.bin.as_str(), b.positives, b.localised))
            .collect();
        assert_eq!(
            got,
            [("small", 2, 0.5), ("medium", 1, 0.0), ("large", 1, 1.0)]
        );
    }

    const B: [f32; 4] = [0.1, 0.1, 0.5, 0.9];

    #[test]
    fn pooled_is_the_curve_of_the_concatenated_frames_not_the_mean_of_folds() {
        // Fold a is perfect on its own; fold b's scores sit above fold a's absent frame and below its
        // present ones, so each fold alone separates perfectly but the pool does not.
        let pa = [
            Prediction {
                score: 0.9,
                bbox: B,
            },
            Prediction {
                score: 0.2,
                bbox: B,
            },
        ];
        let ta = [
            Truth {
                present: true,
                bbox: B,
            },
            Truth {
                present: false,
                bbox: B,
            },
        ];
        let pb = [
            Prediction {
                score: 0.5,
                bbox: B,
            },
            Prediction {
                score: 0.4,
                bbox: B,
            },
        ];
        let tb = [
            Truth {
                present: false,
                bbox: B,
            },
            Truth {
                present: true,
                bbox: B,
            },
        ];
        // Fold b alone: present at 0.4 below absent at 0.5: peak F1 = 2/3 at threshold 0.4.
        let ev = evaluate_folds(&[
            FoldData {
                name: "a",
                predictions: &pa,
                truths: &ta,
            },
            FoldData {
                name: "b",
                predictions: &pb,
                truths: &tb,
            },
        ])
        .unwrap();
        assert_eq!(ev.folds[0].name, "a");
        assert_eq!(ev.folds[0].peak_f1.f1, 1.0);
        assert!((ev.folds[1].peak_f1.f1 - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!(ev.pooled.frames, 4);
        assert_eq!(ev.pooled.positives, 2);
        // Pool, by score: P(0.9) A(0.5) P(0.4) A(0.2). At 0.9: F1 = 2/(2+0+1) = 2/3;
        // at 0.4: TP 2, FP 1: F1 = 4/5.
        assert!((ev.pooled.peak_f1.f1 - 0.8).abs() < 1e-12);
        assert_eq!(ev.pooled_curve.frames, 4);
    }

    #[test]
    fn an_invalid_fold_is_named_in_the_error() {
        let p = [Prediction {
            score: 2.0,
            bbox: B,
        }];
        let t = [Truth {
            present: true,
            bbox: B,
        }];
        let e = evaluate_folds(&[FoldData {
            name: "fold-3",
            predictions: &p,
            truths: &t,
        }])
        .unwrap_err()
        .to_string();
        assert!(e.contains("fold-3") && e.contains("frame 0"), "{e}");
    }
}
