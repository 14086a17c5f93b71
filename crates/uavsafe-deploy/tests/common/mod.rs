//! Shared fixtures: small seeded models with a presence head that gives varied probabilities, and
//! seeded inputs.

#![allow(dead_code)]

use burn::module::Param;
use burn::tensor::{Device, Tensor, TensorData};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use uavsafe_nn::{Model, ModelConfig, Variant};

pub const H: usize = 64;
pub const W: usize = 80;

/// A seeded 64×80 model of `variant`. The presence head's last layer is scaled up so that its
/// probabilities spread over (0, 1) instead of sitting at ~0.5 as at initialisation, and its
/// box head's so the boxes are not all ~0.5 either.
pub fn model(variant: Variant, seed: u64) -> Model {
    let device = Device::flex();
    let cfg = ModelConfig {
        variant,
        height: H,
        width: W,
        ..ModelConfig::paper()
    };
    let mut m = cfg.init(seed, &device).unwrap();
    let scale = |p: &Param<Tensor<2>>, k: f32| Param::from_tensor(p.val().mul_scalar(k));
    m.presence_head.fc2.weight = scale(&m.presence_head.fc2.weight, 40.0);
    m.box_head.fc2.weight = scale(&m.box_head.fc2.weight, 10.0);
    m
}

/// `batch` seeded inputs `[batch, 6, H, W]`: per sample a random brightness and per pixel noise,
/// with sparse DVS-like and radar-like channels.
pub fn inputs(batch: usize, seed: u64) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let plane = H * W;
    let mut v = vec![0.0f32; batch * 6 * plane];
    for s in 0..batch {
        let level: f32 = rng.random_range(0.0..1.0);
        for c in 0..6 {
            let dst = &mut v[(s * 6 + c) * plane..(s * 6 + c + 1) * plane];
            for x in dst.iter_mut() {
                *x = match c {
                    0..=2 => (level + rng.random_range(-0.3..0.3f32)).clamp(0.0, 1.0),
                    3 | 4 => {
                        if rng.random_bool(0.1) {
                            rng.random_range(0.0..1.0)
                        } else {
                            0.0
                        }
                    }
                    _ => {
                        if rng.random_bool(0.02) {
                            rng.random_range(0.0..1.0)
                        } else {
                            0.0
                        }
                    }
                };
            }
        }
    }
    v
}

/// burn's boxes and presence probabilities (class 1) for `input`.
pub fn burn_outputs(model: &Model, input: &[f32], batch: usize) -> (Vec<f32>, Vec<f32>) {
    let device = Device::flex();
    let x = Tensor::<4>::from_data(TensorData::new(input.to_vec(), [batch, 6, H, W]), &device);
    let (b, p) = model.infer(x);
    (
        b.into_data()
            .convert::<f32>()
            .try_into_vec::<f32>()
            .unwrap(),
        p.into_data()
            .convert::<f32>()
            .try_into_vec::<f32>()
            .unwrap(),
    )
}

/// Max |a - b| over two equally long slices.
pub fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

/// Flattens engine output boxes.
pub fn flat_boxes(b: &[[f32; 4]]) -> Vec<f32> {
    b.iter().flatten().copied().collect()
}

/// The Python peer interpreter, or `None` with a printed notice.
pub fn python() -> Option<String> {
    match std::env::var("UAVSAFE_PYTHON") {
        Ok(p) if !p.is_empty() => Some(p),
        _ => {
            println!("skipped: UAVSAFE_PYTHON not set (the Python onnxruntime peer)");
            None
        }
    }
}

pub fn write_f32(path: &std::path::Path, v: &[f32]) {
    let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    std::fs::write(path, bytes).unwrap();
}

pub fn read_f32(path: &std::path::Path) -> Vec<f32> {
    std::fs::read(path)
        .unwrap()
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

/// Runs `model_path` in the Python onnxruntime on `input` (`[batch, 6, H, W]`) and returns its
/// (`box`, `presence`) outputs, flat.
pub fn python_ort(
    python: &str,
    model_path: &std::path::Path,
    input: &[f32],
    batch: usize,
) -> (Vec<f32>, Vec<f32>) {
    let dir = tempfile::tempdir().unwrap();
    let inp = dir.path().join("input.f32");
    write_f32(&inp, input);
    let script = r#"
import sys, numpy as np, onnxruntime as ort
model, inp, n, h, w, out = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5]), sys.argv[6]
x = np.fromfile(inp, dtype='<f4').reshape(n, 6, h, w)
s = ort.InferenceSession(model, providers=['CPUExecutionProvider'])
b, p = s.run(['box', 'presence'], {'input': x})
np.asarray(b, dtype='<f4').tofile(out + '.box')
np.asarray(p, dtype='<f4').tofile(out + '.presence')
"#;
    let out = dir.path().join("out");
    let status = std::process::Command::new(python)
        .arg("-c")
        .arg(script)
        .arg(model_path)
        .arg(&inp)
        .arg(batch.to_string())
        .arg(H.to_string())
        .arg(W.to_string())
        .arg(&out)
        .output()
        .expect("run UAVSAFE_PYTHON");
    assert!(
        status.status.success(),
        "python onnxruntime failed: {}",
        String::from_utf8_lossy(&status.stderr)
    );
    let b = read_f32(&out.with_extension("box"));
    let p = read_f32(&out.with_extension("presence"));
    (b, p)
}

/// `model` with its presence output layer rescaled and shifted (weights × a, bias × a − a·mean)
/// so that over `input` the difference of the two logits has mean 0 and standard deviation 2:
/// probabilities then spread over about 0.1–0.9 instead of all saturating at one end, which is
/// what a trained head gives and what a parity test must exercise.
pub fn spread_presence(mut model: Model, input: &[f32], batch: usize) -> Model {
    let device = Device::flex();
    let x = Tensor::<4>::from_data(TensorData::new(input.to_vec(), [batch, 6, H, W]), &device);
    let z: Vec<f32> = model
        .forward(x)
        .presence_logits
        .into_data()
        .convert::<f32>()
        .try_into_vec::<f32>()
        .unwrap();
    let d: Vec<f64> = z.chunks_exact(2).map(|c| (c[1] - c[0]) as f64).collect();
    let n = d.len() as f64;
    let mean_d = d.iter().sum::<f64>() / n;
    let std_d = (d.iter().map(|v| (v - mean_d).powi(2)).sum::<f64>() / n).sqrt();
    assert!(std_d > 0.0, "presence logits do not depend on the input");
    let a = (2.0 / std_d) as f32;
    let mean_z = |k: usize| z.iter().skip(k).step_by(2).map(|&v| v as f64).sum::<f64>() / n;
    let shift = Tensor::<1>::from_data(
        TensorData::new(vec![mean_z(0) as f32, mean_z(1) as f32], [2]),
        &device,
    );
    let fc2 = &mut model.presence_head.fc2;
    fc2.weight = Param::from_tensor(fc2.weight.val().mul_scalar(a));
    let bias = fc2.bias.as_ref().expect("presence head has a bias").val();
    fc2.bias = Some(Param::from_tensor((bias - shift).mul_scalar(a)));
    model
}
