//! Peer check: with torchvision's weights, our backbone (3 input channels, no highway) computes
//! the same features as torchvision's `squeezenet1_0` / `squeezenet1_1` `.features` on a fixed
//! input. The fixture (weights under torchvision's names, input, torch's output) is made by
//! `scripts/make_squeezenet_fixture.py`; this test reads only the committed files.

use std::path::PathBuf;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use uavsafe_nn::burn::store::{ModuleSnapshot, SafetensorsStore};
use uavsafe_nn::burn::tensor::{Device, Tensor, TensorData};
use uavsafe_nn::squeezenet::{SqueezeNet, SqueezeNetVersion};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

fn read_f32(bytes: &[u8], name: &str) -> (Vec<f32>, Vec<usize>) {
    let st = safetensors::SafeTensors::deserialize(bytes).unwrap();
    let t = st.tensor(name).unwrap();
    assert_eq!(t.dtype(), safetensors::Dtype::F32);
    let v = t
        .data()
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    (v, t.shape().to_vec())
}

fn check(version: SqueezeNetVersion, stem: &str) {
    let device = Device::flex();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut net = SqueezeNet::new(version, 3, 0, &mut rng, &device);
    let mut store = SafetensorsStore::from_file(fixture(&format!("{stem}_features.safetensors")))
        .with_key_remapping(r"^features\.0\.", "conv1.");
    for (j, idx) in version.torchvision_fire_indices().iter().enumerate() {
        store = store.with_key_remapping(format!(r"^features\.{idx}\."), format!("fires.{j}."));
    }
    let result = net.load_from(&mut store).unwrap();
    assert!(result.errors.is_empty(), "{:?}", result.errors);
    assert!(
        result.missing.is_empty(),
        "not in the fixture: {:?}",
        result.missing
    );
    assert!(result.unused.is_empty(), "not used: {:?}", result.unused);
    assert_eq!(result.applied.len(), 2 + 6 * 8);

    let io = std::fs::read(fixture(&format!("{stem}_io.safetensors"))).unwrap();
    let (x, xs) = read_f32(&io, "input");
    let (want, ws) = read_f32(&io, "expected");
    let x = Tensor::<4>::from_data(TensorData::new(x, [xs[0], xs[1], xs[2], xs[3]]), &device);
    let y = net.forward(x);
    assert_eq!(y.dims().to_vec(), ws);
    let got: Vec<f32> = y.into_data().try_to_vec().unwrap();
    let max_err = got
        .iter()
        .zip(&want)
        .map(|(a, b)| (a - b).abs())
        .fold(0f32, f32::max);
    let scale = want.iter().fold(0f32, |m, v| m.max(v.abs()));
    eprintln!("{stem}: max |burn - torch| = {max_err:e}, max |y| = {scale}");
    assert!(
        scale > 0.1,
        "expected output is degenerate: max |y| = {scale}"
    );
    assert!(
        max_err < 1e-4,
        "{stem}: max |burn - torch| = {max_err} (max |y| = {scale})"
    );
}

#[test]
fn squeezenet1_1_features_match_torchvision() {
    check(SqueezeNetVersion::V1_1, "squeezenet1_1");
}

#[test]
fn squeezenet1_0_features_match_torchvision() {
    check(SqueezeNetVersion::V1_0, "squeezenet1_0");
}
