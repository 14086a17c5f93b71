//! Precision–recall curve over the presence threshold, peak F1 and average precision.
//!
//! The threshold sweeps every distinct presence score, from the highest down (frames with equal
//! scores enter together, as one threshold), plus two endpoints: a threshold above every score
//! ([`NO_PREDICTION_THRESHOLD`], nothing predicted) and threshold 0 (every frame predicted present).
//!
//! Conventions where the ratios are 0/0, chosen so that no figure is ever NaN:
//! - precision with nothing predicted is 1 (no false alarm was raised);
//! - recall with no present frame is 0 (there is nothing to find);
//! - F1 = 2·TP / (2·TP + FP + FN), which equals 2PR/(P+R) and is 0 when TP = 0.
//!
//! So a set without any present frame, or an empty set, has peak F1 0 and AP 0.

use serde::{Deserialize, Serialize};

use crate::error::EvalError;
use crate::metrics::{FrameKind, IOU_THRESHOLD, Prediction, Truth, frame_kind, validate};

/// The threshold of the curve's first point: above every score in [0, 1], so nothing is predicted.
pub const NO_PREDICTION_THRESHOLD: f64 = 1.0 + f64::EPSILON;

/// One point of the curve: counts and ratios with frames of score ≥ `threshold` predicted present.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrPoint {
    /// Presence threshold.
    pub threshold: f64,
    /// True positives.
    pub tp: usize,
    /// False positives.
    pub fp: usize,
    /// False negatives.
    #[serde(rename = "fn")]
    pub fn_: usize,
    /// TP / (TP + FP), 1 when nothing is predicted.
    pub precision: f64,
    /// TP / present frames, 0 when no frame is present.
    pub recall: f64,
    /// 2·TP / (2·TP + FP + FN), 0 when TP = 0.
    pub f1: f64,
}

/// The maximum F1 over a curve and where it is reached.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PeakF1 {
    /// The maximum F1.
    pub f1: f64,
    /// The highest threshold that reaches it.
    pub threshold: f64,
    /// Precision at that threshold.
    pub precision: f64,
    /// Recall at that threshold.
    pub recall: f64,
}

/// A precision–recall curve, points in order of decreasing threshold (so of non-decreasing recall).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrCurve {
    /// Number of frames evaluated.
    pub frames: usize,
    /// Number of frames with a person present.
    pub positives: usize,
    /// IoU a predicted box needed to count as a detection.
    pub iou_threshold: f64,
    /// The points, first at [`NO_PREDICTION_THRESHOLD`], last at threshold 0.
    pub points: Vec<PrPoint>,
}

impl PrCurve {
    /// The curve at IoU 0.5 ([`IOU_THRESHOLD`]); `context` names the set in error messages.
    pub fn compute(
        context: &str,
        predictions: &[Prediction],
        truths: &[Truth],
    ) -> Result<Self, EvalError> {
        Self::compute_at_iou(context, predictions, truths, IOU_THRESHOLD)
    }

    /// The curve for a given IoU threshold.
    pub fn compute_at_iou(
        context: &str,
        predictions: &[Prediction],
        truths: &[Truth],
        iou_threshold: f64,
    ) -> Result<Self, EvalError> {
        validate(context, predictions, truths)?;
        let mut frames: Vec<(f32, FrameKind)> = predictions
            .iter()
            .zip(truths)
            .map(|(p, t)| (p.score, frame_kind(p, t, iou_threshold)))
            .collect();
        frames.sort_by(|a, b| b.0.total_cmp(&a.0));
        let positives = truths.iter().filter(|t| t.present).count();

        let mut points = Vec::with_capacity(frames.len() + 2);
        points.push(point(NO_PREDICTION_THRESHOLD, 0, 0, positives));
        let (mut tp, mut fp) = (0, 0);
        let mut i = 0;
        while i < frames.len() {
            let score = frames[i].0;
            while i < frames.len() && frames[i].0 == score {
                match frames[i].1 {
                    FrameKind::Hit => tp += 1,
                    FrameKind::WrongBox | FrameKind::Absent => fp += 1,
                }
                i += 1;
            }
            points.push(point(f64::from(score), tp, fp, positives));
        }
        if frames.last().is_none_or(|f| f.0 > 0.0) {
            points.push(point(0.0, tp, fp, positives));
        }
        Ok(Self {
            frames: frames.len(),
            positives,
            iou_threshold,
            points,
        })
    }

    /// The recall at threshold 0, where every frame is called present: the share of person frames
    /// whose box has IoU ≥ the threshold whatever the presence score. No threshold recalls more,
    /// so it bounds the curve from the side of localisation, as the presence head cannot.
    pub fn localised(&self) -> f64 {
        self.points.last().map_or(0.0, |p| p.recall)
    }

    /// The maximum F1 over the points; among equal maxima, the one at the highest threshold.
    pub fn peak_f1(&self) -> PeakF1 {
        let mut best = &self.points[0];
        for p in &self.points[1..] {
            if p.f1 > best.f1 {
                best = p;
            }
        }
        PeakF1 {
            f1: best.f1,
            threshold: best.threshold,
            precision: best.precision,
            recall: best.recall,
        }
    }

    /// Average precision with all-point interpolation (PASCAL VOC 2010 and later): the area under
    /// the precision envelope p̂(r) = max over r' ≥ r of p(r'), summed over every recall step.
    /// Recall levels never reached (frames whose box is never right) add nothing, as in VOC.
    /// COCO samples the same envelope at 101 recall levels instead of at every step.
    pub fn average_precision(&self) -> f64 {
        let mut envelope = 0.0_f64;
        let mut ap = 0.0;
        for w in self.points.windows(2).rev() {
            envelope = envelope.max(w[1].precision);
            ap += (w[1].recall - w[0].recall) * envelope;
        }
        ap
    }

    /// A copy with at most `max_points` points (at least 3) for plotting and storage: keeps the
    /// two endpoints, the peak-F1 point and points evenly spaced in index between them.
    pub fn thinned(&self, max_points: usize) -> Self {
        let n = self.points.len();
        let max_points = max_points.max(3);
        if n <= max_points {
            return self.clone();
        }
        let peak = self
            .points
            .iter()
            .enumerate()
            .fold(0, |b, (i, p)| if p.f1 > self.points[b].f1 { i } else { b });
        let mut keep: Vec<usize> = (0..max_points - 1)
            .map(|k| k * (n - 1) / (max_points - 2))
            .collect();
        keep.push(peak);
        keep.sort_unstable();
        keep.dedup();
        Self {
            frames: self.frames,
            positives: self.positives,
            iou_threshold: self.iou_threshold,
            points: keep.into_iter().map(|i| self.points[i]).collect(),
        }
    }
}

fn point(threshold: f64, tp: usize, fp: usize, positives: usize) -> PrPoint {
    let fn_ = positives - tp;
    let ratio = |num: usize, den: usize, empty: f64| {
        if den == 0 {
            empty
        } else {
            num as f64 / den as f64
        }
    };
    PrPoint {
        threshold,
        tp,
        fp,
        fn_,
        precision: ratio(tp, tp + fp, 1.0),
        recall: ratio(tp, positives, 0.0),
        f1: ratio(2 * tp, 2 * tp + fp + fn_, 0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BOX: [f32; 4] = [0.2, 0.2, 0.6, 0.8];
    /// The box shifted right by half its width: IoU with BOX is 1/3.
    const HALF_OFF: [f32; 4] = [0.4, 0.2, 0.8, 0.8];

    fn present(score: f32, bbox: [f32; 4]) -> (Prediction, Truth) {
        (
            Prediction { score, bbox },
            Truth {
                present: true,
                bbox: BOX,
            },
        )
    }
    fn absent(score: f32) -> (Prediction, Truth) {
        (
            Prediction { score, bbox: BOX },
            Truth {
                present: false,
                bbox: [0.0; 4],
            },
        )
    }
    fn curve(frames: &[(Prediction, Truth)]) -> PrCurve {
        let (p, t): (Vec<_>, Vec<_>) = frames.iter().copied().unzip();
        PrCurve::compute("test", &p, &t).unwrap()
    }

    #[test]
    fn localised_share_counts_boxes_not_scores() {
        // Three of four person frames boxed (one of them with a score of 0), one box off by half
        // its width; the absent frames do not count.
        let c = curve(&[
            present(0.9, BOX),
            present(0.0, BOX),
            present(0.4, BOX),
            present(0.8, HALF_OFF),
            absent(0.95),
            absent(0.1),
        ]);
        assert_eq!(c.localised(), 0.75);
        // No point of the curve recalls more.
        assert!(c.points.iter().all(|p| p.recall <= c.localised()));
    }

    #[test]
    fn perfect_detector_has_peak_f1_one_and_ap_one() {
        let frames = [
            present(0.9, BOX),
            present(0.8, BOX),
            absent(0.1),
            present(0.7, BOX),
            absent(0.3),
        ];
        let c = curve(&frames);
        let peak = c.peak_f1();
        assert_eq!(peak.f1, 1.0);
        assert_eq!((peak.precision, peak.recall), (1.0, 1.0));
        // Any threshold in (0.3, 0.7] separates; the highest reaching F1 = 1 is the lowest present score.
        assert_eq!(peak.threshold, f64::from(0.7_f32));
        assert_eq!(c.average_precision(), 1.0);
    }

    #[test]
    fn always_wrong_detector_has_f1_zero() {
        // Confident on absent frames, silent on present ones, and its boxes miss.
        let frames = [absent(0.9), absent(0.8), present(0.1, [0.7, 0.0, 0.9, 0.1])];
        let c = curve(&frames);
        assert_eq!(c.peak_f1().f1, 0.0);
        assert_eq!(c.average_precision(), 0.0);
        assert!(c.points.iter().all(|p| p.tp == 0 && p.fn_ == 1));
    }

    #[test]
    fn endpoints_bracket_the_sweep() {
        let c = curve(&[present(0.6, BOX), absent(0.4)]);
        let first = c.points[0];
        assert!(first.threshold > 1.0);
        assert_eq!((first.tp, first.fp, first.fn_), (0, 0, 1));
        assert_eq!((first.precision, first.recall, first.f1), (1.0, 0.0, 0.0));
        let last = *c.points.last().unwrap();
        assert_eq!(last.threshold, 0.0);
        assert_eq!((last.tp, last.fp, last.fn_), (1, 1, 0));
        assert_eq!(last.precision, 0.5);
        // Thresholds: above 1, 0.6, 0.4, 0.
        assert_eq!(c.points.len(), 4);
        // A score of exactly 0 is its own threshold; no duplicate endpoint.
        let c = curve(&[present(0.6, BOX), absent(0.0)]);
        assert_eq!(c.points.len(), 3);
        assert_eq!(c.points[2].threshold, 0.0);
    }

    #[test]
    fn tied_scores_are_one_threshold() {
        // Three frames at 0.5: two hits and an absent frame enter together.
        let frames = [
            present(0.5, BOX),
            absent(0.5),
            present(0.5, BOX),
            present(0.9, BOX),
            absent(0.2),
        ];
        let c = curve(&frames);
        let thresholds: Vec<f64> = c.points.iter().map(|p| p.threshold).collect();
        assert_eq!(
            thresholds,
            vec![
                NO_PREDICTION_THRESHOLD,
                f64::from(0.9_f32),
                0.5,
                f64::from(0.2_f32),
                0.0
            ]
        );
        let at_half = c.points[2];
        assert_eq!((at_half.tp, at_half.fp, at_half.fn_), (3, 1, 0));
        assert_eq!(at_half.precision, 0.75);
        assert_eq!(at_half.recall, 1.0);
        // F1 = 2·3 / (2·3 + 1 + 0) = 6/7, above F1 at 0.9 (2/(2+3) = 0.4).
        assert_eq!(c.peak_f1().f1, 6.0 / 7.0);
        // Envelope: precision 1 up to recall 1/3, then 0.75 to recall 1: AP = 1/3 + 0.75·2/3.
        assert!((c.average_precision() - (1.0 / 3.0 + 0.5)).abs() < 1e-12);
    }

    #[test]
    fn wrong_box_counts_as_false_positive_and_false_negative() {
        let frames = [present(0.9, HALF_OFF), present(0.8, BOX)];
        let c = curve(&frames);
        let p = c.points[1]; // threshold 0.9: the wrong box alone
        assert_eq!((p.tp, p.fp, p.fn_), (0, 1, 2));
        let p = c.points[2]; // threshold 0.8: both
        assert_eq!((p.tp, p.fp, p.fn_), (1, 1, 1));
        assert_eq!((p.precision, p.recall), (0.5, 0.5));
        // Recall never reaches 1, so AP stops at 1/2 · 1/2.
        assert_eq!(c.average_precision(), 0.25);
        // At IoU 0.3 the half-offset box (IoU 1/3) counts: a perfect detector.
        let (pr, tr): (Vec<_>, Vec<_>) = frames.iter().copied().unzip();
        let c = PrCurve::compute_at_iou("t", &pr, &tr, 0.3).unwrap();
        assert_eq!(c.peak_f1().f1, 1.0);
    }

    #[test]
    fn no_present_frame_gives_zero_not_nan() {
        let c = curve(&[absent(0.9), absent(0.1)]);
        assert_eq!(c.positives, 0);
        assert!(c.points.iter().all(|p| p.recall == 0.0 && p.f1 == 0.0));
        assert_eq!(c.points[1].precision, 0.0);
        assert_eq!(c.peak_f1().f1, 0.0);
        assert_eq!(c.average_precision(), 0.0);
    }

    #[test]
    fn empty_set_gives_the_two_endpoints() {
        let c = PrCurve::compute("empty", &[], &[]).unwrap();
        assert_eq!(c.frames, 0);
        assert_eq!(c.points.len(), 2);
        for p in &c.points {
            assert_eq!((p.tp, p.fp, p.fn_), (0, 0, 0));
            assert_eq!((p.precision, p.recall, p.f1), (1.0, 0.0, 0.0));
        }
        assert_eq!(c.peak_f1().f1, 0.0);
        assert_eq!(c.peak_f1().threshold, NO_PREDICTION_THRESHOLD);
        assert_eq!(c.average_precision(), 0.0);
    }

    #[test]
    fn thinning_keeps_endpoints_and_peak() {
        let frames: Vec<_> = (0..1000)
            .map(|i| {
                let s = i as f32 / 1000.0;
                if i % 3 == 0 {
                    absent(s)
                } else {
                    present(s, BOX)
                }
            })
            .collect();
        let c = curve(&frames);
        let t = c.thinned(50);
        assert!(t.points.len() <= 50);
        assert_eq!(t.points[0], c.points[0]);
        assert_eq!(t.points.last(), c.points.last());
        assert_eq!(t.peak_f1(), c.peak_f1());
        assert!(t.points.windows(2).all(|w| w[0].threshold > w[1].threshold));
    }
}
