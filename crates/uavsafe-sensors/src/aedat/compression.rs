//! Packet compression of AEDAT 4.0: none, LZ4 frame, LZ4 frame (high compression), Zstandard.

use std::io::{Read, Write};

use super::AedatError;
use super::lz4_frame::{FrameError, Lz4Frames};

/// The largest decompressed packet accepted, whatever its compressed size (a 4K BGRA frame is
/// 33 MB; DV's event packets are a few hundred KB).
pub const MAX_PACKET_BYTES: u64 = 1 << 28;

/// How the packets of a file are compressed (the IOHeader's `compression`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
pub enum Compression {
    /// Uncompressed flatbuffers.
    None,
    /// LZ4 frame format (DV's default).
    #[default]
    Lz4,
    /// LZ4 frame format written at high compression. On write this crate uses the regular LZ4
    /// encoder (the stream format is the same; only the ratio differs).
    Lz4High,
    /// Zstandard (also used for DV's `ZSTD_HIGH`, which has the same stream format).
    Zstd,
}

impl Compression {
    /// The IOHeader `CompressionType` value.
    pub fn code(self) -> i32 {
        match self {
            Compression::None => 0,
            Compression::Lz4 => 1,
            Compression::Lz4High => 2,
            Compression::Zstd => 3,
        }
    }

    /// Maps an IOHeader `CompressionType` value (4 = ZSTD_HIGH reads as [`Compression::Zstd`]).
    pub fn from_code(code: i32) -> Option<Compression> {
        match code {
            0 => Some(Compression::None),
            1 => Some(Compression::Lz4),
            2 => Some(Compression::Lz4High),
            3 | 4 => Some(Compression::Zstd),
            _ => None,
        }
    }

    /// The name DV writes into the info node (`NONE`, `LZ4`, `LZ4_HIGH`, `ZSTD`).
    pub fn dv_name(self) -> &'static str {
        match self {
            Compression::None => "NONE",
            Compression::Lz4 => "LZ4",
            Compression::Lz4High => "LZ4_HIGH",
            Compression::Zstd => "ZSTD",
        }
    }
}

/// log2 of the smallest Zstandard window the reader always accepts (8 MiB).
const ZSTD_MIN_WINDOW_LOG: u32 = 23;

impl Compression {
    /// The most bytes one compressed byte can decompress to in this format: 1 for NONE; 255 for
    /// LZ4 (a match length grows by at most 255 per extension byte); 32768 for Zstandard (an RLE
    /// block of 4 bytes gives at most one 128 KiB block).
    pub fn max_ratio(self) -> u64 {
        match self {
            Compression::None => 1,
            Compression::Lz4 | Compression::Lz4High => 255,
            Compression::Zstd => 32_768,
        }
    }

    /// The largest decompressed size accepted for `compressed` bytes:
    /// `min(MAX_PACKET_BYTES, max_ratio × compressed)`.
    pub fn max_decompressed(self, compressed: u64) -> u64 {
        self.max_ratio()
            .saturating_mul(compressed)
            .min(MAX_PACKET_BYTES)
    }
}

/// Decompresses `input`, a compressed size-prefixed flatbuffer, into `out` and returns its length
/// `n`: exactly the 4-byte prefix plus the bytes it says follow, in `out[..n]` (anything after is
/// ignored, as DV does). `out` only grows, so a buffer reused across packets is not zeroed for
/// each; its bytes past `n` are garbage. `offset` is the payload's file offset, for errors.
///
/// Memory: `out` grows only as far as [`Compression::max_decompressed`] of the compressed size
/// the file gives allows (LZ4: plus nothing; a block is decoded into at most that room), and the
/// prefix is checked against the same bound before the rest is read, so a forged prefix or block
/// cannot make the reader allocate more than the format allows for that packet (and never more
/// than [`MAX_PACKET_BYTES`]).
pub(crate) fn decompress(
    c: Compression,
    input: &[u8],
    out: &mut Vec<u8>,
    file: &str,
    offset: u64,
) -> Result<usize, AedatError> {
    let err = |source| AedatError::Decompress {
        file: file.to_string(),
        offset,
        compression: c.dv_name(),
        source,
    };
    let cap = c.max_decompressed(input.len() as u64);
    let too_short = |got: usize| {
        AedatError::format(
            file,
            offset,
            format!("a size-prefixed flatbuffer, the packet decompresses to only {got} bytes"),
        )
    };
    let too_big = |claimed: u64| {
        AedatError::format(
            file,
            offset,
            format!(
                "a packet of at most {cap} bytes decompressed ({} compressed bytes; {} expands at \
                 most {}-fold, and no packet may exceed {MAX_PACKET_BYTES}), its size prefix \
                 claims {claimed}",
                input.len(),
                c.dv_name(),
                c.max_ratio()
            ),
        )
    };
    let too_few = |claimed: u64, got: usize| {
        AedatError::format(
            file,
            offset,
            format!(
                "{claimed} bytes decompressed, as the flatbuffer size prefix says; the packet \
                 decompresses to {got}"
            ),
        )
    };
    let prefix_of = |b: &[u8]| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as u64 + 4;
    if matches!(c, Compression::Lz4 | Compression::Lz4High) {
        let lz4_err = |e: FrameError| err(std::io::Error::new(std::io::ErrorKind::InvalidData, e));
        let mut frames = Lz4Frames::new(input);
        let (mut pos, mut claimed) = (0usize, None);
        loop {
            if let Some(n) = claimed
                && pos >= n
            {
                frames.finish(out, pos).map_err(lz4_err)?;
                break;
            }
            match frames.next_block(out, pos, cap as usize).map_err(lz4_err)? {
                Some(p) => pos = p,
                None => break,
            }
            if claimed.is_none() && pos >= 4 {
                let n = prefix_of(&out[..4]);
                if n > cap {
                    return Err(too_big(n));
                }
                claimed = Some(n as usize);
            }
        }
        return match claimed {
            None => Err(too_short(pos)),
            Some(n) if pos < n => Err(too_few(n as u64, pos)),
            Some(n) => Ok(n),
        };
    }
    let mut reader: Box<dyn Read + '_> = match c {
        Compression::Zstd => {
            let mut d = zstd::stream::read::Decoder::with_buffer(input).map_err(err)?;
            // The decoder's window is the other allocation a frame header chooses: no larger
            // than the packet may be, but at least 8 MiB (2^23, the window of every level up
            // to 19 when the encoder is not told the size, as a streaming encoder is not).
            let log = (64 - cap.saturating_sub(1).leading_zeros()).clamp(ZSTD_MIN_WINDOW_LOG, 27);
            d.window_log_max(log).map_err(err)?;
            Box::new(d)
        }
        _ => Box::new(input),
    };
    let mut prefix = [0u8; 4];
    let got = read_full(&mut reader, &mut prefix).map_err(err)?;
    if got < 4 {
        return Err(too_short(got));
    }
    let claimed = prefix_of(&prefix);
    if claimed > cap {
        return Err(too_big(claimed));
    }
    let n = claimed as usize;
    if out.len() < n {
        out.resize(n, 0);
    }
    out[..4].copy_from_slice(&prefix);
    let got = read_full(&mut reader, &mut out[4..n]).map_err(err)?;
    if got + 4 < n {
        return Err(too_few(claimed, got + 4));
    }
    Ok(n)
}

/// Reads until `buf` is full or the input ends; returns the bytes read.
fn read_full(r: &mut dyn Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

/// Compresses `input` into `out` (cleared first).
pub(crate) fn compress(c: Compression, input: &[u8], out: &mut Vec<u8>) -> std::io::Result<()> {
    out.clear();
    match c {
        Compression::None => out.extend_from_slice(input),
        Compression::Lz4 | Compression::Lz4High => {
            let mut enc = lz4_flex::frame::FrameEncoder::new(std::mem::take(out));
            enc.write_all(input)?;
            *out = enc.finish().map_err(std::io::Error::other)?;
        }
        Compression::Zstd => {
            let mut enc = zstd::stream::write::Encoder::new(std::mem::take(out), 3)?;
            enc.write_all(input)?;
            *out = enc.finish()?;
        }
    }
    Ok(())
}
