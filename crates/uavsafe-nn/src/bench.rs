//! Training throughput, for the CLI's `bench train --json` and the comparison with PyTorch
//! (`bench/torch_train.py` prints the same keys).

use std::time::Instant;

use burn::optim::GradientsParams;
use burn::tensor::activation::sigmoid;
use serde::Serialize;

use crate::berhu::berhu;
use crate::config::TrainConfig;
use crate::error::{NnError, Result};
use crate::synthetic::SyntheticSource;
use crate::train::{input_tensor, optimizer, stack};

/// Measured training throughput.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchResult {
    /// Backend name (`flex`, `wgpu`, `cuda`).
    pub backend: String,
    /// Samples per step.
    pub batch: usize,
    /// Input height.
    pub height: usize,
    /// Input width.
    pub width: usize,
    /// Timed steps (after one untimed warm-up step).
    pub steps: usize,
    /// Phase-1 training samples per second: forward, berHu, backward, Adam step.
    pub samples_per_s: f64,
    /// CPU threads the backend may use (`RAYON_NUM_THREADS`, else the available cores).
    pub threads: usize,
    /// Mean seconds per timed step in the forward pass and berHu (until the loss is read). The
    /// forward / backward / Adam split is exact on synchronous backends (flex); on asynchronous
    /// ones (wgpu, cuda) work queued by one part may be counted in the next.
    pub forward_s: f64,
    /// Mean seconds per timed step in the backward pass (gradients of all parameters).
    pub backward_s: f64,
    /// Mean seconds per timed step in the Adam update.
    pub optimizer_s: f64,
    /// Peak resident memory of this process so far, in MiB (Linux `VmHWM`; `None` elsewhere).
    pub peak_rss_mb: Option<f64>,
}

/// Peak resident set size of this process in MiB, from `/proc/self/status`.
fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

/// Times `steps` phase-1 training steps of `batch` synthetic present samples with the model,
/// backend and optimizer of `config` (one warm-up step first, not timed).
pub fn bench_train(config: &TrainConfig, batch: usize, steps: usize) -> Result<BenchResult> {
    config.validate()?;
    if batch == 0 || steps == 0 {
        return Err(NnError::Config(
            "bench needs batch >= 1 and steps >= 1".into(),
        ));
    }
    let (h, w) = (config.model.height, config.model.width);
    let device = config.backend.device()?.autodiff();
    let mut model = config.model.init(config.seed, &device)?;
    let mut optim = optimizer(config);
    let src = SyntheticSource {
        p_present: 1.0,
        ..SyntheticSource::new(batch, h, w, config.seed)
    };
    let samples: Vec<_> = (0..batch).map(|i| src.sample(i)).collect();
    let buf = stack(&samples);
    let targets: Vec<f32> = samples.iter().flat_map(|s| s.bbox).collect();
    let (mut forward, mut backward, mut update) = (0.0, 0.0, 0.0);
    for step in 0..=steps {
        let t0 = Instant::now();
        let x = input_tensor(buf.clone(), batch, h, w, &device);
        let target = burn::tensor::Tensor::from_data(
            burn::tensor::TensorData::new(targets.clone(), [batch, 4]),
            &device,
        );
        let pred = sigmoid(model.box_head.forward(model.features(x)));
        let loss = berhu(pred, target);
        let _: Vec<f32> = loss
            .clone()
            .into_data()
            .convert::<f32>()
            .try_to_vec()
            .map_err(|e| NnError::Tensor(format!("{e:?}")))?;
        let t1 = Instant::now();
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        let t2 = Instant::now();
        model = optim.step(config.learning_rate, model, grads);
        // Reading one weight back waits for the step to finish on asynchronous backends.
        let _: Vec<f32> = model
            .box_head
            .fc2
            .bias
            .as_ref()
            .map(|b| {
                b.val()
                    .into_data()
                    .convert::<f32>()
                    .try_to_vec()
                    .unwrap_or_default()
            })
            .unwrap_or_default();
        if step > 0 {
            forward += (t1 - t0).as_secs_f64();
            backward += (t2 - t1).as_secs_f64();
            update += t2.elapsed().as_secs_f64();
        }
    }
    let timed = forward + backward + update;
    Ok(BenchResult {
        backend: config.backend.kind.name().to_string(),
        batch,
        height: h,
        width: w,
        steps,
        samples_per_s: (batch * steps) as f64 / timed,
        threads: rayon::current_num_threads(),
        forward_s: forward / steps as f64,
        backward_s: backward / steps as f64,
        optimizer_s: update / steps as f64,
        peak_rss_mb: peak_rss_mb(),
    })
}
