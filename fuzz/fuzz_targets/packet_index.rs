//! Fuzz target: `PacketIndex::build` over an AEDAT 4.0 file, then `PacketIndex::read` of every
//! indexed packet, a frame and an event window: errors, never a panic or a wrapped time.
#![no_main]

#[path = "../common/mod.rs"]
mod common;

use libfuzzer_sys::fuzz_target;
use uavsafe_data::packet_index::PacketIndex;

fuzz_target!(|data: &[u8]| {
    let p = common::file("index.aedat4", data);
    let Ok(index) = PacketIndex::build(&p) else {
        return;
    };
    for r in index
        .events
        .iter()
        .chain(index.frames.iter().map(|f| &f.packet))
    {
        let _ = index.read(r);
    }
    if !index.frames.is_empty() {
        let _ = index.frame(0);
    }
    let _ = index.frame(index.frames.len());
    if let (Some(a), Some(b)) = (index.events.first(), index.events.last()) {
        let _ = index.events_in(a.t_first, b.t_last.saturating_add(1));
        let _ = index.events_in(i64::MIN, i64::MAX);
    }
});
