//! Per-frame matching of a prediction against its label (DESIGN.md §8) and box overlap (IoU).
//!
//! One frame holds at most one person and the model outputs one box, so matching is per frame:
//! a frame predicted present (score ≥ threshold) is a true positive only if a person is present and
//! the IoU of the predicted and labelled boxes is at least [`IOU_THRESHOLD`]; any other frame
//! predicted present is a false positive. A present frame that is not a true positive is a false
//! negative. So a present frame predicted present with IoU below the threshold counts as **both** a
//! false positive (a wrong box was reported) and a false negative (the person was missed), as in
//! VOC/COCO detection matching.

use serde::{Deserialize, Serialize};

use crate::error::EvalError;

/// The IoU a predicted box needs with the labelled box to count as a detection (paper §V).
pub const IOU_THRESHOLD: f64 = 0.5;

pub use uavsafe_data::prediction::{BBox, Prediction};

/// The label of one frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    /// Whether a person is in the frame.
    pub present: bool,
    /// Labelled box; only read when `present`.
    pub bbox: BBox,
}

/// What a frame contributes once it is predicted present.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FrameKind {
    /// Person present and predicted box overlaps enough: TP when predicted, FN otherwise.
    Hit,
    /// Person present but the box is wrong: FP and FN when predicted, FN otherwise.
    WrongBox,
    /// No person: FP when predicted, nothing otherwise.
    Absent,
}

/// Intersection over union of two boxes (x1, y1, x2, y2). An unordered box has zero area;
/// two boxes of zero area have IoU 0.
pub fn iou(a: BBox, b: BBox) -> f64 {
    let [ax1, ay1, ax2, ay2] = a.map(f64::from);
    let [bx1, by1, bx2, by2] = b.map(f64::from);
    let area = |x1: f64, y1: f64, x2: f64, y2: f64| (x2 - x1).max(0.0) * (y2 - y1).max(0.0);
    let inter = area(ax1.max(bx1), ay1.max(by1), ax2.min(bx2), ay2.min(by2));
    let union = area(ax1, ay1, ax2, ay2) + area(bx1, by1, bx2, by2) - inter;
    if union > 0.0 { inter / union } else { 0.0 }
}

/// Classifies one frame for the given IoU threshold.
pub fn frame_kind(prediction: &Prediction, truth: &Truth, iou_threshold: f64) -> FrameKind {
    if !truth.present {
        FrameKind::Absent
    } else if iou(prediction.bbox, truth.bbox) >= iou_threshold {
        FrameKind::Hit
    } else {
        FrameKind::WrongBox
    }
}

/// Checks that predictions and labels pair up and hold valid numbers; `context` names the set in
/// error messages (e.g. the fold).
pub fn validate(
    context: &str,
    predictions: &[Prediction],
    truths: &[Truth],
) -> Result<(), EvalError> {
    if predictions.len() != truths.len() {
        return Err(EvalError::LengthMismatch {
            context: context.to_owned(),
            predictions: predictions.len(),
            labels: truths.len(),
        });
    }
    for (frame, (p, t)) in predictions.iter().zip(truths).enumerate() {
        if !(0.0..=1.0).contains(&p.score) {
            return Err(EvalError::InvalidScore {
                context: context.to_owned(),
                frame,
                score: p.score,
            });
        }
        if p.bbox.iter().any(|v| !v.is_finite()) {
            return Err(EvalError::InvalidBox {
                context: context.to_owned(),
                frame,
                which: "predicted",
                bbox: p.bbox,
                order: "",
            });
        }
        let [x1, y1, x2, y2] = t.bbox;
        if t.present
            && !(x1.is_finite()
                && y1.is_finite()
                && x1 <= x2
                && y1 <= y2
                && x2.is_finite()
                && y2.is_finite())
        {
            return Err(EvalError::InvalidBox {
                context: context.to_owned(),
                frame,
                which: "labelled",
                bbox: t.bbox,
                order: ", with x1 <= x2 and y1 <= y2",
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_squares_offset_by_half_have_iou_one_third() {
        // Overlap 0.5, union 1 + 1 - 0.5 = 1.5.
        let v = iou([0.0, 0.0, 1.0, 1.0], [0.5, 0.0, 1.5, 1.0]);
        assert!((v - 1.0 / 3.0).abs() < 1e-12, "{v}");
        // Offset along both axes: overlap 0.25, union 1.75.
        let v = iou([0.0, 0.0, 1.0, 1.0], [0.5, 0.5, 1.5, 1.5]);
        assert!((v - 0.25 / 1.75).abs() < 1e-12, "{v}");
    }

    #[test]
    fn iou_is_one_for_equal_boxes_zero_for_disjoint_or_touching_and_symmetric() {
        let a = [0.1, 0.2, 0.4, 0.8];
        assert_eq!(iou(a, a), 1.0);
        assert_eq!(iou(a, [0.4, 0.2, 0.6, 0.8]), 0.0);
        assert_eq!(iou(a, [0.5, 0.5, 0.6, 0.6]), 0.0);
        let b = [0.2, 0.1, 0.5, 0.5];
        assert_eq!(iou(a, b), iou(b, a));
        // A box inside another: IoU = inner area / outer area.
        let v = iou([0.0, 0.0, 1.0, 1.0], [0.25, 0.25, 0.75, 0.75]);
        assert!((v - 0.25).abs() < 1e-12);
    }

    #[test]
    fn degenerate_and_unordered_boxes_give_zero_not_nan() {
        assert_eq!(iou([0.3, 0.3, 0.3, 0.3], [0.3, 0.3, 0.3, 0.3]), 0.0);
        assert_eq!(iou([0.6, 0.6, 0.2, 0.2], [0.2, 0.2, 0.6, 0.6]), 0.0);
    }

    #[test]
    fn wrong_box_on_present_frame_is_its_own_kind() {
        let t = Truth {
            present: true,
            bbox: [0.0, 0.0, 0.5, 0.5],
        };
        let good = Prediction {
            score: 0.9,
            bbox: [0.0, 0.0, 0.5, 0.5],
        };
        let bad = Prediction {
            score: 0.9,
            bbox: [0.25, 0.0, 0.75, 0.5],
        }; // IoU 1/3
        assert_eq!(frame_kind(&good, &t, IOU_THRESHOLD), FrameKind::Hit);
        assert_eq!(frame_kind(&bad, &t, IOU_THRESHOLD), FrameKind::WrongBox);
        let absent = Truth {
            present: false,
            bbox: [0.0; 4],
        };
        assert_eq!(frame_kind(&good, &absent, IOU_THRESHOLD), FrameKind::Absent);
    }

    #[test]
    fn invalid_inputs_name_the_frame() {
        let t = [Truth {
            present: true,
            bbox: [0.0, 0.0, 0.5, 0.5],
        }; 2];
        let mut p = [Prediction {
            score: 0.5,
            bbox: [0.0, 0.0, 0.5, 0.5],
        }; 2];
        assert!(validate("f", &p, &t).is_ok());
        let e = validate("fold-a", &p[..1], &t).unwrap_err().to_string();
        assert!(
            e.contains("fold-a") && e.contains("1 predictions but 2 labels"),
            "{e}"
        );
        p[1].score = f32::NAN;
        let e = validate("fold-a", &p, &t).unwrap_err().to_string();
        assert!(e.contains("frame 1") && e.contains("[0, 1]"), "{e}");
        p[1].score = 1.5;
        assert!(validate("f", &p, &t).is_err());
        p[1].score = 0.5;
        p[0].bbox[2] = f32::INFINITY;
        let e = validate("f", &p, &t).unwrap_err().to_string();
        assert!(e.contains("frame 0") && e.contains("predicted"), "{e}");
        p[0].bbox[2] = 0.5;
        let mut t2 = t;
        t2[1].bbox = [0.6, 0.0, 0.5, 0.5];
        let e = validate("f", &p, &t2).unwrap_err().to_string();
        assert!(e.contains("frame 1") && e.contains("labelled"), "{e}");
        // An absent frame's box is not read.
        t2[1].present = false;
        assert!(validate("f", &p, &t2).is_ok());
    }
}
