//! Training end to end on synthetic data: checkpoints, resume, determinism, freezing, learning.

use std::ops::ControlFlow;
use std::path::Path;

mod common;

use common::{assert_each_tensor_close, quiet, tiny};
use uavsafe_nn::burn::tensor::Device;
use uavsafe_nn::{
    Phase, Progress, Selection, SyntheticSource, Variant, VecSource, load_model,
    load_model_with_state, predict, resume, train,
};

fn weights(dir: &Path) -> Vec<(String, Vec<f32>)> {
    load_model(dir, &Device::flex()).unwrap().parameters()
}

#[test]
fn resumed_run_equals_unbroken_run_bit_for_bit() {
    let data = SyntheticSource::new(12, 32, 40, 1);
    let cfg = tiny(7);
    let a = tempfile::tempdir().unwrap();
    let full = train(&cfg, &data, Some(&data), a.path(), "rev-a", &mut quiet).unwrap();
    assert_eq!(full.history.len(), 3);

    // Stop after the first epoch (mid phase 1, with Adam state to carry), then resume.
    let b = tempfile::tempdir().unwrap();
    let mut seen = 0;
    let mut stop_after_one = |p: &Progress| {
        if let Progress::Epoch(_) = p {
            seen += 1;
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(())
    };
    let part = train(
        &cfg,
        &data,
        Some(&data),
        b.path(),
        "rev-a",
        &mut stop_after_one,
    )
    .unwrap();
    assert_eq!(seen, 1);
    assert!(part.model_dir.is_none());
    assert_eq!(
        part.checkpoint.as_deref(),
        Some(b.path().join("checkpoints/box-0001").as_path())
    );
    let rest = resume(b.path(), &data, Some(&data), &mut quiet).unwrap();
    assert_eq!(rest.history, full.history);
    assert_eq!(weights(b.path()), weights(a.path()));
    let csv_a = std::fs::read_to_string(a.path().join("losses.csv")).unwrap();
    let csv_b = std::fs::read_to_string(b.path().join("losses.csv")).unwrap();
    assert_eq!(csv_a, csv_b);
    assert_eq!(csv_a.lines().count(), 4, "{csv_a}");
    assert!(csv_a.lines().nth(3).unwrap().starts_with("presence,0,"));
}

#[test]
fn same_seed_same_weights_other_seed_other_weights() {
    let data = SyntheticSource::new(8, 32, 40, 2);
    let mut cfg = tiny(3);
    cfg.epochs_box = 1;
    cfg.epochs_presence = 0;
    let dirs: Vec<_> = (0..3).map(|_| tempfile::tempdir().unwrap()).collect();
    train(&cfg, &data, None, dirs[0].path(), "r", &mut quiet).unwrap();
    train(&cfg, &data, None, dirs[1].path(), "r", &mut quiet).unwrap();
    cfg.seed = 4;
    train(&cfg, &data, None, dirs[2].path(), "r", &mut quiet).unwrap();
    let w: Vec<_> = dirs.iter().map(|d| weights(d.path())).collect();
    assert_eq!(w[0], w[1]);
    assert_ne!(w[0], w[2]);
}

#[test]
fn phase_two_changes_only_the_presence_head() {
    let data = SyntheticSource::new(8, 32, 40, 3);
    let cfg = tiny(5);
    let dir = tempfile::tempdir().unwrap();
    let mut stop_at_phase_end = |p: &Progress| match p {
        Progress::Epoch(e) if e.phase == Phase::Box && e.epoch == 1 => ControlFlow::Break(()),
        _ => ControlFlow::Continue(()),
    };
    train(&cfg, &data, None, dir.path(), "r", &mut stop_at_phase_end).unwrap();
    let after_box = weights(&dir.path().join("checkpoints/box-0002"));
    let report = resume(dir.path(), &data, None, &mut quiet).unwrap();
    assert_eq!(report.history.last().unwrap().phase, Phase::Presence);
    assert!(report.history.last().unwrap().steps > 0);
    let after_presence = weights(report.model_dir.as_deref().unwrap());
    assert_eq!(after_box.len(), after_presence.len());
    let mut presence_changed = false;
    for ((name, a), (name2, b)) in after_box.iter().zip(&after_presence) {
        assert_eq!(name, name2);
        if name.starts_with("presence_head") {
            presence_changed |= a != b;
        } else {
            assert_eq!(a, b, "{name} changed in phase 2");
        }
    }
    assert!(presence_changed, "phase 2 did not train the presence head");
}

#[test]
fn checkpoint_records_the_run_and_refuses_to_overwrite() {
    let data = SyntheticSource::new(8, 32, 40, 4);
    let mut cfg = tiny(9);
    cfg.epochs_box = 1;
    cfg.epochs_presence = 1;
    let dir = tempfile::tempdir().unwrap();
    let report = train(&cfg, &data, None, dir.path(), "abc123", &mut quiet).unwrap();
    let (model, state) = load_model_with_state(dir.path(), &Device::flex()).unwrap();
    assert_eq!(state.revision, "abc123");
    assert_eq!(state.seed, 9);
    assert_eq!(state.config, cfg);
    assert_eq!((state.phase, state.epochs_done), (Phase::Presence, 1));
    assert_eq!(state.history, report.history);
    let ckpt = report.checkpoint.unwrap();
    assert!(ckpt.join("optimizer.bpk").exists());
    // Only the newest checkpoint is kept, and no temporary is left behind.
    let names: Vec<_> = std::fs::read_dir(dir.path().join("checkpoints"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
    assert!(names.contains(&"presence-0001".to_string()) && names.contains(&"latest".to_string()));
    let preds = predict(&model, &[data.sample(0), data.sample(1)]).unwrap();
    assert_eq!(preds.len(), 2);
    assert!(
        preds
            .iter()
            .all(|p| (0.0..=1.0).contains(&p.score)
                && p.bbox.iter().all(|v| (0.0..=1.0).contains(v)))
    );

    let err = train(&cfg, &data, None, dir.path(), "abc123", &mut quiet)
        .unwrap_err()
        .to_string();
    assert!(err.contains("already holds a run"), "{err}");
    std::fs::write(ckpt.join("state.json"), "{ not json").unwrap();
    let err = resume(dir.path(), &data, None, &mut quiet).unwrap_err();
    // The message names the file; the parser's error, its source(), names the line.
    let cause = std::error::Error::source(&err).map(|c| c.to_string());
    assert!(err.to_string().contains("state.json"), "{err}");
    assert!(
        cause.as_ref().is_some_and(|c| c.contains("line 1")),
        "{cause:?}"
    );
}

#[test]
fn bad_samples_are_reported_with_their_index() {
    let mut samples: Vec<_> = (0..4)
        .map(|i| SyntheticSource::new(4, 32, 40, 5).sample(i))
        .collect();
    samples[2].tensor.truncate(100);
    samples[2].present = true;
    let src = VecSource(samples);
    let dir = tempfile::tempdir().unwrap();
    let err = train(&tiny(1), &src, None, dir.path(), "r", &mut quiet)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("sample 2") && err.contains("100 values"),
        "{err}"
    );
}

/// Data parallelism over two (CPU) replicas: phase 2's loss is a mean over samples, so splitting
/// each batch in two and summing the share-weighted gradients takes the steps a single device
/// takes, up to float summation order; the frozen layers stay frozen on the replicas.
#[test]
fn data_parallel_presence_phase_matches_one_device() {
    let data = SyntheticSource::new(10, 32, 40, 6);
    let mut cfg = tiny(9);
    cfg.epochs_box = 0;
    cfg.epochs_presence = 2;
    let one = tempfile::tempdir().unwrap();
    train(&cfg, &data, None, one.path(), "r", &mut quiet).unwrap();
    cfg.backend.data_parallel = 2;
    let two = tempfile::tempdir().unwrap();
    train(&cfg, &data, None, two.path(), "r", &mut quiet).unwrap();
    let again = tempfile::tempdir().unwrap();
    train(&cfg, &data, None, again.path(), "r", &mut quiet).unwrap();
    let (a, b) = (weights(one.path()), weights(two.path()));
    assert_eq!(
        b,
        weights(again.path()),
        "data-parallel training is not deterministic"
    );
    let mut head_moved = 0f32;
    assert_each_tensor_close(&a, &b, 1e-3);
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        if !name.starts_with("presence_head") {
            assert_eq!(x, y, "{name} changed in phase 2");
        }
    }
    // The presence head moved from its initial weights (the phase trained something).
    let fresh = cfg
        .model
        .init(cfg.seed, &Device::flex())
        .unwrap()
        .parameters();
    for ((name, x), (_, y)) in fresh.iter().zip(&b) {
        if name.starts_with("presence_head") {
            head_moved = x
                .iter()
                .zip(y)
                .fold(head_moved, |m, (p, q)| m.max((p - q).abs()));
        }
    }
    assert!(head_moved > 1e-4, "the presence head did not train");
}

/// A box phase over frames that never show a person has nothing to learn from: a clear error before
/// any step, not an epoch whose mean loss is NaN (which no checkpoint could store).
#[test]
fn a_box_phase_without_a_person_is_a_clear_error() {
    let data = SyntheticSource {
        p_present: 0.0,
        ..SyntheticSource::new(6, 32, 40, 8)
    };
    let dir = tempfile::tempdir().unwrap();
    let err = train(&tiny(1), &data, None, dir.path(), "r", &mut quiet)
        .unwrap_err()
        .to_string();
    assert!(err.contains("no training sample with a person"), "{err}");
}

#[test]
fn validation_keeps_the_best_epoch_of_each_phase() {
    let data = SyntheticSource::new(16, 32, 40, 4);
    let val = SyntheticSource::new(8, 32, 40, 9);
    let mut cfg = tiny(2);
    cfg.epochs_box = 4;
    cfg.epochs_presence = 2;
    let dir = tempfile::tempdir().unwrap();
    let report = train(&cfg, &data, Some(&val), dir.path(), "r", &mut quiet).unwrap();
    let h = &report.history;
    assert!(
        h.iter()
            .all(|e| e.val_loss.is_some() && e.val_box_hits.is_some())
    );
    assert!(
        h.iter()
            .filter(|e| e.phase == Phase::Box)
            .all(|e| e.val_peak_f1.is_none())
    );
    assert!(
        h.iter()
            .filter(|e| e.phase == Phase::Presence)
            .all(|e| e.val_peak_f1.is_some())
    );
    // The kept epoch is the first one with the phase's best validation score.
    let best = |phase: Phase, f: fn(&uavsafe_nn::EpochLoss) -> f32| {
        let es: Vec<_> = h.iter().filter(|e| e.phase == phase).collect();
        let top = es.iter().map(|e| f(e)).fold(f32::MIN, f32::max);
        es.iter().find(|e| f(e) == top).unwrap().epoch
    };
    let model_dir = report.model_dir.unwrap();
    let (_, state) = load_model_with_state(&model_dir, &Device::flex()).unwrap();
    assert_eq!(
        state.selected,
        [
            Some(best(Phase::Box, |e| e.val_box_hits.unwrap())),
            Some(best(Phase::Presence, |e| e.val_peak_f1.unwrap())),
        ]
    );
    // The final model is the kept presence epoch, whose backbone and box head are the kept box
    // epoch's (phase 2 starts from it and trains only the presence head).
    let fin = weights(&model_dir);
    assert_eq!(fin, weights(&dir.path().join("best-presence")));
    for ((name, a), (_, b)) in fin.iter().zip(&weights(&dir.path().join("best-box"))) {
        if !name.starts_with("presence_head") {
            assert_eq!(a, b, "{name} is not the kept box epoch's");
        }
    }
    let csv = std::fs::read_to_string(dir.path().join("losses.csv")).unwrap();
    assert!(csv.starts_with(
        "phase,epoch,train_loss,val_loss,val_box_hits,val_peak_f1,steps,val_rgb_fault\n"
    ));
}

#[test]
fn an_rgb_fault_validation_score_is_kept_for_fusion_and_can_pick_the_epoch() {
    let data = SyntheticSource::new(16, 32, 40, 4);
    let val = SyntheticSource::new(8, 32, 40, 9);
    let mut cfg = tiny(5);
    cfg.epochs_box = 4;
    cfg.epochs_presence = 2;
    cfg.selection = Selection::AllAndRgbFault;
    let dir = tempfile::tempdir().unwrap();
    let report = train(&cfg, &data, Some(&val), dir.path(), "r", &mut quiet).unwrap();
    let h = &report.history;
    assert!(h.iter().all(|e| e.val_rgb_fault.is_some()));
    // The kept epoch is the first with the best mean of the two scores.
    let best = |phase: Phase| {
        let score = |e: &uavsafe_nn::EpochLoss| {
            let all = match phase {
                Phase::Box => e.val_box_hits.unwrap(),
                Phase::Presence => e.val_peak_f1.unwrap(),
            };
            0.5 * (all + e.val_rgb_fault.unwrap())
        };
        let es: Vec<_> = h.iter().filter(|e| e.phase == phase).collect();
        let top = es.iter().map(|e| score(e)).fold(f32::MIN, f32::max);
        es.iter().find(|e| score(e) == top).unwrap().epoch
    };
    let (_, state) = load_model_with_state(&report.model_dir.unwrap(), &Device::flex()).unwrap();
    assert_eq!(
        state.selected,
        [Some(best(Phase::Box)), Some(best(Phase::Presence))]
    );

    // A network that reads no other sensor than RGB has no such score.
    let mut rgb = tiny(5);
    rgb.model.variant = Variant::RgbOnly;
    rgb.epochs_box = 1;
    let dir = tempfile::tempdir().unwrap();
    let report = train(&rgb, &data, Some(&val), dir.path(), "r", &mut quiet).unwrap();
    assert!(report.history.iter().all(|e| e.val_rgb_fault.is_none()));

    // A fusion run warm-started from it trains; one whose source is missing is refused, naming
    // the folder.
    let mut fused = tiny(5);
    fused.epochs_box = 1;
    fused.warm_start = Some(dir.path().join("model"));
    let out = tempfile::tempdir().unwrap();
    train(&fused, &data, Some(&val), out.path(), "r", &mut quiet).unwrap();
    fused.warm_start = Some(dir.path().join("nowhere"));
    let out = tempfile::tempdir().unwrap();
    let err = train(&fused, &data, Some(&val), out.path(), "r", &mut quiet)
        .unwrap_err()
        .to_string();
    assert!(err.contains("nowhere"), "{err}");
    assert!(
        !out.path().join("config.toml").exists(),
        "a refused warm start wrote into the run folder"
    );
}
