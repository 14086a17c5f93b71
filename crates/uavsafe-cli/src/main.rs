//! `uavsafe`: the command line over the uavsafe library crates (thin: parsing, progress, messages).

mod cmd;
mod dashboard;
mod malloc;
mod progress;

use clap::{Parser, Subcommand};

/// Fail-safe people detection for drones: RGB + event camera + FMCW radar + altimeter fusion.
#[derive(Parser)]
#[command(name = "uavsafe", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Write the simulated KUL-UAVSAFE dataset (recordings in format v1).
    Simulate(cmd::simulate::Args),
    /// Summarise an .aedat4 file, a TI mmWave UART log, or a recording folder.
    Inspect(cmd::inspect::Args),
    /// Build a recording folder from a DV .aedat4, a TI UART log and an altimeter CSV.
    Convert(cmd::convert::Args),
    /// Render what the network sees for a frame (PNG) or a frame range (GIF).
    Preview(cmd::preview::Args),
    /// Estimate the radar → image homography (writes calibration.toml).
    Calibrate(cmd::calibrate::Args),
    /// Train one model from a config file.
    Train(cmd::train::Args),
    /// Evaluate one trained model under test-time sensor ablations.
    Eval(cmd::eval::Args),
    /// The paper's study end to end: simulate, train, evaluate, report.
    Experiment(cmd::experiment::Args),
    /// Throughput benchmarks.
    Bench(cmd::bench::Args),
    /// Live detection on a recording replayed as sensor streams, with sensor-health monitoring.
    Detect(cmd::detect::Args),
    /// Export a trained model to ONNX (float, or int8 QDQ with calibration frames).
    Export(cmd::export::Args),
}

/// The source revision this binary was built from.
pub fn revision() -> String {
    env!("UAVSAFE_REVISION").to_string()
}

fn main() -> anyhow::Result<()> {
    // Without it the binary runs on glibc's defaults, only slower.
    let _ = malloc::keep_freed_memory();
    let cli = Cli::parse();
    match cli.command {
        Command::Simulate(a) => cmd::simulate::run(a),
        Command::Inspect(a) => cmd::inspect::run(a),
        Command::Convert(a) => cmd::convert::run(a),
        Command::Preview(a) => cmd::preview::run(a),
        Command::Calibrate(a) => cmd::calibrate::run(a),
        Command::Train(a) => cmd::train::run(a),
        Command::Eval(a) => cmd::eval::run(a),
        Command::Experiment(a) => cmd::experiment::run(a),
        Command::Bench(a) => cmd::bench::run(a),
        Command::Detect(a) => cmd::detect::run(a),
        Command::Export(a) => cmd::export::run(a),
    }
}
