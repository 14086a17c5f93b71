//! What training reads: one labelled input tensor per frame, behind the [`SampleSource`] trait
//! (the data crate's dataset is adapted to it), plus an in-memory source.

use std::convert::Infallible;

use crate::error::{NnError, Result};
use crate::model::INPUT_CHANNELS;

/// One labelled frame.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainSample {
    /// T, `6 × height × width`, CHW, each value in [0, 1].
    pub tensor: Vec<f32>,
    /// Rows.
    pub height: usize,
    /// Columns.
    pub width: usize,
    /// Whether a person is present.
    pub present: bool,
    /// (x1, y1, x2, y2), each divided by the image width/height, in [0, 1]; ignored when absent.
    pub bbox: [f32; 4],
}

impl TrainSample {
    /// Checks the sample against the model's input size (`index` names it in the error).
    pub fn check(&self, index: usize, height: usize, width: usize) -> Result<()> {
        let err = |message: String| Err(NnError::Sample { index, message });
        if self.height != height || self.width != width {
            return err(format!(
                "size {}×{}, expected {height}×{width} (the model's input size)",
                self.height, self.width
            ));
        }
        if self.tensor.len() != INPUT_CHANNELS * height * width {
            return err(format!(
                "tensor has {} values, expected 6×{height}×{width} = {}",
                self.tensor.len(),
                INPUT_CHANNELS * height * width
            ));
        }
        if let Some(pos) = self.tensor.iter().position(|v| !(0.0..=1.0).contains(v)) {
            return err(format!(
                "tensor value {} at index {pos} is not in [0, 1]",
                self.tensor[pos]
            ));
        }
        if self.present {
            let [x1, y1, x2, y2] = self.bbox;
            if !self.bbox.iter().all(|v| (0.0..=1.0).contains(v)) || x1 > x2 || y1 > y2 {
                return err(format!(
                    "bbox {:?} is not (x1, y1, x2, y2) with 0 <= x1 <= x2 <= 1, 0 <= y1 <= y2 <= 1",
                    self.bbox
                ));
            }
        }
        Ok(())
    }
}

/// A random-access collection of samples.
pub trait SampleSource {
    /// The source's error.
    type Error: std::error::Error + Send + Sync + 'static;
    /// Number of samples.
    fn len(&self) -> usize;
    /// Whether there is none.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Sample `i` (`i < len()`).
    fn get(&self, i: usize) -> Result<TrainSample, Self::Error>;
    /// The label of sample `i`: (present, bbox). Sources that can read labels without building
    /// the tensor should override this; training reads every label once per run to find the
    /// present frames of phase 1.
    fn label(&self, i: usize) -> Result<(bool, [f32; 4]), Self::Error> {
        self.get(i).map(|s| (s.present, s.bbox))
    }
}

impl<S: SampleSource + ?Sized> SampleSource for &S {
    type Error = S::Error;
    fn len(&self) -> usize {
        (**self).len()
    }
    fn get(&self, i: usize) -> Result<TrainSample, Self::Error> {
        (**self).get(i)
    }
    fn label(&self, i: usize) -> Result<(bool, [f32; 4]), Self::Error> {
        (**self).label(i)
    }
}

/// Samples held in memory.
#[derive(Debug, Clone, Default)]
pub struct VecSource(pub Vec<TrainSample>);

impl SampleSource for VecSource {
    type Error = Infallible;
    fn len(&self) -> usize {
        self.0.len()
    }
    fn get(&self, i: usize) -> Result<TrainSample, Infallible> {
        Ok(self.0[i].clone())
    }
}

/// Reads sample `i` from `source` and checks its size.
pub(crate) fn fetch<S: SampleSource>(
    source: &S,
    i: usize,
    height: usize,
    width: usize,
) -> Result<TrainSample> {
    if i >= source.len() {
        return Err(NnError::Sample {
            index: i,
            message: format!("source has only {} samples", source.len()),
        });
    }
    let s = source.get(i).map_err(|e| NnError::Source {
        index: i,
        source: Box::new(e),
    })?;
    s.check(i, height, width)?;
    Ok(s)
}
