//! `uavsafe simulate`: write the simulated KUL-UAVSAFE dataset (or part of it).

use std::path::PathBuf;
use std::sync::Mutex;

use uavsafe_sim::{Condition, SimOptions, SimProgress};

use crate::progress::bar;

/// Arguments of `uavsafe simulate`.
#[derive(clap::Args)]
pub struct Args {
    /// Dataset folder (created); recordings already complete there are kept.
    #[arg(long)]
    pub out: PathBuf,
    /// Seconds per acquisition.
    #[arg(long, default_value_t = 20.0)]
    pub duration: f64,
    /// Only these acquisitions (comma separated names such as `f-aisles-1`); default: the whole table.
    #[arg(long, value_delimiter = ',')]
    pub only: Option<Vec<String>>,
    /// Seed of the whole dataset.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Recording conditions applied to every acquisition, e.g. `low-light`, `lens-dirt`,
    /// `blackout@2-4` (repeatable; see `uavsafe_sim::Condition`).
    #[arg(long)]
    pub condition: Vec<Condition>,
    /// Worker threads (0 = all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Skip the calibration recording.
    #[arg(long)]
    pub no_calibration: bool,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.duration > 0.0 && args.duration.is_finite(),
        "--duration must be a positive number of seconds"
    );
    let opts = SimOptions {
        out: args.out.clone(),
        duration_s: args.duration,
        only: args.only,
        seed: args.seed,
        conditions: args.condition,
        threads: args.threads,
        calibration: !args.no_calibration,
        ..SimOptions::default()
    };
    let total = opts.only.as_ref().map_or(30, Vec::len) + usize::from(opts.calibration);
    let pb = bar(total as u64, "simulating");
    let pb_ref = Mutex::new(&pb);
    let summary = uavsafe_sim::simulate_dataset(&opts, &|p| {
        let pb = pb_ref.lock().expect("progress lock");
        match p {
            SimProgress::Skipped { name } => {
                pb.inc(1);
                pb.println(format!("{name}: complete already, kept"));
            }
            SimProgress::Advanced {
                name,
                t_s,
                duration_s,
            } => {
                pb.set_message(format!("{name} {t_s:.1}/{duration_s:.0} s"));
            }
            SimProgress::Finished { name, .. } => {
                pb.inc(1);
                if !crate::progress::interactive() {
                    eprintln!("{name}: done");
                }
            }
        }
    })?;
    pb.finish_and_clear();
    eprintln!(
        "{}: {} recordings simulated, {} kept, {:.1} s",
        summary.out.display(),
        summary.simulated.len(),
        summary.skipped.len(),
        summary.wall_s
    );
    Ok(())
}
