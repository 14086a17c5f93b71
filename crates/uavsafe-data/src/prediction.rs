//! The detector's answer for one frame, the counterpart of a [`crate::Label`]: one type from the
//! network's output through evaluation to live detection.

use serde::{Deserialize, Serialize};

/// A box (x1, y1, x2, y2): top-left and bottom-right, normalised by image width and height.
pub type BBox = [f32; 4];

/// The model's output for one frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Prediction {
    /// Presence score in [0, 1] (the "present" softmax output).
    pub score: f32,
    /// Predicted box; an unordered box (x2 < x1 or y2 < y1) is taken as empty.
    pub bbox: BBox,
}
