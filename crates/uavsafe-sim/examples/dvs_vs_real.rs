//! Compares the simulated DVS with the real DAVIS346 capture shipped in `shared/data`: event rate per
//! pixel, ON/OFF balance, and the rate of isolated ("noise") events — events with no other event in
//! their 3×3 neighbourhood within ±10 ms, the background-activity criterion of DV's noise filter.
//!
//! `cargo run --release -p uavsafe-sim --example dvs_vs_real -- [REAL.aedat4] [SECONDS]`

use std::path::PathBuf;

use uavsafe_sensors::Event;
use uavsafe_sensors::aedat::{AedatReader, Packet};
use uavsafe_sim::acquisition::{self, Setup, SimConfig};
use uavsafe_sim::drone::DroneTrajectory;
use uavsafe_sim::sink::MemorySink;
use uavsafe_sim::table;

struct Stats {
    events: usize,
    on_fraction: f64,
    rate_per_pixel_hz: f64,
    isolated_fraction: f64,
    isolated_rate_per_pixel_hz: f64,
    active_pixel_fraction: f64,
    duration_s: f64,
}

fn stats(ev: &[Event], width: usize, height: usize) -> Stats {
    let n = width * height;
    let duration_s = if ev.len() > 1 {
        (ev[ev.len() - 1].t_us - ev[0].t_us) as f64 * 1e-6
    } else {
        0.0
    };
    // Last event time per pixel, scanning forwards and backwards, to find each event's nearest
    // neighbour in time within the 3×3 neighbourhood (itself excluded).
    let window = 10_000i64;
    let mut near = vec![false; ev.len()];
    for pass in 0..2 {
        let mut last = vec![i64::MIN / 4; n];
        let idx: Box<dyn Iterator<Item = usize>> = if pass == 0 {
            Box::new(0..ev.len())
        } else {
            Box::new((0..ev.len()).rev())
        };
        for i in idx {
            let e = ev[i];
            let (x, y) = (e.x as i64, e.y as i64);
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let (xx, yy) = (x + dx, y + dy);
                    if (dx, dy) == (0, 0)
                        || xx < 0
                        || yy < 0
                        || xx >= width as i64
                        || yy >= height as i64
                    {
                        continue;
                    }
                    if (e.t_us - last[(yy as usize) * width + xx as usize]).abs() <= window {
                        near[i] = true;
                    }
                }
            }
            last[e.y as usize * width + e.x as usize] = e.t_us;
        }
    }
    let isolated = near.iter().filter(|&&b| !b).count();
    let mut touched = vec![false; n];
    for e in ev {
        touched[e.y as usize * width + e.x as usize] = true;
    }
    let per = |k: usize| k as f64 / n as f64 / duration_s.max(1e-9);
    Stats {
        events: ev.len(),
        on_fraction: ev.iter().filter(|e| e.on).count() as f64 / ev.len().max(1) as f64,
        rate_per_pixel_hz: per(ev.len()),
        isolated_fraction: isolated as f64 / ev.len().max(1) as f64,
        isolated_rate_per_pixel_hz: per(isolated),
        active_pixel_fraction: touched.iter().filter(|&&b| b).count() as f64 / n as f64,
        duration_s,
    }
}

fn print(name: &str, s: &Stats) {
    println!(
        "{name:<28} {:>9} ev in {:>6.2} s | {:>7.2} ev/px/s | ON {:>5.1} % | isolated {:>5.1} % = {:>6.3} ev/px/s | pixels active {:>5.1} %",
        s.events,
        s.duration_s,
        s.rate_per_pixel_hz,
        100.0 * s.on_fraction,
        100.0 * s.isolated_fraction,
        s.isolated_rate_per_pixel_hz,
        100.0 * s.active_pixel_fraction
    );
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let real = args.get(1).map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../../shared/data/dvs/davis346_aedat-crate.aedat4"
        ))
    });
    let seconds: f64 = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(2.0);

    let reader = AedatReader::open(&real)?;
    let (w, h) = reader
        .streams()
        .iter()
        .find_map(|s| s.size)
        .map(|(w, h)| (w as usize, h as usize))
        .unwrap_or((346, 260));
    let mut ev = Vec::new();
    for p in reader {
        if let Packet::Events { events, .. } = p? {
            ev.extend(events);
        }
    }
    ev.sort_by_key(|e| e.t_us);
    println!("real file: {}", real.display());
    print("real DAVIS346", &stats(&ev, w, h));

    let cfg = SimConfig::default();
    for name in ["h-wall-1", "h-aisles-1", "f-aisles-1"] {
        let spec = table::acquisitions(0)
            .into_iter()
            .find(|a| a.name == name)
            .expect("in table");
        let setup = Setup::for_spec(&spec, seconds);
        let mut sink = MemorySink::new();
        acquisition::run(
            name,
            &setup,
            &cfg,
            &[],
            seconds,
            spec.seed,
            &mut sink,
            &mut |_| {},
        )?;
        print(&format!("simulated {name}"), &stats(&sink.events, 346, 260));
    }
    // Static camera, nobody walking: only the noise model fires (the real file's static regions).
    let spec = table::acquisitions(0)
        .into_iter()
        .find(|a| a.name == "h-wall-1")
        .expect("in table");
    let mut setup = Setup::for_spec(&spec, seconds);
    setup.drone = DroneTrajectory::steady([0.0, 0.0, 1.5], 0.0, 0.0);
    setup.walker = None;
    let mut sink = MemorySink::new();
    acquisition::run(
        "static",
        &setup,
        &cfg,
        &[],
        seconds,
        1,
        &mut sink,
        &mut |_| {},
    )?;
    print("simulated static camera", &stats(&sink.events, 346, 260));
    let quiet = SimConfig::default();
    println!(
        "simulator noise settings: shot {} Hz/px, leak {} Hz/px, threshold {} ± {}",
        quiet.dvs.shot_noise_hz,
        quiet.dvs.leak_hz,
        quiet.dvs.threshold_on,
        quiet.dvs.threshold_sigma
    );
    Ok(())
}
