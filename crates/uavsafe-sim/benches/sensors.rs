//! Per-sensor cost of the simulator: one render, one DVS step, one APS exposure and one radar frame
//! (criterion), then the real-time factor of each model over a short acquisition (printed).
//!
//! `cargo bench -p uavsafe-sim --bench sensors`

use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use uavsafe_radar::{Detector, synthesize};
use uavsafe_sim::acquisition::{Setup, SimConfig};
use uavsafe_sim::aps::ApsSensor;
use uavsafe_sim::dvs::DvsSimulator;
use uavsafe_sim::radar_scene::scatterers;
use uavsafe_sim::render::{Image, Renderer};
use uavsafe_sim::table;

fn bench(c: &mut Criterion) {
    let cfg = SimConfig::default();
    let spec = table::acquisitions(0)
        .into_iter()
        .find(|a| a.name == "f-aisles-1")
        .expect("in table");
    let setup = Setup::for_spec(&spec, 5.0);
    let walker = setup.walker.as_ref().expect("a walker");
    let r = Renderer::new(cfg.intrinsics, cfg.mount);
    let mut img = Image::new(346, 260);
    let pose = setup.drone.pose(2.0);
    let body = walker.body(2.0);
    c.bench_function("render 346x260 f-aisles", |b| {
        b.iter(|| r.render(&setup.world, &pose, &body, &mut img))
    });
    let mut lum = Vec::new();
    img.luminance_into(&mut lum);
    let mut dvs = DvsSimulator::new(346, 260, cfg.dvs, ChaCha8Rng::seed_from_u64(1));
    let mut ev = Vec::new();
    let mut t = 0;
    c.bench_function("dvs step 346x260", |b| {
        b.iter(|| {
            t += 1000;
            ev.clear();
            dvs.step(t, &lum, &mut ev);
        })
    });
    let mut aps = ApsSensor::new(346, 260, cfg.aps, ChaCha8Rng::seed_from_u64(2));
    c.bench_function("aps exposure (4 sub-steps) + frame", |b| {
        b.iter(|| {
            for _ in 0..4 {
                aps.add(&img, 0.0025);
            }
            aps.finish(0, 10_000, &[])
        })
    });
    let mut det = Detector::new(&cfg.radar, &cfg.detector).expect("paper config");
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let parts = (walker.body(2.0), walker.part_velocities(2.0));
    let scat = scatterers(
        &setup.world,
        &cfg.mount,
        &pose,
        Some((&parts.0, &parts.1)),
        &[],
        &cfg.radar_scene,
    );
    c.bench_function(
        &format!("radar frame ({} scatterers) synth + detect", scat.len()),
        |b| {
            b.iter(|| {
                let cube = synthesize(&cfg.radar, &scat, &mut rng);
                det.detect(&cube, 0, 0).expect("detect")
            })
        },
    );
}

fn realtime_factors(_: &mut Criterion) {
    for name in ["h-wall-1", "f-aisles-1"] {
        match uavsafe_sim::bench::sensor_rates(name, 2.0, 0) {
            Ok(r) => println!(
                "{name}: real-time factor (simulated s / compute s) render {:.3}, APS {:.2}, DVS {:.2}, radar {:.2}, whole {:.3}; {:.0} renders per simulated s; {} events, {} detections",
                r.render_rtf,
                r.aps_rtf,
                r.dvs_rtf,
                r.radar_rtf,
                r.total_rtf,
                r.renders_per_s,
                r.stats.events,
                r.stats.detections
            ),
            Err(e) => println!("{name}: {e}"),
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench, realtime_factors
}
criterion_main!(benches);
