//! `uavsafe export`: a trained model to ONNX (float, or int8 QDQ with calibration frames).

use std::path::PathBuf;

use anyhow::Context as _;
use uavsafe_deploy::export::export_checkpoint;
use uavsafe_deploy::quantize::{
    QuantizeConfig, calibration_frames, quantize_file, write_calibration_npy,
};

/// Arguments of `uavsafe export`.
#[derive(clap::Args)]
pub struct Args {
    /// A run folder, its `model/` folder or a checkpoint folder.
    #[arg(long)]
    pub model: PathBuf,
    /// The ONNX file to write (atomically).
    #[arg(long)]
    pub out: PathBuf,
    /// Write a statically quantised int8 QDQ model instead of the float one.
    #[arg(long, requires = "int8_data")]
    pub int8: bool,
    /// Dataset folder (with dataset.toml) whose frames calibrate the int8 ranges.
    // Named apart from `--calibration` (the radar homography of other commands); the old
    // `--calib*` spellings stay as hidden aliases for one release.
    #[arg(long, alias = "calib")]
    pub int8_data: Option<PathBuf>,
    /// Recordings of --int8-data to take the frames from (comma separated); default: all. Use
    /// training recordings: frames of the recordings you evaluate on would leak into the model.
    #[arg(
        long,
        alias = "calib-recordings",
        value_delimiter = ',',
        requires = "int8_data"
    )]
    pub int8_recordings: Option<Vec<String>>,
    /// int8 calibration frames, spread evenly over those recordings.
    #[arg(long, alias = "calib-frames", default_value_t = 200)]
    pub int8_frames: usize,
    /// Also write the int8 calibration frames as float32 NHWC .npy (for
    /// scripts/onnx_to_tflite.sh).
    #[arg(long, alias = "calib-npy", requires = "int8")]
    pub int8_npy: Option<PathBuf>,
    /// Folder for the calibration tensor cache; default: `export-cache` beside the output.
    #[arg(long)]
    pub scratch: Option<PathBuf>,
}

fn batch_kind(r: &uavsafe_deploy::export::ExportReport) -> &'static str {
    if r.dynamic_batch {
        "dynamic"
    } else {
        "fixed 1"
    }
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    if !args.int8 {
        let r = export_checkpoint(&args.model, &args.out)?;
        println!(
            "wrote {} ({} batch; {} nodes)",
            args.out.display(),
            batch_kind(&r),
            r.op_counts.iter().map(|(_, n)| n).sum::<usize>()
        );
        if let Some(why) = r.dynamic_error {
            eprintln!(
                "note: batch fixed to 1 because burn-onnx could not trace a dynamic batch: {why}"
            );
        }
        return Ok(());
    }
    let Some(calib) = args.int8_data.as_deref() else {
        anyhow::bail!("--int8 needs --int8-data DATA");
    };
    let float_path = args.out.with_extension("float.onnx.partial");
    let r = export_checkpoint(&args.model, &float_path)?;
    let scratch = args.scratch.clone().unwrap_or_else(|| {
        args.out
            .parent()
            .map(|p| p.join("export-cache"))
            .unwrap_or_else(|| PathBuf::from("export-cache"))
    });
    let (h, w) = uavsafe_deploy::onnx_io::input_hw(&float_path)?;
    let bar = crate::progress::bar(args.int8_frames as u64, "reading calibration frames");
    let frames = calibration_frames(
        calib,
        args.int8_recordings.as_deref(),
        h,
        w,
        args.int8_frames,
        &scratch,
        &mut |done, _| bar.set_position(done as u64),
    )
    .with_context(|| format!("calibration frames from {}", calib.display()))?;
    bar.finish_and_clear();
    if let Some(npy) = &args.int8_npy {
        write_calibration_npy(&frames, h, w, npy)?;
        eprintln!("wrote {} ({} frames, NHWC)", npy.display(), frames.len());
    }
    let bar = crate::progress::bar(frames.len() as u64, "calibrating activation ranges");
    let q = quantize_file(
        &float_path,
        &args.out,
        &frames,
        &QuantizeConfig::default(),
        &mut |done, _| bar.set_position(done as u64),
    )?;
    bar.finish_and_clear();
    std::fs::remove_file(&float_path).ok();
    println!(
        "wrote {} (int8 QDQ: {} weights per-channel, {} activations per-tensor, {} calibration frames; {} batch)",
        args.out.display(),
        q.quantized_weights,
        q.quantized_activations,
        frames.len(),
        batch_kind(&r)
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: super::Args,
    }

    fn parse(argv: &[&str]) -> super::Args {
        let base = ["uavsafe", "--model", "m", "--out", "o.onnx", "--int8"];
        Cli::try_parse_from(base.iter().chain(argv)).unwrap().args
    }

    #[test]
    fn the_old_calib_spellings_still_parse_as_the_int8_flags() {
        let new = parse(&[
            "--int8-data",
            "D",
            "--int8-recordings",
            "a,b",
            "--int8-frames",
            "7",
            "--int8-npy",
            "c.npy",
        ]);
        let old = parse(&[
            "--calib",
            "D",
            "--calib-recordings",
            "a,b",
            "--calib-frames",
            "7",
            "--calib-npy",
            "c.npy",
        ]);
        for a in [&new, &old] {
            assert_eq!(a.int8_data.as_deref(), Some(std::path::Path::new("D")));
            assert_eq!(a.int8_recordings, Some(vec!["a".into(), "b".into()]));
            assert_eq!(a.int8_frames, 7);
            assert_eq!(a.int8_npy.as_deref(), Some(std::path::Path::new("c.npy")));
        }
    }

    #[test]
    fn int8_without_its_data_is_refused_by_the_parser() {
        let base = ["uavsafe", "--model", "m", "--out", "o.onnx", "--int8"];
        assert!(Cli::try_parse_from(base).is_err());
    }
}
