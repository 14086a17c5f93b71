//! How the DVS output depends on how often the image is rendered: the events of one acquisition's
//! flight, rendered whole at fixed rates from 60 to 480 Hz, fed to the DVS model as the renderer
//! gives them and after a small optical blur (a binomial 3×3 kernel, σ ≈ 0.7 px, standing in for
//! the lens). Noise events are off, so every event comes from the image. A model that has converged
//! gives the same count at every rate.
//!
//! `cargo run --release -p uavsafe-sim --example render_rate -- [SECONDS] [SEED] [ACQUISITION ...]`
//!
//! Environment: `POINT=1` takes each pixel's texture at its centre (no footprint filtering);
//! `SUPERSAMPLE=s` renders s × s rays per pixel and averages them (the pixel's area, s² times the
//! cost); `WITH_PERSON=1` keeps the walking person (whose legs need more renders than these rates).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use uavsafe_sim::acquisition::{Setup, SimConfig};
use uavsafe_sim::dvs::{DvsConfig, DvsSimulator};
use uavsafe_sim::render::{Image, Renderer};
use uavsafe_sim::table;

/// Render rates compared, Hz (each a multiple of the one before, so they share instants).
const RATES_HZ: [u32; 4] = [60, 120, 240, 480];

/// `l` (row-major `w × h`) convolved with [1 2 1]/4 along rows, then columns (edges repeated).
fn blur(l: &[f32], w: usize, h: usize, out: &mut Vec<f32>) {
    let mut rows = vec![0.0f32; l.len()];
    for v in 0..h {
        let r = &l[v * w..(v + 1) * w];
        for u in 0..w {
            let (a, c) = (r[u.saturating_sub(1)], r[(u + 1).min(w - 1)]);
            rows[v * w + u] = 0.25 * a + 0.5 * r[u] + 0.25 * c;
        }
    }
    out.resize(l.len(), 0.0);
    for v in 0..h {
        let (up, down) = (v.saturating_sub(1), (v + 1).min(h - 1));
        for u in 0..w {
            out[v * w + u] =
                0.25 * rows[up * w + u] + 0.5 * rows[v * w + u] + 0.25 * rows[down * w + u];
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seconds: f64 = args.first().and_then(|s| s.parse().ok()).unwrap_or(2.0);
    let seed: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let names: Vec<String> = if args.len() > 2 {
        args[2..].to_vec()
    } else {
        vec!["h-wall-1".into(), "f-aisles-1".into()]
    };
    let with_person = std::env::var_os("WITH_PERSON").is_some();
    let cfg = SimConfig::default();
    let dvs_cfg = DvsConfig {
        shot_noise_hz: 0.0,
        leak_hz: 0.0,
        ..cfg.dvs
    };
    let ss: usize = std::env::var("SUPERSAMPLE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let k0 = cfg.intrinsics;
    let fine = uavsafe_sensors::camera::Intrinsics {
        width: k0.width * ss as u32,
        height: k0.height * ss as u32,
        fx: k0.fx * ss as f64,
        fy: k0.fy * ss as f64,
        cx: k0.cx * ss as f64,
        cy: k0.cy * ss as f64,
    };
    let mut renderer = Renderer::new(fine, cfg.mount);
    renderer.filter_textures = std::env::var_os("POINT").is_none();
    let (w, h) = (k0.width as usize, k0.height as usize);
    let mut fine_lum = Vec::new();
    let all = table::acquisitions(seed);
    println!("events over {seconds} s, seed {seed}, noise off; relative to 480 Hz in brackets");
    for name in &names {
        let Some(spec) = all.iter().find(|a| &a.name == name) else {
            eprintln!("{name}: not in the table");
            continue;
        };
        let setup = Setup::for_spec(spec, seconds);
        // Per rate: the DVS fed as rendered and blurred, and their event counts.
        let new_dvs = || DvsSimulator::new(w, h, dvs_cfg, ChaCha8Rng::seed_from_u64(seed));
        let mut dvs: Vec<[DvsSimulator; 2]> =
            RATES_HZ.iter().map(|_| [new_dvs(), new_dvs()]).collect();
        let mut counts = [[0usize; 2]; RATES_HZ.len()];
        let top = *RATES_HZ.last().expect("rates");
        let (mut img, mut lum, mut soft, mut ev) =
            (Image::new(1, 1), Vec::new(), Vec::new(), Vec::new());
        let steps = (seconds * top as f64).round() as u32;
        for k in 0..=steps {
            let t_s = k as f64 / top as f64;
            let t_us = (t_s * 1e6).round() as i64;
            let pose = setup.drone.pose(t_s);
            let body = setup
                .walker
                .as_ref()
                .filter(|_| with_person)
                .map(|wk| wk.body(t_s));
            let person = body.as_ref().map_or(&[][..], |b| &b[..]);
            renderer.render(&setup.world, &pose, person, &mut img);
            img.luminance_into(&mut fine_lum);
            lum.clear();
            lum.resize(w * h, 0.0);
            for v in 0..h * ss {
                for u in 0..w * ss {
                    lum[(v / ss) * w + u / ss] += fine_lum[v * w * ss + u] / (ss * ss) as f32;
                }
            }
            blur(&lum, w, h, &mut soft);
            for (i, &rate) in RATES_HZ.iter().enumerate() {
                if k % (top / rate) != 0 {
                    continue;
                }
                for (j, input) in [&lum, &soft].into_iter().enumerate() {
                    ev.clear();
                    dvs[i][j].step(t_us, input, &mut ev);
                    counts[i][j] += ev.len();
                }
            }
        }
        let last = counts[RATES_HZ.len() - 1];
        for (i, rate) in RATES_HZ.iter().enumerate() {
            let [p, b] = counts[i];
            println!(
                "{name} at {rate:3} Hz: as rendered {p:8} ({:.3}), blurred {b:8} ({:.3})",
                p as f64 / last[0].max(1) as f64,
                b as f64 / last[1].max(1) as f64
            );
        }
    }
}
