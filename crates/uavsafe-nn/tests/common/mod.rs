//! What the integration tests of training share: a tiny configuration, a silent progress callback,
//! and a per-tensor comparison of trained weights.
#![allow(dead_code)] // each test crate uses its own part

use std::ops::ControlFlow;

use uavsafe_nn::{
    Curriculum, ModelConfig, Progress, SqueezeNetVersion, TrainConfig, Variant, heads::HeadConfig,
};

/// A 32×40 cross-fusion SqueezeNet 1.1 with small heads: 2 + 1 epochs, batch 4, lr 1e-3, SAUL.
pub fn tiny(seed: u64) -> TrainConfig {
    TrainConfig {
        model: ModelConfig {
            variant: Variant::CrossFusion,
            squeezenet: SqueezeNetVersion::V1_1,
            height: 32,
            width: 40,
            head: HeadConfig {
                reduce_channels: 8,
                hidden: 16,
            },
        },
        epochs_box: 2,
        epochs_presence: 1,
        batch_size: 4,
        learning_rate: 1e-3,
        seed,
        curriculum: Curriculum::Saul,
        ..TrainConfig::paper(ModelConfig::paper())
    }
}

/// A progress callback that never stops the run.
pub fn quiet(_: &Progress) -> ControlFlow<()> {
    ControlFlow::Continue(())
}

/// Asserts that every tensor of `b` is within `rel` of each tensor's largest value in `a` (at least
/// 1e-3), names in the same order: the same training up to float summation order.
pub fn assert_each_tensor_close(a: &[(String, Vec<f32>)], b: &[(String, Vec<f32>)], rel: f32) {
    assert_eq!(a.len(), b.len());
    for ((name, x), (name_b, y)) in a.iter().zip(b) {
        assert_eq!(name, name_b);
        let scale = x.iter().fold(1e-3f32, |m, v| m.max(v.abs()));
        let worst = x.iter().zip(y).fold(0f32, |m, (p, q)| m.max((p - q).abs()));
        assert!(
            worst <= rel * scale,
            "{name}: max diff {worst} (scale {scale})"
        );
    }
}
