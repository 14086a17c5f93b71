//! Evaluation of one trained model under test-time sensor ablations (`uavsafe eval`): it lives in
//! uavsafe-pipeline, below this crate and uavsafe-deploy; re-exported here for the old paths.

pub use uavsafe_pipeline::dataset::{open_test_dataset, spec_for_recording};
pub use uavsafe_pipeline::evaluate::{ModelEvaluation, evaluate_model, summarize};
