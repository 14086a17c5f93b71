//! Aggregation over seeds or folds (mean, sample standard deviation, n) and relative gains.

use serde::{Deserialize, Serialize};

use crate::error::EvalError;

/// Mean and sample standard deviation of `n` values.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeanStd {
    /// Arithmetic mean.
    pub mean: f64,
    /// Sample standard deviation (divisor n − 1); 0 when n = 1, where it is undefined: read it
    /// together with `n`.
    pub std: f64,
    /// Number of values.
    pub n: usize,
}

impl MeanStd {
    /// Aggregates `values`; `what` names them in error messages. Fails on no values or a value
    /// that is not finite.
    pub fn from_samples(what: &str, values: &[f64]) -> Result<Self, EvalError> {
        if values.is_empty() {
            return Err(EvalError::NoSamples {
                what: what.to_owned(),
            });
        }
        if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(EvalError::NonFiniteSample {
                what: what.to_owned(),
                index,
                value,
            });
        }
        let n = values.len();
        let mean = values.iter().sum::<f64>() / n as f64;
        let std = if n > 1 {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        Ok(Self { mean, std, n })
    }
}

/// Relative gain of `a` over `b` in percent, 100·(a − b)/b; `None` when `b` is 0 or either is not
/// finite (no meaningful ratio).
pub fn relative_gain_pct(a: f64, b: f64) -> Option<f64> {
    let g = 100.0 * (a - b) / b;
    (b != 0.0 && g.is_finite()).then_some(g)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_sample_std_of_known_values() {
        // 2, 4, 4, 4, 5, 5, 7, 9: mean 5, sum of squared deviations 32, sample variance 32/7.
        let m = MeanStd::from_samples("x", &[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]).unwrap();
        assert_eq!(m.mean, 5.0);
        assert!((m.std - (32.0_f64 / 7.0).sqrt()).abs() < 1e-12);
        assert_eq!(m.n, 8);
    }

    #[test]
    fn one_value_has_zero_std_and_none_is_an_error() {
        assert_eq!(
            MeanStd::from_samples("x", &[0.7]).unwrap(),
            MeanStd {
                mean: 0.7,
                std: 0.0,
                n: 1
            }
        );
        let e = MeanStd::from_samples("peak F1 of saul/all", &[]).unwrap_err();
        assert!(e.to_string().contains("peak F1 of saul/all"));
        let e = MeanStd::from_samples("x", &[0.5, f64::NAN]).unwrap_err();
        assert!(e.to_string().contains("sample 1"));
    }

    #[test]
    fn relative_gain_in_percent() {
        assert!((relative_gain_pct(0.69, 0.6).unwrap() - 15.0).abs() < 1e-9);
        assert!((relative_gain_pct(0.5, 0.8).unwrap() + 37.5).abs() < 1e-9);
        assert_eq!(relative_gain_pct(0.5, 0.0), None);
        assert_eq!(relative_gain_pct(0.0, 0.0), None);
    }
}
