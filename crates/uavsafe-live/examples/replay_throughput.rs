//! Throughput of the live path without a model: simulates a short recording (or takes one),
//! replays it `LOOPS` times through `uavsafe_live::detect` with an inference step that returns a
//! constant, and prints the summary (the preprocessing split is what this measures: tensor
//! building + health check per frame).
//!
//! `cargo run --release -p uavsafe-live --example replay_throughput -- [RECORDING] [LOOPS] [DOWNSCALE]`

use std::path::PathBuf;

use uavsafe_data::{Recording, TensorSpec};
use uavsafe_live::{DetectOptions, Prediction, detect};
use uavsafe_sim::dataset::{SimOptions, simulate_recording};
use uavsafe_sim::table;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let dir = match args.get(1).filter(|a| !a.is_empty() && *a != "-") {
        Some(p) => PathBuf::from(p),
        None => {
            let dir = std::env::temp_dir().join("uavsafe-live-throughput/f-aisles-1");
            if !dir.exists() {
                let spec = table::acquisitions(1)
                    .into_iter()
                    .find(|s| s.name == "f-aisles-1")
                    .ok_or("no f-aisles-1 in the table")?;
                let opts = SimOptions {
                    duration_s: 2.0,
                    seed: 1,
                    ..SimOptions::default()
                };
                simulate_recording(&spec, &opts, &dir, &|_| {})?;
            }
            dir
        }
    };
    let loops: u32 = args.get(2).map_or(Ok(10), |s| s.parse())?;
    let downscale: u32 = args.get(3).map_or(Ok(1), |s| s.parse())?;
    let rec = Recording::open(&dir)?;
    let opts = DetectOptions {
        spec: TensorSpec { downscale },
        loops,
        ..DetectOptions::default()
    };
    let s = detect(
        &rec,
        "none",
        &opts,
        |t| {
            Ok(Prediction {
                score: t[0],
                bbox: [0.0, 0.0, 1.0, 1.0],
            })
        },
        |_, _| Ok(()),
    )?;
    println!(
        "{}: {} frames at downscale {downscale}; preprocessing mean {:.3} ms, std {:.3}, p99 {:.3} ms; wall {:.2} s",
        dir.display(),
        s.frames,
        s.preprocess.mean_ms,
        s.preprocess.std_ms,
        s.preprocess.p99_ms,
        s.wall_s
    );
    Ok(())
}
