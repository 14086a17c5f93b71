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
    #[arg(long, requires = "calib")]
    pub int8: bool,
    /// Dataset folder (with dataset.toml) whose frames calibrate the int8 ranges.
    #[arg(long)]
    pub calib: Option<PathBuf>,
    /// Recordings of --calib to take the frames from (comma separated); default: all. Use
    /// training recordings: frames of the recordings you evaluate on would leak into the model.
    #[arg(long, value_delimiter = ',', requires = "calib")]
    pub calib_recordings: Option<Vec<String>>,
    /// Calibration frames, spread evenly over those recordings.
    #[arg(long, default_value_t = 200)]
    pub calib_frames: usize,
    /// Also write the calibration frames as float32 NHWC .npy (for scripts/onnx_to_tflite.sh).
    #[arg(long, requires = "int8")]
    pub calib_npy: Option<PathBuf>,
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
    let calib = args
        .calib
        .as_deref()
        .expect("clap requires --calib with --int8");
    let float_path = args.out.with_extension("float.onnx.partial");
    let r = export_checkpoint(&args.model, &float_path)?;
    let scratch = args.scratch.clone().unwrap_or_else(|| {
        args.out
            .parent()
            .map(|p| p.join("export-cache"))
            .unwrap_or_else(|| PathBuf::from("export-cache"))
    });
    let (h, w) = uavsafe_deploy::onnx_io::input_hw(&float_path)?;
    let bar = crate::progress::bar(args.calib_frames as u64, "reading calibration frames");
    let frames = calibration_frames(
        calib,
        args.calib_recordings.as_deref(),
        h,
        w,
        args.calib_frames,
        &scratch,
        &mut |done, _| bar.set_position(done as u64),
    )
    .with_context(|| format!("calibration frames from {}", calib.display()))?;
    bar.finish_and_clear();
    if let Some(npy) = &args.calib_npy {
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
