//! [`GifAnnotator`]: an animated GIF of live detection. Each frame shows what the network saw
//! (`uavsafe_data::preview::render`: RGB with the true box in green, DVS +, DVS −, radar columns;
//! zeroed modalities appear black), the predicted box in red on the RGB panel when the model says
//! "present" (yellow when not), and a red bar over the panel of each flagged sensor (the radar
//! panel's for the altimeter too). Written under a temporary name ([`uavsafe_fs::PendingFile`]),
//! fsynced and renamed when finished.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, Rgb, RgbImage};
use uavsafe_data::{Label, Sample};

use crate::detector::FrameResult;
use crate::error::LiveError;
use crate::health::Modality;

/// Writes an annotated GIF frame by frame.
pub struct GifAnnotator {
    enc: Option<GifEncoder<BufWriter<File>>>,
    path: PathBuf,
    partial: uavsafe_fs::PendingFile,
    frame_ms: u32,
    written: usize,
    max_frames: usize,
}

fn rect(img: &mut RgbImage, b: [f32; 4], x_off: u32, w: u32, h: u32, colour: Rgb<u8>) {
    let px = |v: f32, n: u32| ((v.clamp(0.0, 1.0) * n as f32) as i64).min(n as i64 - 1);
    let (x1, y1, x2, y2) = (px(b[0], w), px(b[1], h), px(b[2], w), px(b[3], h));
    for x in x1..=x2 {
        for y in [y1, y2] {
            img.put_pixel(x_off + x as u32, y as u32, colour);
        }
    }
    for y in y1..=y2 {
        for x in [x1, x2] {
            img.put_pixel(x_off + x as u32, y as u32, colour);
        }
    }
}

impl GifAnnotator {
    /// Starts `path` (under a temporary name); at most `max_frames` frames, `frame_ms` each.
    pub fn create(path: &Path, frame_ms: u32, max_frames: usize) -> Result<Self, LiveError> {
        let partial = uavsafe_fs::PendingFile::create(path)?;
        let file = File::create(partial.temporary_path()).map_err(|source| LiveError::Io {
            path: partial.temporary_path().to_path_buf(),
            source,
        })?;
        let mut enc = GifEncoder::new_with_speed(BufWriter::new(file), 10);
        enc.set_repeat(Repeat::Infinite)
            .map_err(|e| LiveError::Gif {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
        Ok(GifAnnotator {
            enc: Some(enc),
            path: path.to_path_buf(),
            partial,
            frame_ms,
            written: 0,
            max_frames,
        })
    }

    /// Frames written so far.
    pub fn frames(&self) -> usize {
        self.written
    }

    /// Adds one frame: the tensor the model saw (`height` × `width` per channel), its result and
    /// the frame's label if the recording has one.
    pub fn add(
        &mut self,
        tensor: &[f32],
        height: usize,
        width: usize,
        result: &FrameResult,
        label: Option<&Label>,
    ) -> Result<(), LiveError> {
        if self.written >= self.max_frames {
            return Ok(());
        }
        let Some(enc) = self.enc.as_mut() else {
            return Ok(());
        };
        let sample = Sample {
            tensor: tensor.to_vec(),
            height,
            width,
            present: label.is_some_and(|l| l.present),
            bbox: label.map_or([0.0; 4], |l| l.bbox),
            recording: String::new(),
            frame: result.frame,
        };
        let mut img = uavsafe_data::preview::render(&sample);
        let (w, h) = (width as u32, height as u32);
        let colour = if result.present {
            Rgb([255, 0, 0])
        } else {
            Rgb([255, 255, 0])
        };
        rect(&mut img, result.bbox, 0, w, h, colour);
        for m in &result.degraded {
            let panels: &[u32] = match m {
                Modality::Rgb => &[0],
                Modality::Dvs => &[1, 2],
                Modality::Radar | Modality::Altimeter => &[3],
                // No answer from the model: every panel.
                Modality::Model => &[0, 1, 2, 3],
            };
            for &p in panels {
                for y in 0..3.min(h) {
                    for x in 0..w {
                        img.put_pixel(p * w + x, y, Rgb([255, 0, 0]));
                    }
                }
            }
        }
        let rgba = image::DynamicImage::ImageRgb8(img).to_rgba8();
        let frame =
            image::Frame::from_parts(rgba, 0, 0, Delay::from_numer_denom_ms(self.frame_ms, 1));
        enc.encode_frame(frame).map_err(|e| LiveError::Gif {
            path: self.path.clone(),
            message: e.to_string(),
        })?;
        self.written += 1;
        Ok(())
    }

    /// Completes the file (the encoder writes the trailer when dropped) and publishes it.
    pub fn finish(mut self) -> Result<PathBuf, LiveError> {
        drop(self.enc.take());
        self.partial.commit()?;
        Ok(self.path)
    }
}
