//! TI mmWave out-of-box-demo UART stream parser (SDK 1.x/2.x and 3.x) and an SDK 1.x frame writer.
//!
//! A frame is a header (magic word `0x0102 0x0304 0x0506 0x0708`, version, totalPacketLen,
//! platform, frameNumber, timeCpuCycles, numDetectedObj, numTLVs, and in SDK 3.x subFrameNumber:
//! 36 or 40 bytes, little-endian) followed by `numTLVs` TLVs (u32 type, u32 payload length,
//! payload), padded to a multiple of 32 bytes. Detected objects are TLV 1: in SDK 3.x four `f32`
//! (x, y, z in m, radial velocity in m/s) per point, with TLV 7 giving `u16` SNR and noise in
//! 0.1 dB; in SDK 1.x a `u16 numObj, u16 xyzQFormat` descriptor then per object `u16 rangeIdx,
//! i16 dopplerIdx, u16 peakVal, i16 x, y, z` (metres in Q-format). The reader resynchronises on
//! the magic word and reports skipped garbage and truncated frames as [`UartIssue`]s.

mod reader;
mod writer;

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::types::Detection;

pub use reader::UartReader;
pub use writer::{V1Object, V3Point, write_frame_v1, write_frame_v3};

/// The frame magic word as it appears in the byte stream.
pub const MAGIC: [u8; 8] = [0x02, 0x01, 0x04, 0x03, 0x06, 0x05, 0x08, 0x07];

/// Header length of SDK 1.x/2.x (xWR14xx) frames.
pub const HEADER_LEN_V1: usize = 36;
/// Header length of SDK 3.x frames (with subFrameNumber).
pub const HEADER_LEN_V3: usize = 40;

/// The largest `totalPacketLen` accepted (a frame with every heatmap of a 64×64 cube is far below).
pub const MAX_PACKET_LEN: u32 = 1 << 20;

/// The out-of-box demo generation, which fixes the header and the object format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Sdk {
    /// SDK 1.x/2.x for the xWR14xx: 36-byte header, Q-format objects.
    V1,
    /// SDK 3.x: 40-byte header with subFrameNumber, float points plus side info.
    V3,
}

impl Sdk {
    /// Header length in bytes.
    pub fn header_len(self) -> usize {
        match self {
            Sdk::V1 => HEADER_LEN_V1,
            Sdk::V3 => HEADER_LEN_V3,
        }
    }
}

/// Parser options.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UartOptions {
    /// Force a generation; `None` detects it per frame from the header's SDK major version
    /// (3 or more: [`Sdk::V3`], else [`Sdk::V1`]).
    pub sdk: Option<Sdk>,
    /// Doppler bin width in m/s (SDK 1.x: velocity = dopplerIdx × v_res).
    pub v_res_mps: f32,
    /// Range bin width in m (SDK 1.x: range = rangeIdx × range_res).
    pub range_res_m: f32,
}

impl Default for UartOptions {
    /// Detect the SDK; the paper's radar (DESIGN.md §4): 0.12 m/s, 0.178 m.
    fn default() -> Self {
        UartOptions {
            sdk: None,
            v_res_mps: 0.12,
            range_res_m: 0.178,
        }
    }
}

/// One detected point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RadarPoint {
    /// Lateral position, m (radar frame: x right).
    pub x: f32,
    /// Position along boresight, m.
    pub y: f32,
    /// Height, m (z up).
    pub z: f32,
    /// Radial velocity, m/s.
    pub velocity_mps: f32,
    /// SNR in dB (SDK 3.x side info TLV 7).
    pub snr_db: Option<f32>,
    /// Noise in dB (SDK 3.x side info TLV 7).
    pub noise_db: Option<f32>,
    /// Range bin (SDK 1.x).
    pub range_idx: Option<u16>,
    /// Signed Doppler bin (SDK 1.x).
    pub doppler_idx: Option<i16>,
}

impl RadarPoint {
    /// Converts to a detection: range = |(x, y, z)|, azimuth = atan2(x, y), Doppler = velocity,
    /// SNR = `snr_db` (0 where the frame has no side info).
    pub fn to_detection(&self, t_us: i64, frame: u32) -> Detection {
        Detection {
            t_us,
            frame,
            range_m: (self.x * self.x + self.y * self.y + self.z * self.z).sqrt(),
            azimuth_rad: self.x.atan2(self.y),
            doppler_mps: self.velocity_mps,
            snr_db: self.snr_db.unwrap_or(0.0),
        }
    }
}

/// One decoded frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UartFrame {
    /// Byte offset of the frame's magic word in the stream.
    pub offset: u64,
    /// Generation it was decoded as.
    pub sdk: Sdk,
    /// The header's frameNumber.
    pub frame_number: u32,
    /// The header's timeCpuCycles.
    pub time_cpu_cycles: u32,
    /// SDK 3.x subFrameNumber (`None` for SDK 1.x).
    pub sub_frame_number: Option<u32>,
    /// Detected points.
    pub points: Vec<RadarPoint>,
    /// All TLVs other than the detected objects (and, in SDK 3.x, their side info), raw.
    pub other_tlvs: Vec<(u32, Vec<u8>)>,
}

/// What went wrong at one place in the stream (the parse goes on after it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum IssueKind {
    /// Bytes that are not part of a frame were skipped to the next magic word.
    Garbage,
    /// A frame ends (end of stream or next magic word) before its totalPacketLen.
    Truncated,
    /// A header field is impossible (packet length, object count).
    BadHeader,
    /// A TLV is malformed (length past the packet, wrong size for its object count).
    BadTlv,
    /// A TLV type the demo does not document (kept raw in `other_tlvs`).
    UnknownTlv,
}

/// An issue with its place in the stream.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct UartIssue {
    /// Byte offset in the stream where it starts.
    pub offset: u64,
    /// What kind of issue.
    pub kind: IssueKind,
    /// Human-readable detail (what was expected, what was found).
    pub message: String,
}

impl std::fmt::Display for UartIssue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "at byte {}: {:?}: {}",
            self.offset, self.kind, self.message
        )
    }
}

/// One item of the stream.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum UartItem {
    /// A decoded frame.
    Frame(UartFrame),
    /// Garbage skipped, a truncated or malformed frame.
    Issue(UartIssue),
}

/// Errors that stop the parse (I/O) or that the writer reports.
#[derive(Debug, thiserror::Error)]
pub enum UartError {
    /// Reading the stream failed.
    #[error("{file}: I/O error at byte {offset}")]
    Io {
        /// File name.
        file: String,
        /// Byte offset.
        offset: u64,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A value cannot be encoded by the writer.
    #[error("cannot encode: {0}")]
    Encode(String),
}

/// Counts over a whole UART log.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct UartSummary {
    /// SDK major generation of the first frame (1 or 3), `None` without frames.
    pub sdk: Option<u8>,
    /// Number of frames.
    pub frames: u64,
    /// Number of points over all frames.
    pub points: u64,
    /// Number of issues.
    pub issues: u64,
    /// First frame number.
    pub first_frame: Option<u32>,
    /// Last frame number.
    pub last_frame: Option<u32>,
}

/// Parses a whole UART log and counts frames, points and issues.
pub fn summarize(path: impl AsRef<Path>, opts: &UartOptions) -> Result<UartSummary, UartError> {
    let mut s = UartSummary::default();
    for item in UartReader::open(path, *opts)? {
        match item? {
            UartItem::Frame(f) => {
                s.sdk.get_or_insert(match f.sdk {
                    Sdk::V1 => 1,
                    Sdk::V3 => 3,
                });
                s.frames += 1;
                s.points += f.points.len() as u64;
                s.first_frame.get_or_insert(f.frame_number);
                s.last_frame = Some(f.frame_number);
            }
            UartItem::Issue(_) => s.issues += 1,
        }
    }
    Ok(s)
}
