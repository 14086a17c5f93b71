//! End-to-end tests of the `uavsafe` binary: `inspect` on the real capture files of
//! ../shared/data, and the whole experiment (simulate → train → evaluate → report) on the `tiny`
//! preset, run twice to check that a finished experiment is resumed, not redone.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_uavsafe"))
}

fn shared(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data")
        .join(rel)
}

fn json_of(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "uavsafe failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

#[test]
fn inspect_real_davis346_file() {
    let out = bin()
        .args(["inspect", "--json"])
        .arg(shared("dvs/davis346_aedat-crate.aedat4"))
        .output()
        .unwrap();
    let j = json_of(&out);
    // A DAVIS346 is 346 × 260 pixels; the file holds events, APS frames, IMU samples and triggers.
    assert_eq!(j["width"], 346);
    assert_eq!(j["height"], 260);
    for k in ["events", "frames", "imu", "triggers"] {
        assert!(j[k].as_u64().unwrap() > 0, "{k} = {}", j[k]);
    }
    assert!(j["events_on"].as_u64().unwrap() < j["events"].as_u64().unwrap());
    assert!(j["t_last_us"].as_i64().unwrap() > j["t_first_us"].as_i64().unwrap());
}

#[test]
fn inspect_real_ti_uart_capture() {
    let out = bin()
        .args(["inspect", "--json"])
        .arg(shared("radar/xwr16xx_sdk3_uart.dat"))
        .output()
        .unwrap();
    let j = json_of(&out);
    // The capture is an SDK 3.x out-of-box-demo log of 101 frames (DESIGN.md §9).
    assert_eq!(j["sdk"], 3);
    assert_eq!(j["frames"], 101);
    // Its expected-values CSV (decoded by another program) has one row per detected object
    // after the header, and a `# Frame ...` comment line before each frame.
    let csv = std::fs::read_to_string(shared("radar/xwr16xx_sdk3_uart.expected.csv")).unwrap();
    let objects = csv
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .count();
    assert_eq!(j["points"].as_u64().unwrap() as usize, objects);
}

#[test]
fn inspect_bad_file_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("broken.aedat4");
    std::fs::write(&p, b"#!AER-DAT4.0\r\n\x10\x00").unwrap();
    let out = bin().args(["inspect", "--json"]).arg(&p).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("broken.aedat4"), "error names the file: {err}");
    assert!(!err.contains("panicked"), "no panic: {err}");
}

#[test]
fn inspect_a_file_of_neither_format_is_an_error_saying_what_was_tried() {
    let dir = tempfile::tempdir().unwrap();
    // Empty, and bytes that hold neither the AEDAT4 header nor the TI magic word.
    let noise: Vec<u8> = (0..4096u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8 & 0xF0)
        .collect();
    for (name, bytes) in [("empty.aedat4", Vec::new()), ("noise.aedat4", noise)] {
        let p = dir.path().join(name);
        std::fs::write(&p, &bytes).unwrap();
        let out = bin().args(["inspect"]).arg(&p).output().unwrap();
        assert!(!out.status.success(), "{name} was accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(name) && err.contains("AEDAT4") && err.contains("UART"),
            "{err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn tiny_experiment_runs_end_to_end_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("exp");
    let run = || {
        bin()
            .args(["experiment", "--preset", "tiny", "--out"])
            .arg(&out_dir)
            .output()
            .unwrap()
    };
    let first = run();
    assert!(
        first.status.success(),
        "experiment failed:\n{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("results.json")).unwrap())
            .unwrap();
    assert!(results["wall_s"].as_f64().unwrap() > 0.0);
    let prior = results["prior_peak_f1"].as_f64().expect("prior_peak_f1");
    assert!((0.0..=1.0).contains(&prior), "prior baseline {prior}");
    for model in ["blackin", "saul", "early_fusion", "rgb_only", "dvs_only"] {
        for sensors in ["all", "rgb_fault", "no_dvs", "no_radar"] {
            let cell = &results["peak_f1"][model][sensors];
            let mean = cell["mean"]
                .as_f64()
                .unwrap_or_else(|| panic!("{model}/{sensors}: {cell}"));
            assert!((0.0..=1.0).contains(&mean), "{model}/{sensors}: {mean}");
            assert_eq!(cell["n"], 1);
        }
        // Faults that are not zeros: the test acquisition simulated again under each condition.
        for key in ["rgb_frozen", "low_light", "lens_dirt"] {
            let cell = &results["peak_f1"][model][key];
            let mean = cell["mean"]
                .as_f64()
                .unwrap_or_else(|| panic!("{model}/{key}: {cell}"));
            assert!((0.0..=1.0).contains(&mean), "{model}/{key}: {mean}");
            assert!(results["ap"][model][key]["mean"].is_f64());
        }
    }
    // Same scene, same seed, only the condition differs: the labels are those of the clean take,
    // while the RGB stream is not.
    let test_rec = std::fs::read_dir(out_dir.join("conditions/low_light"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .next()
        .expect("a test recording under low light");
    let clean = out_dir.join("data").join(&test_rec);
    let dim = out_dir.join("conditions/low_light").join(&test_rec);
    assert_eq!(
        std::fs::read(clean.join("labels.csv")).unwrap(),
        std::fs::read(dim.join("labels.csv")).unwrap()
    );
    assert_ne!(
        std::fs::read(clean.join("davis.aedat4")).unwrap(),
        std::fs::read(dim.join("davis.aedat4")).unwrap()
    );
    let meta = std::fs::read_to_string(dim.join("recording.toml")).unwrap();
    assert!(meta.contains("low-light:0.1"), "{meta}");
    for stage in ["simulate", "simulate_conditions", "train", "predict"] {
        let t = &results["stages"][stage];
        assert!(t["wall_s"].as_f64().unwrap() >= 0.0, "{stage}: {t}");
        assert!(t["cpu_s"].as_f64().unwrap() >= 0.0, "{stage}: {t}");
    }
    for f in [
        "report.md",
        "pr_curriculum.png",
        "pr_curriculum.svg",
        "pr_architecture.png",
    ] {
        assert!(out_dir.join(f).is_file(), "{f} missing");
    }
    let report = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    assert!(report.contains("SAUL") && report.contains("BlackIn"));
    assert!(
        report.contains("| RGB frozen | Low light | Lens dirt |"),
        "{report}"
    );
    assert!(report.contains("`low_light` = simulator condition `low-light:0.1`"));
    assert!(report.contains("## Deviations from the paper's protocol"));

    let second = run();
    assert!(second.status.success());
    let log = String::from_utf8_lossy(&second.stderr);
    assert_eq!(
        log.matches("done before, kept").count(),
        5,
        "every run of a finished experiment is kept, none redone:\n{log}"
    );
    assert!(
        !log.contains("simulating"),
        "nothing is simulated again:\n{log}"
    );
}

#[test]
fn paper_preset_dry_run_prints_the_plan_without_running_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = bin()
        .args(["experiment", "--preset", "paper", "--dry-run", "--json"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let j = json_of(&out);
    let e = &j["estimate"];
    // The paper's protocol (§V): the 30 acquisitions of Table II, 5 folds each testing on one
    // challenging fly acquisition, full 260 × 346 input, 300 + 40 epochs; 5 models × 3 seeds.
    assert_eq!(e["recordings"], 30);
    let folds = e["folds"].as_array().unwrap();
    assert_eq!(folds.len(), 5);
    for f in folds {
        assert_eq!(f[1], 29, "each fold trains on the other 29: {f}");
        assert!(f[2][0].as_str().unwrap().starts_with("f-aisles"), "{f}");
    }
    assert_eq!(e["runs"], 5 * 3 * 5);
    assert_eq!(e["input"], serde_json::json!([260, 346]));
    assert_eq!(e["epochs"], serde_json::json!([300, 40]));
    assert!(
        e["cpu_hours"].as_f64().unwrap() > 100.0,
        "no CPU runs it: {e}"
    );
    assert_eq!(j["plan"]["conditions"].as_array().unwrap().len(), 3);
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "a dry run writes nothing"
    );
    let text = bin()
        .args(["experiment", "--preset", "paper", "--dry-run"])
        .output()
        .unwrap();
    assert!(text.status.success());
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(
        text.contains("75 training runs") && text.contains("300 + 40 epochs"),
        "{text}"
    );
}
