//! Inference speed of the engines on the same weights: ms/frame at batch 1 for burn flex, tract
//! and onnxruntime (`uavsafe bench infer`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::tensor::Device;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use uavsafe_nn::{Model, ModelConfig};

use crate::engine::{BurnEngine, DEFAULT_THREADS, Engine, OrtEngine, TractEngine};
use crate::error::DeployError;
use crate::export::export_model;
use crate::onnx_io::write_model;

/// Timing of one engine.
#[derive(Debug, Clone, Serialize)]
pub struct EngineTiming {
    /// Engine name.
    pub engine: String,
    /// Mean ms per frame over the timed iterations.
    pub ms_mean: f64,
    /// Median ms per frame.
    pub ms_median: f64,
    /// Fastest iteration, ms.
    pub ms_min: f64,
    /// Timed iterations (after warm-up).
    pub iters: usize,
}

/// What `uavsafe bench infer --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct InferBench {
    /// Input height.
    pub height: usize,
    /// Input width.
    pub width: usize,
    /// Batch size (1).
    pub batch: usize,
    /// Intra-op threads of tract and onnxruntime (burn uses rayon's pool).
    pub threads: usize,
    /// Per engine, in the order run.
    pub engines: Vec<EngineTiming>,
    /// Engines that could not be opened, with the reason.
    pub skipped: Vec<(String, String)>,
    /// The ONNX file tract and onnxruntime ran, left in the caller's scratch folder.
    #[serde(skip)]
    pub onnx: PathBuf,
}

fn time_engine(
    engine: &mut dyn Engine,
    input: &[f32],
    warmup: usize,
    iters: usize,
) -> Result<EngineTiming, DeployError> {
    for _ in 0..warmup {
        engine.infer(input, 1)?;
    }
    let mut ms = Vec::with_capacity(iters);
    for _ in 0..iters {
        let t = Instant::now();
        std::hint::black_box(engine.infer(input, 1)?);
        ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let mut sorted = ms.clone();
    sorted.sort_by(f64::total_cmp);
    Ok(EngineTiming {
        engine: engine.name().to_string(),
        ms_mean: ms.iter().sum::<f64>() / ms.len().max(1) as f64,
        ms_median: sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN),
        ms_min: sorted.first().copied().unwrap_or(f64::NAN),
        iters,
    })
}

/// A seeded model of the paper's shape at `height × width`.
pub fn bench_model(height: usize, width: usize, seed: u64) -> Result<Model, DeployError> {
    Ok(ModelConfig {
        height,
        width,
        ..ModelConfig::paper()
    }
    .init(seed, &Device::flex())?)
}

/// Times burn flex, tract and onnxruntime on `model` (exported into `scratch`, where the file
/// stays: [`InferBench::onnx`]) at batch 1: `warmup`
/// untimed then `iters` timed runs each on the same seeded input. `on_engine` is told which engine
/// starts.
pub fn bench_infer(
    model: &Model,
    scratch: &Path,
    warmup: usize,
    iters: usize,
    on_engine: &mut dyn FnMut(&str),
) -> Result<InferBench, DeployError> {
    let cfg = *model.config();
    let onnx = scratch.join("bench-infer.onnx");
    write_model(&export_model(model)?.model, &onnx)?;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let input: Vec<f32> = (0..6 * cfg.height * cfg.width)
        .map(|_| rng.random_range(0.0..1.0))
        .collect();
    let mut out = InferBench {
        height: cfg.height,
        width: cfg.width,
        batch: 1,
        threads: DEFAULT_THREADS,
        engines: Vec::new(),
        skipped: Vec::new(),
        onnx: onnx.clone(),
    };
    on_engine("burn-flex");
    let mut burn = BurnEngine::from_model(model.clone(), Device::flex());
    out.engines
        .push(time_engine(&mut burn, &input, warmup, iters)?);
    on_engine("tract");
    let mut tract = TractEngine::open(&onnx, DEFAULT_THREADS)?;
    out.engines
        .push(time_engine(&mut tract, &input, warmup, iters)?);
    on_engine("onnxruntime");
    match OrtEngine::open(&onnx, DEFAULT_THREADS) {
        Ok(mut ort) => out
            .engines
            .push(time_engine(&mut ort, &input, warmup, iters)?),
        // The reason with its causes: a DeployError returns them from source(), not in its text.
        Err(e) => out.skipped.push((
            "onnxruntime".into(),
            std::iter::successors(Some(&e as &dyn std::error::Error), |e| e.source())
                .map(|e| e.to_string())
                .collect::<Vec<_>>()
                .join(": "),
        )),
    }
    Ok(out)
}
