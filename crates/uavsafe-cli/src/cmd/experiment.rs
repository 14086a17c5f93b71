//! `uavsafe experiment`: the paper's study end to end (simulate, train, evaluate, report).

use std::ops::ControlFlow;
use std::path::PathBuf;

use anyhow::Context as _;
use uavsafe_experiment::{Context, Event, ExperimentPlan};

use crate::progress::{TrainBar, bar};

/// Arguments of `uavsafe experiment`.
#[derive(clap::Args)]
pub struct Args {
    /// `quick` (≤ 30 min on 2 cores: small simulated dataset, reduced resolution and epochs),
    /// `paper` (full protocol: full resolution, 300 + 40 epochs, 5 folds; for a GPU) or `tiny` (CI).
    #[arg(long, default_value = "quick")]
    pub preset: String,
    /// Output folder; running the same command again resumes an interrupted experiment.
    #[arg(long)]
    pub out: PathBuf,
    /// A dataset folder (with dataset.toml) to use instead of simulating one.
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Override the preset's training seeds (comma separated).
    #[arg(long, value_delimiter = ',')]
    pub seeds: Option<Vec<u64>>,
    /// Compute backend.
    #[arg(long, default_value = "flex")]
    pub backend: crate::cmd::train::Backend,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut plan = ExperimentPlan::preset(&args.preset)?;
    if let Some(seeds) = args.seeds {
        anyhow::ensure!(!seeds.is_empty(), "--seeds needs at least one seed");
        plan.seeds = seeds;
    }
    let ctx = Context {
        plan,
        data: args.data,
        out: args.out.clone(),
        revision: crate::revision(),
        backend: args.backend.config(),
    };
    let mut runs = None;
    let mut train = TrainBar::new("");
    let mut on_event = |e: Event<'_>| {
        match e {
            Event::Stage(s) => eprintln!("{s}"),
            Event::Sim { done, total } => eprintln!("simulated {done}/{total} recordings"),
            Event::Run {
                label,
                index,
                total,
                cached,
            } => {
                let b = runs.get_or_insert_with(|| bar(total as u64, "training runs"));
                b.set_position(index as u64);
                if cached {
                    eprintln!("[{}/{total}] {label}: done before, kept", index + 1);
                } else {
                    eprintln!("[{}/{total}] {label}", index + 1);
                }
                train = TrainBar::new(label);
            }
            Event::Train(p) => train.update(p),
        }
        ControlFlow::Continue(())
    };
    let results = uavsafe_experiment::run(&ctx, &mut on_event)
        .with_context(|| format!("experiment in {}", args.out.display()))?;
    if let Some(b) = runs {
        b.finish_and_clear();
    }
    eprintln!(
        "wrote {}/report.md and results.json ({:.0} s)",
        args.out.display(),
        results.wall_s
    );
    for (model, row) in &results.peak_f1 {
        let cells: Vec<String> = row
            .iter()
            .map(|(s, m)| format!("{s} {:.3}±{:.3}", m.mean, m.std))
            .collect();
        println!("{model:>13}: {}", cells.join("  "));
    }
    Ok(())
}
