//! ONNX export of a trained detector with burn-onnx's forward-capture exporter: one graph with
//! input `input` `[N, 6, H, W]` and the two 2-D outputs `box` `[N, 4]` (sigmoid) and `presence`
//! `[N, 2]` (softmax probabilities), so converters (onnx2tf, edge-TPU) add no transposes.

use std::path::Path;

use burn::tensor::activation::sigmoid;
use burn::tensor::{Device, Int, Tensor, TensorData};
use burn_onnx::export::{AxisSpec, InputSpec, OnnxExporter};
use prost::Message;
use tract_onnx::pb::{ModelProto, tensor_shape_proto};
use uavsafe_nn::Model;
use uavsafe_nn::highway::HIGHWAY_CHANNELS;
use uavsafe_nn::model::INPUT_CHANNELS;

use crate::engine::{BOX_OUTPUT, INPUT_NAME, PRESENCE_OUTPUT};
use crate::error::DeployError;
use crate::onnx_io::write_model;

/// Name of the symbolic batch axis of a dynamic-batch export.
pub const BATCH_AXIS: &str = "N";

/// What [`export_model`] made.
#[derive(Debug, Clone)]
pub struct ExportReport {
    /// The ONNX protobuf.
    pub model: ModelProto,
    /// Whether the batch axis is symbolic (else the file takes batch 1 only).
    pub dynamic_batch: bool,
    /// Why the batch is fixed, when it is.
    pub dynamic_error: Option<String>,
    /// Graph nodes by operator type, sorted by type.
    pub op_counts: Vec<(String, usize)>,
}

/// Channels `first..first + count` of `x` by a gather along axis 1: the same values as
/// `narrow`, without the Slice that burn-onnx's dynamic-batch tracing rejects (it cannot tell a
/// full-range slice of the batch axis from a constant one).
fn channels(x: Tensor<4>, first: usize, count: usize) -> Tensor<4> {
    if first == 0 && count == INPUT_CHANNELS {
        return x;
    }
    let idx: Vec<i64> = (first..first + count).map(|c| c as i64).collect();
    let idx = Tensor::<1, Int>::from_data(TensorData::new(idx, [count]), &x.device());
    x.select(1, idx)
}

/// Softmax over the two presence logits, written as `sigmoid(z - swap(z))` (burn-onnx 0.22 cannot
/// lower burn's softmax): for two classes softmax(z)_k = 1 / (1 + exp(z_other − z_k)) exactly, and
/// the sigmoid form cannot overflow.
fn softmax2(z: Tensor<2>) -> Tensor<2> {
    let idx = Tensor::<1, Int>::from_data(TensorData::new(vec![1i64, 0], [2]), &z.device());
    sigmoid(z.clone() - z.select(1, idx))
}

/// The exported forward: boxes (sigmoid) and presence probabilities (softmax over the two
/// logits). The same layers and operations as [`Model::forward`] + [`Model::infer`]; only the
/// channel selection is a gather instead of a slice (see [`channels`]), which copies the same
/// values, the two-class softmax is its sigmoid form ([`softmax2`]), and the presence output keeps
/// both columns.
fn export_forward(model: &Model, x: Tensor<4>) -> (Tensor<2>, Tensor<2>) {
    let (first, count) = model.config().variant.input_channels();
    let backbone_in = channels(x.clone(), first, count);
    let f = match &model.highway {
        Some(h) => {
            let taps = h.forward(channels(x, 3, HIGHWAY_CHANNELS));
            model.backbone.forward_fused(backbone_in, Some(&taps))
        }
        None => model.backbone.forward(backbone_in),
    };
    (
        sigmoid(model.box_head.forward(f.clone())),
        softmax2(model.presence_head.forward(f)),
    )
}

fn export_err(e: impl std::fmt::Display) -> DeployError {
    DeployError::Export(e.to_string())
}

/// Exports `model` (on any device) to an ONNX protobuf with a symbolic batch if burn-onnx can
/// trace one, else with batch 1 (the report says why).
pub fn export_model(model: &Model) -> Result<ExportReport, DeployError> {
    let cfg = *model.config();
    let device = Device::flex();
    let sample = |n: usize| Tensor::<4>::zeros([n, INPUT_CHANNELS, cfg.height, cfg.width], &device);
    let exporter = OnnxExporter::new();
    let specs = [InputSpec::new([
        AxisSpec::dynamic(BATCH_AXIS),
        AxisSpec::Static,
        AxisSpec::Static,
        AxisSpec::Static,
    ])];
    let (onnx, dynamic_error) =
        match exporter.export_dynamic(model, sample(1), sample(2), &specs, export_forward) {
            Ok(m) => (m, None),
            Err(e) => {
                let m = exporter
                    .export(model, sample(1), export_forward)
                    .map_err(export_err)?;
                (m, Some(e.to_string()))
            }
        };
    let mut proto = ModelProto::decode(onnx.as_bytes())
        .map_err(|e| export_err(format!("burn-onnx wrote an unreadable protobuf: {e}")))?;
    name_boundaries(&mut proto)?;
    proto.producer_name = "uavsafe".into();
    proto.producer_version = env!("CARGO_PKG_VERSION").into();
    let op_counts = op_counts(&proto);
    Ok(ExportReport {
        dynamic_batch: dynamic_error.is_none(),
        dynamic_error,
        model: proto,
        op_counts,
    })
}

/// Loads the checkpoint at `checkpoint`, exports it and writes `out` atomically.
pub fn export_checkpoint(checkpoint: &Path, out: &Path) -> Result<ExportReport, DeployError> {
    let model = uavsafe_nn::load_model(checkpoint, &Device::flex())?;
    let report = export_model(&model)?;
    write_model(&report.model, out)?;
    Ok(report)
}

/// Graph nodes by operator type.
pub fn op_counts(model: &ModelProto) -> Vec<(String, usize)> {
    let mut counts = std::collections::BTreeMap::<String, usize>::new();
    for n in model.graph.iter().flat_map(|g| &g.node) {
        *counts.entry(n.op_type.clone()).or_default() += 1;
    }
    counts.into_iter().collect()
}

/// Renames the graph's one input to `input` and its two outputs to `box` and `presence`.
fn name_boundaries(model: &mut ModelProto) -> Result<(), DeployError> {
    let graph = model
        .graph
        .as_mut()
        .ok_or_else(|| export_err("exported model has no graph"))?;
    if graph.input.len() != 1 || graph.output.len() != 2 {
        return Err(export_err(format!(
            "exported graph has {} inputs and {} outputs; expected 1 and 2",
            graph.input.len(),
            graph.output.len()
        )));
    }
    let renames = [
        (graph.input[0].name.clone(), INPUT_NAME),
        (graph.output[0].name.clone(), BOX_OUTPUT),
        (graph.output[1].name.clone(), PRESENCE_OUTPUT),
    ];
    for (from, to) in renames {
        rename_value(graph, &from, to);
    }
    // One name for the symbolic batch axis of the input and both outputs.
    for v in graph.input.iter_mut().chain(graph.output.iter_mut()) {
        if let Some(tract_onnx::pb::type_proto::Value::TensorType(t)) =
            v.r#type.as_mut().and_then(|t| t.value.as_mut())
            && let Some(d) = t.shape.as_mut().and_then(|s| s.dim.first_mut())
            && let Some(tensor_shape_proto::dimension::Value::DimParam(p)) = d.value.as_mut()
        {
            *p = BATCH_AXIS.into();
        }
    }
    Ok(())
}

/// Renames the value `from` to `to` wherever the graph names it.
pub(crate) fn rename_value(graph: &mut tract_onnx::pb::GraphProto, from: &str, to: &str) {
    for v in graph
        .input
        .iter_mut()
        .chain(graph.output.iter_mut())
        .chain(graph.value_info.iter_mut())
    {
        if v.name == from {
            v.name = to.into();
        }
    }
    for n in &mut graph.node {
        for s in n.input.iter_mut().chain(n.output.iter_mut()) {
            if s == from {
                *s = to.into();
            }
        }
    }
}
