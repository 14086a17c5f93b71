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

/// Per coarse pixel and polarity: the sum of `t − t0` (µs) and the event count, side by side so
/// that one event touches one cache line (8-byte aligned: never split across two lines).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[repr(C, align(8))]
struct Cell {
    sum: u32,
    cnt: u32,
}

/// Accumulates events into per-pixel sums and counts, then writes eq. 8 frames. Reusable: keeps
/// its buffers between frames.
///
/// Sums and counts are u32, interleaved per pixel (one cache line per event). A u32 sum holds
/// ~429 000 events of a 10 ms window in one pixel; before a sum or count would overflow, the cell
/// is flushed into a u64 overflow plane (allocated on first use), so results are exact for any
/// window and any number of events.
#[derive(Debug, Clone)]
pub struct DvsAccumulator {
    out_w: usize,
    out_h: usize,
    col: Vec<u32>,
    row: Vec<u32>,
    /// Positive plane, then negative plane.
    cells: Vec<Cell>,
    /// `[sum, count]` flushed out of `cells`; empty until a cell would overflow.
    spill: Vec<[u64; 2]>,
    /// While `listed`: the cells given an event since the last `finish` (a flushed one twice). A
    /// 10 ms window touches a few thousand of the 180 000 cells of a full-size frame, and `finish`
    /// then visits only these.
    touched: Vec<u32>,
    /// Whether `touched` lists every cell with an event; off once the events since the last
    /// `finish` outnumber [`LIST_SHARE`] of the cells, and `finish` visits them all.
    listed: bool,
}

const OUTSIDE: u32 = u32::MAX;

/// Listing the cells pays while the events number at most one in `LIST_SHARE` of the cells: past
/// that, most cells are touched and one pass over all of them is cheaper than the list.
const LIST_SHARE: usize = 8;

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
            cells: vec![Cell::default(); 2 * out_w * out_h],
            spill: Vec::new(),
            touched: Vec::new(),
            listed: true,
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
        let cells = 2 * self.out_w * self.out_h;
        if self.listed && self.touched.len() + events.len() > cells / LIST_SHARE {
            self.listed = false;
            self.touched.clear();
        }
        if self.listed {
            self.add::<true>(events, t0, window_us)
        } else {
            self.add::<false>(events, t0, window_us)
        }
    }

    /// [`DvsAccumulator::accumulate`], listing the cells it touches where `LIST`.
    fn add<const LIST: bool>(&mut self, events: &[Event], t0: i64, window_us: i64) -> AccumStats {
        let n = self.out_w * self.out_h;
        let win = window_us.max(0) as u64;
        let (mut used, mut outside_window) = (0u64, 0u64);
        let cells = &mut self.cells[..2 * n];
        let (col, row) = (&self.col[..], &self.row[..]);
        // Each event writes its cell's index at the list's end and keeps it only where the cell
        // was empty: no branch on a load that misses the cache as often as not.
        let base = self.touched.len();
        if LIST {
            self.touched.resize(base + events.len(), 0);
        }
        let (list, mut listed) = (&mut self.touched[base..], 0usize);
        for e in events {
            let dt = e.t_us.wrapping_sub(t0) as u64;
            if dt >= win {
                outside_window += 1;
                continue;
            }
            let c = col.get(e.x as usize).copied().unwrap_or(OUTSIDE);
            let r = row.get(e.y as usize).copied().unwrap_or(OUTSIDE);
            if c == OUTSIDE || r == OUTSIDE {
                continue;
            }
            let i = (r + c) as usize + if e.on { 0 } else { n };
            if let Some(cell) = cells.get_mut(i) {
                // A flushed cell back at zero is listed twice; `finish` skips the second.
                if LIST {
                    list[listed] = i as u32;
                    listed += (cell.cnt == 0) as usize;
                }
                let s = cell.sum as u64 + dt;
                if s <= u32::MAX as u64 && cell.cnt < u32::MAX {
                    cell.sum = s as u32;
                    cell.cnt += 1;
                } else {
                    if self.spill.is_empty() {
                        self.spill.resize(2 * n, [0; 2]);
                    }
                    let sp = &mut self.spill[i];
                    sp[0] += s;
                    sp[1] += cell.cnt as u64 + 1;
                    *cell = Cell::default();
                }
                used += 1;
            }
        }
        if LIST {
            self.touched.truncate(base + listed);
        }
        let in_window = events.len() as u64 - outside_window;
        AccumStats {
            used,
            outside_window,
            outside_sensor: in_window - used,
        }
    }

    /// Writes the positive and negative frames (`width() * height()` each, row-major) and clears the
    /// accumulator. Panics if `pos` or `neg` is shorter than a frame.
    pub fn finish(&mut self, window_us: i64, pos: &mut [f32], neg: &mut [f32]) {
        let n = self.out_w * self.out_h;
        let inv = 1.0 / window_us.max(1) as f64;
        let value = |s: u64, c: u64| {
            if c == 0 {
                0.0
            } else {
                (s as f64 * inv / c as f64) as f32
            }
        };
        let (pos, neg) = (&mut pos[..n], &mut neg[..n]);
        if self.listed {
            pos.fill(0.0);
            neg.fill(0.0);
            for &i in &self.touched {
                let i = i as usize;
                let c = std::mem::take(&mut self.cells[i]);
                let (s, k) = match self.spill.get_mut(i).map(std::mem::take) {
                    Some(sp) => (sp[0] + c.sum as u64, sp[1] + c.cnt as u64),
                    None => (c.sum as u64, c.cnt as u64),
                };
                // A flushed cell's second listing finds it taken already.
                if k > 0 {
                    if i < n {
                        pos[i] = value(s, k);
                    } else {
                        neg[i - n] = value(s, k);
                    }
                }
            }
        } else {
            for (k, out) in [pos, neg].into_iter().enumerate() {
                let cells = &self.cells[k * n..(k + 1) * n];
                if self.spill.is_empty() {
                    for (o, c) in out.iter_mut().zip(cells) {
                        *o = value(c.sum as u64, c.cnt as u64);
                    }
                } else {
                    let spill = &self.spill[k * n..(k + 1) * n];
                    for ((o, c), sp) in out.iter_mut().zip(cells).zip(spill) {
                        *o = value(sp[0] + c.sum as u64, sp[1] + c.cnt as u64);
                    }
                }
            }
            self.cells.fill(Cell::default());
        }
        self.touched.clear();
        self.listed = true;
        self.spill.clear();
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
    let stats = acc.accumulate(
        events,
        t_end_us.saturating_sub(DVS_WINDOW_US),
        DVS_WINDOW_US,
    );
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

    /// eq. 8 straight from the definition (u64 sums), for comparison.
    fn reference(events: &[Event], t0: i64, win: i64, w: usize, h: usize) -> (Vec<f32>, Vec<f32>) {
        let mut sum = vec![0u64; 2 * w * h];
        let mut cnt = vec![0u64; 2 * w * h];
        for e in events {
            let dt = e.t_us - t0;
            if dt < 0 || dt >= win || e.x as usize >= w || e.y as usize >= h {
                continue;
            }
            let i = e.y as usize * w + e.x as usize + if e.on { 0 } else { w * h };
            sum[i] += dt as u64;
            cnt[i] += 1;
        }
        let inv = 1.0 / win as f64;
        let v: Vec<f32> = sum
            .iter()
            .zip(&cnt)
            .map(|(&s, &c)| {
                if c == 0 {
                    0.0
                } else {
                    (s as f64 * inv / c as f64) as f32
                }
            })
            .collect();
        (v[..w * h].to_vec(), v[w * h..].to_vec())
    }

    #[test]
    fn sums_past_u32_in_one_pixel_stay_exact() {
        // 500 000 events of dt 9 999 in one pixel: the sum (~5.0e9 µs) passes u32::MAX.
        let mut events = vec![ev(9_999, 1, 0, true); 500_000];
        events.extend([ev(1_000, 1, 0, true), ev(3_000, 0, 1, false)]);
        let (pos, neg, st) = dvs_frames(&events, 10_000, 2, 2, 1);
        assert_eq!(st.used, 500_002);
        let (want_pos, want_neg) = reference(&events, 0, DVS_WINDOW_US, 2, 2);
        assert_eq!((pos.clone(), neg), (want_pos, want_neg));
        assert!((pos[1] - 0.999_898).abs() < 1e-6, "{pos:?}");

        // Across several accumulate calls, and reused after finish.
        let mut acc = DvsAccumulator::new(2, 2, 1);
        for _ in 0..3 {
            acc.accumulate(&events, 0, DVS_WINDOW_US);
        }
        let (mut p, mut n) = (vec![0.0; 4], vec![0.0; 4]);
        acc.finish(DVS_WINDOW_US, &mut p, &mut n);
        let thrice = events.repeat(3);
        assert_eq!(
            (p.clone(), n.clone()),
            reference(&thrice, 0, DVS_WINDOW_US, 2, 2)
        );
        acc.accumulate(&[ev(5_000, 0, 0, true)], 0, DVS_WINDOW_US);
        acc.finish(DVS_WINDOW_US, &mut p, &mut n);
        assert_eq!(p, vec![0.5, 0.0, 0.0, 0.0]);
        assert_eq!(n, vec![0.0; 4]);
    }

    #[test]
    fn windows_longer_than_u32_microseconds_stay_exact() {
        let win = 10_000_000_000i64; // 10 000 s: a single dt passes u32::MAX.
        let events = [
            ev(9_000_000_000, 0, 0, true),
            ev(1_000_000_000, 0, 0, true),
            ev(5_000_000_000, 1, 0, false),
            ev(7, 1, 0, false),
        ];
        let mut acc = DvsAccumulator::new(2, 1, 1);
        assert_eq!(acc.accumulate(&events, 0, win).used, 4);
        let (mut p, mut n) = (vec![0.0; 2], vec![0.0; 2]);
        acc.finish(win, &mut p, &mut n);
        let (want_p, want_n) = reference(&events, 0, win, 2, 1);
        assert_eq!((p.clone(), n), (want_p, want_n));
        assert_eq!(p, vec![0.5, 0.0]);
    }

    #[test]
    fn random_events_match_the_definition_exactly() {
        // A small LCG: events over and around the window, some outside the sensor.
        let mut s = 0x1234_5678_9abc_def0u64;
        let mut next = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 33) as i64
        };
        let (w, h) = (37, 23);
        let events: Vec<Event> = (0..50_000)
            .map(|_| {
                ev(
                    next() % 14_000 - 2_000,
                    (next() % 40) as u16,
                    (next() % 25) as u16,
                    next() % 2 == 0,
                )
            })
            .collect();
        let (pos, neg, _) = dvs_frames(&events, 10_000, w, h, 1);
        assert_eq!((pos, neg), reference(&events, 0, DVS_WINDOW_US, w, h));
    }

    /// `n` events of an LCG over and around a 10 ms window at t0 = 0, some outside a
    /// `w` × `h` sensor.
    fn lcg_events(n: usize, w: usize, h: usize, seed: u64) -> Vec<Event> {
        let mut s = seed;
        let mut next = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 33) as i64
        };
        (0..n)
            .map(|_| {
                ev(
                    next() % 14_000 - 2_000,
                    (next() % (w as i64 + 3)) as u16,
                    (next() % (h as i64 + 2)) as u16,
                    next() % 2 == 0,
                )
            })
            .collect()
    }

    #[test]
    fn listed_and_full_passes_give_the_definition() {
        // A full-size frame: 5 000 events list their cells, 50 000 in one call do not, and
        // batches of 5 000 switch from the list to the full pass partway.
        let (w, h) = (346, 260);
        let mut acc = DvsAccumulator::new(w, h, 1);
        let (mut p, mut n) = (vec![f32::NAN; w * h], vec![f32::NAN; w * h]);
        for (batches, size, listed) in [
            (1, 5_000, true),
            (1, 50_000, false),
            (10, 5_000, false),
            (1, 5_000, true),
        ] {
            let events = lcg_events(batches * size, w, h, size as u64 + batches as u64);
            for (k, b) in events.chunks(size).enumerate() {
                acc.accumulate(b, 0, DVS_WINDOW_US);
                if k == 0 {
                    assert_eq!(acc.listed, size == 5_000, "a first batch of {size}");
                }
            }
            assert_eq!(acc.listed, listed, "{batches} × {size} events");
            acc.finish(DVS_WINDOW_US, &mut p, &mut n);
            let want = reference(&events, 0, DVS_WINDOW_US, w, h);
            assert!((p.clone(), n.clone()) == want, "{batches} × {size} events");
        }
    }

    #[test]
    fn a_cell_flushed_while_listed_keeps_its_events() {
        // 4.2 M cells keep 500 000 events listed; one pixel's sum passes u32::MAX, is flushed
        // and listed again by the events after it.
        let (w, h) = (2048, 1024);
        let mut events = vec![ev(9_999, 5, 3, true); 450_000];
        events.extend([ev(1_000, 5, 3, true), ev(3_000, 7, 2, false)]);
        events.extend(vec![ev(2_000, 5, 3, true); 49_998]);
        let (pos, neg, st) = dvs_frames(&events, 10_000, w, h, 1);
        assert_eq!(st.used, 500_000);
        let (sum, cnt) = (
            450_000.0 * 9_999.0 + 1_000.0 + 49_998.0 * 2_000.0,
            500_000.0 - 1.0,
        );
        let want = (sum / 10_000.0 / cnt) as f32;
        assert_eq!((pos[3 * w + 5], neg[2 * w + 7]), (want, 0.3));
        let others = pos.iter().chain(&neg).filter(|v| **v != 0.0).count();
        assert_eq!(others, 2);
    }

    #[test]
    fn no_events_gives_all_zero_frames() {
        let (pos, neg, st) = dvs_frames(&[], 10_000, 8, 6, 1);
        assert!(pos.iter().chain(&neg).all(|v| *v == 0.0));
        assert_eq!(st.used, 0);
    }
}
