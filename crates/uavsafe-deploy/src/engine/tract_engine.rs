//! The tract engine: the ONNX file loaded, optimised and made runnable once, by tract (pure Rust).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use tract_linalg::multithread::{Executor, multithread_tract_scope};
use tract_onnx::prelude::*;

use super::{BOX_OUTPUT, Engine, EngineOutput, PRESENCE_OUTPUT, check_input, output_from_flat};
use crate::error::DeployError;
use crate::onnx_io::{input_shape, read_model};

type Plan = Arc<TypedRunnableModel>;

/// An ONNX file run by tract.
pub struct TractEngine {
    path: PathBuf,
    /// The parsed file, kept to build a plan per batch size.
    proto: tract_onnx::pb::ModelProto,
    /// Optimised plans by batch size.
    plans: HashMap<usize, Plan>,
    fixed_batch: Option<usize>,
    dims: (usize, usize),
    executor: Executor,
    outputs: [usize; 2],
}

fn tract_err(path: &Path, e: impl std::fmt::Display) -> DeployError {
    DeployError::Tract(format!("{}: {e:#}", path.display()))
}

impl TractEngine {
    /// Loads and optimises the ONNX file at `path`, to run with `threads` threads: a plan for its
    /// fixed batch, or for batch 1 when the batch is symbolic (other sizes get one on first use).
    pub fn open(path: &Path, threads: usize) -> Result<Self, DeployError> {
        let proto = read_model(path)?;
        let (fixed_batch, h, w) = input_shape(&proto, path)?;
        let graph = proto.graph.as_ref().expect("input_shape checked the graph");
        let out_index = |name: &str| {
            graph
                .output
                .iter()
                .position(|o| o.name == name)
                .ok_or_else(|| DeployError::Model {
                    path: path.to_path_buf(),
                    message: format!("no graph output named {name:?}"),
                })
        };
        let outputs = [out_index(BOX_OUTPUT)?, out_index(PRESENCE_OUTPUT)?];
        let executor = if threads > 1 {
            Executor::multithread(threads)
        } else {
            Executor::SingleThread
        };
        let mut engine = TractEngine {
            path: path.to_path_buf(),
            proto,
            plans: HashMap::new(),
            fixed_batch,
            dims: (h, w),
            executor,
            outputs,
        };
        engine.plan(fixed_batch.unwrap_or(1))?;
        Ok(engine)
    }

    /// The plan for `batch` samples: the file with its input fixed to `[batch, 6, H, W]`,
    /// optimised and made runnable on first use.
    fn plan(&mut self, batch: usize) -> Result<Plan, DeployError> {
        if let Some(p) = self.plans.get(&batch) {
            return Ok(p.clone());
        }
        if let Some(n) = self.fixed_batch.filter(|&n| n != batch) {
            return Err(DeployError::Input(format!(
                "{} takes a batch of {n}, asked for {batch}",
                self.path.display()
            )));
        }
        let (h, w) = self.dims;
        let fact = f32::fact([batch, uavsafe_nn::model::INPUT_CHANNELS, h, w]);
        let plan = multithread_tract_scope(self.executor.clone(), || {
            tract_onnx::onnx()
                .model_for_proto_model(&self.proto)
                .and_then(|m| m.with_input_fact(0, fact.into()))
                .and_then(|m| m.into_optimized())
                .and_then(|m| m.into_runnable())
        })
        .map_err(|e| tract_err(&self.path, e))?;
        self.plans.insert(batch, plan.clone());
        Ok(plan)
    }

    fn run(&mut self, input: &[f32], batch: usize) -> Result<EngineOutput, DeployError> {
        let (h, w) = self.dims;
        let plan = self.plan(batch)?;
        let x = Tensor::from_shape(&[batch, uavsafe_nn::model::INPUT_CHANNELS, h, w], input)
            .map_err(|e| tract_err(&self.path, e))?;
        let out = multithread_tract_scope(self.executor.clone(), || plan.run(tvec!(x.into())))
            .map_err(|e| tract_err(&self.path, e))?;
        let get = |i: usize| {
            out[i]
                .to_plain_array_view::<f32>()
                .map(|a| a.iter().copied().collect::<Vec<f32>>())
                .map_err(|e| tract_err(&self.path, e))
        };
        let b = get(self.outputs[0])?;
        let p = get(self.outputs[1])?;
        output_from_flat(&b, &p, batch)
    }
}

impl Engine for TractEngine {
    fn name(&self) -> &'static str {
        "tract"
    }

    fn input_dims(&self) -> (usize, usize) {
        self.dims
    }

    fn infer(&mut self, input: &[f32], batch: usize) -> Result<EngineOutput, DeployError> {
        check_input(input, batch, self.dims)?;
        match self.fixed_batch {
            // A file exported for one batch size runs larger batches sample by sample.
            Some(1) if batch != 1 => {
                let per = input.len() / batch;
                let mut all = EngineOutput {
                    boxes: Vec::with_capacity(batch),
                    presence: Vec::with_capacity(batch),
                };
                for chunk in input.chunks_exact(per) {
                    let o = self.run(chunk, 1)?;
                    all.boxes.extend(o.boxes);
                    all.presence.extend(o.presence);
                }
                Ok(all)
            }
            _ => self.run(input, batch),
        }
    }
}
