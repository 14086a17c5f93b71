//! `uavsafe eval`: peak F1 and AP of one trained model under test-time sensor ablations.

use std::path::PathBuf;

use uavsafe_pipeline::SensorSet;

/// Arguments of `uavsafe eval`.
#[derive(clap::Args)]
pub struct Args {
    /// A run folder, its `model/` folder or a checkpoint folder.
    #[arg(long, required_unless_present = "onnx", conflicts_with = "onnx")]
    pub model: Option<PathBuf>,
    /// An exported ONNX file (`uavsafe export`, float or int8) to score instead of a checkpoint.
    #[arg(long)]
    pub onnx: Option<PathBuf>,
    /// Engine that runs `--onnx`: tract, onnxruntime, or auto (onnxruntime if it loads).
    #[arg(long, default_value = "auto", requires = "onnx")]
    pub engine: String,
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
    /// Compute backend (default: tch in a build with that feature, else flex).
    #[arg(long, default_value = uavsafe_nn::DEFAULT_BACKEND)]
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
    let e = match (&args.model, &args.onnx) {
        (Some(model), _) => {
            let scratch = args
                .scratch
                .clone()
                .unwrap_or_else(|| model.join("eval-cache"));
            uavsafe_pipeline::evaluate_model(
                model,
                &args.data,
                args.recordings.as_deref(),
                &sets,
                &args.backend.config(),
                &scratch,
            )?
        }
        (None, Some(onnx)) => {
            let kind: uavsafe_deploy::EngineKind = args.engine.parse()?;
            anyhow::ensure!(
                kind != uavsafe_deploy::EngineKind::Burn,
                "--engine burn runs checkpoints; use --model for those"
            );
            let scratch = args.scratch.clone().unwrap_or_else(|| {
                onnx.parent()
                    .unwrap_or(std::path::Path::new("."))
                    .join("eval-cache")
            });
            let mut engine = uavsafe_deploy::open_engine(kind, onnx)?;
            eprintln!("running {} with {}", onnx.display(), engine.name());
            uavsafe_deploy::evaluate::evaluate_engine(
                engine.as_mut(),
                &onnx.display().to_string(),
                &args.data,
                args.recordings.as_deref(),
                &sets,
                &scratch,
            )?
        }
        (None, None) => unreachable!("clap requires --model or --onnx"),
    };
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
