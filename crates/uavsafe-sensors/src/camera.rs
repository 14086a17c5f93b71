//! Pinhole camera model (DESIGN.md §3) and the drone-mounted sensor geometry shared by the simulator
//! and the preprocessing.
//!
//! Frames: the drone **body** frame has x right, y forward, z up, origin at the camera's optical
//! centre; the altimeter measures the height of that origin above the floor. The **camera** optical
//! frame has x right, y down, z forward and is pitched down by [`Mount::camera_pitch_deg`]. The
//! **radar** frame is the body frame translated by [`Mount::radar_offset_m`] (x right, y boresight,
//! z up, level: the radar does not pitch with the camera).

use serde::{Deserialize, Serialize};

/// Pinhole intrinsics in pixels, origin top-left.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x, pixels.
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
}

impl Default for Intrinsics {
    /// The DAVIS346 defaults of DESIGN.md §3: 346×260, fx = fy = 250, (cx, cy) = (173, 130).
    fn default() -> Self {
        Intrinsics {
            width: 346,
            height: 260,
            fx: 250.0,
            fy: 250.0,
            cx: 173.0,
            cy: 130.0,
        }
    }
}

impl Intrinsics {
    /// Projects a point in camera coordinates (x right, y down, z forward, metres) to pixel
    /// coordinates `(u, v)`. `None` when the point is not in front of the camera.
    pub fn project(&self, p_cam: [f64; 3]) -> Option<[f64; 2]> {
        if p_cam[2] <= 1e-9 {
            return None;
        }
        Some([
            self.cx + self.fx * p_cam[0] / p_cam[2],
            self.cy + self.fy * p_cam[1] / p_cam[2],
        ])
    }

    /// The ray (camera coordinates, z = 1) through pixel `(u, v)`.
    pub fn unproject(&self, uv: [f64; 2]) -> [f64; 3] {
        [
            (uv[0] - self.cx) / self.fx,
            (uv[1] - self.cy) / self.fy,
            1.0,
        ]
    }

    /// `true` when `(u, v)` lies inside the image.
    pub fn contains(&self, uv: [f64; 2]) -> bool {
        uv[0] >= 0.0 && uv[1] >= 0.0 && uv[0] < self.width as f64 && uv[1] < self.height as f64
    }
}

/// How the camera and the radar sit on the drone.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Mount {
    /// Downward pitch of the camera's optical axis from the horizontal, degrees.
    pub camera_pitch_deg: f64,
    /// Radar origin in the body frame (x right, y forward, z up), metres.
    pub radar_offset_m: [f64; 3],
}

impl Default for Mount {
    fn default() -> Self {
        Mount {
            camera_pitch_deg: 12.0,
            radar_offset_m: [0.0, 0.0, 0.0],
        }
    }
}

impl Mount {
    /// Transforms a point from the body frame (x right, y forward, z up) to the camera frame
    /// (x right, y down, z forward).
    pub fn body_to_camera(&self, p: [f64; 3]) -> [f64; 3] {
        let a = self.camera_pitch_deg.to_radians();
        let (s, c) = a.sin_cos();
        let forward = [0.0, c, -s];
        let down = [0.0, -s, -c];
        [p[0], dot(p, down), dot(p, forward)]
    }

    /// Transforms a point from the camera frame back to the body frame.
    pub fn camera_to_body(&self, q: [f64; 3]) -> [f64; 3] {
        let a = self.camera_pitch_deg.to_radians();
        let (s, c) = a.sin_cos();
        // Columns of the inverse are the camera axes in body coordinates.
        [q[0], -s * q[1] + c * q[2], -c * q[1] - s * q[2]]
    }

    /// Pixel of a body-frame point, if it is in front of the camera.
    pub fn project_body(&self, k: &Intrinsics, p_body: [f64; 3]) -> Option<[f64; 2]> {
        k.project(self.body_to_camera(p_body))
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn principal_ray_hits_principal_point() {
        let k = Intrinsics::default();
        let m = Mount {
            camera_pitch_deg: 0.0,
            ..Mount::default()
        };
        let uv = m.project_body(&k, [0.0, 5.0, 0.0]).unwrap();
        assert!((uv[0] - 173.0).abs() < 1e-9 && (uv[1] - 130.0).abs() < 1e-9);
    }

    #[test]
    fn pitched_camera_sees_floor_point_on_its_axis_at_centre() {
        // A camera 2 m up pitched down by atan(2/5) looks straight at the floor point 5 m ahead.
        let k = Intrinsics::default();
        let m = Mount {
            camera_pitch_deg: (2.0f64 / 5.0).atan().to_degrees(),
            ..Mount::default()
        };
        let uv = m.project_body(&k, [0.0, 5.0, -2.0]).unwrap();
        assert!(
            (uv[0] - 173.0).abs() < 1e-9 && (uv[1] - 130.0).abs() < 1e-9,
            "{uv:?}"
        );
        // Points below the axis appear lower in the image (y down).
        let uv2 = m.project_body(&k, [0.0, 4.0, -2.0]).unwrap();
        assert!(uv2[1] > 130.0);
    }

    #[test]
    fn camera_body_round_trip() {
        let m = Mount::default();
        let p = [0.3, 4.2, -1.1];
        let q = m.camera_to_body(m.body_to_camera(p));
        for i in 0..3 {
            assert!((p[i] - q[i]).abs() < 1e-12);
        }
    }
}
