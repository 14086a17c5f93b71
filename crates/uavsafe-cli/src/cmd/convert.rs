//! `uavsafe convert`: a real rig's logs (DV .aedat4 + TI UART log + altimeter CSV) into a
//! recording folder v1.

use std::path::PathBuf;

use uavsafe_data::convert::{AltimeterClock, ConvertOptions, convert};
use uavsafe_data::{Difficulty, FlightMode, RecordingMeta};
use uavsafe_sensors::ti_uart::UartOptions;

/// Arguments of `uavsafe convert`.
#[derive(clap::Args)]
pub struct Args {
    /// The DV recording (.aedat4: events, frames, IMU, triggers).
    #[arg(long)]
    pub aedat: PathBuf,
    /// The TI mmWave out-of-box-demo UART log (SDK 1.x/2.x or 3.x, detected).
    #[arg(long)]
    pub uart: PathBuf,
    /// The altimeter log (CSV with columns t_us,height_m).
    #[arg(long)]
    pub altimeter: PathBuf,
    /// The recording folder to create.
    #[arg(long)]
    pub out: PathBuf,
    /// Recording name (default: the folder name).
    #[arg(long)]
    pub name: Option<String>,
    /// Set name (e.g. `f-aisles`).
    #[arg(long, default_value = "real")]
    pub set: String,
    /// Drone mode.
    #[arg(long, value_enum, default_value = "hover")]
    pub mode: ModeArg,
    /// Background difficulty.
    #[arg(long, value_enum, default_value = "medium")]
    pub difficulty: DifficultyArg,
    /// The altimeter CSV's clock: `dv` (the camera's raw timestamps) or `radar` (µs since the radar start pulse).
    #[arg(long, value_enum, default_value = "dv")]
    pub altimeter_clock: ClockArg,
    /// Doppler bin width of the radar configuration, m/s (SDK 1.x logs carry Doppler indices).
    #[arg(long, default_value_t = 0.12)]
    pub v_res: f32,
    /// Range bin width of the radar configuration, m.
    #[arg(long, default_value_t = 0.178)]
    pub range_res: f32,
    /// A folder of YOLO-format label files (one .txt per frame) to import as labels.csv.
    #[arg(long)]
    pub yolo_labels: Option<PathBuf>,
    /// The YOLO class id of a person.
    #[arg(long, default_value_t = 0)]
    pub person_class: u32,
}

/// Drone mode on the command line.
#[derive(Clone, Copy, clap::ValueEnum)]
pub enum ModeArg {
    /// Hovering.
    Hover,
    /// Flying forward.
    Fly,
}

/// Difficulty on the command line.
#[derive(Clone, Copy, clap::ValueEnum)]
pub enum DifficultyArg {
    /// Plain background.
    Easy,
    /// Some clutter.
    Medium,
    /// Aisles.
    Challenging,
}

/// Altimeter clock on the command line.
#[derive(Clone, Copy, clap::ValueEnum)]
pub enum ClockArg {
    /// The DV camera clock.
    Dv,
    /// Microseconds since the radar start pulse.
    Radar,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let name = args.name.clone().unwrap_or_else(|| {
        args.out
            .file_name()
            .map_or("recording".into(), |n| n.to_string_lossy().into_owned())
    });
    let mode = match args.mode {
        ModeArg::Hover => FlightMode::Hover,
        ModeArg::Fly => FlightMode::Fly,
    };
    let difficulty = match args.difficulty {
        DifficultyArg::Easy => Difficulty::Easy,
        DifficultyArg::Medium => Difficulty::Medium,
        DifficultyArg::Challenging => Difficulty::Challenging,
    };
    let opts = ConvertOptions {
        meta: RecordingMeta::new(&name, &args.set, mode, difficulty),
        uart: UartOptions {
            v_res_mps: args.v_res,
            range_res_m: args.range_res,
            ..UartOptions::default()
        },
        altimeter_clock: match args.altimeter_clock {
            ClockArg::Dv => AltimeterClock::Dv,
            ClockArg::Radar => AltimeterClock::RadarStart,
        },
        yolo_labels: args.yolo_labels.clone(),
        person_class: args.person_class,
    };
    let r = convert(&args.aedat, &args.uart, &args.altimeter, &args.out, &opts)?;
    for w in &r.warnings {
        eprintln!("warning: {w}");
    }
    eprintln!(
        "{}: {} frames, {} events, {} radar frames ({} detections), {} altitude samples",
        args.out.display(),
        r.frames,
        r.events,
        r.radar_frames,
        r.detections,
        r.altitude_samples
    );
    Ok(())
}
