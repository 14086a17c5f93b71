//! uavsafe-deploy: taking a trained detector to a device — ONNX export, int8 quantisation, and
//! the inference engines (burn flex, tract, onnxruntime) behind one [`engine::Engine`] trait.

pub mod bench;
pub mod engine;
pub mod error;
pub mod evaluate;
pub mod export;
pub mod onnx_io;
pub mod quantize;

pub use engine::{Engine, EngineKind, EngineOutput, open_engine};
pub use error::DeployError;
