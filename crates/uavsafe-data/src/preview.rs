//! `preview`: a sample as four panels side by side — RGB with the label box, DVS positive, DVS
//! negative, and the radar columns over the (dimmed) image — as a PNG, or a frame range as an
//! animated GIF.

use std::path::Path;

use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, Rgb, RgbImage, RgbaImage};

use crate::error::DataError;
use crate::frame_dataset::{FrameDataset, Sample};

/// Renders `s` as a 4W × H image (see the module docs).
pub fn render(s: &Sample) -> RgbImage {
    let (h, w) = (s.height, s.width);
    let n = h * w;
    let t = &s.tensor;
    let byte = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    let mut img = RgbImage::new(4 * w as u32, h as u32);
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let rgb = [byte(t[i]), byte(t[n + i]), byte(t[2 * n + i])];
            img.put_pixel(x as u32, y as u32, Rgb(rgb));
            for (panel, ch) in [(1u32, 3usize), (2, 4)] {
                let v = t[ch * n + i];
                // Any event is visible; later events (larger mean time) are brighter.
                let g = if v > 0.0 {
                    60 + (195.0 * v.clamp(0.0, 1.0)) as u8
                } else {
                    0
                };
                img.put_pixel(panel * w as u32 + x as u32, y as u32, Rgb([g, g, g]));
            }
            let r = t[5 * n + i];
            let px = if r > 0.0 {
                // Near = red, far = blue.
                Rgb([byte(1.0 - r), 40, byte(r)])
            } else {
                Rgb(rgb.map(|c| c / 3))
            };
            img.put_pixel(3 * w as u32 + x as u32, y as u32, px);
        }
    }
    if s.present {
        let b = s.bbox;
        let (x1, y1) = ((b[0] * w as f32) as i64, (b[1] * h as f32) as i64);
        let (x2, y2) = ((b[2] * w as f32) as i64, (b[3] * h as f32) as i64);
        let mut put = |x: i64, y: i64| {
            if x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h {
                img.put_pixel(x as u32, y as u32, Rgb([0, 255, 0]));
            }
        };
        for x in x1..=x2 {
            put(x, y1);
            put(x, y2);
        }
        for y in y1..=y2 {
            put(x1, y);
            put(x2, y);
        }
    }
    img
}

/// Writes the PNG preview of `s` to `path` (atomically, [`uavsafe_fs::write_atomic_with`]).
pub fn preview_png(s: &Sample, path: &Path) -> Result<(), DataError> {
    let img = render(s);
    uavsafe_fs::write_atomic_with(path, |tmp| {
        img.save_with_format(tmp, image::ImageFormat::Png)
            .map_err(|source| DataError::Image {
                path: path.to_path_buf(),
                source,
            })
    })
}

/// Writes an animated GIF of samples `range` of `ds` to `path`, `frame_ms` per frame, looping.
pub fn preview_gif(
    ds: &FrameDataset,
    range: std::ops::Range<usize>,
    frame_ms: u32,
    path: &Path,
) -> Result<(), DataError> {
    if range.is_empty() || range.end > ds.len() {
        return Err(DataError::invalid(
            path.display().to_string(),
            format!(
                "frame range {range:?}: expected a non-empty range within 0..{}",
                ds.len()
            ),
        ));
    }
    let mut file = uavsafe_fs::AtomicFile::create(path)?;
    {
        let mut enc = GifEncoder::new_with_speed(&mut file, 10);
        let img_err = |source| DataError::Image {
            path: path.to_path_buf(),
            source,
        };
        enc.set_repeat(Repeat::Infinite).map_err(img_err)?;
        for i in range {
            let rgba: RgbaImage = image::DynamicImage::ImageRgb8(render(&ds.get(i)?)).to_rgba8();
            let frame =
                image::Frame::from_parts(rgba, 0, 0, Delay::from_numer_denom_ms(frame_ms, 1));
            enc.encode_frame(frame).map_err(img_err)?;
        }
        // Dropping the encoder writes the GIF trailer, before the file is published.
    }
    Ok(file.commit()?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn panels_show_box_events_and_columns() {
        let (h, w) = (10, 8);
        let n = h * w;
        let mut tensor = vec![0.0f32; 6 * n];
        tensor[..3 * n].fill(0.6);
        tensor[3 * n + 2 * w + 3] = 0.5; // a positive event at (3, 2)
        tensor[5 * n + 4 * w + 1] = 0.25; // a near radar pixel at (1, 4)
        let s = Sample {
            tensor,
            height: h,
            width: w,
            present: true,
            bbox: [0.25, 0.2, 0.75, 0.8],
            recording: "r".into(),
            frame: 0,
        };
        let img = render(&s);
        assert_eq!(img.dimensions(), (32, 10));
        assert_eq!(
            img.get_pixel(2, 2),
            &Rgb([0, 255, 0]),
            "box corner at (0.25 w, 0.2 h)"
        );
        assert_eq!(img.get_pixel(1, 1), &Rgb([153, 153, 153]));
        assert!(img.get_pixel(8 + 3, 2)[0] > 100 && img.get_pixel(8 + 4, 2)[0] == 0);
        assert_eq!(img.get_pixel(16 + 3, 2)[0], 0, "no negative event");
        assert_eq!(img.get_pixel(24 + 1, 4), &Rgb([191, 40, 64]));
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("p.png");
        preview_png(&s, &p).unwrap();
        assert_eq!(image::open(&p).unwrap().to_rgb8(), img);
    }
}
