//! Hand-written flatbuffer accessors and builders for the AEDAT 4.0 tables of `aedat4.fbs`
//! (next to this file), on top of the `flatbuffers` crate's verifier.
//!
//! Field `N` of a table lives in vtable slot `4 + 2 N`. Accessors are only reachable through
//! [`verified`], which runs the verifier first, so the `unsafe` reads below stay in bounds. The
//! one exception is the IMU sample table, read with checked reads and no `unsafe` ([`read_imu`]).

use crate::Imu;
use flatbuffers::{
    FlatBufferBuilder, Follow, ForwardsUOffset, InvalidFlatbuffer, Push, PushAlignment,
    SimpleToVerifyInSlice, Table, Vector, Verifiable, Verifier, VerifierOptions, WIPOffset,
};

/// The vtable slot of field `i`.
const fn slot(i: u16) -> u16 {
    4 + 2 * i
}

/// Verifies a size-prefixed buffer and returns its root table.
pub(crate) fn verified<'a, T>(buf: &'a [u8]) -> Result<T::Inner, InvalidFlatbuffer>
where
    T: 'a + Follow<'a> + Verifiable,
{
    let opts = VerifierOptions {
        max_tables: 10_000_000,
        ..VerifierOptions::default()
    };
    flatbuffers::size_prefixed_root_with_opts::<T>(&opts, buf)
}

macro_rules! table_type {
    ($(#[$m:meta])* $name:ident) => {
        $(#[$m])*
        #[derive(Clone, Copy)]
        pub(crate) struct $name<'a>(Table<'a>);
        impl<'a> Follow<'a> for $name<'a> {
            type Inner = $name<'a>;
            unsafe fn follow(buf: &'a [u8], loc: usize) -> Self::Inner {
                // SAFETY: forwarded contract of `Follow::follow`.
                $name(unsafe { Table::new(buf, loc) })
            }
        }
        impl<'a> $name<'a> {
            #[allow(dead_code)]
            fn scalar<T: Follow<'a, Inner = T> + Copy + 'a>(&self, field: u16, default: T) -> T {
                // SAFETY: the buffer was verified with this field's type (see `Verifiable` impls).
                unsafe { self.0.get::<T>(slot(field), Some(default)) }.unwrap_or(default)
            }
        }
    };
}

/// One raw 16-byte `Event` struct: i64 timestamp, i16 x, i16 y, bool polarity, 3 bytes padding.
#[derive(Clone, Copy)]
pub(crate) struct EventRaw(pub [u8; 16]);

impl SimpleToVerifyInSlice for EventRaw {}

impl<'a> Follow<'a> for EventRaw {
    type Inner = EventRaw;
    unsafe fn follow(buf: &'a [u8], loc: usize) -> Self::Inner {
        let mut b = [0u8; 16];
        b.copy_from_slice(&buf[loc..loc + 16]);
        EventRaw(b)
    }
}

impl Push for EventRaw {
    type Output = EventRaw;
    unsafe fn push(&self, dst: &mut [u8], _written_len: usize) {
        dst[..16].copy_from_slice(&self.0);
    }
    fn alignment() -> PushAlignment {
        PushAlignment::new(8)
    }
}

/// The 8-byte `PacketHeader` struct of the file data table: i32 stream id, i32 size.
#[derive(Clone, Copy)]
pub(crate) struct PacketHeaderRaw(pub [u8; 8]);

impl<'a> Follow<'a> for PacketHeaderRaw {
    type Inner = PacketHeaderRaw;
    unsafe fn follow(buf: &'a [u8], loc: usize) -> Self::Inner {
        let mut b = [0u8; 8];
        b.copy_from_slice(&buf[loc..loc + 8]);
        PacketHeaderRaw(b)
    }
}

impl Verifiable for PacketHeaderRaw {
    fn run_verifier(v: &mut Verifier, pos: usize) -> Result<(), InvalidFlatbuffer> {
        v.in_buffer::<PacketHeaderRaw>(pos)
    }
}

impl Push for PacketHeaderRaw {
    type Output = PacketHeaderRaw;
    unsafe fn push(&self, dst: &mut [u8], _written_len: usize) {
        dst[..8].copy_from_slice(&self.0);
    }
    fn alignment() -> PushAlignment {
        PushAlignment::new(4)
    }
}

table_type!(
    /// `IOHeader` (identifier IOHE).
    IoHeader
);

impl Verifiable for IoHeader<'_> {
    fn run_verifier(v: &mut Verifier, pos: usize) -> Result<(), InvalidFlatbuffer> {
        v.visit_table(pos)?
            .visit_field::<i32>("compression", slot(0), false)?
            .visit_field::<i64>("dataTablePosition", slot(1), false)?
            .visit_field::<ForwardsUOffset<&str>>("infoNode", slot(2), false)?
            .finish();
        Ok(())
    }
}

impl<'a> IoHeader<'a> {
    pub(crate) fn compression(&self) -> i32 {
        self.scalar(0, 0i32)
    }
    pub(crate) fn data_table_position(&self) -> i64 {
        self.scalar(1, -1i64)
    }
    pub(crate) fn info_node(&self) -> Option<&'a str> {
        // SAFETY: verified as a string.
        unsafe { self.0.get::<ForwardsUOffset<&str>>(slot(2), None) }
    }
}

/// Builds the size-prefixed IOHeader. Defaults are forced into the buffer (as DV does), so that a
/// header rebuilt with the real data table position has exactly the same length and layout.
pub(crate) fn build_io_header(compression: i32, data_table_position: i64, info: &str) -> Vec<u8> {
    let mut fbb = FlatBufferBuilder::with_capacity(info.len() + 128);
    fbb.force_defaults(true);
    let s = fbb.create_string(info);
    let t = fbb.start_table();
    fbb.push_slot::<i64>(slot(1), data_table_position, -1);
    fbb.push_slot_always::<WIPOffset<&str>>(slot(2), s);
    fbb.push_slot::<i32>(slot(0), compression, 0);
    let root = fbb.end_table(t);
    fbb.finish_size_prefixed(root, Some("IOHE"));
    fbb.finished_data().to_vec()
}

table_type!(
    /// `EventPacket` (identifier EVTS).
    EventPacket
);

impl Verifiable for EventPacket<'_> {
    fn run_verifier(v: &mut Verifier, pos: usize) -> Result<(), InvalidFlatbuffer> {
        v.visit_table(pos)?
            .visit_field::<ForwardsUOffset<Vector<'_, EventRaw>>>("elements", slot(0), false)?
            .finish();
        Ok(())
    }
}

impl<'a> EventPacket<'a> {
    /// The raw bytes of the event vector (16 bytes per event) and the event count.
    pub(crate) fn elements(&self) -> (&'a [u8], usize) {
        // SAFETY: verified as a vector of 16-byte structs.
        match unsafe {
            self.0
                .get::<ForwardsUOffset<Vector<'a, EventRaw>>>(slot(0), None)
        } {
            Some(v) => (v.bytes(), v.len()),
            None => (&[], 0),
        }
    }
}

table_type!(
    /// `Frame` (identifier FRME).
    FrameTable
);

impl Verifiable for FrameTable<'_> {
    fn run_verifier(v: &mut Verifier, pos: usize) -> Result<(), InvalidFlatbuffer> {
        v.visit_table(pos)?
            .visit_field::<i64>("timestamp", slot(0), false)?
            .visit_field::<i64>("timestampStartOfFrame", slot(1), false)?
            .visit_field::<i64>("timestampEndOfFrame", slot(2), false)?
            .visit_field::<i64>("timestampStartOfExposure", slot(3), false)?
            .visit_field::<i64>("timestampEndOfExposure", slot(4), false)?
            .visit_field::<i8>("format", slot(5), false)?
            .visit_field::<i16>("sizeX", slot(6), false)?
            .visit_field::<i16>("sizeY", slot(7), false)?
            .visit_field::<i16>("positionX", slot(8), false)?
            .visit_field::<i16>("positionY", slot(9), false)?
            .visit_field::<ForwardsUOffset<Vector<'_, u8>>>("pixels", slot(10), false)?
            .finish();
        Ok(())
    }
}

impl<'a> FrameTable<'a> {
    pub(crate) fn timestamp(&self) -> i64 {
        self.scalar(0, 0i64)
    }
    pub(crate) fn exposure_begin(&self) -> i64 {
        self.scalar(3, 0i64)
    }
    pub(crate) fn exposure_end(&self) -> i64 {
        self.scalar(4, 0i64)
    }
    pub(crate) fn format(&self) -> i8 {
        self.scalar(5, 0i8)
    }
    pub(crate) fn size_x(&self) -> i16 {
        self.scalar(6, 0i16)
    }
    pub(crate) fn size_y(&self) -> i16 {
        self.scalar(7, 0i16)
    }
    pub(crate) fn pixels(&self) -> &'a [u8] {
        // SAFETY: verified as a byte vector.
        unsafe {
            self.0
                .get::<ForwardsUOffset<Vector<'a, u8>>>(slot(10), None)
        }
        .map(|v| v.bytes())
        .unwrap_or(&[])
    }
}

/// The fields of one frame table to build.
pub(crate) struct FrameFields<'p> {
    pub timestamp: i64,
    pub start_of_frame: i64,
    pub end_of_frame: i64,
    pub exposure_begin: i64,
    pub exposure_end: i64,
    pub format: i8,
    pub size_x: i16,
    pub size_y: i16,
    pub pixels: &'p [u8],
}

/// Builds a size-prefixed FRME buffer in `fbb` (reset first); read it with `finished_data`.
pub(crate) fn build_frame(fbb: &mut FlatBufferBuilder<'static>, f: &FrameFields<'_>) {
    fbb.reset();
    let px = fbb.create_vector(f.pixels);
    let t = fbb.start_table();
    fbb.push_slot::<i64>(slot(0), f.timestamp, 0);
    fbb.push_slot::<i64>(slot(1), f.start_of_frame, 0);
    fbb.push_slot::<i64>(slot(2), f.end_of_frame, 0);
    fbb.push_slot::<i64>(slot(3), f.exposure_begin, 0);
    fbb.push_slot::<i64>(slot(4), f.exposure_end, 0);
    fbb.push_slot_always::<WIPOffset<_>>(slot(10), px);
    fbb.push_slot::<i16>(slot(6), f.size_x, 0);
    fbb.push_slot::<i16>(slot(7), f.size_y, 0);
    fbb.push_slot::<i8>(slot(5), f.format, 0);
    let root = fbb.end_table(t);
    fbb.finish_size_prefixed(root, Some("FRME"));
}

/// Builds a size-prefixed EVTS buffer from raw 16-byte event structs.
pub(crate) fn build_events(fbb: &mut FlatBufferBuilder<'static>, events: &[EventRaw]) {
    fbb.reset();
    let v = fbb.create_vector(events);
    let t = fbb.start_table();
    fbb.push_slot_always::<WIPOffset<_>>(slot(0), v);
    let root = fbb.end_table(t);
    fbb.finish_size_prefixed(root, Some("EVTS"));
}

table_type!(
    /// `IMUPacket` (identifier IMUS).
    ImuPacket
);

impl Verifiable for ImuPacket<'_> {
    fn run_verifier(v: &mut Verifier, pos: usize) -> Result<(), InvalidFlatbuffer> {
        // The vector of the sample tables' offsets; the tables themselves are read with checked
        // reads by `ImuPacket::samples` rather than verified here (see there).
        v.visit_table(pos)?
            .visit_field::<ForwardsUOffset<Vector<'_, u32>>>("elements", slot(0), false)?
            .finish();
        Ok(())
    }
}

impl ImuPacket<'_> {
    /// The samples of the packet's `IMU` tables, in order. Each table is read with bounds-checked
    /// reads, no `unsafe`, instead of a pass of the flatbuffers verifier over its 11 fields first:
    /// that pass's per-field bookkeeping cost about a tenth of decoding the real DAVIS346 file.
    /// `Err` gives the byte offset in the packet of a table that is not a valid `IMU` table.
    pub(crate) fn samples(&self) -> Result<Vec<Imu>, usize> {
        // SAFETY: verified as a vector of u32, which is what a vector of table offsets is:
        // following an offset reads only that u32, and `read_imu` reads the table with checks.
        let Some(v) = (unsafe {
            self.0
                .get::<ForwardsUOffset<Vector<'_, ForwardsUOffset<Table<'_>>>>>(slot(0), None)
        }) else {
            return Ok(Vec::new());
        };
        v.iter()
            .map(|t| read_imu(self.0.buf(), t.loc()).ok_or(t.loc()))
            .collect()
    }
}

/// The `IMU` table at byte `t` of `buf`, read as the flatbuffers format lays it out (an i32 back to
/// its vtable; the vtable's byte size, the table's byte size, then one u16 offset per field, 0 or
/// past the vtable's end for a field left at its default), every read checked against `buf` and
/// every field against the table's size. `None` for a table that breaks any of this.
fn read_imu(buf: &[u8], t: usize) -> Option<Imu> {
    let bytes = |p: usize, n: usize| buf.get(p..p.checked_add(n)?);
    let u16_at = |p: usize| Some(u16::from_le_bytes(bytes(p, 2)?.try_into().ok()?));
    let back = i32::from_le_bytes(bytes(t, 4)?.try_into().ok()?);
    let vt = usize::try_from(i64::try_from(t).ok()? - i64::from(back)).ok()?;
    let (vt_len, t_len) = (usize::from(u16_at(vt)?), usize::from(u16_at(vt + 2)?));
    if vt_len < 4 || vt_len % 2 != 0 || t_len < 4 {
        return None;
    }
    bytes(vt, vt_len)?;
    bytes(t, t_len)?;
    let field = |i: u16, size: usize| -> Option<Option<&[u8]>> {
        let e = usize::from(slot(i));
        if e + 2 > vt_len {
            return Some(None);
        }
        match usize::from(u16_at(vt + e)?) {
            0 => Some(None),
            off if off + size <= t_len => Some(Some(&buf[t + off..t + off + size])),
            _ => None,
        }
    };
    let f32_at = |i: u16| -> Option<f32> {
        Some(field(i, 4)?.map_or(0.0, |b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])))
    };
    let t_us = field(0, 8)?.map_or(0, |b| {
        i64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]])
    });
    Some(Imu {
        t_us,
        temperature_c: f32_at(1)?,
        accel_g: [f32_at(2)?, f32_at(3)?, f32_at(4)?],
        gyro_dps: [f32_at(5)?, f32_at(6)?, f32_at(7)?],
        mag_ut: [f32_at(8)?, f32_at(9)?, f32_at(10)?],
    })
}

/// Builds a size-prefixed IMUS buffer; `samples` holds (timestamp, then temperature, accelerometer
/// x/y/z, gyroscope x/y/z, magnetometer x/y/z: fields 1..=10 of the `IMU` table).
pub(crate) fn build_imu(fbb: &mut FlatBufferBuilder<'static>, samples: &[(i64, [f32; 10])]) {
    fbb.reset();
    let mut offs = Vec::with_capacity(samples.len());
    for (t, vals) in samples {
        let s = fbb.start_table();
        fbb.push_slot::<i64>(slot(0), *t, 0);
        for (i, v) in vals.iter().enumerate() {
            fbb.push_slot::<f32>(slot(1 + i as u16), *v, 0.0);
        }
        offs.push(fbb.end_table(s));
    }
    let v = fbb.create_vector(&offs);
    let t = fbb.start_table();
    fbb.push_slot_always::<WIPOffset<_>>(slot(0), v);
    let root = fbb.end_table(t);
    fbb.finish_size_prefixed(root, Some("IMUS"));
}

table_type!(
    /// One `Trigger` table.
    TriggerTable
);

impl Verifiable for TriggerTable<'_> {
    fn run_verifier(v: &mut Verifier, pos: usize) -> Result<(), InvalidFlatbuffer> {
        v.visit_table(pos)?
            .visit_field::<i64>("timestamp", slot(0), false)?
            .visit_field::<i8>("type", slot(1), false)?
            .finish();
        Ok(())
    }
}

impl TriggerTable<'_> {
    pub(crate) fn timestamp(&self) -> i64 {
        self.scalar(0, 0i64)
    }
    pub(crate) fn source(&self) -> i8 {
        self.scalar(1, 0i8)
    }
}

table_type!(
    /// `TriggerPacket` (identifier TRIG).
    TriggerPacket
);

impl Verifiable for TriggerPacket<'_> {
    fn run_verifier(v: &mut Verifier, pos: usize) -> Result<(), InvalidFlatbuffer> {
        v.visit_table(pos)?
            .visit_field::<ForwardsUOffset<Vector<'_, ForwardsUOffset<TriggerTable>>>>(
                "elements",
                slot(0),
                false,
            )?
            .finish();
        Ok(())
    }
}

impl<'a> TriggerPacket<'a> {
    pub(crate) fn elements(&self) -> Option<Vector<'a, ForwardsUOffset<TriggerTable<'a>>>> {
        // SAFETY: verified as a vector of trigger tables.
        unsafe {
            self.0
                .get::<ForwardsUOffset<Vector<'a, ForwardsUOffset<TriggerTable<'a>>>>>(
                    slot(0),
                    None,
                )
        }
    }
}

/// Builds a size-prefixed TRIG buffer from (timestamp, source) pairs.
pub(crate) fn build_triggers(fbb: &mut FlatBufferBuilder<'static>, triggers: &[(i64, i8)]) {
    fbb.reset();
    let mut offs = Vec::with_capacity(triggers.len());
    for (t, s) in triggers {
        let tab = fbb.start_table();
        fbb.push_slot::<i64>(slot(0), *t, 0);
        fbb.push_slot::<i8>(slot(1), *s, 0);
        offs.push(fbb.end_table(tab));
    }
    let v = fbb.create_vector(&offs);
    let t = fbb.start_table();
    fbb.push_slot_always::<WIPOffset<_>>(slot(0), v);
    let root = fbb.end_table(t);
    fbb.finish_size_prefixed(root, Some("TRIG"));
}

table_type!(
    /// One `FileDataDefinition` of the file data table.
    FileDataDefinition
);

impl Verifiable for FileDataDefinition<'_> {
    fn run_verifier(v: &mut Verifier, pos: usize) -> Result<(), InvalidFlatbuffer> {
        v.visit_table(pos)?
            .visit_field::<i64>("ByteOffset", slot(0), false)?
            .visit_field::<PacketHeaderRaw>("PacketInfo", slot(1), false)?
            .visit_field::<i64>("NumElements", slot(2), false)?
            .visit_field::<i64>("TimestampStart", slot(3), false)?
            .visit_field::<i64>("TimestampEnd", slot(4), false)?
            .finish();
        Ok(())
    }
}

impl FileDataDefinition<'_> {
    pub(crate) fn byte_offset(&self) -> i64 {
        self.scalar(0, 0i64)
    }
    /// (stream id, packet size).
    pub(crate) fn packet_info(&self) -> (i32, i32) {
        // SAFETY: verified as an 8-byte struct.
        let raw = unsafe { self.0.get::<PacketHeaderRaw>(slot(1), None) };
        match raw {
            Some(PacketHeaderRaw(b)) => (
                i32::from_le_bytes([b[0], b[1], b[2], b[3]]),
                i32::from_le_bytes([b[4], b[5], b[6], b[7]]),
            ),
            None => (0, 0),
        }
    }
    pub(crate) fn num_elements(&self) -> i64 {
        self.scalar(2, 0i64)
    }
    pub(crate) fn timestamp_start(&self) -> i64 {
        self.scalar(3, 0i64)
    }
    pub(crate) fn timestamp_end(&self) -> i64 {
        self.scalar(4, 0i64)
    }
}

table_type!(
    /// `FileDataTable` (identifier FTAB).
    FileDataTable
);

impl Verifiable for FileDataTable<'_> {
    fn run_verifier(v: &mut Verifier, pos: usize) -> Result<(), InvalidFlatbuffer> {
        v.visit_table(pos)?
            .visit_field::<ForwardsUOffset<Vector<'_, ForwardsUOffset<FileDataDefinition>>>>(
                "Table",
                slot(0),
                false,
            )?
            .finish();
        Ok(())
    }
}

impl<'a> FileDataTable<'a> {
    pub(crate) fn entries(&self) -> Option<Vector<'a, ForwardsUOffset<FileDataDefinition<'a>>>> {
        // SAFETY: verified as a vector of tables.
        unsafe {
            self.0
                .get::<ForwardsUOffset<Vector<'a, ForwardsUOffset<FileDataDefinition<'a>>>>>(
                    slot(0),
                    None,
                )
        }
    }
}

/// One row of the file data table to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct TableEntry {
    pub byte_offset: i64,
    pub stream: i32,
    pub size: i32,
    pub num_elements: i64,
    pub t_start: i64,
    pub t_end: i64,
}

/// Builds the size-prefixed FTAB buffer.
pub(crate) fn build_data_table(entries: &[TableEntry]) -> Vec<u8> {
    let mut fbb = FlatBufferBuilder::with_capacity(64 + entries.len() * 64);
    let mut offs = Vec::with_capacity(entries.len());
    for e in entries {
        let mut hdr = [0u8; 8];
        hdr[..4].copy_from_slice(&e.stream.to_le_bytes());
        hdr[4..].copy_from_slice(&e.size.to_le_bytes());
        let t = fbb.start_table();
        fbb.push_slot::<i64>(slot(0), e.byte_offset, 0);
        fbb.push_slot::<i64>(slot(2), e.num_elements, 0);
        fbb.push_slot::<i64>(slot(3), e.t_start, 0);
        fbb.push_slot::<i64>(slot(4), e.t_end, 0);
        fbb.push_slot_always::<PacketHeaderRaw>(slot(1), PacketHeaderRaw(hdr));
        offs.push(fbb.end_table(t));
    }
    let v = fbb.create_vector(&offs);
    let t = fbb.start_table();
    fbb.push_slot_always::<WIPOffset<_>>(slot(0), v);
    let root = fbb.end_table(t);
    fbb.finish_size_prefixed(root, Some("FTAB"));
    fbb.finished_data().to_vec()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_keeps_its_length_when_the_position_is_filled_in() {
        let a = build_io_header(1, -1, "<dv/>");
        let b = build_io_header(1, 123_456_789, "<dv/>");
        assert_eq!(a.len(), b.len());
        let h = verified::<IoHeader>(&b).unwrap();
        assert_eq!((h.compression(), h.data_table_position()), (1, 123_456_789));
        // Only the 8 bytes of the position differ.
        let diff = a.iter().zip(&b).filter(|(x, y)| x != y).count();
        assert!((1..=8).contains(&diff), "{diff}");
        // Defaults are forced in: compression NONE (0) is stored, not implied.
        let n = build_io_header(0, -1, "<dv/>");
        assert_eq!(n.len(), a.len());
    }

    /// The IMUS buffer of `samples`, the byte offset of each element of its vector of table
    /// offsets, and of each sample's table: worked out from the format by hand (element `i` at the
    /// vector's data + 4 i, its table that element's u32 further on), not by `samples`.
    fn imu_buffer(samples: &[(i64, [f32; 10])]) -> (Vec<u8>, Vec<usize>, Vec<usize>) {
        let mut fbb = FlatBufferBuilder::new();
        build_imu(&mut fbb, samples);
        let buf = fbb.finished_data().to_vec();
        let p = verified::<ImuPacket>(&buf).unwrap();
        // SAFETY: verified as a vector of u32.
        let v = unsafe {
            p.0.get::<ForwardsUOffset<Vector<'_, u32>>>(slot(0), None)
                .unwrap()
        };
        let start = v.bytes().as_ptr() as usize - buf.as_ptr() as usize;
        let elems: Vec<usize> = (0..v.len()).map(|i| start + 4 * i).collect();
        let tables = elems
            .iter()
            .enumerate()
            .map(|(i, e)| e + v.get(i) as usize)
            .collect();
        (buf, elems, tables)
    }

    #[test]
    fn imu_tables_read_back_and_a_broken_one_is_an_error_at_its_byte() {
        let samples = [
            (
                7,
                [21.5, 0.0, -1.0, 0.25, 1.5, -2.5, 3.0, 40.0, -41.0, 42.0],
            ),
            (-3, [0.0; 10]),
        ];
        let (buf, elems, tables) = imu_buffer(&samples);
        let read = |b: &[u8]| verified::<ImuPacket>(b).unwrap().samples();
        let got = read(&buf).unwrap();
        assert_eq!(got.len(), 2);
        let (t, v) = samples[0];
        assert_eq!(got[0].t_us, t);
        assert_eq!(got[0].temperature_c, v[0]);
        assert_eq!(got[0].accel_g, [v[1], v[2], v[3]]);
        assert_eq!(got[0].gyro_dps, [v[4], v[5], v[6]]);
        assert_eq!(got[0].mag_ut, [v[7], v[8], v[9]]);
        // Every field of the second sample is its default, so the builder stored none of them.
        assert_eq!(got[1].t_us, -3);
        assert_eq!((got[1].temperature_c, got[1].mag_ut), (0.0, [0.0; 3]));

        // The first table's vtable pointer sent before the buffer's start.
        let t0 = tables[0];
        let mut bad = buf.clone();
        bad[t0..t0 + 4].copy_from_slice(&i32::MAX.to_le_bytes());
        assert_eq!(read(&bad).unwrap_err(), t0);
        // Its table claimed longer than the buffer.
        let back = i32::from_le_bytes(buf[t0..t0 + 4].try_into().unwrap());
        let vt = (t0 as i64 - i64::from(back)) as usize;
        let mut bad = buf.clone();
        bad[vt + 2..vt + 4].copy_from_slice(&u16::MAX.to_le_bytes());
        assert_eq!(read(&bad).unwrap_err(), t0);
        // A field (the timestamp) placed past the end of its table.
        let mut bad = buf.clone();
        let t_len = u16::from_le_bytes(buf[vt + 2..vt + 4].try_into().unwrap());
        bad[vt + 4..vt + 6].copy_from_slice(&(t_len - 4).to_le_bytes());
        assert_eq!(read(&bad).unwrap_err(), t0);
        // The second table's offset sent past the buffer's end.
        let mut bad = buf.clone();
        bad[elems[1]..elems[1] + 4].copy_from_slice(&(buf.len() as u32).to_le_bytes());
        assert_eq!(read(&bad).unwrap_err(), elems[1] + buf.len());
    }
}
