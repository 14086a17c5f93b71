//! [`LatencyStats`]: mean, standard deviation and 99th percentile of per-frame times (the
//! paper's Table III reports mean and std of inference time).

use serde::Serialize;

/// Statistics of a list of durations, milliseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct LatencyStats {
    /// Number of values.
    pub n: usize,
    /// Mean, ms.
    pub mean_ms: f64,
    /// Sample standard deviation (n − 1), ms; 0 for fewer than two values.
    pub std_ms: f64,
    /// 99th percentile (nearest rank: the ⌈0.99·n⌉-th smallest value), ms.
    pub p99_ms: f64,
    /// Largest value, ms.
    pub max_ms: f64,
}

impl LatencyStats {
    /// Statistics of `ms` (any order).
    pub fn of(ms: &[f64]) -> Self {
        let n = ms.len();
        if n == 0 {
            return LatencyStats::default();
        }
        let mean = ms.iter().sum::<f64>() / n as f64;
        let std = if n > 1 {
            (ms.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        let mut s = ms.to_vec();
        s.sort_by(f64::total_cmp);
        let rank = ((0.99 * n as f64).ceil() as usize).clamp(1, n);
        LatencyStats {
            n,
            mean_ms: mean,
            std_ms: std,
            p99_ms: s[rank - 1],
            max_ms: s[n - 1],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_definitions_on_a_hand_made_list() {
        // 1..=100 ms: mean 50.5, sample std sqrt(100·101/12) = 29.011, p99 = 99 (99th of 100).
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        let s = LatencyStats::of(&v);
        assert_eq!(s.n, 100);
        assert!((s.mean_ms - 50.5).abs() < 1e-12);
        assert!((s.std_ms - (100.0f64 * 101.0 / 12.0).sqrt()).abs() < 1e-9);
        assert_eq!((s.p99_ms, s.max_ms), (99.0, 100.0));
        let one = LatencyStats::of(&[3.0]);
        assert_eq!((one.mean_ms, one.std_ms, one.p99_ms), (3.0, 0.0, 3.0));
        assert_eq!(LatencyStats::of(&[]).n, 0);
    }
}
