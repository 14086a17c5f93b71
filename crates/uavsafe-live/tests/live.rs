//! The live path on short simulated recordings: the live tensor equals the training tensor
//! (`FrameDataset`), every simulated sensor fault is flagged within 3 frames of its onset, and
//! clean recordings of several scenes and seeds raise no false flag.

use std::path::{Path, PathBuf};

use uavsafe_data::calibration::{Calibration, Correspondence, fit};
use uavsafe_data::{FrameDataset, Recording, TensorSpec};
use uavsafe_live::health::{FaultKind, HealthConfig, Modality};
use uavsafe_live::replay::Replay;
use uavsafe_sensors::camera::{Intrinsics, Mount};
use uavsafe_sim::dataset::{SimOptions, simulate_recording};
use uavsafe_sim::{Condition, table};

/// Simulates acquisition `which` of the table (dataset seed `seed`) for `duration_s` into `dir`.
fn simulate(dir: &Path, which: &str, seed: u64, duration_s: f64, conditions: &[&str]) -> PathBuf {
    let spec = table::acquisitions(seed)
        .into_iter()
        .find(|s| s.name == which)
        .unwrap();
    let opts = SimOptions {
        duration_s,
        seed,
        conditions: conditions
            .iter()
            .map(|c| c.parse::<Condition>().unwrap())
            .collect(),
        ..SimOptions::default()
    };
    let out = dir.join(format!("{which}-{seed}"));
    simulate_recording(&spec, &opts, &out, &|_| {}).unwrap();
    out
}

/// An exact homography for the recording's camera and mount, fitted to ideal corner-reflector
/// correspondences (as `uavsafe-data/tests/projection.rs` does), so channel 5 has columns.
fn calibration(k: &Intrinsics, m: &Mount) -> Calibration {
    let mut corr = Vec::new();
    for h in [1.0, 1.5, 2.0, 2.5] {
        for (x, y) in [(-1.5, 4.0), (1.2, 4.2), (0.0, 5.0), (-2.0, 6.0), (2.0, 6.5)] {
            let p = [x, y, -h];
            let Some(uv) = m.project_body(k, p) else {
                continue;
            };
            let o = m.radar_offset_m;
            let d = [p[0] - o[0], p[1] - o[1], p[2] - o[2]];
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
    fit(&corr, k, m, true, "ideal").unwrap()
}

fn replay(
    dir: &Path,
    spec: TensorSpec,
    cal: Option<&Calibration>,
) -> (Recording, Vec<uavsafe_live::LiveFrame>) {
    let rec = Recording::open(dir).unwrap();
    let proj = cal.map(|c| c.projector(rec.meta().radar.d_max_m));
    let frames = Replay::open(&rec, spec, proj, HealthConfig::default())
        .unwrap()
        .collect::<Result<Vec<_>, _>>()
        .unwrap();
    (rec, frames)
}

#[test]
fn live_tensor_of_every_frame_equals_the_training_tensor() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = simulate(tmp.path(), "f-aisles-1", 3, 2.0, &[]);
    let rec = Recording::open(&dir).unwrap();
    let cal = calibration(&rec.meta().intrinsics, &rec.meta().mount);

    // The same recording with a constant altimeter reading: there holding the last sample (live)
    // and interpolating between samples (training) give the same height, so all 6 channels match.
    let flat = tmp.path().join("flat");
    std::fs::create_dir(&flat).unwrap();
    for f in std::fs::read_dir(&dir).unwrap() {
        let f = f.unwrap().path();
        std::fs::copy(&f, flat.join(f.file_name().unwrap())).unwrap();
    }
    let alt = std::fs::read_to_string(dir.join("altimeter.csv")).unwrap();
    let mut lines = alt.lines();
    let mut flat_alt = format!("{}\n", lines.next().unwrap());
    for l in lines {
        let t = l.split(',').next().unwrap();
        flat_alt.push_str(&format!("{t},1.75\n"));
    }
    std::fs::write(flat.join("altimeter.csv"), flat_alt).unwrap();

    for downscale in [1, 3] {
        let spec = TensorSpec { downscale };
        for (folder, all_channels) in [(&dir, false), (&flat, true)] {
            let ds =
                FrameDataset::new(std::slice::from_ref(folder), spec, Some(&cal), None).unwrap();
            let (rec, live) = replay(folder, spec, Some(&cal));
            assert_eq!(live.len(), ds.len(), "one live frame per RGB frame");
            // Bit-exact: compare the f32 bit patterns.
            let bits = |t: &[f32]| t.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            // Each tensor built into the last one's buffer, handed back poisoned, is the same.
            let proj = cal.projector(rec.meta().radar.d_max_m);
            let mut again = Replay::open(&rec, spec, Some(proj), HealthConfig::default()).unwrap();
            let mut k = 0;
            while let Some(mut f) = again.next_frame().unwrap() {
                assert!(
                    bits(&f.tensor) == bits(&live[k].tensor),
                    "recycled frame {k}"
                );
                f.tensor.fill(f32::NAN);
                again.recycle(f.tensor);
                k += 1;
            }
            assert_eq!(k, live.len());
            let (mut columns, mut radar_equal) = (0usize, 0usize);
            for (i, f) in live.iter().enumerate() {
                let s = ds.get(i).unwrap();
                assert_eq!(f.index, s.frame);
                let plane = s.height * s.width;
                assert_eq!(f.tensor.len(), 6 * plane);
                assert!(
                    bits(&f.tensor[..5 * plane]) == bits(&s.tensor[..5 * plane]),
                    "{folder:?} downscale {downscale} frame {i}: channels 0-4 differ"
                );
                let same5 = bits(&f.tensor[5 * plane..]) == bits(&s.tensor[5 * plane..]);
                radar_equal += same5 as usize;
                columns += f.stats.columns;
                if all_channels {
                    assert!(
                        same5,
                        "frame {i}: radar channel differs at constant altitude"
                    );
                } else if !same5 {
                    // Only the height may differ: live holds the sample at or before t.
                    let t = f.frame.t_us;
                    let held = rec
                        .altimeter()
                        .samples()
                        .iter()
                        .rev()
                        .find(|a| a.t_us <= t)
                        .map(|a| a.height_m as f64);
                    assert_ne!(held, rec.altimeter().height_at(t), "frame {i}");
                }
            }
            assert!(
                columns > 0,
                "{folder:?}: no radar column drawn; the check is empty"
            );
            eprintln!(
                "{folder:?} downscale {downscale}: {} frames, channels 0-4 bit-exact, radar channel \
                 bit-exact in {radar_equal}, {columns} columns drawn",
                live.len()
            );
        }
    }
}

/// The first frame at or after `from_s`, and the frames until `to_s`.
fn onset_frame(frames: &[uavsafe_live::LiveFrame], from_s: f64) -> usize {
    frames
        .iter()
        .position(|f| f.frame.t_us as f64 * 1e-6 >= from_s)
        .unwrap()
}

#[test]
fn every_simulated_fault_is_flagged_within_three_frames() {
    let tmp = tempfile::tempdir().unwrap();
    let faults: [(&str, Modality, FaultKind); 8] = [
        ("blackout@0.5-0.9", Modality::Rgb, FaultKind::Blackout),
        ("frozen@1.4-1.8", Modality::Rgb, FaultKind::Frozen),
        ("dvs-off@0.4-0.8", Modality::Dvs, FaultKind::Silence),
        ("hot-pixels:20@1.3-1.9", Modality::Dvs, FaultKind::HotPixels),
        (
            "radar-off@0.7-1.2",
            Modality::Radar,
            FaultKind::MissingFrames,
        ),
        (
            "altimeter-off@0.3-0.7",
            Modality::Altimeter,
            FaultKind::Dropout,
        ),
        (
            "altimeter-value:0@1.0-1.3",
            Modality::Altimeter,
            FaultKind::OutOfRange,
        ),
        (
            "altimeter-jump:5@1.7-2.1",
            Modality::Altimeter,
            FaultKind::Jump,
        ),
    ];
    let conditions: Vec<&str> = faults.iter().map(|f| f.0).collect();
    let dir = simulate(tmp.path(), "f-aisles-2", 5, 2.4, &conditions);
    let (_, frames) = replay(&dir, TensorSpec { downscale: 4 }, None);
    for (cond, modality, kind) in faults {
        let c: Condition = cond.parse().unwrap();
        let span = c.span();
        let k0 = onset_frame(&frames, span.from_s);
        let hit = frames[k0..]
            .iter()
            .take(4)
            .position(|f| {
                f.health
                    .faults
                    .iter()
                    .any(|x| x.modality == modality && x.kind == kind)
            })
            .unwrap_or_else(|| panic!("{cond}: not flagged within 3 frames of frame {k0}"));
        let f = &frames[k0 + hit];
        let z = &f.health.zeroing;
        match modality {
            Modality::Rgb => assert!(z.rgb, "{cond}: RGB not zeroed"),
            Modality::Dvs if kind == FaultKind::HotPixels => {
                assert!(!z.hot_pixels.is_empty(), "{cond}: hot pixels not masked")
            }
            Modality::Dvs => assert!(z.dvs, "{cond}: DVS not zeroed"),
            Modality::Radar => assert!(z.radar, "{cond}: radar not zeroed"),
            Modality::Altimeter if kind != FaultKind::Dropout => {
                assert!(z.radar, "{cond}: radar not zeroed for a wrong height")
            }
            Modality::Altimeter => {}
            Modality::Model => unreachable!("no simulated fault is a model fault"),
        }
        eprintln!(
            "{cond}: flagged {hit} frame(s) after onset frame {k0}: {}",
            f.health
                .faults
                .iter()
                .find(|x| x.kind == kind)
                .unwrap()
                .reason
        );
        // Once the fault is over (plus 3 frames to notice), the flag is gone.
        if let Some(to) = span.to_s {
            let k1 = onset_frame(&frames, to) + 3;
            if k1 < frames.len() {
                assert!(
                    !frames[k1].health.faults.iter().any(|x| x.kind == kind),
                    "{cond}: still flagged at frame {k1}"
                );
            }
        }
    }
}

#[test]
fn clean_recordings_raise_no_false_flags() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = HealthConfig::default();
    let max_gap_us = (1.5e6 / cfg.altimeter_rate_hz) as i64 + cfg.altimeter_jitter_us;
    let mut frames_seen = 0;
    for (which, seed) in [
        ("h-wall-1", 11),
        ("f-aisles-wall-2", 12),
        ("f-aisles-1", 13),
    ] {
        let dir = simulate(tmp.path(), which, seed, 2.0, &[]);
        let (rec, frames) = replay(&dir, TensorSpec { downscale: 4 }, None);
        let alt: Vec<i64> = rec.altimeter().samples().iter().map(|a| a.t_us).collect();
        for f in &frames {
            for x in &f.health.faults {
                // The altimeter model has genuine weak-return dropouts (no row written): a flag
                // is right when the file itself has no reading for longer than the threshold.
                if x.kind == FaultKind::Dropout {
                    let t = f.frame.t_us;
                    let last = alt.iter().rev().find(|&&a| a <= t).copied().unwrap_or(0);
                    assert!(
                        t - last > max_gap_us,
                        "{which}: dropout flagged at t = {t} but the last reading is at {last}"
                    );
                    continue;
                }
                panic!("{which} frame {}: false flag {x:?}", f.index);
            }
        }
        assert!(frames.iter().all(|f| !f.health.zeroing.rgb
            && !f.health.zeroing.dvs
            && f.health.zeroing.hot_pixels.is_empty()));
        frames_seen += frames.len();
    }
    assert!(frames_seen >= 150, "{frames_seen} frames");
}
