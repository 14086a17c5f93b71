//! AEDAT 4.0 writer: header with a placeholder data table position, packets, then the file data
//! table and the header rewritten in place with the table's position (what DV does).

use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::Path;

use flatbuffers::FlatBufferBuilder;

use super::compression::compress;
use super::schema::{self, EventRaw, FrameFields, TableEntry};
use super::{AedatError, Compression, MAGIC, StreamKind, StreamSpec, info};
use crate::types::{Event, Frame, Imu, PixelFormat, Trigger};

/// Writes an AEDAT 4.0 file packet by packet. Call [`AedatWriter::finish`] at the end: without it
/// the file has no data table and its header keeps `dataTablePosition = -1`.
pub struct AedatWriter<W: Write> {
    out: W,
    name: String,
    pos: u64,
    compression: Compression,
    streams: Vec<StreamSpec>,
    info: String,
    header_len: usize,
    table: Vec<TableEntry>,
    fbb: FlatBufferBuilder<'static>,
    packed: Vec<u8>,
    raw_events: Vec<EventRaw>,
}

impl AedatWriter<BufWriter<File>> {
    /// Creates (truncates) a file.
    pub fn create(
        path: impl AsRef<Path>,
        streams: &[StreamSpec],
        compression: Compression,
    ) -> Result<Self, AedatError> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let f = File::create(path).map_err(|e| AedatError::io(&name, 0, e))?;
        let mut w = AedatWriter::new(BufWriter::with_capacity(1 << 16, f), streams, compression)?;
        w.name = name;
        Ok(w)
    }
}

impl<W: Write> AedatWriter<W> {
    /// Writes the magic line and the header for `streams` (stream id = index) to `writer`.
    pub fn new(
        writer: W,
        streams: &[StreamSpec],
        compression: Compression,
    ) -> Result<Self, AedatError> {
        let name = "<aedat writer>".to_string();
        if streams.is_empty() {
            return Err(AedatError::Usage {
                file: name,
                message: "an AEDAT 4.0 file needs at least one stream".into(),
            });
        }
        if let Some(s) = streams.iter().find(|s| s.kind == StreamKind::Other) {
            return Err(AedatError::Usage {
                file: name,
                message: format!(
                    "stream {:?}: only events, frames, imu and triggers can be written",
                    s.name
                ),
            });
        }
        let info = info::write(streams, compression);
        let header = schema::build_io_header(compression.code(), -1, &info);
        let mut w = AedatWriter {
            out: writer,
            name,
            pos: 0,
            compression,
            streams: streams.to_vec(),
            info,
            header_len: header.len(),
            table: Vec::new(),
            fbb: FlatBufferBuilder::with_capacity(1 << 16),
            packed: Vec::new(),
            raw_events: Vec::new(),
        };
        w.put(MAGIC)?;
        w.put(&header)?;
        Ok(w)
    }

    /// Names the output in error messages.
    pub fn with_name(mut self, name: impl Into<String>) -> Self {
        self.name = name.into();
        self
    }

    fn put(&mut self, bytes: &[u8]) -> Result<(), AedatError> {
        self.out
            .write_all(bytes)
            .map_err(|e| AedatError::io(&self.name, self.pos, e))?;
        self.pos += bytes.len() as u64;
        Ok(())
    }

    fn check_stream(&self, stream: i32, kind: StreamKind) -> Result<(), AedatError> {
        match usize::try_from(stream)
            .ok()
            .and_then(|i| self.streams.get(i))
        {
            Some(s) if s.kind == kind => Ok(()),
            Some(s) => Err(AedatError::Usage {
                file: self.name.clone(),
                message: format!(
                    "stream {stream} ({:?}) is a {:?} stream, not {kind:?}",
                    s.name, s.kind
                ),
            }),
            None => Err(AedatError::Usage {
                file: self.name.clone(),
                message: format!(
                    "stream {stream} does not exist (the file has {} streams)",
                    self.streams.len()
                ),
            }),
        }
    }

    /// Compresses the finished flatbuffer in `self.fbb` and writes it as one packet.
    fn put_packet(
        &mut self,
        stream: i32,
        n: i64,
        t_start: i64,
        t_end: i64,
    ) -> Result<(), AedatError> {
        compress(self.compression, self.fbb.finished_data(), &mut self.packed)
            .map_err(|e| AedatError::io(&self.name, self.pos, e))?;
        let size = i32::try_from(self.packed.len()).map_err(|_| AedatError::Usage {
            file: self.name.clone(),
            message: format!(
                "a packet of {} bytes does not fit the i32 packet size",
                self.packed.len()
            ),
        })?;
        let mut hdr = [0u8; 8];
        hdr[..4].copy_from_slice(&stream.to_le_bytes());
        hdr[4..].copy_from_slice(&size.to_le_bytes());
        self.put(&hdr)?;
        self.table.push(TableEntry {
            byte_offset: self.pos as i64,
            stream,
            size,
            num_elements: n,
            t_start,
            t_end,
        });
        let packed = std::mem::take(&mut self.packed);
        let r = self.put(&packed);
        self.packed = packed;
        r
    }

    /// Writes one packet of events (nothing for an empty slice).
    pub fn write_events(&mut self, stream: i32, events: &[Event]) -> Result<(), AedatError> {
        self.check_stream(stream, StreamKind::Events)?;
        let (Some(first), Some(last)) = (events.first(), events.last()) else {
            return Ok(());
        };
        let (w, h) = self.streams[stream as usize]
            .size
            .unwrap_or((i16::MAX as u16 + 1, i16::MAX as u16 + 1));
        if let Some(e) = events.iter().find(|e| e.x >= w || e.y >= h) {
            return Err(AedatError::Usage {
                file: self.name.clone(),
                message: format!(
                    "event at ({}, {}) outside the stream's {w}x{h} pixels (AEDAT 4.0 coordinates are int16)",
                    e.x, e.y
                ),
            });
        }
        self.raw_events.clear();
        self.raw_events.extend(events.iter().map(|e| {
            let mut b = [0u8; 16];
            b[..8].copy_from_slice(&e.t_us.to_le_bytes());
            b[8..10].copy_from_slice(&e.x.to_le_bytes());
            b[10..12].copy_from_slice(&e.y.to_le_bytes());
            b[12] = e.on as u8;
            EventRaw(b)
        }));
        schema::build_events(&mut self.fbb, &self.raw_events);
        self.put_packet(stream, events.len() as i64, first.t_us, last.t_us)
    }

    /// Writes one frame as one packet.
    pub fn write_frame(&mut self, stream: i32, frame: &Frame) -> Result<(), AedatError> {
        self.check_stream(stream, StreamKind::Frames)?;
        let need = frame.width as usize * frame.height as usize * frame.format.channels();
        if frame.pixels.len() != need
            || frame.width > i16::MAX as u16
            || frame.height > i16::MAX as u16
        {
            return Err(AedatError::Usage {
                file: self.name.clone(),
                message: format!(
                    "frame at {} us: {}x{} {:?} needs {need} pixel bytes (int16 sizes), has {}",
                    frame.t_us,
                    frame.width,
                    frame.height,
                    frame.format,
                    frame.pixels.len()
                ),
            });
        }
        let format = match frame.format {
            PixelFormat::Gray => 0,
            PixelFormat::Bgr => 16,
            PixelFormat::Bgra => 24,
        };
        schema::build_frame(
            &mut self.fbb,
            &FrameFields {
                timestamp: frame.t_us,
                start_of_frame: frame.exposure_begin_us,
                end_of_frame: frame.exposure_end_us,
                exposure_begin: frame.exposure_begin_us,
                exposure_end: frame.exposure_end_us,
                format,
                size_x: frame.width as i16,
                size_y: frame.height as i16,
                pixels: &frame.pixels,
            },
        );
        self.put_packet(stream, 1, frame.t_us, frame.t_us)
    }

    /// Writes one packet of IMU samples (nothing for an empty slice).
    pub fn write_imu(&mut self, stream: i32, samples: &[Imu]) -> Result<(), AedatError> {
        self.check_stream(stream, StreamKind::Imu)?;
        let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
            return Ok(());
        };
        let rows: Vec<(i64, [f32; 10])> = samples
            .iter()
            .map(|s| {
                let (a, g, m) = (s.accel_g, s.gyro_dps, s.mag_ut);
                (
                    s.t_us,
                    [
                        s.temperature_c,
                        a[0],
                        a[1],
                        a[2],
                        g[0],
                        g[1],
                        g[2],
                        m[0],
                        m[1],
                        m[2],
                    ],
                )
            })
            .collect();
        schema::build_imu(&mut self.fbb, &rows);
        self.put_packet(stream, samples.len() as i64, first.t_us, last.t_us)
    }

    /// Writes one packet of triggers (nothing for an empty slice).
    pub fn write_triggers(&mut self, stream: i32, triggers: &[Trigger]) -> Result<(), AedatError> {
        self.check_stream(stream, StreamKind::Triggers)?;
        let (Some(first), Some(last)) = (triggers.first(), triggers.last()) else {
            return Ok(());
        };
        let rows: Vec<(i64, i8)> = triggers.iter().map(|t| (t.t_us, t.source)).collect();
        schema::build_triggers(&mut self.fbb, &rows);
        self.put_packet(stream, triggers.len() as i64, first.t_us, last.t_us)
    }

    /// Flushes and returns the writer without a data table (for pipes and sockets, where the
    /// header cannot be rewritten; DV's network output sends none either).
    pub fn finish_stream(mut self) -> Result<W, AedatError> {
        self.out
            .flush()
            .map_err(|e| AedatError::io(&self.name, self.pos, e))?;
        Ok(self.out)
    }
}

impl<W: Write + Seek> AedatWriter<W> {
    /// Writes the file data table, rewrites the header with its position, flushes and returns
    /// the writer (positioned at the end).
    pub fn finish(mut self) -> Result<W, AedatError> {
        let dtp = self.pos;
        let table = schema::build_data_table(&self.table);
        compress(self.compression, &table, &mut self.packed)
            .map_err(|e| AedatError::io(&self.name, dtp, e))?;
        let packed = std::mem::take(&mut self.packed);
        self.put(&packed)?;
        let header = schema::build_io_header(self.compression.code(), dtp as i64, &self.info);
        if header.len() != self.header_len {
            return Err(AedatError::Usage {
                file: self.name.clone(),
                message: format!(
                    "internal: rebuilt header is {} bytes, the placeholder {}",
                    header.len(),
                    self.header_len
                ),
            });
        }
        let hpos = MAGIC.len() as u64;
        let io = |name: &str, e| AedatError::io(name, hpos, e);
        self.out
            .seek(SeekFrom::Start(hpos))
            .map_err(|e| io(&self.name, e))?;
        self.out.write_all(&header).map_err(|e| io(&self.name, e))?;
        self.out
            .seek(SeekFrom::Start(self.pos))
            .map_err(|e| io(&self.name, e))?;
        self.out.flush().map_err(|e| io(&self.name, e))?;
        Ok(self.out)
    }
}
