//! Sensor sample types shared by every crate: DVS events, APS frames, IMU, triggers, radar detections.
//!
//! Time is integer microseconds (`i64`) on one clock for all sensors (DESIGN.md §3).

use serde::{Deserialize, Serialize};

/// One DVS event: pixel `(x, y)` (origin top-left) changed its log intensity by a threshold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Event {
    /// Timestamp in microseconds.
    pub t_us: i64,
    /// Column, 0 at the left.
    pub x: u16,
    /// Row, 0 at the top.
    pub y: u16,
    /// `true` for an ON (brightness increase) event, `false` for OFF.
    pub on: bool,
}

/// Bytes of one record of [`packed_event_records`].
pub const PACKED_EVENT_BYTES: usize = 13;

/// `events` as packed little-endian records `(t i64, x i16, y i16, p u8)`, 13 bytes each: the
/// layout a numpy structured dtype reads with `np.fromfile` (how the Python bench peers,
/// `bench/peers.py`, take events from us).
pub fn packed_event_records(events: &[Event]) -> Vec<u8> {
    let mut b = Vec::with_capacity(PACKED_EVENT_BYTES * events.len());
    for e in events {
        b.extend_from_slice(&e.t_us.to_le_bytes());
        b.extend_from_slice(&(e.x as i16).to_le_bytes());
        b.extend_from_slice(&(e.y as i16).to_le_bytes());
        b.push(e.on as u8);
    }
    b
}

/// Pixel layout of an APS frame, as the AEDAT 4.0 frame format names them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum PixelFormat {
    /// One byte per pixel.
    Gray,
    /// Three bytes per pixel, blue first (OpenCV / DV order).
    Bgr,
    /// Four bytes per pixel, blue first, alpha last.
    Bgra,
}

impl PixelFormat {
    /// Bytes per pixel.
    pub fn channels(self) -> usize {
        match self {
            PixelFormat::Gray => 1,
            PixelFormat::Bgr => 3,
            PixelFormat::Bgra => 4,
        }
    }
}

/// One APS (intensity) frame.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Frame {
    /// Frame timestamp in microseconds (DV: the start-of-frame / reference time).
    pub t_us: i64,
    /// Exposure start in microseconds.
    pub exposure_begin_us: i64,
    /// Exposure end in microseconds.
    pub exposure_end_us: i64,
    /// Width in pixels.
    pub width: u16,
    /// Height in pixels.
    pub height: u16,
    /// Pixel layout of `pixels`.
    pub format: PixelFormat,
    /// Row-major pixel bytes, `width * height * format.channels()` long.
    pub pixels: Vec<u8>,
}

impl Frame {
    /// The (R, G, B) value of pixel `(x, y)`; a gray frame gives the same value three times.
    pub fn rgb(&self, x: usize, y: usize) -> [u8; 3] {
        let c = self.format.channels();
        let i = (y * self.width as usize + x) * c;
        match self.format {
            PixelFormat::Gray => [self.pixels[i]; 3],
            PixelFormat::Bgr | PixelFormat::Bgra => {
                [self.pixels[i + 2], self.pixels[i + 1], self.pixels[i]]
            }
        }
    }
}

/// One inertial sample of the DAVIS IMU.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Imu {
    /// Timestamp in microseconds.
    pub t_us: i64,
    /// Temperature in °C.
    pub temperature_c: f32,
    /// Acceleration (x, y, z) in g, camera axes.
    pub accel_g: [f32; 3],
    /// Angular rate (x, y, z) in degrees per second, camera axes.
    pub gyro_dps: [f32; 3],
    /// Magnetic field (x, y, z) in µT (zero where the sensor has no magnetometer).
    pub mag_ut: [f32; 3],
}

/// One trigger (external signal or camera-internal marker), as AEDAT 4.0 `Trigger`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Trigger {
    /// Timestamp in microseconds.
    pub t_us: i64,
    /// The AEDAT 4.0 `TriggerSource` value (e.g. 0 timestamp reset, 2 external signal rising edge,
    /// 6 APS frame start, 7 APS frame end, 8 APS exposure start, 9 APS exposure end).
    pub source: i8,
}

/// One radar detection as the radar's on-chip chain reports it (DESIGN.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// Timestamp of the radar frame in microseconds.
    pub t_us: i64,
    /// Radar frame number.
    pub frame: u32,
    /// Slant range in metres.
    pub range_m: f32,
    /// Azimuth from boresight in radians, positive to the right.
    pub azimuth_rad: f32,
    /// Radial (Doppler) velocity in m/s, positive moving away.
    pub doppler_mps: f32,
    /// Signal-to-noise ratio in dB.
    pub snr_db: f32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packed_records_are_little_endian_in_field_order() {
        let ev = [Event {
            t_us: 0x0102_0304_0506_0708,
            x: 345,
            y: 259,
            on: true,
        }];
        let b = packed_event_records(&ev);
        assert_eq!(b.len(), PACKED_EVENT_BYTES);
        assert_eq!(b[..8], [8, 7, 6, 5, 4, 3, 2, 1]);
        assert_eq!(b[8..10], 345u16.to_le_bytes());
        assert_eq!(b[10..12], 259u16.to_le_bytes());
        assert_eq!(b[12], 1);
    }
}
