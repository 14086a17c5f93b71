//! `uavsafe bench all`: every speed comparison with the peer a user would otherwise pick, in one
//! run, as a table and as JSON. Simulation against real time; AEDAT4 decoding against the `aedat`
//! crate, dv-processing and PyPI `aedat`; eq. 8 event frames against tonic; the range–Doppler step
//! against NumPy and OpenRadar; a training step against PyTorch; inference against onnxruntime and
//! PyTorch; live detection through burn flex and tract against onnxruntime. A peer that is not
//! installed is listed as skipped, with the reason. Rows with a peer that can be run again are
//! measured in alternating rounds (`bench_compare`).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::Context as _;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use uavsafe_data::dvs::DvsAccumulator;
use uavsafe_data::{Recording, TensorSpec};
use uavsafe_deploy::bench::{EngineTiming, bench_infer, bench_model};
use uavsafe_deploy::engine::{BurnEngine, Engine, EngineKind, open_engine};
use uavsafe_live::{DetectOptions, detect};
use uavsafe_nn::burn::tensor::Device;
use uavsafe_nn::{ModelConfig, TrainConfig};
use uavsafe_radar::{RadarParams, RangeDopplerProcessor, Scatterer, Window, synthesize};
use uavsafe_sensors::aedat::{AedatReader, Packet};

use crate::cmd::bench_compare::{Measure, Row, compare};

/// The Python peers (bench/peers.py), carried in the binary so that an installed `uavsafe` runs
/// them from anywhere.
const PEERS_PY: &str = include_str!("../../../../bench/peers.py");
/// The PyTorch training peer (bench/torch_train.py).
const TORCH_TRAIN_PY: &str = include_str!("../../../../bench/torch_train.py");

/// Acquisitions the simulation row writes per rayon thread: enough that each thread has more than
/// one, as in a whole dataset.
const SIM_ACQUISITIONS_PER_THREAD: usize = 2;

/// Seconds of each simulated acquisition, as in README's whole-dataset figure (30 × 5 s),
/// so that each acquisition's set-up weighs as it does there.
const SIM_SECONDS: f64 = 5.0;

/// Frames of live detection per `--seconds`: 1 000 at the default, so that the p99 is the tenth
/// slowest frame of the run rather than its one outlier.
const LIVE_FRAMES_PER_SECOND: f64 = 500.0;

/// Arguments of `uavsafe bench all`.
#[derive(clap::Args)]
pub struct Args {
    /// AEDAT 4.0 file to decode (default: the DVS file of the recording this command simulates).
    #[arg(long)]
    pub aedat: Option<PathBuf>,
    /// A Python with the peers (numpy, dv_processing, aedat, tonic, openradar); default
    /// $UAVSAFE_PYTHON, else ~/.cache/uavsafe/venv/bin/python where it exists.
    #[arg(long)]
    pub python: Option<PathBuf>,
    /// A Python with torch, for the training and PyTorch inference peers (default: --python).
    #[arg(long)]
    pub torch_python: Option<PathBuf>,
    /// Seconds of timed work per measurement (rates are taken over at least this long).
    #[arg(long, default_value_t = 2.0)]
    pub seconds: f64,
    /// Rounds of each comparison with in-process or scripted peers, ours and the peers alternating
    /// (a figure is the median of its rounds, a ratio the median of the per-round ratios).
    #[arg(long, default_value_t = 3)]
    pub rounds: usize,
    /// Also compare training at the full 6×260×346 (minutes on 2 cores, PyTorch too).
    #[arg(long)]
    pub full_size: bool,
    /// Also write the JSON here (atomically).
    #[arg(long)]
    pub json_out: Option<PathBuf>,
    /// Print the JSON instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Everything one run measured.
#[derive(Serialize)]
struct Report {
    /// `false` in the file a run writes after each row until its last: a run stopped part-way
    /// leaves the rows it measured.
    complete: bool,
    /// The CPU model, from /proc/cpuinfo.
    cpu: String,
    /// Logical cores.
    cores: usize,
    /// rayon threads (simulation, AEDAT read-ahead, burn flex).
    rayon_threads: usize,
    /// Threads of tract and onnxruntime.
    engine_threads: usize,
    /// One per comparison.
    rows: Vec<Row>,
}

/// Units per second of `step` (which returns the units it processed), after one untimed call,
/// over at least `seconds`.
fn rate(seconds: f64, mut step: impl FnMut() -> anyhow::Result<usize>) -> anyhow::Result<f64> {
    step()?;
    let t0 = Instant::now();
    let mut n = 0usize;
    loop {
        n += step()?;
        let dt = t0.elapsed().as_secs_f64();
        if dt >= seconds {
            return Ok(n as f64 / dt);
        }
    }
}

/// The Python to run peers with: `--python`, else $UAVSAFE_PYTHON, else the test venv if present.
fn default_python(arg: &Option<PathBuf>) -> Option<PathBuf> {
    if let Some(p) = arg {
        return Some(p.clone());
    }
    if let Some(p) = std::env::var_os("UAVSAFE_PYTHON") {
        return Some(PathBuf::from(p));
    }
    let venv = PathBuf::from(std::env::var_os("HOME")?).join(".cache/uavsafe/venv/bin/python");
    venv.exists().then_some(venv)
}

/// Runs `script` under `python` with `args` once `module` imports; its stdout parsed as JSON.
fn run_python(
    python: Option<&Path>,
    module: &str,
    script: &str,
    args: &[String],
) -> Result<serde_json::Value, String> {
    let py = python.ok_or("no Python (--python or UAVSAFE_PYTHON)")?;
    let import = Command::new(py)
        .args(["-c", &format!("import {module}")])
        .output()
        .map_err(|e| format!("{}: {e}", py.display()))?;
    if !import.status.success() {
        return Err(format!("{module} does not import in {}", py.display()));
    }
    let out = Command::new(py)
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .map_err(|e| format!("{}: {e}", py.display()))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(format!(
            "failed: {}",
            err.lines().last().unwrap_or("no message")
        ));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text.lines().last().unwrap_or("");
    serde_json::from_str(last).map_err(|e| format!("printed no JSON ({e}): {last}"))
}

/// A rate from bench/peers.py.
fn peer_rate(
    python: Option<&Path>,
    module: &str,
    kind: &str,
    input: &Path,
    seconds: f64,
) -> Result<f64, String> {
    let v = run_python(
        python,
        module,
        PEERS_PY,
        &[
            kind.to_string(),
            input.display().to_string(),
            seconds.to_string(),
        ],
    )?;
    v["rate"].as_f64().ok_or_else(|| format!("no rate in {v}"))
}

/// A bench/peers.py peer for [`compare`]: named by its distribution `dist` and version, measured
/// by `kind` on `input` with the module `module` imported.
fn py_peer<'a>(
    py: Option<&'a Path>,
    dist: &str,
    module: &'a str,
    kind: &'a str,
    input: &'a Path,
    seconds: f64,
) -> (String, Measure<'a>) {
    (
        py_version(py, dist),
        Box::new(move || peer_rate(py, module, kind, input, seconds)),
    )
}

/// The version of a Python package, for the table.
fn py_version(python: Option<&Path>, dist: &str) -> String {
    let Some(py) = python else {
        return dist.to_string();
    };
    let code = format!("import importlib.metadata as m; print(m.version('{dist}'))");
    match Command::new(py).args(["-c", &code]).output() {
        Ok(o) if o.status.success() => {
            format!("{dist} {}", String::from_utf8_lossy(&o.stdout).trim())
        }
        _ => dist.to_string(),
    }
}

/// Events in the whole file, decoded by the `aedat` crate into owned values as ours are.
fn aedat_crate_file(path: &Path) -> anyhow::Result<usize> {
    let decoder = ::aedat::base::Decoder::new_from_file(path)
        .map_err(|e| anyhow::anyhow!("aedat crate: {e}"))?;
    let mut n = 0;
    for p in decoder {
        let p = p.map_err(|e| anyhow::anyhow!("aedat crate: {e}"))?;
        match p.stream_id {
            0 => {
                let ev = ::aedat::events_generated::size_prefixed_root_as_event_packet(&p.buffer)
                    .context("aedat crate: event packet")?;
                let v: Vec<(i64, i16, i16, bool)> = ev
                    .elements()
                    .into_iter()
                    .flatten()
                    .map(|e| (e.t(), e.x(), e.y(), e.on()))
                    .collect();
                n += v.len();
                std::hint::black_box(v);
            }
            1 => {
                let f = ::aedat::frame_generated::size_prefixed_root_as_frame(&p.buffer)
                    .context("aedat crate: frame")?;
                std::hint::black_box(f.pixels().map(|p| p.to_vec()));
            }
            _ => {
                std::hint::black_box(&p.buffer);
            }
        }
    }
    Ok(n)
}

/// Events in the whole file, decoded by our reader.
fn ours_file(path: &Path) -> anyhow::Result<usize> {
    let mut n = 0;
    for p in AedatReader::open(path)? {
        if let Packet::Events { events, .. } = p? {
            n += events.len();
        }
    }
    Ok(n)
}

/// `ev` as the packed records bench/peers.py reads for tonic.
fn write_events(path: &Path, ev: &[uavsafe_sensors::Event]) -> anyhow::Result<()> {
    std::fs::write(path, uavsafe_sensors::packed_event_records(ev))
        .with_context(|| path.display().to_string())
}

/// A fixed scene of `n` scatterers 0.5–9 m in front of the radar, ±60° azimuth, ±3 m/s.
fn scene(n: usize) -> Vec<Scatterer> {
    (0..n)
        .map(|i| {
            let f = |k: u64| ((i as u64 * 2_654_435_761 + k * 40_503) % 1000) as f64 / 1000.0;
            let (r, az, v) = (
                0.5 + 8.5 * f(1),
                (-60.0 + 120.0 * f(2)).to_radians(),
                -3.0 + 6.0 * f(3),
            );
            let dir = [az.sin(), az.cos(), 0.0];
            Scatterer {
                pos: dir.map(|d| r * d),
                vel: dir.map(|d| v * d),
                rcs_m2: 0.5,
            }
        })
        .collect()
}

fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}

impl Report {
    fn new() -> Report {
        Report {
            complete: false,
            cpu: cpu_model(),
            cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
            rayon_threads: rayon::current_num_threads(),
            engine_threads: uavsafe_deploy::engine::DEFAULT_THREADS,
            rows: Vec::new(),
        }
    }

    /// Adds `row` and writes the report so far to `out` (atomically), when there is one.
    fn push(&mut self, row: Row, out: Option<&Path>) -> anyhow::Result<()> {
        self.rows.push(row);
        match out {
            Some(p) => self.write(p),
            None => Ok(()),
        }
    }

    fn write(&self, path: &Path) -> anyhow::Result<()> {
        let json = serde_json::to_string_pretty(self)?;
        uavsafe_fs::write_atomic(path, json.as_bytes())?;
        Ok(())
    }
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::ensure!(args.seconds > 0.0, "--seconds must be positive");
    anyhow::ensure!(args.rounds > 0, "--rounds must be at least 1");
    let python = default_python(&args.python);
    let torch_python = args.torch_python.clone().or_else(|| python.clone());
    let (py, tpy) = (python.as_deref(), torch_python.as_deref());
    if let Some(p) = py {
        uavsafe_deploy::engine::use_python_for_onnxruntime(p);
    }
    // Each holds a few hundred MB of simulated recordings.
    let scratch = crate::cmd::scratch::fresh(&std::env::temp_dir(), SCRATCH_PREFIX)?;
    let result = measure(&args, py, tpy, &scratch);
    std::fs::remove_dir_all(&scratch).ok();
    let mut report = result?;
    report.complete = true;
    if let Some(p) = &args.json_out {
        report.write(p)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_table(&report);
    }
    Ok(())
}

/// The scratch folder's name in the temp folder, before the process id.
const SCRATCH_PREFIX: &str = "uavsafe-bench-all-";

fn say(args: &Args, what: &str) {
    if !args.json {
        eprintln!("bench all: {what} ...");
    }
}

fn measure(
    args: &Args,
    py: Option<&Path>,
    tpy: Option<&Path>,
    scratch: &Path,
) -> anyhow::Result<Report> {
    let secs = args.seconds;
    let mut report = Report::new();
    let out = args.json_out.as_deref();
    // A file the user named is checked before minutes of other work.
    if let Some(a) = &args.aedat {
        AedatReader::open(a)?;
    }

    // Simulation: a slice of the table written as a dataset, the acquisitions in parallel as
    // `uavsafe simulate` runs them.
    let threads = rayon::current_num_threads();
    let names: Vec<String> = uavsafe_sim::table::acquisitions(1)
        .into_iter()
        .map(|s| s.name)
        .skip_while(|n| n != "f-aisles-1")
        .take(SIM_ACQUISITIONS_PER_THREAD * threads)
        .collect();
    anyhow::ensure!(!names.is_empty(), "f-aisles-1 is in the table");
    say(
        args,
        &format!(
            "simulating {} acquisitions × {SIM_SECONDS} s from f-aisles-1",
            names.len()
        ),
    );
    let mut round = 0;
    let sim = compare(
        Row::new(
            format!(
                "simulation, {} acquisitions × {SIM_SECONDS} s written on {threads} threads (from f-aisles-1, 346×260)",
                names.len()
            ),
            "simulated s per s",
            true,
            "uavsafe-sim",
            Vec::new(),
        ),
        args.rounds,
        || {
            let opts = uavsafe_sim::dataset::SimOptions {
                out: scratch.join(format!("sim-{round}")),
                duration_s: SIM_SECONDS,
                seed: 1,
                only: Some(names.clone()),
                calibration: false,
                ..uavsafe_sim::dataset::SimOptions::default()
            };
            let t0 = Instant::now();
            uavsafe_sim::dataset::simulate_dataset(&opts, &|_| {})?;
            let rtf = names.len() as f64 * opts.duration_s / t0.elapsed().as_secs_f64();
            // The first round's f-aisles-1 is the recording the later rows read.
            if round > 0 {
                std::fs::remove_dir_all(&opts.out).ok();
            }
            round += 1;
            Ok(rtf)
        },
        vec![("real time".into(), Box::new(|| Ok(1.0)))],
    )?;
    report.push(sim, out)?;
    let rec = Recording::open(&scratch.join("sim-0").join("f-aisles-1"))?;

    // AEDAT4 decoding of a whole file.
    let aedat = args.aedat.clone().unwrap_or_else(|| rec.aedat_path());
    say(args, &format!("decoding {}", aedat.display()));
    let name = aedat
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    report.push(
        compare(
            Row::new(
                format!("AEDAT4 decoding, whole file ({name})"),
                "events/s",
                true,
                "uavsafe-sensors",
                Vec::new(),
            ),
            args.rounds,
            || rate(secs, || ours_file(&aedat)),
            vec![
                (
                    "aedat crate 1.3.3".into(),
                    Box::new(|| {
                        rate(secs, || aedat_crate_file(&aedat)).map_err(|e| format!("{e:#}"))
                    }),
                ),
                py_peer(
                    py,
                    "dv-processing",
                    "dv_processing",
                    "aedat-dv",
                    &aedat,
                    secs,
                ),
                py_peer(py, "aedat", "aedat", "aedat-pypi", &aedat, secs),
            ],
        )?,
        out,
    )?;

    // Eq. 8 event frames over every event of the simulated recording.
    say(args, "eq. 8 event frames");
    let events = rec
        .event_batches()?
        .collect::<Result<Vec<_>, _>>()?
        .concat();
    let (t_first, t_last) = events.iter().fold((i64::MAX, i64::MIN), |(a, b), e| {
        (a.min(e.t_us), b.max(e.t_us))
    });
    let window = (t_last - t_first).max(0) + 1;
    let mut acc = DvsAccumulator::new(346, 260, 1);
    let (mut pos, mut neg) = (vec![0f32; 346 * 260], vec![0f32; 346 * 260]);
    let ev_path = scratch.join("events.bin");
    write_events(&ev_path, &events)?;
    report.push(
        compare(
            Row::new(
                format!(
                    "event frames, {} events into one 346×260 frame pair",
                    events.len()
                ),
                "events/s",
                true,
                "uavsafe-data eq. 8",
                Vec::new(),
            ),
            args.rounds,
            || {
                rate(secs, || {
                    acc.accumulate(&events, t_first, window);
                    acc.finish(window, &mut pos, &mut neg);
                    Ok(events.len())
                })
            },
            vec![(
                format!("{} ToFrame", py_version(py, "tonic")),
                Box::new(|| peer_rate(py, "tonic", "tonic", &ev_path, secs)),
            )],
        )?,
        out,
    )?;

    // The range–Doppler step of the radar chain.
    say(args, "range–Doppler maps");
    let params = RadarParams::awr1443_paper();
    let cube = synthesize(&params, &scene(100), &mut ChaCha8Rng::seed_from_u64(3));
    let mut proc =
        RangeDopplerProcessor::new(cube.chirps, cube.samples, Window::Hann, Window::Hann);
    let cube_path = scratch.join("cube.npy");
    std::fs::write(&cube_path, uavsafe_radar::npy::cube_npy_bytes(&cube))?;
    report.push(
        compare(
            Row::new(
                format!(
                    "range–Doppler map, Hann windows ({}×{}×{} cube)",
                    cube.chirps, cube.antennas, cube.samples
                ),
                "frames/s",
                true,
                "uavsafe-radar",
                Vec::new(),
            ),
            args.rounds,
            || {
                rate(secs, || {
                    std::hint::black_box(proc.process(&cube)?.power());
                    Ok(1)
                })
            },
            vec![
                py_peer(py, "numpy", "numpy", "numpy-rd", &cube_path, secs),
                py_peer(py, "openradar", "mmwave", "openradar-rd", &cube_path, secs),
            ],
        )?,
        out,
    )?;

    // Training steps.
    let sizes: &[(usize, usize)] = if args.full_size {
        &[(65, 86), (260, 346)]
    } else {
        &[(65, 86)]
    };
    for &(h, w) in sizes {
        say(args, &format!("training at 6×{h}×{w}"));
        let config = TrainConfig::paper(ModelConfig {
            height: h,
            width: w,
            ..ModelConfig::paper()
        });
        // About a second of steps a round on 2 cores at either size.
        let steps = if h * w > 10_000 { 3 } else { 30 };
        let row = compare(
            Row::new(
                format!("training step, batch 16, 6×{h}×{w}, Adam"),
                "samples/s",
                true,
                &format!("burn {}", config.backend.kind.name()),
                Vec::new(),
            ),
            args.rounds,
            || Ok(uavsafe_nn::bench_train(&config, 16, steps)?.samples_per_s),
            vec![(
                py_version(tpy, "torch"),
                Box::new(|| {
                    run_python(
                        tpy,
                        "torch",
                        TORCH_TRAIN_PY,
                        &[
                            "--batch".into(),
                            "16".into(),
                            "--height".into(),
                            h.to_string(),
                            "--width".into(),
                            w.to_string(),
                            "--steps".into(),
                            steps.to_string(),
                            "--threads".into(),
                            threads.to_string(),
                        ],
                    )
                    .and_then(|v| {
                        v["samples_per_s"]
                            .as_f64()
                            .ok_or(format!("no samples_per_s in {v}"))
                    })
                }),
            )],
        )?;
        report.push(row, out)?;
    }

    // Inference at batch 1 on the paper's input size, one seeded model for every engine.
    say(args, "inference at 6×260×346");
    let model = bench_model(260, 346, 0)?;
    let iters = ((secs / 0.05) as usize).clamp(3, 200);
    let bench = bench_infer(&model, scratch, 2, iters, &mut |_| {})?;
    let torch_infer = match tpy {
        Some(p) => crate::cmd::bench_infer::torch_timing(p, iters, 2, 260, 346)
            .map(|t| t.ms_mean)
            .map_err(|e| format!("{e:#}")),
        None => Err("no Python with torch (--torch-python)".into()),
    };
    let timing = |name: &str| -> Result<f64, String> {
        bench
            .engines
            .iter()
            .find(|t: &&EngineTiming| t.engine == name)
            .map(|t| t.ms_mean)
            .ok_or_else(|| {
                bench
                    .skipped
                    .iter()
                    .find(|(n, _)| n == name)
                    .map_or_else(|| "not measured".into(), |(_, why)| why.clone())
            })
    };
    for ours_name in ["tract", "burn-flex"] {
        let Ok(ours) = timing(ours_name) else {
            continue;
        };
        let mut r = Row::new(
            format!("inference, batch 1, 6×260×346 ({iters} runs)"),
            "ms/frame",
            false,
            ours_name,
            vec![ours],
        );
        r.peer("onnxruntime", timing("onnxruntime").map(|v| vec![v]));
        r.peer("PyTorch eager", torch_infer.clone().map(|v| vec![v]));
        report.push(r, out)?;
    }

    // Live detection over the simulated recording: the pure-Rust engines (burn flex on the
    // weights, tract on their ONNX) against onnxruntime on the same ONNX.
    say(args, "live detection");
    // The same ONNX file the inference rows timed.
    let onnx = bench.onnx.clone();
    // Enough loops over the recording's frames for `LIVE_FRAMES_PER_SECOND × secs` frames.
    let frames = rec.labels().len().max(1);
    let loops = ((secs * LIVE_FRAMES_PER_SECOND / frames as f64).ceil() as u32).max(1);
    // Frames per second, p99 latency and frames replayed.
    let live = |mut engine: Box<dyn Engine>| -> anyhow::Result<(f64, f64, usize)> {
        let spec = TensorSpec::for_input(&rec.meta().intrinsics, engine.input_dims())?;
        let opts = DetectOptions {
            spec,
            ..DetectOptions::default()
        };
        let s = detect(
            &rec,
            engine.name(),
            &DetectOptions { loops, ..opts },
            |t| {
                let o = engine.infer(t, 1).map_err(|e| e.to_string())?;
                o.predictions()
                    .into_iter()
                    .next()
                    .ok_or_else(|| "engine returned no sample".to_string())
            },
            |_, _| Ok(()),
        )?;
        Ok((s.fps, s.latency_ms_p99, s.frames))
    };
    let ours = [
        (
            "burn-flex",
            live(Box::new(BurnEngine::from_model(model, Device::flex())))?,
        ),
        ("tract", live(open_engine(EngineKind::Tract, &onnx)?)?),
    ];
    let ort = open_engine(EngineKind::OnnxRuntime, &onnx)
        .map_err(anyhow::Error::from)
        .and_then(live)
        .map_err(|e| format!("{e:#}"));
    let fps: fn(&(f64, f64, usize)) -> f64 = |f| f.0;
    let p99: fn(&(f64, f64, usize)) -> f64 = |f| f.1;
    let n = ours[0].1.2;
    for (comparison, unit, higher_is_faster, pick) in [
        (
            format!("live detect, simulated recording, 6×260×346, {n} frames"),
            "frames/s",
            true,
            fps,
        ),
        (
            format!("live detect latency p99 (preprocessing + inference), {n} frames"),
            "ms",
            false,
            p99,
        ),
    ] {
        for (name, figures) in &ours {
            let mut r = Row::new(
                comparison.clone(),
                unit,
                higher_is_faster,
                name,
                vec![pick(figures)],
            );
            r.peer(
                "onnxruntime",
                ort.as_ref().map(|f| vec![pick(f)]).map_err(Clone::clone),
            );
            report.push(r, out)?;
        }
    }

    Ok(report)
}

fn print_table(r: &Report) {
    println!(
        "{} ({} cores; rayon {} threads, tract/onnxruntime {})",
        r.cpu, r.cores, r.rayon_threads, r.engine_threads
    );
    for row in &r.rows {
        println!("\n{} [{}]", row.comparison, row.unit);
        println!("  {:<28} {:>14}", row.ours_name, fmt(row.ours));
        for p in &row.peers {
            match (p.value, p.ours_speedup, &p.skipped) {
                (Some(v), Some(s), _) => {
                    let spread = match p.ours_speedup_range {
                        Some([lo, hi]) if p.rounds.len() > 1 => {
                            format!(" ({lo:.2}–{hi:.2} in {} rounds)", p.rounds.len())
                        }
                        _ => String::new(),
                    };
                    println!(
                        "  {:<28} {:>14}   ours {s:.2}× as fast{spread}",
                        p.name,
                        fmt(v)
                    )
                }
                (_, _, Some(why)) => println!("  {:<28} {:>14}   ({why})", p.name, "skipped"),
                _ => {}
            }
        }
    }
}

fn fmt(v: f64) -> String {
    if v >= 1e6 {
        format!("{:.2} M", v / 1e6)
    } else if v >= 100.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.2}")
    }
}
