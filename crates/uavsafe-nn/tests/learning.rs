//! A real learning test: trained on synthetic frames (bright person-sized box, DVS edges, radar
//! column), the model must beat trivial baselines on held-out frames: its boxes must be closer to
//! the truth than the mean training box, and its presence output more accurate than always
//! answering the majority class.

use std::ops::ControlFlow;

use uavsafe_nn::{
    Curriculum, ModelConfig, SampleSource, SqueezeNetVersion, SyntheticSource, TrainConfig,
    Variant, heads::HeadConfig, predict, train,
};

fn l1(a: [f32; 4], b: [f32; 4]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f32>() / 4.0
}

#[test]
fn trained_model_beats_trivial_baselines_on_held_out_frames() {
    let (h, w) = (48, 64);
    let train_set = SyntheticSource {
        p_present: 0.6,
        ..SyntheticSource::new(192, h, w, 11)
    };
    let test_set = SyntheticSource::new(64, h, w, 12);
    let cfg = TrainConfig {
        model: ModelConfig {
            variant: Variant::CrossFusion,
            squeezenet: SqueezeNetVersion::V1_1,
            height: h,
            width: w,
            head: HeadConfig {
                reduce_channels: 8,
                hidden: 64,
            },
        },
        epochs_box: 8,
        epochs_presence: 6,
        batch_size: 16,
        learning_rate: 1e-3,
        seed: 1,
        curriculum: Curriculum::None,
        ..TrainConfig::paper(ModelConfig::paper())
    };
    let dir = tempfile::tempdir().unwrap();
    let report = train(&cfg, &train_set, None, dir.path(), "test", &mut |_| {
        ControlFlow::Continue(())
    })
    .unwrap();
    let model = uavsafe_nn::load_model(
        report.model_dir.as_deref().unwrap(),
        &uavsafe_nn::burn::tensor::Device::flex(),
    )
    .unwrap();

    let train_boxes: Vec<[f32; 4]> = (0..train_set.len)
        .map(|i| train_set.sample(i))
        .filter(|s| s.present)
        .map(|s| s.bbox)
        .collect();
    let mut mean = [0f32; 4];
    for b in &train_boxes {
        for k in 0..4 {
            mean[k] += b[k] / train_boxes.len() as f32;
        }
    }
    let test: Vec<_> = (0..test_set.len()).map(|i| test_set.sample(i)).collect();
    let preds = predict(&model, &test).unwrap();
    let present: Vec<usize> = (0..test.len()).filter(|&i| test[i].present).collect();
    let model_l1: f32 = present
        .iter()
        .map(|&i| l1(preds[i].bbox, test[i].bbox))
        .sum::<f32>()
        / present.len() as f32;
    let base_l1: f32 =
        present.iter().map(|&i| l1(mean, test[i].bbox)).sum::<f32>() / present.len() as f32;
    let correct = (0..test.len())
        .filter(|&i| (preds[i].score > 0.5) == test[i].present)
        .count();
    let accuracy = correct as f32 / test.len() as f32;
    let majority = present.len().max(test.len() - present.len()) as f32 / test.len() as f32;
    eprintln!(
        "box L1 {model_l1:.4} vs mean-box {base_l1:.4}; presence accuracy {accuracy:.3} vs majority {majority:.3}; losses {:?}",
        report
            .history
            .iter()
            .map(|e| e.train_loss)
            .collect::<Vec<_>>()
    );
    assert!(
        model_l1 < 0.7 * base_l1,
        "box L1 {model_l1} not clearly below the mean-box baseline {base_l1}"
    );
    assert!(
        accuracy > majority + 0.1,
        "presence accuracy {accuracy} vs majority {majority}"
    );
}
