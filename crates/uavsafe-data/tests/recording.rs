//! Recording folder v1: writer → open → readers and the merged stream; atomic finish; bad input
//! (missing stream, no radar, altimeter gap, out-of-order rows, box outside [0, 1]); the lazy
//! frame dataset and its cache.

use std::path::Path;

use uavsafe_data::frame_dataset::{CacheConfig, CacheDtype, FrameDataset};
use uavsafe_data::recording::{ALTIMETER_FILE, LABELS_FILE, RADAR_FILE};
use uavsafe_data::tensor::TensorSpec;
use uavsafe_data::{
    Difficulty, FlightMode, Label, Recording, RecordingMeta, RecordingWriter, SensorItem,
};
use uavsafe_sensors::{Detection, Event, Frame, Imu, PixelFormat};

const FRAMES: u32 = 6;
const PERIOD: i64 = 33_333;

fn frame(t_us: i64, v: u8) -> Frame {
    Frame {
        t_us,
        exposure_begin_us: t_us - 5_000,
        exposure_end_us: t_us,
        width: 346,
        height: 260,
        format: PixelFormat::Bgr,
        pixels: vec![v; 346 * 260 * 3],
    }
}

/// A recording: frames every 33.3 ms from 20 ms, events every 100 µs at a pixel moving right,
/// one detection per 33.3 ms, altimeter at 20 Hz, every frame labelled.
fn write_recording(dir: &Path, radar: bool) {
    let meta = RecordingMeta::new("h-wall-1", "h-wall", FlightMode::Hover, Difficulty::Easy);
    let mut w = RecordingWriter::create(dir, &meta).unwrap();
    let t_end = 20_000 + PERIOD * FRAMES as i64;
    let mut k = 0;
    let mut t_frame = 20_000;
    let mut t = 0;
    while t < t_end {
        let batch: Vec<Event> = (0..50)
            .map(|i| Event {
                t_us: t + i * 100,
                x: ((t / 1000) % 346) as u16,
                y: 100,
                on: i % 2 == 0,
            })
            .collect();
        w.write_events(&batch).unwrap();
        t += 5_000;
        while t_frame < t && k < FRAMES {
            w.write_frame(&frame(t_frame, 10 * k as u8)).unwrap();
            w.write_label(&Label {
                t_us: t_frame,
                frame: k,
                present: k % 2 == 1,
                bbox: if k % 2 == 1 {
                    [0.1, 0.2, 0.3, 0.6]
                } else {
                    [0.0; 4]
                },
            })
            .unwrap();
            k += 1;
            t_frame += PERIOD;
        }
        w.write_imu(&[Imu {
            t_us: t - 2_500,
            temperature_c: 30.0,
            accel_g: [0.0, 0.0, 1.0],
            gyro_dps: [0.0; 3],
            mag_ut: [0.0; 3],
        }])
        .unwrap();
    }
    for i in 0..=(t_end / 50_000) {
        w.write_altitude(i * 50_000, 1.5).unwrap();
    }
    if radar {
        for f in 0..FRAMES {
            w.write_detections(&[Detection {
                t_us: 10_000 + f as i64 * PERIOD,
                frame: f,
                range_m: 4.0,
                azimuth_rad: 0.05,
                doppler_mps: -0.8,
                snr_db: 18.0,
            }])
            .unwrap();
        }
    }
    w.finish().unwrap();
}

#[test]
fn written_recording_reads_back_and_merges_in_time_order() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("h-wall-1");
    write_recording(&dir, true);
    assert_eq!(names(d.path()), ["h-wall-1"], "no temporary left");
    let rec = Recording::open(&dir).unwrap();
    assert!(rec.warnings().is_empty(), "{:?}", rec.warnings());
    assert_eq!(rec.meta().name, "h-wall-1");
    assert_eq!(rec.labels().len(), FRAMES as usize);
    assert_eq!(rec.detections().len(), FRAMES as usize);
    let frames: Vec<Frame> = rec.frames().unwrap().map(|f| f.unwrap()).collect();
    assert_eq!(frames.len(), FRAMES as usize);
    assert_eq!(frames[2], frame(20_000 + 2 * PERIOD, 20));

    let mut last = i64::MIN;
    let (mut n_ev, mut n_fr, mut n_imu, mut n_det, mut n_alt, mut n_lab) = (0, 0, 0, 0, 0, 0);
    for item in rec.merged().unwrap() {
        let item = item.unwrap();
        let t = item.t_us();
        assert!(t >= last, "merged stream went back from {last} to {t}");
        match &item {
            SensorItem::Events(e) => {
                // Each batch is in order and ends before the next item of another stream.
                assert!(e.windows(2).all(|w| w[0].t_us <= w[1].t_us));
                last = e.last().unwrap().t_us;
                n_ev += e.len();
                continue;
            }
            SensorItem::Frame(_) => n_fr += 1,
            SensorItem::Imu(_) => n_imu += 1,
            SensorItem::Detection(_) => n_det += 1,
            SensorItem::Altitude(_) => n_alt += 1,
            SensorItem::Label(_) => n_lab += 1,
        }
        last = t;
    }
    let t_end = 20_000 + PERIOD * FRAMES as i64;
    assert_eq!(n_ev as i64, (t_end as u64).div_ceil(5_000) as i64 * 50);
    assert_eq!((n_fr, n_det, n_lab), (FRAMES, FRAMES, FRAMES));
    assert_eq!(n_imu as i64, (t_end as u64).div_ceil(5_000) as i64);
    assert_eq!(n_alt as i64, t_end / 50_000 + 1);
}

/// Names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    v.sort();
    v
}

#[test]
fn an_unfinished_recording_never_appears_under_its_name() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("rec");
    let meta = RecordingMeta::new("rec", "h-wall", FlightMode::Hover, Difficulty::Easy);
    let mut w = RecordingWriter::create(&dir, &meta).unwrap();
    w.write_altitude(0, 1.0).unwrap();
    // While it is written, the folder lives under a hidden temporary name.
    let during = names(d.path());
    assert_eq!(during.len(), 1);
    assert!(
        uavsafe_fs::is_temporary_name(std::ffi::OsStr::new(&during[0])),
        "{during:?}"
    );
    drop(w);
    assert!(!dir.exists());
    assert!(
        names(d.path()).is_empty(),
        "a dropped writer leaves nothing"
    );
    let e = Recording::open(&dir).unwrap_err().to_string();
    assert!(e.contains("recording.toml") && e.contains("missing"), "{e}");
    // A killed writer's folder (its process is gone) is removed by the next writer.
    let mut child = std::process::Command::new("true").spawn().unwrap();
    let dead = child.id();
    child.wait().unwrap();
    let stale = d.path().join(format!(".rec.tmp-{dead}-0"));
    std::fs::create_dir(&stale).unwrap();
    std::fs::write(stale.join("recording.toml"), "half").unwrap();
    assert!(
        uavsafe_data::DatasetManifest::scan(d.path())
            .unwrap()
            .recordings
            .is_empty(),
        "scan lists no folder in progress"
    );
    let mut w = RecordingWriter::create(&dir, &meta).unwrap();
    w.add_file("reflector.csv", b"t_us,x_m\n").unwrap();
    assert!(w.add_file("../escape.csv", b"x").is_err());
    assert!(w.add_file("labels.csv", b"x").is_err());
    w.finish().unwrap();
    assert_eq!(names(d.path()), ["rec"]);
    assert_eq!(
        std::fs::read_to_string(dir.join("reflector.csv")).unwrap(),
        "t_us,x_m\n"
    );
}

#[test]
fn writer_rejects_out_of_order_rows_and_bad_boxes() {
    let d = tempfile::tempdir().unwrap();
    let meta = RecordingMeta::new("rec", "h-wall", FlightMode::Hover, Difficulty::Easy);
    let mut w = RecordingWriter::create(&d.path().join("rec"), &meta).unwrap();
    w.write_altitude(100, 1.0).unwrap();
    let e = w.write_altitude(50, 1.0).unwrap_err().to_string();
    assert!(e.contains("non-decreasing"), "{e}");
    let bad = Label {
        t_us: 0,
        frame: 0,
        present: true,
        bbox: [0.2, 0.2, 1.2, 0.5],
    };
    assert!(
        w.write_label(&bad)
            .unwrap_err()
            .to_string()
            .contains("[0, 1]")
    );
    assert!(w.write_altitude(200, f32::NAN).is_err());
}

#[test]
fn missing_stream_and_bad_csv_are_errors_naming_file_and_line() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("r");
    write_recording(&dir, true);
    // A non-number in radar.csv.
    let radar = std::fs::read_to_string(dir.join(RADAR_FILE)).unwrap();
    std::fs::write(dir.join(RADAR_FILE), radar.replacen("4,", "four,", 1)).unwrap();
    let e = Recording::open(&dir).unwrap_err().to_string();
    assert!(e.contains("radar.csv:2") && e.contains("range_m"), "{e}");
    std::fs::write(dir.join(RADAR_FILE), radar).unwrap();
    // labels.csv without the `present` column.
    let labels = std::fs::read_to_string(dir.join(LABELS_FILE)).unwrap();
    std::fs::write(
        dir.join(LABELS_FILE),
        labels.replacen("present", "presence", 1),
    )
    .unwrap();
    let e = Recording::open(&dir).unwrap_err().to_string();
    assert!(e.contains("labels.csv:1") && e.contains("`present`"), "{e}");
    std::fs::write(dir.join(LABELS_FILE), labels).unwrap();
    // A missing stream file.
    std::fs::remove_file(dir.join(ALTIMETER_FILE)).unwrap();
    let e = Recording::open(&dir).unwrap_err().to_string();
    assert!(e.contains("altimeter.csv") && e.contains("missing"), "{e}");
}

#[test]
fn no_radar_and_altimeter_gap_are_warnings_with_defined_values() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("r");
    write_recording(&dir, false);
    // Keep only the first and last altimeter rows: a gap, interpolated linearly.
    let text = std::fs::read_to_string(dir.join(ALTIMETER_FILE)).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    std::fs::write(
        dir.join(ALTIMETER_FILE),
        format!("{}\n0,1.0\n{},2.0\n", lines[0], 1_000_000),
    )
    .unwrap();
    let rec = Recording::open(&dir).unwrap();
    let w = rec.warnings().join("\n");
    assert!(w.contains("radar.csv: no detections"), "{w}");
    assert!(w.contains("altimeter.csv: gap of 1.000 s"), "{w}");
    assert_eq!(rec.altimeter().height_at(250_000), Some(1.25));
    assert!(rec.radar_frame_at(100_000).is_empty());
}

#[test]
fn frame_dataset_reads_lazily_and_the_cache_gives_the_same_samples() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("r");
    write_recording(&dir, true);
    let ds = FrameDataset::new(
        std::slice::from_ref(&dir),
        TensorSpec { downscale: 2 },
        None,
        None,
    )
    .unwrap();
    assert_eq!(ds.len(), FRAMES as usize);
    let s = ds.get(3).unwrap();
    assert_eq!((s.height, s.width, s.frame, s.present), (130, 173, 3, true));
    assert_eq!(s.bbox, [0.1, 0.2, 0.3, 0.6]);
    let n = 130 * 173;
    // RGB = 30 / 255 everywhere (frame 3 has value 30).
    assert!(
        s.tensor[..3 * n]
            .iter()
            .all(|v| (*v - 30.0 / 255.0).abs() < 1e-6)
    );
    // DVS: events in [t − 10 ms, t) at row 100 -> coarse row 50; the rest 0.
    let pos = &s.tensor[3 * n..4 * n];
    assert!(pos[50 * 173..51 * 173].iter().any(|v| *v > 0.0));
    assert!(pos[..50 * 173].iter().all(|v| *v == 0.0));
    assert!(ds.get(FRAMES as usize).is_err());
    // Animated GIF preview of three frames: four panels side by side.
    let gif = d.path().join("p.gif");
    uavsafe_data::preview::preview_gif(&ds, 0..3, 33, &gif).unwrap();
    let img = image::open(&gif).unwrap();
    assert_eq!((img.width(), img.height()), (4 * 173, 130));
    assert!(uavsafe_data::preview::preview_gif(&ds, 4..9, 33, &gif).is_err());

    for dtype in [CacheDtype::U8, CacheDtype::F16] {
        let cache = CacheConfig {
            dir: d.path().join("cache"),
            dtype,
        };
        let tol = if dtype == CacheDtype::U8 {
            0.5 / 255.0 + 1e-6
        } else {
            1e-3
        };
        let first = FrameDataset::new(
            std::slice::from_ref(&dir),
            TensorSpec { downscale: 2 },
            None,
            Some(&cache),
        )
        .unwrap();
        let a = first.get(3).unwrap();
        // A new dataset over the same cache reads the stored tensor back.
        let second = FrameDataset::new(
            std::slice::from_ref(&dir),
            TensorSpec { downscale: 2 },
            None,
            Some(&cache),
        )
        .unwrap();
        let b = second.get(3).unwrap();
        assert_eq!(a, b);
        // A corrupt entry (one payload byte flipped, as a torn write or a bad disk leaves it) and
        // a cut file are rebuilt, never served.
        let ext = if dtype == CacheDtype::U8 { "u8" } else { "f16" };
        let file = std::fs::read_dir(&cache.dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .find(|p| p.extension().is_some_and(|x| x == ext))
            .expect("a cache file");
        let mut bytes = std::fs::read(&file).unwrap();
        let entry = (bytes.len() - 64) / first.len();
        let at = 64 + 3 * entry + entry / 2;
        bytes[at] ^= 0x5a;
        std::fs::write(&file, &bytes).unwrap();
        let open = || {
            FrameDataset::new(
                std::slice::from_ref(&dir),
                TensorSpec { downscale: 2 },
                None,
                Some(&cache),
            )
            .unwrap()
        };
        assert_eq!(open().get(3).unwrap(), a, "corrupt entry served");
        assert_eq!(
            std::fs::read(&file).unwrap()[at],
            bytes[at] ^ 0x5a,
            "entry rebuilt"
        );
        std::fs::write(&file, &bytes[..bytes.len() / 2]).unwrap();
        assert_eq!(open().get(3).unwrap(), a, "cut cache served");
        for (x, y) in a.tensor.iter().zip(&s.tensor) {
            assert!((x - y).abs() <= tol, "{x} vs {y}");
        }
    }
}
