//! Radar projection against a known camera: synthetic corner-reflector correspondences at heights
//! 1–2.5 m → DLT → a detection's floor point must land where the camera sees that floor point, at
//! every altitude in 1–2.5 m (the point of eq. 9: one homography for all heights).

use uavsafe_data::calibration::{Correspondence, fit};
use uavsafe_data::projection::COLUMN_HEIGHT_M;
use uavsafe_sensors::Detection;
use uavsafe_sensors::camera::{Intrinsics, Mount};

fn mount() -> Mount {
    Mount {
        camera_pitch_deg: 12.0,
        // Radar 8 cm below and 3 cm in front of the camera.
        radar_offset_m: [0.0, 0.03, -0.08],
    }
}

/// What a level radar at `m.radar_offset_m` measures for the body-frame point `p`: slant range, and
/// the azimuth a horizontal antenna array measures, sin θ = (lateral offset) / r (TI's x = r·sin θ).
fn radar_of(m: &Mount, p: [f64; 3]) -> (f64, f64) {
    let o = m.radar_offset_m;
    let d = [p[0] - o[0], p[1] - o[1], p[2] - o[2]];
    let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    (r, (d[0] / r).asin())
}

fn correspondences(k: &Intrinsics, m: &Mount) -> Vec<Correspondence> {
    let mut out = Vec::new();
    for h in [1.0, 1.5, 2.0, 2.5] {
        for (x, y) in [
            (-1.5, 4.0),
            (1.2, 4.2),
            (0.0, 5.0),
            (-2.0, 6.0),
            (2.0, 6.5),
            (0.5, 8.0),
        ] {
            let p = [x, y, -h];
            let uv = m.project_body(k, p).unwrap();
            assert!(k.contains(uv), "reflector at {p:?} not in view: {uv:?}");
            let (r, az) = radar_of(m, p);
            out.push(Correspondence {
                range_m: r,
                azimuth_rad: az,
                height_m: h,
                u_px: uv[0],
                v_px: uv[1],
            });
        }
    }
    out
}

#[test]
fn floor_point_lands_where_the_camera_sees_it_at_every_altitude() {
    let k = Intrinsics::default();
    let m = mount();
    let cal = fit(&correspondences(&k, &m), &k, &m, true, "synthetic").unwrap();
    let proj = cal.projector(9.11);
    let mut errs = Vec::new();
    let mut top_errs = Vec::new();
    for hi in 0..=15 {
        let h = 1.0 + 0.1 * hi as f64;
        for (x, y) in [
            (-1.8, 3.9),
            (0.3, 4.3),
            (1.5, 4.8),
            (-0.7, 5.2),
            (2.4, 7.3),
            (-1.1, 8.6),
        ] {
            let p = [x, y, -h];
            let want = m.project_body(&k, p).unwrap();
            assert!(k.contains(want), "test point {p:?} not in view");
            let (r, az) = radar_of(&m, p);
            let det = Detection {
                t_us: 0,
                frame: 0,
                range_m: r as f32,
                azimuth_rad: az as f32,
                doppler_mps: 1.0,
                snr_db: 20.0,
            };
            let c = proj.project(&det, h).expect("in front of the camera");
            errs.push(((c.u - want[0]).powi(2) + (c.v_floor - want[1]).powi(2)).sqrt());
            // Top of the column: the camera's view of the point 1.5 m above the floor point.
            let top = m.project_body(&k, [x, y, -h + COLUMN_HEIGHT_M]).unwrap();
            top_errs.push((c.v_top - top[1]).abs());
            // Ground depth, not slant range: the value is the floor distance from the radar / d_max.
            let depth = y - m.radar_offset_m[1];
            assert!((c.depth_m - depth).abs() < 1e-4, "{} vs {depth}", c.depth_m);
        }
    }
    errs.sort_by(f64::total_cmp);
    top_errs.sort_by(f64::total_cmp);
    let (med, max) = (errs[errs.len() / 2], *errs.last().unwrap());
    println!(
        "floor point error over h = 1..2.5 m: median {med:.3} px, max {max:.3} px; column top max {:.3} px; fit reprojection median {:.3} max {:.3} px",
        top_errs.last().unwrap(),
        cal.reprojection_px_median,
        cal.reprojection_px_max
    );
    assert!(max < 3.0, "max floor point error {max} px");
    assert!(*top_errs.last().unwrap() < 3.0);
}

#[test]
fn literal_cos_depth_misplaces_points_when_the_radar_is_high() {
    // The paper's literal D = r·cosθ treats slant range as ground depth: at 2.5 m altitude a point
    // 4 m ahead is placed ~0.7 m too far, which the camera sees well above the true floor point.
    let k = Intrinsics::default();
    let m = mount();
    let cal = fit(&correspondences(&k, &m), &k, &m, true, "synthetic").unwrap();
    let mut literal = cal.projector(9.11);
    literal.slant_correction = false;
    let p = [0.0, 4.0, -2.5];
    let want = m.project_body(&k, p).unwrap();
    let (r, az) = radar_of(&m, p);
    let det = Detection {
        t_us: 0,
        frame: 0,
        range_m: r as f32,
        azimuth_rad: az as f32,
        doppler_mps: 1.0,
        snr_db: 20.0,
    };
    let c = literal.project(&det, 2.5).unwrap();
    assert!(want[1] - c.v_floor > 10.0, "{} vs {}", c.v_floor, want[1]);
}

#[test]
fn too_few_correspondences_is_a_clear_error() {
    let k = Intrinsics::default();
    let m = mount();
    let c = correspondences(&k, &m);
    let e = fit(&c[..5], &k, &m, true, "user.csv")
        .unwrap_err()
        .to_string();
    assert!(e.contains("user.csv") && e.contains("at least 8"), "{e}");
}

#[test]
fn columns_are_drawn_one_pixel_wide_nearer_wins() {
    let k = Intrinsics::default();
    let m = mount();
    let cal = fit(&correspondences(&k, &m), &k, &m, true, "synthetic").unwrap();
    let proj = cal.projector(9.11);
    let h = 1.8;
    let det = |p: [f64; 3]| {
        let (r, az) = radar_of(&m, p);
        Detection {
            t_us: 0,
            frame: 0,
            range_m: r as f32,
            azimuth_rad: az as f32,
            doppler_mps: 1.0,
            snr_db: 20.0,
        }
    };
    // Two detections 4 m and 7 m ahead, placed on the camera ray through u = 173.5 (mid-pixel):
    // the same image column, overlapping.
    let (w, hh) = (k.width as usize, k.height as usize);
    let mut img = vec![0.0f32; w * hh];
    let on_ray = |y: f64| {
        let z = m.body_to_camera([0.0, y, -h])[2];
        [0.5 * z / k.fx, y, -h]
    };
    let near = det(on_ray(4.0));
    let far = det(on_ray(7.0));
    let n = proj.draw(&[far, near], h, w, hh, 1, &mut img);
    assert_eq!(n, 2);
    let c_near = proj.project(&near, h).unwrap();
    let col = c_near.u.floor() as usize;
    let c_far = proj.project(&far, h).unwrap();
    assert_eq!(c_far.u.floor() as usize, col);
    // A row inside both columns (above the far floor point, below the near top) holds the nearer value.
    let row = c_far.v_floor.floor() as usize - 1;
    assert!(c_near.v_top < row as f64);
    assert!((img[row * w + col] - (4.0 - 0.03) / 9.11).abs() < 1e-3);
    // Below the far floor point only the near column: same value; above the near top only the far one.
    let row_far_only = c_near.v_top.floor() as usize - 2;
    assert!((img[row_far_only * w + col] - (7.0 - 0.03) / 9.11).abs() < 1e-3);
    let touched: std::collections::BTreeSet<usize> = (0..w * hh)
        .filter(|i| img[*i] != 0.0)
        .map(|i| i % w)
        .collect();
    assert_eq!(touched.len(), 1, "{touched:?}");
    assert!(img.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
}
