//! Fuzz target: the TOML files a user hands us about one recording: `recording.toml`
//! (`RecordingMeta::load`) and `calibration.toml` (`Calibration::load`); the first byte picks.
#![no_main]

#[path = "../common/mod.rs"]
mod common;

use libfuzzer_sys::fuzz_target;
use uavsafe_data::calibration::Calibration;
use uavsafe_data::meta::RecordingMeta;

fuzz_target!(|data: &[u8]| {
    let Some((&which, text)) = data.split_first() else {
        return;
    };
    if which % 2 == 0 {
        let p = common::file("recording.toml", text);
        if let Ok(m) = RecordingMeta::load(&p) {
            // What the loader accepts, the writer must write and the loader read back.
            let back = common::file("recording2.toml", m.to_toml().as_bytes());
            RecordingMeta::load(&back).expect("a loaded recording.toml round-trips");
        }
    } else {
        let p = common::file("calibration.toml", text);
        if let Ok(c) = Calibration::load(&p) {
            let _ = c.projector(10.0);
        }
    }
});
