//! `uavsafe`: the command line over the uavsafe library crates (thin: parsing, progress, messages).

mod cmd;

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
    /// Summarise an .aedat4 file, a TI mmWave UART log, or a recording folder.
    Inspect(cmd::inspect::Args),
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Inspect(a) => cmd::inspect::run(a),
    }
}
