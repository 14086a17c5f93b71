//! `calibration.toml` and the extrinsic radar→image calibration (paper §IV-A): correspondences
//! between radar detections (r, θ) at altitude h and image points give the homography M of eq. 9
//! by normalised DLT ([`crate::homography`]).
//!
//! Sources: a user CSV `range_m,azimuth_rad,height_m,u_px,v_px[,reflector_height_m]`, or a
//! calibration recording (the simulator writes one) with `reflector.csv`
//! `t_us,x_m,y_m,u_px,v_px[,z_m]`: the true floor position of a corner reflector in the body frame
//! (x right, y forward), the image position of that floor point and the reflector's height above
//! the floor (a reflector on a stand; 0 when the column is absent); each row is matched to the
//! detection of the radar frame nearest in time whose range is nearest the expected slant range
//! (within [`REFLECTOR_GATE_M`]).
//!
//! The fit uses each reflector's known height: its ground depth is
//! [`slant_depth`]`(r, θ, h_r, z)`, the formula the projector applies at run time with its prior
//! height, and its image point is that of the floor point below it, where the projector puts the
//! foot of a column. So M is unbiased whatever the run-time [`GroundDepth`] model (which is only
//! stored in the calibration); with a floor-only model a reflector on a stand would otherwise be
//! placed too far. The fit assumes a hovering drone: a row
//! whose two altimeter samples either side (those its height is interpolated from) differ by more
//! than [`HOVER_TOLERANCE_M`] is skipped (the drone is climbing or descending, so the height at the
//! radar frame's time is not known well enough).

use std::path::Path;

use serde::{Deserialize, Serialize};
use uavsafe_sensors::camera::{Intrinsics, Mount};

use crate::clutter::StaticClutter;
use crate::error::DataError;
use crate::homography::{self, Homography};
use crate::projection::{GroundDepth, RadarProjector, slant_depth};
use crate::recording::Recording;
use crate::tables::CsvRows;

/// File name of the calibration in a dataset folder.
pub const CALIBRATION_FILE: &str = "calibration.toml";
/// File name of the reflector ground truth in a calibration recording.
pub const REFLECTOR_FILE: &str = "reflector.csv";
/// Fewest correspondences accepted (paper: "more than eight").
pub const MIN_CORRESPONDENCES: usize = 8;
/// Largest |measured − expected range| for a reflector match, metres (3 range bins).
pub const REFLECTOR_GATE_M: f64 = 0.54;
/// Largest altitude spread around a reflector row for the drone to count as hovering, metres: ten
/// times the centimetre noise of a laser/ultrasonic altimeter, far below the 0.5 m steps between
/// calibration heights.
pub const HOVER_TOLERANCE_M: f64 = 0.10;

/// Contents of `calibration.toml`. Files written before [`GroundDepth`] carry
/// `slant_correction = true/false` instead of `[ground_depth]`; they load as
/// `GroundDepth::from(slant_correction)` (absent: true), i.e. the default slant model or the
/// paper's literal r·cosθ.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "CalibrationToml")]
pub struct Calibration {
    /// Camera intrinsics (fx is the f of eq. 9).
    pub intrinsics: Intrinsics,
    /// M: homogeneous intermediate point → image pixel, row-major.
    pub homography: Homography,
    /// Median reprojection error of the correspondences, pixels.
    pub reprojection_px_median: f64,
    /// Largest reprojection error, pixels.
    pub reprojection_px_max: f64,
    /// Radar height above the camera used for the slant range, metres.
    pub radar_dz_m: f64,
    /// Number of correspondences fitted.
    pub correspondences: usize,
    /// How the projector estimates ground depth at run time (see [`crate::projection`]).
    pub ground_depth: GroundDepth,
    /// What is removed as static clutter before drawing (see [`crate::clutter`]).
    pub static_clutter: StaticClutter,
}

/// First line of a written `calibration.toml`, before the CRC-32 (8 hex digits) of the rest: a
/// TOML comment, so that any reader parses the file, and the check that a cut file is caught (TOML
/// cut within its last number, or before an optional table, still parses).
const CHECKSUM_LINE: &str = "# crc32 ";

/// `calibration.toml` as written, old (`slant_correction`) or new (`[ground_depth]`).
#[derive(Deserialize)]
struct CalibrationToml {
    intrinsics: Intrinsics,
    homography: Homography,
    reprojection_px_median: f64,
    reprojection_px_max: f64,
    #[serde(default)]
    slant_correction: Option<bool>,
    #[serde(default)]
    ground_depth: Option<GroundDepth>,
    #[serde(default)]
    radar_dz_m: f64,
    #[serde(default)]
    correspondences: usize,
    #[serde(default)]
    static_clutter: StaticClutter,
}

impl TryFrom<CalibrationToml> for Calibration {
    type Error = String;

    fn try_from(t: CalibrationToml) -> Result<Self, String> {
        let ground_depth = match (t.ground_depth, t.slant_correction) {
            (Some(_), Some(_)) => {
                return Err(
                    "both `slant_correction` (old) and `[ground_depth]` given: expected one".into(),
                );
            }
            (Some(g), None) => g,
            (None, s) => GroundDepth::from(s.unwrap_or(true)),
        };
        ground_depth.validate()?;
        t.static_clutter.validate()?;
        Ok(Calibration {
            intrinsics: t.intrinsics,
            homography: t.homography,
            reprojection_px_median: t.reprojection_px_median,
            reprojection_px_max: t.reprojection_px_max,
            radar_dz_m: t.radar_dz_m,
            correspondences: t.correspondences,
            ground_depth,
            static_clutter: t.static_clutter,
        })
    }
}

/// One radar/image correspondence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Correspondence {
    /// Slant range, metres.
    pub range_m: f64,
    /// Azimuth, radians, positive to the right.
    pub azimuth_rad: f64,
    /// Camera (altimeter) height above the floor, metres.
    pub height_m: f64,
    /// Image column of the floor point below the reflector, pixels.
    pub u_px: f64,
    /// Image row of the floor point below the reflector, pixels.
    pub v_px: f64,
    /// Height of the reflector (its phase centre) above the floor, metres.
    pub reflector_height_m: f64,
}

impl Calibration {
    /// Reads a `calibration.toml`.
    /// A file whose first line is a checksum line (as [`Calibration::save`] writes it) must
    /// match it; files without one (written by hand or by older versions) are parsed as they are.
    pub fn load(path: &Path) -> Result<Self, DataError> {
        let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
        if let Some(rest) = text.strip_prefix(CHECKSUM_LINE) {
            let stated = rest.get(..8).and_then(|h| u32::from_str_radix(h, 16).ok());
            let body = rest.split_once('\n').map(|(_, b)| b);
            let (Some(stated), Some(body)) = (stated, body) else {
                return Err(DataError::parse(
                    path,
                    1,
                    "checksum line without 8 hex digits and a newline: the file is cut",
                ));
            };
            let found = crc32fast::hash(body.as_bytes());
            if found != stated {
                return Err(DataError::parse(
                    path,
                    0,
                    format!(
                        "CRC-32 of the content is {found:08x}, the first line says {stated:08x}: the file is cut or was edited (after editing by hand, delete the first line)"
                    ),
                ));
            }
        }
        let c: Calibration = toml::from_str(&text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].lines().count().max(1) as u64)
                .unwrap_or(0);
            DataError::parse(path, line, e.message().to_string())
        })?;
        if c.homography.iter().any(|v| !v.is_finite()) {
            return Err(DataError::parse(
                path,
                0,
                "homography: expected 9 finite numbers",
            ));
        }
        Ok(c)
    }

    /// Writes a `calibration.toml` (atomically), its first line the checksum of the rest.
    pub fn save(&self, path: &Path) -> Result<(), DataError> {
        let body = toml::to_string_pretty(self).map_err(|e| {
            DataError::invalid(path.display().to_string(), format!("serialising: {e}"))
        })?;
        let text = format!(
            "{CHECKSUM_LINE}{:08x} of the lines below; delete this line after editing them by hand\n{body}",
            crc32fast::hash(body.as_bytes())
        );
        Ok(uavsafe_fs::write_atomic(path, text.as_bytes())?)
    }

    /// The projector for recordings with radar range `d_max_m`.
    pub fn projector(&self, d_max_m: f64) -> RadarProjector {
        RadarProjector {
            homography: self.homography,
            focal_px: self.intrinsics.fx,
            radar_dz_m: self.radar_dz_m,
            d_max_m,
            ground_depth: self.ground_depth,
            static_clutter: self.static_clutter,
        }
    }
}

/// Fits M to `corr` (each reflector at its own height, see the module docs) and measures the
/// reprojection error; `ground_depth` is the run-time model stored in the result (a `bool` is the
/// old `slant_correction` switch, see [`GroundDepth::from`]). `context` names the source in errors.
pub fn fit(
    corr: &[Correspondence],
    intrinsics: &Intrinsics,
    mount: &Mount,
    ground_depth: impl Into<GroundDepth>,
    context: &str,
) -> Result<Calibration, DataError> {
    let ground_depth = ground_depth.into();
    ground_depth
        .validate()
        .map_err(|m| DataError::invalid(context, m))?;
    if corr.len() < MIN_CORRESPONDENCES {
        return Err(DataError::invalid(
            context,
            format!(
                "{} correspondences: expected at least {MIN_CORRESPONDENCES} (at several heights)",
                corr.len()
            ),
        ));
    }
    let mut proj = RadarProjector {
        homography: [0.0; 9],
        focal_px: intrinsics.fx,
        radar_dz_m: mount.radar_offset_m[2],
        d_max_m: 1.0,
        ground_depth,
        static_clutter: StaticClutter::Keep,
    };
    let mut src = Vec::with_capacity(corr.len());
    let mut dst = Vec::with_capacity(corr.len());
    for c in corr {
        if c.height_m.is_nan() || c.height_m <= 0.0 {
            return Err(DataError::invalid(
                context,
                format!("correspondence {c:?}: expected height_m > 0"),
            ));
        }
        if !(c.reflector_height_m >= 0.0 && c.reflector_height_m.is_finite()) {
            return Err(DataError::invalid(
                context,
                format!("correspondence {c:?}: expected reflector_height_m >= 0"),
            ));
        }
        // The run-time floor point, with the reflector's true height in place of the prior.
        let d = slant_depth(
            c.range_m,
            c.azimuth_rad,
            c.height_m + proj.radar_dz_m,
            c.reflector_height_m,
        );
        let x = c.range_m * c.azimuth_rad.sin();
        let q = proj.intermediate(d, x, c.height_m, 0.0);
        src.push([q[0] / q[2], q[1] / q[2]]);
        dst.push([c.u_px, c.v_px]);
    }
    proj.homography = homography::fit(&src, &dst).map_err(|m| DataError::invalid(context, m))?;
    let mut err: Vec<f64> = src
        .iter()
        .zip(&dst)
        .map(
            |(s, d)| match homography::apply_point(&proj.homography, *s) {
                Some(p) => ((p[0] - d[0]).powi(2) + (p[1] - d[1]).powi(2)).sqrt(),
                None => f64::INFINITY,
            },
        )
        .collect();
    err.sort_by(|a, b| a.total_cmp(b));
    let median = if err.len() % 2 == 1 {
        err[err.len() / 2]
    } else {
        0.5 * (err[err.len() / 2 - 1] + err[err.len() / 2])
    };
    Ok(Calibration {
        intrinsics: *intrinsics,
        homography: proj.homography,
        reprojection_px_median: median,
        reprojection_px_max: *err.last().unwrap_or(&0.0),
        radar_dz_m: proj.radar_dz_m,
        correspondences: corr.len(),
        ground_depth,
        static_clutter: StaticClutter::default(),
    })
}

/// Reads a user CSV of correspondences (`range_m,azimuth_rad,height_m,u_px,v_px`, optionally
/// `reflector_height_m`: without it every reflector is on the floor). `u_px, v_px` are the image
/// of the floor point below the reflector.
pub fn read_correspondences(path: &Path) -> Result<Vec<Correspondence>, DataError> {
    let mut rows = CsvRows::open(path, ["range_m", "azimuth_rad", "height_m", "u_px", "v_px"])?;
    let z_col = rows.optional_column("reflector_height_m");
    let mut out = Vec::new();
    while let Some(line) = rows.next_row()? {
        out.push(Correspondence {
            range_m: rows.finite(line, 0)? as f64,
            azimuth_rad: rows.finite(line, 1)? as f64,
            height_m: rows.finite(line, 2)? as f64,
            u_px: rows.finite(line, 3)? as f64,
            v_px: rows.finite(line, 4)? as f64,
            reflector_height_m: match z_col {
                Some(c) => rows.finite_in(line, c)?,
                None => 0.0,
            },
        });
    }
    Ok(out)
}

/// Calibrates from a user CSV of correspondences; `ground_depth` as in [`fit`].
pub fn calibrate_from_csv(
    path: &Path,
    intrinsics: &Intrinsics,
    mount: &Mount,
    ground_depth: impl Into<GroundDepth>,
) -> Result<Calibration, DataError> {
    let corr = read_correspondences(path)?;
    fit(
        &corr,
        intrinsics,
        mount,
        ground_depth,
        &path.display().to_string(),
    )
}

/// Matches the rows of `<rec>/reflector.csv` to radar detections (see the module docs). Returns the
/// correspondences and one warning per row left unmatched.
pub fn reflector_correspondences(
    rec: &Recording,
) -> Result<(Vec<Correspondence>, Vec<String>), DataError> {
    let path = rec.dir().join(REFLECTOR_FILE);
    if !path.is_file() {
        return Err(DataError::Missing {
            path,
            what: "reflector ground truth of a calibration recording",
        });
    }
    let mut rows = CsvRows::open(&path, ["t_us", "x_m", "y_m", "u_px", "v_px"])?;
    let z_col = rows.optional_column("z_m");
    let off = rec.meta().mount.radar_offset_m;
    let period = (1e6 / rec.meta().radar.frame_rate_hz) as i64;
    let (mut out, mut warnings) = (Vec::new(), Vec::new());
    while let Some(line) = rows.next_row()? {
        let t: i64 = rows.field(line, 0)?;
        let (x, y) = (rows.finite(line, 1)? as f64, rows.finite(line, 2)? as f64);
        let (u, v) = (rows.finite(line, 3)? as f64, rows.finite(line, 4)? as f64);
        let z = match z_col {
            Some(c) => rows.finite_in(line, c)?,
            None => 0.0,
        };
        let Some(h) = rec.altimeter().height_at(t) else {
            warnings.push(format!(
                "{}:{line}: no altitude; row skipped",
                path.display()
            ));
            continue;
        };
        if let Some((lo, hi)) = rec.altimeter().range_around(t, t)
            && hi - lo > HOVER_TOLERANCE_M
        {
            warnings.push(format!(
                "{}:{line}: altitude spans {lo:.2}–{hi:.2} m around this row (not hovering); row skipped",
                path.display()
            ));
            continue;
        }
        let dz = h + off[2] - z;
        let expected = ((x - off[0]).powi(2) + (y - off[1]).powi(2) + dz * dz).sqrt();
        let dets = rec.detections();
        let i = dets.partition_point(|d| d.t_us < t);
        let mut frame_t = None;
        for j in [i.wrapping_sub(1), i] {
            if let Some(d) = dets.get(j)
                // abs_diff: the two times come from different files (radar.csv, reflector.csv).
                && d.t_us.abs_diff(t) <= period.unsigned_abs()
                && frame_t.is_none_or(|ft: i64| d.t_us.abs_diff(t) < ft.abs_diff(t))
            {
                frame_t = Some(d.t_us);
            }
        }
        let best = frame_t.and_then(|ft| {
            dets.iter()
                .filter(|d| d.t_us == ft)
                .min_by(|a, b| {
                    (a.range_m as f64 - expected)
                        .abs()
                        .total_cmp(&(b.range_m as f64 - expected).abs())
                })
                .filter(|d| (d.range_m as f64 - expected).abs() <= REFLECTOR_GATE_M)
        });
        match best {
            Some(d) => out.push(Correspondence {
                range_m: d.range_m as f64,
                azimuth_rad: d.azimuth_rad as f64,
                height_m: h,
                u_px: u,
                v_px: v,
                reflector_height_m: z,
            }),
            None => warnings.push(format!(
                "{}:{line}: no detection within {REFLECTOR_GATE_M} m of the expected range {expected:.2} m; row skipped",
                path.display()
            )),
        }
    }
    Ok((out, warnings))
}

/// Calibrates from a calibration recording folder (with `reflector.csv`); `ground_depth` as in
/// [`fit`]. Returns the calibration and the warnings of unmatched rows.
pub fn calibrate_from_recording(
    dir: &Path,
    ground_depth: impl Into<GroundDepth>,
) -> Result<(Calibration, Vec<String>), DataError> {
    let rec = Recording::open(dir)?;
    let (corr, warnings) = reflector_correspondences(&rec)?;
    let cal = fit(
        &corr,
        &rec.meta().intrinsics,
        &rec.meta().mount,
        ground_depth,
        &dir.join(REFLECTOR_FILE).display().to_string(),
    )?;
    Ok((cal, warnings))
}
