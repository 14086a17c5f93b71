//! uavsafe-eval: detection metrics (PR curve at IoU 0.5, peak F1, AP), aggregation over seeds and
//! folds, paired block-bootstrap intervals, PR plots and sample-frame images, and the experiment
//! report (results.json, report.md).

pub mod aggregate;
pub mod bench;
pub mod bootstrap;
pub mod error;
pub mod folds;
pub mod metrics;
pub mod panels;
pub mod plot;
pub mod pr;
pub mod report;

pub use aggregate::{MeanStd, relative_gain_pct};
pub use bootstrap::{
    Arm, BootstrapConfig, Claim, Contrast, Replicates, SampleSize, Verdict, bootstrap,
};
pub use error::EvalError;
pub use folds::{
    FoldData, FoldEvaluation, HEIGHT_BINS, HeightShare, Summary, evaluate_folds, height_shares,
};
pub use metrics::{BBox, IOU_THRESHOLD, Prediction, Truth, iou};
pub use pr::{PeakF1, PrCurve, PrPoint};
pub use report::{Interim, Results, RunResult, StageTime, Vocabulary, write_report};
