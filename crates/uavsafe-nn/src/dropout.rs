//! Modality dropout, the one mechanism behind BlackIn (Nobis et al. 2019) and SAUL (paper
//! Algorithm 1): a schedule maps each epoch of a training phase to a zeroing probability per
//! modality (RGB, DVS, radar); each training sample then loses each whole modality (RGB = channels
//! 0–2, DVS = 3–4, radar = 5) independently with that probability. The zeros are written into the
//! input tensor itself, so the cross-fusion highway (channels 3–5) sees the same zeros as the
//! backbone.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{NnError, Result};

/// Channel ranges of the three modalities in T (RGB, DVS, radar): the data crate's, which builds T.
pub use uavsafe_data::tensor::MODALITY_CHANNELS;

/// Probabilities p = (RGB, DVS, radar) of BlackIn as trained in the paper.
pub const BLACKIN_P: [f32; 3] = [0.3, 0.09, 0.0];
/// SAUL's p_a, the first half of each phase.
pub const SAUL_P_A: [f32; 3] = [0.7, 0.2, 0.0];
/// SAUL's p_b, the second half of each phase.
pub const SAUL_P_B: [f32; 3] = [0.1, 0.0, 0.0];

/// Probabilities `p` for the part `from..to` of a training phase, as fractions of the phase's
/// optimizer steps (0 = its first step, 1 = the end). Fractions rather than epochs, so that a
/// phase of any length, even a single epoch, goes through every stage of its curriculum.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stage {
    /// Where the stage starts, as a fraction of the phase in [0, 1].
    pub from: f32,
    /// Where it ends (exclusive), as a fraction of the phase in [0, 1].
    pub to: f32,
    /// Zeroing probability of (RGB, DVS, radar).
    pub p: [f32; 3],
}

/// A schedule for one phase. Parts of a phase that no stage covers use p = 0.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DropoutSchedule {
    /// Non-overlapping stages.
    pub stages: Vec<Stage>,
}

impl DropoutSchedule {
    /// One probability vector for the whole phase.
    pub fn constant(p: [f32; 3]) -> Self {
        DropoutSchedule {
            stages: vec![Stage {
                from: 0.0,
                to: 1.0,
                p,
            }],
        }
    }

    /// `first` for the first half of the phase, `second` for the rest (paper Algorithm 1).
    pub fn halves(first: [f32; 3], second: [f32; 3]) -> Self {
        DropoutSchedule {
            stages: vec![
                Stage {
                    from: 0.0,
                    to: 0.5,
                    p: first,
                },
                Stage {
                    from: 0.5,
                    to: 1.0,
                    p: second,
                },
            ],
        }
    }

    /// The probabilities in force at `progress`, the fraction of the phase done before a step.
    pub fn probabilities(&self, progress: f32) -> [f32; 3] {
        let x = progress.clamp(0.0, 1.0);
        self.stages
            .iter()
            .find(|s| x >= s.from && (x < s.to || (s.to >= 1.0 && x >= 1.0)))
            .map_or([0.0; 3], |s| s.p)
    }

    /// The probabilities of step `step` (0-based) of a phase of `steps` steps.
    pub fn at_step(&self, step: usize, steps: usize) -> [f32; 3] {
        self.probabilities(step as f32 / steps.max(1) as f32)
    }

    /// Probabilities in [0, 1], fractions in [0, 1], stages not empty and not overlapping.
    pub fn validate(&self, what: &str) -> Result<()> {
        for (i, s) in self.stages.iter().enumerate() {
            if !(0.0..=1.0).contains(&s.from) || !(0.0..=1.0).contains(&s.to) || s.from >= s.to {
                return Err(NnError::Config(format!(
                    "{what} stage {i}: need 0 <= from < to <= 1 (fractions of the phase), got from {} to {}",
                    s.from, s.to
                )));
            }
            if let Some(p) = s.p.iter().find(|p| !(0.0..=1.0).contains(*p)) {
                return Err(NnError::Config(format!(
                    "{what} stage {i}: probability {p} is not in [0, 1]"
                )));
            }
            for (j, t) in self.stages.iter().enumerate().skip(i + 1) {
                if s.from < t.to && t.from < s.to {
                    return Err(NnError::Config(format!(
                        "{what}: stages {i} and {j} overlap"
                    )));
                }
            }
        }
        Ok(())
    }
}

/// Which dropout curriculum a training run uses.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Curriculum {
    /// No modality dropout.
    None,
    /// BlackIn: fixed p = (0.3, 0.09, 0) in both phases.
    #[serde(rename = "blackin")]
    BlackIn,
    /// SAUL: p_a = (0.7, 0.2, 0) for the first half of each phase's steps, then p_b = (0.1, 0, 0).
    #[default]
    Saul,
    /// User schedules, one per phase.
    Custom {
        /// Phase 1 (box regression).
        box_phase: DropoutSchedule,
        /// Phase 2 (presence).
        presence_phase: DropoutSchedule,
    },
}

impl Curriculum {
    /// The schedule of phase `presence` (false = box phase).
    pub fn schedule(&self, presence: bool) -> DropoutSchedule {
        match self {
            Curriculum::None => DropoutSchedule::default(),
            Curriculum::BlackIn => DropoutSchedule::constant(BLACKIN_P),
            Curriculum::Saul => DropoutSchedule::halves(SAUL_P_A, SAUL_P_B),
            Curriculum::Custom {
                box_phase,
                presence_phase,
            } => {
                if presence {
                    presence_phase.clone()
                } else {
                    box_phase.clone()
                }
            }
        }
    }

    /// Checks custom schedules.
    pub fn validate(&self) -> Result<()> {
        if let Curriculum::Custom {
            box_phase,
            presence_phase,
        } = self
        {
            box_phase.validate("curriculum.custom.box_phase")?;
            presence_phase.validate("curriculum.custom.presence_phase")?;
        }
        Ok(())
    }
}

/// Zeroes modality `m` (0 = RGB, 1 = DVS, 2 = radar) of one CHW sample of 6 planes of `plane`
/// values: what a dropped or failed sensor looks like to the network.
pub fn zero(sample: &mut [f32], plane: usize, m: usize) {
    let range = &MODALITY_CHANNELS[m];
    sample[range.start * plane..range.end * plane].fill(0.0);
}

/// Zeroes whole modalities of the `n` samples in `batch` (`n × 6 × plane`, CHW per sample) with
/// probabilities `p`. Draws exactly three numbers per sample, whatever `p`, so the RNG stream does
/// not depend on the schedule. Returns, per sample, which modalities were zeroed.
pub fn apply(batch: &mut [f32], plane: usize, p: [f32; 3], rng: &mut ChaCha8Rng) -> Vec<[bool; 3]> {
    let per_sample = 6 * plane;
    batch
        .chunks_mut(per_sample)
        .map(|sample| {
            let mut dropped = [false; 3];
            for m in 0..MODALITY_CHANNELS.len() {
                let u: f32 = rng.random();
                if u < p[m] {
                    dropped[m] = true;
                    zero(sample, plane, m);
                }
            }
            dropped
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn saul_halves_each_phase_as_in_the_paper() {
        // Paper §V: p_a for the first 150 of 300 box epochs and the first 20 of 40 presence epochs.
        let steps_per_epoch = 7;
        let s = Curriculum::Saul.schedule(false);
        let n = 300 * steps_per_epoch;
        assert_eq!(s.at_step(0, n), SAUL_P_A);
        assert_eq!(s.at_step(150 * steps_per_epoch - 1, n), SAUL_P_A);
        assert_eq!(s.at_step(150 * steps_per_epoch, n), SAUL_P_B);
        assert_eq!(s.at_step(n - 1, n), SAUL_P_B);
        let s = Curriculum::Saul.schedule(true);
        let n = 40 * steps_per_epoch;
        assert_eq!(s.at_step(20 * steps_per_epoch - 1, n), SAUL_P_A);
        assert_eq!(s.at_step(20 * steps_per_epoch, n), SAUL_P_B);
        let b = Curriculum::BlackIn.schedule(true);
        assert_eq!(b.at_step(0, n), [0.3, 0.09, 0.0]);
        assert_eq!(b.at_step(n - 1, n), [0.3, 0.09, 0.0]);
        assert_eq!(Curriculum::None.schedule(false).at_step(3, 10), [0.0; 3]);
    }

    #[test]
    fn a_one_epoch_phase_still_goes_through_both_saul_stages() {
        // One epoch of 9 steps: steps 0-4 are the first half (p_a), 5-8 the second (p_b).
        let s = Curriculum::Saul.schedule(true);
        let seen: Vec<[f32; 3]> = (0..9).map(|k| s.at_step(k, 9)).collect();
        assert_eq!(seen.iter().filter(|p| **p == SAUL_P_A).count(), 5);
        assert_eq!(seen.iter().filter(|p| **p == SAUL_P_B).count(), 4);
        // A single step is the first stage only: it cannot be split.
        assert_eq!(s.at_step(0, 1), SAUL_P_A);
    }

    #[test]
    fn zeroes_whole_modalities_at_the_configured_rate() {
        let plane = 4;
        let n = 4000;
        let mut batch = vec![1.0f32; n * 6 * plane];
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let dropped = apply(&mut batch, plane, [0.7, 0.2, 0.0], &mut rng);
        for (sample, d) in batch.chunks(6 * plane).zip(&dropped) {
            for (m, r) in MODALITY_CHANNELS.iter().enumerate() {
                let vals = &sample[r.start * plane..r.end * plane];
                let want = if d[m] { 0.0 } else { 1.0 };
                assert!(vals.iter().all(|&v| v == want));
            }
        }
        let rate = |m: usize| dropped.iter().filter(|d| d[m]).count() as f64 / n as f64;
        // Binomial standard deviation at n = 4000 is below 0.008: allow 4 sigma.
        assert!((rate(0) - 0.7).abs() < 0.03, "{}", rate(0));
        assert!((rate(1) - 0.2).abs() < 0.03, "{}", rate(1));
        assert_eq!(rate(2), 0.0);
        // Modalities are drawn independently: both dropped ≈ 0.7 · 0.2.
        let both = dropped.iter().filter(|d| d[0] && d[1]).count() as f64 / n as f64;
        assert!((both - 0.14).abs() < 0.03, "{both}");
    }

    #[test]
    fn rejects_bad_schedules() {
        let bad_p = DropoutSchedule::constant([1.5, 0.0, 0.0]);
        assert!(bad_p.validate("x").is_err());
        let overlap = DropoutSchedule {
            stages: vec![
                Stage {
                    from: 0.0,
                    to: 0.6,
                    p: [0.0; 3],
                },
                Stage {
                    from: 0.5,
                    to: 1.0,
                    p: [0.0; 3],
                },
            ],
        };
        assert!(
            overlap
                .validate("x")
                .unwrap_err()
                .to_string()
                .contains("overlap")
        );
        assert!(
            DropoutSchedule::halves(SAUL_P_A, SAUL_P_B)
                .validate("x")
                .is_ok()
        );
        let epochs_not_fractions = DropoutSchedule {
            stages: vec![Stage {
                from: 0.0,
                to: 150.0,
                p: [0.0; 3],
            }],
        };
        assert!(epochs_not_fractions.validate("x").is_err());
    }
}
