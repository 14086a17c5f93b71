//! The detection chain on synthetic frames, with physics as the oracle: point targets land in the
//! cell their range, speed and angle put them in; noise alone trips the CFAR at its design rate.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use uavsafe_radar::cfar::{Averaging, ca_cfar_pfa};
use uavsafe_radar::{Detector, DetectorConfig, RadarParams, Scatterer, Window, synthesize};
use uavsafe_sensors::Detection;

/// A 1 m² scatterer at `range` m, azimuth `az_deg`, moving radially at `v` m/s (positive away).
fn target(range: f64, az_deg: f64, v: f64, rcs: f64) -> Scatterer {
    let (s, c) = az_deg.to_radians().sin_cos();
    Scatterer {
        pos: [range * s, range * c, 0.0],
        vel: [v * s, v * c, 0.0],
        rcs_m2: rcs,
    }
}

fn run(
    params: &RadarParams,
    cfg: &DetectorConfig,
    scatterers: &[Scatterer],
    seed: u64,
) -> Vec<Detection> {
    let cube = synthesize(params, scatterers, &mut ChaCha8Rng::seed_from_u64(seed));
    Detector::new(params, cfg)
        .unwrap()
        .detect(&cube, 1234, 7)
        .unwrap()
}

fn assert_matches(d: &Detection, p: &RadarParams, range: f64, az_deg: f64, v: f64) {
    let (dr, dv, da) = (
        p.range_resolution_m(),
        p.velocity_resolution_mps(),
        p.angle_resolution_rad(),
    );
    assert!(
        (d.range_m as f64 - range).abs() <= dr,
        "range {} vs {range}",
        d.range_m
    );
    assert!(
        (d.doppler_mps as f64 - v).abs() <= dv,
        "doppler {} vs {v}",
        d.doppler_mps
    );
    assert!(
        (d.azimuth_rad as f64 - az_deg.to_radians()).abs() <= da,
        "azimuth {}° vs {az_deg}°",
        (d.azimuth_rad as f64).to_degrees()
    );
}

#[test]
fn point_target_is_found_in_its_cell_and_nowhere_else() {
    let p = RadarParams::awr1443_paper();
    let cfg = DetectorConfig::paper();
    for (i, &(r, az, v)) in [
        (4.0, 20.0, 1.5),
        (2.5, -35.0, -2.0),
        (7.3, 40.0, 3.3),
        (1.2, 0.0, -0.6),
    ]
    .iter()
    .enumerate()
    {
        let dets = run(&p, &cfg, &[target(r, az, v, 1.0)], 100 + i as u64);
        assert_eq!(dets.len(), 1, "target ({r} m, {az}°, {v} m/s): {dets:?}");
        assert_matches(&dets[0], &p, r, az, v);
        assert_eq!((dets[0].t_us, dets[0].frame), (1234, 7));
    }
}

#[test]
fn fast_target_angle_needs_the_tdm_compensation() {
    // At 3.6 m/s (30 Doppler bins) the second TX's antennas lag by π·30/64 = 1.47 rad; left
    // uncompensated, that step across the array biases the angle FFT's peak by about 6° at 30°.
    // With it, a 30 dB target's angle is estimated to well under a degree or two.
    let p = RadarParams::awr1443_paper();
    for (az, v) in [(30.0, 3.6), (-20.0, -3.6)] {
        let dets = run(&p, &DetectorConfig::paper(), &[target(3.0, az, v, 1.0)], 41);
        assert_eq!(dets.len(), 1, "{dets:?}");
        let got = (dets[0].azimuth_rad as f64).to_degrees();
        assert!((got - az).abs() < 2.5, "{got}° vs {az}°");
    }
}

#[test]
fn point_target_survives_the_two_pass_cfar() {
    let p = RadarParams::awr1443_paper();
    let cfg = DetectorConfig {
        doppler_cfar: true,
        ..DetectorConfig::paper()
    };
    let dets = run(&p, &cfg, &[target(5.5, -15.0, 2.2, 1.0)], 5);
    assert_eq!(dets.len(), 1, "{dets:?}");
    assert_matches(&dets[0], &p, 5.5, -15.0, 2.2);
}

#[test]
fn cfar_false_alarm_rate_on_noise_matches_its_design_value() {
    // Rectangular windows keep the 2-D DFT of white noise white, so every cell is an independent
    // sum of 8 exponential powers and the CA-CFAR design formula holds exactly.
    let p = RadarParams::awr1443_paper();
    for (threshold_db, frames) in [(3.0, 4u64), (4.0, 24)] {
        let cfg = DetectorConfig {
            range_window: Window::Rectangular,
            doppler_window: Window::Rectangular,
            threshold_db,
            range_averaging: Averaging::Ca,
            min_range_bin: 0,
            ..DetectorConfig::paper()
        };
        let mut det = Detector::new(&p, &cfg).unwrap();
        let mut hits = 0usize;
        let mut cells = 0usize;
        for f in 0..frames {
            let cube = synthesize(&p, &[], &mut ChaCha8Rng::seed_from_u64(1000 + f));
            hits += det.cfar_hits(&cube).unwrap().len();
            cells += det.searched_range_bins().len() * p.chirps_per_tx;
        }
        let pfa = ca_cfar_pfa(threshold_db, 2 * cfg.train_range, p.virtual_antennas());
        let expected = pfa * cells as f64;
        // Binomial count: allow 4 standard deviations.
        let sigma = expected.sqrt();
        assert!(
            (hits as f64 - expected).abs() < 4.0 * sigma,
            "threshold {threshold_db} dB: {hits} false alarms in {cells} cells, design {expected:.1}"
        );
        assert!(expected > 100.0, "test too weak: {expected}");
    }
}

#[test]
fn static_target_is_rejected_when_hovering_and_seen_when_flying_forward() {
    let p = RadarParams::awr1443_paper();
    let cfg = DetectorConfig::paper();
    let shelf = Scatterer {
        pos: [0.8, 3.0, 0.0],
        vel: [0.0; 3],
        rcs_m2: 3.0,
    };
    assert!(run(&p, &cfg, &[shelf], 11).is_empty());
    // Flying forward at 1 m/s: the shelf approaches at 1 m/s, radially 1 · cos(14.9°).
    let flying = Scatterer {
        vel: [0.0, -1.0, 0.0],
        ..shelf
    };
    let dets = run(&p, &cfg, &[flying], 11);
    assert_eq!(dets.len(), 1, "{dets:?}");
    let r = flying.range_m();
    assert_matches(
        &dets[0],
        &p,
        r,
        flying.azimuth_rad().to_degrees(),
        flying.radial_velocity_mps(),
    );
    assert!(dets[0].doppler_mps < 0.0, "approaching must be negative");
}

#[test]
fn two_targets_a_few_resolution_steps_apart_are_both_found() {
    let p = RadarParams::awr1443_paper();
    let cfg = DetectorConfig::paper();
    // Apart in range only (3.4 bins; each sits in the other's training cells, which CASO handles) ...
    let dets = run(
        &p,
        &cfg,
        &[target(3.0, 0.0, 1.2, 1.0), target(3.6, 0.0, 1.2, 1.0)],
        21,
    );
    assert_eq!(dets.len(), 2, "{dets:?}");
    assert_matches(&dets[0], &p, 3.0, 0.0, 1.2);
    assert_matches(&dets[1], &p, 3.6, 0.0, 1.2);
    // ... and in speed only (4 bins), at different angles.
    let dets = run(
        &p,
        &cfg,
        &[target(6.0, -25.0, 1.0, 1.0), target(6.0, 25.0, 1.5, 1.0)],
        22,
    );
    assert_eq!(dets.len(), 2, "{dets:?}");
    assert_matches(&dets[0], &p, 6.0, -25.0, 1.0);
    assert_matches(&dets[1], &p, 6.0, 25.0, 1.5);
}

#[test]
fn reported_snr_follows_the_link_budget() {
    // 1 m² at 5 m on boresight: ref_snr_db after the FFTs with rectangular windows, minus the
    // Hann windows' 2 × 1.76 dB processing loss with Hann. Range chosen on a bin centre (28 bins).
    let p = RadarParams::awr1443_paper();
    let r = 28.0 * p.range_resolution_m();
    let budget = p.ref_snr_db + 40.0 * (p.ref_range_m / r).log10();
    for (window, loss) in [(Window::Rectangular, 0.0), (Window::Hann, 2.0 * 1.76)] {
        let cfg = DetectorConfig {
            range_window: window,
            doppler_window: window,
            ..DetectorConfig::paper()
        };
        let dets = run(
            &p,
            &cfg,
            &[target(r, 0.0, 4.0 * p.velocity_resolution_mps(), 1.0)],
            31,
        );
        assert_eq!(dets.len(), 1, "{dets:?}");
        let want = budget - loss;
        assert!(
            (dets[0].snr_db as f64 - want).abs() < 1.5,
            "{window:?}: {} dB vs {want:.1} dB",
            dets[0].snr_db
        );
    }
    // 12.04 dB lower at twice the range (R⁻⁴), within the noise of the estimate.
    let cfg = DetectorConfig::paper();
    let near = run(&p, &cfg, &[target(r / 2.0, 0.0, 0.48, 1.0)], 32);
    let far = run(&p, &cfg, &[target(r, 0.0, 0.48, 1.0)], 33);
    let diff = (near[0].snr_db - far[0].snr_db) as f64;
    assert!((diff - 12.04).abs() < 2.0, "{diff}");
}

#[test]
fn misshapen_cube_is_an_error_not_a_panic() {
    let p = RadarParams::awr1443_paper();
    let mut det = Detector::new(&p, &DetectorConfig::paper()).unwrap();
    let cube = uavsafe_radar::AdcCube::zeros(32, 8, 64);
    let err = det.detect(&cube, 0, 0).unwrap_err();
    assert!(err.to_string().contains("32×8×64"), "{err}");
    let bad = DetectorConfig {
        train_range: 40,
        ..DetectorConfig::paper()
    };
    assert!(Detector::new(&p, &bad).is_err());
}
