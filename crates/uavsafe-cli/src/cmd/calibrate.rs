//! `uavsafe calibrate`: the radar → image homography M (paper §IV-A, eq. 9) from a calibration
//! recording with a corner reflector, or from a CSV of measured correspondences, and the run-time
//! ground-depth model stored with it.

use std::path::PathBuf;

use uavsafe_data::Recording;
use uavsafe_data::calibration::{calibrate_from_csv, calibrate_from_recording};
use uavsafe_data::projection::{DEFAULT_REFLECTOR_HEIGHT_M, GroundDepth};
use uavsafe_sensors::camera::{Intrinsics, Mount};

/// Arguments of `uavsafe calibrate`.
#[derive(clap::Args)]
pub struct Args {
    /// A calibration recording (with reflector.csv), e.g. the simulator's DIR/calibration.
    #[arg(long, conflicts_with = "csv")]
    pub recording: Option<PathBuf>,
    /// A CSV of correspondences: range_m,azimuth_rad,height_m,u_px,v_px, optionally
    /// reflector_height_m (the reflector's height above the floor; default 0); u_px, v_px are the
    /// image of the floor point below the reflector.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// With --csv: take the camera intrinsics and mount from this recording's recording.toml
    /// (default: the DAVIS346 defaults of DESIGN.md §3).
    #[arg(long, requires = "csv")]
    pub like: Option<PathBuf>,
    /// At run time, use the paper's literal ground depth r·cosθ instead of the slant range with a
    /// reflector-height prior.
    #[arg(
        long,
        alias = "no-slant-correction",
        conflicts_with = "reflector_prior_m"
    )]
    pub literal_depth: bool,
    /// At run time, the assumed height above the floor of what the radar sees, metres (default:
    /// a person's RCS-weighted mean height; 0 = everything on the floor). The fit itself uses the
    /// reflectors' true heights.
    #[arg(long)]
    pub reflector_prior_m: Option<f64>,
    /// Output calibration.toml.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let ground_depth = if args.literal_depth {
        GroundDepth::Literal
    } else {
        GroundDepth::Slant {
            reflector_height_m: args.reflector_prior_m.unwrap_or(DEFAULT_REFLECTOR_HEIGHT_M),
        }
    };
    let cal = match (&args.recording, &args.csv) {
        (Some(r), None) => {
            let (cal, warnings) = calibrate_from_recording(r, ground_depth)?;
            for w in warnings {
                eprintln!("warning: {w}");
            }
            cal
        }
        (None, Some(csv)) => {
            let (k, m) = match &args.like {
                Some(r) => {
                    let rec = Recording::open(r)?;
                    (rec.meta().intrinsics, rec.meta().mount)
                }
                None => (Intrinsics::default(), Mount::default()),
            };
            calibrate_from_csv(csv, &k, &m, ground_depth)?
        }
        _ => anyhow::bail!("give --recording DIR or --csv FILE"),
    };
    cal.save(&args.out)?;
    println!(
        "{}: {} correspondences, reprojection_px_median {:.3}, reprojection_px_max {:.3}, ground depth {:?}",
        args.out.display(),
        cal.correspondences,
        cal.reprojection_px_median,
        cal.reprojection_px_max,
        cal.ground_depth
    );
    Ok(())
}
