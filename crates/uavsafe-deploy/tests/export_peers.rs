//! The exported ONNX file run by tract, by onnxruntime through `ort`, and by the Python
//! onnxruntime (an independent peer) gives burn's outputs within 1e-4, for every variant.

mod common;

use common::*;
use uavsafe_deploy::engine::{Engine, OrtEngine, TractEngine, onnxruntime_library};
use uavsafe_deploy::export::export_model;
use uavsafe_deploy::onnx_io::write_model;
use uavsafe_nn::Variant;

const TOL: f32 = 1e-4;
const BATCH: usize = 4;

#[test]
fn exported_cross_fusion_matches_burn_in_tract_ort_and_python_ort() {
    let input = inputs(BATCH, 11);
    let model = spread_presence(model(Variant::CrossFusion, 7), &input, BATCH);
    let report = export_model(&model).unwrap();
    println!(
        "dynamic batch: {} ({:?}); ops: {:?}",
        report.dynamic_batch, report.dynamic_error, report.op_counts
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.onnx");
    write_model(&report.model, &path).unwrap();

    let (b_ref, p_ref) = burn_outputs(&model, &input, BATCH);
    // The fixture must exercise presence: probabilities spread out, not all near 0.5.
    let spread = p_ref.iter().cloned().fold(f32::MIN, f32::max)
        - p_ref.iter().cloned().fold(f32::MAX, f32::min);
    assert!(spread > 0.2, "presence barely varies: {p_ref:?}");
    assert!(p_ref.iter().any(|p| (p - 0.5).abs() > 0.2), "{p_ref:?}");

    let mut tract = TractEngine::open(&path, 2).unwrap();
    assert_eq!(tract.input_dims(), (H, W));
    let t = tract.infer(&input, BATCH).unwrap();
    let db = max_abs_diff(&flat_boxes(&t.boxes), &b_ref);
    let dp = max_abs_diff(&t.presence, &p_ref);
    println!("tract: box {db:.2e}, presence {dp:.2e}");
    assert!(db <= TOL && dp <= TOL, "tract: box {db}, presence {dp}");

    match onnxruntime_library() {
        Ok(_) => {
            let mut ort = OrtEngine::open(&path, 2).unwrap();
            let o = ort.infer(&input, BATCH).unwrap();
            let db = max_abs_diff(&flat_boxes(&o.boxes), &b_ref);
            let dp = max_abs_diff(&o.presence, &p_ref);
            println!("ort crate: box {db:.2e}, presence {dp:.2e}");
            assert!(db <= TOL && dp <= TOL, "ort: box {db}, presence {dp}");
        }
        Err(e) => println!("skipped the ort-crate engine: {e}"),
    }

    if let Some(py) = python() {
        let n = if report.dynamic_batch { BATCH } else { 1 };
        let (b, p) = python_ort(&py, &path, &input[..n * 6 * H * W], n);
        assert_eq!(b.len(), n * 4);
        assert_eq!(p.len(), n * 2);
        // Softmax outputs: the two probabilities of a sample sum to one.
        for pair in p.chunks_exact(2) {
            assert!((pair[0] + pair[1] - 1.0).abs() < 1e-5, "{pair:?}");
        }
        let p1: Vec<f32> = p.chunks_exact(2).map(|c| c[1]).collect();
        let db = max_abs_diff(&b, &b_ref[..n * 4]);
        let dp = max_abs_diff(&p1, &p_ref[..n]);
        println!("python onnxruntime: box {db:.2e}, presence {dp:.2e}");
        assert!(
            db <= TOL && dp <= TOL,
            "python ort: box {db}, presence {dp}"
        );
    }
}

#[test]
fn every_variant_exports_and_matches_burn_in_tract() {
    for variant in [
        Variant::EarlyFusion,
        Variant::RgbOnly,
        Variant::DvsOnly,
        Variant::CrossFusion,
    ] {
        let model = model(variant, 3);
        let report =
            export_model(&model).unwrap_or_else(|e| panic!("{variant:?} does not export: {e}"));
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.onnx");
        write_model(&report.model, &path).unwrap();
        let input = inputs(2, 5);
        let (b_ref, p_ref) = burn_outputs(&model, &input, 2);
        let mut tract = TractEngine::open(&path, 1).unwrap();
        let t = tract.infer(&input, 2).unwrap();
        let db = max_abs_diff(&flat_boxes(&t.boxes), &b_ref);
        let dp = max_abs_diff(&t.presence, &p_ref);
        println!("{variant:?}: box {db:.2e}, presence {dp:.2e}");
        assert!(
            db <= TOL && dp <= TOL,
            "{variant:?}: box {db}, presence {dp}"
        );
    }
}
