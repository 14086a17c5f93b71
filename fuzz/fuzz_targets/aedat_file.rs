//! Fuzz target: the AEDAT 4.0 streaming reader (header, every packet) and the EVTS decoder must
//! return errors, never panic, on any input.
#![no_main]

use libfuzzer_sys::fuzz_target;
use uavsafe_sensors::aedat::{AedatReader, Packet, decode_event_packet};

fuzz_target!(|data: &[u8]| {
    if let Ok(reader) = AedatReader::from_reader(data, "fuzz.aedat4") {
        let mut n = 0u64;
        for packet in reader.take(100_000) {
            if let Ok(Packet::Events { events, .. }) = packet {
                n += events.len() as u64;
            }
        }
        std::hint::black_box(n);
    }
    let mut out = Vec::new();
    let _ = decode_event_packet(data, &mut out);
});
