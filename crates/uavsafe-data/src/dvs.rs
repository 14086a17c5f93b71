//! DVS frames by the paper's eq. 8 (DESIGN.md §6): per polarity, over the window [t0, t0 + ΔT)
//! that ends at the RGB frame's timestamp, each pixel holds mean(t_k − t0) / ΔT over its events of
//! that polarity, and 0 where it has none. With an integer downscale s, events are binned into
//! the coarse pixel (x / s, y / s) (columns and rows past the last whole coarse pixel are dropped).

use uavsafe_sensors::Event;

/// ΔT of eq. 8: 10 ms.
pub const DVS_WINDOW_US: i64 = 10_000;

/// Counts of one accumulation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct AccumStats {
    /// Events inside the window and the sensor.
    pub used: u64,
    /// Events outside the window (ignored).
    pub outside_window: u64,
    /// Events inside the window but outside the sensor area or past the last whole coarse pixel.
    pub outside_sensor: u64,
}

/// Accumulates events into per-pixel sums and counts, then writes eq. 8 frames. Reusable: keeps
/// its buffers between frames.
#[derive(Debug, Clone)]
pub struct DvsAccumulator {
    out_w: usize,
    out_h: usize,
    col: Vec<u32>,
    row: Vec<u32>,
    sum: Vec<u64>,
    cnt: Vec<u32>,
}

const OUTSIDE: u32 = u32::MAX;

impl DvsAccumulator {
    /// For a `width` × `height` sensor and an integer `downscale` ≥ 1 (output
    /// `width / downscale` × `height / downscale`).
    pub fn new(width: usize, height: usize, downscale: usize) -> Self {
        let s = downscale.max(1);
        let (out_w, out_h) = (width / s, height / s);
        let col = (0..width)
            .map(|x| {
                if x / s < out_w {
                    (x / s) as u32
                } else {
                    OUTSIDE
                }
            })
            .collect();
        let row = (0..height)
            .map(|y| {
                if y / s < out_h {
                    ((y / s) * out_w) as u32
                } else {
                    OUTSIDE
                }
            })
            .collect();
        DvsAccumulator {
            out_w,
            out_h,
            col,
            row,
            sum: vec![0; 2 * out_w * out_h],
            cnt: vec![0; 2 * out_w * out_h],
        }
    }

    /// Output width.
    pub fn width(&self) -> usize {
        self.out_w
    }

    /// Output height.
    pub fn height(&self) -> usize {
        self.out_h
    }

    /// Adds the events with `t0 <= t_us < t0 + window_us` (any order); others are counted and ignored.
    pub fn accumulate(&mut self, events: &[Event], t0: i64, window_us: i64) -> AccumStats {
        let n = self.out_w * self.out_h;
        let win = window_us.max(0) as u64;
        let (mut used, mut outside_window) = (0u64, 0u64);
        let (sum, cnt) = (&mut self.sum[..2 * n], &mut self.cnt[..2 * n]);
        for e in events {
            let dt = e.t_us.wrapping_sub(t0) as u64;
            if dt >= win {
                outside_window += 1;
                continue;
            }
            let c = self.col.get(e.x as usize).copied().unwrap_or(OUTSIDE);
            let r = self.row.get(e.y as usize).copied().unwrap_or(OUTSIDE);
            if c == OUTSIDE || r == OUTSIDE {
                continue;
            }
            let i = (r + c) as usize + if e.on { 0 } else { n };
            if let (Some(s), Some(k)) = (sum.get_mut(i), cnt.get_mut(i)) {
                *s += dt;
                *k += 1;
                used += 1;
            }
        }
        let in_window = events.len() as u64 - outside_window;
        AccumStats {
            used,
            outside_window,
            outside_sensor: in_window - used,
        }
    }

    /// Writes the positive and negative frames (`width() * height()` each, row-major) and clears the
    /// accumulator.
    pub fn finish(&mut self, window_us: i64, pos: &mut [f32], neg: &mut [f32]) {
        let n = self.out_w * self.out_h;
        let inv = 1.0 / window_us.max(1) as f64;
        for (k, out) in [pos, neg].into_iter().enumerate() {
            let sums = &self.sum[k * n..(k + 1) * n];
            let cnts = &self.cnt[k * n..(k + 1) * n];
            for ((o, &s), &c) in out.iter_mut().zip(sums).zip(cnts) {
                *o = if c == 0 {
                    0.0
                } else {
                    (s as f64 * inv / c as f64) as f32
                };
            }
        }
        self.sum.fill(0);
        self.cnt.fill(0);
    }
}

/// The eq. 8 frames (positive, negative) of `events` for the window that ends at `t_end_us`
/// (`[t_end_us − ΔT, t_end_us)`), at `width / downscale` × `height / downscale`.
pub fn dvs_frames(
    events: &[Event],
    t_end_us: i64,
    width: usize,
    height: usize,
    downscale: usize,
) -> (Vec<f32>, Vec<f32>, AccumStats) {
    let mut acc = DvsAccumulator::new(width, height, downscale);
    let stats = acc.accumulate(events, t_end_us - DVS_WINDOW_US, DVS_WINDOW_US);
    let n = acc.width() * acc.height();
    let (mut pos, mut neg) = (vec![0.0; n], vec![0.0; n]);
    acc.finish(DVS_WINDOW_US, &mut pos, &mut neg);
    (pos, neg, stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(t_us: i64, x: u16, y: u16, on: bool) -> Event {
        Event { t_us, x, y, on }
    }

    #[test]
    fn hand_made_events_match_eq8_by_hand() {
        // Frame at t = 50 ms: window [40 ms, 50 ms).
        let events = [
            ev(39_999, 1, 1, true),   // before the window: ignored
            ev(41_000, 1, 1, true),   // dt 1000
            ev(44_000, 1, 1, true),   // dt 4000 -> mean 2500 -> 0.25
            ev(45_000, 1, 1, false),  // dt 5000 -> 0.5 in the negative frame
            ev(49_999, 2, 0, false),  // dt 9999 -> 0.9999
            ev(50_000, 2, 0, false),  // at the frame time: outside [t0, t0 + ΔT)
            ev(42_000, 400, 0, true), // outside the 4x3 sensor
        ];
        let (pos, neg, st) = dvs_frames(&events, 50_000, 4, 3, 1);
        let mut want_pos = vec![0.0f32; 12];
        let mut want_neg = vec![0.0f32; 12];
        want_pos[4 + 1] = 0.25;
        want_neg[4 + 1] = 0.5;
        want_neg[2] = 0.9999;
        assert_eq!(pos, want_pos);
        for (a, b) in neg.iter().zip(&want_neg) {
            assert!((a - b).abs() < 1e-6, "{neg:?}");
        }
        assert_eq!(
            st,
            AccumStats {
                used: 4,
                outside_window: 2,
                outside_sensor: 1
            }
        );
    }

    #[test]
    fn downscale_bins_events_into_coarse_pixels() {
        // 5x4 sensor, downscale 2 -> 2x2; column 4 is past the last whole coarse pixel.
        let events = [
            ev(1_000, 0, 0, true),
            ev(3_000, 1, 1, true), // same coarse pixel (0, 0): mean 2000 -> 0.2
            ev(5_000, 3, 2, true), // coarse (1, 1): 0.5
            ev(5_000, 4, 2, true), // dropped
        ];
        let (pos, neg, st) = dvs_frames(&events, 10_000, 5, 4, 2);
        assert_eq!(pos, vec![0.2, 0.0, 0.0, 0.5]);
        assert_eq!(neg, vec![0.0; 4]);
        assert_eq!(st.outside_sensor, 1);
    }

    #[test]
    fn no_events_gives_all_zero_frames() {
        let (pos, neg, st) = dvs_frames(&[], 10_000, 8, 6, 1);
        assert!(pos.iter().chain(&neg).all(|v| *v == 0.0));
        assert_eq!(st.used, 0);
    }
}
