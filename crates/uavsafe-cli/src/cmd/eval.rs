//! `uavsafe eval`: peak F1 and AP of one trained model under test-time sensor ablations.

use std::path::PathBuf;

use uavsafe_experiment::SensorSet;

/// Arguments of `uavsafe eval`.
#[derive(clap::Args)]
pub struct Args {
    /// A run folder, its `model/` folder or a checkpoint folder.
    #[arg(long)]
    pub model: PathBuf,
    /// Dataset folder (with dataset.toml).
    #[arg(long)]
    pub data: PathBuf,
    /// Recordings to evaluate on (comma separated); default: all of the dataset.
    #[arg(long, value_delimiter = ',')]
    pub recordings: Option<Vec<String>>,
    /// Sensor sets (comma separated keys: all, rgb_fault, no_dvs, no_radar, rgb_fault_no_radar,
    /// rgb_fault_no_dvs, no_dvs_no_radar); default: all of them.
    #[arg(long, value_delimiter = ',')]
    pub sensors: Option<Vec<String>>,
    /// Folder for the tensor cache; default: a `eval-cache` folder beside the model.
    #[arg(long)]
    pub scratch: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Compute backend.
    #[arg(long, default_value = "flex")]
    pub backend: crate::cmd::train::Backend,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let sets: Vec<SensorSet> = match &args.sensors {
        None => SensorSet::EVERY.to_vec(),
        Some(keys) => keys
            .iter()
            .map(|k| {
                SensorSet::from_key(k).ok_or_else(|| {
                    anyhow::anyhow!(
                        "--sensors: unknown sensor set {k:?}; expected one of {}",
                        SensorSet::EVERY.map(|s| s.key()).join(", ")
                    )
                })
            })
            .collect::<anyhow::Result<_>>()?,
    };
    let scratch = args
        .scratch
        .clone()
        .unwrap_or_else(|| args.model.join("eval-cache"));
    let e = uavsafe_experiment::evaluate_model(
        &args.model,
        &args.data,
        args.recordings.as_deref(),
        &sets,
        &args.backend.config(),
        &scratch,
    )?;
    if args.json {
        println!("{}", serde_json::to_string(&e)?);
    } else {
        println!(
            "{} on {} frames of {}",
            e.model,
            e.frames,
            e.recordings.join(", ")
        );
        for (k, s) in &e.sensors {
            println!(
                "{k:>20}: peak F1 {:.3} (threshold {:.3}, P {:.3}, R {:.3}), AP {:.3}",
                s.peak_f1.f1,
                s.peak_f1.threshold,
                s.peak_f1.precision,
                s.peak_f1.recall,
                s.average_precision
            );
        }
    }
    Ok(())
}
