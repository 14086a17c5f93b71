//! End-to-end checks of the simulator: determinism (same seed → byte-identical recording folders),
//! label boxes against the analytic projection of the body, and the radar's Doppler threshold
//! rejecting static scatterers only while the drone hovers.

use std::path::Path;

use uavsafe_radar::{DetectorConfig, RadarParams, detect, synthesize};
use uavsafe_sensors::camera::{Intrinsics, Mount};
use uavsafe_sim::drone::DroneTrajectory;
use uavsafe_sim::labels::{MIN_VISIBLE_PIXELS, visible_box};
use uavsafe_sim::person::{Subject, Walker};
use uavsafe_sim::radar_scene::{RadarSceneConfig, scatterers};
use uavsafe_sim::render::{Image, Renderer};
use uavsafe_sim::world::World;
use uavsafe_sim::{SimConfig, SimOptions, simulate_dataset};

/// A quarter-resolution camera (173×130, same field of view) to keep the test short.
fn small_config() -> SimConfig {
    SimConfig::quarter_resolution()
}

fn read_all(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn same_seed_gives_byte_identical_recordings_and_resume_skips() {
    let tmp = tempfile::tempdir().unwrap();
    let mk = |sub: &str| SimOptions {
        out: tmp.path().join(sub),
        duration_s: 1.0,
        only: Some(vec!["f-aisles-1".into()]),
        seed: 42,
        threads: 2,
        calibration: false,
        config: small_config(),
        ..SimOptions::default()
    };
    let a = simulate_dataset(&mk("a"), &|_| {}).unwrap();
    let b = simulate_dataset(&mk("b"), &|_| {}).unwrap();
    let (fa, fb) = (
        read_all(&tmp.path().join("a/f-aisles-1")),
        read_all(&tmp.path().join("b/f-aisles-1")),
    );
    assert!(
        fa.len() >= 5,
        "{:?}",
        fa.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    assert_eq!(
        fa.iter().map(|f| &f.0).collect::<Vec<_>>(),
        fb.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    for (x, y) in fa.iter().zip(&fb) {
        assert!(x.1 == y.1, "{} differs", x.0);
    }
    let s = &a.simulated[0].1;
    assert_eq!(s.frames, 30);
    assert!(
        s.events > 1000,
        "a flying drone sees edges move: {} events",
        s.events
    );
    assert_eq!(s.radar_frames, 30);
    assert!((18..=21).contains(&s.altimeter_rows) || s.altimeter_rows >= 15);
    assert_eq!(b.simulated.len(), 1);
    // A second run finds the recording complete and skips it.
    let c = simulate_dataset(&mk("a"), &|_| {}).unwrap();
    assert!(c.simulated.is_empty() && c.skipped == vec!["f-aisles-1".to_string()]);
    assert!(tmp.path().join("a/dataset.toml").is_file());
    // A different seed gives a different recording.
    let mut o = mk("c");
    o.seed = 43;
    simulate_dataset(&o, &|_| {}).unwrap();
    let fc = read_all(&tmp.path().join("c/f-aisles-1"));
    assert!(fc.iter().zip(&fa).any(|(x, y)| x.1 != y.1));
    // Unknown names are refused with the list of known ones.
    let mut bad = mk("d");
    bad.only = Some(vec!["h-nowhere-1".into()]);
    let e = simulate_dataset(&bad, &|_| {}).unwrap_err().to_string();
    assert!(e.contains("h-nowhere-1") && e.contains("f-aisles-1"), "{e}");
}

#[test]
fn box_of_a_fully_visible_person_matches_the_projection_of_its_body() {
    let world = World::hall(-10.0, -5.0, 10.0, 20.0, 6.0, 3);
    let k = Intrinsics::default();
    let mount = Mount::default();
    let r = Renderer::new(k, mount);
    let pose = DroneTrajectory::steady([0.0, 0.0, 1.6], 0.0, 0.0).pose(0.0);
    for (id, x, y, t) in [
        (1u8, 0.0, 4.0, 0.3),
        (4, -1.0, 6.0, 0.8),
        (5, 0.8, 3.5, 1.1),
    ] {
        let walker = Walker::straight(Subject::get(id), x, y, 1.0, 0.2, 2.0);
        let body = walker.body(t);
        let mut img = Image::new(1, 1);
        r.render(&world, &pose, &body, &mut img);
        let vb = visible_box(&img.mask, 346, 260, MIN_VISIBLE_PIXELS);
        assert!(vb.present);
        // Analytic extent: project a dense set of points on every capsule's surface.
        let (mut u0, mut v0, mut u1, mut v1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for c in &body {
            for s in 0..=20 {
                let f = s as f64 / 20.0;
                let centre = [0, 1, 2].map(|i| c.a[i] + f * (c.b[i] - c.a[i]));
                for th in 0..24 {
                    for ph in 0..12 {
                        let (a, b) = (
                            th as f64 * std::f64::consts::TAU / 24.0,
                            ph as f64 * std::f64::consts::PI / 11.0,
                        );
                        let p = [
                            centre[0] + c.r * b.sin() * a.cos(),
                            centre[1] + c.r * b.sin() * a.sin(),
                            centre[2] + c.r * b.cos(),
                        ];
                        let uv = r.project(&pose, p).unwrap();
                        u0 = u0.min(uv[0]);
                        v0 = v0.min(uv[1]);
                        u1 = u1.max(uv[0]);
                        v1 = v1.max(uv[1]);
                    }
                }
            }
        }
        let expect = [u0 / 346.0, v0 / 260.0, u1 / 346.0, v1 / 260.0];
        for i in 0..4 {
            let tol = if i % 2 == 0 { 1.5 / 346.0 } else { 1.5 / 260.0 };
            assert!(
                (vb.bbox[i] as f64 - expect[i]).abs() < tol,
                "subject {id}: box {:?} vs projection {expect:?}",
                vb.bbox
            );
        }
    }
}

#[test]
fn static_scatterer_is_rejected_while_hovering_and_detected_while_flying() {
    let params = RadarParams::awr1443_paper();
    let det = DetectorConfig::paper();
    let mut world = World::hall(-15.0, -10.0, 15.0, 40.0, 6.0, 1);
    world.reflectors.clear();
    let mount = Mount::default();
    let target = [([0.5, 5.0, 1.5], 1.0)];
    let cfg = RadarSceneConfig::default();
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(3);
    let mut count = |speed: f64| {
        let tr = DroneTrajectory::steady([0.0, 0.0, 1.5], 0.0, speed);
        let mut hits = Vec::new();
        for f in 0..10u32 {
            let pose = tr.pose(f as f64 / 30.0);
            let s = scatterers(&world, &mount, &pose, None, &target, &cfg);
            let cube = synthesize(&params, &s, &mut rng);
            hits.extend(detect(&params, &det, &cube, 0, f));
        }
        hits
    };
    assert!(
        count(0.0).is_empty(),
        "hovering: static target must be rejected (|v| < v_min)"
    );
    let flying = count(1.0);
    assert!(
        flying.len() >= 8,
        "flying at 1 m/s: {} detections in 10 frames",
        flying.len()
    );
    for d in &flying {
        // Closing at 1 m/s · cos(azimuth) (negative = approaching), at the target's range.
        assert!((d.doppler_mps + 0.99).abs() < 0.15, "{d:?}");
        assert!((d.range_m - 5.0).abs() < 0.4, "{d:?}");
    }
}
