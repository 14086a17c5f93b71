//! `uavsafe preview`: what the network sees for one frame (PNG) or a frame range (animated GIF):
//! RGB with the label box, DVS positive, DVS negative, radar columns over the image.

use std::path::PathBuf;

use anyhow::Context as _;
use uavsafe_data::frame_dataset::FrameDataset;
use uavsafe_data::tensor::TensorSpec;

/// Arguments of `uavsafe preview`.
#[derive(clap::Args)]
pub struct Args {
    /// Recording folder.
    pub recording: PathBuf,
    /// One frame (0-based) → PNG.
    #[arg(long, conflicts_with = "frames")]
    pub frame: Option<usize>,
    /// A frame range `A..B` (B exclusive) → animated GIF.
    #[arg(long)]
    pub frames: Option<String>,
    /// Output file (.png for --frame, .gif for --frames).
    #[arg(long)]
    pub out: PathBuf,
    /// calibration.toml for the radar columns; default: the dataset's (the recording's parent
    /// folder), else one estimated from the dataset's calibration/ recording, else no radar.
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Integer downscale of the tensor.
    #[arg(long, default_value_t = 1)]
    pub downscale: u32,
    /// GIF frame time in ms.
    #[arg(long, default_value_t = 33)]
    pub frame_ms: u32,
}

fn parse_range(s: &str) -> anyhow::Result<std::ops::Range<usize>> {
    let (a, b) = s
        .split_once("..")
        .with_context(|| format!("--frames {s:?}: expected A..B"))?;
    let a: usize = a
        .trim()
        .parse()
        .with_context(|| format!("--frames {s:?}: A is not a number"))?;
    let b: usize = b
        .trim()
        .parse()
        .with_context(|| format!("--frames {s:?}: B is not a number"))?;
    anyhow::ensure!(a < b, "--frames {s:?}: expected A < B");
    Ok(a..b)
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let calibration = uavsafe_pipeline::calibration_for_recording(
        &args.recording,
        args.calibration.as_deref(),
        None,
    )?;
    if calibration.is_none() {
        eprintln!("warning: no calibration found: the radar panel is empty");
    }
    let ds = FrameDataset::new(
        std::slice::from_ref(&args.recording),
        TensorSpec {
            downscale: args.downscale,
        },
        calibration.as_ref(),
        None,
    )?;
    match (args.frame, &args.frames) {
        (Some(n), None) => {
            anyhow::ensure!(
                n < ds.len(),
                "--frame {n}: the recording has {} frames",
                ds.len()
            );
            uavsafe_data::preview::preview_png(&ds.get(n)?, &args.out)?;
        }
        (None, Some(r)) => {
            let range = parse_range(r)?;
            uavsafe_data::preview::preview_gif(&ds, range, args.frame_ms, &args.out)?;
        }
        _ => anyhow::bail!("give --frame N (PNG) or --frames A..B (GIF)"),
    }
    eprintln!("wrote {}", args.out.display());
    Ok(())
}
