//! Reading and writing ONNX protobuf files (tract's generated `pb` types, encoded with prost),
//! and the shape of the detector's input as an exported file declares it.

use std::fs;
use std::path::Path;

use prost::Message;
use tract_onnx::pb::{ModelProto, tensor_shape_proto, type_proto};

use crate::error::DeployError;

fn model_err(path: &Path, message: impl Into<String>) -> DeployError {
    DeployError::Model {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// Decodes the ONNX file at `path`.
pub fn read_model(path: &Path) -> Result<ModelProto, DeployError> {
    let bytes = fs::read(path).map_err(|e| DeployError::io(path, e))?;
    decode_model(&bytes, path)
}

/// Decodes the bytes of an ONNX file; `path` only names it in errors.
pub fn decode_model(bytes: &[u8], path: &Path) -> Result<ModelProto, DeployError> {
    ModelProto::decode(bytes).map_err(|e| model_err(path, format!("not an ONNX protobuf: {e}")))
}

/// Encodes `model` into `path` atomically ([`uavsafe_fs::write_atomic`]).
pub fn write_model(model: &ModelProto, path: &Path) -> Result<(), DeployError> {
    Ok(uavsafe_fs::write_atomic(path, &model.encode_to_vec())?)
}

/// The largest input accepted, H × W pixels (4096 × 4096; the DAVIS346 has 346 × 260).
pub const MAX_INPUT_PIXELS: usize = 1 << 24;

/// Dimension of an ONNX shape: a number, or `None` for a symbolic one.
fn dim_value(d: &tensor_shape_proto::Dimension) -> Option<usize> {
    match &d.value {
        Some(tensor_shape_proto::dimension::Value::DimValue(v)) if *v > 0 => Some(*v as usize),
        _ => None,
    }
}

/// The declared shape of the graph input `input` of `model`: (batch if fixed, height, width).
pub fn input_shape(
    model: &ModelProto,
    path: &Path,
) -> Result<(Option<usize>, usize, usize), DeployError> {
    let graph = model
        .graph
        .as_ref()
        .ok_or_else(|| model_err(path, "no graph"))?;
    let input = graph
        .input
        .iter()
        .find(|i| i.name == crate::engine::INPUT_NAME)
        .ok_or_else(|| {
            model_err(
                path,
                format!("no graph input named {:?}", crate::engine::INPUT_NAME),
            )
        })?;
    let dims: Vec<Option<usize>> = match input.r#type.as_ref().and_then(|t| t.value.as_ref()) {
        Some(type_proto::Value::TensorType(t)) => t
            .shape
            .as_ref()
            .map(|s| s.dim.iter().map(dim_value).collect())
            .unwrap_or_default(),
        _ => Vec::new(),
    };
    match dims.as_slice() {
        [n, Some(c), Some(h), Some(w)] if *c == uavsafe_nn::model::INPUT_CHANNELS => {
            // The dims size every input buffer: a forged one must not become an allocation.
            if h.checked_mul(*w).is_none_or(|px| px > MAX_INPUT_PIXELS) {
                return Err(model_err(
                    path,
                    format!(
                        "input {:?} of {h} x {w} pixels: expected at most {MAX_INPUT_PIXELS}",
                        crate::engine::INPUT_NAME
                    ),
                ));
            }
            Ok((*n, *h, *w))
        }
        _ => Err(model_err(
            path,
            format!(
                "input {:?} has shape {dims:?}; expected [N, {}, H, W] with H and W fixed",
                crate::engine::INPUT_NAME,
                uavsafe_nn::model::INPUT_CHANNELS
            ),
        )),
    }
}

/// (height, width) of the input of the ONNX file at `path`.
pub fn input_hw(path: &Path) -> Result<(usize, usize), DeployError> {
    let m = read_model(path)?;
    let (_, h, w) = input_shape(&m, path)?;
    Ok((h, w))
}
