//! Files written by `AedatWriter` read back identically through our reader (every compression)
//! and through an independent reader (iniVation's dv-processing, run via UAVSAFE_PYTHON).

use std::io::Read;
use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use uavsafe_sensors::aedat::{
    self, AedatReader, AedatWriter, Compression, Packet, StreamKind, StreamSpec,
};
use uavsafe_sensors::{Event, Frame, Imu, PixelFormat, Trigger};

const W: u16 = 346;
const H: u16 = 260;

/// Deterministic content: event packets, frames of every pixel format, IMU and trigger packets.
struct Content {
    events: Vec<Vec<Event>>,
    frames: Vec<Frame>,
    imu: Vec<Vec<Imu>>,
    triggers: Vec<Vec<Trigger>>,
}

fn content(seed: u64, formats: &[PixelFormat]) -> Content {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut t = 1_000_000i64;
    let events = (0..5)
        .map(|_| {
            (0..rng.random_range(1..3000))
                .map(|_| {
                    t += rng.random_range(0..20);
                    Event {
                        t_us: t,
                        x: rng.random_range(0..W),
                        y: rng.random_range(0..H),
                        on: rng.random(),
                    }
                })
                .collect()
        })
        .collect();
    let frames = formats
        .iter()
        .enumerate()
        .map(|(i, &format)| {
            let n = W as usize * H as usize * format.channels();
            Frame {
                t_us: 1_000_000 + 33_333 * i as i64,
                exposure_begin_us: 1_000_000 + 33_333 * i as i64 - 5000,
                exposure_end_us: 1_000_000 + 33_333 * i as i64,
                width: W,
                height: H,
                format,
                pixels: (0..n).map(|_| rng.random()).collect(),
            }
        })
        .collect();
    let imu = (0..3)
        .map(|k| {
            (0..10)
                .map(|j| Imu {
                    t_us: 1_000_000 + (k * 10 + j) * 1000,
                    temperature_c: 30.0 + rng.random::<f32>(),
                    accel_g: [rng.random(), rng.random(), -1.0],
                    gyro_dps: [rng.random(), rng.random(), rng.random()],
                    mag_ut: [0.0, 0.0, rng.random()],
                })
                .collect()
        })
        .collect();
    let triggers = (0..2)
        .map(|k| {
            (0..4)
                .map(|j| Trigger {
                    t_us: 1_000_000 + (k * 4 + j) * 500,
                    source: [6i8, 7, 8, 9][j as usize],
                })
                .collect()
        })
        .collect();
    Content {
        events,
        frames,
        imu,
        triggers,
    }
}

fn specs() -> Vec<StreamSpec> {
    vec![
        StreamSpec::new("events", StreamKind::Events, Some((W, H))),
        StreamSpec::new("frames", StreamKind::Frames, Some((W, H))),
        StreamSpec::new("imu", StreamKind::Imu, None),
        StreamSpec::new("triggers", StreamKind::Triggers, None),
    ]
}

/// Writes the content interleaved (as a live recording would) and returns the packets in order.
fn write(path: &Path, c: &Content, compression: Compression) -> Vec<Packet> {
    let mut w = AedatWriter::create(path, &specs(), compression).unwrap();
    let mut expect = Vec::new();
    for i in 0..5 {
        w.write_events(0, &c.events[i]).unwrap();
        expect.push(Packet::Events {
            stream: 0,
            events: c.events[i].clone(),
        });
        if let Some(f) = c.frames.get(i) {
            w.write_frame(1, f).unwrap();
            expect.push(Packet::Frame {
                stream: 1,
                frame: f.clone(),
            });
        }
        if let Some(s) = c.imu.get(i) {
            w.write_imu(2, s).unwrap();
            expect.push(Packet::Imu {
                stream: 2,
                samples: s.clone(),
            });
        }
        if let Some(t) = c.triggers.get(i) {
            w.write_triggers(3, t).unwrap();
            expect.push(Packet::Triggers {
                stream: 3,
                triggers: t.clone(),
            });
        }
    }
    w.finish().unwrap();
    expect
}

#[test]
fn every_compression_round_trips_through_our_reader() {
    let dir = tempfile::tempdir().unwrap();
    let c = content(7, &[PixelFormat::Gray, PixelFormat::Bgr, PixelFormat::Bgra]);
    let mut sizes = Vec::new();
    for comp in [
        Compression::None,
        Compression::Lz4,
        Compression::Lz4High,
        Compression::Zstd,
    ] {
        let path = dir.path().join(format!("{comp:?}.aedat4"));
        let expect = write(&path, &c, comp);
        let r = AedatReader::open(&path).unwrap();
        assert_eq!(r.compression(), comp);
        assert_eq!(r.streams().len(), 4);
        assert_eq!(r.streams()[0].size, Some((W, H)));
        let got: Vec<Packet> = r.map(|p| p.unwrap()).collect();
        assert_eq!(got, expect, "{comp:?}");
        sizes.push(std::fs::metadata(&path).unwrap().len());
        // The header was rewritten with the table position, and the table indexes each packet.
        let table = aedat::read_data_table(&path)
            .unwrap()
            .expect("a data table");
        assert_eq!(table.len(), expect.len());
        let mut bytes = Vec::new();
        std::fs::File::open(&path)
            .unwrap()
            .read_to_end(&mut bytes)
            .unwrap();
        for (e, p) in table.iter().zip(&expect) {
            let o = e.byte_offset as usize;
            let stream = i32::from_le_bytes(bytes[o - 8..o - 4].try_into().unwrap());
            let size = i32::from_le_bytes(bytes[o - 4..o].try_into().unwrap());
            assert_eq!((stream, size), (e.stream, e.size));
            assert_eq!(stream, p.stream());
        }
    }
    // Random pixels do not compress, but the event timestamps do: compressed files are smaller.
    assert!(sizes[1] < sizes[0] && sizes[3] < sizes[0], "{sizes:?}");
}

#[test]
fn same_seed_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.aedat4");
    let b = dir.path().join("b.aedat4");
    write(&a, &content(3, &[PixelFormat::Bgr]), Compression::Lz4);
    write(&b, &content(3, &[PixelFormat::Bgr]), Compression::Lz4);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn writer_rejects_wrong_stream_and_bad_frame() {
    let mut w =
        AedatWriter::new(std::io::Cursor::new(Vec::new()), &specs(), Compression::Lz4).unwrap();
    let e = Event {
        t_us: 0,
        x: 1,
        y: 1,
        on: true,
    };
    let err = w.write_events(1, &[e]).unwrap_err().to_string();
    assert!(
        err.contains("Frames") && err.contains("not Events"),
        "{err}"
    );
    assert!(w.write_events(9, &[e]).is_err());
    let f = Frame {
        t_us: 0,
        exposure_begin_us: 0,
        exposure_end_us: 0,
        width: 4,
        height: 4,
        format: PixelFormat::Bgr,
        pixels: vec![0; 16],
    };
    let err = w.write_frame(1, &f).unwrap_err().to_string();
    assert!(err.contains("needs 48 pixel bytes"), "{err}");
}

/// Rust-side checksums in the layout `tests/dv_read.py` prints.
fn checksums(c: &Content) -> serde_json::Value {
    let ev: Vec<&Event> = c.events.iter().flatten().collect();
    let wsum: i64 = ev
        .iter()
        .enumerate()
        .map(|(i, e)| (e.x as i64 * 1000 + e.y as i64) * (i as i64 % 9973))
        .sum();
    let imu: Vec<&Imu> = c.imu.iter().flatten().collect();
    let trig: Vec<&Trigger> = c.triggers.iter().flatten().collect();
    serde_json::json!({
        "n": ev.len(),
        "on": ev.iter().filter(|e| e.on).count(),
        "sum_t": (ev.iter().map(|e| e.t_us as i128).sum::<i128>() % (1i128 << 61)) as i64,
        "sum_x": ev.iter().map(|e| e.x as i64).sum::<i64>(),
        "sum_y": ev.iter().map(|e| e.y as i64).sum::<i64>(),
        "wsum": wsum,
        "imu_n": imu.len(),
        "imu_sum_t": imu.iter().map(|s| s.t_us).sum::<i64>(),
        "imu_sum_vals": imu.iter().map(|s| s.accel_g[0] as f64 + 2.0 * s.gyro_dps[1] as f64
            + 3.0 * s.mag_ut[2] as f64 + 4.0 * s.temperature_c as f64).sum::<f64>(),
        "trig_n": trig.len(),
        "trig_sum_t": trig.iter().map(|t| t.t_us).sum::<i64>(),
        "trig_sum_type": trig.iter().map(|t| t.source as i64).sum::<i64>(),
    })
}

#[test]
fn dv_processing_reads_what_we_write() {
    let Ok(python) = std::env::var("UAVSAFE_PYTHON") else {
        eprintln!("skipped: UAVSAFE_PYTHON not set");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ours.aedat4");
    // dv-processing's MonoCameraRecording takes one pixel format per frame stream.
    let c = content(11, &[PixelFormat::Bgr, PixelFormat::Bgr, PixelFormat::Bgr]);
    write(&path, &c, Compression::Lz4);
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/dv_read.py");
    let out = std::process::Command::new(&python)
        .arg(script)
        .arg(&path)
        .output()
        .expect("run UAVSAFE_PYTHON");
    assert!(
        out.status.success(),
        "dv_read.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let ours = checksums(&c);
    let ev = &v["events"];
    assert_eq!(ev["n"], ours["n"]);
    assert_eq!(ev["on"], ours["on"]);
    assert_eq!(ev["sum_t"], ours["sum_t"]);
    assert_eq!(ev["sum_x"], ours["sum_x"]);
    assert_eq!(ev["sum_y"], ours["sum_y"]);
    assert_eq!(v["wsum"], ours["wsum"]);
    assert_eq!(ev["resolution"], serde_json::json!([W, H]));
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), c.frames.len());
    for (pf, f) in frames.iter().zip(&c.frames) {
        // dv-processing's Frame.timestamp is the start of exposure (field timestampStartOfExposure).
        assert_eq!(pf["t"], f.exposure_begin_us);
        assert_eq!(pf["exposure_us"], f.exposure_end_us - f.exposure_begin_us);
        assert_eq!(pf["shape"], serde_json::json!([H, W, 3]));
        assert_eq!(pf["sum"], f.pixels.iter().map(|&p| p as i64).sum::<i64>());
        assert_eq!(pf["first"], serde_json::json!(&f.pixels[..4]));
    }
    assert_eq!(v["imu"]["n"], ours["imu_n"]);
    assert_eq!(v["imu"]["sum_t"], ours["imu_sum_t"]);
    let d = v["imu"]["sum_vals"].as_f64().unwrap() - ours["imu_sum_vals"].as_f64().unwrap();
    assert!(d.abs() < 1e-9, "imu checksum differs by {d}");
    assert_eq!(v["triggers"]["n"], ours["trig_n"]);
    assert_eq!(v["triggers"]["sum_t"], ours["trig_sum_t"]);
    assert_eq!(v["triggers"]["sum_type"], ours["trig_sum_type"]);
}

/// Our reader, the `aedat` crate and dv-processing agree on the real DV recording too.
#[test]
fn dv_processing_agrees_on_the_real_recording() {
    let Ok(python) = std::env::var("UAVSAFE_PYTHON") else {
        eprintln!("skipped: UAVSAFE_PYTHON not set");
        return;
    };
    let file = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/dvs/davis346_aedat-crate.aedat4"
    );
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/dv_read.py");
    let out = std::process::Command::new(&python)
        .arg(script)
        .arg(file)
        .output()
        .expect("run UAVSAFE_PYTHON");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mut c = Content {
        events: vec![],
        frames: vec![],
        imu: vec![],
        triggers: vec![],
    };
    for p in AedatReader::open(file).unwrap() {
        match p.unwrap() {
            Packet::Events { events, .. } => c.events.push(events),
            Packet::Frame { frame, .. } => c.frames.push(frame),
            Packet::Imu { samples, .. } => c.imu.push(samples),
            Packet::Triggers { triggers, .. } => c.triggers.push(triggers),
            Packet::Other { .. } => {}
        }
    }
    let ours = checksums(&c);
    for k in ["n", "on", "sum_t", "sum_x", "sum_y"] {
        assert_eq!(v["events"][k], ours[k], "{k}");
    }
    assert_eq!(v["wsum"], ours["wsum"]);
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), c.frames.len());
    for (pf, f) in frames.iter().zip(&c.frames) {
        assert_eq!(pf["t"], f.exposure_begin_us);
        assert_eq!(pf["exposure_us"], f.exposure_end_us - f.exposure_begin_us);
        assert_eq!(pf["sum"], f.pixels.iter().map(|&p| p as i64).sum::<i64>());
    }
    assert_eq!(v["imu"]["n"], ours["imu_n"]);
    assert_eq!(v["triggers"]["n"], ours["trig_n"]);
    assert_eq!(v["triggers"]["sum_type"], ours["trig_sum_type"]);
}

/// What dv-processing writes (every compression it offers) our reader decodes to the values
/// `tests/dv_write.py` documents.
#[test]
fn we_read_what_dv_processing_writes() {
    let Ok(python) = std::env::var("UAVSAFE_PYTHON") else {
        eprintln!("skipped: UAVSAFE_PYTHON not set");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/dv_write.py");
    let out = std::process::Command::new(&python)
        .arg(script)
        .arg(dir.path())
        .output()
        .expect("run UAVSAFE_PYTHON");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for (name, comp) in [
        ("NONE", Compression::None),
        ("LZ4", Compression::Lz4),
        ("LZ4_HIGH", Compression::Lz4High),
        ("ZSTD", Compression::Zstd),
        ("ZSTD_HIGH", Compression::Zstd),
    ] {
        let path = dir.path().join(format!("{name}.aedat4"));
        let r = AedatReader::open(&path).unwrap();
        assert_eq!(r.compression(), comp, "{name}");
        assert!(
            r.data_table_position().is_some(),
            "{name}: dv-processing writes a table"
        );
        let (mut events, mut frames, mut imu, mut trig) = (vec![], vec![], vec![], vec![]);
        for p in r {
            match p.unwrap() {
                Packet::Events { events: e, .. } => events.extend(e),
                Packet::Frame { frame, .. } => frames.push(frame),
                Packet::Imu { samples, .. } => imu.extend(samples),
                Packet::Triggers { triggers, .. } => trig.extend(triggers),
                Packet::Other { .. } => panic!("unexpected stream"),
            }
        }
        assert_eq!(events.len(), 1000, "{name}");
        for (i, e) in events.iter().enumerate() {
            let want = Event {
                t_us: 1000 + i as i64,
                x: (i % 346) as u16,
                y: (i % 260) as u16,
                on: i % 3 == 0,
            };
            assert_eq!(*e, want, "{name}");
        }
        assert_eq!(frames.len(), 1);
        let f = &frames[0];
        assert_eq!((f.width, f.height, f.format), (346, 260, PixelFormat::Bgr));
        // dv-processing stores its timestamp as the start of exposure.
        assert_eq!((f.exposure_begin_us, f.exposure_end_us), (5000, 5300));
        for (x, y) in [(0usize, 0usize), (345, 0), (17, 259), (200, 100)] {
            let b = f.pixels[(y * 346 + x) * 3];
            let r = f.pixels[(y * 346 + x) * 3 + 2];
            assert_eq!((b, r), (((x + y) % 256) as u8, ((x + y + 2) % 256) as u8));
        }
        assert_eq!(imu.len(), 5);
        for (k, s) in imu.iter().enumerate() {
            assert_eq!(s.t_us, 6000 + k as i64);
            assert_eq!(s.accel_g[2], -1.0 - k as f32 / 8.0);
            assert_eq!(s.temperature_c, 25.0);
        }
        let t: Vec<(i64, i8)> = trig.iter().map(|t| (t.t_us, t.source)).collect();
        assert_eq!(t, [(7000, 6), (7001, 7)]);
        // The table dv-processing wrote indexes every packet.
        let table = aedat::read_data_table(&path).unwrap().unwrap();
        let n: i64 = table.iter().map(|e| e.num_elements).sum();
        assert_eq!(n, 1000 + 1 + 5 + 2, "{name}: {table:?}");
    }
}
