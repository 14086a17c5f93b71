//! AEDAT 4.0 streaming reader and writer (events, frames, IMU, triggers), as DV and dv-processing
//! write it.
//!
//! Layout: `#!AER-DAT4.0\r\n`, a size-prefixed `IOHeader` flatbuffer (compression, position of the
//! file data table, XML info node describing the streams), then packets `(i32 stream id, i32 size,
//! payload)` whose payload is a compressed size-prefixed flatbuffer with a 4-character identifier
//! (EVTS, FRME, IMUS, TRIG), and at the end the `FileDataTable` (FTAB; compressed like the packets,
//! without a packet header). The header is written with `dataTablePosition = -1` and all defaults
//! forced into the buffer; [`AedatWriter::finish`] rebuilds it with the real position, which has
//! the same length, and writes it over the first one. See `aedat4.fbs` for the tables.

mod compression;
mod error;
mod info;
mod lz4_frame;
mod reader;
mod schema;
mod writer;

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::types::{Event, Frame, Imu, Trigger};

pub use compression::{Compression, MAX_PACKET_BYTES};
pub use error::AedatError;
pub use reader::{AedatReader, DataTableEntry, decode_event_packet, read_data_table};
pub use writer::AedatWriter;

/// The file magic line.
pub const MAGIC: &[u8; 14] = b"#!AER-DAT4.0\r\n";

/// What a stream carries, from its type identifier.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum StreamKind {
    /// `EVTS`: DVS events.
    Events,
    /// `FRME`: APS frames.
    Frames,
    /// `IMUS`: IMU samples.
    Imu,
    /// `TRIG`: triggers.
    Triggers,
    /// Any other type identifier; packets are returned as raw flatbuffer bytes.
    Other,
}

impl StreamKind {
    /// Maps a type identifier (`EVTS`, `FRME`, `IMUS`, `TRIG`) to a kind.
    pub fn from_identifier(id: &str) -> StreamKind {
        match id {
            "EVTS" => StreamKind::Events,
            "FRME" => StreamKind::Frames,
            "IMUS" => StreamKind::Imu,
            "TRIG" => StreamKind::Triggers,
            _ => StreamKind::Other,
        }
    }

    /// The type identifier of a known kind (`None` for [`StreamKind::Other`]).
    pub fn identifier(self) -> Option<&'static str> {
        match self {
            StreamKind::Events => Some("EVTS"),
            StreamKind::Frames => Some("FRME"),
            StreamKind::Imu => Some("IMUS"),
            StreamKind::Triggers => Some("TRIG"),
            StreamKind::Other => None,
        }
    }
}

/// One stream as described by the file's info node.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct StreamInfo {
    /// Stream id (the `i32` in each packet header).
    pub id: i32,
    /// The stream's name (`originalOutputName`, e.g. "events"); the id as text when absent.
    pub name: String,
    /// What it carries.
    pub kind: StreamKind,
    /// The type identifier as written (e.g. "EVTS").
    pub type_identifier: String,
    /// `(sizeX, sizeY)` = (width, height) where the info node gives them.
    pub size: Option<(u16, u16)>,
}

/// One decoded packet.
#[derive(Debug, Clone, PartialEq)]
pub enum Packet {
    /// An event packet.
    Events {
        /// Stream id.
        stream: i32,
        /// The events, in file order.
        events: Vec<Event>,
    },
    /// A frame packet (one frame per packet).
    Frame {
        /// Stream id.
        stream: i32,
        /// The frame.
        frame: Frame,
    },
    /// An IMU packet.
    Imu {
        /// Stream id.
        stream: i32,
        /// The samples, in file order.
        samples: Vec<Imu>,
    },
    /// A trigger packet.
    Triggers {
        /// Stream id.
        stream: i32,
        /// The triggers, in file order.
        triggers: Vec<Trigger>,
    },
    /// A packet of a stream with another type identifier: the decompressed flatbuffer.
    Other {
        /// Stream id.
        stream: i32,
        /// The stream's type identifier.
        type_identifier: String,
        /// The decompressed, size-prefixed flatbuffer.
        bytes: Vec<u8>,
    },
}

impl Packet {
    /// The packet's stream id.
    pub fn stream(&self) -> i32 {
        match self {
            Packet::Events { stream, .. }
            | Packet::Frame { stream, .. }
            | Packet::Imu { stream, .. }
            | Packet::Triggers { stream, .. }
            | Packet::Other { stream, .. } => *stream,
        }
    }
}

/// A stream to create with [`AedatWriter`]; its id is its index in the list.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct StreamSpec {
    /// Stream name (written as `originalOutputName`: "events", "frames", "imu", "triggers").
    pub name: String,
    /// What it carries ([`StreamKind::Other`] is not writable).
    pub kind: StreamKind,
    /// `(width, height)`, written as `sizeX`/`sizeY` (events and frames).
    pub size: Option<(u16, u16)>,
}

impl StreamSpec {
    /// A stream spec.
    pub fn new(name: impl Into<String>, kind: StreamKind, size: Option<(u16, u16)>) -> Self {
        StreamSpec {
            name: name.into(),
            kind,
            size,
        }
    }
}

/// Counts over a whole file, from [`summarize`].
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct AedatSummary {
    /// Width of the first event (else frame) stream that declares a size.
    pub width: Option<u16>,
    /// Height of that stream.
    pub height: Option<u16>,
    /// Number of events (all event streams).
    pub events: u64,
    /// Number of ON events.
    pub events_on: u64,
    /// Number of frames.
    pub frames: u64,
    /// Number of IMU samples.
    pub imu: u64,
    /// Number of triggers.
    pub triggers: u64,
    /// Smallest event timestamp, µs.
    pub t_first_us: Option<i64>,
    /// Largest event timestamp, µs.
    pub t_last_us: Option<i64>,
}

/// Reads a whole file packet by packet and counts what it holds.
pub fn summarize(path: impl AsRef<Path>) -> Result<AedatSummary, AedatError> {
    let reader = AedatReader::open(path)?;
    let sized = reader
        .streams()
        .iter()
        .filter(|s| s.size.is_some())
        .min_by_key(|s| (s.kind != StreamKind::Events, s.id))
        .and_then(|s| s.size);
    let mut sum = AedatSummary {
        width: sized.map(|s| s.0),
        height: sized.map(|s| s.1),
        ..AedatSummary::default()
    };
    for packet in reader {
        match packet? {
            Packet::Events { events, .. } => {
                sum.events += events.len() as u64;
                sum.events_on += events.iter().filter(|e| e.on).count() as u64;
                for e in &events {
                    sum.t_first_us = Some(sum.t_first_us.map_or(e.t_us, |t| t.min(e.t_us)));
                    sum.t_last_us = Some(sum.t_last_us.map_or(e.t_us, |t| t.max(e.t_us)));
                }
            }
            Packet::Frame { .. } => sum.frames += 1,
            Packet::Imu { samples, .. } => sum.imu += samples.len() as u64,
            Packet::Triggers { triggers, .. } => sum.triggers += triggers.len() as u64,
            Packet::Other { .. } => {}
        }
    }
    Ok(sum)
}
