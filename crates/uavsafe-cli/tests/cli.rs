//! End-to-end tests of the `uavsafe` binary: `inspect` on the real capture files of
//! ../shared/data, and the whole experiment (simulate → train → evaluate → report) on the `tiny`
//! preset, run twice to check that a finished experiment is resumed, not redone, and run a third
//! time beside it as a child process SIGKILLed at every stage and resumed, which must end with the
//! same predictions and report.

use std::io::Read;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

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

/// Where [`kill_and_resume`] kills the experiment: a stage, and how it is recognised from the
/// child's progress lines (stderr) so far and the files under its OUT folder.
struct KillPoint {
    stage: &'static str,
    now: fn(&[String], &Path) -> bool,
}

/// Recording folders under `dir` that are complete (have their `recording.toml`).
fn complete_recordings(dir: &Path) -> usize {
    std::fs::read_dir(dir).map_or(0, |entries| {
        entries
            .flatten()
            .filter(|e| e.path().join("recording.toml").is_file())
            .count()
    })
}

/// Every path under `dir`, relative to it, sorted.
///
/// The tree may be one a running experiment is writing: a temporary file or folder listed by
/// `read_dir` can be renamed before it is looked at, so an entry that is gone by then is skipped
/// (it is, by the time this returns, no longer part of the tree).
fn walk(dir: &Path) -> Vec<PathBuf> {
    let gone = |e: &std::io::Error| e.kind() == std::io::ErrorKind::NotFound;
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let entries = match std::fs::read_dir(&d) {
            Ok(entries) => entries,
            Err(e) if gone(&e) && d != dir => continue,
            Err(e) => panic!("{}: {e}", d.display()),
        };
        for e in entries.flatten() {
            let p = e.path();
            match e.file_type() {
                Ok(t) if t.is_dir() => stack.push(p.clone()),
                Ok(_) => {}
                Err(err) if gone(&err) => continue,
                Err(err) => panic!("{}: {err}", p.display()),
            }
            out.push(p.strip_prefix(dir).unwrap().to_path_buf());
        }
    }
    out.sort();
    out
}

const KILL_POINTS: [KillPoint; 6] = [
    KillPoint {
        stage: "simulation (one acquisition done, the others in progress)",
        now: |_, out| {
            complete_recordings(&out.join("data")) >= 1 && !out.join("data/dataset.toml").exists()
        },
    },
    KillPoint {
        stage: "simulation of the test conditions (one done)",
        now: |log, out| {
            log.iter().any(|l| l.contains("again under"))
                && std::fs::read_dir(out.join("conditions"))
                    .is_ok_and(|d| d.flatten().any(|c| complete_recordings(&c.path()) >= 1))
        },
    },
    KillPoint {
        stage: "tensor building",
        now: |log, _| log.iter().any(|l| l.contains("building the input tensors")),
    },
    KillPoint {
        stage: "training (after the first epoch)",
        now: |log, _| log.iter().any(|l| l.contains(" box epoch 1:")),
    },
    KillPoint {
        stage: "evaluation (first predictions written)",
        now: |_, out| {
            out.join("runs").is_dir()
                && walk(&out.join("runs"))
                    .iter()
                    .any(|p| p.ends_with("predictions.json"))
        },
    },
    KillPoint {
        stage: "aggregation and report",
        now: |log, _| log.iter().any(|l| l.contains("aggregating")),
    },
];

/// Runs the tiny experiment into `out` as a child process, SIGKILLs it at each of
/// [`KILL_POINTS`] in turn (each kill in the run resumed from the previous one), then runs it to
/// completion. Returns the progress log of every attempt.
fn kill_and_resume(out: &Path) -> Vec<String> {
    let mut logs = Vec::new();
    for point in KILL_POINTS {
        let mut child = bin()
            .args(["experiment", "--preset", "tiny", "--out"])
            .arg(out)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut stderr = child.stderr.take().unwrap();
        let (tx, rx) = mpsc::channel();
        let reader = std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            let mut line = Vec::new();
            while let Ok(n) = stderr.read(&mut buf) {
                if n == 0 {
                    break;
                }
                for &b in &buf[..n] {
                    if b == b'\n' || b == b'\r' {
                        let _ = tx.send(String::from_utf8_lossy(&line).into_owned());
                        line.clear();
                    } else {
                        line.push(b);
                    }
                }
            }
        });
        let mut log = Vec::new();
        let started = Instant::now();
        let status = loop {
            log.extend(rx.try_iter());
            if (point.now)(&log, out) {
                child.kill().unwrap();
                break child.wait().unwrap();
            }
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            assert!(
                started.elapsed() < Duration::from_secs(600),
                "no {} within 10 min:\n{}",
                point.stage,
                log.join("\n")
            );
            std::thread::sleep(Duration::from_millis(5));
        };
        reader.join().unwrap();
        log.extend(rx.try_iter());
        assert_eq!(
            status.signal(),
            Some(libc::SIGKILL),
            "the experiment was to be killed during {} but ended with {status}:\n{}",
            point.stage,
            log.join("\n")
        );
        logs.push(format!(
            "killed during {}:\n{}",
            point.stage,
            log.join("\n")
        ));
    }
    let last = bin()
        .args(["experiment", "--preset", "tiny", "--out"])
        .arg(out)
        .output()
        .unwrap();
    assert!(
        last.status.success(),
        "the resumed experiment failed:\n{}\n{}",
        logs.join("\n"),
        String::from_utf8_lossy(&last.stderr)
    );
    logs.push(String::from_utf8_lossy(&last.stderr).into_owned());
    logs
}

/// `OUT/report.md` with what may differ between two runs of one experiment replaced: the output
/// folder's path (in the notes), the wall time of the whole run and the per-stage wall and CPU
/// seconds (the stage names stay). Nothing else is excluded.
fn comparable_report(out: &Path) -> String {
    let text = std::fs::read_to_string(out.join("report.md"))
        .unwrap()
        .replace(out.to_str().unwrap(), "OUT");
    let mut timings = false;
    let mut lines = Vec::new();
    for l in text.lines() {
        if l.starts_with("## ") {
            timings = l == "## Time per stage";
        }
        if let Some(rest) = l.strip_prefix("Wall time ") {
            lines.push(format!(
                "Wall time (excluded){}",
                &rest[rest.find(';').unwrap_or(0)..]
            ));
        } else if timings && l.starts_with("| ") && !l.starts_with("| Stage") {
            lines.push(l.split(" | ").next().unwrap().to_string());
        } else {
            lines.push(l.to_string());
        }
    }
    lines.join("\n")
}

/// The killed and resumed experiment in `killed` ended where the uninterrupted one in `reference`
/// did: byte-identical predictions of every run, the same report but for timing, no temporary
/// left behind.
fn assert_same_outcome(reference: &Path, killed: &Path, logs: &[String]) {
    let preds = |out: &Path| -> Vec<PathBuf> {
        walk(&out.join("runs"))
            .into_iter()
            .filter(|p| p.ends_with("predictions.json"))
            .collect()
    };
    let want = preds(reference);
    assert_eq!(want.len(), 5, "{want:?}");
    assert_eq!(preds(killed), want);
    for p in &want {
        assert!(
            std::fs::read(reference.join("runs").join(p)).unwrap()
                == std::fs::read(killed.join("runs").join(p)).unwrap(),
            "{} differs after the kills:\n{}",
            p.display(),
            logs.join("\n")
        );
    }
    let (a, b) = (comparable_report(reference), comparable_report(killed));
    if a != b {
        let diff: Vec<String> = a
            .lines()
            .zip(b.lines())
            .filter(|(x, y)| x != y)
            .map(|(x, y)| format!("- {x}\n+ {y}"))
            .collect();
        panic!("report.md differs after the kills:\n{}", diff.join("\n"));
    }
    let left: Vec<PathBuf> = walk(killed)
        .into_iter()
        .filter(|p| p.file_name().is_some_and(uavsafe_fs::is_temporary_name))
        .collect();
    assert!(left.is_empty(), "temporaries left behind: {left:?}");
}

/// The causes that anyhow prints under `Caused by:` when `main` returns an error: one per line,
/// `    N: text` when there are several, `    text` when there is one; a blank line ends them.
fn causes(stderr: &str) -> Vec<String> {
    stderr
        .lines()
        .skip_while(|l| *l != "Caused by:")
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .map(|l| {
            let l = l.trim();
            match l.split_once(": ") {
                Some((n, rest)) if n.parse::<usize>().is_ok() => rest.to_string(),
                _ => l.to_string(),
            }
        })
        .collect()
}

/// Every cause of a failed command is printed once: an error's message says what failed at its
/// own level and leaves the why to its source (ARCHITECTURE.md, "Typed errors"), so the chain
/// never repeats.
fn assert_each_cause_once(err: &str) {
    let c = causes(err);
    assert!(!c.is_empty(), "no `Caused by:` list: {err}");
    for cause in &c {
        assert_eq!(
            err.matches(cause.as_str()).count(),
            1,
            "{cause:?} repeated in:\n{err}"
        );
    }
}

#[test]
fn a_nested_error_prints_its_cause_once() {
    let dir = tempfile::tempdir().unwrap();
    // `train` on a config file that is not there: the CLI's error → the model crate's I/O error
    // naming the file → the OS error. The oracle is what the OS says for that same read.
    let missing = dir.path().join("missing.toml");
    let os = std::fs::read(&missing).unwrap_err().to_string();
    let out = bin()
        .args(["train", "--config"])
        .arg(&missing)
        .arg("--data")
        .arg(dir.path())
        .arg("--out")
        .arg(dir.path().join("run"))
        .env_remove("RUST_BACKTRACE")
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("missing.toml"), "names the file: {err}");
    assert_eq!(
        err.matches(os.as_str()).count(),
        1,
        "the OS error once:\n{err}"
    );
    assert_each_cause_once(&err);

    // `inspect` on an AEDAT4 file whose IOHeader carries the identifier IOHE but a root offset
    // far past its 16 bytes: the reader's error names file and offset, the flatbuffers
    // verifier's finding is its cause, printed once.
    let p = dir.path().join("bad-header.aedat4");
    let mut bytes = b"#!AER-DAT4.0\r\n".to_vec();
    bytes.extend_from_slice(&16i32.to_le_bytes());
    bytes.extend_from_slice(&[0xFF; 4]);
    bytes.extend_from_slice(b"IOHE");
    bytes.extend_from_slice(&[0xFF; 8]);
    std::fs::write(&p, &bytes).unwrap();
    let out = bin()
        .arg("inspect")
        .arg(&p)
        .env_remove("RUST_BACKTRACE")
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad-header.aedat4") && err.contains("flatbuffer"),
        "{err}"
    );
    assert_each_cause_once(&err);
}

#[test]
fn tiny_experiment_runs_end_to_end_resumes_and_survives_sigkill() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("exp");
    // The killed run goes on beside the uninterrupted one, which is its reference (one tiny run
    // is about a minute on 2 cores; the two share them).
    let killed_dir = dir.path().join("killed");
    let killer = {
        let killed_dir = killed_dir.clone();
        std::thread::spawn(move || kill_and_resume(&killed_dir))
    };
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
        for key in [
            "rgb_frozen",
            "low_light",
            "lens_dirt",
            "rgb_frozen_monitored",
        ] {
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
        report.contains("| RGB frozen | RGB frozen, monitored | Low light | Lens dirt |"),
        "{report}"
    );
    assert!(report.contains("`low_light` = simulator condition `low-light:0.1`"));
    // The monitored frozen frame reads the plain one's recordings, simulated once.
    assert!(!out_dir.join("conditions/rgb_frozen_monitored").exists());
    assert!(report.contains("through the live sensor-health monitor"));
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

    let logs = killer.join().expect("the kill sequence");
    assert_same_outcome(&out_dir, &killed_dir, &logs);
}

/// Two folds (the two challenging fly acquisitions of a four-acquisition dataset, the paper's
/// fold rule), two models, one seed: the experiment writes an interim report after its first
/// fold, and `--report` writes one of the folds done without training the others.
#[test]
fn an_unfinished_experiment_has_an_interim_report_and_report_trains_nothing() {
    use uavsafe_experiment::{ExperimentPlan, FoldPlan, ModelKind};
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("exp");
    let mut plan = ExperimentPlan::tiny();
    plan.sim.only = Some(
        ["h-wall-1", "f-wall-1", "f-aisles-1", "f-aisles-gate-1"]
            .map(String::from)
            .to_vec(),
    );
    plan.folds = FoldPlan::Paper;
    plan.models = vec![ModelKind::Saul, ModelKind::RgbOnly];
    plan.conditions.clear();
    let plan_file = dir.path().join("plan.toml");
    std::fs::write(&plan_file, toml::to_string_pretty(&plan).unwrap()).unwrap();

    let run = bin()
        .args(["experiment", "--plan"])
        .arg(&plan_file)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "experiment failed:\n{log}");
    assert!(
        log.contains("writing the interim report of folds 1–1 of 2"),
        "{log}"
    );
    let results = || -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap()
    };
    let fold_names = |r: &serde_json::Value| -> Vec<String> {
        let run = &r["runs"][0];
        run["folds"]
            .as_array()
            .unwrap_or_else(|| panic!("{run}"))
            .iter()
            .map(|f| f["name"].as_str().unwrap().to_string())
            .collect()
    };
    let whole = results();
    assert!(
        whole.get("interim").is_none(),
        "the whole report is not interim"
    );
    assert_eq!(fold_names(&whole), ["fold-1", "fold-2"]);
    let frames = |r: &serde_json::Value| r["runs"][0]["pooled"]["frames"].as_u64().unwrap();

    // Fold 2 undone: its predictions gone, as if the experiment had been stopped in it.
    let fold2: Vec<PathBuf> = ["saul", "rgb_only"]
        .iter()
        .map(|m| out.join(format!("runs/{m}/seed-0/fold-2/predictions.json")))
        .collect();
    for p in &fold2 {
        std::fs::remove_file(p).unwrap();
    }
    let report = |dir: &Path| {
        bin()
            .args(["experiment", "--report", "--out"])
            .arg(dir)
            .output()
            .unwrap()
    };
    let look = report(&out);
    let log = String::from_utf8_lossy(&look.stderr);
    assert!(look.status.success(), "--report failed:\n{log}");
    assert!(log.contains("writing the report of 1 of 2 folds"), "{log}");
    assert!(log.contains("interim: 1 of 2 folds"), "{log}");
    assert!(
        fold2.iter().all(|p| !p.exists()),
        "--report predicted:\n{log}"
    );
    let r = results();
    assert_eq!(r["interim"]["folds_done"], serde_json::json!(["fold-1"]));
    assert_eq!(r["interim"]["folds_total"], 2);
    // Every figure rests on the first fold's test frames alone.
    assert_eq!(fold_names(&r), ["fold-1"]);
    assert!(frames(&r) > 0 && frames(&r) < frames(&whole));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.starts_with("# uavsafe experiment report (interim: 1 of 2 folds)"),
        "{md}"
    );

    let empty = dir.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let none = report(&empty);
    let err = String::from_utf8_lossy(&none.stderr);
    assert!(
        !none.status.success() && err.contains("no plan.toml"),
        "{err}"
    );
}

#[test]
fn a_measured_dry_run_scales_its_estimate_to_this_machine() {
    let dir = tempfile::tempdir().unwrap();
    let out = bin()
        .args([
            "experiment",
            "--preset",
            "quick",
            "--dry-run",
            "--measure",
            "--json",
        ])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let j = json_of(&out);
    let m = &j["machine"];
    let rate = m["bench_samples_per_s"].as_f64().unwrap();
    assert!(rate > 0.0, "{m}");
    // The machine's figure scales the plan's estimate by reference / measured.
    let factor = m["reference_samples_per_s"].as_f64().unwrap() / rate;
    let wall = j["estimate"]["wall_hours_2_cores"].as_f64().unwrap();
    assert!(
        (m["factor"].as_f64().unwrap() / factor - 1.0).abs() < 1e-9,
        "{m}"
    );
    assert!((m["wall_hours_2_cores"].as_f64().unwrap() / (wall * factor) - 1.0).abs() < 1e-9);
    // Without --measure nothing is timed.
    let out = bin()
        .args(["experiment", "--preset", "quick", "--dry-run", "--json"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(json_of(&out)["machine"].is_null());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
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
    assert_eq!(j["plan"]["conditions"].as_array().unwrap().len(), 4);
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
