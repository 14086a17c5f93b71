//! Real-time factors of each sensor model on one acquisition, for `uavsafe bench` and the criterion
//! bench: simulated seconds per compute second of the renderer, APS, DVS and radar.

use serde::Serialize;

use crate::acquisition::{self, AcquisitionStats, Setup, SimConfig};
use crate::error::SimError;
use crate::sink::MemorySink;
use crate::table;

/// Real-time factors (simulated seconds / compute seconds; > 1 is faster than real time).
#[derive(Debug, Clone, Serialize)]
pub struct SensorRates {
    /// Acquisition simulated.
    pub acquisition: String,
    /// Its statistics.
    pub stats: AcquisitionStats,
    /// Renderer (all render steps, incl. lens effects).
    pub render_rtf: f64,
    /// APS model.
    pub aps_rtf: f64,
    /// DVS model.
    pub dvs_rtf: f64,
    /// Radar synthesis + detection chain.
    pub radar_rtf: f64,
    /// Whole acquisition, wall clock.
    pub total_rtf: f64,
    /// Mean renders per simulated second.
    pub renders_per_s: f64,
}

/// Simulates `duration_s` seconds of the table acquisition `name` (e.g. `f-aisles-1`) in memory and
/// reports the real-time factor of each sensor model.
pub fn sensor_rates(name: &str, duration_s: f64, seed: u64) -> Result<SensorRates, SimError> {
    let all = table::acquisitions(seed);
    let spec = all
        .iter()
        .find(|a| a.name == name)
        .ok_or_else(|| SimError::UnknownAcquisition {
            name: name.to_string(),
            known: all
                .iter()
                .map(|a| a.name.as_str())
                .collect::<Vec<_>>()
                .join(", "),
        })?;
    let setup = Setup::for_spec(spec, duration_s);
    let mut sink = MemorySink::default();
    let t0 = std::time::Instant::now();
    let stats = acquisition::run(
        &spec.name,
        &setup,
        &SimConfig::default(),
        &[],
        duration_s,
        spec.seed,
        &mut sink,
        &mut |_| {},
    )?;
    let wall = t0.elapsed().as_secs_f64();
    let rtf = |s: f64| {
        if s > 0.0 {
            duration_s / s
        } else {
            f64::INFINITY
        }
    };
    Ok(SensorRates {
        acquisition: spec.name.clone(),
        render_rtf: rtf(stats.render_s),
        aps_rtf: rtf(stats.aps_s),
        dvs_rtf: rtf(stats.dvs_s),
        radar_rtf: rtf(stats.radar_s),
        total_rtf: rtf(wall),
        renders_per_s: stats.renders as f64 / duration_s,
        stats,
    })
}
