//! `uavsafe bench`: throughput benchmarks (training samples/s, inference ms/frame, and `all`, every
//! comparison with its peer).

use uavsafe_nn::{ModelConfig, TrainConfig};

/// Arguments of `uavsafe bench`.
#[derive(clap::Args)]
pub struct Args {
    /// What to measure.
    #[command(subcommand)]
    pub what: What,
}

/// Benchmarks.
#[derive(clap::Subcommand)]
pub enum What {
    /// Training throughput of the cross-fusion network on synthetic tensors.
    Train {
        /// Samples per step.
        #[arg(long, default_value_t = 16)]
        batch: usize,
        /// Input height.
        #[arg(long, default_value_t = 260)]
        height: usize,
        /// Input width.
        #[arg(long, default_value_t = 346)]
        width: usize,
        /// Timed steps (after one warm-up step).
        #[arg(long, default_value_t = 5)]
        steps: usize,
        /// Compute backend (default: tch in a build with that feature, else flex).
        #[arg(long, default_value = uavsafe_nn::DEFAULT_BACKEND)]
        backend: crate::cmd::train::Backend,
        /// Print one JSON object (`backend`, `batch`, `height`, `width`, `steps`, `samples_per_s`,
        /// `threads`, `forward_s`, `backward_s`, `optimizer_s`, `peak_rss_mb`).
        #[arg(long)]
        json: bool,
    },
    /// Inference ms/frame at batch 1: burn flex, tract and onnxruntime on the same weights.
    Infer(crate::cmd::bench_infer::Args),
    /// Every speed comparison with its peer in one run (simulation, AEDAT4, event frames,
    /// range–Doppler, training, inference, live detect): a table, or JSON.
    All(crate::cmd::bench_all::Args),
}

/// `uavsafe bench train`: `steps` training steps of the paper's network at `height × width`,
/// batch `batch`, on `backend`.
pub(crate) fn bench_train(
    backend: crate::cmd::train::Backend,
    batch: usize,
    height: usize,
    width: usize,
    steps: usize,
) -> anyhow::Result<uavsafe_nn::BenchResult> {
    let mut config = TrainConfig::paper(ModelConfig {
        height,
        width,
        ..ModelConfig::paper()
    });
    config.backend = backend.config();
    Ok(uavsafe_nn::bench_train(&config, batch, steps)?)
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args.what {
        What::Train {
            batch,
            height,
            width,
            steps,
            backend,
            json,
        } => {
            let r = bench_train(backend, batch, height, width, steps)?;
            if json {
                println!("{}", serde_json::to_string(&r)?);
            } else {
                println!(
                    "{}: {:.2} samples/s (batch {}, 6×{}×{}, {} steps, {} threads); \
                     per step: forward {:.3} s, backward {:.3} s, Adam {:.3} s; peak RSS {}",
                    r.backend,
                    r.samples_per_s,
                    r.batch,
                    r.height,
                    r.width,
                    r.steps,
                    r.threads,
                    r.forward_s,
                    r.backward_s,
                    r.optimizer_s,
                    r.peak_rss_mb
                        .map_or_else(|| "unknown".to_string(), |m| format!("{m:.0} MiB"))
                );
            }
        }
        What::Infer(a) => crate::cmd::bench_infer::run(a)?,
        What::All(a) => crate::cmd::bench_all::run(a)?,
    }
    Ok(())
}
