//! FMCW radar (TI AWR1443-like, 79 GHz, 2 TX × 4 RX TDM-MIMO) signal model and on-chip detection chain.
//!
//! - [`params`]: [`RadarParams`] (paper Table I, DESIGN.md §4) and the quantities derived from them.
//! - [`synth`]: [`synthesize`], the IF signal of eq. 2 for point [`Scatterer`]s plus thermal noise.
//! - [`cube`]: [`AdcCube`], one frame of complex ADC samples `[chirp][antenna][sample]`.
//! - [`window`], [`spectrum`]: range and Doppler FFTs, the range–Doppler map.
//! - [`cfar`]: cell-averaging CFAR and its design false-alarm probability.
//! - [`angle`]: TDM-MIMO phase compensation and the angle FFT.
//! - [`detect`](mod@detect): the chain from cube to [`uavsafe_sensors::Detection`]s.
//! - [`npy`]: `.npy` reader for the real OpenRadar capture.

pub mod angle;
pub mod cfar;
pub mod cube;
pub mod detect;
pub mod error;
pub mod npy;
pub mod params;
pub mod spectrum;
pub mod synth;
pub mod window;

pub use cube::AdcCube;
pub use detect::{CfarHit, Detector, DetectorConfig, detect, try_detect};
pub use error::RadarError;
pub use num_complex::Complex32;
pub use params::{ChirpConfig, RadarParams};
pub use spectrum::{
    RangeDoppler, RangeDopplerProcessor, range_doppler_map, range_doppler_map_with,
};
pub use synth::{Scatterer, synthesize, synthesize_clean};
pub use window::Window;
