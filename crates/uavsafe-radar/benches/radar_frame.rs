//! Per-frame cost of `synthesize` and `detect` for 10/100/300 scatterers, with frames/s and the
//! real-time factor at 30 FPS; the range–Doppler step is compared with numpy (via UAVSAFE_PYTHON, bench/peers.py).

use std::hint::black_box;
use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use uavsafe_radar::{
    Detector, DetectorConfig, RadarParams, RangeDopplerProcessor, Scatterer, Window, synthesize,
};

/// `n` scatterers in front of the radar: 0.5–9 m, ±60° azimuth, ±20° elevation, ±3 m/s.
fn scene(n: usize, seed: u64) -> Vec<Scatterer> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let r: f64 = rng.random_range(0.5..9.0);
            let az: f64 = rng.random_range(-60f64..60.0).to_radians();
            let el: f64 = rng.random_range(-20f64..20.0).to_radians();
            let dir = [az.sin() * el.cos(), az.cos() * el.cos(), el.sin()];
            let v: f64 = rng.random_range(-3.0..3.0);
            Scatterer {
                pos: dir.map(|d| r * d),
                vel: dir.map(|d| v * d),
                rcs_m2: rng.random_range(0.05..2.0),
            }
        })
        .collect()
}

/// CPU time of this thread in seconds (Linux `/proc/thread-self/schedstat`), if available: on a
/// shared machine it measures the work, where wall time also counts waiting for a core.
fn thread_cpu_s() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    Some(s.split_whitespace().next()?.parse::<f64>().ok()? * 1e-9)
}

/// Frames per second of `f`, by CPU time where the OS reports it, else by wall time.
fn frames_per_second(mut f: impl FnMut()) -> f64 {
    f();
    let start = Instant::now();
    let cpu0 = thread_cpu_s();
    let mut n = 0u32;
    while start.elapsed() < Duration::from_millis(800) {
        f();
        n += 1;
    }
    let secs = match (cpu0, thread_cpu_s()) {
        (Some(a), Some(b)) if b > a => b - a,
        _ => start.elapsed().as_secs_f64(),
    };
    n as f64 / secs
}

fn bench(c: &mut Criterion) {
    let p = RadarParams::awr1443_paper();
    let cfg = DetectorConfig::paper();
    let mut group = c.benchmark_group("radar_frame");
    group.throughput(Throughput::Elements(1));
    group.sample_size(20);
    for n in [10usize, 100, 300] {
        let sc = scene(n, n as u64);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        group.bench_with_input(BenchmarkId::new("synthesize", n), &sc, |b, sc| {
            b.iter(|| synthesize(&p, black_box(sc), &mut rng))
        });
        let cube = synthesize(&p, &sc, &mut rng);
        let mut det = Detector::new(&p, &cfg).unwrap();
        group.bench_with_input(BenchmarkId::new("detect", n), &cube, |b, cube| {
            b.iter(|| det.detect(black_box(cube), 0, 0).unwrap())
        });
    }
    group.finish();

    println!(
        "\nper frame, one core, {} ({}×{}×{} cube):",
        if thread_cpu_s().is_some() {
            "by thread CPU time"
        } else {
            "by wall time"
        },
        p.chirps_per_tx,
        p.virtual_antennas(),
        p.samples_per_chirp
    );
    for n in [10usize, 100, 150, 300] {
        let sc = scene(n, n as u64);
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut det = Detector::new(&p, &cfg).unwrap();
        let fps_s = frames_per_second(|| {
            black_box(synthesize(&p, &sc, &mut rng));
        });
        let cube = synthesize(&p, &sc, &mut rng);
        let fps_d = frames_per_second(|| {
            black_box(det.detect(&cube, 0, 0).unwrap());
        });
        let both = 1.0 / (1.0 / fps_s + 1.0 / fps_d);
        println!(
            "  {n:>3} scatterers: synthesize {fps_s:>8.0} frames/s, detect {fps_d:>8.0} frames/s, \
             both {:.3} ms = {:.1}× real time at 30 FPS",
            1e3 / both,
            both / p.frame_rate_hz
        );
    }
    compare_with_numpy(&p);
}

fn compare_with_numpy(p: &RadarParams) {
    let cube = synthesize(p, &scene(100, 3), &mut ChaCha8Rng::seed_from_u64(3));
    let mut proc =
        RangeDopplerProcessor::new(cube.chirps, cube.samples, Window::Hann, Window::Hann);
    let fps = frames_per_second(|| {
        black_box(proc.process(&cube).unwrap().power());
    });
    println!(
        "range–Doppler step (Hann, FFTs, power sum): uavsafe-radar {:.1} µs/frame",
        1e6 / fps
    );
    let Ok(python) = std::env::var("UAVSAFE_PYTHON") else {
        println!("numpy comparison skipped: UAVSAFE_PYTHON not set");
        return;
    };
    let dir = std::env::temp_dir().join(format!("uavsafe-radar-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("cube.npy");
    std::fs::write(&path, uavsafe_radar::npy::cube_npy_bytes(&cube)).unwrap();
    // The peer `uavsafe bench all` runs too: frames/s of NumPy's step over 2 s of wall time.
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../bench/peers.py");
    let out = Command::new(python)
        .arg(script)
        .args(["numpy-rd", path.to_str().unwrap(), "2"])
        .output();
    let _ = std::fs::remove_dir_all(&dir);
    match out {
        Ok(o) if o.status.success() => {
            let v: serde_json::Value =
                serde_json::from_slice(&o.stdout).unwrap_or(serde_json::Value::Null);
            if let Some(rate) = v["rate"].as_f64() {
                println!(
                    "numpy {:.1} µs/frame (wall time): uavsafe-radar is {:.2}× numpy's speed",
                    1e6 / rate,
                    fps / rate
                );
            }
        }
        Ok(o) => println!(
            "numpy comparison failed: {}",
            String::from_utf8_lossy(&o.stderr)
        ),
        Err(e) => println!("numpy comparison failed: {e}"),
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
