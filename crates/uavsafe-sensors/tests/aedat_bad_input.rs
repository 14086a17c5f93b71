//! Malformed AEDAT 4.0 input gives a clear error (file, byte offset, what was expected), never a
//! panic or a silently wrong value.

use uavsafe_sensors::Event;
use uavsafe_sensors::aedat::{
    self, AedatError, AedatReader, AedatWriter, Compression, Packet, StreamKind, StreamSpec,
};

/// A small uncompressed file with three event packets; returns its bytes and the payload offsets.
fn file() -> (Vec<u8>, Vec<usize>) {
    let specs = [StreamSpec::new(
        "events",
        StreamKind::Events,
        Some((346, 260)),
    )];
    let mut w =
        AedatWriter::new(std::io::Cursor::new(Vec::new()), &specs, Compression::None).unwrap();
    for k in 0..3 {
        let ev: Vec<Event> = (0..10)
            .map(|i| Event {
                t_us: k * 100 + i,
                x: i as u16,
                y: 2 * i as u16,
                on: i % 2 == 0,
            })
            .collect();
        w.write_events(0, &ev).unwrap();
    }
    let bytes = w.finish().unwrap().into_inner();
    let hsize = u32::from_le_bytes(bytes[14..18].try_into().unwrap()) as usize;
    let mut pos = 18 + hsize;
    let mut offs = Vec::new();
    for _ in 0..3 {
        offs.push(pos + 8);
        pos += 8 + i32::from_le_bytes(bytes[pos + 4..pos + 8].try_into().unwrap()) as usize;
    }
    (bytes, offs)
}

/// Every packet and error of `bytes`, read ahead and decoded in parallel; checked to be what one
/// packet at a time gives, in the same order with the same offsets, and what batches of one
/// packet give (each decoded while the next is read).
fn read_all(bytes: &[u8]) -> Result<Vec<Result<Packet, AedatError>>, AedatError> {
    let spans = |r: AedatReader<&[u8]>| {
        let mut r = r;
        let mut out = Vec::new();
        #[allow(clippy::while_let_on_iterator)]
        while let Some(p) = r.next() {
            out.push((p, r.packet_offset(), r.packet_end()));
        }
        out
    };
    let ahead = spans(AedatReader::from_reader(bytes, "bad.aedat4")?);
    let single = spans(AedatReader::from_reader(bytes, "bad.aedat4")?.with_read_ahead(0));
    let overlapped = spans(AedatReader::from_reader(bytes, "bad.aedat4")?.with_read_ahead(1));
    let shown = |v: &[(Result<Packet, AedatError>, u64, u64)]| -> Vec<String> {
        v.iter()
            .map(|(p, a, b)| match p {
                Ok(p) => format!("{p:?} {a} {b}"),
                Err(e) => format!("{e} {a} {b}"),
            })
            .collect()
    };
    assert_eq!(shown(&ahead), shown(&single));
    assert_eq!(shown(&overlapped), shown(&single));
    Ok(ahead.into_iter().map(|(p, _, _)| p).collect())
}

fn first_err(bytes: &[u8]) -> String {
    match read_all(bytes) {
        Err(e) => e.to_string(),
        Ok(items) => items
            .into_iter()
            .find_map(|p| p.err())
            .expect("an error")
            .to_string(),
    }
}

#[test]
fn intact_file_reads() {
    let (bytes, _) = file();
    let items = read_all(&bytes).unwrap();
    assert_eq!(items.len(), 3);
    assert!(items.iter().all(|p| p.is_ok()));
}

#[test]
fn wrong_magic() {
    let (mut bytes, _) = file();
    bytes[2] = b'X';
    let e = first_err(&bytes);
    assert!(
        e.contains("bad.aedat4") && e.contains("byte 0") && e.contains("magic"),
        "{e}"
    );
    let e = first_err(b"#!AER-DAT3.1\r\n");
    assert!(e.contains("magic"), "{e}");
}

#[test]
fn truncated_header() {
    let (bytes, _) = file();
    let e = first_err(&bytes[..16]);
    assert!(e.contains("byte 14") && e.contains("IOHeader size"), "{e}");
    let e = first_err(&bytes[..100]);
    assert!(
        e.contains("byte 14") && e.contains("the file ends after 82"),
        "{e}"
    );
}

#[test]
fn truncated_packet() {
    let (bytes, offs) = file();
    let cut = offs[1] + 20;
    let e = first_err(&bytes[..cut]);
    assert!(
        e.contains(&format!("byte {}", offs[1])) && e.contains("the file ends after 20"),
        "{e}"
    );
    // Cut at a packet boundary: the data table the header points at is missing.
    let e = first_err(&bytes[..offs[1] - 8]);
    assert!(
        e.contains(&format!("byte {}", offs[1] - 8)) && e.contains("before the file data table"),
        "{e}"
    );
    // Without a data table position the reader sees a plain truncation.
    let mut b = bytes[..cut].to_vec();
    patch_dtp(&mut b, -1);
    let e = first_err(&b);
    assert!(
        e.contains(&format!("byte {}", offs[1])) && e.contains("the file ends after 20"),
        "{e}"
    );
}

/// Overwrites the dataTablePosition (found as the writer left it: the only i64 equal to it).
fn patch_dtp(bytes: &mut [u8], v: i64) {
    let r = AedatReader::from_reader(&bytes[..], "x").unwrap();
    let dtp = r.data_table_position().unwrap() as i64;
    let hsize = u32::from_le_bytes(bytes[14..18].try_into().unwrap()) as usize;
    let at = (18..18 + hsize - 8)
        .find(|&i| i64::from_le_bytes(bytes[i..i + 8].try_into().unwrap()) == dtp)
        .unwrap();
    bytes[at..at + 8].copy_from_slice(&v.to_le_bytes());
}

#[test]
fn packet_size_past_end_of_file() {
    let (mut bytes, offs) = file();
    patch_dtp(&mut bytes, -1);
    let at = offs[2] - 4;
    bytes[at..at + 4].copy_from_slice(&1_000_000i32.to_le_bytes());
    let e = first_err(&bytes);
    assert!(
        e.contains(&format!("byte {}", offs[2])) && e.contains("payload of 1000000 bytes"),
        "{e}"
    );
    bytes[at..at + 4].copy_from_slice(&(-5i32).to_le_bytes());
    let e = first_err(&bytes);
    assert!(
        e.contains(&format!("byte {at}")) && e.contains("found -5"),
        "{e}"
    );
}

#[test]
fn flatbuffer_that_does_not_verify_is_an_error_and_the_next_packet_still_reads() {
    let (mut bytes, offs) = file();
    // The root offset of packet 2 (after the 4-byte size prefix) points far outside.
    let at = offs[1] + 4;
    bytes[at..at + 4].copy_from_slice(&0x7fff_0000u32.to_le_bytes());
    let items = read_all(&bytes).unwrap();
    assert_eq!(items.len(), 3);
    assert!(items[0].is_ok() && items[2].is_ok());
    let e = items[1].as_ref().unwrap_err();
    assert!(matches!(e, AedatError::Flatbuffer { .. }), "{e}");
    let e = e.to_string();
    assert!(
        e.contains(&format!("byte {}", offs[1])) && e.contains("EVTS"),
        "{e}"
    );
}

#[test]
fn wrong_identifier_and_unknown_stream() {
    let (mut bytes, offs) = file();
    bytes[offs[0] + 8..offs[0] + 12].copy_from_slice(b"FRME");
    let e = first_err(&bytes);
    assert!(
        e.contains("identifier EVTS") && e.contains("\"FRME\""),
        "{e}"
    );
    let (mut bytes, offs) = file();
    bytes[offs[0] - 8..offs[0] - 4].copy_from_slice(&9i32.to_le_bytes());
    let e = first_err(&bytes);
    assert!(e.contains("found 9") && e.contains("stream id"), "{e}");
}

#[test]
fn events_outside_the_sensor_are_rejected() {
    let (mut bytes, offs) = file();
    // Event 9 of packet 1 has x = 9; find its 16-byte struct by (t, x, y) and make x = 400.
    let want: Vec<u8> = [9i64.to_le_bytes().to_vec(), 9i16.to_le_bytes().to_vec()].concat();
    let at = (offs[0]..offs[1])
        .find(|&i| bytes[i..i + 10] == want[..])
        .unwrap();
    bytes[at + 8..at + 10].copy_from_slice(&400i16.to_le_bytes());
    let e = first_err(&bytes);
    assert!(e.contains("346x260") && e.contains("400"), "{e}");
    bytes[at + 8..at + 10].copy_from_slice(&(-1i16).to_le_bytes());
    let e = first_err(&bytes);
    assert!(e.contains("non-negative"), "{e}");
}

#[test]
fn bad_compressed_payload() {
    let specs = [StreamSpec::new(
        "events",
        StreamKind::Events,
        Some((346, 260)),
    )];
    let mut w =
        AedatWriter::new(std::io::Cursor::new(Vec::new()), &specs, Compression::Lz4).unwrap();
    let ev = [Event {
        t_us: 1,
        x: 1,
        y: 1,
        on: true,
    }];
    w.write_events(0, &ev).unwrap();
    let mut bytes = w.finish().unwrap().into_inner();
    let hsize = u32::from_le_bytes(bytes[14..18].try_into().unwrap()) as usize;
    let p = 18 + hsize + 8;
    bytes[p..p + 4].copy_from_slice(b"junk"); // the LZ4 frame magic
    let e = first_err(&bytes);
    assert!(e.contains(&format!("byte {p}")) && e.contains("LZ4"), "{e}");
}

#[test]
fn bad_info_node() {
    let (bytes, _) = file();
    let hsize = u32::from_le_bytes(bytes[14..18].try_into().unwrap()) as usize;
    let mut b = bytes.clone();
    let xml = (18..18 + hsize)
        .find(|&i| b[i..].starts_with(b"<dv"))
        .unwrap();
    b[xml + 1..xml + 3].copy_from_slice(b"xx");
    let e = first_err(&b);
    assert!(e.contains("byte 14") && e.contains("valid XML"), "{e}");
    let mut b = bytes.clone();
    let t = (18..18 + hsize)
        .find(|&i| b[i..].starts_with(b"typeIdentifier"))
        .unwrap();
    b[t..t + 4].copy_from_slice(b"TYPE");
    let e = first_err(&b);
    assert!(e.contains("typeIdentifier") && e.contains("line 3"), "{e}");
}

#[test]
fn writer_rejects_events_outside_the_declared_size() {
    let specs = [StreamSpec::new(
        "events",
        StreamKind::Events,
        Some((346, 260)),
    )];
    let mut w =
        AedatWriter::new(std::io::Cursor::new(Vec::new()), &specs, Compression::Lz4).unwrap();
    let ev = [Event {
        t_us: 1,
        x: 346,
        y: 1,
        on: true,
    }];
    let e = w.write_events(0, &ev).unwrap_err().to_string();
    assert!(e.contains("346x260"), "{e}");
}

#[test]
fn missing_file_names_the_path() {
    let e = aedat::summarize("/nonexistent/x.aedat4")
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/x.aedat4"), "{e}");
}

/// The header of a file with one 346x260 events stream (no data table), then one packet of
/// stream 0 with `payload`; returns the bytes and the payload's offset.
fn with_packet(c: Compression, payload: &[u8]) -> (Vec<u8>, usize) {
    let specs = [StreamSpec::new(
        "events",
        StreamKind::Events,
        Some((346, 260)),
    )];
    let w = AedatWriter::new(std::io::Cursor::new(Vec::new()), &specs, c).unwrap();
    let mut bytes = w.finish_stream().unwrap().into_inner();
    bytes.extend_from_slice(&0i32.to_le_bytes());
    bytes.extend_from_slice(&(payload.len() as i32).to_le_bytes());
    let at = bytes.len();
    bytes.extend_from_slice(payload);
    (bytes, at)
}

#[test]
fn a_packet_that_claims_more_than_its_compression_allows_is_refused_before_allocating() {
    use std::io::Write;
    // A flatbuffer size prefix of 200 MiB (under the absolute 256 MiB cap) and 60 bytes after
    // it: a few dozen compressed bytes, which LZ4 cannot expand 255-fold to 200 MiB. The reader
    // used to allocate up to 512 MiB for such a packet before finding it short.
    let mut flat = (200u32 << 20).to_le_bytes().to_vec();
    flat.extend_from_slice(&[7u8; 60]);
    let mut enc = lz4_flex::frame::FrameEncoder::new(Vec::new());
    enc.write_all(&flat).unwrap();
    let lz4 = enc.finish().unwrap();
    let (bytes, at) = with_packet(Compression::Lz4, &lz4);
    let e = first_err(&bytes);
    let cap = 255 * lz4.len();
    assert!(
        e.contains("bad.aedat4")
            && e.contains(&format!("at byte {at}"))
            && e.contains(&format!("at most {cap} bytes"))
            && e.contains("255-fold")
            && e.contains(&format!("claims {}", (200u64 << 20) + 4)),
        "{e}"
    );

    // Zstandard: at most 32768-fold.
    let zst = zstd::encode_all(&flat[..], 3).unwrap();
    let (bytes, at) = with_packet(Compression::Zstd, &zst);
    let e = first_err(&bytes);
    assert!(
        e.contains(&format!("at byte {at}"))
            && e.contains(&format!("at most {} bytes", 32_768 * zst.len()))
            && e.contains("32768-fold"),
        "{e}"
    );

    // Uncompressed: the prefix may not claim more than the packet holds.
    let (bytes, at) = with_packet(Compression::None, &flat);
    let e = first_err(&bytes);
    assert!(
        e.contains(&format!("at byte {at}"))
            && e.contains(&format!("at most {} bytes", flat.len())),
        "{e}"
    );
}

#[test]
fn a_prefix_past_what_the_packet_decompresses_to_is_an_error() {
    use std::io::Write;
    // Claims 1000 bytes, holds 100: inside the ratio bound, but short.
    let mut flat = 996u32.to_le_bytes().to_vec();
    flat.extend_from_slice(&[0u8; 96]);
    let mut enc = lz4_flex::frame::FrameEncoder::new(Vec::new());
    enc.write_all(&flat).unwrap();
    let (bytes, at) = with_packet(Compression::Lz4, &enc.finish().unwrap());
    let e = first_err(&bytes);
    assert!(
        e.contains(&format!("at byte {at}")) && e.contains("1000 bytes") && e.contains("to 100"),
        "{e}"
    );
}

#[test]
fn the_most_compressible_frames_still_read_under_the_ratio_bound() {
    // 1024x1024 BGRA zeros (4 MiB): as compressible as a packet gets, near each format's ratio.
    for c in [Compression::Lz4, Compression::Zstd] {
        let specs = [StreamSpec::new(
            "frames",
            StreamKind::Frames,
            Some((1024, 1024)),
        )];
        let mut w = AedatWriter::new(std::io::Cursor::new(Vec::new()), &specs, c).unwrap();
        let frame = uavsafe_sensors::Frame {
            t_us: 5,
            exposure_begin_us: 0,
            exposure_end_us: 5,
            width: 1024,
            height: 1024,
            format: uavsafe_sensors::PixelFormat::Bgra,
            pixels: vec![0; 1024 * 1024 * 4],
        };
        w.write_frame(0, &frame).unwrap();
        let bytes = w.finish().unwrap().into_inner();
        let items = read_all(&bytes).unwrap();
        match &items[..] {
            [Ok(Packet::Frame { frame: f, .. })] => assert_eq!(f, &frame),
            other => panic!(
                "{c:?}: {:?}",
                other.iter().map(|p| p.as_ref().err()).collect::<Vec<_>>()
            ),
        }
    }
}

#[test]
fn a_data_table_shorter_than_a_flatbuffer_header_is_an_error_not_a_panic() {
    // Found by the fuzz target aedat_data_table: a table of 4 to 11 bytes reached the flatbuffers
    // identifier check, which asserts at least 12.
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("short-table.aedat4");
    let specs = [StreamSpec::new("events", StreamKind::Events, Some((8, 8)))];
    let w = AedatWriter::create(&p, &specs, Compression::None).unwrap();
    w.finish().unwrap();
    let dtp = AedatReader::open(&p)
        .unwrap()
        .data_table_position()
        .unwrap() as usize;
    for len in [4u32, 8] {
        let mut bytes = std::fs::read(&p).unwrap();
        bytes.truncate(dtp);
        bytes.extend_from_slice(&(len - 4).to_le_bytes());
        bytes.resize(dtp + len as usize, 0);
        let q = d.path().join(format!("short-{len}.aedat4"));
        std::fs::write(&q, &bytes).unwrap();
        let e = aedat::read_data_table(&q).unwrap_err().to_string();
        assert!(
            e.contains(&format!("short-{len}.aedat4"))
                && e.contains(&format!("byte {dtp}"))
                && e.contains("FTAB"),
            "{e}"
        );
    }
}
