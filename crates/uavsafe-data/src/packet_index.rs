//! Random access into an AEDAT 4.0 file: one streaming pass records where each packet starts and
//! ends (as [`AedatReader`] reports it) and what it holds; later any packet
//! is decoded alone by feeding the reader the file header followed by that packet's bytes.

use std::fs::File;
use std::io::{Cursor, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use uavsafe_sensors::aedat::{AedatReader, Packet, StreamKind};

use crate::error::DataError;

/// Where one packet lies in the file and the time span of its elements.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PacketRef {
    /// Byte offset of the 8-byte packet header.
    pub offset: u64,
    /// Bytes of header + payload.
    pub len: u64,
    /// Smallest element timestamp, µs.
    pub t_first: i64,
    /// Largest element timestamp, µs.
    pub t_last: i64,
}

/// One APS frame of the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameRef {
    /// Frame timestamp, µs.
    pub t_us: i64,
    /// Index of the frame in the frames stream (= `Label::frame`).
    pub ordinal: u32,
    /// The packet holding it.
    pub packet: PacketRef,
}

/// Index of the frame and event packets of one AEDAT file.
#[derive(Debug, Clone)]
pub struct PacketIndex {
    path: PathBuf,
    header: Vec<u8>,
    /// Frames of the first frames stream, in file order.
    pub frames: Vec<FrameRef>,
    /// Event packets of the first events stream, sorted by `t_first`.
    pub events: Vec<PacketRef>,
    max_event_span: i64,
}

impl PacketIndex {
    /// Builds the index in one pass over `path`.
    pub fn build(path: &Path) -> Result<Self, DataError> {
        let mut reader = AedatReader::open(path)?;
        let header_len = reader.packet_offset();
        let first = |kind| {
            reader
                .streams()
                .iter()
                .find(|s| s.kind == kind)
                .map(|s| s.id)
        };
        let (ev_id, fr_id) = (first(StreamKind::Events), first(StreamKind::Frames));
        let mut frames = Vec::new();
        let mut events = Vec::new();
        // Not `for p in reader.by_ref()`: the loop asks the reader where each packet was.
        #[allow(clippy::while_let_on_iterator)]
        while let Some(p) = reader.next() {
            let p = p?;
            let (start, end) = (reader.packet_offset(), reader.packet_end());
            let span = |t_first, t_last| PacketRef {
                offset: start,
                len: end - start,
                t_first,
                t_last,
            };
            match &p {
                Packet::Events { stream, events: ev }
                    if Some(*stream) == ev_id && !ev.is_empty() =>
                {
                    let (mut lo, mut hi) = (i64::MAX, i64::MIN);
                    for e in ev {
                        lo = lo.min(e.t_us);
                        hi = hi.max(e.t_us);
                    }
                    // The span is subtracted later (the look-back of `event_packets`): a packet
                    // whose span does not fit i64 would wrap there.
                    if hi.checked_sub(lo).is_none() {
                        return Err(DataError::at(
                            path,
                            start,
                            format!(
                                "an event packet whose timestamps span at most {} µs, found {lo} to {hi}",
                                i64::MAX
                            ),
                        ));
                    }
                    events.push(span(lo, hi));
                }
                Packet::Frame { stream, frame } if Some(*stream) == fr_id => {
                    frames.push(FrameRef {
                        t_us: frame.t_us,
                        ordinal: frames.len() as u32,
                        packet: span(frame.t_us, frame.t_us),
                    });
                }
                _ => {}
            }
        }
        let mut header = vec![0u8; header_len as usize];
        let mut f = File::open(path).map_err(|e| DataError::io(path, e))?;
        f.read_exact(&mut header)
            .map_err(|e| DataError::io(path, e))?;
        events.sort_by_key(|p| p.t_first);
        let max_event_span = events
            .iter()
            .map(|p| p.t_last - p.t_first) // checked when each packet was indexed
            .max()
            .unwrap_or(0);
        Ok(PacketIndex {
            path: path.to_path_buf(),
            header,
            frames,
            events,
            max_event_span,
        })
    }

    /// The indexed file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Decodes the packet `p`.
    pub fn read(&self, p: &PacketRef) -> Result<Packet, DataError> {
        let mut f = File::open(&self.path).map_err(|e| DataError::io(&self.path, e))?;
        f.seek(SeekFrom::Start(p.offset))
            .map_err(|e| DataError::io(&self.path, e))?;
        let src = Cursor::new(&self.header[..]).chain(f.take(p.len));
        let name = format!("{} (packet at byte {})", self.path.display(), p.offset);
        // One packet: nothing to read ahead.
        let mut reader = AedatReader::from_reader(src, name.clone())?.with_read_ahead(0);
        match reader.next() {
            Some(r) => Ok(r?),
            None => Err(DataError::parse(
                &self.path,
                0,
                format!(
                    "no packet at byte {}: the file changed since it was indexed",
                    p.offset
                ),
            )),
        }
    }

    /// The event packets whose time span meets `[t0, t1)`.
    pub fn event_packets(&self, t0: i64, t1: i64) -> impl Iterator<Item = &PacketRef> {
        let a = self
            .events
            .partition_point(|p| p.t_first < t0.saturating_sub(self.max_event_span));
        let b = self.events.partition_point(|p| p.t_first < t1);
        self.events[a..b.max(a)]
            .iter()
            .filter(move |p| p.t_last >= t0)
    }

    /// The events of `[t0, t1)` (whole packets are decoded; events outside are dropped).
    pub fn events_in(&self, t0: i64, t1: i64) -> Result<Vec<uavsafe_sensors::Event>, DataError> {
        let mut out = Vec::new();
        for p in self.event_packets(t0, t1) {
            if let Packet::Events { events, .. } = self.read(p)? {
                out.extend(events.into_iter().filter(|e| e.t_us >= t0 && e.t_us < t1));
            }
        }
        Ok(out)
    }

    /// Decodes frame `k` (file order).
    pub fn frame(&self, k: usize) -> Result<uavsafe_sensors::Frame, DataError> {
        let r = self.frames.get(k).ok_or_else(|| {
            DataError::invalid(
                self.path.display().to_string(),
                format!("frame {k} of {}", self.frames.len()),
            )
        })?;
        match self.read(&r.packet)? {
            Packet::Frame { frame, .. } => Ok(frame),
            _ => Err(DataError::parse(
                &self.path,
                0,
                format!(
                    "packet at byte {} is not a frame: the file changed since it was indexed",
                    r.packet.offset
                ),
            )),
        }
    }
}
