//! Fuzz target: the CSV streams of a recording folder (`radar.csv`, `altimeter.csv`, `labels.csv`)
//! and the reflector correspondences of `calibrate --csv`; the first byte picks the reader.
#![no_main]

#[path = "../common/mod.rs"]
mod common;

use libfuzzer_sys::fuzz_target;
use uavsafe_data::altimeter::Altimeter;
use uavsafe_data::calibration::read_correspondences;
use uavsafe_data::tables::{read_altimeter, read_labels, read_radar};

fuzz_target!(|data: &[u8]| {
    let Some((&which, text)) = data.split_first() else {
        return;
    };
    match which % 4 {
        0 => {
            let _ = read_radar(&common::file("radar.csv", text));
        }
        1 => {
            if let Ok(s) = read_altimeter(&common::file("altimeter.csv", text)) {
                // The altimeter model on whatever the reader accepts: no panic, no wrapped time.
                let a = Altimeter::new(s);
                for t in [i64::MIN, -1, 0, 1, i64::MAX] {
                    let _ = a.height_at(t);
                    let _ = a.range_around(t, t.saturating_add(1_000_000));
                }
                if let (Some(f), Some(l)) = (a.samples().first(), a.samples().last()) {
                    let _ = a.height_at(f.t_us / 2 + l.t_us / 2);
                }
                let _ = a.gaps(500_000);
            }
        }
        2 => {
            let _ = read_labels(&common::file("labels.csv", text));
        }
        _ => {
            let _ = read_correspondences(&common::file("corr.csv", text));
        }
    }
});
