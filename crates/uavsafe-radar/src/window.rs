//! Tapering windows for the range and Doppler FFTs (symmetric, as numpy's `hanning`/`hamming`/`blackman`).

use serde::{Deserialize, Serialize};

/// A window applied before an FFT.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Window {
    /// No tapering.
    Rectangular,
    /// Hann, `0.5 − 0.5 cos(2πn/(N−1))`.
    #[default]
    Hann,
    /// Hamming, `0.54 − 0.46 cos(2πn/(N−1))`.
    Hamming,
    /// Blackman, `0.42 − 0.5 cos(2πn/(N−1)) + 0.08 cos(4πn/(N−1))`.
    Blackman,
}

impl Window {
    /// The `n` coefficients of the window.
    pub fn coefficients(self, n: usize) -> Vec<f32> {
        if n < 2 {
            return vec![1.0; n];
        }
        let d = (n - 1) as f64;
        (0..n)
            .map(|i| {
                let x = std::f64::consts::TAU * i as f64 / d;
                let w = match self {
                    Window::Rectangular => 1.0,
                    Window::Hann => 0.5 - 0.5 * x.cos(),
                    Window::Hamming => 0.54 - 0.46 * x.cos(),
                    Window::Blackman => 0.42 - 0.5 * x.cos() + 0.08 * (2.0 * x).cos(),
                };
                w as f32
            })
            .collect()
    }

    /// Coherent (amplitude) gain `Σw / N`.
    pub fn coherent_gain(self, n: usize) -> f64 {
        self.coefficients(n).iter().map(|&w| w as f64).sum::<f64>() / n as f64
    }

    /// Noise (power) gain `Σw² / N`.
    pub fn noise_gain(self, n: usize) -> f64 {
        self.coefficients(n)
            .iter()
            .map(|&w| (w as f64).powi(2))
            .sum::<f64>()
            / n as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hann_is_symmetric_and_zero_at_the_ends() {
        let w = Window::Hann.coefficients(64);
        assert_eq!(w[0], 0.0);
        assert!(w[63].abs() < 1e-7);
        for i in 0..32 {
            assert!((w[i] - w[63 - i]).abs() < 1e-6);
        }
    }

    #[test]
    fn hann_snr_loss_is_the_textbook_1_76_db() {
        // Processing loss of a Hann window: 10 log10(CG² / NG) → 10 log10(0.25 / 0.375) = −1.76 dB.
        let n = 4096;
        let loss =
            10.0 * (Window::Hann.coherent_gain(n).powi(2) / Window::Hann.noise_gain(n)).log10();
        assert!((loss + 1.76).abs() < 0.01, "{loss}");
        assert_eq!(Window::Rectangular.coherent_gain(8), 1.0);
    }
}
