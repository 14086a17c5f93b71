//! The LZ4 frame format (lz4 `doc/lz4_Frame_format.md` v1.6) decoded block by block straight into
//! the caller's buffer, with lz4_flex's block decoder and xxHash32 for the checksums.
//!
//! lz4_flex's `FrameDecoder` allocates a window of twice the block size plus 64 KiB for every
//! frame and copies each block out of it; an AEDAT packet is one small frame (DV writes 64 KiB
//! linked blocks, packets of a few KiB), so that allocation and copy cost more than the
//! decompression itself. Here blocks land where they belong and a linked block's dictionary is
//! the output before it.

use lz4_flex::block::{decompress_into, decompress_into_with_dict};
use twox_hash::XxHash32;

const MAGIC: u32 = 0x184D_2204;
const LEGACY_MAGIC: u32 = 0x184C_2102;
const SKIPPABLE_MASK: u32 = 0xFFFF_FFF0;
const SKIPPABLE: u32 = 0x184D_2A50;
/// How far back a match may reach: a linked block's dictionary.
const WINDOW: usize = 64 * 1024;

/// Where in the compressed input the frame stops making sense, and what was expected there.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct FrameError {
    /// Byte offset in the compressed input.
    pub at: usize,
    /// What the format requires there.
    pub expected: String,
}

impl std::fmt::Display for FrameError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "byte {} of the compressed packet: expected {}",
            self.at, self.expected
        )
    }
}

impl std::error::Error for FrameError {}

fn fail<T>(at: usize, expected: impl Into<String>) -> Result<T, FrameError> {
    Err(FrameError {
        at,
        expected: expected.into(),
    })
}

/// The state of the frame being decoded.
struct Frame {
    block_max: usize,
    linked: bool,
    block_checksum: bool,
    content_checksum: bool,
    content_size: Option<u64>,
    /// Where the frame's output starts in `out`.
    start: usize,
}

/// A decoder over the concatenated LZ4 frames of `input` (skippable frames skipped).
pub(crate) struct Lz4Frames<'a> {
    input: &'a [u8],
    at: usize,
    frame: Option<Frame>,
}

impl<'a> Lz4Frames<'a> {
    /// A decoder positioned at the first frame of `input`.
    pub fn new(input: &'a [u8]) -> Self {
        Lz4Frames {
            input,
            at: 0,
            frame: None,
        }
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], FrameError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.input.len());
        match end {
            Some(e) => {
                let s = &self.input[self.at..e];
                self.at = e;
                Ok(s)
            }
            None => fail(
                self.at,
                format!(
                    "{what} ({n} bytes), the packet ends after {}",
                    self.input.len() - self.at
                ),
            ),
        }
    }

    fn u32(&mut self, what: &str) -> Result<u32, FrameError> {
        let b = self.take(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    /// Reads frame headers (skipping skippable frames) until a frame starts; `false` at the end of
    /// the input.
    fn start_frame(&mut self, pos: usize) -> Result<bool, FrameError> {
        loop {
            if self.at == self.input.len() {
                return Ok(false);
            }
            let magic_at = self.at;
            let magic = self.u32("an LZ4 frame magic number")?;
            if magic & SKIPPABLE_MASK == SKIPPABLE {
                let n = self.u32("the size of a skippable frame")?;
                self.take(n as usize, "a skippable frame's content")?;
                continue;
            }
            if magic == LEGACY_MAGIC {
                return fail(
                    magic_at,
                    "an LZ4 frame (magic 0x184D2204); this is the legacy format, which DV does not write",
                );
            }
            if magic != MAGIC {
                return fail(
                    magic_at,
                    format!("the LZ4 frame magic number 0x184D2204, found {magic:#010x}"),
                );
            }
            let fd_at = self.at;
            let fd = self.take(2, "an LZ4 frame descriptor")?;
            let (flg, bd) = (fd[0], fd[1]);
            if flg >> 6 != 1 {
                return fail(
                    fd_at,
                    format!("LZ4 frame version 01, found {:02b}", flg >> 6),
                );
            }
            if flg & 0b10 != 0 || bd & 0b1000_1111 != 0 {
                return fail(fd_at, "an LZ4 frame descriptor with its reserved bits 0");
            }
            if flg & 1 != 0 {
                return fail(fd_at, "an LZ4 frame without a dictionary id");
            }
            let block_max = match (bd >> 4) & 7 {
                4 => 64 << 10,
                5 => 256 << 10,
                6 => 1 << 20,
                7 => 4 << 20,
                other => {
                    return fail(
                        fd_at + 1,
                        format!("an LZ4 block maximum size code of 4..=7, found {other}"),
                    );
                }
            };
            let content_size = if flg & 0b1000 != 0 {
                let b = self.take(8, "the LZ4 frame's content size")?;
                Some(u64::from_le_bytes(b.try_into().expect("8 bytes")))
            } else {
                None
            };
            let hc_at = self.at;
            let hc = self.take(1, "the LZ4 frame header checksum")?[0];
            let want = (XxHash32::oneshot(0, &self.input[fd_at..hc_at]) >> 8) as u8;
            if hc != want {
                return fail(
                    hc_at,
                    format!("the LZ4 frame header checksum {want:#04x}, found {hc:#04x}"),
                );
            }
            self.frame = Some(Frame {
                block_max,
                linked: flg & 0b10_0000 == 0,
                block_checksum: flg & 0b1_0000 != 0,
                content_checksum: flg & 0b100 != 0,
                content_size,
                start: pos,
            });
            return Ok(true);
        }
    }

    /// Decodes the next block into `out[pos..]`, never letting the output pass `cap` bytes, and
    /// returns the new end of the output; `None` when the input holds no more frames. `out` only
    /// grows (its length is a high-water mark, so a reused buffer is not zeroed again); the bytes
    /// past the returned end are garbage.
    pub fn next_block(
        &mut self,
        out: &mut Vec<u8>,
        pos: usize,
        cap: usize,
    ) -> Result<Option<usize>, FrameError> {
        loop {
            if self.frame.is_none() && !self.start_frame(pos)? {
                return Ok(None);
            }
            let f = self.frame.as_ref().expect("a frame was started");
            let (block_max, linked, block_checksum, start) =
                (f.block_max, f.linked, f.block_checksum, f.start);
            let size_at = self.at;
            let word = self.u32("an LZ4 block size or end mark")?;
            if word == 0 {
                self.end_frame(out, pos)?;
                continue;
            }
            let stored = word & 0x8000_0000 != 0;
            let len = (word & 0x7FFF_FFFF) as usize;
            if len > block_max {
                return fail(
                    size_at,
                    format!("an LZ4 block of at most {block_max} bytes, its size says {len}"),
                );
            }
            let data = self.take(len, "an LZ4 block")?;
            if block_checksum {
                let sum_at = self.at;
                let sum = self.u32("an LZ4 block checksum")?;
                let want = XxHash32::oneshot(0, data);
                if sum != want {
                    return fail(
                        sum_at,
                        format!("the LZ4 block checksum {want:#010x}, found {sum:#010x}"),
                    );
                }
            }
            let past_cap = || {
                fail(
                    size_at,
                    format!("a packet of at most {cap} bytes decompressed, this block passes it"),
                )
            };
            let room = block_max.min(cap.saturating_sub(pos));
            if out.len() < pos + room {
                out.resize(pos + room, 0);
            }
            let n = if stored {
                if len > room {
                    return past_cap();
                }
                out[pos..pos + len].copy_from_slice(data);
                len
            } else {
                let (before, after) = out.split_at_mut(pos);
                let dest = &mut after[..room];
                let r = if linked && pos > start {
                    decompress_into_with_dict(
                        data,
                        dest,
                        &before[start.max(pos.saturating_sub(WINDOW))..],
                    )
                } else {
                    decompress_into(data, dest)
                };
                match r {
                    Ok(n) => n,
                    Err(lz4_flex::block::DecompressError::OutputTooSmall { .. }) => {
                        return past_cap();
                    }
                    Err(e) => return fail(size_at + 4, format!("a valid LZ4 block ({e})")),
                }
            };
            return Ok(Some(pos + n));
        }
    }

    /// Checks the content size and checksum of the frame that ends at `out[..pos]`.
    fn end_frame(&mut self, out: &[u8], pos: usize) -> Result<(), FrameError> {
        let f = self.frame.take().expect("a frame was started");
        let content = &out[f.start..pos];
        if let Some(n) = f.content_size
            && n != content.len() as u64
        {
            return fail(
                self.at - 4,
                format!(
                    "the {n} bytes the LZ4 frame header announces, the frame holds {}",
                    content.len()
                ),
            );
        }
        if f.content_checksum {
            let sum_at = self.at;
            let sum = self.u32("the LZ4 content checksum")?;
            let want = XxHash32::oneshot(0, content);
            if sum != want {
                return fail(
                    sum_at,
                    format!("the LZ4 content checksum {want:#010x}, found {sum:#010x}"),
                );
            }
        }
        Ok(())
    }

    /// When the current frame ends right here (its end mark follows), checks it as
    /// [`Lz4Frames::next_block`] would on reading on; anything else after `pos` is left unread.
    pub fn finish(&mut self, out: &[u8], pos: usize) -> Result<(), FrameError> {
        if self.frame.is_some() && self.input.get(self.at..self.at + 4) == Some(&[0; 4]) {
            self.at += 4;
            self.end_frame(out, pos)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use std::io::{Read, Write};

    use lz4_flex::frame::{BlockMode, BlockSize, FrameEncoder, FrameInfo};

    use super::*;

    /// Every output of lz4_flex's own frame encoder for `data` with these options.
    fn encode(data: &[u8], info: FrameInfo) -> Vec<u8> {
        let mut enc = FrameEncoder::with_frame_info(info, Vec::new());
        enc.write_all(data).unwrap();
        enc.finish().unwrap()
    }

    fn decode_all(input: &[u8], cap: usize) -> Result<Vec<u8>, FrameError> {
        let mut f = Lz4Frames::new(input);
        let mut out = Vec::new();
        let mut pos = 0;
        while let Some(p) = f.next_block(&mut out, pos, cap)? {
            pos = p;
        }
        out.truncate(pos);
        Ok(out)
    }

    /// Compressible but not trivial: text-like runs with a slowly changing alphabet.
    fn sample(n: usize) -> Vec<u8> {
        let mut s = 0x9E37_79B9u32;
        (0..n)
            .map(|i| {
                s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                if (s >> 28) < 11 {
                    b'a' + ((i / 97) % 26) as u8
                } else {
                    (s >> 20) as u8
                }
            })
            .collect()
    }

    #[test]
    fn decodes_what_lz4_flex_encodes_in_every_mode() {
        for &n in &[0usize, 1, 5_000, 64 << 10, 300_000] {
            let data = sample(n);
            for mode in [BlockMode::Linked, BlockMode::Independent] {
                for size in [BlockSize::Max64KB, BlockSize::Max256KB, BlockSize::Max4MB] {
                    for (bsum, csum, csize) in [
                        (false, false, false),
                        (true, true, true),
                        (false, true, false),
                    ] {
                        let info = FrameInfo::new()
                            .block_mode(mode)
                            .block_size(size)
                            .block_checksums(bsum)
                            .content_checksum(csum)
                            .content_size(csize.then_some(n as u64));
                        let z = encode(&data, info);
                        let got = decode_all(&z, usize::MAX).unwrap();
                        assert!(got == data, "{n} bytes, {mode:?} {size:?} {bsum} {csum}");
                        // The same as lz4_flex's decoder.
                        let mut theirs = Vec::new();
                        lz4_flex::frame::FrameDecoder::new(&z[..])
                            .read_to_end(&mut theirs)
                            .unwrap();
                        assert!(theirs == got);
                    }
                }
            }
        }
    }

    #[test]
    fn concatenated_and_skippable_frames_read_as_one_stream() {
        let (a, b) = (sample(70_000), sample(3_000));
        let mut z = encode(&a, FrameInfo::new());
        z.extend_from_slice(&0x184D_2A53u32.to_le_bytes());
        z.extend_from_slice(&3u32.to_le_bytes());
        z.extend_from_slice(b"xyz");
        z.extend(encode(&b, FrameInfo::new().content_checksum(true)));
        let got = decode_all(&z, usize::MAX).unwrap();
        assert_eq!(got.len(), a.len() + b.len());
        assert!(got[..a.len()] == a[..] && got[a.len()..] == b[..]);
    }

    #[test]
    fn corruption_is_an_error_at_its_byte() {
        let data = sample(100_000);
        let z = encode(
            &data,
            FrameInfo::new()
                .block_checksums(true)
                .content_checksum(true),
        );
        // Header checksum (byte 6 of a frame without content size).
        let mut bad = z.clone();
        bad[6] ^= 1;
        let e = decode_all(&bad, usize::MAX).unwrap_err();
        assert_eq!(e.at, 6, "{e}");
        assert!(e.expected.contains("header checksum"), "{e}");
        // A byte inside the first block: its checksum fails.
        let mut bad = z.clone();
        bad[20] ^= 0x40;
        let e = decode_all(&bad, usize::MAX).unwrap_err();
        assert!(e.expected.contains("block checksum"), "{e}");
        // The content checksum.
        let mut bad = z.clone();
        let k = bad.len() - 1;
        bad[k] ^= 1;
        let e = decode_all(&bad, usize::MAX).unwrap_err();
        assert_eq!(e.at, k - 3);
        assert!(e.expected.contains("content checksum"), "{e}");
        // Truncated anywhere: an error, never a panic.
        for cut in [0, 3, 5, 6, 7, 9, 100, z.len() - 5, z.len() - 1] {
            let r = decode_all(&z[..cut], usize::MAX);
            assert!(cut == 0 || r.is_err(), "cut at {cut}: {r:?}");
        }
        // Not a frame.
        let e = decode_all(b"#!AER-DAT4.0", usize::MAX).unwrap_err();
        assert!(e.expected.contains("magic"), "{e}");
    }

    #[test]
    fn the_cap_bounds_the_output() {
        // 1 MiB of zeros compresses to a few KiB; with a cap of 100 KiB it is refused before
        // more than the cap plus one block is allocated.
        let z = encode(&vec![0u8; 1 << 20], FrameInfo::new());
        let mut f = Lz4Frames::new(&z);
        let mut out = Vec::new();
        let mut pos = 0;
        let e = loop {
            match f.next_block(&mut out, pos, 100 << 10) {
                Ok(Some(p)) => pos = p,
                Ok(None) => panic!("decoded past the cap"),
                Err(e) => break e,
            }
        };
        assert!(e.expected.contains("at most 102400 bytes"), "{e}");
        assert!(out.len() <= 100 << 10, "{}", out.len());
    }
}
