//! `convert` on real logs: the DAVIS346 .aedat4 of the aedat crate and a real TI xWR16xx SDK 3.x
//! UART capture, plus an altimeter CSV; and the trigger rule t(frame k) = trigger + k / fps on a
//! small file with an external trigger.

use std::path::{Path, PathBuf};

use uavsafe_data::convert::{AltimeterClock, ConvertOptions, convert};
use uavsafe_data::{Difficulty, FlightMode, Recording, RecordingMeta};
use uavsafe_sensors::aedat::{AedatWriter, Compression, StreamKind, StreamSpec};
use uavsafe_sensors::ti_uart::UartOptions;
use uavsafe_sensors::{Event, Frame, PixelFormat, Trigger};

fn shared(rel: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data")
        .join(rel);
    p.is_file().then_some(p).or_else(|| {
        println!("skipped: {rel} not found");
        None
    })
}

fn opts() -> ConvertOptions {
    ConvertOptions {
        meta: RecordingMeta::new(
            "real-1",
            "f-aisles",
            FlightMode::Fly,
            Difficulty::Challenging,
        ),
        uart: UartOptions::default(),
        altimeter_clock: AltimeterClock::Dv,
        yolo_labels: None,
        person_class: 0,
    }
}

/// (frame number, objects) of the independent decode shipped with the capture.
fn expected_objects(p: &Path) -> Vec<u32> {
    std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .skip(1)
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| l.split(',').next().unwrap().trim().parse().unwrap())
        .collect()
}

#[test]
fn real_logs_convert_to_a_valid_recording() {
    let (Some(aedat), Some(uart), Some(csv)) = (
        shared("dvs/davis346_aedat-crate.aedat4"),
        shared("radar/xwr16xx_sdk3_uart.dat"),
        shared("radar/xwr16xx_sdk3_uart.expected.csv"),
    ) else {
        return;
    };
    let d = tempfile::tempdir().unwrap();
    // Altimeter on the DV clock (the file's first frame is at 1589163147364965 µs).
    let alt = d.path().join("alt.csv");
    std::fs::write(
        &alt,
        "t_us,height_m\n1589163147000000,1.2\n1589163150000000,1.8\n",
    )
    .unwrap();
    let out = d.path().join("real-1");
    let rep = convert(&aedat, &uart, &alt, &out, &opts()).unwrap();
    assert_eq!(rep.frames, 59);
    assert!(rep.events > 70_000);
    assert!(
        rep.warnings
            .iter()
            .any(|w| w.contains("no external trigger")),
        "{:?}",
        rep.warnings
    );

    let rec = Recording::open(&out).unwrap();
    let frames: Vec<Frame> = rec.frames().unwrap().map(|f| f.unwrap()).collect();
    assert_eq!(frames.len(), 59);
    assert_eq!(
        frames[0].format,
        PixelFormat::Gray,
        "frames keep their format"
    );
    // Rebased: the first packet starts at t = 0, the DV origin is kept in the metadata.
    let origin = rec.meta().extra["dv_time_origin_us"].as_integer().unwrap();
    let src_first = uavsafe_sensors::aedat::AedatReader::open(&aedat)
        .unwrap()
        .find_map(|p| match p.unwrap() {
            uavsafe_sensors::aedat::Packet::Frame { frame, .. } => Some(frame.t_us),
            _ => None,
        })
        .unwrap();
    assert_eq!(frames[0].t_us + origin, src_first);
    assert!((src_first - 1589163147364965).abs() <= 500, "{src_first}");
    // Radar: one row per object of the independent decode, frame k at k / 30 s (no trigger: 0).
    let fns = expected_objects(&csv);
    assert_eq!(rec.detections().len(), fns.len());
    for (d, fnum) in rec.detections().iter().zip(&fns) {
        let k = fnum - fns[0];
        assert_eq!(d.frame, k);
        assert_eq!(d.t_us, (k as f64 * 1e6 / 30.0).round() as i64);
    }
    // Altimeter rebased onto the recording clock and interpolated: 1.2 m + 0.6 m · fraction.
    let t = frames[10].t_us;
    let frac = (t + origin - 1589163147000000) as f64 / 3e6;
    assert!((rec.altimeter().height_at(t).unwrap() - (1.2 + 0.6 * frac)).abs() < 1e-5);
    assert!(rec.labels().iter().all(|l| !l.present) && rec.labels().len() == 59);
}

#[test]
fn radar_time_starts_at_the_first_external_trigger() {
    let Some(uart) = shared("radar/xwr16xx_sdk3_uart.dat") else {
        return;
    };
    let d = tempfile::tempdir().unwrap();
    let aedat = d.path().join("in.aedat4");
    let streams = [
        StreamSpec::new("events", StreamKind::Events, Some((346, 260))),
        StreamSpec::new("frames", StreamKind::Frames, Some((346, 260))),
        StreamSpec::new("triggers", StreamKind::Triggers, None),
    ];
    let mut w = AedatWriter::create(&aedat, &streams, Compression::Lz4).unwrap();
    let t0 = 5_000_000;
    w.write_events(
        0,
        &[Event {
            t_us: t0,
            x: 1,
            y: 2,
            on: true,
        }],
    )
    .unwrap();
    // An APS frame-start marker (source 6) first: not the radar's pulse.
    w.write_triggers(
        2,
        &[
            Trigger {
                t_us: t0 + 100,
                source: 6,
            },
            Trigger {
                t_us: t0 + 250_000,
                source: 1,
            },
        ],
    )
    .unwrap();
    let frame = Frame {
        t_us: t0 + 300_000,
        exposure_begin_us: t0 + 290_000,
        exposure_end_us: t0 + 295_000,
        width: 346,
        height: 260,
        format: PixelFormat::Gray,
        pixels: vec![7; 346 * 260],
    };
    w.write_frame(1, &frame).unwrap();
    w.finish().unwrap();
    let alt = d.path().join("alt.csv");
    std::fs::write(&alt, "t_us,height_m\n0,1.5\n").unwrap();
    let mut o = opts();
    o.altimeter_clock = AltimeterClock::RadarStart;
    let out = d.path().join("rec");
    let rep = convert(&aedat, &uart, &alt, &out, &o).unwrap();
    assert_eq!(rep.trigger_us, Some(250_000));
    let rec = Recording::open(&out).unwrap();
    let first = rec.detections()[0];
    assert_eq!((first.frame, first.t_us), (0, 250_000));
    // The altimeter's t = 0 is the radar start.
    assert_eq!(rec.altimeter().samples()[0].t_us, 250_000);
}
