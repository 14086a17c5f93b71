//! Test-time sensor ablations: which modalities of the input tensor T are zeroed (DESIGN.md §6, §8).

use serde::{Deserialize, Serialize};

/// A combination of working sensors at test time. A failed sensor's channels are zeroed, which is
/// what the model saw for a dropped modality in training (BlackIn / SAUL).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorSet {
    /// RGB + DVS + radar.
    All,
    /// RGB blacked out (channels 0–2 zero): DVS + radar.
    RgbFault,
    /// DVS missing: RGB + radar.
    NoDvs,
    /// Radar missing: RGB + DVS.
    NoRadar,
    /// RGB fault and no radar: DVS alone.
    RgbFaultNoRadar,
    /// RGB fault and no DVS: radar alone.
    RgbFaultNoDvs,
    /// No DVS and no radar: RGB alone.
    NoDvsNoRadar,
}

impl SensorSet {
    /// Every combination with at least one working sensor, `All` first.
    pub const EVERY: [SensorSet; 7] = [
        SensorSet::All,
        SensorSet::RgbFault,
        SensorSet::NoDvs,
        SensorSet::NoRadar,
        SensorSet::RgbFaultNoRadar,
        SensorSet::RgbFaultNoDvs,
        SensorSet::NoDvsNoRadar,
    ];

    /// The key used in results.json (`all`, `rgb_fault`, ...).
    pub fn key(self) -> &'static str {
        match self {
            SensorSet::All => "all",
            SensorSet::RgbFault => "rgb_fault",
            SensorSet::NoDvs => "no_dvs",
            SensorSet::NoRadar => "no_radar",
            SensorSet::RgbFaultNoRadar => "rgb_fault_no_radar",
            SensorSet::RgbFaultNoDvs => "rgb_fault_no_dvs",
            SensorSet::NoDvsNoRadar => "no_dvs_no_radar",
        }
    }

    /// The name a report shows (`All sensors`, `RGB fault`, ...).
    pub fn display_name(self) -> &'static str {
        match self {
            SensorSet::All => "All sensors",
            SensorSet::RgbFault => "RGB fault",
            SensorSet::NoDvs => "No DVS",
            SensorSet::NoRadar => "No radar",
            SensorSet::RgbFaultNoRadar => "RGB fault + no radar",
            SensorSet::RgbFaultNoDvs => "RGB fault + no DVS",
            SensorSet::NoDvsNoRadar => "No DVS + no radar",
        }
    }

    /// Parses a key written by [`SensorSet::key`].
    pub fn from_key(key: &str) -> Option<SensorSet> {
        SensorSet::EVERY.into_iter().find(|s| s.key() == key)
    }

    /// Whether (rgb, dvs, radar) work.
    pub fn working(self) -> [bool; 3] {
        match self {
            SensorSet::All => [true, true, true],
            SensorSet::RgbFault => [false, true, true],
            SensorSet::NoDvs => [true, false, true],
            SensorSet::NoRadar => [true, true, false],
            SensorSet::RgbFaultNoRadar => [false, true, false],
            SensorSet::RgbFaultNoDvs => [false, false, true],
            SensorSet::NoDvsNoRadar => [true, false, false],
        }
    }

    /// Zeroes the failed modalities of a CHW tensor with 6 channels of `plane` values each.
    pub fn apply(self, tensor: &mut [f32], plane: usize) {
        for (works, channels) in self
            .working()
            .into_iter()
            .zip(uavsafe_data::tensor::MODALITY_CHANNELS)
        {
            if !works {
                tensor[channels.start * plane..channels.end * plane].fill(0.0);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_round_trip_and_are_unique() {
        let mut keys: Vec<_> = SensorSet::EVERY.iter().map(|s| s.key()).collect();
        for s in SensorSet::EVERY {
            assert_eq!(SensorSet::from_key(s.key()), Some(s));
        }
        keys.sort();
        keys.dedup();
        assert_eq!(keys.len(), SensorSet::EVERY.len());
    }

    #[test]
    fn rgb_fault_zeroes_exactly_the_colour_channels() {
        let plane = 4;
        let mut t = vec![1.0f32; 6 * plane];
        SensorSet::RgbFault.apply(&mut t, plane);
        assert!(t[..3 * plane].iter().all(|&v| v == 0.0));
        assert!(t[3 * plane..].iter().all(|&v| v == 1.0));
        let mut t = vec![1.0f32; 6 * plane];
        SensorSet::RgbFaultNoDvs.apply(&mut t, plane);
        assert!(t[..5 * plane].iter().all(|&v| v == 0.0));
        assert!(t[5 * plane..].iter().all(|&v| v == 1.0));
    }
}
