//! The sweep against the metric's definition (DESIGN.md §8) applied literally at each threshold,
//! on random frames with ties, wrong boxes and absent frames.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use uavsafe_eval::{IOU_THRESHOLD, PrCurve, Prediction, Truth, iou};

fn random_frames(seed: u64, n: usize) -> (Vec<Prediction>, Vec<Truth>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut p, mut t) = (Vec::new(), Vec::new());
    for _ in 0..n {
        let present = rng.random_bool(0.6);
        let x = rng.random_range(0.0..0.5_f32);
        let truth = [x, 0.2, x + 0.3, 0.9];
        // Shift 0..0.3 of a width-0.3 box: IoU from 1 down to 0, around half of them below 0.5.
        let dx = rng.random_range(0.0..0.3_f32);
        // Coarse scores so that many tie.
        let score = rng.random_range(0..=20) as f32 / 20.0;
        p.push(Prediction {
            score,
            bbox: [x + dx, 0.2, x + dx + 0.3, 0.9],
        });
        t.push(Truth {
            present,
            bbox: truth,
        });
    }
    (p, t)
}

#[test]
fn every_point_matches_the_definition_at_its_threshold() {
    for seed in 0..5 {
        let (p, t) = random_frames(seed, 300);
        let c = PrCurve::compute("random", &p, &t).unwrap();
        let mut distinct: Vec<f32> = p.iter().map(|x| x.score).collect();
        distinct.sort_by(|a, b| b.total_cmp(a));
        distinct.dedup();
        // One point per distinct score, the no-prediction endpoint, and threshold 0 when no score is 0.
        let extra = if distinct.last() == Some(&0.0) { 1 } else { 2 };
        assert_eq!(c.points.len(), distinct.len() + extra);
        for pt in &c.points {
            let (mut tp, mut fp, mut fn_) = (0, 0, 0);
            for (pi, ti) in p.iter().zip(&t) {
                let predicted = f64::from(pi.score) >= pt.threshold;
                let hit = ti.present && iou(pi.bbox, ti.bbox) >= IOU_THRESHOLD;
                if predicted && hit {
                    tp += 1;
                } else if predicted {
                    fp += 1;
                }
                if ti.present && !(predicted && hit) {
                    fn_ += 1;
                }
            }
            assert_eq!(
                (pt.tp, pt.fp, pt.fn_),
                (tp, fp, fn_),
                "seed {seed} t {}",
                pt.threshold
            );
            let positives = t.iter().filter(|x| x.present).count();
            assert_eq!(pt.recall, tp as f64 / positives as f64);
            if tp + fp > 0 {
                assert_eq!(pt.precision, tp as f64 / (tp + fp) as f64);
                let (pr, re) = (pt.precision, pt.recall);
                let f1 = if pr + re > 0.0 {
                    2.0 * pr * re / (pr + re)
                } else {
                    0.0
                };
                assert!((pt.f1 - f1).abs() < 1e-12);
            }
        }
        let peak = c.peak_f1();
        assert!(c.points.iter().all(|x| x.f1 <= peak.f1));
        // AP is an area under a precision envelope: bounded by the highest recall reached.
        let ap = c.average_precision();
        let max_recall = c.points.last().unwrap().recall;
        assert!(ap > 0.0 && ap <= max_recall, "{ap} {max_recall}");
    }
}

#[test]
fn frame_order_does_not_change_the_curve() {
    use rand::seq::SliceRandom;
    let (p, t) = random_frames(11, 400);
    let c = PrCurve::compute("in order", &p, &t).unwrap();
    let mut pairs: Vec<_> = p.into_iter().zip(t).collect();
    pairs.shuffle(&mut ChaCha8Rng::seed_from_u64(12));
    let (p, t): (Vec<_>, Vec<_>) = pairs.into_iter().unzip();
    assert_eq!(PrCurve::compute("shuffled", &p, &t).unwrap(), c);
}
