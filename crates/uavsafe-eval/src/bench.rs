//! Throughput of the PR evaluation, against scikit-learn's `precision_recall_curve` +
//! `average_precision_score` on the same frames (the peer a Python user would pick).

use std::fmt;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::EvalError;
use crate::metrics::{Prediction, Truth};
use crate::pr::PrCurve;

/// Synthetic frames: 60 % present, scores informative but overlapping, a quarter of the boxes
/// off by more than IoU 0.5 allows. Deterministic by `seed`.
pub fn synthetic_frames(n: usize, seed: u64) -> (Vec<Prediction>, Vec<Truth>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let present = rng.random_bool(0.6);
            let x: f32 = rng.random_range(0.0..0.6);
            let bbox = [x, 0.2, x + 0.3, 0.9];
            let dx = if rng.random_bool(0.25) { 0.2 } else { 0.0 };
            let score: f32 = (rng.random_range(0.0..0.7) + if present { 0.3 } else { 0.0 }) as f32;
            (
                Prediction {
                    score,
                    bbox: [x + dx, 0.2, x + dx + 0.3, 0.9],
                },
                Truth { present, bbox },
            )
        })
        .unzip()
}

/// One benchmark result.
#[derive(Clone, Debug, PartialEq)]
pub struct PrBench {
    /// Frames per evaluation.
    pub frames: usize,
    /// Evaluations timed.
    pub repeats: usize,
    /// Our rate: frames evaluated per second (curve + peak F1 + AP).
    pub ours_frames_per_s: f64,
    /// scikit-learn's rate on the same frames (curve + AP), when a Python was given.
    pub peer_frames_per_s: Option<f64>,
}

impl fmt::Display for PrBench {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "PR curve + peak F1 + AP over {} frames (x{}): uavsafe-eval {:.2} M frames/s",
            self.frames,
            self.repeats,
            self.ours_frames_per_s / 1e6
        )?;
        match self.peer_frames_per_s {
            Some(p) => write!(
                f,
                "; scikit-learn precision_recall_curve + average_precision_score {:.2} M frames/s; ratio {:.2}x",
                p / 1e6,
                self.ours_frames_per_s / p
            ),
            None => write!(f, "; scikit-learn peer not run (no Python given)"),
        }
    }
}

/// Times `repeats` evaluations of `frames` synthetic frames, and the same with scikit-learn when
/// `python` (an interpreter with scikit-learn) is given.
pub fn bench_pr(
    frames: usize,
    seed: u64,
    repeats: usize,
    python: Option<&Path>,
) -> Result<PrBench, EvalError> {
    let repeats = repeats.max(1);
    let (p, t) = synthetic_frames(frames, seed);
    let start = Instant::now();
    let mut checksum = 0.0;
    for _ in 0..repeats {
        let c = PrCurve::compute("bench", &p, &t)?;
        checksum += c.peak_f1().f1 + c.average_precision();
    }
    let secs = start.elapsed().as_secs_f64().max(1e-9);
    std::hint::black_box(checksum);
    let ours = (frames * repeats) as f64 / secs;
    let peer = python
        .map(|py| {
            peer_seconds(py, &p, &t, repeats).map(|s| (frames * repeats) as f64 / s.max(1e-9))
        })
        .transpose()?;
    Ok(PrBench {
        frames,
        repeats,
        ours_frames_per_s: ours,
        peer_frames_per_s: peer,
    })
}

const PEER: &str = r#"
import sys, time
import numpy as np
from sklearn.metrics import precision_recall_curve, average_precision_score
d = np.loadtxt(sys.argv[1], delimiter=",", ndmin=2)
y, s = d[:, 0].astype(int), d[:, 1]
repeats = int(sys.argv[2])
t0 = time.perf_counter()
for _ in range(repeats):
    precision_recall_curve(y, s)
    average_precision_score(y, s)
print(time.perf_counter() - t0)
"#;

/// Seconds scikit-learn takes for `repeats` evaluations, timed inside Python (file loading excluded).
/// Its labels are "present and the box hits" (detection reduced to ranking, the same work).
fn peer_seconds(
    python: &Path,
    p: &[Prediction],
    t: &[Truth],
    repeats: usize,
) -> Result<f64, EvalError> {
    let peer_err = |message: String| EvalError::Peer {
        program: python.to_owned(),
        message,
    };
    let mut csv = String::with_capacity(p.len() * 12);
    for (pi, ti) in p.iter().zip(t) {
        let hit = ti.present && crate::metrics::iou(pi.bbox, ti.bbox) >= crate::IOU_THRESHOLD;
        let _ = writeln!(csv, "{},{}", u8::from(hit), pi.score);
    }
    let path: PathBuf =
        std::env::temp_dir().join(format!("uavsafe-eval-bench-{}.csv", std::process::id()));
    std::fs::write(&path, csv).map_err(|source| EvalError::Io {
        path: path.clone(),
        source,
    })?;
    let out = Command::new(python)
        .args(["-c", PEER])
        .arg(&path)
        .arg(repeats.to_string())
        .output();
    let _ = std::fs::remove_file(&path);
    let out = out.map_err(|e| peer_err(e.to_string()))?;
    if !out.status.success() {
        return Err(peer_err(String::from_utf8_lossy(&out.stderr).into_owned()));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    text.trim()
        .parse::<f64>()
        .map_err(|_| peer_err(format!("expected elapsed seconds on stdout, got {text:?}")))
}

/// Times a paired block bootstrap of `arms` arms × `seeds` seeds on `frames` synthetic frames
/// (recordings of 600 frames, default blocks of 30) with `resamples` resamples; returns the
/// seconds it took and the (arm, seed, frame) visits per second over all resamples.
pub fn bench_bootstrap(
    frames: usize,
    arms: usize,
    seeds: usize,
    resamples: usize,
) -> Result<(f64, f64), EvalError> {
    let (_, truths) = synthetic_frames(frames, 0);
    let runs: Vec<Vec<Prediction>> = (0..arms * seeds)
        .map(|k| synthetic_frames(frames, 1 + k as u64).0)
        .collect();
    let arm_list: Vec<crate::bootstrap::Arm<'_>> = (0..arms)
        .map(|a| crate::bootstrap::Arm {
            name: format!("arm {a}"),
            seeds: (0..seeds).map(|s| runs[a * seeds + s].as_slice()).collect(),
        })
        .collect();
    let recordings: Vec<usize> = (0..frames).map(|i| i / 600).collect();
    let config = crate::bootstrap::BootstrapConfig {
        resamples,
        ..Default::default()
    };
    let start = Instant::now();
    let r = crate::bootstrap::bootstrap("bench", &truths, &recordings, &arm_list, &config)?;
    let secs = start.elapsed().as_secs_f64().max(1e-9);
    std::hint::black_box(r);
    Ok((secs, (arms * seeds * frames * resamples) as f64 / secs))
}
