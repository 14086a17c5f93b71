//! The berHu (reverse Huber) box loss of eq. 10–11 and the presence cross-entropy.
//!
//! berHu(e) = |e| where |e| ≤ c, else (e² + c²) / (2c), with the adaptive threshold
//! c = 0.2 · max_i |b̂_i − b_i|. The paper takes the max over "the elements of the bounding box
//! coordinate vector"; following the berHu paper it cites (Laina et al. 2016, where the max runs over
//! all pixels of all images in the batch), the max here runs over all 4 coordinates of all present
//! samples in the batch: one c per batch. c is a constant for the gradient (detached). When every
//! error is 0, c = 0 and the loss is 0; the division is guarded so no NaN appears.

use burn::tensor::activation::log_softmax;
use burn::tensor::{Int, Tensor, TensorData};

/// Fraction of the largest error that sets c (eq. 11).
pub const BERHU_FRACTION: f32 = 0.2;

/// Mean berHu loss over the rows of `pred` and `target` (`[N, 4]`), scalar `[1]`.
/// Callers pass present samples only.
pub fn berhu(pred: Tensor<2>, target: Tensor<2>) -> Tensor<1> {
    let e = (pred - target).abs();
    let c = e.clone().detach().max().mul_scalar(BERHU_FRACTION); // [1]
    let c2 = c.clone().clamp_min(f32::MIN_POSITIVE).unsqueeze::<2>(); // [1, 1], guarded
    let quad = (e.clone().powi_scalar(2) + c2.clone().powi_scalar(2)) / c2.clone().mul_scalar(2.0);
    let linear_part = e.clone().lower_equal(c2);
    quad.mask_where(linear_part, e).mean()
}

/// Rows of `x` whose `present` flag is set; `None` if there is none.
pub fn present_rows(x: Tensor<2>, present: &[bool]) -> Option<Tensor<2>> {
    let idx: Vec<i64> = (0..present.len())
        .filter(|&i| present[i])
        .map(|i| i as i64)
        .collect();
    if idx.is_empty() {
        return None;
    }
    let device = x.device();
    let n = idx.len();
    let idx = Tensor::<1, Int>::from_data(TensorData::new(idx, [n]), &device);
    Some(x.select(0, idx))
}

/// Mean cross-entropy of `[N, 2]` logits against the classes (0 = absent, 1 = present), `[1]`.
pub fn presence_cross_entropy(logits: Tensor<2>, present: &[bool]) -> Tensor<1> {
    let n = present.len();
    let device = logits.device();
    let labels: Vec<i64> = present.iter().map(|&p| p as i64).collect();
    let labels = Tensor::<1, Int>::from_data(TensorData::new(labels, [n]), &device).reshape([n, 1]);
    let logp = log_softmax(logits, 1).gather(1, labels);
    logp.mean().neg()
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Device;

    fn t2(v: &[f32], n: usize) -> Tensor<2> {
        Tensor::from_data(
            TensorData::new(v.to_vec(), [n, v.len() / n]),
            &Device::flex(),
        )
    }

    fn scalar(t: Tensor<1>) -> f32 {
        t.into_data().try_to_vec::<f32>().unwrap()[0]
    }

    fn reference(errors: &[f32]) -> f32 {
        let c = 0.2 * errors.iter().fold(0f32, |m, e| m.max(e.abs()));
        let l: f32 = errors
            .iter()
            .map(|e| {
                if e.abs() <= c {
                    e.abs()
                } else {
                    (e * e + c * c) / (2.0 * c)
                }
            })
            .sum();
        l / errors.len() as f32
    }

    #[test]
    fn matches_the_definition_with_the_batch_max() {
        let pred = [0.1, 0.2, 0.3, 0.4, 0.5, 0.5, 0.5, 0.5];
        let target = [0.1, 0.25, 0.0, 0.9, 0.45, 0.5, 0.6, 0.1];
        let errors: Vec<f32> = pred.iter().zip(target).map(|(p, t)| p - t).collect();
        let got = scalar(berhu(t2(&pred, 2), t2(&target, 2)));
        let want = reference(&errors);
        assert!((got - want).abs() < 1e-6, "{got} vs {want}");
        // c = 0.2·0.5 = 0.1: 0.05 and 0.1 are linear, 0.5 is (0.25 + 0.01) / 0.2 = 1.3.
        let e_half = scalar(berhu(t2(&[0.5, 0.0, 0.0, 0.0], 1), t2(&[0.0; 4], 1)));
        assert!((e_half - 1.3 / 4.0).abs() < 1e-6, "{e_half}");
    }

    #[test]
    fn zero_error_gives_zero_loss_and_finite_gradient() {
        let device = Device::flex().autodiff();
        let pred = Tensor::<2>::from_data(TensorData::new(vec![0.3f32; 8], [2, 4]), &device)
            .require_grad();
        let target = Tensor::<2>::from_data(TensorData::new(vec![0.3f32; 8], [2, 4]), &device);
        let loss = berhu(pred.clone(), target);
        assert_eq!(scalar(loss.clone()), 0.0);
        let grads = loss.backward();
        let g: Vec<f32> = pred.grad(&grads).unwrap().into_data().try_to_vec().unwrap();
        assert!(g.iter().all(|v| v.is_finite()), "{g:?}");
    }

    #[test]
    fn gradient_treats_c_as_constant() {
        // Single error e = 1 is the max, so c = 0.2 and e > c: loss = (e² + c²)/(2c)/4.
        // With c detached, d/de = e / c / 4 = 1.25; differentiating c too would give a different value.
        let device = Device::flex().autodiff();
        let pred = Tensor::<2>::from_data(
            TensorData::new(vec![1.0f32, 0.0, 0.0, 0.0], [1, 4]),
            &device,
        )
        .require_grad();
        let target = Tensor::<2>::zeros([1, 4], &device);
        let grads = berhu(pred.clone(), target).backward();
        let g: Vec<f32> = pred.grad(&grads).unwrap().into_data().try_to_vec().unwrap();
        assert!((g[0] - 1.25).abs() < 1e-5, "{g:?}");
    }

    #[test]
    fn cross_entropy_of_uniform_logits_is_ln2() {
        let l = scalar(presence_cross_entropy(
            t2(&[0.0, 0.0, 3.0, 3.0], 2),
            &[true, false],
        ));
        assert!((l - std::f32::consts::LN_2).abs() < 1e-6);
        // Confident and right: near 0; confident and wrong: near 10.
        let right = scalar(presence_cross_entropy(t2(&[0.0, 10.0], 1), &[true]));
        let wrong = scalar(presence_cross_entropy(t2(&[0.0, 10.0], 1), &[false]));
        assert!(
            right < 1e-3 && (wrong - 10.0).abs() < 1e-3,
            "{right} {wrong}"
        );
    }

    #[test]
    fn present_rows_selects() {
        let x = t2(&[1.0, 1.0, 2.0, 2.0, 3.0, 3.0], 3);
        let s: Vec<f32> = present_rows(x.clone(), &[false, true, true])
            .unwrap()
            .into_data()
            .try_to_vec()
            .unwrap();
        assert_eq!(s, vec![2.0, 2.0, 3.0, 3.0]);
        assert!(present_rows(x, &[false; 3]).is_none());
    }
}
