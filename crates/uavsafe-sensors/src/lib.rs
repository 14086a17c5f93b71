//! Sensor data types and the real file formats a DAVIS346 + TI mmWave rig writes.
//!
//! - [`types`]: events, frames, IMU samples, triggers and radar detections, in the units of DESIGN.md §3.
//! - [`camera`]: the pinhole camera model (DESIGN.md §3) and the drone-mounted sensor geometry.
//! - [`aedat`]: AEDAT 4.0 streaming reader and writer (events, frames, IMU, triggers).
//! - [`ti_uart`]: TI mmWave out-of-box-demo UART stream parser (SDK 1.x/2.x and 3.x).

pub mod aedat;
pub mod camera;
pub mod ti_uart;
pub mod types;

pub use types::{
    Detection, Event, Frame, Imu, PACKED_EVENT_BYTES, PixelFormat, Trigger, packed_event_records,
};
