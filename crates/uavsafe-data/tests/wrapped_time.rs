//! Timestamps read from a file are subtracted with checks: a file whose times would wrap i64 is
//! an error naming the file and the byte offset (binary files) or line (CSV), never a silent wrap
//! in release or a panic in debug builds.

use std::path::Path;

use uavsafe_data::altimeter::Altimeter;
use uavsafe_data::convert::{AltimeterClock, ConvertOptions, convert};
use uavsafe_data::packet_index::PacketIndex;
use uavsafe_data::tables::{AltitudeSample, read_altimeter};
use uavsafe_data::{Difficulty, FlightMode, RecordingMeta};
use uavsafe_sensors::Event;
use uavsafe_sensors::aedat::{AedatWriter, Compression, StreamKind, StreamSpec};
use uavsafe_sensors::ti_uart::UartOptions;

/// 9·10^18 µs: two of them, of opposite signs, are 1.8·10^19 apart, past i64::MAX (9.22·10^18).
const FAR: i64 = 9_000_000_000_000_000_000;

fn ev(t_us: i64) -> Event {
    Event {
        t_us,
        x: 1,
        y: 2,
        on: true,
    }
}

/// Writes an events stream with one packet per entry of `packets`; returns each packet header's
/// byte offset.
fn aedat(path: &Path, packets: &[Vec<Event>]) -> Vec<u64> {
    let streams = [StreamSpec::new(
        "events",
        StreamKind::Events,
        Some((346, 260)),
    )];
    let mut w = AedatWriter::create(path, &streams, Compression::None).unwrap();
    for p in packets {
        w.write_events(0, p).unwrap();
    }
    w.finish().unwrap();
    let bytes = std::fs::read(path).unwrap();
    let mut pos = 18 + u32::from_le_bytes(bytes[14..18].try_into().unwrap()) as usize;
    let mut offs = Vec::new();
    for _ in packets {
        offs.push(pos as u64);
        pos += 8 + i32::from_le_bytes(bytes[pos + 4..pos + 8].try_into().unwrap()) as usize;
    }
    offs
}

fn opts(clock: AltimeterClock) -> ConvertOptions {
    ConvertOptions {
        meta: RecordingMeta::new("wrap-1", "f-aisles", FlightMode::Fly, Difficulty::Easy),
        uart: UartOptions::default(),
        altimeter_clock: clock,
        yolo_labels: None,
        person_class: 0,
    }
}

#[test]
fn an_event_packet_whose_span_wraps_is_an_error_naming_file_and_packet() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("wrap.aedat4");
    let offs = aedat(&p, &[vec![ev(0), ev(1)], vec![ev(-FAR), ev(FAR)]]);
    let e = PacketIndex::build(&p).unwrap_err().to_string();
    assert!(
        e.contains("wrap.aedat4") && e.contains(&format!("at byte {}", offs[1])),
        "{e}"
    );
}

#[test]
fn convert_refuses_a_time_that_wraps_when_rebased_on_the_first_packet() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("wrap.aedat4");
    let offs = aedat(&p, &[vec![ev(-FAR)], vec![ev(FAR)]]);
    let (uart, alt) = (d.path().join("radar.dat"), d.path().join("alt.csv"));
    std::fs::write(&uart, b"").unwrap();
    std::fs::write(&alt, "t_us,height_m\n0,1.5\n").unwrap();
    let out = d.path().join("rec");
    let e = convert(&p, &uart, &alt, &out, &opts(AltimeterClock::Dv))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("wrap.aedat4") && e.contains(&format!("at byte {}", offs[1])),
        "{e}"
    );
}

#[test]
fn convert_refuses_an_altimeter_time_that_wraps_on_the_recording_clock() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("in.aedat4");
    // The DV clock starts at -FAR: altimeter times move by +FAR onto the recording clock.
    aedat(&p, &[vec![ev(-FAR)]]);
    let (uart, alt) = (d.path().join("radar.dat"), d.path().join("alt.csv"));
    std::fs::write(&uart, b"").unwrap();
    std::fs::write(&alt, "t_us,height_m\n0,1.5\n1000000000000000000,1.5\n").unwrap();
    let out = d.path().join("rec");
    let e = convert(&p, &uart, &alt, &out, &opts(AltimeterClock::Dv))
        .unwrap_err()
        .to_string();
    assert!(e.contains("alt.csv:3") && e.contains("fits i64"), "{e}");
}

#[test]
fn a_csv_whose_time_span_wraps_is_an_error_naming_its_line() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("altimeter.csv");
    // Non-decreasing, each step fits i64, the whole span does not.
    std::fs::write(
        &p,
        "t_us,height_m\n-9000000000000000000,1\n0,1\n9000000000000000000,1\n",
    )
    .unwrap();
    let e = read_altimeter(&p).unwrap_err().to_string();
    assert!(
        e.contains("altimeter.csv:4") && e.contains("time span"),
        "{e}"
    );
}

#[test]
fn altimeter_interpolates_across_the_whole_i64_range() {
    let s = |t_us, height_m| AltitudeSample { t_us, height_m };
    let a = Altimeter::new(vec![s(i64::MIN, 1.0), s(i64::MAX, 2.0)]);
    // Half-way in time is half-way in height (linear interpolation).
    let h = a.height_at(0).unwrap();
    assert!((h - 1.5).abs() < 1e-9, "{h}");
    assert_eq!(a.gaps(500_000), vec![(i64::MIN, i64::MAX)]);
}
