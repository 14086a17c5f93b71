//! Fuzz target: the TI mmWave UART parser must report issues, never panic, on any input; the first
//! byte picks the SDK option (detect, force 1.x, force 3.x).
#![no_main]

use libfuzzer_sys::fuzz_target;
use uavsafe_sensors::ti_uart::{Sdk, UartOptions, UartReader};

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let sdk = match mode % 3 {
        0 => None,
        1 => Some(Sdk::V1),
        _ => Some(Sdk::V3),
    };
    let opts = UartOptions {
        sdk,
        ..UartOptions::default()
    };
    for item in UartReader::new(rest, "fuzz.dat", opts).take(100_000) {
        let _ = item;
    }
});
