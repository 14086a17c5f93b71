//! The simulated table as a detector's data set. Labels come from the geometry alone
//! (`acquisition::frame_labels`: the person mask the renderer would draw at each frame's
//! mid-exposure, exactly the labels a full simulation writes, without simulating any sensor): every
//! acquisition of 5 s or more holds both classes, about a quarter to a third of the frames show
//! nobody, the acquisitions differ in light, flight and subject, and a person behind an opaque wall
//! is labelled absent as YOLO would (the label follows what shows, not where the person is).

use rayon::prelude::*;
use uavsafe_sensors::camera::{Intrinsics, Mount};
use uavsafe_sim::acquisition::{
    AcquisitionSpec, LIGHT_LEVEL_RANGE, Setup, SimConfig, frame_labels,
};
use uavsafe_sim::drone::{DroneTrajectory, FlightMode};
use uavsafe_sim::labels::{FrameLabel, MIN_VISIBLE_PIXELS, visible_box};
use uavsafe_sim::person::{Subject, Walker};
use uavsafe_sim::render::Renderer;
use uavsafe_sim::scene::{self, Background};
use uavsafe_sim::table;

/// Frames per second of the APS.
const FPS: f64 = 30.0;

fn table_labels(seed: u64, duration_s: f64) -> Vec<(AcquisitionSpec, Vec<FrameLabel>)> {
    let cfg = SimConfig::default();
    table::acquisitions(seed)
        .into_par_iter()
        .map(|spec| {
            let setup = Setup::for_spec(&spec, duration_s);
            let labels = frame_labels(&setup, &cfg, duration_s).unwrap();
            (spec, labels)
        })
        .collect()
}

#[test]
fn every_acquisition_holds_both_classes_and_a_quarter_to_a_third_of_frames_are_empty() {
    for seed in [1, 2] {
        for duration in [5.0, 8.0, 10.0] {
            let all = table_labels(seed, duration);
            let (mut present, mut frames) = (0, 0);
            for (spec, labels) in &all {
                assert_eq!(labels.len(), (duration * FPS) as usize);
                let p = labels.iter().filter(|l| l.present).count();
                let absent = labels.len() - p;
                // At least 0.5 s with nobody in view and 1 s with the person in view, the test
                // candidates (fly, challenging) included.
                assert!(
                    absent as f64 >= 0.5 * FPS && p as f64 >= 1.0 * FPS,
                    "seed {seed}, {duration} s: {} has {p} present and {absent} absent frames",
                    spec.name
                );
                present += p;
                frames += labels.len();
            }
            let share = 1.0 - present as f64 / frames as f64;
            if duration >= 10.0 {
                assert!(
                    (0.25..=0.35).contains(&share),
                    "seed {seed}, {duration} s: absent share {share}"
                );
            } else {
                // Short acquisitions hold an episode out of view all the same: more of them empty.
                assert!((0.25..=0.5).contains(&share), "seed {seed}: {share}");
            }
        }
    }
}

#[test]
fn acquisitions_differ_in_light_flight_and_subject() {
    let specs = table::acquisitions(1);
    let setups: Vec<Setup> = specs.iter().map(|s| Setup::for_spec(s, 5.0)).collect();
    let spread = |v: &[f64]| {
        let (lo, hi) = v
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        s.dedup();
        (lo, hi, s.len())
    };
    // The light the renderer uses: 30 different levels over most of the range.
    let light: Vec<f64> = setups.iter().map(|s| s.world.light_level as f64).collect();
    let (lo, hi, n) = spread(&light);
    assert!(n == 30 && lo >= LIGHT_LEVEL_RANGE.0 as f64 && hi <= LIGHT_LEVEL_RANGE.1 as f64);
    assert!(hi - lo >= 0.5, "light levels {lo}..{hi}");
    // Altitude of the camera at the start, and forward speed of the fly acquisitions.
    let alt: Vec<f64> = setups.iter().map(|s| s.drone.pose(0.0).pos[2]).collect();
    let (lo, hi, n) = spread(&alt);
    assert!(
        n == 30 && hi - lo >= 0.5 && lo >= 0.9 && hi <= 2.6,
        "{lo}..{hi}"
    );
    let fly: Vec<f64> = specs
        .iter()
        .zip(&setups)
        .filter(|(a, _)| a.mode == FlightMode::Fly)
        .map(|(_, s)| {
            let p = (s.drone.pose(4.0).pos[1] - s.drone.pose(0.0).pos[1]) / 4.0;
            assert!((0.2..=0.5).contains(&p), "{p} m/s");
            p
        })
        .collect();
    assert_eq!(spread(&fly).2, 17);
    // Each subject walks five acquisitions: in five different shirts, at five heights (the body's
    // top), keeping their skin.
    for id in 1..=6u8 {
        let bodies: Vec<_> = specs
            .iter()
            .zip(&setups)
            .filter(|(a, _)| a.subject == id)
            .map(|(_, s)| {
                Walker::standing(s.walker.as_ref().unwrap().subject, 0.0, 3.0, 0.0).body(0.0)
            })
            .collect();
        assert_eq!(bodies.len(), 5);
        let tops: Vec<f64> = bodies
            .iter()
            .map(|b| {
                b.iter()
                    .map(|c| c.b[2].max(c.a[2]) + c.r)
                    .fold(0.0, f64::max)
            })
            .collect();
        assert_eq!(spread(&tops).2, 5, "subject {id}: heights {tops:?}");
        for (i, a) in bodies.iter().enumerate() {
            assert_eq!(a[0].colour, Subject::get(id).skin);
            for b in &bodies[i + 1..] {
                assert_ne!(a[1].colour, b[1].colour, "subject {id}: same shirt twice");
            }
        }
    }
}

#[test]
fn a_person_behind_the_gate_wall_is_absent_and_labelled_by_what_shows() {
    // The gate scene: a wall across the hall at y = 12 (frame from y = 11.95), opaque beyond
    // |x| = 1.5 up to the ceiling. A person stands at y = 14 and steps from behind the wall into
    // the gate's opening.
    let world = scene::build(Background::Gate, 1);
    let (k, mount) = (Intrinsics::default(), Mount::default());
    let r = Renderer::new(k, mount);
    let cam = [0.0, 0.0, 1.6];
    let pose = DroneTrajectory::steady(cam, 0.0, 0.0).pose(0.0);
    let s = Subject::get(4);
    let (radius, _) = s.envelope();
    let (y, wall_y, edge) = (14.0, 11.95, 1.5);
    let mut mask = Vec::new();
    let (mut hidden, mut sliver, mut shown) = (0, 0, 0);
    for i in 0..=250 {
        let x = 5.0 - i as f64 * 0.02;
        let body = Walker::standing(s, x, y, std::f64::consts::PI).body(0.0);
        r.person_mask(&world, &pose, &body, &mut mask);
        let vb = visible_box(&mask, 346, 260, MIN_VISIBLE_PIXELS);
        // Geometry: every ray from the camera to the body crosses the wall's plane beyond the
        // opening's edge (and below the ceiling), so nothing of the person can show.
        // (The body lies within `radius` of (x, y): its rays' slopes x'/y' are at least
        // (x - radius) / (y + radius).)
        let behind = (x - radius) / (y + radius) * wall_y > edge;
        if behind {
            assert_eq!(
                vb.pixels, 0,
                "x = {x}: {} px through an opaque wall",
                vb.pixels
            );
            hidden += 1;
        }
        // The label follows what shows: a sliver (a hand, a shoulder) is no person.
        assert_eq!(vb.present, vb.pixels >= MIN_VISIBLE_PIXELS, "x = {x}");
        if vb.pixels > 0 && !vb.present {
            sliver += 1;
        }
        if vb.present {
            shown += 1;
            // The box covers the visible part only: nothing right of the opening's edge.
            let u_edge = [0.0, 2.0]
                .map(|z| r.project(&pose, [edge, wall_y, z]).unwrap()[0])
                .into_iter()
                .fold(0.0, f64::max);
            assert!(
                vb.bbox[2] as f64 * 346.0 <= u_edge + 1.0,
                "x = {x}: {:?}",
                vb.bbox
            );
        }
    }
    assert!(
        hidden > 50 && sliver > 0 && shown > 50,
        "{hidden} {sliver} {shown}"
    );
}
