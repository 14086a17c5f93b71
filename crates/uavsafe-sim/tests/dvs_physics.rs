//! The DVS model against physics: a moving edge of known contrast gives ln(I₁/I₀)/C events per pixel
//! it crosses, in the right polarity; on a static scene only noise fires, at its configured rate.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use uavsafe_sim::dvs::{DvsConfig, DvsSimulator};

const W: usize = 64;
const H: usize = 16;

/// An image bright (`hi`) left of column `edge` (sub-pixel, area-weighted) and dark (`lo`) right of it.
fn edge_image(edge: f64, hi: f32, lo: f32) -> Vec<f32> {
    let mut img = vec![0.0; W * H];
    for y in 0..H {
        for x in 0..W {
            let cover = (edge - x as f64).clamp(0.0, 1.0) as f32;
            img[y * W + x] = lo + (hi - lo) * cover;
        }
    }
    img
}

fn run_edge(cfg: DvsConfig, contrast: f32) -> (Vec<usize>, Vec<usize>) {
    let mut d = DvsSimulator::new(W, H, cfg, ChaCha8Rng::seed_from_u64(11));
    let mut ev = Vec::new();
    let lo = 0.05f32;
    // The bright side advances from column 8 to 56 at 0.25 px per step, 1 ms per step (slow enough
    // that the refractory period loses nothing).
    for k in 0..=192 {
        let edge = 8.0 + 0.25 * k as f64;
        d.step(k * 1000, &edge_image(edge, lo * contrast, lo), &mut ev);
    }
    let mut on = vec![0usize; W * H];
    let mut off = vec![0usize; W * H];
    for e in &ev {
        let i = e.y as usize * W + e.x as usize;
        if e.on { on[i] += 1 } else { off[i] += 1 }
    }
    // Events are in time order.
    assert!(ev.windows(2).all(|p| p[0].t_us <= p[1].t_us));
    (on, off)
}

#[test]
fn moving_edge_fires_delta_log_over_threshold_events_per_pixel() {
    let cfg = DvsConfig {
        shot_noise_hz: 0.0,
        leak_hz: 0.0,
        threshold_sigma: 0.0,
        log_eps: 0.0,
        ..DvsConfig::default()
    };
    // ln(e^1.1) / 0.2 = 5.5: every crossed pixel fires exactly 5 ON events, no OFF.
    let (on, off) = run_edge(cfg, 1.1f32.exp());
    for y in 0..H {
        for x in 9..55 {
            assert_eq!(on[y * W + x], 5, "pixel ({x},{y})");
        }
    }
    assert_eq!(off.iter().sum::<usize>(), 0);
    // Pixels the edge never reaches stay silent.
    assert_eq!(on[60], 0);
}

#[test]
fn threshold_mismatch_keeps_the_mean_count_near_delta_log_over_c() {
    let cfg = DvsConfig {
        shot_noise_hz: 0.0,
        leak_hz: 0.0,
        threshold_sigma: 0.03,
        log_eps: 0.0,
        ..DvsConfig::default()
    };
    let (on, _) = run_edge(cfg, 1.5f32.exp());
    let crossed: Vec<usize> = (0..H)
        .flat_map(|y| (9..55).map(move |x| y * W + x))
        .collect();
    let mean = crossed.iter().map(|&i| on[i] as f64).sum::<f64>() / crossed.len() as f64;
    // floor(1.5 / C) with C ~ N(0.2, 0.03): E ≈ 7.3 (7 when C > 0.1875, more below).
    assert!(
        (6.6..8.2).contains(&mean),
        "mean {mean} events per pixel, expected ≈ 1.5/0.2"
    );
    let spread = crossed.iter().map(|&i| on[i]).max().unwrap()
        - crossed.iter().map(|&i| on[i]).min().unwrap();
    assert!(spread >= 2, "mismatch should spread the counts");
}

#[test]
fn static_scene_fires_noise_at_the_configured_rate() {
    let cfg = DvsConfig {
        shot_noise_hz: 2.0,
        leak_hz: 0.5,
        ..DvsConfig::default()
    };
    let (w, h) = (100, 100);
    let mut d = DvsSimulator::new(w, h, cfg, ChaCha8Rng::seed_from_u64(5));
    let img = vec![0.2f32; w * h];
    let mut ev = Vec::new();
    for k in 0..=200 {
        d.step(k * 5_000, &img, &mut ev);
    }
    // 1 s × 10⁴ pixels × 2.5 Hz = 25 000 expected; Poisson σ = 158.
    let n = ev.len() as f64;
    assert!((n - 25_000.0).abs() < 800.0, "{n} noise events");
    let on = ev.iter().filter(|e| e.on).count() as f64;
    // Shot noise is balanced, leak is ON: 0.5·20 000 + 5 000 = 15 000 ON.
    assert!((on - 15_000.0).abs() < 600.0, "{on} ON events");
}
