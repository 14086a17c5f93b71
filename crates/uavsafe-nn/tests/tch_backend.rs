//! burn's LibTorch backend (`--features tch`) against flex: the same weights give the same
//! predictions, and training takes the same steps up to float summation order. The rest of this
//! crate's tests run on tch too in such a build, since it is then the default backend.
#![cfg(feature = "tch")]

mod common;

use common::{assert_each_tensor_close, quiet};
use uavsafe_nn::burn::tensor::Device;
use uavsafe_nn::{
    BackendKind, SyntheticSource, TrainConfig, VecSource, load_model, predict, train,
};

/// [`common::tiny`] with one epoch per phase, on `kind`.
fn tiny(kind: BackendKind) -> TrainConfig {
    let mut cfg = common::tiny(11);
    cfg.epochs_box = 1;
    cfg.backend.kind = kind;
    cfg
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
        assert!((a.score - b.score).abs() < 1e-4, "{a:?} vs {b:?}");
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
    assert_each_tensor_close(&w[0], &w[1], 1e-3);
    let mut moved = 0f32;
    for ((_, f), (_, init)) in w[0].iter().zip(&fresh) {
        moved = f
            .iter()
            .zip(init)
            .fold(moved, |m, (p, q)| m.max((p - q).abs()));
    }
    assert!(moved > 1e-4, "training did not move the weights");
}
