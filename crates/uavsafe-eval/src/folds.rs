//! Evaluation per cross-validation fold and pooled over folds (the frames of all folds concatenated).

use serde::{Deserialize, Serialize};

use crate::error::EvalError;
use crate::metrics::{Prediction, Truth};
use crate::pr::{PeakF1, PrCurve};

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
        summaries.push(Summary::of(f.name, &curve));
        curves.push(curve);
        all_p.extend_from_slice(f.predictions);
        all_t.extend_from_slice(f.truths);
    }
    let pooled_curve = PrCurve::compute("pooled", &all_p, &all_t)?;
    Ok(FoldEvaluation {
        folds: summaries,
        fold_curves: curves,
        pooled: Summary::of("pooled", &pooled_curve),
        pooled_curve,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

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
