//! `uavsafe inspect`: summarise an .aedat4 file, a TI UART log or a recording folder.

use std::io::Read;
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use serde::Serialize;
use uavsafe_data::Recording;
use uavsafe_sensors::aedat::{self, AedatSummary};
use uavsafe_sensors::ti_uart::{self, UartOptions, UartSummary};

/// Arguments of `uavsafe inspect`.
#[derive(clap::Args)]
pub struct Args {
    /// Print one JSON object instead of a readable summary.
    #[arg(long)]
    pub json: bool,
    /// An .aedat4 file, a TI mmWave UART log (.dat/.bin), or a recording folder.
    pub path: PathBuf,
}

/// The summary of a recording folder: the same figures per stream.
#[derive(Serialize)]
struct RecordingSummary {
    name: String,
    davis: AedatSummary,
    radar: RadarSummary,
    altimeter: AltimeterSummary,
    labels: LabelSummary,
    warnings: Vec<String>,
}

#[derive(Serialize)]
struct RadarSummary {
    frames: u64,
    points: u64,
}

#[derive(Serialize)]
struct AltimeterSummary {
    samples: u64,
    height_min_m: Option<f32>,
    height_max_m: Option<f32>,
}

#[derive(Serialize)]
struct LabelSummary {
    frames: u64,
    present: u64,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let p = &args.path;
    if p.is_dir() {
        let s = recording(p)?;
        if args.json {
            println!("{}", serde_json::to_string(&s)?);
        } else {
            println!("recording {} ({})", s.name, p.display());
            print_aedat("  davis.aedat4", &s.davis);
            let per = if s.radar.frames > 0 {
                s.radar.points as f64 / s.radar.frames as f64
            } else {
                0.0
            };
            println!(
                "  radar: {} frames, {} detections, {per:.2} per frame",
                s.radar.frames, s.radar.points
            );
            match (s.altimeter.height_min_m, s.altimeter.height_max_m) {
                (Some(lo), Some(hi)) => println!(
                    "  altimeter: {} samples, {lo:.2}–{hi:.2} m",
                    s.altimeter.samples
                ),
                _ => println!("  altimeter: no samples"),
            }
            println!(
                "  labels: {} frames, person present in {}",
                s.labels.frames, s.labels.present
            );
            for w in &s.warnings {
                println!("  warning: {w}");
            }
        }
    } else if is_aedat(p)? {
        let s = aedat::summarize(p)?;
        if args.json {
            println!("{}", serde_json::to_string(&s)?);
        } else {
            print_aedat(&p.display().to_string(), &s);
        }
    } else {
        let s = ti_uart::summarize(p, &UartOptions::default())?;
        // A file with no AEDAT4 header and no TI frame is neither format: say so rather than
        // summarise an empty radar log.
        anyhow::ensure!(
            s.frames > 0,
            "{}: not a recognised file: no AEDAT4 header (`#!AER-DAT4`) at its start and no TI \
             mmWave UART frame (magic word 02 01 04 03 06 05 08 07) in it; expected an .aedat4 file, \
             a TI out-of-box-demo UART log or a recording folder",
            p.display()
        );
        if args.json {
            println!("{}", serde_json::to_string(&s)?);
        } else {
            print_uart(p, &s);
        }
    }
    Ok(())
}

fn is_aedat(p: &Path) -> anyhow::Result<bool> {
    let mut head = [0u8; 12];
    let mut f = std::fs::File::open(p).with_context(|| format!("{}: cannot open", p.display()))?;
    let n = f
        .read(&mut head)
        .with_context(|| format!("{}: cannot read", p.display()))?;
    Ok(head[..n].starts_with(b"#!AER-DAT4"))
}

fn recording(dir: &Path) -> anyhow::Result<RecordingSummary> {
    let rec = Recording::open(dir)?;
    let davis = aedat::summarize(rec.aedat_path())?;
    let dets = rec.detections();
    let mut frames: Vec<u32> = dets.iter().map(|d| d.frame).collect();
    frames.dedup();
    let alt = rec.altimeter().samples();
    let labels = rec.labels();
    Ok(RecordingSummary {
        name: rec.meta().name.clone(),
        davis,
        radar: RadarSummary {
            frames: frames.len() as u64,
            points: dets.len() as u64,
        },
        altimeter: AltimeterSummary {
            samples: alt.len() as u64,
            height_min_m: alt.iter().map(|a| a.height_m).reduce(f32::min),
            height_max_m: alt.iter().map(|a| a.height_m).reduce(f32::max),
        },
        labels: LabelSummary {
            frames: labels.len() as u64,
            present: labels.iter().filter(|l| l.present).count() as u64,
        },
        warnings: rec.warnings().to_vec(),
    })
}

fn print_aedat(name: &str, s: &AedatSummary) {
    let size = match (s.width, s.height) {
        (Some(w), Some(h)) => format!("{w}×{h}"),
        _ => "size unknown".into(),
    };
    let span_s = match (s.t_first_us, s.t_last_us) {
        (Some(a), Some(b)) if b > a => Some((b - a) as f64 * 1e-6),
        _ => None,
    };
    println!("{name}: {size}");
    match span_s {
        Some(t) => println!(
            "  events: {} ({} ON, {:.1} %) over {t:.3} s = {:.3} M events/s",
            s.events,
            s.events_on,
            100.0 * s.events_on as f64 / s.events.max(1) as f64,
            s.events as f64 / t * 1e-6
        ),
        None => println!("  events: {}", s.events),
    }
    match span_s {
        Some(t) if s.frames > 1 => {
            println!("  frames: {} ({:.1} FPS)", s.frames, s.frames as f64 / t)
        }
        _ => println!("  frames: {}", s.frames),
    }
    println!("  imu samples: {}, triggers: {}", s.imu, s.triggers);
}

fn print_uart(p: &Path, s: &UartSummary) {
    println!(
        "{}: TI mmWave UART stream, SDK {}",
        p.display(),
        s.sdk.map_or("unknown".into(), |v| format!("{v}.x"))
    );
    let per = if s.frames > 0 {
        s.points as f64 / s.frames as f64
    } else {
        0.0
    };
    println!(
        "  frames: {}, points: {} ({per:.2} per frame), issues: {}",
        s.frames, s.points, s.issues
    );
}
