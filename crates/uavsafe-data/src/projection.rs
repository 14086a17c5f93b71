//! Radar columns (DESIGN.md §6, paper eq. 9): a detection (r, θ) is anchored to the floor at the
//! drone altitude h, taken to the intermediate plane by eq. 9, to the image by the homography M,
//! and drawn as a vertical column up to the image of a point [`COLUMN_HEIGHT_M`] above the floor.
//!
//! Floor point: lateral X = r·sinθ and a ground depth D chosen by [`GroundDepth`]. A level radar
//! measures slant range to the reflector, which is not on the floor: a person reflects mostly at
//! the torso. With [`GroundDepth::Slant`] (the default) D = sqrt(max(r² − X² − (h_r − z)², 0)),
//! where h_r = h + radar z offset is the radar's height above the floor and z the prior height of
//! the reflector ([`DEFAULT_REFLECTOR_HEIGHT_M`], a person's RCS-weighted mean height);
//! [`GroundDepth::Literal`] is the paper's D = r·cosθ (a reflector at the radar's own height).
//! Only the depth depends on z: the column still stands on the floor point (D, X) below the
//! reflector, because the person stands on the floor. Eq. 9 gives
//! (x_i, y_i) = f/(−h)·(D, X); this module uses the homogeneous form q = h·(x_i, y_i, 1) =
//! (−f·D, −f·X, h), so that the top of the column is q' = (−f·D, −f·X, h − 1.5) through the same
//! M with no division by zero, and the third coordinate of M·q is positive exactly for points in
//! front of the camera (M's sign is fixed that way by [`crate::homography::fit`]).

use serde::{Deserialize, Serialize};
use uavsafe_sensors::Detection;

use crate::clutter::StaticClutter;
use crate::homography::{Homography, apply};

/// Prior height of a radar column above the floor (paper §IV-A), metres.
pub const COLUMN_HEIGHT_M: f64 = 1.5;

/// Default prior height above the floor of what the radar sees, metres: the RCS-weighted mean
/// height of the simulator's body scatterers (uavsafe-sim `person`: capsule centres weighted by
/// their 79 GHz RCS) is 0.588 × the subject's height, 1.02 m for the mean of its six subjects
/// (1.73 m), here rounded to 1.0 m. It is also the torso centre of an adult, where most of a
/// person's radar return comes from.
pub const DEFAULT_REFLECTOR_HEIGHT_M: f64 = 1.0;

/// How the ground depth D of a detection is estimated from its slant range r and azimuth θ.
/// In `calibration.toml` this is the table `[ground_depth]` with `model = "slant"` (and
/// `reflector_height_m`) or `model = "literal"`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case")]
pub enum GroundDepth {
    /// D = sqrt(max(r² − X² − (h_r − z)², 0)) for a reflector `reflector_height_m` = z above the
    /// floor (0: every reflector on the floor).
    Slant {
        /// Prior height of the reflector above the floor, metres.
        #[serde(default = "default_reflector_height")]
        reflector_height_m: f64,
    },
    /// The paper's literal D = r·cosθ (exact for a reflector at the radar's height).
    Literal,
}

fn default_reflector_height() -> f64 {
    DEFAULT_REFLECTOR_HEIGHT_M
}

impl Default for GroundDepth {
    /// Slant range with the person prior [`DEFAULT_REFLECTOR_HEIGHT_M`].
    fn default() -> Self {
        GroundDepth::Slant {
            reflector_height_m: DEFAULT_REFLECTOR_HEIGHT_M,
        }
    }
}

impl From<bool> for GroundDepth {
    /// The old `slant_correction` switch: `true` (then a floor-only prior, which dropped or
    /// misplaced people, DESIGN.md §6) → the default slant model, `false` → [`GroundDepth::Literal`].
    fn from(slant_correction: bool) -> Self {
        if slant_correction {
            GroundDepth::default()
        } else {
            GroundDepth::Literal
        }
    }
}

impl GroundDepth {
    /// Every reflector on the floor (the model before the reflector-height prior).
    pub const FLOOR: GroundDepth = GroundDepth::Slant {
        reflector_height_m: 0.0,
    };

    /// Ground depth D, metres, of a detection at slant range `range_m` and azimuth `azimuth_rad`
    /// seen by a radar `radar_height_m` above the floor.
    pub fn depth(&self, range_m: f64, azimuth_rad: f64, radar_height_m: f64) -> f64 {
        match *self {
            GroundDepth::Slant { reflector_height_m } => {
                slant_depth(range_m, azimuth_rad, radar_height_m, reflector_height_m)
            }
            GroundDepth::Literal => range_m * azimuth_rad.cos(),
        }
    }

    /// `Err` with what is wrong when the prior height is not a finite number ≥ 0.
    pub fn validate(&self) -> Result<(), String> {
        match *self {
            GroundDepth::Slant { reflector_height_m }
                if !(reflector_height_m >= 0.0 && reflector_height_m.is_finite()) =>
            {
                Err(format!(
                    "ground_depth.reflector_height_m = {reflector_height_m}: expected a finite height >= 0 m"
                ))
            }
            _ => Ok(()),
        }
    }
}

/// Ground depth of a reflector `reflector_height_m` above the floor at slant range `range_m` and
/// azimuth `azimuth_rad` (sin θ = X / r) from a radar `radar_height_m` above the floor:
/// sqrt(max(r² − X² − (h_r − z)², 0)).
pub fn slant_depth(
    range_m: f64,
    azimuth_rad: f64,
    radar_height_m: f64,
    reflector_height_m: f64,
) -> f64 {
    let x = range_m * azimuth_rad.sin();
    let dz = radar_height_m - reflector_height_m;
    (range_m * range_m - x * x - dz * dz).max(0.0).sqrt()
}

/// The projection parameters: homography, focal length of eq. 9, radar height offset, d_max.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadarProjector {
    /// M, intermediate plane → image (full resolution pixels), row-major.
    pub homography: Homography,
    /// f of eq. 9 (the camera's fx), pixels.
    pub focal_px: f64,
    /// Radar height above the camera (body z of the radar origin), metres.
    pub radar_dz_m: f64,
    /// d_max: column values are D / d_max.
    pub d_max_m: f64,
    /// How D follows from the slant range (default: slant range, person prior).
    pub ground_depth: GroundDepth,
    /// What the tensor builders remove from the stream before a frame is drawn (the projector
    /// itself draws what it is given; the filter needs the frames before, so it runs upstream).
    pub static_clutter: StaticClutter,
}

/// One projected detection, in full-resolution pixel coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Column {
    /// Image column of the floor point.
    pub u: f64,
    /// Image row of the floor point.
    pub v_floor: f64,
    /// Image row of the column top (`-inf` when the top is behind the camera: up to the image top).
    pub v_top: f64,
    /// Ground depth D, metres.
    pub depth_m: f64,
    /// Pixel value D / d_max, clamped to [0, 1].
    pub value: f32,
}

impl RadarProjector {
    /// Floor point (D, X) in metres of a detection at camera height `h_m` (D by
    /// [`RadarProjector::ground_depth`]).
    pub fn floor_point(&self, range_m: f64, azimuth_rad: f64, h_m: f64) -> (f64, f64) {
        let d = self
            .ground_depth
            .depth(range_m, azimuth_rad, h_m + self.radar_dz_m);
        (d, range_m * azimuth_rad.sin())
    }

    /// The homogeneous intermediate point h·(x_i, y_i, 1) of eq. 9 for floor point (D, X) and a
    /// point `above_m` above the floor.
    pub fn intermediate(&self, depth_m: f64, lateral_m: f64, h_m: f64, above_m: f64) -> [f64; 3] {
        [
            -self.focal_px * depth_m,
            -self.focal_px * lateral_m,
            h_m - above_m,
        ]
    }

    /// Projects a detection at camera height `h_m`; `None` when its floor point is behind the
    /// camera or a value is not finite.
    pub fn project(&self, d: &Detection, h_m: f64) -> Option<Column> {
        let (depth, lateral) = self.floor_point(d.range_m as f64, d.azimuth_rad as f64, h_m);
        let w = apply(
            &self.homography,
            self.intermediate(depth, lateral, h_m, 0.0),
        );
        if w[2].is_nan() || w[2] <= 1e-12 {
            return None;
        }
        let (u, v_floor) = (w[0] / w[2], w[1] / w[2]);
        let t = apply(
            &self.homography,
            self.intermediate(depth, lateral, h_m, COLUMN_HEIGHT_M),
        );
        let v_top = if t[2] > 1e-12 {
            t[1] / t[2]
        } else {
            f64::NEG_INFINITY
        };
        if !u.is_finite() || !v_floor.is_finite() || v_top.is_nan() {
            return None;
        }
        let value = (depth / self.d_max_m).clamp(0.0, 1.0) as f32;
        Some(Column {
            u,
            v_floor,
            v_top,
            depth_m: depth,
            value,
        })
    }

    /// Draws the columns of `detections` into `out` (`width` × `height`, row-major, the image
    /// downscaled by `downscale`): 1 px wide at column ⌊u / s⌋, rows from the top to the floor point;
    /// where columns overlap the nearer (smaller value) wins. Returns the number of columns drawn.
    /// `out` must be zero where nothing is drawn yet.
    pub fn draw(
        &self,
        detections: &[Detection],
        h_m: f64,
        width: usize,
        height: usize,
        downscale: usize,
        out: &mut [f32],
    ) -> usize {
        let s = downscale.max(1) as f64;
        let mut drawn = 0;
        for d in detections {
            let Some(c) = self.project(d, h_m) else {
                continue;
            };
            let col = (c.u / s).floor();
            if !(col >= 0.0 && col < width as f64) {
                continue;
            }
            let (a, b) = (c.v_top.min(c.v_floor), c.v_top.max(c.v_floor));
            let r0 = (a / s).floor().max(0.0);
            let r1 = (b / s).floor().min(height as f64 - 1.0);
            if r1 < r0 {
                continue;
            }
            drawn += 1;
            let col = col as usize;
            for r in r0 as usize..=r1 as usize {
                let px = &mut out[r * width + col];
                if *px == 0.0 || c.value < *px {
                    *px = c.value;
                }
            }
        }
        drawn
    }
}
