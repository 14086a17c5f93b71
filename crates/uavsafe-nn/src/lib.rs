//! uavsafe-nn: the cross-fusion SqueezeNet detector of the paper (Fig. 4) in burn, its loss
//! (berHu + cross-entropy), modality dropout (BlackIn, SAUL) and the two-phase training loop.
//!
//! Model code has no backend type parameter: burn 0.22 tensors take their backend from their
//! `Device` (see [`backend`]).

pub mod augment;
pub mod backend;
pub mod bench;
pub mod berhu;
pub mod checkpoint;
pub mod config;
pub mod conv_kernel;
pub mod conv_op;
pub mod data_parallel;
pub mod dropout;
pub mod error;
pub mod fire;
pub mod fire_kernel;
pub mod fire_op;
mod flex_tensor;
pub mod gemm_conv;
pub mod heads;
pub mod highway;
pub mod im2col;
mod init;
pub mod max_pool;
pub mod model;
pub mod predict;
pub mod sample;
pub mod squeezenet;
pub mod synthetic;
mod tile;
pub mod train;
pub mod warm_start;

pub use augment::Augment;
pub use backend::{BackendConfig, BackendKind, DEFAULT_BACKEND, set_libtorch_threads};
pub use bench::{BenchResult, bench_train};
pub use checkpoint::{EpochLoss, TrainState, load_model, load_model_with_state};
pub use config::{LrSchedule, Phase, Selection, TrainConfig};
pub use dropout::{Curriculum, DropoutSchedule, Stage};
pub use error::{NnError, Result};
pub use model::{Model, ModelConfig, ModelOutput, Variant};
pub use predict::{Prediction, predict, predict_batch};
pub use sample::{SampleSource, TrainSample, VecSource};
pub use squeezenet::SqueezeNetVersion;
pub use synthetic::SyntheticSource;
pub use train::{Progress, TrainReport, resume, train};

/// The burn version this crate is built against, re-exported for users that need `Device`/`Tensor`.
pub use burn;
