//! Streaming parser of the UART byte stream: magic-word search, frame framing, TLV decoding.

use std::collections::VecDeque;
use std::fs::File;
use std::io::{ErrorKind, Read};
use std::path::Path;

use super::{
    HEADER_LEN_V1, IssueKind, MAGIC, MAX_PACKET_LEN, RadarPoint, Sdk, UartError, UartFrame,
    UartIssue, UartItem, UartOptions,
};

/// Bytes read from the source at a time.
const CHUNK: usize = 1 << 16;

/// Iterator of [`UartItem`]s over a UART byte stream. Holds at most one frame (plus one read
/// chunk) in memory. Only I/O errors end it with an `Err`; everything else is an [`UartIssue`].
pub struct UartReader<R: Read> {
    inner: R,
    name: String,
    opts: UartOptions,
    buf: Vec<u8>,
    /// Stream offset of `buf[0]`.
    base: u64,
    /// Parse cursor in `buf`.
    start: usize,
    eof: bool,
    failed: bool,
    /// Stream offset where unreported garbage began.
    garbage_from: Option<u64>,
    pending: VecDeque<UartItem>,
}

impl UartReader<std::io::BufReader<File>> {
    /// Opens a UART log file.
    pub fn open(path: impl AsRef<Path>, opts: UartOptions) -> Result<Self, UartError> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let f = File::open(path).map_err(|source| UartError::Io {
            file: name.clone(),
            offset: 0,
            source,
        })?;
        Ok(UartReader::new(std::io::BufReader::new(f), name, opts))
    }
}

fn u32_at(b: &[u8], i: usize) -> u32 {
    u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]])
}
fn u16_at(b: &[u8], i: usize) -> u16 {
    u16::from_le_bytes([b[i], b[i + 1]])
}
fn i16_at(b: &[u8], i: usize) -> i16 {
    i16::from_le_bytes([b[i], b[i + 1]])
}
fn f32_at(b: &[u8], i: usize) -> f32 {
    f32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]])
}

/// Position of the magic word in `b`.
fn find_magic(b: &[u8]) -> Option<usize> {
    let mut i = 0;
    while i + MAGIC.len() <= b.len() {
        match b[i..b.len() - MAGIC.len() + 1]
            .iter()
            .position(|&x| x == MAGIC[0])
        {
            None => return None,
            Some(k) => {
                let j = i + k;
                if b[j..j + MAGIC.len()] == MAGIC {
                    return Some(j);
                }
                i = j + 1;
            }
        }
    }
    None
}

impl<R: Read> UartReader<R> {
    /// A parser over `reader`; `name` is used in error messages.
    pub fn new(reader: R, name: impl Into<String>, opts: UartOptions) -> Self {
        UartReader {
            inner: reader,
            name: name.into(),
            opts,
            buf: Vec::new(),
            base: 0,
            start: 0,
            eof: false,
            failed: false,
            garbage_from: None,
            pending: VecDeque::new(),
        }
    }

    fn avail(&self) -> usize {
        self.buf.len() - self.start
    }

    /// Reads until `need` bytes are available past the cursor or the stream ends.
    fn fill(&mut self, need: usize) -> Result<(), UartError> {
        if self.start > CHUNK && self.start * 2 > self.buf.len() {
            self.buf.drain(..self.start);
            self.base += self.start as u64;
            self.start = 0;
        }
        while self.avail() < need && !self.eof {
            let old = self.buf.len();
            self.buf.resize(old + CHUNK, 0);
            let n = loop {
                match self.inner.read(&mut self.buf[old..]) {
                    Ok(n) => break n,
                    Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                    Err(source) => {
                        self.buf.truncate(old);
                        return Err(UartError::Io {
                            file: self.name.clone(),
                            offset: self.base + old as u64,
                            source,
                        });
                    }
                }
            };
            self.buf.truncate(old + n);
            if n == 0 {
                self.eof = true;
            }
        }
        Ok(())
    }

    fn issue(&mut self, offset: u64, kind: IssueKind, message: String) {
        self.pending.push_back(UartItem::Issue(UartIssue {
            offset,
            kind,
            message,
        }));
    }

    fn flush_garbage(&mut self, until: u64) {
        if let Some(from) = self.garbage_from.take()
            && until > from
        {
            self.issue(
                from,
                IssueKind::Garbage,
                format!(
                    "{} bytes without the magic word 02 01 04 03 06 05 08 07 skipped",
                    until - from
                ),
            );
        }
    }

    /// Advances to the next magic word; `false` at the end of the stream.
    fn seek_magic(&mut self) -> Result<bool, UartError> {
        loop {
            self.fill(MAGIC.len())?;
            if let Some(k) = find_magic(&self.buf[self.start..]) {
                if k > 0 {
                    self.garbage_from
                        .get_or_insert(self.base + self.start as u64);
                }
                self.start += k;
                let here = self.base + self.start as u64;
                self.flush_garbage(here);
                return Ok(true);
            }
            if self.eof {
                if self.avail() > 0 {
                    self.garbage_from
                        .get_or_insert(self.base + self.start as u64);
                }
                self.start = self.buf.len();
                let here = self.base + self.start as u64;
                self.flush_garbage(here);
                return Ok(false);
            }
            // Keep the last bytes: a magic word may straddle the next read.
            let keep = (MAGIC.len() - 1).min(self.avail());
            if self.avail() > keep {
                self.garbage_from
                    .get_or_insert(self.base + self.start as u64);
                self.start = self.buf.len() - keep;
            }
            let need = self.avail() + CHUNK;
            self.fill(need)?;
        }
    }

    /// Parses one frame at the cursor (which is on a magic word), queueing items.
    fn frame_at_cursor(&mut self) -> Result<(), UartError> {
        let at = self.base + self.start as u64;
        self.fill(super::HEADER_LEN_V3)?;
        if self.avail() < HEADER_LEN_V1 {
            let n = self.avail();
            self.issue(
                at,
                IssueKind::Truncated,
                format!(
                    "a frame header of at least {HEADER_LEN_V1} bytes, the stream ends after {n}"
                ),
            );
            self.start = self.buf.len();
            return Ok(());
        }
        let h = &self.buf[self.start..];
        let version = u32_at(h, 8);
        let sdk = self
            .opts
            .sdk
            .unwrap_or(if version >> 24 >= 3 { Sdk::V3 } else { Sdk::V1 });
        let hl = sdk.header_len();
        if self.avail() < hl {
            let n = self.avail();
            self.issue(
                at,
                IssueKind::Truncated,
                format!("an SDK {sdk:?} frame header of {hl} bytes, the stream ends after {n}"),
            );
            self.start = self.buf.len();
            return Ok(());
        }
        let total = u32_at(h, 12);
        if (total as usize) < hl || total > MAX_PACKET_LEN {
            self.issue(
                at,
                IssueKind::BadHeader,
                format!("a totalPacketLen of {hl}..={MAX_PACKET_LEN} bytes, found {total}"),
            );
            self.start += 1;
            return Ok(());
        }
        let total = total as usize;
        self.fill(total)?;
        let have = self.avail().min(total);
        if let Some(k) = find_magic(&self.buf[self.start + MAGIC.len()..self.start + have]) {
            let next = k + MAGIC.len();
            self.issue(
                at,
                IssueKind::Truncated,
                format!(
                    "a frame of totalPacketLen {total} bytes, the next magic word follows after {next}"
                ),
            );
            self.start += next;
            return Ok(());
        }
        if have < total {
            self.issue(
                at,
                IssueKind::Truncated,
                format!("a frame of totalPacketLen {total} bytes, the stream ends after {have}"),
            );
            self.start = self.buf.len();
            return Ok(());
        }
        let pkt = &self.buf[self.start..self.start + total];
        let result = parse_frame(pkt, at, sdk, &self.opts);
        self.start += total;
        match result {
            Ok((frame, issues)) => {
                self.pending.extend(issues.into_iter().map(UartItem::Issue));
                self.pending.push_back(UartItem::Frame(frame));
            }
            Err(issue) => self.pending.push_back(UartItem::Issue(issue)),
        }
        Ok(())
    }
}

/// Decodes one complete frame `pkt` (magic word first, `totalPacketLen` bytes).
fn parse_frame(
    pkt: &[u8],
    at: u64,
    sdk: Sdk,
    opts: &UartOptions,
) -> Result<(UartFrame, Vec<UartIssue>), UartIssue> {
    let hl = sdk.header_len();
    let frame_number = u32_at(pkt, 20);
    let time_cpu_cycles = u32_at(pkt, 24);
    let num_obj = u32_at(pkt, 28) as usize;
    let num_tlv = u32_at(pkt, 32);
    let sub_frame_number = (sdk == Sdk::V3).then(|| u32_at(pkt, 36));
    let mut issues = Vec::new();
    let bad = |off: usize, kind: IssueKind, message: String| UartIssue {
        offset: at + off as u64,
        kind,
        message: format!("frame {frame_number}: {message}"),
    };
    let mut points: Vec<RadarPoint> = Vec::new();
    let mut side: Option<&[u8]> = None;
    let mut other_tlvs = Vec::new();
    let mut off = hl;
    for i in 0..num_tlv {
        if off + 8 > pkt.len() {
            return Err(bad(
                off,
                IssueKind::BadTlv,
                format!(
                    "TLV {i} of {num_tlv}: a TLV header inside the {} byte packet, it starts at {off}",
                    pkt.len()
                ),
            ));
        }
        let ty = u32_at(pkt, off);
        let len = u32_at(pkt, off + 4) as usize;
        let room = pkt.len() - off - 8;
        if len > room {
            return Err(bad(
                off,
                IssueKind::BadTlv,
                format!(
                    "TLV {i} (type {ty}): a length of at most {room} bytes (the packet's rest), found {len}"
                ),
            ));
        }
        let payload = &pkt[off + 8..off + 8 + len];
        match (sdk, ty) {
            (Sdk::V3, 1) => {
                if len != 16 * num_obj {
                    return Err(bad(
                        off,
                        IssueKind::BadTlv,
                        format!(
                            "detected points TLV of 16 x numDetectedObj = {} bytes, found {len}",
                            16 * num_obj
                        ),
                    ));
                }
                points = payload
                    .chunks_exact(16)
                    .map(|c| RadarPoint {
                        x: f32_at(c, 0),
                        y: f32_at(c, 4),
                        z: f32_at(c, 8),
                        velocity_mps: f32_at(c, 12),
                        snr_db: None,
                        noise_db: None,
                        range_idx: None,
                        doppler_idx: None,
                    })
                    .collect();
            }
            (Sdk::V3, 7) => {
                if len != 4 * num_obj {
                    return Err(bad(
                        off,
                        IssueKind::BadTlv,
                        format!(
                            "side info TLV of 4 x numDetectedObj = {} bytes, found {len}",
                            4 * num_obj
                        ),
                    ));
                }
                side = Some(payload);
            }
            (Sdk::V1, 1) => {
                if len < 4 {
                    return Err(bad(
                        off,
                        IssueKind::BadTlv,
                        format!(
                            "a detected objects TLV of at least 4 bytes (numObj, xyzQFormat), found {len}"
                        ),
                    ));
                }
                let n = u16_at(payload, 0) as usize;
                let q = u16_at(payload, 2);
                if len != 4 + 12 * n || q > 15 {
                    return Err(bad(
                        off,
                        IssueKind::BadTlv,
                        format!(
                            "a detected objects TLV of 4 + 12 x numObj = {} bytes with xyzQFormat <= 15, found {len} bytes, Q{q}",
                            4 + 12 * n
                        ),
                    ));
                }
                if n != num_obj {
                    return Err(bad(
                        off,
                        IssueKind::BadTlv,
                        format!("numObj {n} equal to the header's numDetectedObj {num_obj}"),
                    ));
                }
                let scale = 1.0 / (1u32 << q) as f32;
                points = payload[4..]
                    .chunks_exact(12)
                    .map(|c| {
                        let doppler = i16_at(c, 2);
                        RadarPoint {
                            x: i16_at(c, 6) as f32 * scale,
                            y: i16_at(c, 8) as f32 * scale,
                            z: i16_at(c, 10) as f32 * scale,
                            velocity_mps: doppler as f32 * opts.v_res_mps,
                            snr_db: None,
                            noise_db: None,
                            range_idx: Some(u16_at(c, 0)),
                            doppler_idx: Some(doppler),
                        }
                    })
                    .collect();
            }
            (Sdk::V3, 2..=9) | (Sdk::V1, 2..=6) => other_tlvs.push((ty, payload.to_vec())),
            _ => {
                issues.push(bad(
                    off,
                    IssueKind::UnknownTlv,
                    format!("TLV {i}: a documented TLV type, found {ty} ({len} bytes kept raw)"),
                ));
                other_tlvs.push((ty, payload.to_vec()));
            }
        }
        off += 8 + len;
    }
    if let Some(s) = side
        && s.len() == 4 * points.len()
    {
        for (p, c) in points.iter_mut().zip(s.chunks_exact(4)) {
            p.snr_db = Some(u16_at(c, 0) as f32 * 0.1);
            p.noise_db = Some(u16_at(c, 2) as f32 * 0.1);
        }
    }
    Ok((
        UartFrame {
            offset: at,
            sdk,
            frame_number,
            time_cpu_cycles,
            sub_frame_number,
            points,
            other_tlvs,
        },
        issues,
    ))
}

impl<R: Read> Iterator for UartReader<R> {
    type Item = Result<UartItem, UartError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(item) = self.pending.pop_front() {
                return Some(Ok(item));
            }
            if self.failed {
                return None;
            }
            let step = match self.seek_magic() {
                Ok(true) => self.frame_at_cursor().map(|_| true),
                other => other,
            };
            match step {
                Ok(true) => {}
                Ok(false) => self.failed = true,
                Err(e) => {
                    self.failed = true;
                    return Some(Err(e));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ti_uart::{V1Object, V3Point, write_frame_v1, write_frame_v3};

    fn v1(frame: u32) -> Vec<u8> {
        let o = V1Object {
            range_idx: 10,
            doppler_idx: 2,
            peak_val: 100,
            xyz_m: [0.5, 1.5, 0.0],
        };
        let mut out = Vec::new();
        write_frame_v1(&mut out, frame, 0, 8, &[o, o], &[]).unwrap();
        out
    }

    fn v3(frame: u32, extra: &[(u32, &[u8])]) -> Vec<u8> {
        let p = V3Point {
            xyz_m: [0.1, 2.0, 0.0],
            velocity_mps: -0.5,
            snr_01db: 250,
            noise_01db: 800,
        };
        let mut out = Vec::new();
        write_frame_v3(&mut out, frame, 0, 0, &[p; 3], extra).unwrap();
        out
    }

    fn parse_with(bytes: &[u8], chunk: usize) -> Vec<UartItem> {
        /// Hands out at most `chunk` bytes per read, like a slow serial port.
        struct Slow<'a>(&'a [u8], usize);
        impl Read for Slow<'_> {
            fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
                let n = self.1.min(buf.len()).min(self.0.len());
                buf[..n].copy_from_slice(&self.0[..n]);
                self.0 = &self.0[n..];
                Ok(n)
            }
        }
        UartReader::new(Slow(bytes, chunk), "test", UartOptions::default())
            .map(|i| i.unwrap())
            .collect()
    }

    fn summary(items: &[UartItem]) -> Vec<(u64, String)> {
        items
            .iter()
            .map(|i| match i {
                UartItem::Frame(f) => (f.offset, format!("frame {}", f.frame_number)),
                UartItem::Issue(i) => (i.offset, format!("{:?}", i.kind)),
            })
            .collect()
    }

    #[test]
    fn garbage_truncation_and_resync() {
        let (f1, f2, f3) = (v1(1), v1(2), v1(3));
        let mut s = vec![0xAA; 13];
        s.extend_from_slice(&f1);
        let o2 = s.len() as u64;
        s.extend_from_slice(&f2[..f2.len() / 2]);
        let o3 = s.len() as u64;
        s.extend_from_slice(&f3);
        let o_tail = s.len() as u64;
        s.extend_from_slice(&[0x02, 0x01, 0x55]); // garbage that starts like a magic word
        let o_cut = s.len() as u64;
        s.extend_from_slice(&v1(4)[..20]); // a frame cut inside its header
        let want = vec![
            (0, "Garbage".to_string()),
            (13, "frame 1".to_string()),
            (o2, "Truncated".to_string()),
            (o3, "frame 3".to_string()),
            (o_tail, "Garbage".to_string()),
            (o_cut, "Truncated".to_string()),
        ];
        for chunk in [1, 7, 64, 1 << 20] {
            assert_eq!(summary(&parse_with(&s, chunk)), want, "chunk {chunk}");
        }
        let items = parse_with(&s, 1 << 20);
        let UartItem::Issue(g) = &items[0] else {
            panic!()
        };
        assert!(g.message.contains("13 bytes"), "{}", g.message);
    }

    #[test]
    fn sdk_is_detected_per_frame() {
        let mut s = v1(1);
        s.extend_from_slice(&v3(2, &[]));
        let items = parse_with(&s, 1 << 20);
        let sdks: Vec<_> = items
            .iter()
            .map(|i| match i {
                UartItem::Frame(f) => (f.sdk, f.points.len()),
                _ => panic!("{i:?}"),
            })
            .collect();
        assert_eq!(sdks, [(Sdk::V1, 2), (Sdk::V3, 3)]);
        let UartItem::Frame(f) = &items[1] else {
            panic!()
        };
        assert_eq!(f.points[0].snr_db, Some(25.0));
        assert_eq!(f.points[0].noise_db, Some(80.0));
        assert_eq!(f.sub_frame_number, Some(0));
    }

    #[test]
    fn tlv_length_past_the_packet_is_an_issue() {
        let mut f = v3(5, &[]);
        // TLV 1 starts at 40; give it a length far past the packet.
        f[44..48].copy_from_slice(&100_000u32.to_le_bytes());
        f.extend_from_slice(&v3(6, &[]));
        let items = parse_with(&f, 1 << 20);
        let UartItem::Issue(i) = &items[0] else {
            panic!("{items:?}")
        };
        assert_eq!((i.kind, i.offset), (IssueKind::BadTlv, 40));
        assert!(i.message.contains("100000"), "{}", i.message);
        assert!(matches!(&items[1], UartItem::Frame(f) if f.frame_number == 6));
    }

    #[test]
    fn unknown_tlv_is_kept_and_reported() {
        let f = v3(5, &[(77, &[9, 9])]);
        let items = parse_with(&f, 1 << 20);
        let UartItem::Issue(i) = &items[0] else {
            panic!("{items:?}")
        };
        assert_eq!(i.kind, IssueKind::UnknownTlv);
        assert!(i.message.contains("77"));
        let UartItem::Frame(fr) = &items[1] else {
            panic!()
        };
        assert_eq!(fr.other_tlvs, vec![(77, vec![9, 9])]);
        assert_eq!(fr.points.len(), 3);
    }

    #[test]
    fn impossible_packet_length_resyncs() {
        let mut f = v3(1, &[]);
        f[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
        f.extend_from_slice(&v3(2, &[]));
        let got = summary(&parse_with(&f, 1 << 20));
        assert_eq!(got[0], (0, "BadHeader".to_string()));
        assert_eq!(got.last().unwrap().1, "frame 2");
    }

    #[test]
    fn wrong_object_count_is_an_issue() {
        let mut f = v3(1, &[]);
        f[28..32].copy_from_slice(&4u32.to_le_bytes()); // header says 4, TLV 1 holds 3
        let items = parse_with(&f, 1 << 20);
        assert!(
            matches!(&items[..], [UartItem::Issue(i)] if i.kind == IssueKind::BadTlv),
            "{items:?}"
        );
    }
}
