//! Where a simulated acquisition goes: a recording folder (through `uavsafe_data::RecordingWriter`)
//! or memory (tests, benchmarks).

use uavsafe_sensors::{Detection, Event, Frame, Imu, Trigger};

use crate::error::SimError;
use crate::labels::FrameLabel;

/// Receives the sensor streams of one acquisition, each in non-decreasing time.
pub trait RecordingSink {
    /// DVS events.
    fn events(&mut self, ev: &[Event]) -> Result<(), SimError>;
    /// One APS frame.
    fn frame(&mut self, f: &Frame) -> Result<(), SimError>;
    /// IMU samples.
    fn imu(&mut self, s: &[Imu]) -> Result<(), SimError>;
    /// Triggers (the radar's frame-start pulse on the camera's sync input).
    fn triggers(&mut self, t: &[Trigger]) -> Result<(), SimError>;
    /// The detections of one radar frame (possibly none).
    fn detections(&mut self, d: &[Detection]) -> Result<(), SimError>;
    /// One altimeter reading.
    fn altitude(&mut self, t_us: i64, height_m: f32) -> Result<(), SimError>;
    /// The label of one RGB frame.
    fn label(&mut self, l: &FrameLabel) -> Result<(), SimError>;
}

/// Keeps everything in memory.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MemorySink {
    /// DVS events.
    pub events: Vec<Event>,
    /// APS frames.
    pub frames: Vec<Frame>,
    /// IMU samples.
    pub imu: Vec<Imu>,
    /// Triggers.
    pub triggers: Vec<Trigger>,
    /// Radar detections.
    pub detections: Vec<Detection>,
    /// Radar frames delivered (with or without detections).
    pub radar_frames: usize,
    /// Altimeter readings `(t_us, height_m)`.
    pub altitude: Vec<(i64, f32)>,
    /// Labels.
    pub labels: Vec<FrameLabel>,
    /// When `false`, events and frame pixels are counted but not kept.
    pub keep_bulk: bool,
    /// Number of events received.
    pub event_count: usize,
}

impl MemorySink {
    /// A sink keeping everything.
    pub fn new() -> Self {
        MemorySink {
            keep_bulk: true,
            ..Default::default()
        }
    }
}

impl RecordingSink for MemorySink {
    fn events(&mut self, ev: &[Event]) -> Result<(), SimError> {
        self.event_count += ev.len();
        if self.keep_bulk {
            self.events.extend_from_slice(ev);
        }
        Ok(())
    }
    fn frame(&mut self, f: &Frame) -> Result<(), SimError> {
        let mut f = f.clone();
        if !self.keep_bulk {
            f.pixels = Vec::new();
        }
        self.frames.push(f);
        Ok(())
    }
    fn imu(&mut self, s: &[Imu]) -> Result<(), SimError> {
        self.imu.extend_from_slice(s);
        Ok(())
    }
    fn triggers(&mut self, t: &[Trigger]) -> Result<(), SimError> {
        self.triggers.extend_from_slice(t);
        Ok(())
    }
    fn detections(&mut self, d: &[Detection]) -> Result<(), SimError> {
        self.radar_frames += 1;
        self.detections.extend_from_slice(d);
        Ok(())
    }
    fn altitude(&mut self, t_us: i64, height_m: f32) -> Result<(), SimError> {
        self.altitude.push((t_us, height_m));
        Ok(())
    }
    fn label(&mut self, l: &FrameLabel) -> Result<(), SimError> {
        self.labels.push(*l);
        Ok(())
    }
}
