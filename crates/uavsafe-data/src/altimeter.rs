//! Drone altitude over time: linear interpolation of the altimeter samples to any timestamp.

use crate::tables::AltitudeSample;

/// Altimeter samples in time order, interpolated linearly between neighbours.
///
/// Before the first sample the first height is held, after the last the last one; across a gap
/// (see [`Altimeter::gaps`]) the interpolation is still linear. With no samples at all the height is
/// unknown (`None`).
#[derive(Debug, Clone, Default)]
pub struct Altimeter {
    samples: Vec<AltitudeSample>,
}

impl Altimeter {
    /// Wraps samples (sorted by time; the CSV reader guarantees it).
    pub fn new(mut samples: Vec<AltitudeSample>) -> Self {
        samples.sort_by_key(|s| s.t_us);
        Altimeter { samples }
    }

    /// The samples.
    pub fn samples(&self) -> &[AltitudeSample] {
        &self.samples
    }

    /// Height in metres at `t_us`, or `None` without samples.
    pub fn height_at(&self, t_us: i64) -> Option<f64> {
        let s = &self.samples;
        let first = s.first()?;
        let last = s.last()?;
        if t_us <= first.t_us {
            return Some(first.height_m as f64);
        }
        if t_us >= last.t_us {
            return Some(last.height_m as f64);
        }
        let i = s.partition_point(|a| a.t_us <= t_us);
        let (a, b) = (s[i - 1], s[i]);
        if b.t_us == a.t_us {
            return Some(b.height_m as f64);
        }
        // i128: the samples may come from anywhere (the CSV reader bounds their span, callers of
        // `new` need not), and `t_us` is the caller's.
        let w = (t_us as i128 - a.t_us as i128) as f64 / (b.t_us as i128 - a.t_us as i128) as f64;
        Some(a.height_m as f64 + w * (b.height_m as f64 - a.height_m as f64))
    }

    /// Lowest and highest height among the samples in `[t0_us, t1_us]` plus the samples just
    /// outside it on either side (so that a jump between two samples that bracket the window
    /// counts), or `None` without samples.
    pub fn range_around(&self, t0_us: i64, t1_us: i64) -> Option<(f64, f64)> {
        let s = &self.samples;
        if s.is_empty() {
            return None;
        }
        let lo = s.partition_point(|a| a.t_us < t0_us).saturating_sub(1);
        let hi = (s.partition_point(|a| a.t_us <= t1_us) + 1).min(s.len());
        let heights = s[lo..hi].iter().map(|a| a.height_m as f64);
        let min = heights.clone().fold(f64::INFINITY, f64::min);
        let max = heights.fold(f64::NEG_INFINITY, f64::max);
        Some((min, max))
    }

    /// Intervals `(t_start, t_end)` between consecutive samples longer than `max_gap_us`.
    pub fn gaps(&self, max_gap_us: i64) -> Vec<(i64, i64)> {
        self.samples
            .windows(2)
            .filter(|w| w[1].t_us as i128 - w[0].t_us as i128 > max_gap_us as i128)
            .map(|w| (w[0].t_us, w[1].t_us))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(t_us: i64, height_m: f32) -> AltitudeSample {
        AltitudeSample { t_us, height_m }
    }

    #[test]
    fn linear_between_samples_held_outside_and_across_gap() {
        let a = Altimeter::new(vec![s(0, 1.0), s(50_000, 2.0), s(2_050_000, 1.0)]);
        assert_eq!(a.height_at(25_000), Some(1.5));
        assert_eq!(a.height_at(-10), Some(1.0));
        assert_eq!(a.height_at(9_000_000), Some(1.0));
        // Half-way through the 2 s gap: half-way between 2.0 and 1.0.
        assert_eq!(a.height_at(1_050_000), Some(1.5));
        assert_eq!(a.gaps(500_000), vec![(50_000, 2_050_000)]);
        assert_eq!(Altimeter::default().height_at(0), None);
    }

    #[test]
    fn range_around_includes_the_bracketing_samples() {
        let a = Altimeter::new(vec![
            s(0, 1.0),
            s(50_000, 1.0),
            s(100_000, 1.5),
            s(150_000, 1.5),
        ]);
        assert_eq!(a.range_around(0, 40_000), Some((1.0, 1.0)));
        // No sample inside (60 ms, 90 ms), but the jump between its neighbours counts.
        assert_eq!(a.range_around(60_000, 90_000), Some((1.0, 1.5)));
        assert_eq!(a.range_around(110_000, 140_000), Some((1.5, 1.5)));
        assert_eq!(Altimeter::default().range_around(0, 1), None);
    }
}
