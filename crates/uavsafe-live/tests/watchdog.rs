//! The live watchdog on constructed sensor streams whose timing is set here (a 32×24 camera,
//! APS at 30 Hz, DVS background at 2 events/ms, radar pulse + detection at 30 Hz, altimeter at
//! 20 Hz, a wall-clock tick every APS period). The oracle is that timing: when a stream is made
//! to stop, jump back, run ahead or never start at a known time, the flag must be out by that
//! time + 3 APS periods, and one output must still come every period.

use std::path::Path;

use uavsafe_data::meta::{Difficulty, FlightMode, RecordingMeta};
use uavsafe_data::tables::AltitudeSample;
use uavsafe_data::writer::RecordingWriter;
use uavsafe_data::{Recording, SensorItem, TensorSpec};
use uavsafe_live::health::{FaultKind, HealthConfig, Modality};
use uavsafe_live::replay::{LiveFrame, LiveItem, Replay};
use uavsafe_live::{DetectOptions, LiveError, Prediction, detect};
use uavsafe_sensors::{Detection, Event, Frame, PixelFormat, Trigger};

const W: u32 = 32;
const H: u32 = 24;
/// The APS period, µs (30 Hz).
const P: f64 = 1e6 / 30.0;

/// Frame `k`'s time on the 30 Hz grid.
fn frame_t(k: i64) -> i64 {
    (k as f64 * P).round() as i64
}

/// What each stream does; times in µs.
#[derive(Clone, Copy)]
struct Rig {
    end_us: i64,
    /// Last time each stream sends (inclusive); `i64::MIN`: never.
    aps_until: i64,
    dvs_until: i64,
    radar_until: i64,
    alt_until: i64,
    /// Wall-clock ticks (else the clock is the items').
    ticks: bool,
}

impl Rig {
    fn clean(end_us: i64) -> Self {
        Rig {
            end_us,
            aps_until: i64::MAX,
            dvs_until: i64::MAX,
            radar_until: i64::MAX,
            alt_until: i64::MAX,
            ticks: true,
        }
    }

    /// The items in arrival order (time order; at equal times tick, pulse, then the rest).
    fn items(&self) -> Vec<LiveItem> {
        let mut v: Vec<(i64, u8, LiveItem)> = Vec::new();
        let end = self.end_us;
        let mut k = 0i64;
        while frame_t(k) <= end {
            let t = frame_t(k);
            if self.ticks {
                v.push((t, 0, LiveItem::Tick(t)));
            }
            if t <= self.aps_until {
                v.push((t, 5, LiveItem::Sensor(SensorItem::Frame(frame(t, k)))));
            }
            // The radar frame starts 1 ms after the camera's frame.
            let tr = t + 1_000;
            if tr <= self.radar_until && tr <= end {
                v.push((tr, 1, LiveItem::RadarSync(tr)));
                v.push((tr, 2, LiveItem::Sensor(SensorItem::Detection(det(tr, k)))));
            }
            k += 1;
        }
        let mut t = 0;
        while t <= end.min(self.alt_until) {
            v.push((
                t,
                3,
                LiveItem::Sensor(SensorItem::Altitude(AltitudeSample {
                    t_us: t,
                    height_m: 1.5,
                })),
            ));
            t += 50_000;
        }
        // Background activity: one event every 500 µs, spread over the array, in 1 ms runs.
        let mut t = 250;
        while t <= end.min(self.dvs_until) {
            let run: Vec<Event> = (0..2).map(|i| ev(t + i * 500)).collect();
            v.push((t, 4, LiveItem::Sensor(SensorItem::Events(run))));
            t += 1_000;
        }
        v.sort_by_key(|(t, o, _)| (*t, *o));
        v.into_iter().map(|(_, _, i)| i).collect()
    }
}

/// A lit frame whose pixels differ between frames (shot noise: never frozen).
fn frame(t_us: i64, k: i64) -> Frame {
    Frame {
        t_us,
        exposure_begin_us: t_us,
        exposure_end_us: t_us + 10_000,
        width: W as u16,
        height: H as u16,
        format: PixelFormat::Bgr,
        pixels: (0..(W * H * 3) as i64)
            .map(|i| (40 + (i * 7 + k * 13) % 150) as u8)
            .collect(),
    }
}

fn ev(t_us: i64) -> Event {
    let i = (t_us / 500) as u32 * 37;
    Event {
        t_us,
        x: (i % W) as u16,
        y: ((i / W) % H) as u16,
        on: i.is_multiple_of(2),
    }
}

fn det(t_us: i64, k: i64) -> Detection {
    Detection {
        t_us,
        frame: k as u32,
        range_m: 4.0,
        azimuth_rad: 0.1,
        doppler_mps: 0.8,
        snr_db: 20.0,
    }
}

/// An empty recording folder with the test camera (the replay takes the camera, the radar rate
/// and the duration from it); with `rig`, the rig's streams written into it.
fn recording(dir: &Path, rig: Option<&Rig>) -> Recording {
    let mut meta = RecordingMeta::new("rig", "test", FlightMode::Hover, Difficulty::Easy);
    meta.intrinsics.width = W;
    meta.intrinsics.height = H;
    meta.intrinsics.cx = W as f64 / 2.0;
    meta.intrinsics.cy = H as f64 / 2.0;
    meta.duration_s = rig.map_or(1.0, |r| r.end_us as f64 * 1e-6);
    let mut w = RecordingWriter::create(dir, &meta).unwrap();
    for item in rig.map(Rig::items).unwrap_or_default() {
        match item {
            LiveItem::Tick(_) => {}
            LiveItem::RadarSync(t) => w.write_triggers(&[Trigger { t_us: t, source: 2 }]).unwrap(),
            LiveItem::Sensor(SensorItem::Frame(f)) => w.write_frame(&f).unwrap(),
            LiveItem::Sensor(SensorItem::Events(e)) => w.write_events(&e).unwrap(),
            LiveItem::Sensor(SensorItem::Detection(d)) => w.write_detections(&[d]).unwrap(),
            LiveItem::Sensor(SensorItem::Altitude(a)) => {
                w.write_altitude(a.t_us, a.height_m).unwrap()
            }
            LiveItem::Sensor(_) => {}
        }
    }
    w.finish().unwrap();
    Recording::open(dir).unwrap()
}

fn replay(rec: &Recording, items: Vec<LiveItem>, cfg: HealthConfig) -> Vec<LiveFrame> {
    Replay::new(
        items.into_iter().map(Ok::<_, LiveError>),
        rec,
        TensorSpec { downscale: 1 },
        None,
        cfg,
    )
    .unwrap()
    .collect::<Result<Vec<_>, _>>()
    .unwrap()
}

fn has(f: &LiveFrame, m: Modality, k: FaultKind) -> bool {
    f.health
        .faults
        .iter()
        .any(|x| x.modality == m && x.kind == k)
}

/// The first output at or after `from_us` carrying the flag, which must be out by
/// `from_us + 3 periods`.
fn flagged_by(frames: &[LiveFrame], from_us: i64, m: Modality, k: FaultKind) -> &LiveFrame {
    let by = from_us + (3.0 * P).round() as i64;
    frames
        .iter()
        .filter(|f| f.frame.t_us >= from_us)
        .find(|f| has(f, m, k))
        .filter(|f| f.frame.t_us <= by)
        .unwrap_or_else(|| {
            let seen: Vec<_> = frames
                .iter()
                .filter(|f| f.frame.t_us >= from_us && f.frame.t_us <= by)
                .map(|f| (f.frame.t_us, f.missing, f.health.faults.clone()))
                .collect();
            panic!("{m:?}/{k:?} not flagged in [{from_us}, {by}] µs: {seen:#?}")
        })
}

/// No two consecutive outputs further apart than 1.5 periods, none missing before `from_us`.
fn one_output_per_period(frames: &[LiveFrame]) {
    for w in frames.windows(2) {
        let gap = w[1].frame.t_us - w[0].frame.t_us;
        assert!(
            gap as f64 <= 1.5 * P + 1.0,
            "{gap} µs between outputs at {} and {}",
            w[0].frame.t_us,
            w[1].frame.t_us
        );
    }
}

#[test]
fn the_clean_rig_gives_one_output_per_frame_and_no_flag() {
    let tmp = tempfile::tempdir().unwrap();
    let rec = recording(&tmp.path().join("r"), None);
    let rig = Rig::clean(2_000_000);
    let frames = replay(&rec, rig.items(), HealthConfig::default());
    // Frames k/30 s for k = 0..=60.
    assert_eq!(frames.len(), 61);
    for f in &frames {
        assert!(!f.missing && f.health.faults.is_empty(), "{:?}", f.health);
    }
}

#[test]
fn a_stopped_aps_stream_still_gives_an_output_per_period_with_rgb_flagged() {
    let tmp = tempfile::tempdir().unwrap();
    // APS stops at t = 1 s (last frame at 1 s); everything else runs to 2 s. Replayed from the
    // recording's files, whose replay ticks the clock itself.
    let rig = Rig {
        aps_until: 1_000_000,
        ..Rig::clean(2_000_000)
    };
    let rec = recording(&tmp.path().join("r"), Some(&rig));
    let frames = Replay::open(
        &rec,
        TensorSpec { downscale: 1 },
        None,
        HealthConfig::default(),
    )
    .unwrap()
    .collect::<Result<Vec<_>, _>>()
    .unwrap();
    let first = flagged_by(&frames, 1_000_000, Modality::Rgb, FaultKind::MissingFrames);
    assert!(first.missing);
    // Due 1.5 periods after the last frame.
    assert_eq!(first.frame.t_us, 1_050_000);
    one_output_per_period(&frames);
    let after: Vec<&LiveFrame> = frames.iter().filter(|f| f.frame.t_us > 1_000_000).collect();
    // Deadlines 1.05 s + k/30 s up to 2 s: k = 0..=28.
    assert_eq!(after.len(), 29);
    for f in &after {
        assert!(f.missing && f.health.zeroing.rgb, "{}", f.frame.t_us);
        assert!(
            f.health.degraded() == [Modality::Rgb],
            "at {}: {:?}",
            f.frame.t_us,
            f.health.faults
        );
        // The DVS channels still carry the last 10 ms of events (20 at 2 per ms).
        let plane = (W * H) as usize;
        let dvs = f.tensor[3 * plane..5 * plane].iter().filter(|v| **v > 0.0);
        assert!(dvs.count() >= 15, "at {}", f.frame.t_us);
    }
    // The event buffer did not grow while the APS was silent: at 2 events per ms, a window of
    // 10 ms plus one period holds at most ~90.
    let mut replay = Replay::open(
        &rec,
        TensorSpec { downscale: 1 },
        None,
        HealthConfig::default(),
    )
    .unwrap();
    let mut most = 0;
    while let Some(_f) = replay.next_frame().unwrap() {
        most = most.max(replay.tensorizer().buffered_events());
    }
    // And at the end, after the last 16.7 ms of items went in without an output.
    most = most.max(replay.tensorizer().buffered_events());
    assert!(most <= 90, "{most} events buffered");
}

#[test]
fn every_stream_stopping_at_once_is_seen_from_the_wall_clock() {
    let tmp = tempfile::tempdir().unwrap();
    let rec = recording(&tmp.path().join("r"), None);
    let t0 = 1_000_000;
    let rig = Rig {
        aps_until: t0,
        dvs_until: t0,
        radar_until: t0,
        alt_until: t0,
        ..Rig::clean(2_000_000)
    };
    let frames = replay(&rec, rig.items(), HealthConfig::default());
    one_output_per_period(&frames);
    flagged_by(&frames, t0, Modality::Rgb, FaultKind::MissingFrames);
    flagged_by(&frames, t0, Modality::Dvs, FaultKind::Silence);
    flagged_by(&frames, t0, Modality::Radar, FaultKind::MissingFrames);
    flagged_by(&frames, t0, Modality::Altimeter, FaultKind::Dropout);
    let last = frames.last().unwrap();
    assert!(last.frame.t_us > 1_950_000 && last.missing);
    let z = &last.health.zeroing;
    assert!(z.rgb && z.dvs && z.radar);
}

#[test]
fn a_clock_that_jumps_back_is_flagged_and_its_items_dropped() {
    let tmp = tempfile::tempdir().unwrap();
    let rec = recording(&tmp.path().join("r"), None);
    let rig = Rig::clean(2_000_000);
    // From t = 1 s on the altimeter's stamps are 0.5 s behind (its clock was reset), and one APS
    // frame at 1.2 s is stamped 0.3 s early.
    let jump = 1_000_000;
    let items: Vec<LiveItem> = rig
        .items()
        .into_iter()
        .map(|i| match i {
            LiveItem::Sensor(SensorItem::Altitude(a)) if a.t_us > jump => {
                LiveItem::Sensor(SensorItem::Altitude(AltitudeSample {
                    t_us: a.t_us - 500_000,
                    ..a
                }))
            }
            LiveItem::Sensor(SensorItem::Frame(mut f)) if f.t_us == 1_200_000 => {
                f.t_us -= 300_000;
                LiveItem::Sensor(SensorItem::Frame(f))
            }
            i => i,
        })
        .collect();
    let frames = replay(&rec, items, HealthConfig::default());
    let f = flagged_by(&frames, jump, Modality::Altimeter, FaultKind::Backwards);
    assert!(f.health.zeroing.radar);
    // Its later readings are all older than the last good one: silence, not fresh data.
    flagged_by(&frames, jump, Modality::Altimeter, FaultKind::Dropout);
    // The frame stamped 0.9 s is dropped; the deadline after 1.1667 s passes without a frame.
    let f = flagged_by(&frames, 1_200_000, Modality::Rgb, FaultKind::Backwards);
    assert!(f.missing && f.health.zeroing.rgb);
    assert_eq!(frames.iter().filter(|f| f.frame.t_us == 900_000).count(), 1);
    one_output_per_period(&frames);
}

#[test]
fn a_sensor_running_ahead_cannot_hide_its_silence() {
    let tmp = tempfile::tempdir().unwrap();
    let rec = recording(&tmp.path().join("r"), None);
    // The altimeter's last reading, at 1 s, is stamped 10 s, then it stops. Before the
    // watchdog, its gap `t − 10 s` stayed negative: never a dropout.
    let rig = Rig {
        alt_until: 1_000_000,
        ..Rig::clean(2_000_000)
    };
    let items: Vec<LiveItem> = rig
        .items()
        .into_iter()
        .map(|i| match i {
            LiveItem::Sensor(SensorItem::Altitude(a)) if a.t_us == 1_000_000 => {
                LiveItem::Sensor(SensorItem::Altitude(AltitudeSample {
                    t_us: 10_000_000,
                    ..a
                }))
            }
            i => i,
        })
        .collect();
    let frames = replay(&rec, items, HealthConfig::default());
    flagged_by(&frames, 1_000_000, Modality::Altimeter, FaultKind::Ahead);
    // The last accepted reading is at 0.95 s.
    flagged_by(&frames, 950_000, Modality::Altimeter, FaultKind::Dropout);

    // The radar's UART clock runs 2 s ahead from 1 s on: every detection is dropped, the
    // frame-start pulses (DAVIS clock) still arrive.
    let items: Vec<LiveItem> = Rig::clean(2_000_000)
        .items()
        .into_iter()
        .map(|i| match i {
            LiveItem::Sensor(SensorItem::Detection(mut d)) if d.t_us > 1_000_000 => {
                d.t_us += 2_000_000;
                LiveItem::Sensor(SensorItem::Detection(d))
            }
            i => i,
        })
        .collect();
    let frames = replay(&rec, items, HealthConfig::default());
    let f = flagged_by(&frames, 1_000_000, Modality::Radar, FaultKind::Ahead);
    assert!(f.health.zeroing.radar);
    // Flagged at every output while it lasts.
    let late: Vec<_> = frames.iter().filter(|f| f.frame.t_us > 1_100_000).collect();
    assert!(
        late.iter()
            .all(|f| has(f, Modality::Radar, FaultKind::Ahead))
    );
}

#[test]
fn a_sensor_dead_from_power_on_is_flagged_after_the_grace() {
    let tmp = tempfile::tempdir().unwrap();
    let rec = recording(&tmp.path().join("r"), None);
    let never = i64::MIN;
    let cases = [
        (
            Rig {
                aps_until: never,
                ..Rig::clean(500_000)
            },
            Modality::Rgb,
        ),
        (
            Rig {
                dvs_until: never,
                ..Rig::clean(500_000)
            },
            Modality::Dvs,
        ),
        (
            Rig {
                radar_until: never,
                ..Rig::clean(500_000)
            },
            Modality::Radar,
        ),
        (
            Rig {
                alt_until: never,
                ..Rig::clean(500_000)
            },
            Modality::Altimeter,
        ),
    ];
    for (rig, m) in cases {
        let frames = replay(&rec, rig.items(), HealthConfig::default());
        // Start-up is the first tick, t = 0.
        let f = flagged_by(&frames, 0, m, FaultKind::Dead);
        assert!(f.health.degraded() == [m], "{m:?}: {:?}", f.health.faults);
        one_output_per_period(&frames);
        assert!(
            frames
                .iter()
                .skip_while(|f| !has(f, m, FaultKind::Dead))
                .all(|f| has(f, m, FaultKind::Dead))
        );
    }
    // Without the sync wire a radar that never sends a detection is an empty scene as well:
    // no flag.
    let rig = Rig {
        radar_until: never,
        ..Rig::clean(500_000)
    };
    let cfg = HealthConfig {
        radar_sync_expected: false,
        ..HealthConfig::default()
    };
    let frames = replay(&rec, rig.items(), cfg);
    assert!(frames.iter().all(|f| f.health.faults.is_empty()));
    // A grace of 200 ms moves the radar flag to after 250 ms.
    let cfg = HealthConfig {
        startup_grace_us: 200_000,
        ..HealthConfig::default()
    };
    let frames = replay(&rec, rig.items(), cfg);
    let first = frames
        .iter()
        .find(|f| has(f, Modality::Radar, FaultKind::Dead))
        .unwrap();
    assert!(first.frame.t_us > 250_000 && first.frame.t_us <= 250_000 + (3.0 * P) as i64);
}

#[test]
fn the_event_buffer_is_capped_dropping_the_oldest() {
    let tmp = tempfile::tempdir().unwrap();
    let rec = recording(&tmp.path().join("r"), None);
    // 10 000 events inside 5 ms, then a frame: with a cap of 1 000 the newest 1 000 stay.
    let burst: Vec<Event> = (0..10_000).map(|i| ev(1_000 + i / 2)).collect();
    let items = vec![
        LiveItem::Tick(0),
        LiveItem::Sensor(SensorItem::Events(burst.clone())),
        LiveItem::Sensor(SensorItem::Frame(frame(10_000, 0))),
    ];
    let mut replay = Replay::new(
        items.into_iter().map(Ok::<_, LiveError>),
        &rec,
        TensorSpec { downscale: 1 },
        None,
        HealthConfig::default(),
    )
    .unwrap()
    .with_event_cap(1_000);
    let f = replay.next_frame().unwrap().unwrap();
    assert!(!f.missing);
    assert_eq!(replay.tensorizer().events_dropped(), 9_000);
    assert_eq!(replay.tensorizer().buffered_events(), 1_000);
    assert_eq!(f.stats.dvs.used, 1_000);
}

#[test]
fn a_non_finite_model_output_marks_its_frame_and_the_run_goes_on() {
    let tmp = tempfile::tempdir().unwrap();
    let rig = Rig::clean(1_000_000);
    let rec = recording(&tmp.path().join("r"), Some(&rig));
    let mut n = 0;
    let mut results = Vec::new();
    let summary = detect(
        &rec,
        "test",
        &DetectOptions {
            spec: TensorSpec { downscale: 1 },
            ..DetectOptions::default()
        },
        |_| {
            n += 1;
            Ok(Prediction {
                score: if n == 9 { f32::INFINITY } else { 0.7 },
                bbox: [0.1, 0.2, 0.3, if n == 6 { f32::NAN } else { 0.4 }],
            })
        },
        |r, _| {
            results.push(r.clone());
            Ok(())
        },
    )
    .unwrap();
    // 31 frames at 30 Hz over [0, 1] s, all processed.
    assert_eq!(summary.frames, 31);
    assert_eq!(summary.non_finite_outputs, 2);
    assert_eq!(summary.faults.get("model/non_finite"), Some(&2));
    assert_eq!(summary.missing_frames, 0);
    for (i, r) in results.iter().enumerate() {
        let bad = i == 5 || i == 8;
        assert_eq!(
            r.degraded == [Modality::Model],
            bad,
            "frame {i}: {:?}",
            r.faults
        );
        assert!(r.presence.is_finite() && r.bbox.iter().all(|v| v.is_finite()));
        if bad {
            assert!(!r.present && r.presence == 0.0);
        }
    }
}
