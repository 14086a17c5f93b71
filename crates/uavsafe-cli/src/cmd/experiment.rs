//! `uavsafe experiment`: the paper's study end to end (simulate, train, evaluate, report).

use std::ops::ControlFlow;
use std::path::PathBuf;

use anyhow::Context as _;
use uavsafe_experiment::{Context, Event, ExperimentPlan};

use crate::progress::{TrainBar, bar, line};

/// Arguments of `uavsafe experiment`.
#[derive(clap::Args)]
pub struct Args {
    /// `quick` (≤ 30 min on 2 cores: small simulated dataset, reduced resolution and epochs),
    /// `study` (the paper's 5 folds, 3 seeds, 10 s acquisitions; overnight on 2 cores),
    /// `paper` (full protocol: full resolution, 300 + 40 epochs, 5 folds; for a GPU) or `tiny` (CI).
    #[arg(long, default_value = "quick")]
    pub preset: String,
    /// A plan file (TOML, the layout of the `plan.toml` every experiment folder starts with) to
    /// run instead of a preset: copy one, change the recipe, run it into a new --out.
    #[arg(long, conflicts_with = "preset")]
    pub plan: Option<PathBuf>,
    /// Output folder; running the same command again resumes an interrupted experiment.
    #[arg(long, required_unless_present = "dry_run")]
    pub out: Option<PathBuf>,
    /// A dataset folder (with dataset.toml) to use instead of simulating one.
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Override the preset's training seeds (comma separated).
    #[arg(long, value_delimiter = ',')]
    pub seeds: Option<Vec<u64>>,
    /// Compute backend (default: tch in a build with that feature, else flex).
    #[arg(long, default_value = uavsafe_nn::DEFAULT_BACKEND)]
    pub backend: crate::cmd::train::Backend,
    /// Train each run data-parallel over this many devices of --backend (GPUs 0..N-1; burn-train's
    /// MultiDevice strategy, optimizer on GPU 0).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..))]
    pub data_parallel: u16,
    /// Training runs at once (each with cores / N threads); default: one per core on the CPU
    /// backend, one on a GPU.
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..))]
    pub jobs: Option<u16>,
    /// Print the plan (datasets, folds, runs, epochs, estimated CPU cost) and exit without
    /// simulating or training anything.
    #[arg(long)]
    pub dry_run: bool,
    /// With --dry-run: print the plan and estimate as one JSON object.
    #[arg(long, requires = "dry_run")]
    pub json: bool,
    /// With --dry-run: also time a few training steps here (`uavsafe bench train` at 6×65×86,
    /// a few seconds) and scale the estimate to this machine.
    #[arg(long, requires = "dry_run")]
    pub measure: bool,
    /// Write the report of the folds done so far in --out (an interim report while folds are
    /// still to train) and exit, training nothing; the plan is the folder's plan.toml. Safe
    /// beside a running experiment: it only reads runs and rewrites the report files.
    #[arg(long, conflicts_with_all = ["dry_run", "plan", "seeds"], requires = "out")]
    pub report: bool,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut plan = match &args.plan {
        Some(path) => ExperimentPlan::load(path)?,
        None => ExperimentPlan::preset(&args.preset)?,
    };
    if let Some(seeds) = args.seeds {
        anyhow::ensure!(!seeds.is_empty(), "--seeds needs at least one seed");
        plan.seeds = seeds;
    }
    if args.dry_run {
        let data = match &args.data {
            Some(d) => Some(
                uavsafe_experiment::DatasetSummary::load(d)
                    .with_context(|| format!("dataset {}", d.display()))?,
            ),
            None => None,
        };
        let estimate = plan.estimate(data.as_ref())?;
        let machine = if args.measure {
            // `bench train`'s figure at the cost model's reference input, on this backend.
            let (height, width) = uavsafe_experiment::plan::REFERENCE_BENCH_INPUT;
            let r = crate::cmd::bench::bench_train(args.backend, 16, height, width, 20)?;
            Some(estimate.on_machine(r.samples_per_s))
        } else {
            None
        };
        if args.json {
            let j = serde_json::json!({ "plan": plan, "estimate": estimate, "machine": machine });
            println!("{}", serde_json::to_string_pretty(&j)?);
        } else {
            print!("{}", estimate.to_text());
            if let Some(m) = &machine {
                println!("{}", m.to_text());
            }
            println!(
                "test-time sensor sets: {}",
                plan.sensor_sets
                    .iter()
                    .map(|s| s.key())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            for c in &plan.conditions {
                println!("test condition {}", c.describe());
            }
            for d in plan.deviations() {
                println!("deviation from the paper: {d}");
            }
            println!(
                "batch {}, Adam lr {}, seeds {:?}, data: {}",
                plan.batch_size,
                plan.learning_rate,
                plan.seeds,
                args.data.as_ref().map_or_else(
                    || format!(
                        "simulated ({} acquisitions × {} s)",
                        plan.sim.only.as_ref().map_or(30, Vec::len),
                        plan.sim.duration_s
                    ),
                    |d| d.display().to_string()
                )
            );
        }
        return Ok(());
    }
    let out = args.out.clone().context("--out is required")?;
    if args.report {
        let results = uavsafe_experiment::report_so_far(&out, args.data.as_deref(), &mut |e| {
            if let Event::Stage(s) = e {
                eprintln!("{s}");
            }
            ControlFlow::Continue(())
        })
        .with_context(|| format!("report of the experiment in {}", out.display()))?;
        print_results(&out, &results);
        return Ok(());
    }
    let ctx = Context {
        plan,
        data: args.data,
        out: out.clone(),
        revision: crate::revision(),
        backend: uavsafe_nn::BackendConfig {
            data_parallel: args.data_parallel as usize,
            ..args.backend.config()
        },
        jobs: args.jobs.map(usize::from),
    };
    let mut runs = None;
    let multi = indicatif::MultiProgress::new();
    let mut train: std::collections::BTreeMap<String, TrainBar> = Default::default();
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
                let b = runs.get_or_insert_with(|| multi.add(bar(total as u64, "training runs")));
                b.set_position(index as u64);
                if cached {
                    line(
                        &multi,
                        &format!("[{}/{total}] {label}: done before, kept", index + 1),
                    );
                } else {
                    line(&multi, &format!("[{}/{total}] {label}", index + 1));
                }
                train.insert(label.clone(), TrainBar::in_multi(label, &multi));
            }
            Event::Train { label, progress } => {
                if let Some(b) = train.get_mut(label) {
                    b.update(progress);
                }
            }
        }
        ControlFlow::Continue(())
    };
    let results = uavsafe_experiment::run(&ctx, &mut on_event)
        .with_context(|| format!("experiment in {}", out.display()))?;
    if let Some(b) = runs {
        b.finish_and_clear();
    }
    print_results(&out, &results);
    Ok(())
}

/// Where the report went, and each model's pooled peak F1 per sensor set.
fn print_results(out: &std::path::Path, results: &uavsafe_eval::Results) {
    let part = results.interim.as_ref().map_or(String::new(), |i| {
        format!(
            ", interim: {} of {} folds",
            i.folds_done.len(),
            i.folds_total
        )
    });
    eprintln!(
        "wrote {}/report.md and results.json ({:.0} s{part})",
        out.display(),
        results.wall_s
    );
    for (model, row) in &results.peak_f1 {
        let cells: Vec<String> = row
            .iter()
            .map(|(s, m)| format!("{s} {:.3}±{:.3}", m.mean, m.std))
            .collect();
        println!("{model:>13}: {}", cells.join("  "));
    }
}
