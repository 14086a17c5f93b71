//! Data-parallel training steps over several devices of one backend: burn-train's `MultiDevice`
//! strategy with the optimizer on the main device (`MultiDeviceOptim::OptimMainDevice`), for our
//! own training loop.
//!
//! Each batch is cut into contiguous shards, one per device, whose sizes differ by at most one.
//! Every device runs forward and backward on its shard in its own thread, on a fork of the model;
//! the gradients are moved to the main device (the first) and summed, and the optimizer steps once
//! there. Each shard's loss is weighted by its share of the batch, so for a loss that is a mean
//! over samples (the presence cross-entropy) the summed gradient is the full-batch gradient. The
//! berHu box loss sets its threshold `c` from the largest residual *of its shard*, as PyTorch's
//! DistributedDataParallel would, so phase 1 differs slightly from single-device training.

use burn::module::Module;
use burn::optim::{GradientsAccumulator, GradientsParams};
use burn::tensor::{Device, Tensor};

use crate::error::{NnError, Result};
use crate::model::Model;
use crate::sample::TrainSample;
use crate::train::input_tensor;

/// Sizes of `n_devices` contiguous shards of `n` samples, larger ones first; empty shards are
/// dropped (a batch smaller than the device count uses fewer devices).
pub fn shard_sizes(n: usize, n_devices: usize) -> Vec<usize> {
    let d = n_devices.max(1);
    (0..d)
        .map(|i| n / d + usize::from(i < n % d))
        .filter(|&s| s > 0)
        .collect()
}

/// Loss value and gradients of `samples` (input `buf`) on `device`, the loss scaled by `weight`.
fn local_gradients<F>(
    model: &Model,
    device: &Device,
    buf: Vec<f32>,
    samples: &[TrainSample],
    (h, w): (usize, usize),
    loss: &F,
    weight: f32,
) -> Result<(f64, GradientsParams)>
where
    F: Fn(&Model, Tensor<4>, &[TrainSample]) -> Tensor<1>,
{
    let x = input_tensor(buf, samples.len(), h, w, device);
    let l = loss(model, x, samples).mul_scalar(weight);
    let value = crate::train::scalar(l.clone())?;
    Ok((value, GradientsParams::from_grads(l.backward(), model)))
}

/// One training step's loss value (batch-weighted) and gradients on `devices[0]`. `buf` is the
/// `[N, 6, H, W]` input of `samples` (after modality dropout); `loss` is the per-shard loss (a
/// mean over the shard's samples). With one device this is the plain single-device step.
pub(crate) fn gradients<F>(
    model: &Model,
    devices: &[Device],
    buf: Vec<f32>,
    samples: &[TrainSample],
    hw: (usize, usize),
    loss: &F,
) -> Result<(f64, GradientsParams)>
where
    F: Fn(&Model, Tensor<4>, &[TrainSample]) -> Tensor<1> + Sync,
{
    let main = match devices {
        [] => return Err(NnError::Config("training step without devices".into())),
        [only] => return local_gradients(model, only, buf, samples, hw, loss, 1.0),
        [main, ..] => main,
    };
    let n = samples.len();
    let per = buf.len() / n.max(1);
    let sizes = shard_sizes(n, devices.len());
    let mut jobs = Vec::with_capacity(sizes.len());
    let mut start = 0;
    for (size, device) in sizes.iter().zip(devices) {
        let end = start + size;
        jobs.push((
            model.clone().fork(device),
            device,
            buf[start * per..end * per].to_vec(),
            &samples[start..end],
            *size as f32 / n as f32,
        ));
        start = end;
    }
    let outputs: Vec<std::thread::Result<Result<(f64, GradientsParams)>>> =
        std::thread::scope(|s| {
            let handles: Vec<_> = jobs
                .into_iter()
                .map(|(replica, device, shard, shard_samples, weight)| {
                    s.spawn(move || {
                        let (value, grads) = local_gradients(
                            &replica,
                            device,
                            shard,
                            shard_samples,
                            hw,
                            loss,
                            weight,
                        )?;
                        Ok((value, grads.to_device(main, &replica)))
                    })
                })
                .collect();
            handles.into_iter().map(|h| h.join()).collect()
        });
    let mut acc = GradientsAccumulator::<Model>::new();
    let mut total = 0.0;
    for (i, out) in outputs.into_iter().enumerate() {
        let (value, grads) = out.map_err(|p| {
            NnError::Tensor(format!(
                "data-parallel worker on device {i} failed: {}",
                panic_message(&*p)
            ))
        })??;
        total += value;
        acc.accumulate(model, grads);
    }
    Ok((total, acc.grads()))
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "panic".into())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::berhu::presence_cross_entropy;
    use crate::model::ModelConfig;
    use crate::train::stack;
    use burn::module::{ModuleVisitor, Param};

    #[test]
    fn shards_cover_the_batch_and_differ_by_at_most_one() {
        assert_eq!(shard_sizes(16, 2), vec![8, 8]);
        assert_eq!(shard_sizes(7, 3), vec![3, 2, 2]);
        assert_eq!(shard_sizes(2, 4), vec![1, 1]);
        for n in 1..40 {
            for d in 1..6 {
                let s = shard_sizes(n, d);
                assert_eq!(s.iter().sum::<usize>(), n);
                assert!(s.iter().max().unwrap() - s.iter().min().unwrap() <= 1);
            }
        }
    }

    /// Collects every gradient of a module's parameters, in visiting order.
    struct Collect<'a> {
        grads: &'a GradientsParams,
        out: Vec<f32>,
    }

    impl ModuleVisitor for Collect<'_> {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            if let Some(g) = self.grads.get::<D>(param.id) {
                self.out
                    .extend(g.into_data().convert::<f32>().try_to_vec::<f32>().unwrap());
            }
        }
    }

    fn flat(model: &Model, grads: &GradientsParams) -> Vec<f32> {
        let mut c = Collect {
            grads,
            out: Vec::new(),
        };
        model.visit(&mut c);
        c.out
    }

    /// The gradient is linear in the per-sample losses: for a mean loss, the share-weighted sum
    /// of the shard gradients is the full-batch gradient (up to float summation order).
    #[test]
    fn sharded_gradient_of_a_mean_loss_is_the_full_batch_gradient() {
        let (h, w) = (32, 40);
        let device = Device::flex().autodiff();
        let cfg = ModelConfig {
            height: h,
            width: w,
            ..ModelConfig::paper()
        };
        let model = cfg.init(3, &device).unwrap();
        let samples: Vec<TrainSample> = (0..5)
            .map(|i| {
                let tensor = (0..6 * h * w)
                    .map(|k| ((k * 7 + i * 131) % 97) as f32 / 97.0)
                    .collect();
                TrainSample {
                    tensor,
                    height: h,
                    width: w,
                    present: i % 2 == 0,
                    bbox: [0.4, 0.4, 0.6, 0.7],
                }
            })
            .collect();
        let loss = |m: &Model, x: Tensor<4>, s: &[TrainSample]| {
            let present: Vec<bool> = s.iter().map(|s| s.present).collect();
            presence_cross_entropy(m.presence_head.forward(m.features(x)), &present)
        };
        let buf = stack(&samples);
        let (v1, g1) = gradients(
            &model,
            std::slice::from_ref(&device),
            buf.clone(),
            &samples,
            (h, w),
            &loss,
        )
        .unwrap();
        let devices = vec![device.clone(), device.clone()];
        let (v2, g2) = gradients(&model, &devices, buf, &samples, (h, w), &loss).unwrap();
        assert!((v1 - v2).abs() <= 1e-5 * v1.abs().max(1.0), "{v1} vs {v2}");
        let (a, b) = (flat(&model, &g1), flat(&model, &g2));
        assert_eq!(a.len(), b.len());
        assert!(!a.is_empty());
        let scale = a.iter().fold(0f32, |m, v| m.max(v.abs()));
        assert!(
            scale > 0.0,
            "the loss has no gradient: the test would check nothing"
        );
        let worst = a
            .iter()
            .zip(&b)
            .fold(0f32, |m, (x, y)| m.max((x - y).abs()));
        assert!(worst <= 1e-4 * scale, "max diff {worst} of max |g| {scale}");
    }
}
