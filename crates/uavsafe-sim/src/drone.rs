//! Drone flight: hover with light drift and attitude jitter, or slow straight forward flight, at an
//! altitude of about 1–2.5 m that varies slowly. Poses carry velocity, acceleration and body angular
//! rate for the radar (relative velocity) and the IMU.

use std::f64::consts::TAU;

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::geom::{Mat3, V3, add, scale};

/// How the drone moves during an acquisition: the data crate's type (one name for both).
pub use uavsafe_data::FlightMode;

/// `amp · sin(ω t + φ)`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sine {
    amp: f64,
    omega: f64,
    phase: f64,
}

impl Sine {
    fn random(rng: &mut ChaCha8Rng, amp: (f64, f64), freq_hz: (f64, f64)) -> Self {
        Sine {
            amp: rng.random_range(amp.0..amp.1),
            omega: TAU * rng.random_range(freq_hz.0..freq_hz.1),
            phase: rng.random_range(0.0..TAU),
        }
    }
    fn at(&self, t: f64, order: u32) -> f64 {
        let x = self.omega * t + self.phase;
        let w = self.omega.powi(order as i32);
        self.amp
            * w
            * match order % 4 {
                0 => x.sin(),
                1 => x.cos(),
                2 => -x.sin(),
                _ => -x.cos(),
            }
    }
}

fn sum(s: &[Sine], t: f64, order: u32) -> f64 {
    s.iter().map(|s| s.at(t, order)).sum()
}

/// The pose and motion of the drone body at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DronePose {
    /// Time, seconds.
    pub t_s: f64,
    /// Position of the body origin (the camera centre) in the world, metres; `pos[2]` = height.
    pub pos: V3,
    /// Velocity in the world, m/s.
    pub vel: V3,
    /// Acceleration in the world, m/s².
    pub acc: V3,
    /// Rotation body → world (columns: body x right, y forward, z up in world coordinates).
    pub rot: Mat3,
    /// Angular rate in body axes, rad/s.
    pub omega_body: V3,
}

impl DronePose {
    /// A world point in body coordinates.
    pub fn world_to_body(&self, p: V3) -> V3 {
        self.rot.transpose().mul_vec(crate::geom::sub(p, self.pos))
    }

    /// A body-frame point in world coordinates.
    pub fn body_to_world(&self, p: V3) -> V3 {
        add(self.pos, self.rot.mul_vec(p))
    }

    /// Yaw of the body's forward axis (0 = +y, positive turning left).
    pub fn yaw(&self) -> f64 {
        let fwd = self.rot.mul_vec([0.0, 1.0, 0.0]);
        (-fwd[0]).atan2(fwd[1])
    }
}

/// A deterministic drone trajectory: base point, constant forward velocity and sums of sines for
/// drift, altitude variation and attitude jitter (roll, pitch, yaw).
#[derive(Debug, Clone, PartialEq)]
pub struct DroneTrajectory {
    /// Hover or fly.
    pub mode: FlightMode,
    start: V3,
    yaw0: f64,
    speed: f64,
    drift: [Vec<Sine>; 3],
    attitude: [Vec<Sine>; 3],
}

impl DroneTrajectory {
    /// A drone at `pos` with yaw `yaw` (radians, 0 = looking +y) moving with constant forward
    /// `speed` (m/s), with no jitter at all.
    pub fn steady(pos: V3, yaw: f64, speed: f64) -> Self {
        DroneTrajectory {
            mode: if speed == 0.0 {
                FlightMode::Hover
            } else {
                FlightMode::Fly
            },
            start: pos,
            yaw0: yaw,
            speed,
            drift: [vec![], vec![], vec![]],
            attitude: [vec![], vec![], vec![]],
        }
    }

    /// A random trajectory of the given mode starting above the origin looking +y: altitude 1–2.5 m
    /// (± 0.1–0.25 m slow variation); hover drifts by 5–15 cm with roll/pitch jitter up to ~2° and
    /// yaw jitter up to ~4°; fly moves forward at 0.25–0.45 m/s with smaller drift.
    pub fn random(mode: FlightMode, rng: &mut ChaCha8Rng) -> Self {
        let h0 = rng.random_range(1.2..2.25);
        let drift_amp = match mode {
            FlightMode::Hover => (0.04, 0.1),
            FlightMode::Fly => (0.02, 0.06),
        };
        let deg = |a: f64| a.to_radians();
        let drift = [
            (0..2)
                .map(|_| Sine::random(rng, drift_amp, (0.05, 0.25)))
                .collect(),
            (0..2)
                .map(|_| Sine::random(rng, drift_amp, (0.05, 0.25)))
                .collect(),
            vec![
                Sine::random(rng, (0.1, 0.25), (0.04, 0.1)),
                Sine::random(rng, (0.01, 0.03), (0.3, 0.8)),
            ],
        ];
        let attitude = [
            (0..2)
                .map(|_| Sine::random(rng, (deg(0.3), deg(1.0)), (0.3, 1.5)))
                .collect(),
            (0..2)
                .map(|_| Sine::random(rng, (deg(0.3), deg(1.0)), (0.3, 1.5)))
                .collect(),
            vec![
                Sine::random(rng, (deg(1.0), deg(3.0)), (0.05, 0.2)),
                Sine::random(rng, (deg(0.2), deg(0.6)), (0.4, 1.0)),
            ],
        ];
        let speed = match mode {
            FlightMode::Hover => 0.0,
            FlightMode::Fly => rng.random_range(0.25..0.45),
        };
        DroneTrajectory {
            mode,
            start: [0.0, 0.0, h0],
            yaw0: 0.0,
            speed,
            drift,
            attitude,
        }
    }

    /// Height of the start point above the floor (the altitude the slow variation is around), m.
    pub fn base_altitude_m(&self) -> f64 {
        self.start[2]
    }

    /// Forward speed, m/s (0 when hovering).
    pub fn speed_mps(&self) -> f64 {
        self.speed
    }

    fn rotation(&self, t: f64) -> Mat3 {
        let pitch = sum(&self.attitude[0], t, 0);
        let roll = sum(&self.attitude[1], t, 0);
        let yaw = self.yaw0 + sum(&self.attitude[2], t, 0);
        Mat3::rot_z(yaw)
            .mul(&Mat3::rot_x(pitch))
            .mul(&Mat3::rot_y(roll))
    }

    /// The pose at time `t_s`.
    pub fn pose(&self, t_s: f64) -> DronePose {
        let fwd = [-self.yaw0.sin(), self.yaw0.cos(), 0.0];
        let mut pos = add(self.start, scale(fwd, self.speed * t_s));
        let mut vel = scale(fwd, self.speed);
        let mut acc = [0.0; 3];
        for a in 0..3 {
            pos[a] += sum(&self.drift[a], t_s, 0);
            vel[a] += sum(&self.drift[a], t_s, 1);
            acc[a] += sum(&self.drift[a], t_s, 2);
        }
        let rot = self.rotation(t_s);
        // [ω]× = Rᵀ dR/dt, by central differences.
        let h = 1e-4;
        let (r0, r1) = (self.rotation(t_s - h), self.rotation(t_s + h));
        let mut dr = [[0.0; 3]; 3];
        for (i, row) in dr.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = (r1.0[i][j] - r0.0[i][j]) / (2.0 * h);
            }
        }
        let w = rot.transpose().mul(&Mat3(dr)).0;
        DronePose {
            t_s,
            pos,
            vel,
            acc,
            rot,
            omega_body: [w[2][1], w[0][2], w[1][0]],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn velocity_and_rate_match_finite_differences_of_the_pose() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let tr = DroneTrajectory::random(FlightMode::Fly, &mut rng);
        let t = 3.7;
        let h = 1e-3;
        let (a, p, b) = (tr.pose(t - h), tr.pose(t), tr.pose(t + h));
        for i in 0..3 {
            let v = (b.pos[i] - a.pos[i]) / (2.0 * h);
            assert!((v - p.vel[i]).abs() < 1e-5);
            let acc = (b.vel[i] - a.vel[i]) / (2.0 * h);
            assert!((acc - p.acc[i]).abs() < 1e-5);
        }
        // A body vector rotates by ω × v: check with the forward axis.
        let f0 = a.rot.mul_vec([0.0, 1.0, 0.0]);
        let f1 = b.rot.mul_vec([0.0, 1.0, 0.0]);
        let w_world = p.rot.mul_vec(p.omega_body);
        let pred = crate::geom::cross(w_world, p.rot.mul_vec([0.0, 1.0, 0.0]));
        for i in 0..3 {
            assert!(((f1[i] - f0[i]) / (2.0 * h) - pred[i]).abs() < 1e-5);
        }
        assert!(p.vel[1] > 0.2, "fly mode moves forward: {:?}", p.vel);
    }

    #[test]
    fn hover_stays_near_its_start_between_one_and_two_and_a_half_metres() {
        for seed in 0..20 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let tr = DroneTrajectory::random(FlightMode::Hover, &mut rng);
            for k in 0..200 {
                let p = tr.pose(k as f64 * 0.1);
                assert!((0.9..=2.6).contains(&p.pos[2]), "height {}", p.pos[2]);
                assert!(p.pos[0].hypot(p.pos[1]) < 0.35);
                assert!(p.yaw().abs() < 5f64.to_radians());
            }
        }
    }
}
