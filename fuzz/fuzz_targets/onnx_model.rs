//! Fuzz target: ONNX loading in deploy: the protobuf decoding (`decode_model`), the detector
//! input's declared shape (`input_shape`) and the int8 QDQ rewrite of whatever graph it holds
//! (`quantize_with_ranges`: weights per channel, biases, activation Q/DQ pairs), which reads the
//! initialisers' dims and raw data.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use uavsafe_deploy::onnx_io::{decode_model, input_shape};
use uavsafe_deploy::quantize::quantize_with_ranges;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("fuzz.onnx");
    let Ok(model) = decode_model(data, path) else {
        return;
    };
    let _ = input_shape(&model, path);
    let _ = quantize_with_ranges(&model, path, (-1.0, 1.0));
});
