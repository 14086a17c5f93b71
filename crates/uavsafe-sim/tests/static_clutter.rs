//! Static-clutter rejection (`uavsafe_data::clutter`) on simulated flights: the furniture that the
//! drone's own motion sweeps past the chip's v_min goes, the walking person stays. The oracle is
//! the geometry: a detection whose pinhole column (cx + fx·tan θ; the simulator's radar shares the
//! camera's position and yaw) falls inside the labelled person box is the person's, one outside it
//! in the same frame is the world's.

use uavsafe_data::Recording;
use uavsafe_data::clutter::ClutterConfig;
use uavsafe_sim::{SimConfig, SimOptions, simulate_dataset};

/// [inside the box, outside it] detections of the person frames.
fn tally(rec: &Recording) -> [usize; 2] {
    let k = &rec.meta().intrinsics;
    let mut n = [0; 2];
    for l in rec.labels().iter().filter(|l| l.present) {
        for d in rec.radar_frame_at(l.t_us) {
            let x = (k.cx + k.fx * (d.azimuth_rad as f64).tan()) / k.width as f64;
            let inside = (l.bbox[0] as f64..=l.bbox[2] as f64).contains(&x);
            n[usize::from(!inside)] += 1;
        }
    }
    n
}

#[test]
fn in_flight_the_world_goes_and_the_person_stays() {
    let tmp = tempfile::tempdir().unwrap();
    let names = ["f-aisles-1", "f-gate-1", "f-shelves-benches-1"];
    let opts = SimOptions {
        out: tmp.path().to_path_buf(),
        duration_s: 3.0,
        only: Some(names.iter().map(|s| s.to_string()).collect()),
        seed: 3,
        threads: 2,
        calibration: false,
        config: SimConfig::quarter_resolution(),
        ..SimOptions::default()
    };
    simulate_dataset(&opts, &|_| {}).unwrap();
    let (mut before, mut after) = ([0; 2], [0; 2]);
    for name in names {
        let mut rec = Recording::open(&tmp.path().join(name)).unwrap();
        let b = tally(&rec);
        let (total, removed) = rec.reject_static_clutter(&ClutterConfig::default());
        let a = tally(&rec);
        assert!(removed <= total && a[0] <= b[0] && a[1] <= b[1]);
        for i in 0..2 {
            before[i] += b[i];
            after[i] += a[i];
        }
    }
    let dropped = |i: usize| 1.0 - after[i] as f64 / before[i] as f64;
    eprintln!(
        "dropped {:.3} of {} in the box, {:.3} of {} outside it",
        dropped(0),
        before[0],
        dropped(1),
        before[1]
    );
    assert!(
        before[0] >= 50 && before[1] >= 50,
        "too few detections to judge: {before:?}"
    );
    // The person's own walking speed adds to the static Doppler except when the walk is
    // tangential; the world is explained unless the fit lacks support.
    assert!(
        dropped(0) <= 0.2,
        "person detections dropped: {:.3}",
        dropped(0)
    );
    assert!(
        dropped(1) >= 0.6,
        "world detections dropped: {:.3}",
        dropped(1)
    );
}
