//! int8 QDQ: the quantised file runs in tract and onnxruntime, stays close to float, is not float
//! (quantisation did something), and agrees with onnxruntime's own quantiser (scales and outputs)
//! on the same calibration frames.

mod common;

use std::collections::HashMap;

use common::*;
use uavsafe_deploy::engine::{Engine, OrtEngine, TractEngine, onnxruntime_library};
use uavsafe_deploy::export::{export_model, op_counts};
use uavsafe_deploy::onnx_io::write_model;
use uavsafe_deploy::quantize::{QuantizeConfig, quantize_model};
use uavsafe_nn::Variant;

/// Box coordinates are fractions of the image side: 0.05 is 5 % of it, well inside what IoU 0.5
/// tolerates for a person-sized box.
const BOX_TOL: f32 = 0.05;
/// Presence probabilities: 0.1 moves a detection across a threshold only near that threshold.
const PRESENCE_TOL: f32 = 0.1;
const CALIB: usize = 16;
const TEST: usize = 6;

fn frames(n: usize, seed: u64) -> Vec<Vec<f32>> {
    inputs(n, seed)
        .chunks_exact(6 * H * W)
        .map(|c| c.to_vec())
        .collect()
}

#[test]
fn int8_runs_in_tract_and_ort_close_to_float_and_matches_onnxruntime_quantiser() {
    let model = model(Variant::CrossFusion, 7);
    let float = export_model(&model).unwrap().model;
    let dir = tempfile::tempdir().unwrap();
    let fpath = dir.path().join("float.onnx");
    write_model(&float, &fpath).unwrap();
    let calib = frames(CALIB, 100);
    let (q, report) = quantize_model(
        &float,
        &fpath,
        &calib,
        &QuantizeConfig::default(),
        &mut |_, _| {},
    )
    .unwrap();
    let qpath = dir.path().join("int8.onnx");
    write_model(&q, &qpath).unwrap();

    // Structure: every Conv and MatMul reads dequantised int8 weights and activations.
    let ops: HashMap<String, usize> = op_counts(&q).into_iter().collect();
    let convs = ops.get("Conv").copied().unwrap_or(0);
    let matmuls = ops.get("MatMul").copied().unwrap_or(0) + ops.get("Gemm").copied().unwrap_or(0);
    println!("int8 ops: {ops:?}");
    assert!(convs > 0);
    assert_eq!(report.quantized_weights, convs + matmuls);
    assert!(ops["QuantizeLinear"] >= report.quantized_activations);
    let g = q.graph.as_ref().unwrap();
    for n in g
        .node
        .iter()
        .filter(|n| n.op_type == "Conv" || n.op_type == "MatMul")
    {
        for i in &n.input[..2] {
            let producer = g.node.iter().find(|p| p.output.contains(i));
            assert_eq!(
                producer.map(|p| p.op_type.as_str()),
                Some("DequantizeLinear"),
                "{} input {i}",
                n.name
            );
        }
    }

    // Held-out frames from the same distribution as the calibration frames.
    let test: Vec<f32> = frames(TEST, 200).concat();
    let (fb, fp) = burn_outputs(&model, &test, TEST);
    let mut engines: Vec<Box<dyn Engine>> = vec![Box::new(TractEngine::open(&qpath, 2).unwrap())];
    match onnxruntime_library() {
        Ok(_) => engines.push(Box::new(OrtEngine::open(&qpath, 2).unwrap())),
        Err(e) => println!("skipped the ort-crate engine: {e}"),
    }
    let mut tract_int8 = None;
    for e in &mut engines {
        let o = e.infer(&test, TEST).unwrap();
        let b = flat_boxes(&o.boxes);
        let db = max_abs_diff(&b, &fb);
        let dp = max_abs_diff(&o.presence, &fp);
        println!("{} int8 vs float: box {db:.4}, presence {dp:.4}", e.name());
        assert!(db <= BOX_TOL, "{}: box {db}", e.name());
        assert!(dp <= PRESENCE_TOL, "{}: presence {dp}", e.name());
        // Quantisation changed the numbers (a no-op rewrite would give float to ~1e-6).
        assert!(db.max(dp) > 1e-4, "{}: int8 output equals float", e.name());
        if e.name() == "tract" {
            tract_int8 = Some((b, o.presence));
        }
    }
    let (tb, tp) = tract_int8.unwrap();

    let Some(py) = python() else { return };
    let calib_path = dir.path().join("calib.f32");
    write_f32(&calib_path, &calib.concat());
    let test_path = dir.path().join("test.f32");
    write_f32(&test_path, &test);
    let prefix = dir.path().join("ort_int8");
    let out = std::process::Command::new(&py)
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/peers/ort_quantize.py"
        ))
        .arg(&fpath)
        .arg(&calib_path)
        .arg(CALIB.to_string())
        .arg(&test_path)
        .arg(TEST.to_string())
        .arg(H.to_string())
        .arg(W.to_string())
        .arg(&prefix)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "onnxruntime quantiser failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let peer: HashMap<String, Vec<f64>> = serde_json::from_slice(&out.stdout).unwrap();
    // Weight scales: same formula on the same weights.
    for (name, ours) in &report.weight_scales {
        let theirs = peer
            .get(name)
            .unwrap_or_else(|| panic!("onnxruntime did not quantise weight {name}"));
        assert_eq!(theirs.len(), ours.len(), "{name}");
        for (a, b) in ours.iter().zip(theirs) {
            assert!(
                ((*a as f64) - b).abs() <= 1e-6 * b.abs().max(1e-12),
                "{name}: {a} vs {b}"
            );
        }
    }
    // Activation scales: same min/max calibration on the same frames.
    let mut matched = 0;
    for (name, lo, hi, scale, _) in &report.activation_params {
        if let Some(theirs) = peer.get(name) {
            matched += 1;
            let b = theirs[0];
            assert!(
                ((*scale as f64) - b).abs() <= 1e-4 * b.abs(),
                "{name}: our scale {scale} (range {lo}..{hi}) vs onnxruntime {b}"
            );
        }
    }
    println!(
        "activation scales matched onnxruntime's on {matched} of {} tensors",
        report.activation_params.len()
    );
    assert!(matched * 2 >= report.activation_params.len());
    // Outputs: both int8 models approximate the same float model.
    let ob = read_f32(&prefix.with_extension("box"));
    let op: Vec<f32> = read_f32(&prefix.with_extension("presence"))
        .chunks_exact(2)
        .map(|c| c[1])
        .collect();
    let db = max_abs_diff(&ob, &fb);
    let dp = max_abs_diff(&op, &fp);
    println!("onnxruntime's int8 vs float: box {db:.4}, presence {dp:.4}");
    let db = max_abs_diff(&tb, &ob);
    let dp = max_abs_diff(&tp, &op);
    println!("our int8 (tract) vs onnxruntime's int8: box {db:.4}, presence {dp:.4}");
    assert!(
        db <= BOX_TOL && dp <= PRESENCE_TOL,
        "box {db}, presence {dp}"
    );
}
