//! Fuzz target: `read_data_table` (the FTAB at the end of an AEDAT 4.0 file, at the position the
//! header gives) must return errors, never panic.
#![no_main]

#[path = "../common/mod.rs"]
mod common;

use libfuzzer_sys::fuzz_target;
use uavsafe_sensors::aedat::read_data_table;

fuzz_target!(|data: &[u8]| {
    let p = common::file("table.aedat4", data);
    let _ = read_data_table(&p);
});
