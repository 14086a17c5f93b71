//! `uavsafe detect`: live detection on a recording replayed as sensor streams, with the
//! sensor-health monitor; JSON lines per frame, an optional annotated GIF, and a JSON summary
//! (engine, frames, fps, latency mean/std/p99, faults flagged) as the last line on stdout.

use std::io::{BufWriter, Write};
use std::path::PathBuf;

use anyhow::Context as _;
use serde::Serialize;
use uavsafe_data::{Calibration, Recording, TensorSpec};
use uavsafe_deploy::engine::{EngineKind, open_engine};
use uavsafe_live::annotate::GifAnnotator;
use uavsafe_live::{DetectOptions, FrameResult, HealthConfig, detect};

/// Arguments of `uavsafe detect`.
#[derive(clap::Args)]
pub struct Args {
    /// Recording folder (format v1).
    #[arg(long)]
    pub recording: PathBuf,
    /// A checkpoint (run, model or checkpoint folder) or an exported `.onnx` file.
    #[arg(long)]
    pub model: PathBuf,
    /// Inference engine: auto (onnxruntime if its library loads, else tract, for an ONNX file;
    /// burn for a checkpoint), burn, tract or onnxruntime.
    #[arg(long, default_value = "auto")]
    pub engine: String,
    /// Write the per-frame JSON lines to this file instead of stdout.
    #[arg(long)]
    pub json_out: Option<PathBuf>,
    /// Write an annotated GIF of the first `--gif-frames` frames.
    #[arg(long)]
    pub gif: Option<PathBuf>,
    /// Frames in the GIF.
    #[arg(long, default_value_t = 300)]
    pub gif_frames: usize,
    /// Replay the recording this many times (latency statistics over ≥ 10 000 frames).
    #[arg(long = "loop", default_value_t = 1)]
    pub loops: u32,
    /// Presence threshold; the default 0.5 is the arg-max of the 2-way softmax.
    #[arg(long, default_value_t = 0.5)]
    pub threshold: f32,
    /// calibration.toml for the radar channel; default: the one beside the recording (its
    /// dataset folder), else the radar channel stays zero.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Report sensor faults but feed the model the raw tensor (no zeroing).
    #[arg(long)]
    pub no_zeroing: bool,
}

/// A JSON line: the frame's result and its label, when the recording has one.
#[derive(Serialize)]
struct Line<'a> {
    #[serde(flatten)]
    result: &'a FrameResult,
    #[serde(skip_serializing_if = "Option::is_none")]
    true_present: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    true_box: Option<[f32; 4]>,
}

/// Where the per-frame JSON lines go.
enum JsonOut<'a> {
    /// `--json-out`, written under a temporary name until the run ends.
    File(uavsafe_fs::AtomicFile),
    /// Standard output.
    Stdout(BufWriter<std::io::StdoutLock<'a>>),
}

impl Write for JsonOut<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self {
            JsonOut::File(f) => f.write(buf),
            JsonOut::Stdout(s) => s.write(buf),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match self {
            JsonOut::File(f) => f.flush(),
            JsonOut::Stdout(s) => s.flush(),
        }
    }
}

/// `--calibration`, else the pipeline's look-up in the recording's dataset folder
/// ([`uavsafe_pipeline::calibration_for_recording`]), else none with a note.
fn find_calibration(args: &Args) -> anyhow::Result<Option<Calibration>> {
    let mut note = |line: String| eprintln!("{line}");
    let found = uavsafe_pipeline::calibration_for_recording(
        &args.recording,
        args.calibration.as_deref(),
        Some(&mut note),
    )?;
    if found.is_none() {
        eprintln!(
            "note: no calibration.toml beside {} (give --calibration): the radar channel stays zero",
            args.recording.display()
        );
    }
    Ok(found)
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::ensure!(args.loops >= 1, "--loop must be at least 1");
    let kind: EngineKind = args
        .engine
        .parse()
        .with_context(|| format!("--engine {}", args.engine))?;
    let rec = Recording::open(&args.recording)?;
    for w in rec.warnings() {
        eprintln!("warning: {w}");
    }
    let mut engine = open_engine(kind, &args.model)
        .with_context(|| format!("opening {}", args.model.display()))?;
    let dims = engine.input_dims();
    let spec = TensorSpec::for_input(&rec.meta().intrinsics, dims)
        .with_context(|| format!("{}", args.model.display()))?;
    let calibration = find_calibration(&args)?;
    let opts = DetectOptions {
        spec,
        projector: calibration
            .as_ref()
            .map(|c| c.projector(rec.meta().radar.d_max_m)),
        health: HealthConfig::default(),
        threshold: args.threshold,
        loops: args.loops,
        zero_failed: !args.no_zeroing,
    };
    let engine_name = engine.name();
    eprintln!(
        "{}: {} frames × {} loop(s) through {engine_name} at 6×{}×{}",
        rec.meta().name,
        rec.labels().len(),
        args.loops,
        dims.0,
        dims.1
    );
    let mut out = match &args.json_out {
        // Published whole when the run ends: a killed run leaves no half file under the name.
        Some(p) => JsonOut::File(uavsafe_fs::AtomicFile::create(p)?),
        None => JsonOut::Stdout(BufWriter::new(std::io::stdout().lock())),
    };
    let mut gif = match &args.gif {
        Some(p) => Some(GifAnnotator::create(p, 33, args.gif_frames)?),
        None => None,
    };
    let pb = crate::progress::bar(
        rec.labels().len() as u64 * args.loops as u64,
        format!("detecting ({engine_name})"),
    );
    let summary = detect(
        &rec,
        engine_name,
        &opts,
        |t| {
            // `{:#}`: the message with its causes, which the error keeps in source().
            let o = engine
                .infer(t, 1)
                .map_err(|e| format!("{:#}", anyhow::Error::from(e)))?;
            o.predictions()
                .into_iter()
                .next()
                .ok_or_else(|| "engine returned no sample".to_string())
        },
        |r, f| {
            pb.inc(1);
            // A missing frame (the watchdog's output for an APS period without a frame) has no label.
            let label = if r.missing { None } else { rec.label(r.frame) };
            let line = Line {
                result: r,
                true_present: label.map(|l| l.present),
                true_box: label.filter(|l| l.present).map(|l| l.bbox),
            };
            let io = |source| uavsafe_live::LiveError::Io {
                path: args.json_out.clone().unwrap_or_else(|| "stdout".into()),
                source,
            };
            serde_json::to_writer(&mut out, &line).map_err(|e| io(e.into()))?;
            out.write_all(b"\n").map_err(io)?;
            if let Some(g) = gif.as_mut()
                && r.loop_index == 0
            {
                // The tensor as the model saw it (failed modalities zeroed).
                g.add(&f.tensor, dims.0, dims.1, r, label)?;
            }
            Ok(())
        },
    )?;
    pb.finish_and_clear();
    match out {
        JsonOut::File(f) => f.commit()?,
        JsonOut::Stdout(mut s) => s.flush()?,
    }
    if let Some(g) = gif {
        let n = g.frames();
        let p = g.finish()?;
        eprintln!("wrote {} ({n} frames)", p.display());
    }
    if !summary.radar_sync_seen {
        eprintln!(
            "note: no radar frame-start pulse in the recording's trigger stream: missing radar frames cannot be noticed"
        );
    }
    eprintln!(
        "{} frames, {:.1} frames/s (preprocessing {:.2} ms + inference {:.2} ms per frame), \
         latency p99 {:.2} ms, {} fault episode(s)",
        summary.frames,
        summary.fps,
        summary.preprocess.mean_ms,
        summary.inference.mean_ms,
        summary.latency_ms_p99,
        summary.faults_flagged
    );
    if summary.missing_frames + summary.non_finite_outputs > 0 || summary.items_rejected > 0 {
        eprintln!(
            "watchdog: {} output(s) without an APS frame, {} non-finite model output(s), {} \
             sensor item(s) dropped for their timestamps, {} DVS event(s) dropped from a full buffer",
            summary.missing_frames,
            summary.non_finite_outputs,
            summary.items_rejected,
            summary.events_dropped
        );
    }
    println!("{}", serde_json::to_string(&summary)?);
    Ok(())
}
