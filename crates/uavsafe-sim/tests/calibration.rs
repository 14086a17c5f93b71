//! The calibration recording: with the Doppler threshold disabled, the static corner reflector on
//! its stand under the hovering drone is detected at its true slant range and azimuth at every
//! height and spot, and the reflector rows give its height and the true pixel of its floor point
//! through the camera model.

use uavsafe_sensors::camera::Intrinsics;
use uavsafe_sim::calibration::{HEIGHTS_M, REFLECTOR_HEIGHT_M, SPOTS_M, run_calibration};
use uavsafe_sim::sink::MemorySink;
use uavsafe_sim::{SimConfig, SimOptions};

#[test]
fn reflector_is_detected_where_it_stands_at_every_height() {
    let opts = SimOptions {
        config: SimConfig {
            intrinsics: Intrinsics {
                width: 87,
                height: 65,
                fx: 62.5,
                fy: 62.5,
                cx: 43.5,
                cy: 32.5,
            },
            ..SimConfig::default()
        },
        ..SimOptions::default()
    };
    let hold_s = 0.1;
    let mut sink = MemorySink::new();
    let (stats, rows) = run_calibration(&opts, hold_s, &mut sink).unwrap();
    let segments = HEIGHTS_M.len() * SPOTS_M.len();
    assert_eq!(stats.radar_frames, 3 * segments);
    assert_eq!(rows.len(), 3 * segments);
    assert!(
        sink.events.is_empty(),
        "no DVS in the calibration recording"
    );
    for (k, seg) in rows.chunks(3).enumerate() {
        let h = HEIGHTS_M[k / SPOTS_M.len()];
        let (x, y) = SPOTS_M[k % SPOTS_M.len()];
        // The default mount has the radar at the camera, which is at the drone's height.
        let z = REFLECTOR_HEIGHT_M;
        let r_true = (x * x + y * y + (h - z) * (h - z)).sqrt();
        let az_true = x.atan2(y);
        for row in seg {
            assert_eq!((row.x_m, row.y_m, row.z_m), (x, y, z));
            // The floor point projects inside the full-size image.
            assert!(
                row.u_px > 0.0 && row.u_px < 346.0 && row.v_px > 0.0 && row.v_px < 260.0,
                "{row:?}"
            );
            let dets: Vec<_> = sink
                .detections
                .iter()
                .filter(|d| d.t_us == row.t_us)
                .collect();
            let best = dets
                .iter()
                .max_by(|a, b| a.snr_db.total_cmp(&b.snr_db))
                .unwrap_or_else(|| panic!("no detection at h = {h}, spot ({x}, {y})"));
            assert!(
                (best.range_m as f64 - r_true).abs() < 0.25,
                "h {h} ({x},{y}): {best:?} vs {r_true}"
            );
            assert!(
                (best.azimuth_rad as f64 - az_true).abs() < 0.2,
                "h {h} ({x},{y}): {best:?} vs {az_true}"
            );
            assert!(best.doppler_mps.abs() < 0.13, "static: {best:?}");
        }
    }
}
