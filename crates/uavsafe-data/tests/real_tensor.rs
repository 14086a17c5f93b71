//! The tensor of a real DAVIS346 frame (`davis346_aedat-crate.aedat4`, no radar): RGB channels
//! equal the APS frame / 255, DVS channels equal eq. 8 computed here independently (a plain f64
//! loop over the file's events), and random access by packet index gives the same frame and events
//! as a sequential read.

use std::path::PathBuf;

use uavsafe_data::packet_index::PacketIndex;
use uavsafe_data::tensor::{TensorBuilder, TensorSpec};
use uavsafe_sensors::aedat::{AedatReader, Packet};
use uavsafe_sensors::camera::Intrinsics;
use uavsafe_sensors::{Event, Frame};

fn real_file() -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/dvs/davis346_aedat-crate.aedat4");
    if p.is_file() {
        Some(p)
    } else {
        println!("skipped: {} not found", p.display());
        None
    }
}

fn read_all(p: &PathBuf) -> (Vec<Frame>, Vec<Event>) {
    let (mut frames, mut events) = (Vec::new(), Vec::new());
    for pk in AedatReader::open(p).unwrap() {
        match pk.unwrap() {
            Packet::Frame { frame, .. } => frames.push(frame),
            Packet::Events { events: e, .. } => events.extend(e),
            _ => {}
        }
    }
    (frames, events)
}

/// eq. 8 by definition, in f64: mean of (t − t0) over a pixel's events of one polarity in
/// [t0, t0 + 10 ms), divided by 10 ms; 0 without events.
fn eq8(events: &[Event], t_frame: i64, w: usize, h: usize, s: usize, on: bool) -> Vec<f64> {
    let t0 = t_frame - 10_000;
    let (ow, oh) = (w / s, h / s);
    let mut sum = vec![0.0f64; ow * oh];
    let mut n = vec![0u64; ow * oh];
    for e in events {
        if e.on != on || e.t_us < t0 || e.t_us >= t_frame {
            continue;
        }
        let (x, y) = (e.x as usize / s, e.y as usize / s);
        if x >= ow || y >= oh {
            continue;
        }
        sum[y * ow + x] += (e.t_us - t0) as f64;
        n[y * ow + x] += 1;
    }
    sum.iter()
        .zip(&n)
        .map(|(s, &n)| if n == 0 { 0.0 } else { s / n as f64 / 10_000.0 })
        .collect()
}

#[test]
fn real_frame_tensor_matches_frame_and_eq8() {
    let Some(path) = real_file() else { return };
    let (frames, events) = read_all(&path);
    assert!(
        frames.len() >= 5 && events.len() > 10_000,
        "{} frames, {} events",
        frames.len(),
        events.len()
    );
    let k = Intrinsics::default();
    assert_eq!((frames[0].width, frames[0].height), (346, 260));
    // A frame whose whole DVS window lies inside the event stream, with events in it.
    let t_ev0 = events.iter().map(|e| e.t_us).min().unwrap();
    // (The file has ~33 k events/s: a few hundred per 10 ms window.)
    let in_window = |f: &Frame| {
        events
            .iter()
            .filter(|e| e.t_us >= f.t_us - 10_000 && e.t_us < f.t_us)
            .count()
    };
    let f = frames
        .iter()
        .filter(|f| f.t_us - 10_000 > t_ev0)
        .max_by_key(|f| in_window(f))
        .unwrap();
    assert!(in_window(f) > 200, "{} events in the window", in_window(f));
    for s in [1usize, 2] {
        let mut b = TensorBuilder::new(
            TensorSpec {
                downscale: s as u32,
            },
            &k,
            None,
        )
        .unwrap();
        let mut t = vec![f32::NAN; b.len()];
        let stats = b.build(f, &events, &[], None, &mut t).unwrap();
        assert!(stats.dvs.used > 200);
        assert!(
            stats.dvs.outside_window > 50_000,
            "the other events are ignored"
        );
        let (h, w) = b.dims();
        let n = h * w;
        if s == 1 {
            for y in 0..h {
                for x in 0..w {
                    let rgb = f.rgb(x, y);
                    for c in 0..3 {
                        assert_eq!(t[c * n + y * w + x], rgb[c] as f32 / 255.0);
                    }
                }
            }
        }
        for (ch, on) in [(3, true), (4, false)] {
            let want = eq8(&events, f.t_us, 346, 260, s, on);
            let got = &t[ch * n..(ch + 1) * n];
            let mut nonzero = 0;
            for (g, w) in got.iter().zip(&want) {
                assert!((*g as f64 - w).abs() < 1e-6, "{g} vs {w}");
                nonzero += (*w > 0.0) as usize;
            }
            assert!(nonzero > 20, "polarity {on}: {nonzero} pixels with events");
        }
        assert!(
            t[5 * n..].iter().all(|v| *v == 0.0),
            "no radar: channel 5 zero"
        );
        assert!(t.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
    }
}

#[test]
fn packet_index_random_access_equals_sequential_read() {
    let Some(path) = real_file() else { return };
    let (frames, events) = read_all(&path);
    let idx = PacketIndex::build(&path).unwrap();
    assert_eq!(idx.frames.len(), frames.len());
    for k in [0, frames.len() / 2, frames.len() - 1] {
        assert_eq!(idx.frame(k).unwrap(), frames[k]);
        let t1 = frames[k].t_us;
        let mut got = idx.events_in(t1 - 10_000, t1).unwrap();
        let mut want: Vec<Event> = events
            .iter()
            .copied()
            .filter(|e| e.t_us >= t1 - 10_000 && e.t_us < t1)
            .collect();
        got.sort_by_key(|e| (e.t_us, e.x, e.y, e.on));
        want.sort_by_key(|e| (e.t_us, e.x, e.y, e.on));
        assert_eq!(got, want);
    }
}
