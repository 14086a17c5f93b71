//! Inference engines behind one trait: burn flex on a checkpoint, tract and onnxruntime on an
//! exported ONNX file. All take the 6-channel NCHW f32 input T (DESIGN.md §6) and give the box
//! and the presence probability per sample.

mod burn_engine;
mod ort_engine;
mod predictor;
mod tract_engine;

use std::path::Path;
use std::str::FromStr;

pub use burn_engine::BurnEngine;
pub use ort_engine::{OrtEngine, onnxruntime_library, use_python_for_onnxruntime};
pub use tract_engine::TractEngine;

use crate::error::DeployError;

/// Name of the exported graph's input, `[N, 6, H, W]`.
pub const INPUT_NAME: &str = "input";
/// Name of the exported graph's box output, `[N, 4]` (sigmoid, x1 y1 x2 y2).
pub const BOX_OUTPUT: &str = "box";
/// Name of the exported graph's presence output, `[N, 2]` (softmax: absent, present).
pub const PRESENCE_OUTPUT: &str = "presence";
/// Intra-op threads of the ONNX engines unless told otherwise.
pub const DEFAULT_THREADS: usize = 2;

/// What an engine gives for a batch, in the exported graph's output layout: the `box` output as
/// one row per sample and the present column of `presence`. Per sample it means what
/// [`uavsafe_eval::Prediction`] means ([`EngineOutput::predictions`] gives those); it stays its own
/// type because it is the whole batch column by column, which is what the engines fill and what
/// the export and int8 checks compare, output by output, against their references.
#[derive(Debug, Clone, PartialEq)]
pub struct EngineOutput {
    /// Per sample: box (x1, y1, x2, y2), each in [0, 1].
    pub boxes: Vec<[f32; 4]>,
    /// Per sample: presence probability (softmax, class 1).
    pub presence: Vec<f32>,
}

/// A loaded model that runs batches.
pub trait Engine: Send {
    /// "burn-flex", "tract" or "onnxruntime".
    fn name(&self) -> &'static str;
    /// (height, width) of the input the model expects.
    fn input_dims(&self) -> (usize, usize);
    /// Runs `batch` samples, `input` NCHW f32 with 6 channels.
    fn infer(&mut self, input: &[f32], batch: usize) -> Result<EngineOutput, DeployError>;
}

/// Which engine to open.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EngineKind {
    /// burn flex on a checkpoint.
    Burn,
    /// tract (pure Rust) on an ONNX file.
    Tract,
    /// onnxruntime (the pip package's library, loaded at run time) on an ONNX file.
    OnnxRuntime,
    /// onnxruntime if its library loads, else tract, for an ONNX file; burn for a checkpoint.
    Auto,
}

impl FromStr for EngineKind {
    type Err = DeployError;
    fn from_str(s: &str) -> Result<Self, DeployError> {
        match s {
            "burn" => Ok(EngineKind::Burn),
            "tract" => Ok(EngineKind::Tract),
            "onnxruntime" | "ort" => Ok(EngineKind::OnnxRuntime),
            "auto" => Ok(EngineKind::Auto),
            other => Err(DeployError::UnknownEngine(other.to_string())),
        }
    }
}

/// Whether `model` names an ONNX file (by extension) rather than a checkpoint.
pub fn is_onnx(model: &Path) -> bool {
    model
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("onnx"))
}

/// Opens `model` with the engine `kind`: a checkpoint (anything
/// `uavsafe_nn::checkpoint::resolve` accepts) for [`EngineKind::Burn`], an `.onnx` file for
/// [`EngineKind::Tract`] and [`EngineKind::OnnxRuntime`].
pub fn open_engine(kind: EngineKind, model: &Path) -> Result<Box<dyn Engine>, DeployError> {
    match kind {
        EngineKind::Burn => Ok(Box::new(BurnEngine::open(model)?)),
        EngineKind::Tract => Ok(Box::new(TractEngine::open(model, DEFAULT_THREADS)?)),
        EngineKind::OnnxRuntime => Ok(Box::new(OrtEngine::open(model, DEFAULT_THREADS)?)),
        EngineKind::Auto if is_onnx(model) => match OrtEngine::open(model, DEFAULT_THREADS) {
            Ok(e) => Ok(Box::new(e)),
            Err(DeployError::OnnxRuntime(_)) => {
                Ok(Box::new(TractEngine::open(model, DEFAULT_THREADS)?))
            }
            Err(e) => Err(e),
        },
        EngineKind::Auto => Ok(Box::new(BurnEngine::open(model)?)),
    }
}

/// Checks `input.len()` against `batch × 6 × height × width`.
pub(crate) fn check_input(
    input: &[f32],
    batch: usize,
    (h, w): (usize, usize),
) -> Result<(), DeployError> {
    let want = batch * uavsafe_nn::model::INPUT_CHANNELS * h * w;
    if batch == 0 || input.len() != want {
        return Err(DeployError::Input(format!(
            "{} values for batch {batch}; expected {batch}×{}×{h}×{w} = {want}",
            input.len(),
            uavsafe_nn::model::INPUT_CHANNELS
        )));
    }
    Ok(())
}

/// Splits flat `[N, 4]` boxes and `[N, 2]` probabilities into an [`EngineOutput`].
pub(crate) fn output_from_flat(
    boxes: &[f32],
    presence: &[f32],
    batch: usize,
) -> Result<EngineOutput, DeployError> {
    if boxes.len() != batch * 4 || presence.len() != batch * 2 {
        return Err(DeployError::Input(format!(
            "model gave {} box and {} presence values for batch {batch}; expected {} and {}",
            boxes.len(),
            presence.len(),
            batch * 4,
            batch * 2
        )));
    }
    Ok(EngineOutput {
        boxes: boxes
            .chunks_exact(4)
            .map(|c| [c[0], c[1], c[2], c[3]])
            .collect(),
        presence: presence.chunks_exact(2).map(|c| c[1]).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn engine_kind_parses() {
        assert_eq!("burn".parse::<EngineKind>().unwrap(), EngineKind::Burn);
        assert_eq!("tract".parse::<EngineKind>().unwrap(), EngineKind::Tract);
        assert_eq!(
            "onnxruntime".parse::<EngineKind>().unwrap(),
            EngineKind::OnnxRuntime
        );
        assert_eq!("auto".parse::<EngineKind>().unwrap(), EngineKind::Auto);
        assert!(matches!(
            "tflite".parse::<EngineKind>(),
            Err(DeployError::UnknownEngine(_))
        ));
    }

    #[test]
    fn wrong_input_length_is_an_error() {
        assert!(check_input(&[0.0; 6 * 4 * 5], 1, (4, 5)).is_ok());
        assert!(matches!(
            check_input(&[0.0; 10], 1, (4, 5)),
            Err(DeployError::Input(_))
        ));
        assert!(check_input(&[], 0, (4, 5)).is_err());
    }
}
