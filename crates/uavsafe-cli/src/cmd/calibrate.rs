//! `uavsafe calibrate`: the radar → image homography M (paper §IV-A, eq. 9) from a calibration
//! recording with a corner reflector, or from a CSV of measured correspondences.

use std::path::PathBuf;

use uavsafe_data::Recording;
use uavsafe_data::calibration::{calibrate_from_csv, calibrate_from_recording};
use uavsafe_sensors::camera::{Intrinsics, Mount};

/// Arguments of `uavsafe calibrate`.
#[derive(clap::Args)]
pub struct Args {
    /// A calibration recording (with reflector.csv), e.g. the simulator's DIR/calibration.
    #[arg(long, conflicts_with = "csv")]
    pub recording: Option<PathBuf>,
    /// A CSV of correspondences: range_m,azimuth_rad,height_m,u_px,v_px.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// With --csv: take the camera intrinsics and mount from this recording's recording.toml
    /// (default: the DAVIS346 defaults of DESIGN.md §3).
    #[arg(long, requires = "csv")]
    pub like: Option<PathBuf>,
    /// Use the paper's literal ground depth r·cosθ instead of correcting the slant range.
    #[arg(long)]
    pub no_slant_correction: bool,
    /// Output calibration.toml.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let slant = !args.no_slant_correction;
    let cal = match (&args.recording, &args.csv) {
        (Some(r), None) => {
            let (cal, warnings) = calibrate_from_recording(r, slant)?;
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
            calibrate_from_csv(csv, &k, &m, slant)?
        }
        _ => anyhow::bail!("give --recording DIR or --csv FILE"),
    };
    cal.save(&args.out)?;
    println!(
        "{}: {} correspondences, reprojection_px_median {:.3}, reprojection_px_max {:.3}",
        args.out.display(),
        cal.correspondences,
        cal.reprojection_px_median,
        cal.reprojection_px_max
    );
    Ok(())
}
