//! uavsafe-experiment: the paper's experiments end to end (simulate → train → evaluate under sensor
//! faults → report), resumable, over the library crates.
//!
//! - [`plan`]: presets (`tiny`, `quick`, `study`, `paper`) and the five compared models.
//! - [`learning`]: learning curves from every run's `losses.csv`.
//! - [`sensor_set`]: test-time sensor ablations (which modalities are zeroed), from
//!   uavsafe-pipeline.
//! - [`evaluate`]: `uavsafe eval` of one model, from uavsafe-pipeline.
//! - [`source`]: the data crate's dataset as the training crate's sample source.
//! - [`runner`]: the resumable experiment itself.
//! - [`claims`]: the paper's comparisons, judged by a paired block bootstrap.
//! - [`names`]: what the report calls the models, sensor sets and conditions.
//! - [`timing`]: wall and CPU time per stage.

pub mod claims;
pub mod error;
pub mod evaluate;
pub mod learning;
pub mod names;
pub mod plan;
pub mod runner;
pub mod source;
pub mod timing;

/// The sensor-set vocabulary, shared with deploy and the CLI (it lives in uavsafe-pipeline).
pub use uavsafe_pipeline::sensor_set;

pub use error::ExperimentError;
pub use evaluate::{ModelEvaluation, evaluate_model, open_test_dataset, summarize};
pub use plan::{
    DatasetSummary, ExperimentPlan, FoldPlan, MachineEstimate, ModelKind, PlanEstimate, SimPlan,
    TestCondition,
};
pub use runner::{Context, Event, report_so_far, run};
pub use source::DatasetSource;
pub use uavsafe_pipeline::SensorSet;
