//! [`Merged`]: every sensor stream of a recording as one iterator in `t_us` order, streaming.
//!
//! The AEDAT streams are read by one reader each (so memory holds one packet per stream, never the
//! whole event stream); event packets are split where an item of another stream falls inside
//! them, so the output is in time order whenever each stream is. Ties are broken in the order
//! Altitude, Detection, Imu, Events, Frame, Label: the events at a frame's timestamp come before
//! it, the label after it. A stream that is out of order inside itself is passed through in file
//! order (items are then ordered by their first timestamp only).

use std::collections::VecDeque;

use uavsafe_sensors::{Detection, Event, Frame, Imu};

use crate::error::DataError;
use crate::label::Label;
use crate::recording::Recording;
use crate::tables::AltitudeSample;

/// One item of [`Merged`].
#[derive(Debug, Clone, PartialEq)]
pub enum SensorItem {
    /// A run of DVS events in time order (part of one AEDAT packet).
    Events(Vec<Event>),
    /// An APS frame.
    Frame(Frame),
    /// An IMU sample.
    Imu(Imu),
    /// A radar detection.
    Detection(Detection),
    /// An altimeter sample.
    Altitude(AltitudeSample),
    /// A frame label.
    Label(Label),
}

impl SensorItem {
    /// Timestamp (of the first event for a batch).
    pub fn t_us(&self) -> i64 {
        match self {
            SensorItem::Events(e) => e.first().map_or(i64::MIN, |e| e.t_us),
            SensorItem::Frame(f) => f.t_us,
            SensorItem::Imu(s) => s.t_us,
            SensorItem::Detection(d) => d.t_us,
            SensorItem::Altitude(a) => a.t_us,
            SensorItem::Label(l) => l.t_us,
        }
    }
}

type Stream<T> = Box<dyn Iterator<Item = Result<T, DataError>>>;

/// Time-ordered merge of all streams of a [`Recording`].
pub struct Merged {
    events: Stream<Vec<Event>>,
    ev_buf: Vec<Event>,
    ev_pos: usize,
    frames: Stream<Frame>,
    frame_head: Option<Frame>,
    imu: Stream<Vec<Imu>>,
    imu_buf: VecDeque<Imu>,
    radar: std::iter::Peekable<std::vec::IntoIter<Detection>>,
    altitude: std::iter::Peekable<std::vec::IntoIter<AltitudeSample>>,
    labels: std::iter::Peekable<std::vec::IntoIter<Label>>,
    done: bool,
}

const ALT: usize = 0;
const DET: usize = 1;
const IMU: usize = 2;
const EVT: usize = 3;
const FRM: usize = 4;
const LAB: usize = 5;

impl Merged {
    pub(crate) fn new(rec: &Recording) -> Result<Self, DataError> {
        Ok(Merged {
            events: Box::new(rec.event_batches()?),
            ev_buf: Vec::new(),
            ev_pos: 0,
            frames: Box::new(rec.frames()?),
            frame_head: None,
            imu: Box::new(rec.imu_batches()?),
            imu_buf: VecDeque::new(),
            radar: rec.detections().to_vec().into_iter().peekable(),
            altitude: rec.altimeter().samples().to_vec().into_iter().peekable(),
            labels: rec.labels().to_vec().into_iter().peekable(),
            done: false,
        })
    }

    fn fill(&mut self) -> Result<(), DataError> {
        while self.ev_pos >= self.ev_buf.len() {
            match self.events.next() {
                Some(b) => {
                    self.ev_buf = b?;
                    self.ev_pos = 0;
                }
                None => break,
            }
        }
        if self.frame_head.is_none()
            && let Some(f) = self.frames.next()
        {
            self.frame_head = Some(f?);
        }
        while self.imu_buf.is_empty() {
            match self.imu.next() {
                Some(b) => self.imu_buf.extend(b?),
                None => break,
            }
        }
        Ok(())
    }

    fn heads(&mut self) -> [Option<i64>; 6] {
        [
            self.altitude.peek().map(|a| a.t_us),
            self.radar.peek().map(|d| d.t_us),
            self.imu_buf.front().map(|s| s.t_us),
            self.ev_buf.get(self.ev_pos).map(|e| e.t_us),
            self.frame_head.as_ref().map(|f| f.t_us),
            self.labels.peek().map(|l| l.t_us),
        ]
    }
}

impl Iterator for Merged {
    type Item = Result<SensorItem, DataError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        if let Err(e) = self.fill() {
            self.done = true;
            return Some(Err(e));
        }
        let heads = self.heads();
        let mut best: Option<(i64, usize)> = None;
        for (k, t) in heads.iter().enumerate() {
            if let Some(t) = *t
                && best.is_none_or(|(bt, _)| t < bt)
            {
                best = Some((t, k));
            }
        }
        let Some((_, k)) = best else {
            self.done = true;
            return None;
        };
        let item = match k {
            ALT => SensorItem::Altitude(self.altitude.next()?),
            DET => SensorItem::Detection(self.radar.next()?),
            IMU => SensorItem::Imu(self.imu_buf.pop_front()?),
            FRM => SensorItem::Frame(self.frame_head.take()?),
            LAB => SensorItem::Label(self.labels.next()?),
            _ => {
                // Events up to the next item of another stream (ties go to the earlier stream kind).
                let mut limit = i64::MAX;
                for (j, t) in heads.iter().enumerate() {
                    if let Some(t) = *t
                        && j != EVT
                    {
                        limit = limit.min(if j < EVT { t.saturating_sub(1) } else { t });
                    }
                }
                let rest = &self.ev_buf[self.ev_pos..];
                let n = rest.iter().take_while(|e| e.t_us <= limit).count().max(1);
                let out = rest[..n].to_vec();
                self.ev_pos += n;
                SensorItem::Events(out)
            }
        };
        Some(Ok(item))
    }
}
