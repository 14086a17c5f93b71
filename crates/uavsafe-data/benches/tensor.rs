//! Benchmarks: tensor assembly (frames/s at full resolution, no disk reads), eq. 8 event
//! accumulation (events/s) and, in the same run, tonic's event-frame transform on the same events
//! (via `UAVSAFE_PYTHON`), with the ratio.
//!
//! Run: `cargo bench -p uavsafe-data --bench tensor`.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use uavsafe_data::calibration::{Correspondence, fit};
use uavsafe_data::dvs::{DVS_WINDOW_US, DvsAccumulator};
use uavsafe_data::projection::RadarProjector;
use uavsafe_data::tensor::{TensorBuilder, TensorSpec};
use uavsafe_sensors::camera::{Intrinsics, Mount};
use uavsafe_sensors::{Detection, Event, Frame, PixelFormat};

const T_FRAME: i64 = 1_000_000;

fn events(n: usize, seed: u64) -> Vec<Event> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut v: Vec<Event> = (0..n)
        .map(|_| Event {
            t_us: T_FRAME - DVS_WINDOW_US + rng.random_range(0..DVS_WINDOW_US),
            x: rng.random_range(0..346),
            y: rng.random_range(0..260),
            on: rng.random_bool(0.5),
        })
        .collect();
    v.sort_by_key(|e| e.t_us);
    v
}

fn frame(seed: u64) -> Frame {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    Frame {
        t_us: T_FRAME,
        exposure_begin_us: T_FRAME - 5000,
        exposure_end_us: T_FRAME,
        width: 346,
        height: 260,
        format: PixelFormat::Bgr,
        pixels: (0..346 * 260 * 3).map(|_| rng.random()).collect(),
    }
}

/// A projector calibrated on exact correspondences of the default camera (pitch 12°).
fn projector() -> RadarProjector {
    let k = Intrinsics::default();
    let m = Mount::default();
    let mut corr = Vec::new();
    for h in [1.0, 1.5, 2.0, 2.5] {
        for (x, y) in [
            (-1.5, 4.0),
            (1.2, 4.2),
            (0.0, 5.0),
            (-2.0, 6.0),
            (2.0, 6.5),
            (0.5, 8.0),
        ] {
            let uv = m.project_body(&k, [x, y, -h]).unwrap();
            let r: f64 = (x * x + y * y + h * h).sqrt();
            corr.push(Correspondence {
                range_m: r,
                azimuth_rad: (x / r).asin(),
                height_m: h,
                u_px: uv[0],
                v_px: uv[1],
                reflector_height_m: 0.0,
            });
        }
    }
    fit(&corr, &k, &m, true, "bench").unwrap().projector(9.11)
}

/// tonic's ToFrame (one 10 ms bin, both polarities) on `ev`: events/s, or why it did not run.
fn tonic_rate(ev: &[Event]) -> Result<f64, String> {
    let py = std::env::var("UAVSAFE_PYTHON").map_err(|_| "UAVSAFE_PYTHON not set".to_string())?;
    let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
    let path = dir.path().join("events.bin");
    std::fs::write(&path, uavsafe_sensors::packed_event_records(ev)).map_err(|e| e.to_string())?;
    // The peer `uavsafe bench all` runs too: tonic's ToFrame over 2 s of wall time.
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../../bench/peers.py");
    let out = std::process::Command::new(py)
        .arg(script)
        .arg("tonic")
        .arg(&path)
        .arg("2")
        .output()
        .map_err(|e| e.to_string())?;
    if !out.status.success() {
        return Err(String::from_utf8_lossy(&out.stderr).into_owned());
    }
    // One JSON line, {"rate": events per second}.
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).map_err(|e| e.to_string())?;
    v["rate"]
        .as_f64()
        .ok_or_else(|| format!("tonic output: {v}"))
}

fn rate<F: FnMut()>(mut f: F) -> f64 {
    f();
    let (mut n, t0) = (0u64, Instant::now());
    while t0.elapsed() < Duration::from_secs(2) {
        f();
        n += 1;
    }
    n as f64 / t0.elapsed().as_secs_f64()
}

fn main() {
    let k = Intrinsics::default();
    let mut c = Criterion::default()
        .configure_from_args()
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1));

    // Tensor assembly at full resolution: 20 k events in the window (~2 Mev/s scene), 16 detections.
    let fr = frame(1);
    let ev = events(20_000, 2);
    let dets: Vec<Detection> = (0..16)
        .map(|i| Detection {
            t_us: T_FRAME - 5000,
            frame: 0,
            range_m: 2.0 + 0.4 * i as f32,
            azimuth_rad: -0.5 + 0.06 * i as f32,
            doppler_mps: 1.0,
            snr_db: 15.0,
        })
        .collect();
    let mut b = TensorBuilder::new(TensorSpec { downscale: 1 }, &k, Some(projector())).unwrap();
    let mut out = vec![0.0f32; b.len()];
    let cols = b
        .build(&fr, &ev, &dets, Some(1.5), &mut out)
        .unwrap()
        .columns;
    let mut g = c.benchmark_group("tensor");
    g.throughput(Throughput::Elements(1));
    g.bench_function("assemble_6x260x346_20k_events", |bch| {
        bch.iter(|| {
            b.build(black_box(&fr), black_box(&ev), &dets, Some(1.5), &mut out)
                .unwrap()
        })
    });
    g.finish();

    // Event accumulation alone, 1 M events in the window.
    let big = events(1_000_000, 3);
    let mut acc = DvsAccumulator::new(346, 260, 1);
    let (mut pos, mut neg) = (vec![0.0f32; 346 * 260], vec![0.0f32; 346 * 260]);
    let mut g = c.benchmark_group("dvs");
    g.throughput(Throughput::Elements(big.len() as u64));
    g.bench_function("eq8_accumulate_1M_events", |bch| {
        bch.iter(|| {
            acc.accumulate(black_box(&big), T_FRAME - DVS_WINDOW_US, DVS_WINDOW_US);
            acc.finish(DVS_WINDOW_US, &mut pos, &mut neg);
        })
    });
    g.finish();

    // Summary with rates and the ratio to tonic.
    let fps = rate(|| {
        b.build(&fr, &ev, &dets, Some(1.5), &mut out).unwrap();
    });
    let ev_rate = big.len() as f64
        * rate(|| {
            acc.accumulate(&big, T_FRAME - DVS_WINDOW_US, DVS_WINDOW_US);
            acc.finish(DVS_WINDOW_US, &mut pos, &mut neg);
        });
    println!(
        "summary: tensor assembly {fps:.0} frames/s (6x260x346, 20k events, {cols} radar columns; goal >= 500)"
    );
    println!(
        "summary: eq. 8 accumulation {:.1} M events/s (goal >= 100)",
        ev_rate / 1e6
    );
    match tonic_rate(&big) {
        Ok(t) => println!(
            "summary: tonic ToFrame {:.1} M events/s; uavsafe eq. 8 / tonic = {:.1}x (goal >= 5)",
            t / 1e6,
            ev_rate / t
        ),
        Err(e) => println!("summary: tonic not measured: {e}"),
    }
}
