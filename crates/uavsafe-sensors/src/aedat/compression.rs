//! Packet compression of AEDAT 4.0: none, LZ4 frame, LZ4 frame (high compression), Zstandard.

use std::io::{Read, Write};

use super::AedatError;

/// The largest decompressed packet accepted (guards against decompression bombs).
pub(crate) const MAX_PACKET_BYTES: u64 = 1 << 28;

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

/// Decompresses `input` into `out` (cleared first). `offset` is the payload's file offset, for errors.
pub(crate) fn decompress(
    c: Compression,
    input: &[u8],
    out: &mut Vec<u8>,
    file: &str,
    offset: u64,
) -> Result<(), AedatError> {
    out.clear();
    let err = |source| AedatError::Decompress {
        file: file.to_string(),
        offset,
        compression: c.dv_name(),
        source,
    };
    let limit = MAX_PACKET_BYTES + 1;
    match c {
        Compression::None => out.extend_from_slice(input),
        Compression::Lz4 | Compression::Lz4High => {
            lz4_flex::frame::FrameDecoder::new(input)
                .take(limit)
                .read_to_end(out)
                .map_err(err)?;
        }
        Compression::Zstd => {
            zstd::stream::read::Decoder::with_buffer(input)
                .map_err(err)?
                .take(limit)
                .read_to_end(out)
                .map_err(err)?;
        }
    }
    if out.len() as u64 > MAX_PACKET_BYTES {
        return Err(AedatError::format(
            file,
            offset,
            format!("a packet that decompresses to at most {MAX_PACKET_BYTES} bytes"),
        ));
    }
    Ok(())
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
