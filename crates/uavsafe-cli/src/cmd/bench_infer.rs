//! `uavsafe bench infer`: inference ms/frame at batch 1 for burn flex, tract and onnxruntime on
//! the same weights in one run, with their ratios; PyTorch eager too when a torch Python is given.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::Context as _;
use serde::Serialize;
use uavsafe_deploy::bench::{EngineTiming, InferBench, bench_infer, bench_model};

/// Arguments of `uavsafe bench infer`.
#[derive(clap::Args)]
pub struct Args {
    /// Input height (ignored with --model).
    #[arg(long, default_value_t = 260)]
    pub height: usize,
    /// Input width (ignored with --model).
    #[arg(long, default_value_t = 346)]
    pub width: usize,
    /// Timed iterations per engine.
    #[arg(long, default_value_t = 50)]
    pub iters: usize,
    /// Untimed warm-up iterations per engine.
    #[arg(long, default_value_t = 5)]
    pub warmup: usize,
    /// Weights of a trained model (run, model or checkpoint folder); default: seeded init.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// A Python with torch: also time PyTorch eager (bench/torch_infer.py) on the same shape.
    #[arg(long)]
    pub torch_python: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct Output {
    #[serde(flatten)]
    bench: InferBench,
    /// ms/frame ratio of each engine to each other one: "a/b" = a's mean over b's.
    ratios: Vec<(String, f64)>,
}

/// PyTorch eager's ms/frame at batch 1 (bench/torch_infer.py under `python`).
pub(crate) fn torch_timing(
    python: &Path,
    iters: usize,
    warmup: usize,
    h: usize,
    w: usize,
) -> anyhow::Result<EngineTiming> {
    // Carried in the binary, so that an installed `uavsafe` runs it from anywhere; written to a
    // scratch folder beside the model it imports (torch_train.py).
    let dir = crate::cmd::scratch::fresh(&std::env::temp_dir(), "uavsafe-torch-peer-")?;
    for (name, text) in [
        (
            "torch_infer.py",
            include_str!("../../../../bench/torch_infer.py"),
        ),
        (
            "torch_train.py",
            include_str!("../../../../bench/torch_train.py"),
        ),
    ] {
        std::fs::write(dir.join(name), text)
            .with_context(|| dir.join(name).display().to_string())?;
    }
    let out = Command::new(python)
        .arg(dir.join("torch_infer.py"))
        .args(["--height", &h.to_string(), "--width", &w.to_string()])
        .args([
            "--iters",
            &iters.to_string(),
            "--warmup",
            &warmup.to_string(),
        ])
        .args([
            "--threads",
            &uavsafe_deploy::engine::DEFAULT_THREADS.to_string(),
        ])
        .output()
        .with_context(|| format!("running {}", python.display()));
    std::fs::remove_dir_all(&dir).ok();
    let out = out?;
    anyhow::ensure!(
        out.status.success(),
        "bench/torch_infer.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_slice(&out.stdout).context("bench/torch_infer.py printed no JSON")?;
    let f = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    Ok(EngineTiming {
        engine: "pytorch-eager".into(),
        ms_mean: f("ms_mean"),
        ms_median: f("ms_median"),
        ms_min: f("ms_min"),
        iters,
    })
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let model = match &args.model {
        Some(p) => uavsafe_nn::load_model(p, &uavsafe_nn::burn::tensor::Device::flex())?,
        None => bench_model(args.height, args.width, 0)?,
    };
    let (h, w) = (model.config().height, model.config().width);
    let scratch = tempfile_dir()?;
    let json = args.json;
    let mut bench = bench_infer(&model, &scratch, args.warmup, args.iters, &mut |e| {
        if !json {
            eprintln!("timing {e} ...");
        }
    })?;
    std::fs::remove_dir_all(&scratch).ok();
    if let Some(py) = &args.torch_python {
        match torch_timing(py, args.iters, args.warmup, h, w) {
            Ok(t) => bench.engines.push(t),
            Err(e) => bench
                .skipped
                .push(("pytorch-eager".into(), format!("{e:#}"))),
        }
    }
    let mut ratios = Vec::new();
    for a in &bench.engines {
        for b in &bench.engines {
            if a.engine != b.engine {
                ratios.push((format!("{}/{}", a.engine, b.engine), a.ms_mean / b.ms_mean));
            }
        }
    }
    if json {
        println!("{}", serde_json::to_string(&Output { bench, ratios })?);
        return Ok(());
    }
    println!(
        "inference, batch 1, 6×{h}×{w}, {} threads for tract/onnxruntime:",
        bench.threads
    );
    for t in &bench.engines {
        println!(
            "{:>14}: {:8.2} ms/frame mean, {:8.2} median, {:8.2} min ({} iters)",
            t.engine, t.ms_mean, t.ms_median, t.ms_min, t.iters
        );
    }
    for (name, why) in &bench.skipped {
        println!("{name:>14}: skipped ({why})");
    }
    for (k, r) in &ratios {
        println!("{k:>30}: {r:.2}");
    }
    Ok(())
}

/// A fresh scratch folder under the system temp dir for the exported file.
fn tempfile_dir() -> anyhow::Result<PathBuf> {
    crate::cmd::scratch::fresh(&std::env::temp_dir(), "uavsafe-bench-infer-")
}
