//! One simulated acquisition: the drone flies, the person walks, and every sensor samples the same
//! world on one clock. Images are rendered at a rate chosen from the current image motion (no edge
//! moves more than about [`SimConfig::max_step_px`] pixels between two renders), feeding the DVS at
//! every step and the APS exposure (trapezoidal integration over the sub-steps inside it); where the
//! person alone moves faster than the background needs, the renders in between cover only the
//! person's tiles ([`SimConfig::person_tiles_only`]). Radar frames, altimeter readings and IMU
//! samples are computed from the analytic poses at their own times.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use uavsafe_radar::{Detector, DetectorConfig, RadarParams, synthesize};
use uavsafe_sensors::camera::{Intrinsics, Mount};
use uavsafe_sensors::{Event, Trigger};

use crate::altimeter::{Altimeter, AltimeterConfig};
use crate::aps::{ApsConfig, ApsSensor};
use crate::condition::{Condition, SensorFaults};
use crate::drone::{DronePose, DroneTrajectory, FlightMode};
use crate::dvs::{DvsConfig, DvsSimulator};
use crate::error::SimError;
use crate::imu::{ImuConfig, ImuModel};
use crate::labels::{FrameLabel, MIN_VISIBLE_PIXELS, visible_box};
use crate::lens::LensEffects;
use crate::person::{Capsule, Subject, Walker};
use crate::radar_scene::{RadarSceneConfig, scatterers};
use crate::render::{Image, Renderer};
use crate::scene::{self, Background};
use crate::sink::RecordingSink;
use crate::table::Difficulty;
use crate::view::CameraView;
use crate::world::World;

/// Every sensor's parameters and the render-rate limits.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Camera intrinsics (APS and DVS share the DAVIS346 pixel array).
    pub intrinsics: Intrinsics,
    /// Camera and radar mounting.
    pub mount: Mount,
    /// APS model.
    pub aps: ApsConfig,
    /// DVS model.
    pub dvs: DvsConfig,
    /// IMU model.
    pub imu: ImuConfig,
    /// Altimeter model.
    pub altimeter: AltimeterConfig,
    /// Radar front end.
    pub radar: RadarParams,
    /// Radar detection chain (the paper's, v_min = 0.36 m/s).
    pub detector: DetectorConfig,
    /// Which scatterers the radar sees.
    pub radar_scene: RadarSceneConfig,
    /// Largest image motion between two renders, pixels.
    pub max_step_px: f64,
    /// Render at least this often, Hz.
    pub min_render_hz: f64,
    /// Render at most this often, Hz.
    pub max_render_hz: f64,
    /// Simulate DVS events (off: the APS frames are rendered alone, e.g. for calibration).
    pub dvs_enabled: bool,
    /// Between renders of the whole image (at each exposure's begin and end, and as often as the
    /// camera's own motion needs), render only the tiles the person covers when the person alone
    /// moves faster (off: every render is whole; the images differ by the background's motion over
    /// less than one of its steps, at most `max_step_px`).
    pub person_tiles_only: bool,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            intrinsics: Intrinsics::default(),
            mount: Mount::default(),
            aps: ApsConfig::default(),
            dvs: DvsConfig::default(),
            imu: ImuConfig::default(),
            altimeter: AltimeterConfig::default(),
            radar: RadarParams::awr1443_paper(),
            detector: DetectorConfig::paper(),
            radar_scene: RadarSceneConfig::default(),
            max_step_px: 1.0,
            min_render_hz: 60.0,
            max_render_hz: 1500.0,
            dvs_enabled: true,
            person_tiles_only: true,
        }
    }
}

impl SimConfig {
    /// The default sensors behind a camera of a quarter of the DAVIS346's pixels (173×130, the
    /// same field of view) rendered at up to 400 Hz: about 16× cheaper, for tests and quick looks.
    pub fn quarter_resolution() -> Self {
        SimConfig {
            intrinsics: Intrinsics {
                width: 173,
                height: 130,
                fx: 125.0,
                fy: 125.0,
                cx: 86.5,
                cy: 65.0,
            },
            max_render_hz: 400.0,
            ..SimConfig::default()
        }
    }
}

/// One acquisition of the table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AcquisitionSpec {
    /// Unique name, e.g. `f-aisles-1`.
    pub name: String,
    /// Set, e.g. `f-aisles`.
    pub set: String,
    /// Background.
    pub background: Background,
    /// Background difficulty.
    pub difficulty: Difficulty,
    /// Hover or fly.
    pub mode: FlightMode,
    /// Walking subject, 1–6.
    pub subject: u8,
    /// Seed of everything random in this acquisition.
    pub seed: u64,
}

/// The world, the drone and the person of one acquisition, before any sensor runs.
#[derive(Debug, Clone)]
pub struct Setup {
    /// Static scene.
    pub world: World,
    /// Drone trajectory.
    pub drone: DroneTrajectory,
    /// The walking person (`None`: nobody).
    pub walker: Option<Walker>,
    /// Extra static radar targets `(world position, RCS m²)` (e.g. a corner reflector).
    pub extra_targets: Vec<([f64; 3], f64)>,
}

/// RNG stream numbers: one independent stream per random process.
mod stream {
    pub const SCENE: u64 = 1;
    pub const DRONE: u64 = 2;
    pub const WALK: u64 = 3;
    pub const APS: u64 = 4;
    pub const DVS: u64 = 5;
    pub const RADAR: u64 = 6;
    pub const ALTIMETER: u64 = 7;
    pub const IMU: u64 = 8;
    pub const LENS: u64 = 9;
    pub const FAULTS: u64 = 10;
    pub const SUBJECT: u64 = 11;
    pub const LIGHT: u64 = 12;
}

/// The hall's lighting level of an acquisition is drawn from this range (× the nominal level):
/// a brighter or dimmer day, other lamps on; the `low-light` condition multiplies it further.
pub const LIGHT_LEVEL_RANGE: (f32, f32) = (0.6, 1.4);
/// Each ceiling lamp's power is × a factor drawn from this range (ageing, dirt, type).
pub const LAMP_POWER_RANGE: (f32, f32) = (0.85, 1.15);

/// The RNG of stream `s` of seed `seed`.
pub fn rng_for(seed: u64, s: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(s);
    r
}

impl Setup {
    /// The world, flight and walk of `spec` for `duration_s` seconds, a pure function of
    /// `spec.seed`: the scene's layout, the hall's lighting level ([`LIGHT_LEVEL_RANGE`]) and lamp
    /// powers ([`LAMP_POWER_RANGE`]), the flight ([`DroneTrajectory::random`]: altitude, speed,
    /// drift), the subject's clothes, height, build and pace ([`Subject::varied`]) and the walk,
    /// planned against the default camera so that it leaves the view and comes back
    /// ([`Walker::random`]).
    pub fn for_spec(spec: &AcquisitionSpec, duration_s: f64) -> Self {
        let mut world = scene::build(spec.background, spec.seed ^ stream::SCENE);
        let mut light = rng_for(spec.seed, stream::LIGHT);
        world.light_level = light.random_range(LIGHT_LEVEL_RANGE.0..LIGHT_LEVEL_RANGE.1);
        for l in &mut world.lights {
            l.power *= light.random_range(LAMP_POWER_RANGE.0..LAMP_POWER_RANGE.1);
        }
        let drone = DroneTrajectory::random(spec.mode, &mut rng_for(spec.seed, stream::DRONE));
        let subject = Subject::varied(spec.subject, &mut rng_for(spec.seed, stream::SUBJECT));
        // The plan assumes the default camera (the table's recordings use it; a smaller test image
        // with the same field of view sees the same).
        let view = CameraView::new(&drone, &world, Intrinsics::default(), Mount::default());
        let walker = Walker::random(
            subject,
            &world,
            &view,
            duration_s,
            &mut rng_for(spec.seed, stream::WALK),
        );
        Setup {
            world,
            drone,
            walker: Some(walker),
            extra_targets: Vec::new(),
        }
    }
}

/// Counts and per-stage compute times of one simulated acquisition.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct AcquisitionStats {
    /// Simulated duration, seconds.
    pub duration_s: f64,
    /// Images rendered (whole or in part).
    pub renders: usize,
    /// Of these, renders of the person's tiles alone (the person moving faster than the rest).
    pub partial_renders: usize,
    /// Images not rendered but taken over from the one before: nobody in the scene, and the
    /// drone, the light and the lens as they were.
    pub still_images: usize,
    /// DVS events (ON).
    pub events_on: usize,
    /// DVS events (all).
    pub events: usize,
    /// APS frames.
    pub frames: usize,
    /// Frames labelled "present".
    pub frames_present: usize,
    /// Radar frames.
    pub radar_frames: usize,
    /// Radar detections.
    pub detections: usize,
    /// Altimeter rows.
    pub altimeter_rows: usize,
    /// IMU samples.
    pub imu_samples: usize,
    /// Compute time of the renderer (incl. lens effects), seconds.
    pub render_s: f64,
    /// Compute time of the APS model, seconds.
    pub aps_s: f64,
    /// Compute time of the DVS model, seconds.
    pub dvs_s: f64,
    /// Compute time of radar synthesis + detection, seconds.
    pub radar_s: f64,
}

/// Image motion in pixels per second at `t_s`: the fastest of the camera's own motion (rotation,
/// translation over the nearest background depth) and the projected motion of the person's joints.
fn image_speed(
    r: &Renderer,
    setup: &Setup,
    pose: &DronePose,
    body: Option<&[Capsule]>,
    min_depth: f64,
) -> f64 {
    let f = r.intrinsics.fx.max(r.intrinsics.fy);
    let w = crate::geom::norm(pose.omega_body);
    let v = crate::geom::norm(pose.vel);
    let mut speed = f * (w + v / min_depth.max(0.3));
    if let (Some(body), Some(walker)) = (body, &setup.walker) {
        let h = 2e-3;
        let pose2 = setup.drone.pose(pose.t_s + h);
        let body2 = walker.body(pose.t_s + h);
        for (a, b) in body.iter().zip(body2.iter()) {
            for (p, q) in [(a.a, b.a), (a.b, b.b)] {
                if let (Some(u), Some(u2)) = (r.project(pose, p), r.project(&pose2, q))
                    && (r.intrinsics.contains(u) || r.intrinsics.contains(u2))
                {
                    let d = ((u2[0] - u[0]).powi(2) + (u2[1] - u[1]).powi(2)).sqrt() / h;
                    speed = speed.max(d);
                }
            }
        }
    }
    speed
}

fn light_factor(conditions: &[Condition], t_s: f64) -> f32 {
    conditions
        .iter()
        .filter_map(|c| match c {
            Condition::LowLight { factor, span } if span.contains(t_s) => Some(*factor as f32),
            _ => None,
        })
        .product()
}

/// Simulates `duration_s` seconds of `setup` with every sensor into `sink`. `seed` seeds the
/// sensors' noise; `progress(t_s)` is called after each RGB frame.
#[allow(clippy::too_many_arguments)]
pub fn run(
    name: &str,
    setup: &Setup,
    cfg: &SimConfig,
    conditions: &[Condition],
    duration_s: f64,
    seed: u64,
    sink: &mut dyn RecordingSink,
    progress: &mut dyn FnMut(f64),
) -> Result<AcquisitionStats, SimError> {
    if !(duration_s > 0.0 && duration_s.is_finite()) {
        return Err(SimError::option(
            "duration_s",
            duration_s,
            "a positive number of seconds",
        ));
    }
    if cfg.aps.fps.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
        || cfg.aps.exposure_us <= 0
        || (cfg.aps.exposure_us as f64) > 1e6 / cfg.aps.fps
    {
        return Err(SimError::option(
            "aps.exposure_us",
            cfg.aps.exposure_us,
            "0 < exposure <= frame period",
        ));
    }
    let radar_err = |source| SimError::Radar {
        name: name.to_string(),
        source,
    };
    let mut detector = Detector::new(&cfg.radar, &cfg.detector).map_err(radar_err)?;
    let renderer = Renderer::new(cfg.intrinsics, cfg.mount);
    let (w, h) = renderer.size();
    let mut world = setup.world.clone();
    let base_light = world.light_level;
    let lens = LensEffects::new(w, h, conditions, &mut rng_for(seed, stream::LENS));
    let mut aps = ApsSensor::new(w, h, cfg.aps, rng_for(seed, stream::APS));
    let mut dvs = DvsSimulator::new(w, h, cfg.dvs, rng_for(seed, stream::DVS));
    let mut imu = ImuModel::new(cfg.imu, cfg.mount, rng_for(seed, stream::IMU));
    let mut alt = Altimeter::new(cfg.altimeter, rng_for(seed, stream::ALTIMETER));
    let mut radar_rng = rng_for(seed, stream::RADAR);
    let faults = SensorFaults::new(conditions, w, h, &mut rng_for(seed, stream::FAULTS));
    // Events up to this time have been written.
    let mut emitted_us = i64::MIN;
    let mut stats = AcquisitionStats {
        duration_s,
        ..Default::default()
    };

    let end_us = (duration_s * 1e6).round() as i64;
    let frame_us = 1e6 / cfg.aps.fps;
    let n_frames = ((end_us as f64) / frame_us).ceil() as u32;
    let radar_us = 1e6 / cfg.radar.frame_rate_hz;
    let imu_period = imu.period_us().max(1);
    let (mut next_radar, mut next_imu) = (0u32, 0i64);

    let mut prev = Image::new(w, h);
    let mut cur = Image::new(w, h);
    let mut lum = Vec::with_capacity(w * h);
    let mut events: Vec<Event> = Vec::new();
    let mut imu_buf = Vec::new();
    let mut label_mask = Vec::new();

    // `tiles`: `None` renders the whole image; `Some` only the flagged tiles, after flagging the
    // person's (the rest keeps the previous image).
    let render_at = |t_us: i64,
                     img: &mut Image,
                     world: &mut World,
                     stats: &mut AcquisitionStats,
                     tiles: Option<&mut Vec<bool>>| {
        let t_s = t_us as f64 * 1e-6;
        let t0 = Instant::now();
        world.light_level = base_light * light_factor(conditions, t_s);
        let pose = setup.drone.pose(t_s);
        let body = setup.walker.as_ref().map(|wk| wk.body(t_s));
        let person = body.as_ref().map_or(&[][..], |b| &b[..]);
        match tiles {
            None => renderer.render(world, &pose, person, img),
            Some(flags) => {
                renderer.mark_person_tiles(&pose, person, flags);
                renderer.render_tiles(world, &pose, person, img, flags);
            }
        }
        if !lens.is_empty() {
            lens.apply(img, t_s);
        }
        stats.render_s += t0.elapsed().as_secs_f64();
        stats.renders += 1;
        (pose, body)
    };

    let mut t = 0i64;
    let (mut pose, mut body) = render_at(0, &mut cur, &mut world, &mut stats, None);
    // The last render of the whole image: its time, background depth and light, and the tiles
    // rendered since (the person's then and after).
    let (mut full_us, mut full_depth) = (0i64, cur.min_depth_m);
    let mut full_light = light_factor(conditions, 0.0);
    let mut fresh = vec![false; renderer.tile_count()];
    renderer.mark_person_tiles(&pose, body.as_ref().map_or(&[][..], |b| &b[..]), &mut fresh);
    if cfg.dvs_enabled {
        cur.luminance_into(&mut lum);
        dvs.step(0, &lum, &mut events);
    }
    for k in 0..n_frames {
        let begin = frame_begin_us(k, frame_us);
        let end = begin + cfg.aps.exposure_us;
        let next_begin = frame_begin_us(k + 1, frame_us);
        let label = frame_label(&renderer, &world, setup, cfg, k, &mut label_mask);
        // Advance through the required instants of this frame: begin and end of the exposure (the
        // APS integrates between them; the frame is finished at its end), then the gap, which
        // is empty when the recording ends inside the exposure.
        let gap_end = next_begin.min(end_us).max(end);
        for (target, finish) in [(begin, false), (end, true), (gap_end, false)] {
            while t < target {
                let step_us = |speed: f64| {
                    let step = cfg.max_step_px / speed.max(1e-9);
                    (step * 1e6).clamp(1e6 / cfg.max_render_hz, 1e6 / cfg.min_render_hz) as i64
                };
                // The step the fastest image motion allows, and the one the camera's own motion
                // (the background's) allows.
                let (dt, dt_camera) = if cfg.dvs_enabled {
                    let b = body.as_ref().map(|b| &b[..]);
                    (
                        step_us(image_speed(&renderer, setup, &pose, b, full_depth)),
                        step_us(image_speed(&renderer, setup, &pose, None, full_depth)),
                    )
                } else {
                    (target - t, target - t)
                };
                let t_next = (t + dt.max(1)).min(target);
                std::mem::swap(&mut prev, &mut cur);
                // The whole image at the exposure's begin and end and as often as the background
                // moves a pixel; in between (the person moving faster) only the person's tiles, on
                // the latest image. Lens effects and light changes need the whole image.
                let light = light_factor(conditions, t_next as f64 * 1e-6);
                let whole = !cfg.person_tiles_only
                    || t_next == target
                    || t_next - full_us >= dt_camera
                    || !lens.is_empty()
                    || light != full_light;
                // A still view (no person, the drone where it was, the light and the lens as they
                // were) is the image before, exactly.
                let still = (setup.walker.is_none() && lens.is_empty() && light == full_light)
                    .then(|| setup.drone.pose(t_next as f64 * 1e-6))
                    .filter(|next| (next.pos, next.rot) == (pose.pos, pose.rot));
                if let Some(next) = still {
                    cur.clone_from(&prev);
                    pose = next;
                    full_us = t_next;
                    stats.still_images += 1;
                } else if whole {
                    (pose, body) = render_at(t_next, &mut cur, &mut world, &mut stats, None);
                    (full_us, full_depth, full_light) = (t_next, cur.min_depth_m, light);
                    fresh.fill(false);
                    renderer.mark_person_tiles(
                        &pose,
                        body.as_ref().map_or(&[][..], |b| &b[..]),
                        &mut fresh,
                    );
                } else {
                    cur.rgb.copy_from_slice(&prev.rgb);
                    cur.mask.copy_from_slice(&prev.mask);
                    (pose, body) =
                        render_at(t_next, &mut cur, &mut world, &mut stats, Some(&mut fresh));
                    cur.min_depth_m = full_depth;
                    stats.partial_renders += 1;
                }
                if cfg.dvs_enabled {
                    let t0 = Instant::now();
                    cur.luminance_into(&mut lum);
                    dvs.step(t_next, &lum, &mut events);
                    stats.dvs_s += t0.elapsed().as_secs_f64();
                }
                if t >= begin && t_next <= end {
                    let t0 = Instant::now();
                    let half = (t_next - t) as f64 * 0.5e-6;
                    aps.add(&prev, half);
                    aps.add(&cur, half);
                    stats.aps_s += t0.elapsed().as_secs_f64();
                }
                t = t_next;
            }
            if finish {
                let t0 = Instant::now();
                let frame = aps.finish(begin, end, conditions);
                stats.aps_s += t0.elapsed().as_secs_f64();
                // Everything up to the end of this exposure goes out in time order per stream.
                let cut = events.partition_point(|e| e.t_us <= end);
                let mut out: Vec<Event> = events.drain(..cut).collect();
                faults.apply_dvs(&mut out, emitted_us.max(-1), end);
                emitted_us = end;
                sink.events(&out)?;
                stats.events += out.len();
                stats.events_on += out.iter().filter(|e| e.on).count();
                sink.frame(&frame)?;
                stats.frames += 1;
                stats.frames_present += label.present as usize;
                sink.label(&label)?;
            }
        }
        let horizon = next_begin.min(end_us);
        imu_buf.clear();
        while next_imu < horizon {
            let p = setup.drone.pose(next_imu as f64 * 1e-6);
            imu_buf.push(imu.sample(next_imu, &p));
            next_imu += imu_period;
        }
        sink.imu(&imu_buf)?;
        stats.imu_samples += imu_buf.len();
        while ((next_radar as f64 * radar_us).round() as i64) < horizon {
            let tr = (next_radar as f64 * radar_us).round() as i64;
            let t0 = Instant::now();
            let ts = tr as f64 * 1e-6;
            if faults.radar_off(ts) {
                next_radar += 1;
                continue;
            }
            let p = setup.drone.pose(ts);
            let person = setup
                .walker
                .as_ref()
                .map(|wk| (wk.body(ts), wk.part_velocities(ts)));
            let scat = scatterers(
                &setup.world,
                &cfg.mount,
                &p,
                person.as_ref().map(|(b, v)| (b, v)),
                &setup.extra_targets,
                &cfg.radar_scene,
            );
            let cube = synthesize(&cfg.radar, &scat, &mut radar_rng);
            let dets = detector.detect(&cube, tr, next_radar).map_err(radar_err)?;
            stats.radar_s += t0.elapsed().as_secs_f64();
            // TRIG source 2: external input rising edge (the radar's frame-start pulse).
            sink.triggers(&[Trigger {
                t_us: tr,
                source: 2,
            }])?;
            sink.detections(&dets)?;
            stats.radar_frames += 1;
            stats.detections += dets.len();
            next_radar += 1;
        }
        while alt.next_time_us() < horizon {
            let ta = alt.next_time_us();
            let p = setup.drone.pose(ta as f64 * 1e-6);
            let reading = alt.read(&setup.world, &p);
            if let Some(v) = faults.altimeter(ta as f64 * 1e-6, reading) {
                sink.altitude(ta, v)?;
                stats.altimeter_rows += 1;
            }
        }
        progress(horizon as f64 * 1e-6);
    }
    if let Some(last) = events.last().map(|e| e.t_us) {
        faults.apply_dvs(&mut events, emitted_us.max(-1), last);
        sink.events(&events)?;
        stats.events += events.len();
        stats.events_on += events.iter().filter(|e| e.on).count();
    }
    Ok(stats)
}

/// The label of every RGB frame of `duration_s` seconds of `setup`, exactly as [`run`] writes them
/// (the visible person at mid-exposure, 50 visible pixels or more = present), without simulating any
/// sensor: the labels come from the geometry alone ([`Renderer::person_mask`]), at a small fraction
/// of the cost of a simulation.
pub fn frame_labels(
    setup: &Setup,
    cfg: &SimConfig,
    duration_s: f64,
) -> Result<Vec<FrameLabel>, SimError> {
    if !(duration_s > 0.0 && duration_s.is_finite()) {
        return Err(SimError::option(
            "duration_s",
            duration_s,
            "a positive number of seconds",
        ));
    }
    if cfg.aps.fps.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Err(SimError::option("aps.fps", cfg.aps.fps, "a positive rate"));
    }
    let renderer = Renderer::new(cfg.intrinsics, cfg.mount);
    // The frame count of `run`.
    let end_us = (duration_s * 1e6).round() as i64;
    let n_frames = ((end_us as f64) / (1e6 / cfg.aps.fps)).ceil() as u32;
    let mut mask = Vec::new();
    Ok((0..n_frames)
        .map(|k| frame_label(&renderer, &setup.world, setup, cfg, k, &mut mask))
        .collect())
}

/// When frame `k` begins, µs, at `frame_us` per frame.
fn frame_begin_us(k: u32, frame_us: f64) -> i64 {
    (k as f64 * frame_us).round() as i64
}

/// The label of frame `k`: the person visible at mid-exposure (50 visible pixels or more =
/// present), from the geometry alone ([`Renderer::person_mask`] into `mask`), not a render.
fn frame_label(
    renderer: &Renderer,
    world: &World,
    setup: &Setup,
    cfg: &SimConfig,
    k: u32,
    mask: &mut Vec<u8>,
) -> FrameLabel {
    let begin = frame_begin_us(k, 1e6 / cfg.aps.fps);
    let t_s = (begin + cfg.aps.exposure_us / 2) as f64 * 1e-6;
    let body = setup.walker.as_ref().map(|wk| wk.body(t_s));
    let person = body.as_ref().map_or(&[][..], |b| &b[..]);
    renderer.person_mask(world, &setup.drone.pose(t_s), person, mask);
    let (w, h) = renderer.size();
    let vb = visible_box(mask, w, h, MIN_VISIBLE_PIXELS);
    FrameLabel {
        t_us: begin,
        frame: k,
        present: vb.present,
        bbox: vb.bbox,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sink::MemorySink;

    #[test]
    fn frame_labels_are_the_labels_a_simulation_writes() {
        let cfg = SimConfig::quarter_resolution();
        // An acquisition whose first 1.5 s hold both classes (by the geometry labels).
        let (spec, setup, labels) = crate::table::acquisitions(3)
            .into_iter()
            .filter(|a| a.mode == FlightMode::Hover)
            .find_map(|a| {
                let setup = Setup::for_spec(&a, 4.0);
                let l = frame_labels(&setup, &cfg, 1.5).unwrap();
                let n = l.iter().filter(|l| l.present).count();
                (n > 0 && n < l.len()).then_some((a, setup, l))
            })
            .expect("a hover acquisition entering or leaving the view early");
        let mut sink = MemorySink::default();
        run(
            &spec.name,
            &setup,
            &cfg,
            &[],
            1.5,
            spec.seed,
            &mut sink,
            &mut |_| {},
        )
        .unwrap();
        assert_eq!(sink.labels, labels);
        assert!(frame_labels(&setup, &cfg, 0.0).is_err());
    }

    /// A hovering drone facing a wall and a person standing 4 m ahead: nothing moves.
    /// `duration_s` of a hovering drone facing a wall and a standing person, nothing moving, at a
    /// quarter of the resolution: its statistics and what it wrote.
    fn run_still_view(duration_s: f64) -> (AcquisitionStats, MemorySink) {
        let setup = Setup {
            world: scene::build(Background::Wall, 4),
            drone: DroneTrajectory::steady([0.0, 0.0, 1.5], 0.0, 0.0),
            walker: Some(Walker::standing(Subject::get(1), 0.5, 4.0, 0.0)),
            extra_targets: Vec::new(),
        };
        let cfg = SimConfig::quarter_resolution();
        let mut sink = MemorySink::default();
        let st = run(
            "x",
            &setup,
            &cfg,
            &[],
            duration_s,
            3,
            &mut sink,
            &mut |_| {},
        )
        .unwrap();
        (st, sink)
    }

    #[test]
    fn a_recording_that_ends_inside_an_exposure_writes_its_last_frame_once() {
        // 0.97 s at 30 FPS: the 30th frame's 10 ms exposure (966.7–976.7 ms) runs past the end.
        let (st, sink) = run_still_view(0.97);
        assert_eq!(st.frames, 30, "{st:?}");
        assert_eq!(sink.frames.len(), 30);
        assert_eq!(sink.labels.len(), 30);
        let t: Vec<i64> = sink.frames.iter().map(|f| f.t_us).collect();
        assert!(t.windows(2).all(|p| p[0] < p[1]), "{t:?}");
    }

    #[test]
    fn a_still_view_is_rendered_at_the_exposure_edges_and_the_floor() {
        // Nothing moves, so no motion asks for renders: the whole image at each exposure's begin
        // and end (the APS integrates between them) and in the 23.3 ms gap at the 60 Hz floor,
        // three a frame at 30 FPS, plus the first image. The label at mid-exposure is geometry.
        let (st, sink) = run_still_view(1.0);
        assert_eq!(st.frames, 30);
        assert_eq!(st.renders, 1 + 3 * 30, "{st:?}");
        assert!(sink.labels.iter().all(|l| l.present));
    }

    #[test]
    fn a_still_view_without_anyone_is_rendered_once() {
        // A drone hovering still over an empty hall: the first image is rendered and every later
        // one taken over, so the frames differ by their noise alone and the DVS sees no edge.
        let setup = Setup {
            world: scene::build(Background::Wall, 4),
            drone: DroneTrajectory::steady([0.0, 0.0, 1.5], 0.0, 0.0),
            walker: None,
            extra_targets: Vec::new(),
        };
        let cfg = SimConfig {
            dvs: DvsConfig {
                shot_noise_hz: 0.0,
                leak_hz: 0.0,
                ..DvsConfig::default()
            },
            ..SimConfig::quarter_resolution()
        };
        let mut sink = MemorySink::new();
        let st = run("x", &setup, &cfg, &[], 0.5, 3, &mut sink, &mut |_| {}).unwrap();
        assert_eq!((st.renders, st.frames), (1, 15), "{st:?}");
        assert!(st.still_images >= 2 * 15, "{st:?}");
        assert_eq!(sink.event_count, 0);
        let mean = |f: &uavsafe_sensors::Frame| {
            f.pixels.iter().map(|&p| p as f64).sum::<f64>() / f.pixels.len() as f64
        };
        let (first, last) = (mean(&sink.frames[0]), mean(&sink.frames[14]));
        assert!(first > 20.0 && (first - last).abs() < 0.5, "{first} {last}");
    }

    #[test]
    fn rendering_the_persons_tiles_alone_keeps_the_recording() {
        // A person crossing 2.5 m in front of a hovering (drifting, swaying) drone: the legs move
        // some 400 px/s across the image, the background some ten. With the person's tiles rendered alone in
        // between, the frames, labels and events stay those of whole renders, up to the
        // background's motion over less than one of its own steps.
        let world = scene::build(Background::Wall, 4);
        let setup = Setup {
            world,
            drone: DroneTrajectory::random(FlightMode::Hover, &mut rng_for(5, 0)),
            walker: Some(Walker::straight(Subject::get(2), -1.2, 2.5, 1.3, 0.0, 2.0)),
            extra_targets: Vec::new(),
        };
        let sim = |person_tiles_only| {
            let cfg = SimConfig {
                person_tiles_only,
                ..SimConfig::default()
            };
            let mut sink = MemorySink::new();
            let st = run("x", &setup, &cfg, &[], 0.4, 7, &mut sink, &mut |_| {}).unwrap();
            (st, sink)
        };
        let (sa, a) = sim(true);
        let (sb, b) = sim(false);
        // The same schedule of renders, a third or more of them partial.
        assert_eq!(sa.renders, sb.renders);
        assert!(
            sb.partial_renders == 0 && sa.partial_renders * 3 >= sa.renders,
            "{sa:?}"
        );
        assert_eq!(a.labels, b.labels);
        assert!(a.labels.iter().all(|l| l.present));
        // Frames: the static background looks the same, within noise.
        for (x, y) in a.frames.iter().zip(&b.frames) {
            let d: f64 = x
                .pixels
                .iter()
                .zip(&y.pixels)
                .map(|(&p, &q)| (p as f64 - q as f64).abs())
                .sum::<f64>()
                / x.pixels.len() as f64;
            assert!(d < 0.5, "mean |ΔDN| {d}");
        }
        // Events on the person (inside its box of the frame) the same within 2 %; over the
        // whole image within 10 %: the background is sampled as often as its own motion needs,
        // as it is when nobody is in view, instead of as often as the person's legs.
        let on_person = |ev: &[Event], labels: &[FrameLabel]| {
            ev.iter()
                .filter(|e| {
                    let k = ((e.t_us as f64 / 1e6 * 30.0) as usize).min(labels.len() - 1);
                    let b = labels[k].bbox;
                    let (u, v) = (e.x as f32 / 346.0, e.y as f32 / 260.0);
                    u >= b[0] && u <= b[2] && v >= b[1] && v <= b[3]
                })
                .count() as f64
        };
        let (pa, pb) = (
            on_person(&a.events, &a.labels),
            on_person(&b.events, &b.labels),
        );
        assert!(
            pb > 1000.0 && (pa - pb).abs() <= 0.02 * pb,
            "{pa} vs {pb} on the person"
        );
        let (ea, eb) = (sa.events as f64, sb.events as f64);
        assert!((ea - eb).abs() <= 0.1 * eb, "{ea} vs {eb} events");
    }
}
