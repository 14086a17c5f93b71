//! Radar projection against a known camera: synthetic corner-reflector correspondences at heights
//! 1–2.5 m → DLT → a detection's floor point must land where the camera sees that floor point, at
//! every altitude in 1–2.5 m (the point of eq. 9: one homography for all heights); a reflector
//! above the floor (a person's torso, a reflector on a stand) with the ground-depth model's height
//! prior, in the fit with its true height.

use uavsafe_data::calibration::{Correspondence, fit};
use uavsafe_data::projection::{COLUMN_HEIGHT_M, GroundDepth};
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
                reflector_height_m: 0.0,
            });
        }
    }
    out
}

#[test]
fn floor_point_lands_where_the_camera_sees_it_at_every_altitude() {
    let k = Intrinsics::default();
    let m = mount();
    let cal = fit(
        &correspondences(&k, &m),
        &k,
        &m,
        GroundDepth::FLOOR,
        "synthetic",
    )
    .unwrap();
    // The test points are on the floor: the floor prior is exact for them.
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
    literal.ground_depth = GroundDepth::Literal;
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
    let cal = fit(
        &correspondences(&k, &m),
        &k,
        &m,
        GroundDepth::FLOOR,
        "synthetic",
    )
    .unwrap();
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

fn detection(r: f64, az: f64) -> Detection {
    Detection {
        t_us: 0,
        frame: 0,
        range_m: r as f32,
        azimuth_rad: az as f32,
        doppler_mps: 1.0,
        snr_db: 20.0,
    }
}

#[test]
fn a_raised_reflector_stands_on_its_floor_point_with_its_height_as_prior() {
    // A torso 1 m above the floor, 1–7 m ahead, also closer than the drone is high: with the
    // reflector-height prior equal to its height, the column's foot is the floor point below it
    // (where the camera sees that floor point) and the depth is its true ground depth; the floor
    // prior subtracts the whole altitude from the slant range and drops the near ones (D = 0).
    let k = Intrinsics::default();
    let m = mount();
    let z = 1.0;
    let cal = fit(
        &correspondences(&k, &m),
        &k,
        &m,
        GroundDepth::Slant {
            reflector_height_m: z,
        },
        "synthetic",
    )
    .unwrap();
    let proj = cal.projector(9.11);
    let mut floor = proj;
    floor.ground_depth = GroundDepth::FLOOR;
    let (mut worst, mut n, mut n_seen) = (0.0f64, 0, 0);
    let (mut floor_dropped, mut expect_dropped) = (0, 0);
    for h in [0.9, 1.5, 2.0, 2.6] {
        for (x, y) in [(0.3, 1.0), (-0.6, 1.6), (1.0, 2.5), (-1.5, 4.0), (2.5, 6.8)] {
            let (r, az) = radar_of(&m, [x, y, -h + z]);
            let c = proj.project(&detection(r, az), h).unwrap();
            // Feet below the image are not compared: there M extrapolates far from the
            // calibration spots, and the radar's 3 cm forward offset, which eq. 9's plane-to-plane
            // map cannot hold exactly, weighs more the nearer the point.
            if let Some(want) = m.project_body(&k, [x, y, -h]).filter(|uv| k.contains(*uv)) {
                worst = worst.max((c.u - want[0]).hypot(c.v_floor - want[1]));
                n_seen += 1;
            }
            assert!(
                (c.depth_m - (y - m.radar_offset_m[1])).abs() < 1e-6,
                "h {h} ({x}, {y}): depth {}",
                c.depth_m
            );
            let (d_floor, _) = floor.floor_point(r, az, h);
            floor_dropped += (d_floor == 0.0) as usize;
            // The floor prior takes r² − X² = D² + (h_r − z)² for h_r²: nothing is left of it
            // when D² < h_r² − (h_r − z)².
            let (hr, d) = (h + m.radar_offset_m[2], y - m.radar_offset_m[1]);
            expect_dropped += (d * d < hr * hr - (hr - z) * (hr - z)) as usize;
            n += 1;
        }
    }
    println!(
        "torso prior: worst foot error {worst:.3} px over {n_seen} feet in view; floor prior \
         dropped {floor_dropped}/{n}"
    );
    assert!(n_seen >= 10, "{n_seen}");
    assert!(worst < 3.0, "worst foot error {worst} px");
    assert_eq!(floor_dropped, expect_dropped);
    assert!(floor_dropped >= 4, "{floor_dropped}");
}

#[test]
fn the_fit_uses_each_reflectors_true_height() {
    // Reflectors on stands 0.3–0.9 m high: with their heights the fit recovers M (floor points at
    // unseen altitudes land within a few pixels); taken as floor reflectors, they are placed too
    // far and M comes out wrong by many pixels. The run-time model does not change M.
    let k = Intrinsics::default();
    let m = mount();
    let mut raised = correspondences(&k, &m);
    for (i, c) in raised.iter_mut().enumerate() {
        let z = 0.3 + 0.1 * (i % 7) as f64;
        // Same floor spot and pixel; the radar sees the reflector z above it.
        let (x, y) = floor_spot(&m, c);
        let (r, az) = radar_of(&m, [x, y, -c.height_m + z]);
        c.range_m = r;
        c.azimuth_rad = az;
        c.reflector_height_m = z;
    }
    let good = fit(&raised, &k, &m, GroundDepth::FLOOR, "raised").unwrap();
    let literal = fit(&raised, &k, &m, GroundDepth::Literal, "raised").unwrap();
    assert_eq!(good.homography, literal.homography);
    assert_eq!(literal.ground_depth, GroundDepth::Literal);
    let mut ignored = raised.clone();
    ignored.iter_mut().for_each(|c| c.reflector_height_m = 0.0);
    let biased = fit(&ignored, &k, &m, GroundDepth::FLOOR, "ignored").unwrap();
    let worst = |cal: &uavsafe_data::Calibration| {
        let proj = cal.projector(9.11);
        let mut w = 0.0f64;
        for h in [1.2, 1.8, 2.4] {
            for (x, y) in [(-1.8, 3.9), (0.3, 4.3), (1.5, 4.8), (2.4, 7.3)] {
                let want = m.project_body(&k, [x, y, -h]).unwrap();
                let (r, az) = radar_of(&m, [x, y, -h]);
                let c = proj.project(&detection(r, az), h).unwrap();
                w = w.max((c.u - want[0]).hypot(c.v_floor - want[1]));
            }
        }
        w
    };
    let (w_good, w_biased) = (worst(&good), worst(&biased));
    println!(
        "raised reflectors: worst floor error {w_good:.3} px with their heights, {w_biased:.2} px \
         taken as floor reflectors (fit median {:.3} vs {:.2} px)",
        good.reprojection_px_median, biased.reprojection_px_median
    );
    assert!(w_good < 3.0, "{w_good}");
    assert!(w_biased > 10.0, "{w_biased}");
}

/// The body-frame floor spot (x, y) of a floor-reflector correspondence built by
/// [`correspondences`].
fn floor_spot(m: &Mount, c: &Correspondence) -> (f64, f64) {
    let o = m.radar_offset_m;
    let x = c.range_m * c.azimuth_rad.sin();
    let dz = -c.height_m - o[2];
    let y = (c.range_m * c.range_m - x * x - dz * dz).sqrt();
    (x + o[0], y + o[1])
}
