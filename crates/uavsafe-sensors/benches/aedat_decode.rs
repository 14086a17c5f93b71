//! AEDAT 4.0 decode rate of this crate's reader against the `aedat` crate 1.3.3 (the Rust AEDAT4
//! decoder a user would otherwise pick), on the real DAVIS346 test recording. Our reader decodes the
//! packets it reads ahead on rayon's threads (all cores unless `RAYON_NUM_THREADS` says otherwise);
//! the `aedat` crate decodes on one.
//!
//! Two measurements: (1) the whole file (decompression of every packet + decoding events, frames,
//! IMU, triggers), (2) event packets only (verify + decode the decompressed EVTS flatbuffers
//! into `Vec<Event>`). Criterion reports each; a summary with events/s and ratios follows.
//! Run: `cargo bench -p uavsafe-sensors --bench aedat_decode`.
//!
//! Both decoders run under the `uavsafe` binary's glibc allocator policy (`uavsafe-cli`'s
//! `malloc.rs`), as `uavsafe bench all` and every command do; docs/DESIGN.md ("AEDAT read-ahead")
//! says what glibc's defaults cost our reader. Set any of the policy's environment variables
//! (`GLIBC_TUNABLES=` for glibc's defaults) to measure that instead.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput};
use uavsafe_sensors::Event;
use uavsafe_sensors::aedat::{AedatReader, Packet, decode_event_packet};

#[path = "../../uavsafe-cli/src/malloc.rs"]
mod malloc;

const FILE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/data/dvs/davis346_aedat-crate.aedat4"
);

fn ours_file() -> usize {
    let mut n = 0;
    for p in AedatReader::open(FILE).unwrap() {
        if let Packet::Events { events, .. } = p.unwrap() {
            n += events.len();
        }
        // Frames, IMU and triggers are decoded too (the reader always does).
    }
    n
}

fn to_event(e: &::aedat::events_generated::Event) -> Event {
    Event {
        t_us: e.t(),
        x: e.x() as u16,
        y: e.y() as u16,
        on: e.on(),
    }
}

fn aedat_file() -> usize {
    let decoder = ::aedat::base::Decoder::new_from_file(FILE).unwrap();
    let mut n = 0;
    for p in decoder {
        let p = p.unwrap();
        // Decode every packet into owned values, as our reader does.
        match p.stream_id {
            0 => {
                let ev = ::aedat::events_generated::size_prefixed_root_as_event_packet(&p.buffer)
                    .unwrap();
                let v: Vec<Event> = ev.elements().unwrap().iter().map(to_event).collect();
                n += v.len();
                black_box(v);
            }
            1 => {
                let f = ::aedat::frame_generated::size_prefixed_root_as_frame(&p.buffer).unwrap();
                black_box(f.pixels().unwrap().to_vec());
            }
            2 => {
                let i =
                    ::aedat::imus_generated::size_prefixed_root_as_imu_packet(&p.buffer).unwrap();
                let v: Vec<(i64, f32)> = i
                    .elements()
                    .unwrap()
                    .iter()
                    .map(|s| (s.t(), s.accelerometer_x()))
                    .collect();
                black_box(v);
            }
            _ => {
                let t =
                    ::aedat::triggers_generated::size_prefixed_root_as_trigger_packet(&p.buffer)
                        .unwrap();
                black_box(t.elements().map(|e| e.len()));
            }
        }
    }
    n
}

/// The decompressed EVTS flatbuffers of the file.
fn event_buffers() -> Vec<Vec<u8>> {
    ::aedat::base::Decoder::new_from_file(FILE)
        .unwrap()
        .map(|p| p.unwrap())
        .filter(|p| p.stream_id == 0)
        .map(|p| p.buffer)
        .collect()
}

fn ours_events(bufs: &[Vec<u8>], out: &mut Vec<Event>) -> usize {
    let mut n = 0;
    for b in bufs {
        decode_event_packet(b, out).unwrap();
        n += out.len();
        black_box(&out);
    }
    n
}

fn aedat_events(bufs: &[Vec<u8>]) -> usize {
    let mut n = 0;
    for b in bufs {
        let ev = ::aedat::events_generated::size_prefixed_root_as_event_packet(b).unwrap();
        let v: Vec<Event> = ev.elements().unwrap().iter().map(to_event).collect();
        n += v.len();
        black_box(v);
    }
    n
}

/// Events per second of `f` over at least `min` of wall time.
fn rate(min: Duration, mut f: impl FnMut() -> usize) -> f64 {
    f();
    let start = Instant::now();
    let mut n = 0usize;
    while start.elapsed() < min {
        n += f();
    }
    n as f64 / start.elapsed().as_secs_f64()
}

fn main() {
    let policy = malloc::keep_freed_memory();
    let n_events = ours_file();
    assert_eq!(n_events, aedat_file());
    let bufs = event_buffers();
    let mut out = Vec::new();

    let mut c = Criterion::default().configure_from_args();
    let mut g = c.benchmark_group("whole_file");
    g.throughput(Throughput::Elements(n_events as u64));
    g.bench_function("uavsafe", |b| b.iter(ours_file));
    g.bench_function("aedat_1.3.3", |b| b.iter(aedat_file));
    g.finish();
    let mut g = c.benchmark_group("event_packets");
    g.throughput(Throughput::Elements(n_events as u64));
    g.bench_function("uavsafe", |b| b.iter(|| ours_events(&bufs, &mut out)));
    g.bench_function("aedat_1.3.3", |b| b.iter(|| aedat_events(&bufs)));
    g.finish();
    c.final_summary();

    let t = Duration::from_secs(2);
    let (of, af) = (rate(t, ours_file), rate(t, aedat_file));
    let (oe, ae) = (
        rate(t, || ours_events(&bufs, &mut out)),
        rate(t, || aedat_events(&bufs)),
    );
    println!(
        "summary ({n_events} events in {} event packets; uavsafe on {} rayon threads, aedat on one; \
         allocator: {}):",
        bufs.len(),
        rayon::current_num_threads(),
        if policy {
            "the uavsafe binary's policy"
        } else {
            "as the environment or the platform sets it"
        }
    );
    println!(
        "  whole file:    uavsafe {:8.2} M events/s   aedat 1.3.3 {:8.2} M events/s   ratio {:.2}x",
        of / 1e6,
        af / 1e6,
        of / af
    );
    println!(
        "  event packets: uavsafe {:8.2} M events/s   aedat 1.3.3 {:8.2} M events/s   ratio {:.2}x",
        oe / 1e6,
        ae / 1e6,
        oe / ae
    );
}
