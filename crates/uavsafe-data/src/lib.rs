//! uavsafe-data: the recording folder format v1 and the preprocessing of the paper (eqs. 7–9).
//!
//! - [`meta`], [`tables`], [`label`], [`writer`], [`recording`], [`merged`], [`dataset`]: the recording
//!   folder (DESIGN.md §5) and the dataset manifest.
//! - [`convert`]: a real DV .aedat4 + TI UART log + altimeter CSV into a recording folder.
//! - [`dvs`]: DVS frames by eq. 8. [`altimeter`]: altitude interpolation.
//! - [`homography`], [`projection`], [`calibration`]: radar columns by eq. 9 and the homography M.
//! - [`clutter`]: static-clutter rejection on a flying drone (ego-velocity fitted on the detections).
//! - [`tensor`], [`frame_dataset`]: the 6-channel input tensor and a lazy dataset over recordings.
//! - [`folds`]: the paper's 5-fold protocol. [`preview`]: PNG/GIF previews.

pub mod altimeter;
pub mod calibration;
pub mod clutter;
pub mod convert;
pub mod dataset;
pub mod dvs;
pub mod error;
pub mod folds;
pub mod frame_dataset;
pub mod homography;
pub mod label;
pub mod merged;
pub mod meta;
pub mod packet_index;
pub mod prediction;
pub mod preview;
pub mod projection;
pub mod recording;
pub mod tables;
pub mod tensor;
pub mod writer;

pub use calibration::Calibration;
pub use dataset::{DatasetEntry, DatasetManifest};
pub use error::DataError;
pub use frame_dataset::{CacheConfig, CacheDtype, FrameDataset, Sample};
pub use label::Label;
pub use merged::{Merged, SensorItem};
#[allow(deprecated)]
pub use meta::Mode;
pub use meta::{Difficulty, FlightMode, RadarSummary, RecordingMeta};
pub use prediction::Prediction;
pub use recording::Recording;
pub use tensor::{TensorBuilder, TensorSpec};
pub use writer::RecordingWriter;
