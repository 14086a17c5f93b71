//! The calibration recording: a corner reflector (high RCS, static) on a stand
//! [`REFLECTOR_HEIGHT_M`] high, placed in turn over known floor spots in front of a drone hovering
//! still at several heights, so that `uavsafe calibrate` can fit
//! the radar → image homography (paper §IV-A). For this recording only the radar's Doppler threshold
//! is disabled (`v_min = 0`, recorded in `recording.toml`): the reflector is static and the drone
//! hovers, so the paper's v_min = 0.36 m/s would reject it. The hall is empty and its walls carry no
//! reflectors, so the reflector is the only strong target. Next to the recording, `reflector.csv`
//! gives per radar frame the reflector's true floor position in the body frame, the pixel position
//! of that floor point through the simulated camera and the reflector's height above the floor:
//! `t_us,x_m,y_m,u_px,v_px,z_m` (the fit needs the height: the radar measures the slant range to
//! the reflector, not to its floor point).

use std::path::Path;

use uavsafe_data::{Difficulty, FlightMode, RecordingMeta};
use uavsafe_sensors::{Detection, Event, Frame, Imu, Trigger};

use crate::acquisition::{self, AcquisitionStats, Setup};
use crate::dataset::{SimOptions, SimProgress, WriterSink, radar_summary};
use crate::drone::DroneTrajectory;
use crate::error::SimError;
use crate::labels::FrameLabel;
use crate::sink::RecordingSink;
use crate::texture::Material;
use crate::world::World;

/// Folder name of the calibration recording inside the dataset.
pub const NAME: &str = "calibration";
/// File with the reflector's true positions.
pub const REFLECTOR_FILE: &str = "reflector.csv";
/// Drone heights, metres.
pub const HEIGHTS_M: [f64; 4] = [1.0, 1.5, 2.0, 2.5];
/// Floor spots (x right, y forward, metres from the point below the drone), all inside the camera's
/// view at every height and inside the radar's range.
pub const SPOTS_M: [(f64, f64); 6] = [
    (-1.0, 3.5),
    (1.0, 3.5),
    (0.0, 5.0),
    (-1.8, 6.5),
    (1.8, 6.5),
    (0.0, 8.0),
];
/// Radar cross-section of the corner reflector, m² (a trihedral with ~9 cm edges at 79 GHz).
pub const REFLECTOR_RCS_M2: f64 = 10.0;
/// Height of the reflector's phase centre above the floor, metres (on a stand, as a tripod holds
/// one; below the lowest drone height, so the radar looks down on it at every height).
pub const REFLECTOR_HEIGHT_M: f64 = 0.5;

/// Shifts all timestamps and frame numbers of one segment.
struct OffsetSink<'a> {
    inner: &'a mut dyn RecordingSink,
    dt_us: i64,
    frame0: u32,
    radar0: u32,
}

impl RecordingSink for OffsetSink<'_> {
    fn events(&mut self, ev: &[Event]) -> Result<(), SimError> {
        let v: Vec<Event> = ev
            .iter()
            .map(|e| Event {
                t_us: e.t_us + self.dt_us,
                ..*e
            })
            .collect();
        self.inner.events(&v)
    }
    fn frame(&mut self, f: &Frame) -> Result<(), SimError> {
        let mut f = f.clone();
        f.t_us += self.dt_us;
        f.exposure_begin_us += self.dt_us;
        f.exposure_end_us += self.dt_us;
        self.inner.frame(&f)
    }
    fn imu(&mut self, s: &[Imu]) -> Result<(), SimError> {
        let v: Vec<Imu> = s
            .iter()
            .map(|i| Imu {
                t_us: i.t_us + self.dt_us,
                ..*i
            })
            .collect();
        self.inner.imu(&v)
    }
    fn triggers(&mut self, t: &[Trigger]) -> Result<(), SimError> {
        let v: Vec<Trigger> = t
            .iter()
            .map(|i| Trigger {
                t_us: i.t_us + self.dt_us,
                ..*i
            })
            .collect();
        self.inner.triggers(&v)
    }
    fn detections(&mut self, d: &[Detection]) -> Result<(), SimError> {
        let v: Vec<Detection> = d
            .iter()
            .map(|x| Detection {
                t_us: x.t_us + self.dt_us,
                frame: x.frame + self.radar0,
                ..*x
            })
            .collect();
        self.inner.detections(&v)
    }
    fn altitude(&mut self, t_us: i64, height_m: f32) -> Result<(), SimError> {
        self.inner.altitude(t_us + self.dt_us, height_m)
    }
    fn label(&mut self, l: &FrameLabel) -> Result<(), SimError> {
        self.inner.label(&FrameLabel {
            t_us: l.t_us + self.dt_us,
            frame: l.frame + self.frame0,
            ..*l
        })
    }
}

/// One row of `reflector.csv`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReflectorRow {
    /// Radar frame time, microseconds.
    pub t_us: i64,
    /// Floor position right of the body origin, metres.
    pub x_m: f64,
    /// Floor position ahead of the body origin, metres.
    pub y_m: f64,
    /// Image column of that floor point.
    pub u_px: f64,
    /// Image row of that floor point.
    pub v_px: f64,
    /// Height of the reflector above that floor point, metres.
    pub z_m: f64,
}

/// Runs the calibration plan (every height × spot for `hold_s` seconds each) into `sink`; returns
/// the statistics and the reflector rows.
pub fn run_calibration(
    opts: &SimOptions,
    hold_s: f64,
    sink: &mut dyn RecordingSink,
) -> Result<(AcquisitionStats, Vec<ReflectorRow>), SimError> {
    let mut cfg = opts.config.clone();
    cfg.detector.v_min_mps = 0.0;
    cfg.dvs_enabled = false;
    let hold_us = (hold_s * 1e6).round() as i64;
    let frames_per = (hold_us as f64 * cfg.aps.fps / 1e6).ceil() as u32;
    let radar_per = (hold_us as f64 * cfg.radar.frame_rate_hz / 1e6).ceil() as u32;
    let radar_us = 1e6 / cfg.radar.frame_rate_hz;
    let mut total = AcquisitionStats::default();
    let mut rows = Vec::new();
    let mut k = 0u32;
    for &h in &HEIGHTS_M {
        for &(x, y) in &SPOTS_M {
            let mut world = World::hall(-15.0, -10.0, 15.0, 30.0, 6.0, 77);
            let steel = world.add_material(Material::plain([0.8, 0.8, 0.82]));
            let z = REFLECTOR_HEIGHT_M;
            // The stand, then the reflector around its phase centre.
            world.add_box(
                [x - 0.02, y - 0.02, 0.0],
                [x + 0.02, y + 0.02, z - 0.075],
                steel,
            );
            world.add_box(
                [x - 0.1, y - 0.1, z - 0.075],
                [x + 0.1, y + 0.1, z + 0.075],
                steel,
            );
            let setup = Setup {
                world,
                drone: DroneTrajectory::steady([0.0, 0.0, h], 0.0, 0.0),
                walker: None,
                extra_targets: vec![([x, y, z], REFLECTOR_RCS_M2)],
            };
            let dt_us = k as i64 * hold_us;
            let mut off = OffsetSink {
                inner: sink,
                dt_us,
                frame0: k * frames_per,
                radar0: k * radar_per,
            };
            let seed = opts.seed ^ 0xCA1 ^ ((k as u64) << 32);
            let s = acquisition::run(NAME, &setup, &cfg, &[], hold_s, seed, &mut off, &mut |_| {})?;
            for j in 0..radar_per {
                let t = (j as f64 * radar_us).round() as i64;
                if t >= hold_us {
                    break;
                }
                let uv = cfg
                    .mount
                    .project_body(&cfg.intrinsics, [x, y, -h])
                    .unwrap_or([f64::NAN; 2]);
                rows.push(ReflectorRow {
                    t_us: t + dt_us,
                    x_m: x,
                    y_m: y,
                    u_px: uv[0],
                    v_px: uv[1],
                    z_m: z,
                });
            }
            total.duration_s += s.duration_s;
            total.renders += s.renders;
            total.still_images += s.still_images;
            total.frames += s.frames;
            total.radar_frames += s.radar_frames;
            total.detections += s.detections;
            total.altimeter_rows += s.altimeter_rows;
            total.imu_samples += s.imu_samples;
            total.render_s += s.render_s;
            total.aps_s += s.aps_s;
            total.radar_s += s.radar_s;
            k += 1;
        }
    }
    Ok((total, rows))
}

/// Writes the calibration recording into `dir` (plus `dir/reflector.csv`).
pub fn simulate_calibration(
    opts: &SimOptions,
    dir: &Path,
    progress: &(dyn Fn(SimProgress) + Sync),
) -> Result<AcquisitionStats, SimError> {
    let hold_s = opts.calibration_hold_s;
    let n = (HEIGHTS_M.len() * SPOTS_M.len()) as f64;
    let mut meta = RecordingMeta::new(NAME, NAME, FlightMode::Hover, Difficulty::Easy);
    meta.background = "empty hall, corner reflector".into();
    meta.seed = opts.seed;
    meta.duration_s = hold_s * n;
    meta.intrinsics = opts.config.intrinsics;
    meta.mount = opts.config.mount;
    meta.radar = radar_summary(&opts.config);
    meta.radar.v_min_mps = 0.0;
    meta.extra.insert(
        "note".into(),
        toml::Value::String(
            "radar Doppler threshold disabled (v_min = 0) for this recording only: the corner reflector \
             is static under a hovering drone; reflector.csv holds its true positions"
                .into(),
        ),
    );
    let mut sink = WriterSink::create(dir, &meta)?;
    let (stats, rows) = run_calibration(opts, hold_s, &mut sink)?;
    // Into the folder before it is published: a complete recording always has its ground truth.
    let mut csv = String::from("t_us,x_m,y_m,u_px,v_px,z_m\n");
    for r in &rows {
        csv.push_str(&format!(
            "{},{:.4},{:.4},{:.3},{:.3},{:.4}\n",
            r.t_us, r.x_m, r.y_m, r.u_px, r.v_px, r.z_m
        ));
    }
    sink.add_file(REFLECTOR_FILE, csv.as_bytes())?;
    sink.finish()?;
    progress(SimProgress::Advanced {
        name: NAME.into(),
        t_s: meta.duration_s,
        duration_s: meta.duration_s,
    });
    Ok(stats)
}
