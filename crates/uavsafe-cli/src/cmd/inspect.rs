//! `uavsafe inspect`: summarise an .aedat4 file, a TI UART log or a recording folder.

use std::path::PathBuf;

/// Arguments of `uavsafe inspect`.
#[derive(clap::Args)]
pub struct Args {
    /// Print one JSON object instead of a readable summary.
    #[arg(long)]
    pub json: bool,
    /// An .aedat4 file, a TI mmWave UART log (.dat/.bin), or a recording folder.
    pub path: PathBuf,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::bail!("inspect: {} — not wired yet", args.path.display())
}
