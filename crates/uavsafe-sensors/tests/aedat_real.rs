//! The real DAVIS346 recording shipped with the `aedat` crate decodes to what that crate decodes,
//! event by event and frame by frame, and its file data table indexes every packet.

use std::io::Read;

use uavsafe_sensors::PixelFormat;
use uavsafe_sensors::aedat::{self, AedatReader, Compression, Packet, StreamKind};

const FILE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/data/dvs/davis346_aedat-crate.aedat4"
);

#[test]
fn header_describes_the_davis346_streams() {
    let r = AedatReader::open(FILE).unwrap();
    assert_eq!(r.compression(), Compression::Lz4);
    let kinds: Vec<_> = r
        .streams()
        .iter()
        .map(|s| (s.id, s.kind, s.name.as_str()))
        .collect();
    assert_eq!(
        kinds,
        [
            (0, StreamKind::Events, "events"),
            (1, StreamKind::Frames, "frames"),
            (2, StreamKind::Imu, "imu"),
            (3, StreamKind::Triggers, "triggers")
        ]
    );
    // DAVIS346: 346 x 260 pixels.
    assert_eq!(r.streams()[0].size, Some((346, 260)));
    assert_eq!(r.streams()[1].size, Some((346, 260)));
}

#[test]
fn read_ahead_gives_the_packets_and_spans_of_one_at_a_time() {
    let read = |r: AedatReader<_>| {
        let mut r = r;
        let mut out = Vec::new();
        #[allow(clippy::while_let_on_iterator)]
        while let Some(p) = r.next() {
            out.push((p.unwrap(), r.packet_offset(), r.packet_end()));
        }
        (out, r.data_table_position())
    };
    let (ahead, dtp) = read(AedatReader::open(FILE).unwrap());
    let (single, _) = read(AedatReader::open(FILE).unwrap().with_read_ahead(0));
    assert_eq!(ahead.len(), 708);
    assert!(ahead == single);
    // The spans tile the file from the end of the header to the file data table.
    for w in ahead.windows(2) {
        assert_eq!(w[0].2, w[1].1);
    }
    let size = std::fs::metadata(FILE).unwrap().len();
    assert_eq!(ahead.last().unwrap().2, dtp.unwrap_or(size));
}

#[test]
fn matches_the_aedat_crate_packet_by_packet() {
    let ours = AedatReader::open(FILE).unwrap();
    let theirs = ::aedat::base::Decoder::new_from_file(FILE).unwrap();
    let (mut n_events, mut n_frames, mut n_imu, mut n_trig, mut n_packets) = (0, 0, 0, 0, 0);
    let mut theirs = theirs.into_iter();
    for p in ours {
        let p = p.unwrap();
        let t = theirs
            .next()
            .expect("the aedat crate has fewer packets")
            .unwrap();
        assert_eq!(p.stream() as u32, t.stream_id);
        n_packets += 1;
        match p {
            Packet::Events { events, .. } => {
                let tp = ::aedat::events_generated::size_prefixed_root_as_event_packet(&t.buffer)
                    .unwrap();
                let te = tp.elements().unwrap();
                assert_eq!(events.len(), te.len());
                for (a, b) in events.iter().zip(te) {
                    assert_eq!(
                        (a.t_us, a.x as i16, a.y as i16, a.on),
                        (b.t(), b.x(), b.y(), b.on())
                    );
                }
                n_events += events.len();
            }
            Packet::Frame { frame, .. } => {
                let tf = ::aedat::frame_generated::size_prefixed_root_as_frame(&t.buffer).unwrap();
                assert_eq!(frame.t_us, tf.t());
                assert_eq!(frame.exposure_begin_us, tf.exposure_begin_t());
                assert_eq!(frame.exposure_end_us, tf.exposure_end_t());
                assert_eq!(
                    (frame.width as i16, frame.height as i16),
                    (tf.width(), tf.height())
                );
                let fmt = match tf.format() {
                    ::aedat::frame_generated::FrameFormat::Gray => PixelFormat::Gray,
                    ::aedat::frame_generated::FrameFormat::Bgr => PixelFormat::Bgr,
                    ::aedat::frame_generated::FrameFormat::Bgra => PixelFormat::Bgra,
                    other => panic!("unexpected format {other:?}"),
                };
                assert_eq!(frame.format, fmt);
                assert_eq!(&frame.pixels[..], tf.pixels().unwrap());
                assert_eq!((frame.width, frame.height), (346, 260));
                n_frames += 1;
            }
            Packet::Imu { samples, .. } => {
                let tp =
                    ::aedat::imus_generated::size_prefixed_root_as_imu_packet(&t.buffer).unwrap();
                let ts = tp.elements().unwrap();
                assert_eq!(samples.len(), ts.len());
                for (a, b) in samples.iter().zip(ts) {
                    assert_eq!(a.t_us, b.t());
                    assert_eq!(a.temperature_c, b.temperature());
                    assert_eq!(
                        a.accel_g,
                        [
                            b.accelerometer_x(),
                            b.accelerometer_y(),
                            b.accelerometer_z()
                        ]
                    );
                    assert_eq!(
                        a.gyro_dps,
                        [b.gyroscope_x(), b.gyroscope_y(), b.gyroscope_z()]
                    );
                    assert_eq!(
                        a.mag_ut,
                        [b.magnetometer_x(), b.magnetometer_y(), b.magnetometer_z()]
                    );
                }
                // A resting camera measures about 1 g.
                let s = samples[0].accel_g;
                let g = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
                assert!((0.7..1.3).contains(&g), "|a| = {g} g");
                n_imu += samples.len();
            }
            Packet::Triggers { triggers, .. } => {
                let tp =
                    ::aedat::triggers_generated::size_prefixed_root_as_trigger_packet(&t.buffer)
                        .unwrap();
                let tt = tp.elements().unwrap();
                assert_eq!(triggers.len(), tt.len());
                for (a, b) in triggers.iter().zip(tt) {
                    assert_eq!((a.t_us, a.source), (b.t(), b.source().0));
                }
                n_trig += triggers.len();
            }
            Packet::Other { .. } => panic!("no other streams in this file"),
        }
    }
    assert!(theirs.next().is_none(), "the aedat crate has more packets");
    assert!(n_events > 0 && n_frames > 0 && n_imu > 0 && n_trig > 0);
    let s = aedat::summarize(FILE).unwrap();
    assert_eq!(
        (s.events, s.frames, s.imu, s.triggers),
        (n_events as u64, n_frames, n_imu as u64, n_trig as u64)
    );
    assert_eq!((s.width, s.height), (Some(346), Some(260)));
    eprintln!("{n_packets} packets: {s:?}");
}

/// Walks the packet headers by hand and checks the file data table DV wrote points at each
/// packet's payload with its stream id and size.
#[test]
fn data_table_indexes_every_packet() {
    let mut bytes = Vec::new();
    std::fs::File::open(FILE)
        .unwrap()
        .read_to_end(&mut bytes)
        .unwrap();
    let hsize = u32::from_le_bytes(bytes[14..18].try_into().unwrap()) as usize;
    let mut pos = 18 + hsize;
    let r = AedatReader::open(FILE).unwrap();
    let dtp = r.data_table_position().expect("DV writes a data table") as usize;
    let mut walked = Vec::new();
    while pos < dtp {
        let stream = i32::from_le_bytes(bytes[pos..pos + 4].try_into().unwrap());
        let size = i32::from_le_bytes(bytes[pos + 4..pos + 8].try_into().unwrap());
        walked.push(((pos + 8) as i64, stream, size));
        pos += 8 + size as usize;
    }
    assert_eq!(pos, dtp);
    let table = aedat::read_data_table(FILE).unwrap().unwrap();
    let mut listed: Vec<_> = table
        .iter()
        .map(|e| (e.byte_offset, e.stream, e.size))
        .collect();
    listed.sort();
    assert_eq!(listed, walked);
    // Element counts and time spans agree with the decoded packets.
    let packets: Vec<Packet> = r.map(|p| p.unwrap()).collect();
    let mut by_offset = table.clone();
    by_offset.sort_by_key(|e| e.byte_offset);
    for (e, p) in by_offset.iter().zip(&packets) {
        let (n, t0, t1) = match p {
            Packet::Events { events, .. } => {
                (events.len(), events[0].t_us, events.last().unwrap().t_us)
            }
            Packet::Frame { frame, .. } => (1, frame.t_us, frame.t_us),
            Packet::Imu { samples, .. } => {
                (samples.len(), samples[0].t_us, samples.last().unwrap().t_us)
            }
            Packet::Triggers { triggers, .. } => (
                triggers.len(),
                triggers[0].t_us,
                triggers.last().unwrap().t_us,
            ),
            Packet::Other { .. } => unreachable!(),
        };
        assert_eq!(e.num_elements, n as i64);
        assert_eq!((e.t_start, e.t_end), (t0, t1), "{e:?}");
    }
}
