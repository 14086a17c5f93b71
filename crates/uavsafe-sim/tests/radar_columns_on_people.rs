//! Radar columns land on the person: simulated walking people 1–7 m ahead (nearer than the drone is
//! high, too), ±25° off boresight, at altitudes spanning those the acquisition table's drones fly,
//! seen by the simulated camera (the labelled visible box of `labels.rs`) and by the radar (the
//! simulator's body scatterers at their exact slant range and direction-cosine azimuth, and the same
//! scatterers through synthesis + the on-chip detection chain). Projected with the camera's true
//! homography (DLT on exact floor correspondences), the default ground-depth model (slant range,
//! person height prior) draws ≥ 95 % of the columns across the person's box, the floor-only prior
//! of before does not; the column's foot lands in the box as often as with exact depths.
//! Oracle: the camera's projection of the floor point below each scatterer ("truth" rows).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use uavsafe_data::calibration::{Correspondence, fit};
use uavsafe_data::projection::{
    COLUMN_HEIGHT_M, DEFAULT_REFLECTOR_HEIGHT_M, GroundDepth, RadarProjector,
};
use uavsafe_radar::{Detector, Scatterer, synthesize};
use uavsafe_sensors::Detection;
use uavsafe_sensors::camera::{Intrinsics, Mount};
use uavsafe_sim::SimConfig;
use uavsafe_sim::drone::{DroneTrajectory, FlightMode};
use uavsafe_sim::labels::{MIN_VISIBLE_PIXELS, VisibleBox, visible_box};
use uavsafe_sim::person::{BodyPart, Subject, Walker};
use uavsafe_sim::radar_scene::scatterers;
use uavsafe_sim::render::{Image, Renderer};
use uavsafe_sim::world::World;

/// Placements per altitude.
const PER_ALTITUDE: usize = 24;
/// Altitudes swept over 0.9–2.6 m.
const ALTITUDES: usize = 12;
/// Share of columns that must stand inside the person's box.
const BAR: f64 = 0.95;

/// Lowest and highest altitude of the table's random trajectories (both modes, many seeds).
fn table_altitudes() -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for mode in [FlightMode::Hover, FlightMode::Fly] {
        for seed in 0..64 {
            let tr = DroneTrajectory::random(mode, &mut ChaCha8Rng::seed_from_u64(seed));
            for k in 0..240 {
                let z = tr.pose(k as f64 * 0.5).pos[2];
                lo = lo.min(z);
                hi = hi.max(z);
            }
        }
    }
    (lo, hi)
}

/// M of the simulator's camera from exact floor-reflector correspondences.
fn true_projector(k: &Intrinsics, m: &Mount, d_max: f64) -> RadarProjector {
    let mut corr = Vec::new();
    for h in [0.9, 1.5, 2.0, 2.6] {
        for (x, y) in [(-1.0, 3.0), (1.0, 3.5), (0.0, 5.0), (-1.8, 6.5), (1.8, 6.5)] {
            let Some(uv) = m.project_body(k, [x, y, -h]).filter(|uv| k.contains(*uv)) else {
                continue;
            };
            let o = m.radar_offset_m;
            let d = [x - o[0], y - o[1], -h - o[2]];
            let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            corr.push(Correspondence {
                range_m: r,
                azimuth_rad: (d[0] / r).asin(),
                height_m: h,
                u_px: uv[0],
                v_px: uv[1],
                reflector_height_m: 0.0,
            });
        }
    }
    fit(&corr, k, m, GroundDepth::default(), "exact")
        .unwrap()
        .projector(d_max)
}

/// What the radar measures of a scatterer: slant range and the direction-cosine azimuth.
fn exact_detection(s: &Scatterer) -> Detection {
    let r = s.range_m();
    Detection {
        t_us: 0,
        frame: 0,
        range_m: r as f32,
        azimuth_rad: (s.pos[0] / r).asin() as f32,
        doppler_mps: s.radial_velocity_mps() as f32,
        snr_db: 30.0,
    }
}

/// Where one column ends up.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Fate {
    /// Ground depth 0 (the slant range is shorter than the assumed height difference) or no column.
    Dropped,
    /// Not drawn: off the image.
    OffImage,
    /// Drawn; per test of [`TESTS`], inside the box.
    Drawn { inside: [bool; 4] },
}

/// (downscale, margin in pixels of that downscale, foot test): the foot test asks for the column's
/// lowest drawn pixel inside the box; otherwise any drawn pixel of the column will do.
const TESTS: [(usize, f64, bool); 4] = [
    (1, 2.0, true),
    (4, 1.0, true),
    (1, 2.0, false),
    (4, 1.0, false),
];

/// A column in full-resolution pixels: (u, v of the floor point, v of the top).
type Px = (f64, f64, f64);

/// The fate of column `c` against the visible box `vb`.
fn fate(c: Option<Px>, k: &Intrinsics, vb: &VisibleBox) -> Fate {
    let Some((u, v_floor, v_top)) = c else {
        return Fate::Dropped;
    };
    let mut inside = [false; 4];
    for (i, &(s, margin, foot)) in TESTS.iter().enumerate() {
        // The pixels `RadarProjector::draw` fills at this downscale.
        let (w, hh) = (k.width as usize / s, k.height as usize / s);
        let sf = s as f64;
        let col = (u / sf).floor();
        let (a, b) = (v_top.min(v_floor), v_top.max(v_floor));
        let r0 = (a / sf).floor().max(0.0);
        let r1 = (b / sf).floor().min(hh as f64 - 1.0);
        if !(col >= 0.0 && col < w as f64) || r1 < r0 {
            return Fate::OffImage;
        }
        let [x1, y1, x2, y2] = vb.bbox.map(|v| v as f64);
        let (bx0, bx1) = (x1 * w as f64 - margin, x2 * w as f64 + margin);
        let (by0, by1) = (y1 * hh as f64 - margin, y2 * hh as f64 + margin);
        let rows = if foot {
            r1 + 1.0 > by0 && r1 < by1
        } else {
            r1 + 1.0 > by0 && r0 < by1
        };
        inside[i] = col + 1.0 > bx0 && col < bx1 && rows;
    }
    Fate::Drawn { inside }
}

/// The column of `det` under `proj` at altitude `h`; `None` where its ground depth is 0.
fn column(proj: &RadarProjector, det: &Detection, h: f64) -> Option<Px> {
    let (d, _) = proj.floor_point(det.range_m as f64, det.azimuth_rad as f64, h);
    proj.project(det, h)
        .filter(|_| d > 0.0)
        .map(|c| (c.u, c.v_floor, c.v_top))
}

/// Tallies of one ground-depth model over a set of columns.
#[derive(Debug, Default, Clone)]
struct Tally {
    n: usize,
    dropped: usize,
    off_image: usize,
    inside: [usize; 4],
    /// |u − u of the true floor point below the scatterer|, full-resolution pixels.
    lateral_px: Vec<f64>,
}

impl Tally {
    fn add(&mut self, f: Fate) {
        self.n += 1;
        match f {
            Fate::Dropped => self.dropped += 1,
            Fate::OffImage => self.off_image += 1,
            Fate::Drawn { inside } => {
                for (n, &hit) in self.inside.iter_mut().zip(&inside) {
                    *n += hit as usize;
                }
            }
        }
    }
    fn share(&self, k: usize) -> f64 {
        k as f64 / self.n.max(1) as f64
    }
    fn quantile(&self, q: f64) -> f64 {
        let mut v = self.lateral_px.clone();
        if v.is_empty() {
            return f64::NAN;
        }
        v.sort_by(f64::total_cmp);
        v[((v.len() - 1) as f64 * q).round() as usize]
    }
    fn line(&self, name: &str) -> String {
        let lateral = if self.lateral_px.is_empty() {
            "lateral: no truth".to_string()
        } else {
            format!(
                "lateral median {:5.2} px  p90 {:5.2} px",
                self.quantile(0.5),
                self.quantile(0.9)
            )
        };
        format!(
            "{name:<26} n {:5}  foot in box {:5.1} % (ds1 ±2) {:5.1} % (ds4 ±1)  column in box {:5.1} % {:5.1} %  dropped {:4.1} %  off image {:4.1} %  {lateral}",
            self.n,
            100.0 * self.share(self.inside[0]),
            100.0 * self.share(self.inside[1]),
            100.0 * self.share(self.inside[2]),
            100.0 * self.share(self.inside[3]),
            100.0 * self.share(self.dropped),
            100.0 * self.share(self.off_image),
        )
    }
}

/// The models compared: the default (person prior), the floor-only prior of before, the paper's.
fn models() -> [(&'static str, GroundDepth); 3] {
    [
        ("slant, person prior 1.0 m", GroundDepth::default()),
        ("slant, floor prior (old)", GroundDepth::FLOOR),
        ("literal r cos(theta)", GroundDepth::Literal),
    ]
}

#[test]
fn radar_columns_stand_inside_the_persons_box_at_every_table_altitude() {
    let cfg = SimConfig::default();
    let (k, m) = (cfg.intrinsics, cfg.mount);
    // The sweep spans the altitude envelope of drone.rs (1.2–2.25 m ± slow variation up to
    // 0.28 m); the table's trajectories stay inside it and reach near both ends.
    let (lo, hi) = (0.9, 2.6);
    let (t_lo, t_hi) = table_altitudes();
    assert!(
        t_lo >= lo && t_lo < 1.1 && t_hi > 2.4 && t_hi <= hi,
        "{t_lo} – {t_hi}"
    );
    let base = true_projector(&k, &m, cfg.radar.max_range_m());
    let renderer = Renderer::new(k, m);
    let world = World::hall(-15.0, -10.0, 15.0, 30.0, 6.0, 77);
    let mut detector = Detector::new(&cfg.radar, &cfg.detector).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    let mut img = Image::new(1, 1);
    let names = models();
    // [model]: exact scatterers (all parts), exact torso only, exact with the person nearer than
    // the drone is high, detections of the radar chain.
    let mut all = vec![Tally::default(); 4];
    let mut torso = vec![Tally::default(); 4];
    let mut near = vec![Tally::default(); 4];
    let mut chain = vec![Tally::default(); 3];
    let (mut placed, mut unseen, mut frames) = (0usize, 0usize, 0usize);
    for ai in 0..ALTITUDES {
        let h = lo + (hi - lo) * ai as f64 / (ALTITUDES - 1) as f64;
        let drone = DroneTrajectory::steady([0.0, 0.0, h], 0.0, 0.0);
        for pi in 0..PER_ALTITUDE {
            let subject = Subject::get((pi % 6) as u8 + 1);
            let dist = rng.random_range(1.0..7.0);
            let az = rng.random_range(-25f64..25.0).to_radians();
            let (x, y) = (dist * az.sin(), dist * az.cos());
            // Walking in any direction at about the subject's pace, caught at any gait phase.
            let heading = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            let speed = subject.speed_mps * rng.random_range(0.6..1.1);
            let t = rng.random_range(0.2..1.5);
            let (vx, vy) = (speed * heading.cos(), speed * heading.sin());
            let walker = Walker::straight(subject, x - vx * t, y - vy * t, vx, vy, 2.0);
            let pose = drone.pose(t);
            let body = walker.body(t);
            let vels = walker.part_velocities(t);
            renderer.render(&world, &pose, &body, &mut img);
            let vb = visible_box(&img.mask, img.width, img.height, MIN_VISIBLE_PIXELS);
            placed += 1;
            if !vb.present {
                // Nothing to label (e.g. a person 1 m away under a high drone is below the view).
                unseen += 1;
                continue;
            }
            let scat = scatterers(
                &world,
                &m,
                &pose,
                Some((&body, &vels)),
                &[],
                &cfg.radar_scene,
            );
            for s in &scat {
                let det = exact_detection(s);
                // The true floor point below the scatterer, in the camera.
                let b = [
                    s.pos[0] + m.radar_offset_m[0],
                    s.pos[1] + m.radar_offset_m[1],
                ];
                let truth = m.project_body(&k, [b[0], b[1], -h]);
                let truth_top = m.project_body(&k, [b[0], b[1], -h + COLUMN_HEIGHT_M]);
                let is_torso = s.rcs_m2 == BodyPart::Torso.rcs_m2();
                for i in 0..4 {
                    let c = match names.get(i) {
                        Some((_, model)) => {
                            let mut p = base;
                            p.ground_depth = *model;
                            column(&p, &det, h)
                        }
                        None => truth
                            .map(|f| (f[0], f[1], truth_top.map_or(f64::NEG_INFINITY, |t| t[1]))),
                    };
                    let f = fate(c, &k, &vb);
                    let lateral = c.zip(truth).map(|(c, t)| (c.0 - t[0]).abs());
                    let mut groups = vec![&mut all[i]];
                    if is_torso {
                        groups.push(&mut torso[i]);
                    }
                    if dist < h {
                        groups.push(&mut near[i]);
                    }
                    for g in groups {
                        g.add(f);
                        g.lateral_px.extend(lateral);
                    }
                }
            }
            // The same scatterers through synthesis, CFAR, grouping, angle FFT and v_min.
            let cube = synthesize(&cfg.radar, &scat, &mut rng);
            let dets = detector.detect(&cube, 0, frames as u32).unwrap();
            frames += 1;
            for det in &dets {
                for (i, (_, model)) in names.iter().enumerate() {
                    let mut p = base;
                    p.ground_depth = *model;
                    chain[i].add(fate(column(&p, det, h), &k, &vb));
                }
            }
        }
    }
    println!(
        "altitudes {lo:.2}–{hi:.2} m ({ALTITUDES} steps; the table's drones fly {t_lo:.2}–{t_hi:.2} m), {placed} people 1–7 m ahead, ±25°, \
         {unseen} not in view; {frames} radar frames"
    );
    for (label, tallies) in [
        ("exact scatterers, all parts", &all),
        ("exact scatterers, torso", &torso),
        ("exact, nearer than altitude", &near),
        ("detection chain", &chain),
    ] {
        println!("{label}:");
        for (i, t) in tallies.iter().enumerate() {
            let name = names.get(i).map_or("truth: floor point below", |n| n.0);
            println!("  {}", t.line(name));
        }
    }
    assert!(placed - unseen >= ALTITUDES * PER_ALTITUDE * 3 / 4);
    assert!(near[0].n > 50, "too few near placements: {}", near[0].n);
    assert!(chain[0].n > 100, "{} chain detections", chain[0].n);
    let (prior, floor, truth) = (0, 1, 3);
    let share = |t: &Tally, test: usize| t.share(t.inside[test]);
    for test in [2, 3] {
        // The drawn column crosses the person's box: with the person prior for ≥ 95 % of the
        // columns, exact or through the radar chain; with the floor prior of before for fewer.
        for t in [&all[prior], &torso[prior], &chain[prior]] {
            assert!(
                share(t, test) >= BAR,
                "test {test}: {}",
                t.line(names[prior].0)
            );
        }
        for t in [&all[floor], &chain[floor]] {
            assert!(
                share(t, test) < BAR,
                "test {test}: {}",
                t.line(names[floor].0)
            );
        }
        // People nearer than the drone is high: even exact depths leave columns out of the box
        // (a column 1.5 m high seen from above at 1 m can miss the view; a hand's floor point lies
        // ahead of the feet), so the bar is the exact depth's share; the floor prior loses most.
        assert!(
            share(&near[prior], test) >= share(&near[truth], test) - 0.05,
            "test {test}: {} vs {}",
            near[prior].line(names[prior].0),
            near[truth].line("truth")
        );
        assert!(
            share(&near[floor], test) < 0.5,
            "{}",
            near[floor].line(names[floor].0)
        );
    }
    for test in [0, 1] {
        // The column's foot in the box: the exact floor point below a scatterer reaches it only as
        // often as the body's geometry allows (the feet are lifted mid-stride, limbs swing ahead of
        // them); the person prior stays within 2 points of it, the floor prior far below.
        assert!(
            share(&all[prior], test) >= share(&all[truth], test) - 0.02,
            "test {test}: {} vs {}",
            all[prior].line(names[prior].0),
            all[truth].line("truth")
        );
        assert!(share(&all[floor], test) < share(&all[truth], test) - 0.2);
    }
    // The foot lands beside the true floor point: the person prior's lateral error is sub-pixel at
    // the median, the floor prior's several times larger.
    assert!(
        all[prior].quantile(0.5) < 1.0,
        "{}",
        all[prior].line(names[prior].0)
    );
    assert!(all[floor].quantile(0.5) > 3.0 * all[prior].quantile(0.5));
    assert!(
        all[prior].dropped * 100 <= all[prior].n,
        "{}",
        all[prior].line(names[prior].0)
    );
}

#[test]
fn the_default_prior_is_the_persons_rcs_weighted_mean_height() {
    // RCS-weighted mean height of the body's scatterers (capsule centres, radar_scene.rs), over a
    // gait cycle, for the six subjects; the default prior is that of the average subject.
    let mut means = Vec::new();
    for id in 1..=6 {
        let s = Subject::get(id);
        let w = Walker::straight(s, 0.0, 3.0, 0.0, s.speed_mps, 3.0);
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..50 {
            for c in w.body(0.5 + 0.03 * i as f64) {
                num += c.part.rcs_m2() * c.centre()[2];
                den += c.part.rcs_m2();
            }
        }
        means.push(num / den);
    }
    let mean = means.iter().sum::<f64>() / means.len() as f64;
    println!("RCS-weighted mean scatterer height per subject {means:.3?} m; mean {mean:.3} m");
    assert!(
        (mean - DEFAULT_REFLECTOR_HEIGHT_M).abs() < 0.05,
        "{mean} vs {DEFAULT_REFLECTOR_HEIGHT_M}"
    );
    // About the torso: well above the floor the old model assumed, below the radar of a drone at 1.5 m.
    assert!(means.iter().all(|&z| (0.85..1.2).contains(&z)), "{means:?}");
}
