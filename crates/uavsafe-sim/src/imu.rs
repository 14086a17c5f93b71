//! The DAVIS346 IMU: accelerometer (specific force incl. gravity, in g) and gyroscope (deg/s) in
//! camera axes (x right, y down, z forward), sampled from the drone's motion with white noise and a
//! constant per-recording bias.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use uavsafe_sensors::Imu;
use uavsafe_sensors::camera::Mount;

use crate::drone::DronePose;

/// Standard gravity, m/s².
pub const G: f64 = 9.80665;

/// Parameters of the IMU model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ImuConfig {
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Accelerometer white noise, g RMS.
    pub accel_noise_g: f64,
    /// Gyroscope white noise, deg/s RMS.
    pub gyro_noise_dps: f64,
    /// Largest accelerometer bias, g (drawn uniformly per recording).
    pub accel_bias_g: f64,
    /// Largest gyroscope bias, deg/s.
    pub gyro_bias_dps: f64,
    /// Reported temperature, °C.
    pub temperature_c: f32,
}

impl Default for ImuConfig {
    fn default() -> Self {
        ImuConfig {
            rate_hz: 200.0,
            accel_noise_g: 0.004,
            gyro_noise_dps: 0.05,
            accel_bias_g: 0.01,
            gyro_bias_dps: 0.3,
            temperature_c: 35.0,
        }
    }
}

/// An IMU with its drawn biases.
#[derive(Debug, Clone)]
pub struct ImuModel {
    cfg: ImuConfig,
    mount: Mount,
    rng: ChaCha8Rng,
    bias_a: [f64; 3],
    bias_g: [f64; 3],
}

impl ImuModel {
    /// An IMU fixed to the camera mounted as `mount`.
    pub fn new(cfg: ImuConfig, mount: Mount, mut rng: ChaCha8Rng) -> Self {
        let mut draw = |m: f64| -> [f64; 3] {
            std::array::from_fn(|_| {
                if m > 0.0 {
                    rng.random_range(-m..m)
                } else {
                    0.0
                }
            })
        };
        let bias_a = draw(cfg.accel_bias_g);
        let bias_g = draw(cfg.gyro_bias_dps);
        ImuModel {
            cfg,
            mount,
            rng,
            bias_a,
            bias_g,
        }
    }

    /// Sample period in microseconds.
    pub fn period_us(&self) -> i64 {
        (1e6 / self.cfg.rate_hz).round() as i64
    }

    /// One sample at `t_us` with the drone at `pose`.
    pub fn sample(&mut self, t_us: i64, pose: &DronePose) -> Imu {
        let f_world = [pose.acc[0], pose.acc[1], pose.acc[2] + G];
        let f_cam = self
            .mount
            .body_to_camera(pose.rot.transpose().mul_vec(f_world));
        let w_cam = self.mount.body_to_camera(pose.omega_body);
        let mut accel_g = [0.0f32; 3];
        let mut gyro_dps = [0.0f32; 3];
        for k in 0..3 {
            let na: f64 = StandardNormal.sample(&mut self.rng);
            let ng: f64 = StandardNormal.sample(&mut self.rng);
            accel_g[k] = (f_cam[k] / G + self.bias_a[k] + self.cfg.accel_noise_g * na) as f32;
            gyro_dps[k] =
                (w_cam[k].to_degrees() + self.bias_g[k] + self.cfg.gyro_noise_dps * ng) as f32;
        }
        Imu {
            t_us,
            temperature_c: self.cfg.temperature_c,
            accel_g,
            gyro_dps,
            mag_ut: [0.0; 3],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drone::DroneTrajectory;
    use rand::SeedableRng;

    #[test]
    fn at_rest_it_feels_one_g_up_which_is_minus_y_in_a_pitched_down_camera() {
        let cfg = ImuConfig {
            accel_noise_g: 0.0,
            gyro_noise_dps: 0.0,
            accel_bias_g: 0.0,
            gyro_bias_dps: 0.0,
            ..ImuConfig::default()
        };
        let mount = Mount::default();
        let mut imu = ImuModel::new(cfg, mount, ChaCha8Rng::seed_from_u64(1));
        let pose = DroneTrajectory::steady([0.0, 0.0, 1.5], 0.3, 0.0).pose(0.0);
        let s = imu.sample(0, &pose);
        let p = mount.camera_pitch_deg.to_radians();
        // Up = −y (image up) tilted towards −z (backwards) by the pitch.
        assert!(
            (s.accel_g[1] as f64 + p.cos()).abs() < 1e-6,
            "{:?}",
            s.accel_g
        );
        assert!((s.accel_g[2] as f64 + p.sin()).abs() < 1e-6);
        assert!(s.gyro_dps.iter().all(|g| g.abs() < 1e-6));
    }
}
