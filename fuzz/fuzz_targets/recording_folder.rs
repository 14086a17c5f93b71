//! Fuzz target: a whole recording folder opened by `Recording::open` (`recording.toml`,
//! `radar.csv`, `altimeter.csv`, `labels.csv` from the input, split at `common::SEP`; a fixed small
//! valid `davis.aedat4`), then the streams merged in time order and the per-frame look-ups.
#![no_main]

#[path = "../common/mod.rs"]
mod common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use uavsafe_data::recording::{
    AEDAT_FILE, ALTIMETER_FILE, LABELS_FILE, META_FILE, RADAR_FILE, Recording,
};
use uavsafe_sensors::aedat::{AedatWriter, Compression, StreamKind, StreamSpec};
use uavsafe_sensors::{Event, Frame, PixelFormat};

/// The recording folder, with its `davis.aedat4` (two 4x3 frames and events around them).
fn folder() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = common::scratch().join("recording");
        std::fs::create_dir_all(&dir).expect("scratch recording folder");
        let streams = [
            StreamSpec::new("events", StreamKind::Events, Some((4, 3))),
            StreamSpec::new("frames", StreamKind::Frames, Some((4, 3))),
        ];
        let mut w = AedatWriter::create(dir.join(AEDAT_FILE), &streams, Compression::Lz4)
            .expect("fixture aedat");
        for k in 0..2i64 {
            let t = k * 33_333;
            let events: Vec<Event> = (0..6)
                .map(|i| Event {
                    t_us: t + i * 1_000,
                    x: (i % 4) as u16,
                    y: (i % 3) as u16,
                    on: i % 2 == 0,
                })
                .collect();
            w.write_events(0, &events).expect("fixture events");
            let frame = Frame {
                t_us: t + 10_000,
                exposure_begin_us: t + 5_000,
                exposure_end_us: t + 10_000,
                width: 4,
                height: 3,
                format: PixelFormat::Gray,
                pixels: vec![128; 12],
            };
            w.write_frame(1, &frame).expect("fixture frame");
        }
        w.finish().expect("fixture aedat finish");
        dir
    })
}

fuzz_target!(|data: &[u8]| {
    let dir = folder();
    let parts = common::split(data, 4);
    for (name, bytes) in [META_FILE, RADAR_FILE, ALTIMETER_FILE, LABELS_FILE]
        .iter()
        .zip(&parts)
    {
        std::fs::write(dir.join(name), bytes).expect("scratch recording file");
    }
    let Ok(rec) = Recording::open(dir) else {
        return;
    };
    let mut times = Vec::new();
    if let Ok(merged) = rec.merged() {
        for item in merged.take(10_000) {
            match item {
                Ok(item) => times.push(item.t_us()),
                Err(_) => break,
            }
        }
    }
    times.extend([i64::MIN, 0, i64::MAX]);
    for &t in &times {
        std::hint::black_box(rec.radar_frame_at(t));
        std::hint::black_box(rec.altimeter().height_at(t));
    }
    for l in rec.labels() {
        std::hint::black_box(rec.label(l.frame));
    }
});
