//! The TF-Mini altimeter: a downward laser range finder read at about 20 Hz. It measures the slant
//! distance along the body's down axis to the first surface (floor or furniture top), with 1 cm
//! resolution and Gaussian noise. Dropouts (weak return) happen now and then in short bursts; during
//! a dropout the logger writes **no row** (the TF-Mini flags such readings as invalid, and the
//! preprocessing interpolates the height between valid rows).

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::drone::DronePose;
use crate::world::World;

/// Parameters of the altimeter model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AltimeterConfig {
    /// Nominal reading rate, Hz.
    pub rate_hz: f64,
    /// Jitter of the reading period, ± microseconds (uniform).
    pub jitter_us: i64,
    /// Noise standard deviation, metres.
    pub noise_m: f64,
    /// Probability that a reading starts a dropout burst.
    pub dropout_prob: f64,
    /// Longest dropout burst, readings.
    pub dropout_max: u32,
}

impl Default for AltimeterConfig {
    fn default() -> Self {
        AltimeterConfig {
            rate_hz: 20.0,
            jitter_us: 2_000,
            noise_m: 0.01,
            dropout_prob: 0.01,
            dropout_max: 6,
        }
    }
}

/// The altimeter's state (next reading time, dropout burst).
#[derive(Debug, Clone)]
pub struct Altimeter {
    cfg: AltimeterConfig,
    rng: ChaCha8Rng,
    next_us: i64,
    dropout_left: u32,
}

impl Altimeter {
    /// An altimeter whose first reading is at t = 0.
    pub fn new(cfg: AltimeterConfig, rng: ChaCha8Rng) -> Self {
        Altimeter {
            cfg,
            rng,
            next_us: 0,
            dropout_left: 0,
        }
    }

    /// Time of the next reading, microseconds.
    pub fn next_time_us(&self) -> i64 {
        self.next_us
    }

    /// Takes the reading due at [`next_time_us`](Self::next_time_us) with the drone at `pose`:
    /// `Some(distance_m)` or `None` during a dropout (no row written), and schedules the next one.
    pub fn read(&mut self, world: &World, pose: &DronePose) -> Option<f32> {
        let period = (1e6 / self.cfg.rate_hz) as i64;
        let j = self.cfg.jitter_us.max(0);
        self.next_us += period
            + if j > 0 {
                self.rng.random_range(-j..=j)
            } else {
                0
            };
        if self.dropout_left > 0 {
            self.dropout_left -= 1;
            return None;
        }
        if self.rng.random_bool(self.cfg.dropout_prob.clamp(0.0, 1.0)) {
            self.dropout_left = self.rng.random_range(0..self.cfg.dropout_max.max(1));
            return None;
        }
        let d = true_range(world, pose)?;
        let n: f64 = StandardNormal.sample(&mut self.rng);
        let v = ((d + self.cfg.noise_m * n) * 100.0).round() / 100.0;
        Some(v.max(0.0) as f32)
    }
}

/// The noiseless slant range from the body origin along the body's down axis to the first surface;
/// `None` if the drone is tilted more than 60°.
pub fn true_range(world: &World, pose: &DronePose) -> Option<f64> {
    let down = pose.rot.mul_vec([0.0, 0.0, -1.0]);
    if down[2] > -0.5 {
        return None;
    }
    let inv = [1.0 / down[0], 1.0 / down[1], 1.0 / down[2]];
    let mut t = (pose.pos[2] - world.room.min[2]) / -down[2];
    for b in &world.boxes {
        if let Some((tb, _)) = b.aabb.hit(pose.pos, inv, 0.0, t) {
            t = tb;
        }
    }
    Some(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drone::DroneTrajectory;
    use rand::SeedableRng;

    #[test]
    fn reads_the_height_at_twenty_hertz_with_centimetre_noise_and_some_gaps() {
        let world = World::hall(-5.0, -5.0, 5.0, 5.0, 4.0, 1);
        let pose = DroneTrajectory::steady([0.0, 0.0, 1.7], 0.0, 0.0).pose(0.0);
        let mut a = Altimeter::new(AltimeterConfig::default(), ChaCha8Rng::seed_from_u64(3));
        let mut vals = Vec::new();
        let mut n = 0;
        while a.next_time_us() < 100_000_000 {
            n += 1;
            if let Some(v) = a.read(&world, &pose) {
                vals.push(v as f64);
            }
        }
        assert!((1990..=2010).contains(&n), "{n} readings in 100 s");
        let m = vals.iter().sum::<f64>() / vals.len() as f64;
        let sd = (vals.iter().map(|v| (v - m).powi(2)).sum::<f64>() / vals.len() as f64).sqrt();
        assert!(
            (m - 1.7).abs() < 0.002 && sd > 0.005 && sd < 0.02,
            "mean {m} sd {sd}"
        );
        let dropped = n - vals.len();
        assert!(dropped > 10 && dropped < 150, "{dropped} dropouts");
    }

    #[test]
    fn a_bench_below_shortens_the_range() {
        let mut world = World::hall(-5.0, -5.0, 5.0, 5.0, 4.0, 1);
        world.add_box([-1.0, -1.0, 0.85], [1.0, 1.0, 0.9], 0);
        let pose = DroneTrajectory::steady([0.0, 0.0, 1.7], 0.0, 0.0).pose(0.0);
        assert!((true_range(&world, &pose).unwrap() - 0.8).abs() < 1e-9);
    }
}
