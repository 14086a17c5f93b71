//! Static post-training int8 quantisation into onnxruntime's QDQ format.
//!
//! Activation ranges come from running the float model in tract on calibration frames with every
//! tensor that feeds a Conv, MatMul or Gemm exposed as an extra graph output (min/max, the
//! default of `onnxruntime.quantization.quantize_static`). The ONNX protobuf is then rewritten:
//!
//! - weights of Conv (axis 0) and MatMul/Gemm (the output axis): int8, symmetric, per channel,
//!   `scale = max|w| / 127`, behind a `DequantizeLinear`;
//! - Conv biases: int32 with `scale = s_input · s_weight[c]`, zero point 0;
//! - activations into those ops: `QuantizeLinear → DequantizeLinear`, int8 asymmetric per
//!   tensor over the range extended to include 0 (`scale = (max − min) / 255`).
//!
//! These are onnxruntime's formulas, so its QDQ fusions (QLinearConv, QGemm) apply, and tract
//! runs the same file. Other ops (ReLU, pooling, concat, sigmoid, softmax) stay float.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use tract_onnx::pb::{
    AttributeProto, GraphProto, ModelProto, NodeProto, TensorProto, ValueInfoProto,
    attribute_proto, tensor_proto,
};
use tract_onnx::prelude::*;

use crate::error::DeployError;
use crate::onnx_io::{input_shape, read_model, write_model};
use uavsafe_pipeline::open_test_dataset;

/// How activation ranges are taken from the calibration outputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RangeMethod {
    /// Minimum and maximum over every calibration value (onnxruntime's `MinMax`).
    MinMax,
}

/// Options of [`quantize_model`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuantizeConfig {
    /// Range estimator.
    pub method: RangeMethod,
}

impl Default for QuantizeConfig {
    fn default() -> Self {
        QuantizeConfig {
            method: RangeMethod::MinMax,
        }
    }
}

/// What [`quantize_model`] did.
#[derive(Debug, Clone, Default)]
pub struct QuantizeReport {
    /// Weight tensors made int8 (per channel).
    pub quantized_weights: usize,
    /// Activation tensors given a Q/DQ pair (per tensor).
    pub quantized_activations: usize,
    /// Per activation tensor: (name, min, max, scale, zero point).
    pub activation_params: Vec<(String, f32, f32, f32, i8)>,
    /// Per weight tensor: (name, per-channel scales).
    pub weight_scales: Vec<(String, Vec<f32>)>,
}

fn qerr(msg: impl Into<String>) -> DeployError {
    DeployError::Quantize(msg.into())
}

/// An initialiser of the file at `path` that cannot be quantised (it names file and tensor).
fn init_err(path: &Path, name: &str, msg: impl std::fmt::Display) -> DeployError {
    DeployError::Model {
        path: path.to_path_buf(),
        message: format!("initializer `{name}`: {msg}"),
    }
}

/// `n` frames spread evenly over the `recordings` of the dataset in `data` (all of them when
/// `None`), as tensors of `6 × height × width` (the same tensors `uavsafe eval` builds).
/// Calibrate on training recordings, not on the ones the int8 model is evaluated on.
/// `progress(done, total)`.
pub fn calibration_frames(
    data: &Path,
    recordings: Option<&[String]>,
    height: usize,
    width: usize,
    n: usize,
    scratch: &Path,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Vec<Vec<f32>>, DeployError> {
    let (_, ds) = open_test_dataset(data, recordings, (height, width), scratch)?;
    if ds.is_empty() || n == 0 {
        return Err(qerr(format!(
            "{}: no calibration frames ({} in the dataset, {n} asked for)",
            data.display(),
            ds.len()
        )));
    }
    let n = n.min(ds.len());
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let s = ds.get(k * ds.len() / n)?;
        if s.height != height || s.width != width {
            return Err(qerr(format!(
                "{} frame {}: tensor {}×{}, model takes {height}×{width}",
                s.recording, s.frame, s.height, s.width
            )));
        }
        out.push(s.tensor);
        progress(k + 1, n);
    }
    Ok(out)
}

/// Reads the float ONNX file `float`, quantises it with `calib` frames and writes `out`
/// atomically.
pub fn quantize_file(
    float: &Path,
    out: &Path,
    calib: &[Vec<f32>],
    cfg: &QuantizeConfig,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<QuantizeReport, DeployError> {
    let model = read_model(float)?;
    let (q, report) = quantize_model(&model, float, calib, cfg, progress)?;
    write_model(&q, out)?;
    Ok(report)
}

/// Writes calibration frames (each `6 × height × width`, CHW) as one float32 NumPy file of shape
/// `[N, height, width, 6]` (NHWC, what onnx2tf's `-cind` takes), atomically.
pub fn write_calibration_npy(
    frames: &[Vec<f32>],
    height: usize,
    width: usize,
    path: &Path,
) -> Result<(), DeployError> {
    let plane = height * width;
    let mut header = format!(
        "{{'descr': '<f4', 'fortran_order': False, 'shape': ({}, {height}, {width}, 6), }}",
        frames.len()
    );
    // Magic (6) + version (2) + length (2) + header + newline: a multiple of 64 bytes.
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut bytes = Vec::with_capacity(10 + header.len() + frames.len() * plane * 6 * 4);
    bytes.extend_from_slice(b"\x93NUMPY\x01\x00");
    bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    for (k, f) in frames.iter().enumerate() {
        if f.len() != 6 * plane {
            return Err(qerr(format!(
                "calibration frame {k}: {} values, expected 6×{height}×{width}",
                f.len()
            )));
        }
        for p in 0..plane {
            for c in 0..6 {
                bytes.extend_from_slice(&f[c * plane + p].to_le_bytes());
            }
        }
    }
    Ok(uavsafe_fs::write_atomic(path, &bytes)?)
}

/// One quantisable use of a weight.
struct WeightUse {
    node: usize,
    input: usize,
    axis: usize,
}

/// The int8 QDQ version of `model` (`path` names it in errors), calibrated on `calib` frames of
/// `6 × H × W` values. `progress(done, total)` after each frame.
pub fn quantize_model(
    model: &ModelProto,
    path: &Path,
    calib: &[Vec<f32>],
    cfg: &QuantizeConfig,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<(ModelProto, QuantizeReport), DeployError> {
    rewrite(model, path, &mut |acts, hw| {
        calibrate(model, path, acts, hw, calib, cfg, progress)
    })
}

/// The int8 QDQ rewrite of `model` with every activation given the range `(lo, hi)` instead of
/// calibrated ones: the same checks and rewrite as [`quantize_model`] without running the model
/// (what the fuzz target `onnx_model` drives with any file's graph).
pub fn quantize_with_ranges(
    model: &ModelProto,
    path: &Path,
    (lo, hi): (f32, f32),
) -> Result<(ModelProto, QuantizeReport), DeployError> {
    rewrite(model, path, &mut |acts, _| Ok(vec![(lo, hi); acts.len()]))
}

/// Activation ranges of the tensors named, for an input of (height, width).
type RangeSource<'a> =
    dyn FnMut(&[String], (usize, usize)) -> Result<Vec<(f32, f32)>, DeployError> + 'a;

/// [`quantize_model`] with the activation ranges from `ranges`.
fn rewrite(
    model: &ModelProto,
    path: &Path,
    ranges: &mut RangeSource<'_>,
) -> Result<(ModelProto, QuantizeReport), DeployError> {
    let (_, h, w) = input_shape(model, path)?;
    let graph = model.graph.as_ref().ok_or_else(|| qerr("no graph"))?;
    let inits: HashMap<&str, &TensorProto> = graph
        .initializer
        .iter()
        .map(|t| (t.name.as_str(), t))
        .collect();

    // Activations feeding quantisable ops, and the weights (and Conv biases) of those ops.
    let mut acts: Vec<String> = Vec::new();
    let mut weights: Vec<WeightUse> = Vec::new();
    let mut biases: Vec<(usize, String, String)> = Vec::new(); // (node, bias, act feeding it)
    for (i, n) in graph.node.iter().enumerate() {
        let (act_idx, w_idx, axis) = match n.op_type.as_str() {
            "Conv" => (0, 1, 0),
            "MatMul" => (0, 1, 1),
            "Gemm" => {
                let trans_b = n
                    .attribute
                    .iter()
                    .find(|a| a.name == "transB")
                    .map(|a| a.i)
                    .unwrap_or(0);
                (0, 1, if trans_b == 1 { 0 } else { 1 })
            }
            _ => continue,
        };
        let (Some(x), Some(wn)) = (n.input.get(act_idx), n.input.get(w_idx)) else {
            continue;
        };
        let Some(wt) = inits.get(wn.as_str()) else {
            continue; // weight computed at run time: leave the op float
        };
        if wt.data_type != tensor_proto::DataType::Float as i32 {
            continue;
        }
        if inits.contains_key(x.as_str()) {
            continue;
        }
        if !acts.contains(x) {
            acts.push(x.clone());
        }
        weights.push(WeightUse {
            node: i,
            input: w_idx,
            axis,
        });
        if n.op_type == "Conv"
            && let Some(b) = n.input.get(2).filter(|b| inits.contains_key(b.as_str()))
        {
            biases.push((i, b.clone(), x.clone()));
        }
    }
    if acts.is_empty() {
        return Err(qerr(format!(
            "{}: no Conv/MatMul/Gemm with constant weights to quantise",
            path.display()
        )));
    }

    let ranges = ranges(&acts, (h, w))?;
    if ranges.len() != acts.len() {
        return Err(qerr(format!(
            "{} activation ranges for {} activations",
            ranges.len(),
            acts.len()
        )));
    }

    let mut out = model.clone();
    let g = out.graph.as_mut().expect("checked above");
    let mut report = QuantizeReport::default();
    let mut new_inits: Vec<TensorProto> = Vec::new();
    let mut pre_nodes: Vec<NodeProto> = Vec::new();
    let mut act_params: HashMap<String, (f32, i8)> = HashMap::new();
    let used = names_in_use(g);
    let fresh = |base: &str, suffix: &str| -> String {
        let mut name = format!("{base}_{suffix}");
        while used.contains(&name) {
            name.push('_');
        }
        name
    };

    // Activation Q/DQ pairs, inserted before the first quantisable consumer.
    let mut act_dq: HashMap<String, (String, Vec<NodeProto>)> = HashMap::new();
    for (name, &(lo, hi)) in acts.iter().zip(&ranges) {
        let (scale, zp) = activation_qparams(lo, hi);
        act_params.insert(name.clone(), (scale, zp));
        report
            .activation_params
            .push((name.clone(), lo, hi, scale, zp));
        let s = fresh(name, "scale");
        let z = fresh(name, "zero_point");
        let q = fresh(name, "quantized");
        let dq = fresh(name, "dequantized");
        new_inits.push(f32_tensor(&s, &[], &[scale]));
        new_inits.push(i8_tensor(&z, &[], &[zp]));
        let nodes = vec![
            node(
                "QuantizeLinear",
                &fresh(name, "QuantizeLinear"),
                &[name, &s, &z],
                &q,
                None,
            ),
            node(
                "DequantizeLinear",
                &fresh(name, "DequantizeLinear"),
                &[&q, &s, &z],
                &dq,
                None,
            ),
        ];
        act_dq.insert(name.clone(), (dq, nodes));
    }
    report.quantized_activations = acts.len();

    // Weights: int8 per channel behind a DequantizeLinear.
    let mut weight_scales: HashMap<String, Vec<f32>> = HashMap::new();
    let mut replaced: HashMap<String, String> = HashMap::new();
    let mut retired: HashSet<String> = HashSet::new();
    for wu in &weights {
        let wname = g.node[wu.node].input[wu.input].clone();
        if let Some(dq) = replaced.get(&wname) {
            g.node[wu.node].input[wu.input] = dq.clone();
            continue;
        }
        let t = *inits
            .get(wname.as_str())
            .expect("collected from initializers");
        let values = f32_values(t).map_err(|m| init_err(path, &wname, m))?;
        let (q, scales) =
            quantize_weight(&values, &t.dims, wu.axis).map_err(|m| init_err(path, &wname, m))?;
        let dq = dequantized_constant(
            &fresh,
            &mut new_inits,
            &mut pre_nodes,
            &wname,
            &t.dims,
            Ints::I8(&q),
            &scales,
            wu.axis as i64,
        );
        weight_scales.insert(wname.clone(), scales.clone());
        report.weight_scales.push((wname.clone(), scales));
        replaced.insert(wname.clone(), dq.clone());
        retired.insert(wname.clone());
        g.node[wu.node].input[wu.input] = dq;
    }
    report.quantized_weights = replaced.len();

    // Conv biases: int32 at scale s_x · s_w[c].
    for (ni, bname, act) in &biases {
        let wname = model.graph.as_ref().unwrap().node[*ni].input[1].clone();
        let (Some(ws), Some(&(sx, _))) = (weight_scales.get(&wname), act_params.get(act)) else {
            continue;
        };
        let t = *inits
            .get(bname.as_str())
            .expect("collected from initializers");
        let b = f32_values(t).map_err(|m| init_err(path, bname, m))?;
        if b.len() != ws.len() {
            return Err(init_err(
                path,
                bname,
                format!("{} biases for {} output channels", b.len(), ws.len()),
            ));
        }
        let scales: Vec<f32> = ws.iter().map(|s| s * sx).collect();
        let q: Vec<i32> = b
            .iter()
            .zip(&scales)
            .map(|(v, s)| if *s > 0.0 { (v / s).round() as i32 } else { 0 })
            .collect();
        let dq = dequantized_constant(
            &fresh,
            &mut new_inits,
            &mut pre_nodes,
            bname,
            &t.dims,
            Ints::I32(&q),
            &scales,
            0,
        );
        retired.insert(bname.clone());
        g.node[*ni].input[2] = dq;
    }

    // Rebuild the node list: weight DQs first, activation Q/DQ before their first consumer.
    let quantisable: HashSet<usize> = weights.iter().map(|w| w.node).collect();
    let mut nodes = pre_nodes;
    let mut emitted: HashSet<String> = HashSet::new();
    for (i, mut n) in std::mem::take(&mut g.node).into_iter().enumerate() {
        if quantisable.contains(&i) {
            let x = n.input[0].clone();
            if let Some((dq, pair)) = act_dq.get(&x) {
                if emitted.insert(x.clone()) {
                    nodes.extend(pair.iter().cloned());
                }
                n.input[0] = dq.clone();
            }
        }
        nodes.push(n);
    }
    g.node = nodes;
    // Float weights still read by a non-quantised node stay.
    let still_used: HashSet<String> = g
        .node
        .iter()
        .flat_map(|n| n.input.iter().cloned())
        .collect();
    g.initializer
        .retain(|t| !retired.contains(&t.name) || still_used.contains(&t.name));
    g.initializer.extend(new_inits);
    out.producer_name = "uavsafe (int8 QDQ)".into();
    Ok((out, report))
}

/// Every name a value or node has in `g`.
fn names_in_use(g: &GraphProto) -> HashSet<String> {
    let mut s: HashSet<String> = g.initializer.iter().map(|t| t.name.clone()).collect();
    for n in &g.node {
        s.extend(n.input.iter().cloned());
        s.extend(n.output.iter().cloned());
        s.insert(n.name.clone());
    }
    s.extend(g.input.iter().map(|v| v.name.clone()));
    s.extend(g.output.iter().map(|v| v.name.clone()));
    s
}

/// onnxruntime's asymmetric int8 parameters for the range [lo, hi] (extended to include 0).
pub fn activation_qparams(lo: f32, hi: f32) -> (f32, i8) {
    let (lo, hi) = (lo.min(0.0), hi.max(0.0));
    if hi - lo <= 0.0 {
        return (1.0, 0);
    }
    let scale = (hi - lo) / 255.0;
    let zp = (-128.0 - lo / scale).round().clamp(-128.0, 127.0) as i8;
    (scale, zp)
}

/// Symmetric per-channel int8 weights along `axis`: (values, per-channel scales).
fn quantize_weight(
    values: &[f32],
    dims: &[i64],
    axis: usize,
) -> Result<(Vec<i8>, Vec<f32>), String> {
    // Dims come from the file: a negative one, or a product past usize, is an error (a wrapped
    // product could match the value count and size the per-channel buffers from a forged dim).
    let fits = |why: &str| {
        format!(
            "shape {dims:?} does not fit {} values / axis {axis}: {why}",
            values.len()
        )
    };
    let dims: Vec<usize> = dims
        .iter()
        .map(|&d| usize::try_from(d))
        .collect::<Result<_, _>>()
        .map_err(|_| fits("expected non-negative dims"))?;
    let count = dims
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .ok_or_else(|| fits("the element count overflows"))?;
    if axis >= dims.len() || count != values.len() {
        return Err(fits("expected one value per element"));
    }
    if values.is_empty() {
        // Else a forged channel dim beside a zero one would size the scales alone.
        return Err(fits("expected a non-empty weight"));
    }
    let channels = dims[axis];
    let inner: usize = dims[axis + 1..].iter().product();
    let channel_of = |i: usize| (i / inner) % channels;
    let mut absmax = vec![0.0f32; channels];
    for (i, v) in values.iter().enumerate() {
        let c = channel_of(i);
        absmax[c] = absmax[c].max(v.abs());
    }
    let scales: Vec<f32> = absmax
        .iter()
        .map(|&m| if m > 0.0 { m / 127.0 } else { 1.0 })
        .collect();
    let q = values
        .iter()
        .enumerate()
        .map(|(i, v)| (v / scales[channel_of(i)]).round().clamp(-127.0, 127.0) as i8)
        .collect();
    Ok((q, scales))
}

/// Runs the float model in tract on every frame with `acts` as extra outputs and returns each
/// one's (min, max).
fn calibrate(
    model: &ModelProto,
    path: &Path,
    acts: &[String],
    (h, w): (usize, usize),
    calib: &[Vec<f32>],
    cfg: &QuantizeConfig,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Vec<(f32, f32)>, DeployError> {
    let RangeMethod::MinMax = cfg.method;
    if calib.is_empty() {
        return Err(qerr("no calibration frames"));
    }
    let mut aug = model.clone();
    let g = aug.graph.as_mut().expect("checked by the caller");
    let graph_inputs: HashSet<String> = g.input.iter().map(|i| i.name.clone()).collect();
    for a in acts {
        if !graph_inputs.contains(a) && !g.output.iter().any(|o| &o.name == a) {
            g.output.push(ValueInfoProto {
                name: a.clone(),
                ..Default::default()
            });
        }
    }
    let out_names: Vec<String> = g.output.iter().map(|o| o.name.clone()).collect();
    let terr =
        |e: TractError| DeployError::Tract(format!("{} (calibration): {e:#}", path.display()));
    let plan = tract_onnx::onnx()
        .model_for_proto_model(&aug)
        .and_then(|m| m.with_input_fact(0, f32::fact([1, 6, h, w]).into()))
        .and_then(|m| m.into_optimized())
        .and_then(|m| m.into_runnable())
        .map_err(terr)?;
    let index: HashMap<&str, usize> = out_names
        .iter()
        .enumerate()
        .map(|(i, o)| (o.as_str(), i))
        .collect();
    let mut ranges = vec![(f32::INFINITY, f32::NEG_INFINITY); acts.len()];
    for (k, frame) in calib.iter().enumerate() {
        if frame.len() != 6 * h * w {
            return Err(qerr(format!(
                "calibration frame {k}: {} values, expected 6×{h}×{w}",
                frame.len()
            )));
        }
        let x = Tensor::from_shape(&[1, 6, h, w], frame).map_err(terr)?;
        let outs = plan.run(tvec!(x.into())).map_err(terr)?;
        for (j, a) in acts.iter().enumerate() {
            let owned: Vec<f32>;
            let v: &[f32] = if graph_inputs.contains(a) {
                frame
            } else {
                owned = outs[index[a.as_str()]]
                    .to_plain_array_view::<f32>()
                    .map_err(terr)?
                    .iter()
                    .copied()
                    .collect();
                &owned
            };
            let r = &mut ranges[j];
            for &x in v {
                r.0 = r.0.min(x);
                r.1 = r.1.max(x);
            }
        }
        progress(k + 1, calib.len());
    }
    Ok(ranges)
}

/// Quantised integer values of a constant.
enum Ints<'a> {
    /// int8 (weights).
    I8(&'a [i8]),
    /// int32 (Conv biases).
    I32(&'a [i32]),
}

/// Adds the constant `base` as `q` (shape `dims`) behind a `DequantizeLinear` with per-channel
/// `scales` along `axis` and zero points 0: its three initialisers go to `inits`, the node to
/// `nodes`; returns the name of the dequantised value.
#[allow(clippy::too_many_arguments)]
fn dequantized_constant(
    fresh: &dyn Fn(&str, &str) -> String,
    inits: &mut Vec<TensorProto>,
    nodes: &mut Vec<NodeProto>,
    base: &str,
    dims: &[i64],
    q: Ints<'_>,
    scales: &[f32],
    axis: i64,
) -> String {
    let (qn, sn, zn, dq) = (
        fresh(base, "quantized"),
        fresh(base, "scale"),
        fresh(base, "zero_point"),
        fresh(base, "dequantized"),
    );
    let channels = [scales.len() as i64];
    match q {
        Ints::I8(v) => {
            inits.push(i8_tensor(&qn, dims, v));
            inits.push(i8_tensor(&zn, &channels, &vec![0; scales.len()]));
        }
        Ints::I32(v) => {
            inits.push(i32_tensor(&qn, dims, v));
            inits.push(i32_tensor(&zn, &channels, &vec![0; scales.len()]));
        }
    }
    inits.push(f32_tensor(&sn, &channels, scales));
    nodes.push(node(
        "DequantizeLinear",
        &fresh(base, "DequantizeLinear"),
        &[&qn, &sn, &zn],
        &dq,
        Some(axis),
    ));
    dq
}

fn node(op: &str, name: &str, inputs: &[&str], output: &str, axis: Option<i64>) -> NodeProto {
    NodeProto {
        input: inputs.iter().map(|s| s.to_string()).collect(),
        output: vec![output.to_string()],
        name: name.to_string(),
        op_type: op.to_string(),
        attribute: axis
            .map(|a| {
                vec![AttributeProto {
                    name: "axis".into(),
                    r#type: attribute_proto::AttributeType::Int as i32,
                    i: a,
                    ..Default::default()
                }]
            })
            .unwrap_or_default(),
        ..Default::default()
    }
}

fn f32_values(t: &TensorProto) -> Result<Vec<f32>, String> {
    if !t.raw_data.is_empty() {
        if !t.raw_data.len().is_multiple_of(4) {
            return Err(format!("raw_data of {} bytes is not f32", t.raw_data.len()));
        }
        Ok(t.raw_data
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect())
    } else {
        Ok(t.float_data.clone())
    }
}

fn f32_tensor(name: &str, dims: &[i64], v: &[f32]) -> TensorProto {
    TensorProto {
        name: name.into(),
        dims: dims.to_vec(),
        data_type: tensor_proto::DataType::Float as i32,
        raw_data: v.iter().flat_map(|x| x.to_le_bytes()).collect(),
        ..Default::default()
    }
}

fn i8_tensor(name: &str, dims: &[i64], v: &[i8]) -> TensorProto {
    TensorProto {
        name: name.into(),
        dims: dims.to_vec(),
        data_type: tensor_proto::DataType::Int8 as i32,
        raw_data: v.iter().map(|&x| x as u8).collect(),
        ..Default::default()
    }
}

fn i32_tensor(name: &str, dims: &[i64], v: &[i32]) -> TensorProto {
    TensorProto {
        name: name.into(),
        dims: dims.to_vec(),
        data_type: tensor_proto::DataType::Int32 as i32,
        raw_data: v.iter().flat_map(|x| x.to_le_bytes()).collect(),
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn activation_params_follow_onnxruntime() {
        // [0, 2.55]: scale 0.01, zero maps to -128.
        let (s, z) = activation_qparams(0.0, 2.55);
        assert!((s - 0.01).abs() < 1e-7);
        assert_eq!(z, -128);
        // Symmetric range: zero point near the middle.
        let (s, z) = activation_qparams(-1.0, 1.0);
        assert!((s - 2.0 / 255.0).abs() < 1e-7);
        assert!(z == 0 || z == -1, "{z}");
        // A range that excludes 0 is extended to it.
        let (s, _) = activation_qparams(1.0, 2.0);
        assert!((s - 2.0 / 255.0).abs() < 1e-7);
        assert_eq!(activation_qparams(0.0, 0.0), (1.0, 0));
    }

    #[test]
    fn weights_are_symmetric_per_channel() {
        // Two output channels (axis 0) of 3 values each.
        let v = [0.5, -1.0, 0.25, 2.0, 1.0, -0.5];
        let (q, s) = quantize_weight(&v, &[2, 3], 0).unwrap();
        assert_eq!(s, vec![1.0 / 127.0, 2.0 / 127.0]);
        assert_eq!(q, vec![64, -127, 32, 127, 64, -32]);
        // Axis 1 of a [3, 2] matrix: channels are columns.
        let (_, s) = quantize_weight(&[1.0, -4.0, 2.0, 0.0, -3.0, 1.0], &[3, 2], 1).unwrap();
        assert_eq!(s, vec![3.0 / 127.0, 4.0 / 127.0]);
        assert!(quantize_weight(&v, &[4, 3], 0).is_err());
    }

    #[test]
    fn a_forged_input_size_is_an_error_naming_the_file() {
        let path = Path::new("big.onnx");
        let mut m = conv_model(&[4, 6, 3, 3]);
        let g = m.graph.as_mut().unwrap();
        if let Some(tract_onnx::pb::type_proto::Value::TensorType(t)) =
            g.input[0].r#type.as_mut().unwrap().value.as_mut()
        {
            let d = &mut t.shape.as_mut().unwrap().dim;
            d[2].value =
                Some(tract_onnx::pb::tensor_shape_proto::dimension::Value::DimValue(1 << 31));
            d[3].value =
                Some(tract_onnx::pb::tensor_shape_proto::dimension::Value::DimValue(1 << 31));
        }
        let e = input_shape(&m, path).unwrap_err().to_string();
        assert!(e.contains("big.onnx") && e.contains("at most"), "{e}");
    }

    /// A file with the detector's input and one Conv whose weight dims are forged.
    fn conv_model(weight_dims: &[i64]) -> ModelProto {
        use tract_onnx::pb::{TensorShapeProto, TypeProto, tensor_shape_proto, type_proto};
        let dim = |v| tensor_shape_proto::Dimension {
            value: Some(tensor_shape_proto::dimension::Value::DimValue(v)),
            ..Default::default()
        };
        let input = ValueInfoProto {
            name: crate::engine::INPUT_NAME.into(),
            r#type: Some(TypeProto {
                value: Some(type_proto::Value::TensorType(type_proto::Tensor {
                    elem_type: tensor_proto::DataType::Float as i32,
                    shape: Some(TensorShapeProto {
                        dim: vec![dim(1), dim(6), dim(4), dim(4)],
                    }),
                })),
                ..Default::default()
            }),
            ..Default::default()
        };
        let mut w = f32_tensor("w", weight_dims, &[]);
        w.raw_data.clear();
        ModelProto {
            graph: Some(GraphProto {
                input: vec![input],
                node: vec![node("Conv", "conv", &["input", "w"], "y", None)],
                initializer: vec![w],
                ..Default::default()
            }),
            ..Default::default()
        }
    }

    #[test]
    fn forged_weight_dims_are_an_error_naming_file_and_tensor() {
        use prost::Message;
        let dir = tempfile::tempdir().unwrap();
        // 2^32 x 2^32 elements: the product wraps to 0 in usize, which matched the empty data and
        // sized a per-channel buffer of 2^32 floats (16 GiB) from the forged dim.
        // [2^40, 0, 3, 3]: zero elements, and a channel count that would size the scales.
        for dims in [
            vec![1 << 32, 1 << 32, 1, 1],
            vec![-1, 6, 3, 3],
            vec![1 << 40, 0, 3, 3],
        ] {
            let path = dir.path().join("forged.onnx");
            std::fs::write(&path, conv_model(&dims).encode_to_vec()).unwrap();
            let model = read_model(&path).unwrap();
            let e = quantize_with_ranges(&model, &path, (-1.0, 1.0))
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("forged.onnx") && e.contains("initializer `w`") && e.contains("shape"),
                "{e}"
            );
        }
    }
}
