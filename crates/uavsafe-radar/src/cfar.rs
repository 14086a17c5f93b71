//! Cell-averaging CFAR (TI-style guard and training cells, threshold in dB) and its design
//! false-alarm probability.
//!
//! A cell under test (CUT) with power `P` is detected when `P > α · mean(training cells)`, with
//! `α = 10^(threshold_db/10)`. The training cells are `train` cells on each side beyond `guard`
//! guard cells; along range (non-cyclic) a CUT near an edge takes all `2·train` cells from the side
//! that has them (TI's one-sided edge handling), along Doppler the line wraps around, so the noise
//! estimate always averages `2·train` cells. Besides plain cell averaging (CA, mean of both sides),
//! TI's smallest-of (CASO: the smaller of the two sides' means, which keeps a second target in one
//! side's training cells from masking the CUT) and greatest-of (CAGO) variants are offered.

use serde::{Deserialize, Serialize};

/// How the two sides' training cells are combined into the noise estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Averaging {
    /// Mean of all `2·train` cells (CA-CFAR).
    #[default]
    Ca,
    /// The smaller of the two sides' means (CASO-CFAR, TI's default along range).
    Caso,
    /// The greater of the two sides' means (CAGO-CFAR).
    Cago,
}

/// Noise estimate (mean of the training cells, combined per `averaging`) of every cell of `line`,
/// written to `noise` (same length). Where only one side exists (range edges) it is the mean of the
/// `2·train` cells of that side whatever `averaging` says.
///
/// Needs `line.len() >= 2·guard + 3·train` (non-cyclic) or `>= 2·guard + 2·train + 1` (cyclic);
/// see [`line_fits`]. With `train == 0` the noise estimate is 0.
pub fn ca_noise_line(
    line: &[f32],
    guard: usize,
    train: usize,
    cyclic: bool,
    averaging: Averaging,
    noise: &mut [f32],
) {
    let n = line.len();
    debug_assert_eq!(noise.len(), n);
    if train == 0 {
        noise.iter_mut().for_each(|x| *x = 0.0);
        return;
    }
    let mut prefix = Vec::with_capacity(2 * n + 1);
    prefix.push(0f64);
    let copies = if cyclic { 2 } else { 1 };
    for _ in 0..copies {
        for &v in line {
            let last = *prefix.last().unwrap_or(&0.0);
            prefix.push(last + v as f64);
        }
    }
    // Sum of line[a..b] (b exclusive), a < b, indices into the (doubled when cyclic) line.
    let sum = |a: usize, b: usize| prefix[b] - prefix[a];
    let t = train as f64;
    let combine = |l: f64, r: f64| match averaging {
        Averaging::Ca => 0.5 * (l + r),
        Averaging::Caso => l.min(r),
        Averaging::Cago => l.max(r),
    };
    for (i, out) in noise.iter_mut().enumerate() {
        let est = if cyclic {
            // Starts reduced mod n; the doubled prefix covers a run of `train` from any start.
            let a = (i + n - (guard + train) % n) % n;
            let b = (i + guard + 1) % n;
            combine(sum(a, a + train) / t, sum(b, b + train) / t)
        } else if i >= guard + train && i + guard + train < n {
            combine(
                sum(i - guard - train, i - guard) / t,
                sum(i + guard + 1, i + guard + 1 + train) / t,
            )
        } else if i < guard + train {
            sum(i + guard + 1, i + guard + 1 + 2 * train) / (2.0 * t)
        } else {
            sum(i - guard - 2 * train, i - guard) / (2.0 * t)
        };
        *out = est as f32;
    }
}

/// Whether a line of `len` cells holds the CUT, guard and training cells of [`ca_noise_line`].
pub fn line_fits(len: usize, guard: usize, train: usize, cyclic: bool) -> bool {
    if cyclic {
        len > 2 * guard + 2 * train
    } else {
        len >= 2 * guard + 3 * train
    }
}

/// The threshold factor `α = 10^(threshold_db/10)`.
pub fn threshold_factor(threshold_db: f64) -> f64 {
    10f64.powf(threshold_db / 10.0)
}

/// Design false-alarm probability of CA-CFAR on square-law noise integrated non-coherently over
/// `integrated` independent channels, with `n_train` training cells in total and threshold
/// `threshold_db`.
///
/// On noise alone the CUT is `X ~ Gamma(K, 1)` and the training sum `Z ~ Gamma(N·K, 1)` (sums of
/// unit exponentials), so with `s = α/N`,
/// `Pfa = P(X > s·Z) = Σ_{k<K} Γ(NK+k) / (Γ(NK) k!) · s^k / (1+s)^(NK+k)`;
/// for `K = 1` this is the classic `(1 + α/N)^(−N)`.
pub fn ca_cfar_pfa(threshold_db: f64, n_train: usize, integrated: usize) -> f64 {
    let n = n_train as f64;
    let nk = (n_train * integrated) as f64;
    let s = threshold_factor(threshold_db) / n;
    let mut term = (-(nk) * (1.0 + s).ln()).exp();
    let mut total = 0.0;
    for k in 0..integrated {
        total += term;
        term *= (nk + k as f64) / (k as f64 + 1.0) * s / (1.0 + s);
    }
    total
}

/// The threshold (dB) that gives design false-alarm probability `pfa` (inverse of [`ca_cfar_pfa`]).
pub fn ca_cfar_threshold_db(pfa: f64, n_train: usize, integrated: usize) -> f64 {
    let (mut lo, mut hi) = (-20.0f64, 60.0f64);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if ca_cfar_pfa(mid, n_train, integrated) > pfa {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_channel_pfa_is_the_classic_formula() {
        // CA-CFAR, square law, N = 16: Pfa = (1 + α/N)^−N.
        for t in [3.0, 8.0, 12.0] {
            let a = threshold_factor(t);
            let want = (1.0 + a / 16.0f64).powi(-16);
            assert!((ca_cfar_pfa(t, 16, 1) / want - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn threshold_inverts_pfa() {
        let t = ca_cfar_threshold_db(1e-6, 16, 8);
        assert!((ca_cfar_pfa(t, 16, 8) / 1e-6 - 1.0).abs() < 1e-6);
    }

    #[test]
    fn noise_line_interior_edges_and_wrap() {
        let line: Vec<f32> = (0..20).map(|i| i as f32).collect();
        let mut noise = vec![0f32; 20];
        ca_noise_line(&line, 1, 2, false, Averaging::Ca, &mut noise);
        // Interior CUT 10: cells 7, 8 and 12, 13.
        assert_eq!(noise[10], (7 + 8 + 12 + 13) as f32 / 4.0);
        // Left edge CUT 0: right side only, cells 2..=5.
        assert_eq!(noise[0], (2 + 3 + 4 + 5) as f32 / 4.0);
        // Right edge CUT 19: cells 14..=17.
        assert_eq!(noise[19], (14 + 15 + 16 + 17) as f32 / 4.0);
        ca_noise_line(&line, 1, 2, true, Averaging::Ca, &mut noise);
        // Cyclic CUT 0: cells 17, 18 and 2, 3.
        assert_eq!(noise[0], (17 + 18 + 2 + 3) as f32 / 4.0);
        assert_eq!(noise[19], (16 + 17 + 1 + 2) as f32 / 4.0);
        // Smallest-of / greatest-of pick one side's mean in the interior, not at the edges.
        ca_noise_line(&line, 1, 2, false, Averaging::Caso, &mut noise);
        assert_eq!((noise[10], noise[0]), (7.5, 3.5));
        ca_noise_line(&line, 1, 2, false, Averaging::Cago, &mut noise);
        assert_eq!(noise[10], 12.5);
    }
}
