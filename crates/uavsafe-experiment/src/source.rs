//! The data crate's lazy [`FrameDataset`] as the training crate's [`SampleSource`], optionally with
//! a test-time sensor ablation applied.

use uavsafe_data::DataError;
use uavsafe_data::frame_dataset::FrameDataset;
use uavsafe_nn::{SampleSource, TrainSample};

use crate::sensor_set::SensorSet;

/// A [`FrameDataset`] seen through a sensor combination.
pub struct DatasetSource<'a> {
    dataset: &'a FrameDataset,
    sensors: SensorSet,
}

impl<'a> DatasetSource<'a> {
    /// All sensors working.
    pub fn new(dataset: &'a FrameDataset) -> Self {
        DatasetSource {
            dataset,
            sensors: SensorSet::All,
        }
    }

    /// With the failed modalities of `sensors` zeroed.
    pub fn with_sensors(dataset: &'a FrameDataset, sensors: SensorSet) -> Self {
        DatasetSource { dataset, sensors }
    }
}

impl SampleSource for DatasetSource<'_> {
    type Error = DataError;

    fn len(&self) -> usize {
        self.dataset.len()
    }

    fn get(&self, i: usize) -> Result<TrainSample, DataError> {
        let s = self.dataset.get(i)?;
        let mut tensor = s.tensor;
        self.sensors.apply(&mut tensor, s.height * s.width);
        Ok(TrainSample {
            tensor,
            height: s.height,
            width: s.width,
            present: s.present,
            bbox: s.bbox,
        })
    }
}
