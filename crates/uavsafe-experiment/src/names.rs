//! What the report calls the experiment's models, sensor sets and test conditions, and in which
//! order it shows them: the paper-specific part of the report, kept beside the enums it names
//! (uavsafe-eval renders whatever [`Vocabulary`] it is given).

use uavsafe_eval::Vocabulary;

use crate::plan::ModelKind;
use crate::sensor_set::SensorSet;

/// The display name of a model (`BlackIn`, `SAUL`, ...).
pub fn model_name(model: ModelKind) -> &'static str {
    match model {
        ModelKind::Blackin => "BlackIn",
        ModelKind::Saul => "SAUL",
        ModelKind::EarlyFusion => "Early fusion",
        ModelKind::RgbOnly => "RGB only",
        ModelKind::DvsOnly => "DVS only",
    }
}

/// The test conditions of the presets (key, display name), in report order after the sensor
/// sets.
pub const CONDITIONS: [(&str, &str); 4] = [
    ("rgb_frozen", "RGB frozen"),
    ("rgb_frozen_monitored", "RGB frozen, monitored"),
    ("low_light", "Low light"),
    ("lens_dirt", "Lens dirt"),
];

/// The report's vocabulary: the paper's models in [`ModelKind::ALL`] order, then the sensor sets
/// in [`SensorSet::EVERY`] order followed by the presets' conditions (another key is shown with
/// spaces for underscores, after these).
pub fn vocabulary() -> Vocabulary {
    Vocabulary {
        models: ModelKind::ALL
            .iter()
            .map(|&m| (m.key().to_owned(), model_name(m).to_owned()))
            .collect(),
        sensors: SensorSet::EVERY
            .iter()
            .map(|&s| (s.key().to_owned(), s.display_name().to_owned()))
            .chain(
                CONDITIONS
                    .iter()
                    .map(|&(k, n)| (k.to_owned(), n.to_owned())),
            )
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_presets_conditions_are_named() {
        let plan = crate::plan::ExperimentPlan::preset("paper").unwrap();
        let v = vocabulary();
        for c in &plan.conditions {
            assert!(
                v.sensors.iter().any(|(k, _)| *k == c.key),
                "{} has no display name",
                c.key
            );
        }
        assert_eq!(v.model("early_fusion"), "Early fusion");
        assert_eq!(v.sensors("rgb_fault_no_dvs"), "RGB fault + no DVS");
        assert_eq!(v.sensors("new_fault"), "new fault");
    }
}
