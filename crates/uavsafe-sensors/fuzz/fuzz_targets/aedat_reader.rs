//! Fuzz target: the AEDAT 4.0 reader must return errors, never panic, on any input.
#![no_main]

use libfuzzer_sys::fuzz_target;
use uavsafe_sensors::aedat::{AedatReader, decode_event_packet};

fuzz_target!(|data: &[u8]| {
    if let Ok(reader) = AedatReader::from_reader(data, "fuzz") {
        for packet in reader.take(10_000) {
            let _ = packet;
        }
    }
    let mut out = Vec::new();
    let _ = decode_event_packet(data, &mut out);
});
