//! `uavsafe detect` end to end: simulate a short recording (clean, and with an RGB blackout),
//! train a tiny checkpoint on the clean one (1 + 1 epochs at 65×86), run detect on both and check
//! the JSON lines, the summary line and that the blackout is flagged as an RGB fault.

use std::path::Path;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_uavsafe"))
}

fn ok(out: &std::process::Output, what: &str) {
    assert!(
        out.status.success(),
        "{what} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn simulate(out: &Path, condition: Option<&str>) {
    let mut c = bin();
    c.args([
        "simulate",
        "--only",
        "f-aisles-1",
        "--duration",
        "2",
        "--seed",
        "4",
        "--no-calibration",
        "--out",
    ])
    .arg(out);
    if let Some(cond) = condition {
        c.args(["--condition", cond]);
    }
    ok(&c.output().unwrap(), "simulate");
}

fn detect(rec: &Path, model: &Path, json: &Path, extra: &[&str]) -> serde_json::Value {
    let out = bin()
        .arg("detect")
        .arg("--recording")
        .arg(rec)
        .arg("--model")
        .arg(model)
        .arg("--json-out")
        .arg(json)
        .args(extra)
        .output()
        .unwrap();
    ok(&out, "detect");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let last = stdout.lines().last().expect("a summary line");
    serde_json::from_str(last).expect("the last stdout line is JSON")
}

#[test]
fn detect_reports_summary_and_flags_a_blackout() {
    let tmp = tempfile::tempdir().unwrap();
    let (clean, dark) = (tmp.path().join("clean"), tmp.path().join("dark"));
    simulate(&clean, None);
    simulate(&dark, Some("blackout@1"));
    let cfg = tmp.path().join("tiny.toml");
    std::fs::write(
        &cfg,
        "epochs_box = 1\nepochs_presence = 1\nbatch_size = 16\ncurriculum = \"saul\"\n\
         [model]\nheight = 65\nwidth = 86\n",
    )
    .unwrap();
    let run = tmp.path().join("run");
    let out = bin()
        .args(["train", "--config"])
        .arg(&cfg)
        .arg("--data")
        .arg(&clean)
        .arg("--out")
        .arg(&run)
        .output()
        .unwrap();
    ok(&out, "train");

    let rec = clean.join("f-aisles-1");
    let json = tmp.path().join("clean.jsonl");
    let gif = tmp.path().join("clean.gif");
    let s = detect(
        &rec,
        &run,
        &json,
        &[
            "--engine",
            "burn",
            "--gif",
            gif.to_str().unwrap(),
            "--loop",
            "2",
        ],
    );
    let labels = std::fs::read_to_string(rec.join("labels.csv")).unwrap();
    let frames = labels.lines().count() - 1;
    assert_eq!(s["engine"], "burn-flex");
    assert_eq!(s["frames"].as_u64().unwrap() as usize, 2 * frames);
    for k in ["fps", "latency_ms_mean", "latency_ms_std", "latency_ms_p99"] {
        assert!(s[k].as_f64().unwrap() > 0.0, "{k}: {}", s[k]);
    }
    assert!(s["latency_ms_p99"].as_f64() >= s["latency_ms_mean"].as_f64().map(|m| m * 0.5));
    assert!(s["faults_flagged"].is_u64());
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&json)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2 * frames);
    for l in &lines {
        let b = l["box"].as_array().unwrap();
        assert_eq!(b.len(), 4);
        let p = l["presence"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&p));
        assert_eq!(l["present"].as_bool().unwrap(), p >= 0.5);
        assert!(l["latency_ms"].as_f64().unwrap() > 0.0);
        // No RGB, DVS or radar fault on the clean recording.
        for m in l["degraded"].as_array().unwrap() {
            assert_eq!(m, "altimeter", "frame {}: {}", l["frame"], l["faults"]);
        }
    }
    assert!(std::fs::metadata(&gif).unwrap().len() > 1000);

    let s = detect(&dark.join("f-aisles-1"), &run, &json, &[]);
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&json)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let onset = lines
        .iter()
        .position(|l| l["t_us"].as_i64().unwrap() >= 1_000_000)
        .unwrap();
    let rgb = |l: &serde_json::Value| l["degraded"].as_array().unwrap().iter().any(|m| m == "rgb");
    assert!(
        lines[..onset].iter().all(|l| !rgb(l)),
        "RGB flagged before the blackout"
    );
    assert!(
        lines[onset..].iter().all(rgb),
        "every blacked-out frame is an RGB fault"
    );
    assert!(s["faults"]["rgb/blackout"].as_u64().unwrap() >= 1, "{s}");
    assert!(s["faults_flagged"].as_u64().unwrap() >= 1);
}
