//! burn's LibTorch backend (`--features tch`) against flex: the same weights give the same
//! predictions, and training takes the same steps up to float summation order. The rest of this
//! crate's tests run on tch too in such a build, since it is then the default backend.
#![cfg(feature = "tch")]

use std::ops::ControlFlow;

use uavsafe_nn::burn::tensor::Device;
use uavsafe_nn::{
    BackendKind, Curriculum, ModelConfig, Progress, SqueezeNetVersion, SyntheticSource,
    TrainConfig, Variant, VecSource, heads::HeadConfig, load_model, predict, train,
};

fn tiny(kind: BackendKind) -> TrainConfig {
    let mut cfg = TrainConfig {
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
        epochs_box: 1,
        epochs_presence: 1,
        batch_size: 4,
        learning_rate: 1e-3,
        seed: 11,
        curriculum: Curriculum::Saul,
        ..TrainConfig::paper(ModelConfig::paper())
    };
    cfg.backend.kind = kind;
    cfg
}

fn quiet(_: &Progress) -> ControlFlow<()> {
    ControlFlow::Continue(())
}

#[test]
fn tch_is_the_default_backend_of_a_tch_build() {
    assert_eq!(BackendKind::default(), BackendKind::Tch);
    assert_eq!(uavsafe_nn::DEFAULT_BACKEND, "tch");
}

#[test]
#[allow(deprecated)]
fn same_weights_give_the_same_predictions_as_flex() {
    let cfg = tiny(BackendKind::Tch).model;
    let data = SyntheticSource::new(3, 32, 40, 12);
    let samples: Vec<_> = (0..3).map(|i| data.sample(i)).collect();
    let on = |device: Device| predict(&cfg.init(5, &device).unwrap(), &samples).unwrap();
    let (flex, tch) = (on(Device::flex()), on(Device::libtorch()));
    for (a, b) in flex.iter().zip(&tch) {
        assert!((a.presence - b.presence).abs() < 1e-4, "{a:?} vs {b:?}");
        for (p, q) in a.bbox.iter().zip(&b.bbox) {
            assert!((p - q).abs() < 1e-4, "{a:?} vs {b:?}");
        }
    }
}

/// Both phases, one epoch each, from the same initial weights and batches: the trained weights
/// agree with flex's to 1e-3 of each tensor's largest value (the two backends sum in different
/// orders, and Adam's normalised steps amplify the smallest gradients' differences), and two tch
/// runs agree exactly.
#[test]
fn training_takes_the_steps_flex_takes_and_is_deterministic() {
    // 6 frames with a person and 2 without, so that both phases have something to learn.
    let with = |p_present, seed| SyntheticSource {
        p_present,
        ..SyntheticSource::new(8, 32, 40, seed)
    };
    let (some, none) = (with(1.0, 13), with(0.0, 14));
    let data = VecSource(
        (0..8)
            .map(|i| {
                if i < 6 {
                    some.sample(i)
                } else {
                    none.sample(i)
                }
            })
            .collect(),
    );
    let dirs: Vec<_> = (0..3).map(|_| tempfile::tempdir().unwrap()).collect();
    train(
        &tiny(BackendKind::Flex),
        &data,
        None,
        dirs[0].path(),
        "r",
        &mut quiet,
    )
    .unwrap();
    for d in &dirs[1..] {
        train(
            &tiny(BackendKind::Tch),
            &data,
            None,
            d.path(),
            "r",
            &mut quiet,
        )
        .unwrap();
    }
    let w: Vec<_> = dirs
        .iter()
        .map(|d| load_model(d.path(), &Device::flex()).unwrap().parameters())
        .collect();
    assert_eq!(w[1], w[2], "tch training is not deterministic");
    let fresh = tiny(BackendKind::Flex)
        .model
        .init(11, &Device::flex())
        .unwrap()
        .parameters();
    let mut moved = 0f32;
    for (((name, f), (_, t)), (_, init)) in w[0].iter().zip(&w[1]).zip(&fresh) {
        let scale = f.iter().fold(1e-3f32, |m, v| m.max(v.abs()));
        let worst = f.iter().zip(t).fold(0f32, |m, (p, q)| m.max((p - q).abs()));
        assert!(
            worst <= 1e-3 * scale,
            "{name}: max diff {worst} (scale {scale})"
        );
        moved = f
            .iter()
            .zip(init)
            .fold(moved, |m, (p, q)| m.max((p - q).abs()));
    }
    assert!(moved > 1e-4, "training did not move the weights");
}
