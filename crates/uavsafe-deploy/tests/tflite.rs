//! The documented edge-TPU path (docs/deploy.md): float ONNX + calibration frames → onnx2tf
//! full-int8 TFLite → LiteRT, close to burn's float outputs. Runs only when the onnx2tf venv
//! exists ($HOME/.cache/uavsafe/onnx2tf-venv, made by scripts/onnx_to_tflite.sh).

mod common;

use common::*;
use uavsafe_deploy::export::export_model;
use uavsafe_deploy::onnx_io::write_model;
use uavsafe_deploy::quantize::write_calibration_npy;
use uavsafe_nn::Variant;

/// As for the int8 ONNX file (tests/int8.rs): 5 % of the image side; presence 0.1.
const BOX_TOL: f32 = 0.05;
const PRESENCE_TOL: f32 = 0.1;

const LITERT: &str = r#"
import sys, numpy as np
from ai_edge_litert.interpreter import Interpreter
path, inp, n, h, w, out = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5]), sys.argv[6]
x = np.fromfile(inp, dtype='<f4').reshape(n, 6, h, w).transpose(0, 2, 3, 1)
it = Interpreter(model_path=path)
it.allocate_tensors()
i = it.get_input_details()[0]
outs = {d['name']: d for d in it.get_output_details()}
def get(d):
    v = it.get_tensor(d['index']).astype(np.float32)
    s, z = d['quantization']
    return (v - z) * s if s else v
boxes, pres = [], []
for k in range(n):
    xk = x[k:k + 1]
    s, z = i['quantization']
    if s:
        xk = np.clip(np.round(xk / s + z), -128, 127).astype(i['dtype'])
    it.set_tensor(i['index'], xk.astype(i['dtype']))
    it.invoke()
    by_width = {it.get_tensor(d['index']).shape[-1]: d for d in outs.values()}
    boxes.append(get(by_width[4]))
    pres.append(get(by_width[2]))
np.concatenate(boxes).astype('<f4').tofile(out + '.box')
np.concatenate(pres).astype('<f4').tofile(out + '.presence')
"#;

#[test]
fn tflite_path() {
    let Some(home) = std::env::var_os("HOME") else {
        println!("skipped: HOME unset");
        return;
    };
    let venv = std::path::Path::new(&home).join(".cache/uavsafe/onnx2tf-venv");
    if !venv.join("bin/onnx2tf").exists() {
        println!(
            "skipped: {} does not exist (scripts/onnx_to_tflite.sh makes it)",
            venv.display()
        );
        return;
    }
    let model = model(Variant::CrossFusion, 7);
    let dir = tempfile::tempdir().unwrap();
    let onnx = dir.path().join("model.onnx");
    write_model(&export_model(&model).unwrap().model, &onnx).unwrap();
    let calib: Vec<Vec<f32>> = inputs(16, 100)
        .chunks_exact(6 * H * W)
        .map(|c| c.to_vec())
        .collect();
    let npy = dir.path().join("calib.npy");
    write_calibration_npy(&calib, H, W, &npy).unwrap();
    let tfl = dir.path().join("tflite");
    let st = std::process::Command::new("bash")
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../scripts/onnx_to_tflite.sh"
        ))
        .arg(&onnx)
        .arg(&tfl)
        .arg(&npy)
        .env("ONNX2TF_VENV", &venv)
        .status()
        .unwrap();
    assert!(st.success(), "onnx_to_tflite.sh failed");
    let file = std::fs::read_dir(&tfl)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.to_string_lossy().ends_with("_full_integer_quant.tflite"))
        .expect("no *_full_integer_quant.tflite");
    let test = inputs(4, 200);
    let (fb, fp) = burn_outputs(&model, &test, 4);
    let inp = dir.path().join("test.f32");
    write_f32(&inp, &test);
    let out = dir.path().join("lite");
    let st = std::process::Command::new(venv.join("bin/python"))
        .args(["-c", LITERT])
        .arg(&file)
        .arg(&inp)
        .args(["4", &H.to_string(), &W.to_string()])
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success(), "LiteRT failed");
    let b = read_f32(&out.with_extension("box"));
    let p: Vec<f32> = read_f32(&out.with_extension("presence"))
        .chunks_exact(2)
        .map(|c| c[1])
        .collect();
    let db = max_abs_diff(&b, &fb);
    let dp = max_abs_diff(&p, &fp);
    println!("full-int8 TFLite vs burn float: box {db:.4}, presence {dp:.4}");
    assert!(
        db <= BOX_TOL && dp <= PRESENCE_TOL,
        "box {db}, presence {dp}"
    );
}
