//! Dead channels of a trained network: per layer of its backbone, how many channels stay zero
//! (after their ReLU) on every probed frame of some recordings. A layer whose channels are all
//! dead cuts the network: nothing past it depends on the input.
//!
//! ```text
//! cargo run --release -p uavsafe-experiment --example dead_channels -- \
//!     RUN/best-box DATA f-aisles-3,f-aisles-wall-3,f-aisles-4 [STEP]
//! ```
//!
//! Every STEP-th frame (default 8) of the recordings is probed; one line per layer on stdout.

use std::path::PathBuf;

use uavsafe_experiment::{DatasetSource, open_test_dataset};
use uavsafe_nn::burn::tensor::{Device, Tensor, TensorData};
use uavsafe_nn::model::INPUT_CHANNELS;
use uavsafe_nn::{SampleSource, load_model_with_state};

/// Channels of `x` `[N, C, h, w]` that are zero everywhere in every sample, and `C`.
fn dead(x: &Tensor<4>) -> Result<(usize, usize), String> {
    let [n, c, h, w] = x.dims();
    let v: Vec<f32> = x
        .clone()
        .into_data()
        .convert::<f32>()
        .try_to_vec()
        .map_err(|e| format!("{e:?}"))?;
    let plane = h * w;
    let alive = |ch: usize| {
        (0..n).any(|s| {
            let o = (s * c + ch) * plane;
            v[o..o + plane].iter().any(|&a| a > 0.0)
        })
    };
    Ok(((0..c).filter(|&ch| !alive(ch)).count(), c))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    if a.len() < 3 {
        return Err("usage: dead_channels MODEL DATA REC[,REC...] [STEP]".into());
    }
    let step: usize = a.get(3).map_or(Ok(8), |s| s.parse())?;
    let device = Device::flex();
    let (model, state) = load_model_with_state(&PathBuf::from(&a[0]), &device)?;
    let recs: Vec<String> = a[2].split(',').map(String::from).collect();
    let scratch =
        std::env::temp_dir().join(format!("uavsafe-dead-channels-{}", std::process::id()));
    let (h, w) = (state.config.model.height, state.config.model.width);
    let (_, ds) = open_test_dataset(&PathBuf::from(&a[1]), Some(&recs), (h, w), &scratch)?;
    let src = DatasetSource::new(&ds);
    let mut data = Vec::new();
    let idx: Vec<usize> = (0..src.len()).step_by(step.max(1)).collect();
    for &i in &idx {
        data.extend_from_slice(&src.get(i)?.tensor);
    }
    let _ = std::fs::remove_dir_all(&scratch);
    let x = Tensor::<4>::from_data(
        TensorData::new(data, [idx.len(), INPUT_CHANNELS, h, w]),
        &device,
    );
    let mut lines = Vec::new();
    let mut failed = None;
    model.features_traced(x, &mut |name, t| match dead(t) {
        Ok((d, c)) => lines.push(format!(
            "{name:<18} {d:>4} of {c:>4} dead{}",
            if d == c { "  <- the whole layer" } else { "" }
        )),
        Err(e) => failed = Some(e),
    });
    if let Some(e) = failed {
        return Err(e.into());
    }
    println!("{} frames of {}", idx.len(), recs.join(", "));
    for l in lines {
        println!("{l}");
    }
    Ok(())
}
