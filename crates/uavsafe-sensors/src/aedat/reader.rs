//! Streaming AEDAT 4.0 reader: header, then packets, read ahead in bounded batches and decoded
//! in parallel, returned in file order.

use std::collections::VecDeque;
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::Path;

use super::compression::{MAX_PACKET_BYTES, decompress};
use super::schema::{
    self, EventPacket, FileDataTable, FrameTable, ImuPacket, IoHeader, TriggerPacket,
};
use super::{AedatError, Compression, MAGIC, Packet, StreamInfo, StreamKind, info};
use crate::types::{Event, Frame, PixelFormat, Trigger};
use rayon::prelude::*;

/// The largest IOHeader accepted (the info node XML of a few streams is a few KiB).
const MAX_HEADER_BYTES: u64 = 16 << 20;

/// Streaming reader of an AEDAT 4.0 file; iterate it for packets.
///
/// Reading stops at the file data table (when the header gives its position) or at the end of
/// the input. After a framing error (truncation, bad packet size) the iterator ends; after an
/// error inside one packet (a flatbuffer that does not verify, a bad field) it goes on with the next.
///
/// The reader reads up to [`DEFAULT_READ_AHEAD`] compressed bytes of packets ahead (see
/// [`AedatReader::with_read_ahead`]) and decompresses and decodes them on rayon's threads while
/// it reads the next batch; the packets, their offsets and their errors come out in file order,
/// as one at a time would give them.
pub struct AedatReader<R> {
    inner: R,
    name: String,
    pos: u64,
    packet_at: u64,
    compression: Compression,
    data_table_position: Option<u64>,
    streams: Vec<StreamInfo>,
    /// Bytes read past the last batch's packets (the start of the next), for the next batch.
    carry: Vec<u8>,
    finished: bool,
    packet_end: u64,
    read_ahead: usize,
    /// A packet header read but left for the next batch: (offset, stream, size).
    peeked: Option<(u64, i32, usize)>,
    /// Decoded packets not yet returned: (header offset, end offset, packet).
    ready: VecDeque<(u64, u64, Result<Packet, AedatError>)>,
    /// The framing error that ended the last batch, returned after its packets.
    pending: Option<AedatError>,
    /// Batch buffers to reuse.
    spare: Vec<Vec<u8>>,
    /// The batch read while the one before it was decoded, not yet decoded itself.
    next_raw: Option<RawBatch>,
}

/// Packets read from the input but not yet decompressed and decoded: their bytes, read with as
/// few reads as the read-ahead allows straight into one buffer, and where each payload lies in it.
struct RawBatch {
    data: Vec<u8>,
    packets: Vec<RawPacket>,
}

/// One packet of a [`RawBatch`].
struct RawPacket {
    at: u64,
    stream: i32,
    payload: std::ops::Range<usize>,
}

/// How many compressed bytes [`AedatReader`] reads ahead by default and decodes in parallel.
pub const DEFAULT_READ_AHEAD: usize = 1 << 20;
/// The most packets one batch holds (DV's event packets are a few KiB).
const MAX_BATCH: usize = 256;
/// A decompression buffer larger than this is freed after its packet rather than kept.
const KEEP_SCRATCH: usize = 16 << 20;

thread_local! {
    /// Each thread's decompression buffer (grow-only, so not zeroed for every packet).
    static SCRATCH: std::cell::RefCell<Vec<u8>> = const { std::cell::RefCell::new(Vec::new()) };
}

impl AedatReader<BufReader<File>> {
    /// Opens a file.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, AedatError> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let f = File::open(path).map_err(|e| AedatError::io(&name, 0, e))?;
        AedatReader::from_reader(BufReader::with_capacity(1 << 16, f), name)
    }
}

/// Reads up to `n` bytes into `buf` (cleared); allocation grows with the bytes actually read.
fn read_up_to<R: Read>(r: &mut R, n: u64, buf: &mut Vec<u8>) -> std::io::Result<usize> {
    buf.clear();
    r.by_ref().take(n).read_to_end(buf)
}

impl<R: Read> AedatReader<R> {
    /// Reads the magic line and the IOHeader from `reader`; `name` is used in error messages.
    pub fn from_reader(mut reader: R, name: impl Into<String>) -> Result<Self, AedatError> {
        let name = name.into();
        let mut buf = Vec::new();
        let got = read_up_to(&mut reader, MAGIC.len() as u64, &mut buf)
            .map_err(|e| AedatError::io(&name, 0, e))?;
        if got < MAGIC.len() || buf[..] != MAGIC[..] {
            return Err(AedatError::format(
                &name,
                0,
                format!(
                    "the AEDAT 4.0 magic \"#!AER-DAT4.0\\r\\n\", found {:?}",
                    String::from_utf8_lossy(&buf)
                ),
            ));
        }
        let hpos = MAGIC.len() as u64;
        let mut size = [0u8; 4];
        let got =
            read_up_to(&mut reader, 4, &mut buf).map_err(|e| AedatError::io(&name, hpos, e))?;
        if got < 4 {
            return Err(AedatError::format(
                &name,
                hpos,
                "a 4-byte IOHeader size, the file ends",
            ));
        }
        size.copy_from_slice(&buf);
        let hsize = u32::from_le_bytes(size) as u64;
        if !(8..=MAX_HEADER_BYTES).contains(&hsize) {
            return Err(AedatError::format(
                &name,
                hpos,
                format!("an IOHeader size of 8..={MAX_HEADER_BYTES} bytes, found {hsize}"),
            ));
        }
        let mut hbuf = size.to_vec();
        let got = reader
            .by_ref()
            .take(hsize)
            .read_to_end(&mut hbuf)
            .map_err(|e| AedatError::io(&name, hpos, e))?;
        if (got as u64) < hsize {
            return Err(AedatError::format(
                &name,
                hpos,
                format!("an IOHeader of {hsize} bytes, the file ends after {got}"),
            ));
        }
        if !flatbuffers::buffer_has_identifier(&hbuf, "IOHE", true) {
            return Err(AedatError::format(
                &name,
                hpos,
                "an IOHeader flatbuffer with identifier IOHE",
            ));
        }
        let header =
            schema::verified::<IoHeader>(&hbuf).map_err(|source| AedatError::Flatbuffer {
                file: name.clone(),
                offset: hpos,
                what: "IOHeader".into(),
                source: Box::new(source),
            })?;
        let code = header.compression();
        let compression = Compression::from_code(code).ok_or_else(|| {
            AedatError::format(
                &name,
                hpos,
                format!("an IOHeader compression of 0..=4 (NONE, LZ4, LZ4_HIGH, ZSTD, ZSTD_HIGH), found {code}"),
            )
        })?;
        let data_start = hpos + 4 + hsize;
        let dtp = header.data_table_position();
        let data_table_position = if dtp < 0 {
            None
        } else if (dtp as u64) < data_start {
            return Err(AedatError::format(
                &name,
                hpos,
                format!(
                    "a dataTablePosition of -1 or at least {data_start} (the end of the header), found {dtp}"
                ),
            ));
        } else {
            Some(dtp as u64)
        };
        let xml = header.info_node().ok_or_else(|| {
            AedatError::format(&name, hpos, "an IOHeader with an infoNode string")
        })?;
        let streams = info::parse(xml, &name, hpos)?;
        Ok(AedatReader {
            inner: reader,
            name,
            pos: data_start,
            packet_at: data_start,
            compression,
            data_table_position,
            streams,
            carry: Vec::new(),
            finished: false,
            packet_end: data_start,
            read_ahead: DEFAULT_READ_AHEAD,
            peeked: None,
            ready: VecDeque::new(),
            pending: None,
            spare: Vec::new(),
            next_raw: None,
        })
    }

    /// The streams the header describes.
    pub fn streams(&self) -> &[StreamInfo] {
        &self.streams
    }

    /// The compression of the packets.
    pub fn compression(&self) -> Compression {
        self.compression
    }

    /// Byte offset of the file data table, if the header gives one.
    pub fn data_table_position(&self) -> Option<u64> {
        self.data_table_position
    }

    /// The name used in error messages.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Byte offset of the 8-byte header of the packet returned last (the end of the file header
    /// before the first): where an error about that packet's content points.
    pub fn packet_offset(&self) -> u64 {
        self.packet_at
    }

    /// Byte offset just past the packet returned last (its header offset plus 8 plus its size):
    /// with [`AedatReader::packet_offset`], the packet's span in the file, whatever the reader has
    /// read ahead.
    pub fn packet_end(&self) -> u64 {
        self.packet_end
    }

    /// Reads up to `bytes` compressed bytes of packets ahead (at least one packet) and decodes them
    /// in parallel; 0 reads and decodes one packet at a time, for an input that is a live stream.
    pub fn with_read_ahead(mut self, bytes: usize) -> Self {
        self.read_ahead = bytes;
        self
    }

    fn next_packet(&mut self) -> Option<Result<Packet, AedatError>> {
        if self.ready.is_empty() {
            self.refill();
        }
        if let Some((at, end, p)) = self.ready.pop_front() {
            self.packet_at = at;
            self.packet_end = end;
            return Some(p);
        }
        self.pending.take().map(Err)
    }

    /// Decodes the next batch into `ready`: the one read ahead last time, or one read now. While
    /// it decodes on rayon's threads this thread reads the batch after it, so that reading the
    /// file overlaps decoding (unless packets are read one at a time, or the input has ended).
    fn refill(&mut self) {
        let more = |s: &Self| s.pending.is_none() && !s.finished;
        let current = match self.next_raw.take() {
            Some(batch) => batch,
            None if more(self) => self.read_batch(),
            None => return,
        };
        if current.packets.is_empty() {
            return;
        }
        let pipelined = self.read_ahead > 0 && rayon::current_num_threads() > 1 && more(self);
        let (streams, name) = (self.streams.clone(), self.name.clone());
        let compression = self.compression;
        let decode = |batch: &RawBatch| decode_batch(&streams, compression, &name, batch);
        let done = if pipelined {
            let mut done = Vec::new();
            let next = rayon::in_place_scope(|scope| {
                scope.spawn(|_| done = decode(&current));
                self.read_batch()
            });
            self.next_raw = Some(next);
            done
        } else {
            decode(&current)
        };
        self.ready.extend(done);
        if current.data.capacity() <= KEEP_SCRATCH {
            self.spare.push(current.data);
        }
    }

    /// Reads packets up to the read-ahead, and while the sum of their decompressed bounds stays
    /// within [`MAX_PACKET_BYTES`] (a packet that would pass either waits for the next batch, unless
    /// it is the first). A framing error ends the batch and waits in `pending`.
    fn read_batch(&mut self) -> RawBatch {
        let mut data = self.spare.pop().unwrap_or_default();
        data.clear();
        data.append(&mut self.carry);
        let mut packets: Vec<RawPacket> = Vec::new();
        // Where the next unread byte of `data` is.
        let mut cur = 0usize;
        let (mut bytes, mut bound) = (0usize, 0u64);
        loop {
            let header = match self.peeked.take() {
                Some(h) => Ok(Some(h)),
                None => self.read_header(&mut data, &mut cur),
            };
            let (at, stream, size) = match header {
                Ok(Some(h)) => h,
                Ok(None) => break,
                Err(e) => {
                    self.pending = Some(e);
                    break;
                }
            };
            // The batch's decompressed bound stays that of one packet (at most
            // MAX_PACKET_BYTES), whatever the compression's ratio.
            let b = self.compression.max_decompressed(size as u64);
            if !packets.is_empty()
                && (bytes + size > self.read_ahead || bound + b > MAX_PACKET_BYTES)
            {
                self.peeked = Some((at, stream, size));
                break;
            }
            match self.read_payload(at, stream, size, &mut data, &mut cur) {
                Ok(p) => {
                    bytes += size;
                    bound += b;
                    packets.push(p);
                }
                Err(e) => {
                    self.pending = Some(e);
                    break;
                }
            }
            if bytes >= self.read_ahead || packets.len() >= MAX_BATCH {
                break;
            }
        }
        // What was read past this batch's packets starts the next one (at most a packet, since
        // reads ahead stop at the read-ahead).
        self.carry.extend_from_slice(&data[cur..]);
        RawBatch { data, packets }
    }

    /// Reads from the input until `data` holds `need` bytes or the input ends: as one read of up
    /// to the read-ahead where that is more, straight into `data`, which grows only with the bytes
    /// that arrive (a size from an untrusted header never allocates ahead of them).
    fn fill(&mut self, data: &mut Vec<u8>, need: usize) -> std::io::Result<()> {
        while data.len() < need {
            let want = (need - data.len()).max(self.read_ahead.saturating_sub(data.len()));
            if (&mut self.inner).take(want as u64).read_to_end(data)? == 0 {
                break;
            }
        }
        Ok(())
    }

    /// Reads the next 8-byte packet header: `(offset, stream, size)`, or `None` at the end of the
    /// packets. Every framing error ends the reader.
    fn read_header(
        &mut self,
        data: &mut Vec<u8>,
        cur: &mut usize,
    ) -> Result<Option<(u64, i32, usize)>, AedatError> {
        if self.finished {
            return Ok(None);
        }
        let at = self.pos;
        let fail = |s: &mut Self, offset: u64, expected: String| {
            s.finished = true;
            Err(AedatError::format(&s.name, offset, expected))
        };
        if let Some(dtp) = self.data_table_position {
            if at == dtp {
                self.finished = true;
                return Ok(None);
            }
            if at > dtp {
                return fail(
                    self,
                    at,
                    format!("packets to end exactly at the file data table (byte {dtp})"),
                );
            }
        }
        if let Err(e) = self.fill(data, *cur + 8) {
            self.finished = true;
            return Err(AedatError::io(&self.name, at, e));
        }
        let got = (data.len() - *cur).min(8);
        if got == 0 {
            if let Some(dtp) = self.data_table_position {
                return fail(
                    self,
                    at,
                    format!(
                        "a packet header; the file ends before the file data table at byte {dtp}"
                    ),
                );
            }
            self.finished = true;
            return Ok(None);
        }
        if got < 8 {
            return fail(
                self,
                at,
                format!(
                    "an 8-byte packet header (stream id, size), the file ends after {got} bytes"
                ),
            );
        }
        let h = &data[*cur..*cur + 8];
        *cur += 8;
        let stream = i32::from_le_bytes([h[0], h[1], h[2], h[3]]);
        let size = i32::from_le_bytes([h[4], h[5], h[6], h[7]]);
        if size <= 0 || size as u64 > MAX_PACKET_BYTES {
            return fail(
                self,
                at + 4,
                format!("a packet size of 1..={MAX_PACKET_BYTES} bytes, found {size}"),
            );
        }
        let payload_at = at + 8;
        if let Some(dtp) = self.data_table_position
            && payload_at + size as u64 > dtp
        {
            return fail(
                self,
                at + 4,
                format!(
                    "a packet that ends before the file data table at byte {dtp}; its size {size} reaches byte {}",
                    payload_at + size as u64
                ),
            );
        }
        Ok(Some((at, stream, size as usize)))
    }

    /// Reads the payload of the packet whose header [`Self::read_header`] gave.
    fn read_payload(
        &mut self,
        at: u64,
        stream: i32,
        size: usize,
        data: &mut Vec<u8>,
        cur: &mut usize,
    ) -> Result<RawPacket, AedatError> {
        let payload_at = at + 8;
        if let Err(e) = self.fill(data, *cur + size) {
            self.finished = true;
            return Err(AedatError::io(&self.name, payload_at, e));
        }
        let got = (data.len() - *cur).min(size);
        if got < size {
            self.finished = true;
            return Err(AedatError::format(
                &self.name,
                payload_at,
                format!(
                    "a packet payload of {size} bytes (stream {stream}), the file ends after {got}"
                ),
            ));
        }
        let payload = *cur..*cur + size;
        *cur += size;
        self.pos = payload_at + size as u64;
        Ok(RawPacket {
            at,
            stream,
            payload,
        })
    }
}

/// Decompresses and decodes the payload `raw` (at file offset `at`) of a packet of `stream`,
/// with `buf` as the decompression buffer.
fn decode_packet(
    streams: &[StreamInfo],
    compression: Compression,
    name: &str,
    stream: i32,
    at: u64,
    raw: &[u8],
    buf: &mut Vec<u8>,
) -> Result<Packet, AedatError> {
    let info = streams.iter().find(|s| s.id == stream).ok_or_else(|| {
        AedatError::format(
            name,
            at - 8,
            format!(
                "a stream id declared in the header ({:?}), found {stream}",
                streams.iter().map(|s| s.id).collect::<Vec<_>>()
            ),
        )
    })?;
    // Exactly the size prefix plus the bytes it announces (decompress checks both).
    let n = decompress(compression, raw, buf, name, at)?;
    let buf = &buf[..n];
    let ident = info.type_identifier.as_str();
    if buf.len() < 8 {
        return Err(AedatError::format(
            name,
            at,
            format!(
                "a size-prefixed {ident} flatbuffer, found only {} bytes",
                buf.len()
            ),
        ));
    }
    if ident.len() == 4 && buf.get(8..12) != Some(ident.as_bytes()) {
        return Err(AedatError::format(
            name,
            at,
            format!(
                "a packet with file identifier {ident} (stream {stream}), found {:?}",
                String::from_utf8_lossy(buf.get(8..12).unwrap_or(&[]))
            ),
        ));
    }
    let fb_err = |source: flatbuffers::InvalidFlatbuffer| AedatError::Flatbuffer {
        file: name.to_string(),
        offset: at,
        what: format!("{ident} packet"),
        source: Box::new(source),
    };
    match info.kind {
        StreamKind::Events => {
            let p = schema::verified::<EventPacket>(buf).map_err(fb_err)?;
            let (bytes, n) = p.elements();
            let mut events = Vec::new();
            let (neg, max_x, max_y) = decode_events(bytes, n, &mut events);
            if neg < 0 {
                return Err(AedatError::format(
                    name,
                    at,
                    "events with non-negative x and y",
                ));
            }
            if let Some((w, h)) = info.size
                && !events.is_empty()
                && (max_x >= w || max_y >= h)
            {
                return Err(AedatError::format(
                    name,
                    at,
                    format!(
                        "events inside the stream's {w}x{h} pixels, found x up to {max_x}, y up to {max_y}"
                    ),
                ));
            }
            Ok(Packet::Events { stream, events })
        }
        StreamKind::Frames => {
            let f = schema::verified::<FrameTable>(buf).map_err(fb_err)?;
            let format = match f.format() {
                0 => PixelFormat::Gray,
                16 => PixelFormat::Bgr,
                24 => PixelFormat::Bgra,
                other => {
                    return Err(AedatError::format(
                        name,
                        at,
                        format!("a frame format of 0 (GRAY), 16 (BGR) or 24 (BGRA), found {other}"),
                    ));
                }
            };
            let (w, h) = (f.size_x(), f.size_y());
            if w < 0 || h < 0 {
                return Err(AedatError::format(
                    name,
                    at,
                    format!("a non-negative frame size, found {w}x{h}"),
                ));
            }
            let px = f.pixels();
            let need = w as usize * h as usize * format.channels();
            if px.len() != need {
                return Err(AedatError::format(
                    name,
                    at,
                    format!(
                        "{need} pixel bytes for a {w}x{h} {format:?} frame, found {}",
                        px.len()
                    ),
                ));
            }
            Ok(Packet::Frame {
                stream,
                frame: Frame {
                    t_us: f.timestamp(),
                    exposure_begin_us: f.exposure_begin(),
                    exposure_end_us: f.exposure_end(),
                    width: w as u16,
                    height: h as u16,
                    format,
                    pixels: px.to_vec(),
                },
            })
        }
        StreamKind::Imu => {
            let p = schema::verified::<ImuPacket>(buf).map_err(fb_err)?;
            let samples = p.samples().map_err(|pos| {
                AedatError::format(
                    name,
                    at,
                    format!(
                        "an IMUS packet whose IMU tables lie within it and within their sizes; the one at byte {pos} of the decompressed packet does not"
                    ),
                )
            })?;
            Ok(Packet::Imu { stream, samples })
        }
        StreamKind::Triggers => {
            let p = schema::verified::<TriggerPacket>(buf).map_err(fb_err)?;
            let triggers = p
                .elements()
                .map(|v| {
                    v.iter()
                        .map(|t| Trigger {
                            t_us: t.timestamp(),
                            source: t.source(),
                        })
                        .collect()
                })
                .unwrap_or_default();
            Ok(Packet::Triggers { stream, triggers })
        }
        StreamKind::Other => Ok(Packet::Other {
            stream,
            type_identifier: info.type_identifier.clone(),
            bytes: buf.to_vec(),
        }),
    }
}

/// Verifies and decodes one decompressed, size-prefixed EVTS flatbuffer into `out` (cleared
/// first). Coordinates are only checked to be non-negative (there is no stream size here).
pub fn decode_event_packet(buf: &[u8], out: &mut Vec<Event>) -> Result<(), AedatError> {
    let fb_err = |source| AedatError::Flatbuffer {
        file: "<buffer>".into(),
        offset: 0,
        what: "EVTS packet".into(),
        source: Box::new(source),
    };
    if buf.get(8..12) != Some(b"EVTS") {
        return Err(AedatError::format(
            "<buffer>",
            0,
            "a size-prefixed flatbuffer with identifier EVTS",
        ));
    }
    let p = schema::verified::<EventPacket>(buf).map_err(fb_err)?;
    let (bytes, n) = p.elements();
    let (neg, _, _) = decode_events(bytes, n, out);
    if neg < 0 {
        return Err(AedatError::format(
            "<buffer>",
            0,
            "events with non-negative x and y",
        ));
    }
    Ok(())
}

/// Decompresses and decodes `batch` (in parallel when it holds several packets and rayon has
/// several threads): (header offset, end offset, packet) of each, in file order.
fn decode_batch(
    streams: &[StreamInfo],
    compression: Compression,
    name: &str,
    batch: &RawBatch,
) -> Vec<(u64, u64, Result<Packet, AedatError>)> {
    let decode = |p: &RawPacket| {
        let raw = &batch.data[p.payload.clone()];
        let r = SCRATCH.with_borrow_mut(|buf| {
            let r = decode_packet(streams, compression, name, p.stream, p.at + 8, raw, buf);
            if buf.len() > KEEP_SCRATCH {
                *buf = Vec::new();
            }
            r
        });
        (p.at, p.at + 8 + raw.len() as u64, r)
    };
    let packets = &batch.packets;
    if packets.len() > 1 && rayon::current_num_threads() > 1 {
        let mut done = Vec::with_capacity(packets.len());
        packets.par_iter().map(decode).collect_into_vec(&mut done);
        done
    } else {
        packets.iter().map(decode).collect()
    }
}

/// Decodes `n` raw 16-byte event structs; returns (OR of all x and y, max x, max y) so the caller
/// can reject negative or out-of-sensor coordinates without a branch per event.
#[inline]
fn decode_events(bytes: &[u8], n: usize, out: &mut Vec<Event>) -> (i16, u16, u16) {
    let (raw, _) = bytes[..n * 16].as_chunks::<16>();
    out.clear();
    out.reserve_exact(n);
    // The copy, then the reductions in a pass of their own: carried inside the copy, the three
    // running values halve its speed.
    out.extend(raw.iter().map(|c| {
        let [t0, t1, t2, t3, t4, t5, t6, t7, x0, x1, y0, y1, p, ..] = *c;
        Event {
            t_us: i64::from_le_bytes([t0, t1, t2, t3, t4, t5, t6, t7]),
            x: u16::from_le_bytes([x0, x1]),
            y: u16::from_le_bytes([y0, y1]),
            on: p != 0,
        }
    }));
    let (mut neg, mut mx, mut my) = (0i16, 0u16, 0u16);
    for e in out.iter() {
        neg |= (e.x | e.y) as i16;
        mx = mx.max(e.x);
        my = my.max(e.y);
    }
    (neg, mx, my)
}

impl<R: Read> Iterator for AedatReader<R> {
    type Item = Result<Packet, AedatError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_packet()
    }
}

/// One row of a file data table (FTAB).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct DataTableEntry {
    /// Byte offset of the packet payload (just past its 8-byte packet header).
    pub byte_offset: i64,
    /// Stream id.
    pub stream: i32,
    /// Packet payload size in bytes (compressed).
    pub size: i32,
    /// Number of elements in the packet (events, samples, triggers; 1 for a frame).
    pub num_elements: i64,
    /// Timestamp of the first element, µs.
    pub t_start: i64,
    /// Timestamp of the last element, µs.
    pub t_end: i64,
}

/// Reads the file data table of a file whose header gives its position (`Ok(None)` when it is -1).
pub fn read_data_table(path: impl AsRef<Path>) -> Result<Option<Vec<DataTableEntry>>, AedatError> {
    let path = path.as_ref();
    let reader = AedatReader::open(path)?;
    let Some(dtp) = reader.data_table_position else {
        return Ok(None);
    };
    let name = reader.name.clone();
    let compression = reader.compression;
    let mut f = reader.inner;
    f.seek(SeekFrom::Start(dtp))
        .map_err(|e| AedatError::io(&name, dtp, e))?;
    let mut raw = Vec::new();
    read_up_to(&mut f, MAX_PACKET_BYTES + 1, &mut raw)
        .map_err(|e| AedatError::io(&name, dtp, e))?;
    let mut buf = Vec::new();
    let n = decompress(compression, &raw, &mut buf, &name, dtp)?;
    buf.truncate(n);
    // 12 bytes: size prefix, root offset, identifier (buffer_has_identifier asserts as much).
    if buf.len() < 12 || !flatbuffers::buffer_has_identifier(&buf, "FTAB", true) {
        return Err(AedatError::format(
            &name,
            dtp,
            "a size-prefixed file data table flatbuffer with identifier FTAB",
        ));
    }
    let t = schema::verified::<FileDataTable>(&buf).map_err(|source| AedatError::Flatbuffer {
        file: name.clone(),
        offset: dtp,
        what: "FileDataTable".into(),
        source: Box::new(source),
    })?;
    Ok(Some(
        t.entries()
            .map(|v| {
                v.iter()
                    .map(|e| {
                        let (stream, size) = e.packet_info();
                        DataTableEntry {
                            byte_offset: e.byte_offset(),
                            stream,
                            size,
                            num_elements: e.num_elements(),
                            t_start: e.timestamp_start(),
                            t_end: e.timestamp_end(),
                        }
                    })
                    .collect()
            })
            .unwrap_or_default(),
    ))
}
