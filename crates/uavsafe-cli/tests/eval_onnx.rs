//! `uavsafe eval --onnx` path: an exported model scored on a simulated recording through tract
//! gives the same PR summary as the same weights through burn; calibration frames come out of
//! the same dataset at the model's input size. (Here, not in uavsafe-deploy, because it simulates
//! its data and deploy does not depend on the simulator.)

use uavsafe_deploy::engine::{BurnEngine, TractEngine};
use uavsafe_deploy::evaluate::evaluate_engine;
use uavsafe_deploy::export::export_model;
use uavsafe_deploy::onnx_io::write_model;
use uavsafe_deploy::quantize::calibration_frames;
use uavsafe_nn::burn::tensor::Device;
use uavsafe_nn::{ModelConfig, Variant};
use uavsafe_pipeline::SensorSet;

#[test]
fn onnx_in_tract_scores_like_burn_on_a_simulated_recording() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    uavsafe_sim::simulate_dataset(
        &uavsafe_sim::SimOptions {
            out: data.clone(),
            duration_s: 1.0,
            only: Some(vec!["f-aisles-1".into()]),
            calibration: false,
            threads: 1,
            ..Default::default()
        },
        &|_| {},
    )
    .unwrap();
    // 260/4 × 346/4, the quick experiment's tensor size.
    let cfg = ModelConfig {
        variant: Variant::CrossFusion,
        height: 65,
        width: 86,
        ..ModelConfig::paper()
    };
    let model = cfg.init(5, &Device::flex()).unwrap();
    let onnx = dir.path().join("m.onnx");
    write_model(&export_model(&model).unwrap().model, &onnx).unwrap();
    let sets = [SensorSet::All, SensorSet::RgbFault];
    let scratch = dir.path().join("scratch");
    // The burn model itself as the pipeline's Predictor: the path of `eval --model` and the
    // experiment runner, through the same loop.
    let mut net = model.clone();
    let c = uavsafe_pipeline::evaluate(&mut net, "model", &data, None, &sets, &scratch).unwrap();
    let mut burn = BurnEngine::from_model(model, Device::flex());
    let a = evaluate_engine(&mut burn, "burn", &data, None, &sets, &scratch).unwrap();
    let mut tract = TractEngine::open(&onnx, 1).unwrap();
    let b = evaluate_engine(&mut tract, "tract", &data, None, &sets, &scratch).unwrap();
    assert!(a.frames > 10, "{} frames", a.frames);
    assert_eq!(a.frames, b.frames);
    assert_eq!(a.recordings, vec!["f-aisles-1".to_string()]);
    for k in ["all", "rgb_fault"] {
        let (x, y) = (&a.sensors[k], &b.sensors[k]);
        assert!(
            (x.average_precision - y.average_precision).abs() < 1e-3,
            "{k}: AP {} vs {}",
            x.average_precision,
            y.average_precision
        );
        assert!((x.peak_f1.f1 - y.peak_f1.f1).abs() < 1e-3, "{k}");
        let z = &c.sensors[k];
        assert_eq!(
            x.average_precision, z.average_precision,
            "{k}: engine vs model"
        );
        assert_eq!(x.peak_f1.f1, z.peak_f1.f1, "{k}: engine vs model");
    }
    assert_eq!(a.frames, c.frames);

    let frames = calibration_frames(&data, None, 65, 86, 8, &scratch, &mut |_, _| {}).unwrap();
    assert_eq!(frames.len(), 8);
    assert!(frames.iter().all(|f| f.len() == 6 * 65 * 86));
    // Spread over the recording: not eight copies of one frame.
    assert_ne!(frames[0], frames[7]);
}
