//! The calibration recording end to end: simulate `calibration/` alone, fit the radar → image
//! homography from it with `uavsafe_data::calibration::calibrate_from_recording`, and check the
//! physics: the reflector correspondences reproject within a few pixels, and floor points and
//! torso-high points at heights the fit never saw project (eq. 9 + M, with the matching height
//! prior) within a few pixels of where the simulator's camera (intrinsics and mount of
//! `recording.toml`) sees their floor points. The reflector stands above the floor: a fit that
//! ignored its height would miss by far more.

use std::time::Instant;

use uavsafe_data::calibration::{
    Calibration, calibrate_from_recording, fit, reflector_correspondences,
};
use uavsafe_data::projection::{DEFAULT_REFLECTOR_HEIGHT_M, GroundDepth};
use uavsafe_data::{Recording, RecordingMeta};
use uavsafe_sensors::Detection;
use uavsafe_sensors::camera::{Intrinsics, Mount};
use uavsafe_sim::calibration::{HEIGHTS_M, NAME, REFLECTOR_HEIGHT_M, SPOTS_M};
use uavsafe_sim::{SimOptions, simulate_dataset};

/// What a level radar at `m.radar_offset_m` measures for the point `z` above the floor point
/// (x, y) below a camera at height `h`: slant range and azimuth asin(x_r / r) (the direction cosine
/// along the array).
fn ideal_detection(m: &Mount, x: f64, y: f64, z: f64, h: f64) -> Detection {
    let o = m.radar_offset_m;
    let p = [x - o[0], y - o[1], z - h - o[2]];
    let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    Detection {
        t_us: 0,
        frame: 0,
        range_m: r as f32,
        azimuth_rad: (p[0] / r).asin() as f32,
        doppler_mps: 0.0,
        snr_db: 30.0,
    }
}

#[test]
fn calibration_recording_gives_a_homography_that_holds_at_unseen_heights() {
    let t0 = Instant::now();
    let dir = tempfile::tempdir().unwrap();
    let hold_s = 0.1; // 3 radar frames per spot: 72 correspondences.
    let opts = SimOptions {
        out: dir.path().to_path_buf(),
        only: Some(vec![]),
        calibration: true,
        calibration_hold_s: hold_s,
        threads: 1,
        ..SimOptions::default()
    };
    let summary = simulate_dataset(&opts, &|_| {}).unwrap();
    assert_eq!(summary.simulated.len(), 1, "{summary:?}");
    let rec = dir.path().join(NAME);
    let t_sim = t0.elapsed().as_secs_f64();

    let (cal, warnings) = calibrate_from_recording(&rec, GroundDepth::default()).unwrap();
    assert_eq!(cal.ground_depth, GroundDepth::default());
    let segments = HEIGHTS_M.len() * SPOTS_M.len();
    println!(
        "simulated in {t_sim:.1} s; {} correspondences, reprojection median {:.3} px, max {:.3} px; \
         {} rows unmatched",
        cal.correspondences,
        cal.reprojection_px_median,
        cal.reprojection_px_max,
        warnings.len()
    );
    for w in &warnings {
        println!("  {w}");
    }
    // Every reflector row (3 per spot) is matched but those next to a height change: the simulated
    // drone jumps between heights, so the rows whose altimeter readings straddle a jump are
    // skipped as "not hovering" (at most a couple per change of height).
    let height_changes = HEIGHTS_M.len() - 1;
    assert!(
        cal.correspondences + 2 * height_changes >= 3 * segments,
        "{} of {} rows matched: {warnings:?}",
        cal.correspondences,
        3 * segments
    );
    assert!(
        cal.reprojection_px_median < 2.0,
        "median {}",
        cal.reprojection_px_median
    );
    // What is left is the radar's range quantisation (0.18 m bins) and angle noise.
    assert!(
        cal.reprojection_px_max < 5.0,
        "max {}",
        cal.reprojection_px_max
    );
    // Every kept row has the altitude of one of the plan's heights (none interpolated across a jump).
    let r = Recording::open(&rec).unwrap();
    let (corr, _) = reflector_correspondences(&r).unwrap();
    assert!(
        corr.iter()
            .all(|c| HEIGHTS_M.iter().any(|h| (c.height_m - h).abs() < 0.05)),
        "{corr:?}"
    );
    assert!(
        corr.iter()
            .all(|c| c.reflector_height_m == REFLECTOR_HEIGHT_M),
        "{corr:?}"
    );

    // The camera the simulator rendered with, from the recording's recording.toml.
    let meta = RecordingMeta::load(&rec.join("recording.toml")).unwrap();
    let (k, m): (Intrinsics, Mount) = (meta.intrinsics, meta.mount);
    assert_eq!(cal.intrinsics, k);
    let worst = held_out_worst(&cal, &k, &m, meta.radar.d_max_m, true);
    println!(
        "held-out floor and torso points: worst error {worst:.2} px; total {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    assert!(worst < 2.0, "held-out worst {worst} px");

    // The same rows taken as floor reflectors: every one is placed too far, and M is biased.
    let floor_rows: Vec<_> = corr
        .iter()
        .map(|c| uavsafe_data::calibration::Correspondence {
            reflector_height_m: 0.0,
            ..*c
        })
        .collect();
    let biased = fit(&floor_rows, &k, &m, GroundDepth::default(), "floor rows").unwrap();
    let worst_biased = held_out_worst(&biased, &k, &m, meta.radar.d_max_m, false);
    println!("reflector height ignored in the fit: held-out worst error {worst_biased:.2} px");
    assert!(worst_biased > 5.0, "{worst_biased}");
}

/// The worst image distance between the column foot and the camera's view of the floor point, over
/// floor points that are no calibration spot, at heights between and beyond the fitted ones, seen
/// as floor targets (floor prior) and as torso-high targets (the default prior at its height).
fn held_out_worst(cal: &Calibration, k: &Intrinsics, m: &Mount, d_max: f64, log: bool) -> f64 {
    let mut worst = 0.0f64;
    for (z, model) in [
        (0.0, GroundDepth::FLOOR),
        (DEFAULT_REFLECTOR_HEIGHT_M, GroundDepth::default()),
    ] {
        let mut proj = cal.projector(d_max);
        proj.ground_depth = model;
        for h in [1.25, 1.75, 2.25, 3.0] {
            assert!(!HEIGHTS_M.contains(&h));
            for (x, y) in [(0.5, 4.5), (-1.2, 5.5), (1.5, 7.0), (-0.4, 9.0), (0.0, 4.0)] {
                let Some(want) = m.project_body(k, [x, y, -h]).filter(|uv| k.contains(*uv)) else {
                    continue;
                };
                let col = proj
                    .project(&ideal_detection(m, x, y, z, h), h)
                    .unwrap_or_else(|| panic!("h {h} ({x}, {y}, {z}): not projected"));
                let err = (col.u - want[0]).hypot(col.v_floor - want[1]);
                if log {
                    println!(
                        "h {h:.2} m, point ({x:+.1}, {y:.1}, {z:.1}) m: camera ({:.1}, {:.1}) px, \
                         radar + M ({:.1}, {:.1}) px, error {err:.2} px",
                        want[0], want[1], col.u, col.v_floor
                    );
                }
                // The column stands on the floor point and rises towards the image top.
                assert!(col.v_top < col.v_floor, "{col:?}");
                assert!(
                    (col.depth_m - (y - m.radar_offset_m[1])).abs() < 1e-3,
                    "{col:?}"
                );
                worst = worst.max(err);
            }
        }
    }
    worst
}
