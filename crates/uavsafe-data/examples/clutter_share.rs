//! How much of the radar stream static-clutter rejection removes, split by where each detection
//! lands: inside the labelled person box (to keep), outside it in a frame with a person, or in a
//! frame with nobody in view (both to remove).
//!
//! `cargo run --release -p uavsafe-data --example clutter_share -- DATASET_DIR`
//!
//! A detection's image column is the pinhole column of its azimuth, cx + fx·tan θ (radar and camera
//! share their position and yaw in the simulator's mount), compared with the box's x-range only.

use std::path::PathBuf;

use uavsafe_data::Recording;
use uavsafe_data::clutter::ClutterConfig;

#[derive(Default)]
struct Count {
    in_box: [usize; 2],
    outside: [usize; 2],
    empty: [usize; 2],
}

fn tally(rec: &Recording, c: &mut Count, after: usize) {
    let k = &rec.meta().intrinsics;
    for l in rec.labels() {
        for d in rec.radar_frame_at(l.t_us) {
            let x = (k.cx + k.fx * (d.azimuth_rad as f64).tan()) / k.width as f64;
            let slot = if !l.present {
                &mut c.empty
            } else if (l.bbox[0] as f64..=l.bbox[2] as f64).contains(&x) {
                &mut c.in_box
            } else {
                &mut c.outside
            };
            slot[after] += 1;
        }
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = PathBuf::from(
        std::env::args()
            .nth(1)
            .ok_or("usage: clutter_share DATASET_DIR")?,
    );
    let mut c = Count::default();
    for e in std::fs::read_dir(&root)? {
        let dir = e?.path();
        if !dir.join("recording.toml").exists() || dir.ends_with("calibration") {
            continue;
        }
        let mut rec = Recording::open(&dir)?;
        tally(&rec, &mut c, 0);
        rec.reject_static_clutter(&ClutterConfig::default());
        tally(&rec, &mut c, 1);
    }
    let share = |s: [usize; 2]| 1.0 - s[1] as f64 / s[0].max(1) as f64;
    println!(
        "removed: {:.3} of {} in the box, {:.3} of {} outside it, {:.3} of {} in empty frames",
        share(c.in_box),
        c.in_box[0],
        share(c.outside),
        c.outside[0],
        share(c.empty),
        c.empty[0]
    );
    Ok(())
}
