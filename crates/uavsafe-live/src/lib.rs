//! uavsafe-live: live detection on a recording replayed as sensor streams.
//!
//! - [`replay`]: the streams in time order and the input tensor T at each RGB frame, built as
//!   training builds it, never looking ahead.
//! - [`health`]: the sensor-health monitor (flags with reasons, zeroing of failed modalities).
//! - [`watchdog`]: the clock, timing checks of every stream (backwards, ahead) and the output
//!   deadline, so that a stopped APS stream still gives one degraded output per frame period.
//! - [`detector`]: the loop over frames with an inference closure, per-frame results and a summary.
//! - [`latency`]: mean, std and p99 of per-frame times. [`annotate`]: an annotated GIF.
//!
//! No ML framework here: the inference step is passed in (the CLI wires an engine).

pub mod annotate;
pub mod detector;
pub mod error;
pub mod health;
pub mod latency;
pub mod replay;
pub mod watchdog;

pub use detector::{DetectOptions, DetectSummary, FrameResult, detect};
pub use error::LiveError;
pub use health::{Fault, FaultKind, HealthConfig, HealthMonitor, HealthReport, Modality, Zeroing};
pub use replay::{LiveFrame, LiveItem, LiveStream, LiveTensorizer, Replay};
pub use uavsafe_data::Prediction;
pub use watchdog::Watchdog;
