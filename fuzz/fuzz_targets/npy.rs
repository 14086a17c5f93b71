//! Fuzz target: the `.npy` reader (header dictionary, shape, dtype, payload size) and the
//! OpenRadar ADC cube decoding on top of it: errors, never a panic or an unbounded allocation.
#![no_main]

#[path = "../common/mod.rs"]
mod common;

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use uavsafe_radar::npy::{parse_npy, read_openradar_cube};

fuzz_target!(|data: &[u8]| {
    if parse_npy(data, Path::new("fuzz.npy")).is_ok() {
        let p = common::file("cube.npy", data);
        let _ = read_openradar_cube(&p);
    }
});
