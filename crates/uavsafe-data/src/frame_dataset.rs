//! [`FrameDataset`]: the frames of a list of recordings as training samples (tensor + label),
//! read lazily. Opening indexes each recording once ([`PacketIndex`]: one pass over its AEDAT
//! file); [`FrameDataset::get`] then decodes only the frame's packet and the event packets of its
//! DVS window. An optional on-disk cache (u8 or f16 per value) keeps built tensors so that later
//! epochs do not decode AEDAT again. `get` takes `&self` and may be called from several threads.

use std::fs::{File, OpenOptions};
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};

use crate::calibration::Calibration;
use crate::dvs::DVS_WINDOW_US;
use crate::error::DataError;
use crate::packet_index::PacketIndex;
use crate::recording::Recording;
use crate::tensor::{TensorBuilder, TensorSpec};

/// One training sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// T, 6·H·W, CHW.
    pub tensor: Vec<f32>,
    /// H.
    pub height: usize,
    /// W.
    pub width: usize,
    /// A person is present.
    pub present: bool,
    /// (x1, y1, x2, y2) in [0, 1]; zeros when absent.
    pub bbox: [f32; 4],
    /// Recording name.
    pub recording: String,
    /// Frame index in the recording.
    pub frame: u32,
}

/// Value type of the on-disk cache.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CacheDtype {
    /// round(v · 255): 1 byte per value (DVS resolution 10 ms / 255 ≈ 39 µs).
    U8,
    /// IEEE half: 2 bytes per value.
    F16,
}

impl CacheDtype {
    fn bytes(self) -> usize {
        match self {
            CacheDtype::U8 => 1,
            CacheDtype::F16 => 2,
        }
    }
}

/// Where and how to cache tensors.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CacheConfig {
    /// Cache folder (created if missing).
    pub dir: PathBuf,
    /// Value type.
    pub dtype: CacheDtype,
}

struct Cache {
    file: File,
    dtype: CacheDtype,
    entry: u64,
}

/// Version 2: each entry is `[written: u8][crc32 of the payload: u32 LE][payload]`.
const CACHE_MAGIC: &[u8; 8] = b"UAVSTC02";
/// Bytes before an entry's payload: the written flag and the checksum.
const ENTRY_PREFIX: usize = 5;
const CACHE_HEADER: u64 = 64;

struct Entry {
    rec: Recording,
    index: PacketIndex,
    builder: TensorBuilder,
    cache: Option<Cache>,
}

/// Samples over the frames of several recordings.
pub struct FrameDataset {
    entries: Vec<Entry>,
    /// (entry, frame position in the entry's index) of each sample.
    items: Vec<(u32, u32)>,
    spec: TensorSpec,
    warnings: Vec<String>,
}

fn fnv(h: &mut u64, bytes: &[u8]) {
    for b in bytes {
        *h ^= *b as u64;
        *h = h.wrapping_mul(0x100000001b3);
    }
}

impl FrameDataset {
    /// Opens and indexes `recordings`. Without a calibration the radar channel is zero. Frames
    /// without a label row are used as "absent" with a warning.
    pub fn new(
        recordings: &[PathBuf],
        spec: TensorSpec,
        calibration: Option<&Calibration>,
        cache: Option<&CacheConfig>,
    ) -> Result<Self, DataError> {
        let mut entries = Vec::new();
        let mut items = Vec::new();
        let mut warnings = Vec::new();
        if let Some(c) = cache {
            std::fs::create_dir_all(&c.dir).map_err(|e| DataError::io(&c.dir, e))?;
        }
        for dir in recordings {
            let mut rec = Recording::open(dir)?;
            if let Some(c) = calibration.and_then(|c| c.static_clutter.config()) {
                rec.reject_static_clutter(c);
            }
            warnings.extend(rec.warnings().iter().cloned());
            let index = PacketIndex::build(&rec.aedat_path())?;
            let projector = calibration.map(|c| c.projector(rec.meta().radar.d_max_m));
            let builder = TensorBuilder::new(spec, &rec.meta().intrinsics, projector)?;
            let unlabelled = index
                .frames
                .iter()
                .filter(|f| rec.label(f.ordinal).is_none())
                .count();
            if unlabelled > 0 {
                warnings.push(format!(
                    "{}: {unlabelled} of {} frames have no label row; used as absent",
                    dir.display(),
                    index.frames.len()
                ));
            }
            let k = entries.len() as u32;
            items.extend((0..index.frames.len() as u32).map(|j| (k, j)));
            let cache = match cache {
                Some(c) => Some(Self::open_cache(
                    c,
                    &rec,
                    &index,
                    &builder,
                    spec,
                    calibration,
                )?),
                None => None,
            };
            entries.push(Entry {
                rec,
                index,
                builder,
                cache,
            });
        }
        Ok(FrameDataset {
            entries,
            items,
            spec,
            warnings,
        })
    }

    fn open_cache(
        c: &CacheConfig,
        rec: &Recording,
        index: &PacketIndex,
        builder: &TensorBuilder,
        spec: TensorSpec,
        calibration: Option<&Calibration>,
    ) -> Result<Cache, DataError> {
        let mut h = 0xcbf29ce484222325u64;
        let dir = rec
            .dir()
            .canonicalize()
            .unwrap_or_else(|_| rec.dir().to_path_buf());
        fnv(&mut h, dir.to_string_lossy().as_bytes());
        fnv(&mut h, rec.meta().to_toml().as_bytes());
        for f in [
            crate::recording::RADAR_FILE,
            crate::recording::ALTIMETER_FILE,
            crate::recording::LABELS_FILE,
            crate::recording::AEDAT_FILE,
        ] {
            let md = std::fs::metadata(rec.dir().join(f))
                .map_err(|e| DataError::io(rec.dir().join(f), e))?;
            fnv(&mut h, &md.len().to_le_bytes());
            if let Ok(t) = md.modified()
                && let Ok(d) = t.duration_since(std::time::UNIX_EPOCH)
            {
                fnv(&mut h, &d.as_nanos().to_le_bytes());
            }
        }
        fnv(&mut h, &spec.downscale.to_le_bytes());
        if let Some(cal) = calibration {
            fnv(&mut h, toml::to_string(cal).unwrap_or_default().as_bytes());
        }
        let ext = match c.dtype {
            CacheDtype::U8 => "u8",
            CacheDtype::F16 => "f16",
        };
        let path = c.dir.join(format!("{}-{h:016x}.{ext}", rec.meta().name));
        let n = index.frames.len() as u64;
        let entry = (ENTRY_PREFIX + builder.len() * c.dtype.bytes()) as u64;
        let mut header = [0u8; CACHE_HEADER as usize];
        header[..8].copy_from_slice(CACHE_MAGIC);
        header[8..16].copy_from_slice(&n.to_le_bytes());
        header[16..24].copy_from_slice(&entry.to_le_bytes());
        header[24..32].copy_from_slice(&h.to_le_bytes());
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| DataError::io(&path, e))?;
        let mut found = [0u8; CACHE_HEADER as usize];
        let ok = file.read_exact_at(&mut found, 0).is_ok()
            && found == header
            && file.metadata().map(|m| m.len()).unwrap_or(0) == CACHE_HEADER + n * entry;
        if !ok {
            file.set_len(0).map_err(|e| DataError::io(&path, e))?;
            file.set_len(CACHE_HEADER + n * entry)
                .map_err(|e| DataError::io(&path, e))?;
            file.write_all_at(&header, 0)
                .map_err(|e| DataError::io(&path, e))?;
        }
        Ok(Cache {
            file,
            dtype: c.dtype,
            entry,
        })
    }

    /// Number of samples (frames of all recordings).
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// `true` without frames.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// The tensor spec.
    pub fn spec(&self) -> TensorSpec {
        self.spec
    }

    /// Warnings of the recordings and of indexing.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The recordings, in the order given.
    pub fn recordings(&self) -> impl Iterator<Item = &Recording> {
        self.entries.iter().map(|e| &e.rec)
    }

    /// Indices of the samples of recording `name`.
    pub fn indices_of(&self, name: &str) -> Vec<usize> {
        self.items
            .iter()
            .enumerate()
            .filter(|(_, (k, _))| self.entries[*k as usize].rec.meta().name == name)
            .map(|(i, _)| i)
            .collect()
    }

    /// (recording name, frame ordinal) of every sample, in sample order, without reading a frame.
    pub fn frame_ids(&self) -> impl Iterator<Item = (&str, u32)> + '_ {
        self.items.iter().map(|&(k, j)| {
            let e = &self.entries[k as usize];
            (
                e.rec.meta().name.as_str(),
                e.index.frames[j as usize].ordinal,
            )
        })
    }

    /// Sample `i` (from the cache when it holds it).
    pub fn get(&self, i: usize) -> Result<Sample, DataError> {
        let &(k, j) = self.items.get(i).ok_or_else(|| {
            DataError::invalid(
                "FrameDataset::get",
                format!("index {i} of {}", self.items.len()),
            )
        })?;
        let e = &self.entries[k as usize];
        let fr = e.index.frames[j as usize];
        let (height, width) = e.builder.dims();
        let label = e.rec.label(fr.ordinal);
        let mut sample = Sample {
            tensor: Vec::new(),
            height,
            width,
            present: label.is_some_and(|l| l.present),
            bbox: label.filter(|l| l.present).map_or([0.0; 4], |l| l.bbox),
            recording: e.rec.meta().name.clone(),
            frame: fr.ordinal,
        };
        if let Some(c) = &e.cache
            && let Some(t) = Self::cache_read(c, j as u64, e.builder.len(), e.index.path())?
        {
            sample.tensor = t;
            return Ok(sample);
        }
        let frame = e.index.frame(j as usize)?;
        let events = e
            .index
            .events_in(frame.t_us.saturating_sub(DVS_WINDOW_US), frame.t_us)?;
        let dets = e.rec.radar_frame_at(frame.t_us);
        let h = e.rec.altimeter().height_at(frame.t_us);
        let mut b = e.builder.clone();
        let mut t = vec![0.0f32; b.len()];
        b.build(&frame, &events, dets, h, &mut t)?;
        if let Some(c) = &e.cache {
            Self::cache_write(c, j as u64, &t, e.index.path())?;
            t = Self::cache_read(c, j as u64, t.len(), e.index.path())?.unwrap_or(t);
        }
        sample.tensor = t;
        Ok(sample)
    }

    fn cache_read(
        c: &Cache,
        j: u64,
        len: usize,
        src: &Path,
    ) -> Result<Option<Vec<f32>>, DataError> {
        let at = CACHE_HEADER + j * c.entry;
        let mut buf = vec![0u8; c.entry as usize];
        c.file
            .read_exact_at(&mut buf, at)
            .map_err(|e| DataError::io(src, e))?;
        if buf[0] != 1 {
            return Ok(None);
        }
        let payload = &buf[ENTRY_PREFIX..];
        let sum = u32::from_le_bytes([buf[1], buf[2], buf[3], buf[4]]);
        if crc32fast::hash(payload) != sum {
            // Torn by a crash or corrupted on disk: rebuilt by the caller, never trusted.
            return Ok(None);
        }
        let t: Vec<f32> = match c.dtype {
            CacheDtype::U8 => payload.iter().map(|&b| b as f32 / 255.0).collect(),
            CacheDtype::F16 => payload
                .chunks_exact(2)
                .map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f32())
                .collect(),
        };
        debug_assert_eq!(t.len(), len);
        Ok(Some(t))
    }

    fn cache_write(c: &Cache, j: u64, t: &[f32], src: &Path) -> Result<(), DataError> {
        let at = CACHE_HEADER + j * c.entry;
        let mut buf = Vec::with_capacity(c.entry as usize);
        buf.extend_from_slice(&[0u8; ENTRY_PREFIX]);
        match c.dtype {
            CacheDtype::U8 => {
                buf.extend(t.iter().map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8))
            }
            CacheDtype::F16 => {
                for v in t {
                    buf.extend_from_slice(&half::f16::from_f32(*v).to_le_bytes());
                }
            }
        }
        let sum = crc32fast::hash(&buf[ENTRY_PREFIX..]);
        buf[1..ENTRY_PREFIX].copy_from_slice(&sum.to_le_bytes());
        c.file
            .write_all_at(&buf, at)
            .map_err(|e| DataError::io(src, e))?;
        c.file
            .write_all_at(&[1], at)
            .map_err(|e| DataError::io(src, e))
    }
}
