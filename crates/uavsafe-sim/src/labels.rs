//! Labels per RGB frame from the renderer's person mask: the box around the **visible** part of the
//! person (occlusion by furniture respected), normalised by the image size (DESIGN.md §3). A person
//! counts as present when at least [`MIN_VISIBLE_PIXELS`] of its pixels are visible.

/// Fewest visible person pixels for "present" (~0.06 % of the 346×260 image; e.g. a person 9 m
/// away seen whole is ~50 px tall, a hand poking out from behind a shelf is not a person).
pub const MIN_VISIBLE_PIXELS: usize = 50;

/// The visible extent of the person in one image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VisibleBox {
    /// At least `min_pixels` visible.
    pub present: bool,
    /// Number of visible person pixels.
    pub pixels: usize,
    /// `(x1, y1, x2, y2)` in [0, 1]: left/top edge of the first and right/bottom edge of the last
    /// person pixel; zeros when not present.
    pub bbox: [f32; 4],
}

/// The box around the non-zero pixels of `mask` (`width × height`, row-major).
pub fn visible_box(mask: &[u8], width: usize, height: usize, min_pixels: usize) -> VisibleBox {
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    let mut n = 0;
    for (y, row) in mask.chunks_exact(width).take(height).enumerate() {
        for (x, &m) in row.iter().enumerate() {
            if m != 0 {
                n += 1;
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        }
    }
    let present = n >= min_pixels.max(1);
    let bbox = if present {
        [
            x0 as f32 / width as f32,
            y0 as f32 / height as f32,
            (x1 + 1) as f32 / width as f32,
            (y1 + 1) as f32 / height as f32,
        ]
    } else {
        [0.0; 4]
    };
    VisibleBox {
        present,
        pixels: n,
        bbox,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_spans_the_mask_and_small_blobs_are_absent() {
        let (w, h) = (20, 10);
        let mut m = vec![0u8; w * h];
        for y in 2..8 {
            for x in 5..15 {
                m[y * w + x] = 1;
            }
        }
        let b = visible_box(&m, w, h, 50);
        assert!(b.present && b.pixels == 60);
        assert_eq!(b.bbox, [0.25, 0.2, 0.75, 0.8]);
        assert!(!visible_box(&m, w, h, 61).present);
        assert_eq!(visible_box(&vec![0; w * h], w, h, 50).bbox, [0.0; 4]);
    }
}

/// The label of one RGB frame (the row of `labels.csv`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameLabel {
    /// Frame timestamp, microseconds.
    pub t_us: i64,
    /// Frame number.
    pub frame: u32,
    /// Person present.
    pub present: bool,
    /// `(x1, y1, x2, y2)` in [0, 1].
    pub bbox: [f32; 4],
}
