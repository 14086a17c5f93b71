//! `uavsafe train`: train one model from a config file on recordings of a dataset.

use std::io::IsTerminal;
use std::ops::ControlFlow;
use std::path::PathBuf;

use anyhow::Context as _;
use uavsafe_data::DatasetManifest;
use uavsafe_data::frame_dataset::{CacheConfig, CacheDtype, FrameDataset};
use uavsafe_experiment::DatasetSource;
use uavsafe_nn::{BackendConfig, BackendKind, TrainConfig};

use crate::dashboard::Dashboard;
use crate::progress::TrainBar;

/// How training progress is shown.
enum Display {
    Plain(TrainBar),
    Dashboard(Box<Dashboard>),
}

/// Compute backend on the command line.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum Backend {
    /// burn's pure-Rust CPU backend.
    Flex,
    /// burn's wgpu backend on Vulkan (build with `--features uavsafe-nn/wgpu`).
    Wgpu,
    /// burn's CUDA backend (build with `--features uavsafe-nn/cuda`).
    Cuda,
    /// burn's LibTorch backend on the CPU (build with `--features uavsafe-nn/tch`).
    Tch,
}

impl Backend {
    /// The training crate's backend config.
    pub fn config(self) -> BackendConfig {
        let kind = match self {
            Backend::Flex => BackendKind::Flex,
            Backend::Wgpu => BackendKind::Wgpu,
            Backend::Cuda => BackendKind::Cuda,
            Backend::Tch => BackendKind::Tch,
        };
        BackendConfig {
            kind,
            ..BackendConfig::default()
        }
    }
}

/// Arguments of `uavsafe train`.
#[derive(clap::Args)]
pub struct Args {
    /// Training config (TOML; see crates/uavsafe-nn/examples/train.toml).
    #[arg(long)]
    pub config: PathBuf,
    /// Dataset folder (with dataset.toml).
    #[arg(long)]
    pub data: PathBuf,
    /// Run folder (checkpoints, losses.csv, final model).
    #[arg(long)]
    pub out: PathBuf,
    /// Recordings to train on (comma separated); default: all of the dataset.
    #[arg(long, value_delimiter = ',')]
    pub recordings: Option<Vec<String>>,
    /// Validation recordings (comma separated; not trained on): each epoch is scored on them and
    /// the best epoch of each phase is kept (losses.csv, the dashboard's "valid" lines).
    #[arg(long, value_delimiter = ',')]
    pub val_recordings: Option<Vec<String>>,
    /// Continue the run in --out from its latest checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Plain progress (a bar and one line per epoch) instead of burn's training dashboard,
    /// which is shown when stdout is a terminal.
    #[arg(long)]
    pub plain: bool,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let config = TrainConfig::load(&args.config)?;
    let manifest = DatasetManifest::load(&args.data)?;
    let val_names = args.val_recordings.unwrap_or_default();
    let names: Vec<String> = match args.recordings {
        Some(r) => r,
        None => manifest
            .recordings
            .iter()
            .map(|e| e.name.clone())
            .filter(|n| !val_names.contains(n))
            .collect(),
    };
    if let Some(both) = names.iter().find(|n| val_names.contains(n)) {
        anyhow::bail!("recording {both:?} is in both --recordings and --val-recordings");
    }
    anyhow::ensure!(
        !names.is_empty(),
        "{}: no recordings to train on",
        args.data.display()
    );
    // The one rule for the input size: the downscale of the recordings' camera that gives the
    // config's input.
    let input = (config.model.height, config.model.width);
    let spec = uavsafe_pipeline::spec_for_recording(&args.data.join(&names[0]), input)
        .with_context(|| format!("{}: model input", args.config.display()))?;
    let calibration = uavsafe_pipeline::ensure_calibration(&args.data, &args.out, None)?;
    if calibration.is_none() {
        eprintln!(
            "warning: no calibration.toml or calibration/ recording in the dataset: the radar channel is zero"
        );
    }
    let cache = CacheConfig {
        dir: args.out.join("cache"),
        dtype: CacheDtype::U8,
    };
    let open = |names: &[String]| -> anyhow::Result<FrameDataset> {
        let paths: Vec<PathBuf> = names.iter().map(|n| args.data.join(n)).collect();
        let ds = FrameDataset::new(&paths, spec, calibration.as_ref(), Some(&cache))?;
        for w in ds.warnings() {
            eprintln!("warning: {w}");
        }
        Ok(ds)
    };
    let ds = open(&names)?;
    let val_ds = if val_names.is_empty() {
        None
    } else {
        Some(open(&val_names)?)
    };
    eprintln!(
        "training on {} frames of {} recordings",
        ds.len(),
        names.len()
    );
    let source = DatasetSource::new(&ds);
    let val_source = val_ds.as_ref().map(DatasetSource::new);
    let mut display = if !args.plain && std::io::stdout().is_terminal() {
        Display::Dashboard(Box::new(Dashboard::new()))
    } else {
        Display::Plain(TrainBar::new(""))
    };
    let mut progress = |p: &uavsafe_nn::Progress| match &mut display {
        Display::Plain(bar) => {
            bar.update(p);
            ControlFlow::Continue(())
        }
        Display::Dashboard(d) => d.update(p),
    };
    let report = if args.resume {
        uavsafe_nn::resume(&args.out, &source, val_source.as_ref(), &mut progress)
    } else {
        uavsafe_nn::train(
            &config,
            &source,
            val_source.as_ref(),
            &args.out,
            &crate::revision(),
            &mut progress,
        )
    };
    if let Display::Dashboard(d) = display {
        d.close();
    }
    let report = report?;
    match report.model_dir {
        Some(m) => eprintln!("final model in {}", m.display()),
        None => eprintln!("stopped; resume with --resume"),
    }
    Ok(())
}
