//! Measures, on a real DAVIS346 capture, the DVS statistics the sensor-health thresholds of
//! `uavsafe_live::health` are derived from: the array's event rate over windows of 10 ms (eq. 8's
//! ΔT) and 100 ms, and per-pixel bursts (the most events one pixel fires in 10 ms, and the most an
//! *isolated* pixel fires — no event in its 8 neighbours in the same window — the signature of a hot pixel).
//!
//! `cargo run --release -p uavsafe-live --example dvs_real_stats -- [REAL.aedat4]`

use std::collections::HashMap;
use std::path::PathBuf;

use uavsafe_sensors::Event;
use uavsafe_sensors::aedat::{AedatReader, Packet};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("../../../shared/data/dvs/davis346_aedat-crate.aedat4")
        });
    let reader = AedatReader::open(&path)?;
    let (w, h) = reader
        .streams()
        .iter()
        .find_map(|s| s.size)
        .map_or((346, 260), |(w, h)| (w as usize, h as usize));
    let mut events: Vec<Event> = Vec::new();
    for p in reader {
        if let Packet::Events { events: ev, .. } = p? {
            events.extend(ev);
        }
    }
    events.sort_by_key(|e| e.t_us);
    let (t0, t1) = (events[0].t_us, events[events.len() - 1].t_us);
    let dur = (t1 - t0) as f64 * 1e-6;
    println!(
        "{}: {} events over {dur:.3} s, {:.0} ev/s, {:.4} ev/px/s ({w}x{h})",
        path.display(),
        events.len(),
        events.len() as f64 / dur,
        events.len() as f64 / dur / (w * h) as f64
    );
    for win in [10_000i64, 30_000, 100_000] {
        let n = ((t1 - t0) / win) as usize;
        let mut counts = vec![0usize; n];
        for e in &events {
            let k = ((e.t_us - t0) / win) as usize;
            if k < n {
                counts[k] += 1;
            }
        }
        let mut sorted = counts.clone();
        sorted.sort_unstable();
        println!(
            "windows of {} ms: {n}; events per window min {} p1 {} median {} max {}",
            win / 1000,
            sorted[0],
            sorted[n / 100],
            sorted[n / 2],
            sorted[n - 1]
        );
    }
    // Per-pixel bursts in 10 ms windows.
    let win = 10_000i64;
    let (mut max_any, mut max_isolated) = (0usize, 0usize);
    let mut isolated_hist: HashMap<usize, usize> = HashMap::new();
    let mut start = 0usize;
    while start < events.len() {
        let k = (events[start].t_us - t0) / win;
        let end = start
            + events[start..]
                .iter()
                .take_while(|e| (e.t_us - t0) / win == k)
                .count();
        let mut cnt: HashMap<(u16, u16), usize> = HashMap::new();
        for e in &events[start..end] {
            *cnt.entry((e.x, e.y)).or_default() += 1;
        }
        for (&(x, y), &c) in &cnt {
            max_any = max_any.max(c);
            let mut neighbours = 0;
            for dy in -1i32..=1 {
                for dx in -1i32..=1 {
                    if (dx, dy) == (0, 0) {
                        continue;
                    }
                    let (xx, yy) = (x as i32 + dx, y as i32 + dy);
                    if xx >= 0 && yy >= 0 {
                        neighbours += cnt.get(&(xx as u16, yy as u16)).copied().unwrap_or(0);
                    }
                }
            }
            if neighbours == 0 {
                max_isolated = max_isolated.max(c);
                *isolated_hist.entry(c).or_default() += 1;
            }
        }
        start = end;
    }
    let mut hist: Vec<_> = isolated_hist.into_iter().collect();
    hist.sort_unstable();
    println!(
        "10 ms windows: most events of one pixel {max_any}; of an isolated pixel {max_isolated}; \
         isolated pixels by event count {hist:?}"
    );
    Ok(())
}
