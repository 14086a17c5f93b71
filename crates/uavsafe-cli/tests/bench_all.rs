//! `uavsafe bench all` runs every comparison on the real DAVIS346 file and a simulated recording,
//! and lists the peers it cannot run as skipped, with the reason (no figure is checked: speed is
//! measured by the command, never asserted in a test).

use std::path::Path;
use std::process::Command;

fn bench_all(extra: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_uavsafe"))
        .args(["bench", "all", "--seconds", "0.05"])
        .args(extra)
        .env_remove("UAVSAFE_PYTHON")
        .env_remove("ORT_DYLIB_PATH")
        .output()
        .expect("runs")
}

#[test]
fn every_comparison_has_our_figure_and_each_peer_a_figure_or_a_reason() {
    let real = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/dvs/davis346_aedat-crate.aedat4");
    let dir = tempfile::tempdir().unwrap();
    let json_out = dir.path().join("bench.json");
    let out = bench_all(&[
        "--aedat",
        real.to_str().unwrap(),
        "--python",
        "/nonexistent/python",
        "--rounds",
        "2",
        "--json",
        "--json-out",
        json_out.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["complete"], true);
    // The file holds what stdout printed.
    let file: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&json_out).unwrap()).unwrap();
    assert_eq!(
        v["rows"].as_array().unwrap().len(),
        file["rows"].as_array().unwrap().len()
    );
    let rows = v["rows"].as_array().unwrap();
    let find = |prefix: &str| {
        rows.iter()
            .find(|r| r["comparison"].as_str().unwrap().starts_with(prefix))
            .unwrap_or_else(|| panic!("no row {prefix}"))
    };
    for prefix in [
        "simulation",
        "AEDAT4 decoding, whole file (davis346_aedat-crate.aedat4)",
        "event frames",
        "range–Doppler",
        "training step",
        "inference",
        "live detect,",
        "live detect latency",
    ] {
        let r = find(prefix);
        assert!(r["ours"].as_f64().unwrap() > 0.0, "{r}");
        for p in r["peers"].as_array().unwrap() {
            // A figure and its ratio, or a reason and neither.
            match p["value"].as_f64() {
                Some(x) => assert!(x > 0.0 && p["ours_speedup"].as_f64().unwrap() > 0.0, "{p}"),
                None => assert!(
                    p["ours_speedup"].is_null() && !p["skipped"].as_str().unwrap().is_empty(),
                    "{p}"
                ),
            }
        }
    }
    // Live detection runs both pure-Rust engines, each with its own rows.
    for prefix in ["live detect,", "live detect latency"] {
        let engines: Vec<&str> = rows
            .iter()
            .filter(|r| r["comparison"].as_str().unwrap().starts_with(prefix))
            .map(|r| r["ours_name"].as_str().unwrap())
            .collect();
        assert_eq!(engines, ["burn-flex", "tract"], "{prefix}");
    }
    // The Rust peer is always there; the Python ones say which Python they could not use.
    let aedat = find("AEDAT4");
    let peers = aedat["peers"].as_array().unwrap();
    assert!(
        peers[0]["name"]
            .as_str()
            .unwrap()
            .starts_with("aedat crate")
    );
    assert!(peers[0]["value"].as_f64().is_some());
    // Both sides were measured in each of the two rounds; a figure is the median of its rounds,
    // and the ratio lies within the per-round ratios.
    let figures = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let (ours, crate_rounds) = (figures(&aedat["ours_rounds"]), figures(&peers[0]["rounds"]));
    assert_eq!((ours.len(), crate_rounds.len()), (2, 2));
    assert_eq!(aedat["ours"].as_f64(), Some((ours[0] + ours[1]) / 2.0));
    let (lo, hi) = (
        peers[0]["ours_speedup_range"][0].as_f64().unwrap(),
        peers[0]["ours_speedup_range"][1].as_f64().unwrap(),
    );
    let speedup = peers[0]["ours_speedup"].as_f64().unwrap();
    assert!(lo <= speedup && speedup <= hi, "{}", peers[0]);
    for p in &peers[1..] {
        assert!(
            p["skipped"]
                .as_str()
                .unwrap()
                .contains("/nonexistent/python"),
            "{p}"
        );
    }
    // Real time is the simulator's peer: its ratio is the real-time factor.
    let sim = find("simulation");
    assert_eq!(sim["peers"][0]["value"].as_f64(), Some(1.0));
    assert_eq!(sim["peers"][0]["ours_speedup"], sim["ours"]);
}

#[test]
fn a_run_stopped_part_way_leaves_the_rows_it_measured() {
    let dir = tempfile::tempdir().unwrap();
    let json_out = dir.path().join("bench.json");
    let mut child = Command::new(env!("CARGO_BIN_EXE_uavsafe"))
        .args(["bench", "all", "--seconds", "0.05", "--rounds", "1"])
        .args(["--python", "/nonexistent/python", "--json-out"])
        .arg(&json_out)
        .env_remove("UAVSAFE_PYTHON")
        .env_remove("ORT_DYLIB_PATH")
        // The killed run's scratch folder goes with the test's.
        .env("TMPDIR", dir.path())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("runs");
    // The file appears after the first row; stop the run there.
    let t0 = std::time::Instant::now();
    while !json_out.exists() {
        assert!(child.try_wait().unwrap().is_none(), "ended before a row");
        assert!(t0.elapsed().as_secs() < 300, "no row in 5 min");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json_out).unwrap())
        .expect("a whole JSON object (written atomically)");
    assert_eq!(v["complete"], false, "{v}");
    let rows = v["rows"].as_array().unwrap();
    assert!(!rows.is_empty() && rows.len() < 8, "{v}");
    assert!(
        rows[0]["comparison"]
            .as_str()
            .unwrap()
            .starts_with("simulation")
    );
    // The killed run's scratch folder stays until the next run, which removes it.
    let scratch = dir.path().join(format!("uavsafe-bench-all-{}", child.id()));
    assert!(scratch.is_dir());
    let out = Command::new(env!("CARGO_BIN_EXE_uavsafe"))
        .args(["bench", "all", "--aedat", "/nonexistent/x.aedat4"])
        .env("TMPDIR", dir.path())
        .output()
        .expect("runs");
    assert!(!out.status.success());
    assert!(!scratch.exists());
}

#[test]
fn a_missing_aedat_file_is_an_error_naming_it() {
    let out = bench_all(&[
        "--aedat",
        "/nonexistent/x.aedat4",
        "--python",
        "/nonexistent/python",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/nonexistent/x.aedat4"), "{err}");
}
