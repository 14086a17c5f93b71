//! Peer check against scikit-learn's `precision_recall_curve` and `average_precision_score`.
//!
//! With every predicted box equal to its label, detection at IoU 0.5 reduces to ranking frames by
//! presence score, which scikit-learn computes independently. Needs UAVSAFE_PYTHON with
//! scikit-learn (.ci/requirements.txt).

use std::fmt::Write as _;
use std::process::Command;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use uavsafe_eval::{PrCurve, Prediction, Truth};

const PEER: &str = r#"
import sys, json
import numpy as np
from sklearn.metrics import precision_recall_curve, average_precision_score
d = np.loadtxt(sys.argv[1], delimiter=",", ndmin=2)
y, s = d[:, 0].astype(int), d[:, 1]
p, r, t = precision_recall_curve(y, s)
print(json.dumps({"precision": p[:-1].tolist(), "recall": r[:-1].tolist(),
                  "thresholds": t.tolist(), "ap_step": float(average_precision_score(y, s))}))
"#;

#[test]
fn pr_points_and_ap_match_scikit_learn() {
    let Ok(python) = std::env::var("UAVSAFE_PYTHON") else {
        println!("skipped: UAVSAFE_PYTHON not set");
        return;
    };
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let (mut preds, mut truths) = (Vec::new(), Vec::new());
    let mut csv = String::new();
    for _ in 0..500 {
        let present = rng.random_bool(0.4);
        // Informative but imperfect scores, rounded to 0.01 so that ties occur.
        let raw: f32 = rng.random_range(0.0..0.7) + if present { 0.3 } else { 0.0 };
        let score = (raw * 100.0).round() / 100.0;
        let bbox = [0.3, 0.1, 0.6, 0.9];
        preds.push(Prediction { score, bbox });
        truths.push(Truth { present, bbox });
        let _ = writeln!(csv, "{},{}", u8::from(present), score);
    }
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("frames.csv");
    std::fs::write(&data, csv).unwrap();
    let out = Command::new(&python)
        .args(["-c", PEER])
        .arg(&data)
        .output()
        .expect("run UAVSAFE_PYTHON");
    assert!(
        out.status.success(),
        "peer failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let peer: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let floats = |k: &str| -> Vec<f64> {
        peer[k]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    };
    let (pp, pr, pt) = (floats("precision"), floats("recall"), floats("thresholds"));

    let curve = PrCurve::compute("peer", &preds, &truths).unwrap();
    // Ours: decreasing thresholds between the two endpoints; sklearn: increasing, one per score.
    let inner: Vec<_> = curve
        .points
        .iter()
        .filter(|p| p.threshold <= 1.0 && pt.iter().any(|t| (*t - p.threshold).abs() < 1e-6))
        .collect();
    assert_eq!(inner.len(), pt.len(), "one point per distinct score");
    for (ours, i) in inner.iter().zip((0..pt.len()).rev()) {
        assert!((ours.threshold - pt[i]).abs() < 1e-6);
        assert!(
            (ours.precision - pp[i]).abs() < 1e-12,
            "precision at {}",
            pt[i]
        );
        assert!((ours.recall - pr[i]).abs() < 1e-12, "recall at {}", pt[i]);
    }
    let peer_peak = pp
        .iter()
        .zip(&pr)
        .map(|(p, r)| {
            if p + r > 0.0 {
                2.0 * p * r / (p + r)
            } else {
                0.0
            }
        })
        .fold(0.0, f64::max);
    assert!((curve.peak_f1().f1 - peer_peak).abs() < 1e-12);
    // sklearn's AP sums raw precision over recall steps; the VOC envelope is never below it, and
    // equals it once precision is made monotone.
    let ap_step = peer["ap_step"].as_f64().unwrap();
    let ap = curve.average_precision();
    assert!(ap >= ap_step - 1e-12, "{ap} < {ap_step}");
    // Index i runs from high recall to low: the envelope at i is the best precision at or above
    // its recall, i.e. over indices 0..=i.
    let ap_env: f64 = (0..pt.len())
        .map(|i| {
            let next = pr.get(i + 1).copied().unwrap_or(0.0);
            (pr[i] - next) * pp[..=i].iter().copied().fold(0.0, f64::max)
        })
        .sum();
    assert!((ap - ap_env).abs() < 1e-12, "{ap} vs {ap_env}");
}
