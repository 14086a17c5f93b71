//! Static-clutter rejection on a moving platform: the radar's own velocity estimated from its
//! detections (Kellner et al., "Instantaneous ego-motion estimation using Doppler radar", ITSC 2013),
//! and the detections whose Doppler that velocity explains dropped as the static world.
//!
//! A reflector at rest seen from a radar moving with horizontal velocity (v_x forward, v_y to the
//! right) has radial velocity v_r = −(v_x cos θ + v_y sin θ) at azimuth θ. On a flying drone the
//! on-chip |v| ≥ v_min test no longer removes shelves and walls: they approach at the drone's speed.
//! The fit runs over the last few radar frames (the drone's velocity changes slowly against 30 Hz),
//! robustly (RANSAC over single detections and pairs, then least squares on the inliers), so that a
//! walking person, who does not follow the static model, is an outlier and stays. It is causal: the
//! same stream gives the same output offline (tensor building) and live.
//!
//! Fail-safe by design: when the fit has too little support, nothing is removed.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};
use uavsafe_sensors::Detection;

/// Settings of the static-clutter filter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClutterConfig {
    /// Time the velocity is fitted over, microseconds: the radar frames in (t − window, t].
    pub window_us: i64,
    /// A detection within this many Doppler resolution cells of the static model is static.
    pub tolerance_cells: f64,
    /// Least number of inliers (over the window) for the fit to be trusted.
    pub min_inliers: usize,
    /// Least share of the window's detections that must be inliers for the fit to be trusted.
    pub min_inlier_share: f64,
    /// Least azimuth span of the inliers, degrees: the static world fills the field of view, a
    /// person walking at a steady speed fills a few degrees and must not pass for it.
    pub min_span_deg: f64,
}

impl Default for ClutterConfig {
    /// 1/3 s (10 frames at 30 Hz), ±1.25 Doppler cells, at least 6 inliers, 30 % of the window
    /// and 15° of azimuth.
    fn default() -> Self {
        ClutterConfig {
            window_us: 333_334,
            tolerance_cells: 1.25,
            min_inliers: 6,
            min_inlier_share: 0.3,
            min_span_deg: 15.0,
        }
    }
}

/// What the tensor builders do with static clutter before drawing radar columns. In
/// `calibration.toml` this is the table `[static_clutter]` with `model = "ego_velocity"` (and any
/// [`ClutterConfig`] field) or `model = "keep"`; absent, the default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case")]
pub enum StaticClutter {
    /// Detections drawn as the chip reports them (the paper).
    Keep,
    /// Detections that the fitted ego-velocity explains are dropped ([`ClutterFilter`]).
    EgoVelocity(ClutterConfig),
}

impl Default for StaticClutter {
    /// [`StaticClutter::EgoVelocity`] with the default settings.
    fn default() -> Self {
        StaticClutter::EgoVelocity(ClutterConfig::default())
    }
}

impl StaticClutter {
    /// The filter settings, `None` for [`StaticClutter::Keep`].
    pub fn config(&self) -> Option<&ClutterConfig> {
        match self {
            StaticClutter::Keep => None,
            StaticClutter::EgoVelocity(c) => Some(c),
        }
    }

    /// `Err` with what is wrong for settings out of range.
    pub fn validate(&self) -> Result<(), String> {
        let Some(c) = self.config() else {
            return Ok(());
        };
        let checks = [
            (c.window_us > 0, "window_us", "> 0"),
            (
                c.tolerance_cells.is_finite() && c.tolerance_cells > 0.0,
                "tolerance_cells",
                "a finite number > 0",
            ),
            (
                (0.0..=1.0).contains(&c.min_inlier_share),
                "min_inlier_share",
                "within [0, 1]",
            ),
            (
                c.min_span_deg.is_finite() && c.min_span_deg >= 0.0,
                "min_span_deg",
                "a finite number >= 0",
            ),
        ];
        match checks.iter().find(|c| !c.0) {
            Some((_, name, want)) => Err(format!("static_clutter.{name}: expected {want}")),
            None => Ok(()),
        }
    }
}

/// The radar's velocity over the ground, in its own frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EgoVelocity {
    /// Forward (boresight) component, m/s.
    pub forward_mps: f64,
    /// Rightward component, m/s.
    pub right_mps: f64,
    /// Detections of the window that the fit explains.
    pub inliers: usize,
    /// Detections in the window.
    pub of: usize,
}

impl EgoVelocity {
    /// Radial velocity that a static reflector at `azimuth_rad` shows, m/s (positive receding).
    pub fn static_doppler(&self, azimuth_rad: f64) -> f64 {
        -(self.forward_mps * azimuth_rad.cos() + self.right_mps * azimuth_rad.sin())
    }
}

/// What one call of [`ClutterFilter::push`] did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ClutterStats {
    /// Detections in the frame.
    pub detections: usize,
    /// Of those, removed as static.
    pub removed: usize,
    /// Whether the fit was trusted (when not, nothing is removed).
    pub fitted: bool,
}

/// A causal static-clutter filter over a stream of radar frames.
#[derive(Debug, Clone)]
pub struct ClutterFilter {
    cfg: ClutterConfig,
    tolerance_mps: f64,
    /// (time, (azimuth, Doppler) of its detections) of the frames in the window, oldest first.
    window: VecDeque<(i64, Vec<(f64, f64)>)>,
}

impl ClutterFilter {
    /// A filter for a radar of Doppler resolution `velocity_resolution_mps`.
    pub fn new(cfg: ClutterConfig, velocity_resolution_mps: f64) -> Self {
        ClutterFilter {
            cfg,
            tolerance_mps: cfg.tolerance_cells * velocity_resolution_mps.abs(),
            window: VecDeque::new(),
        }
    }

    /// Adds the radar frame of time `t_us` and returns its detections that are not static (in
    /// their order), with what was done. Frames come in time order; frames without detections may
    /// be left out (the window is a time span). A frame older than the newest one clears the
    /// window first (a clock that jumped back); the same time again replaces that frame.
    pub fn push(&mut self, t_us: i64, frame: &[Detection]) -> (Vec<Detection>, ClutterStats) {
        match self.window.back() {
            Some(b) if b.0 > t_us => self.window.clear(),
            // The same frame again, with more detections: it replaces the first push.
            Some(b) if b.0 == t_us => {
                self.window.pop_back();
            }
            _ => {}
        }
        let t0 = t_us.saturating_sub(self.cfg.window_us);
        while self.window.front().is_some_and(|f| f.0 <= t0) {
            self.window.pop_front();
        }
        self.window.push_back((
            t_us,
            frame
                .iter()
                .map(|d| (d.azimuth_rad as f64, d.doppler_mps as f64))
                .collect(),
        ));
        let mut stats = ClutterStats {
            detections: frame.len(),
            ..ClutterStats::default()
        };
        let Some(ego) = self.fit() else {
            return (frame.to_vec(), stats);
        };
        stats.fitted = true;
        let kept: Vec<Detection> = frame
            .iter()
            .filter(|d| {
                (d.doppler_mps as f64 - ego.static_doppler(d.azimuth_rad as f64)).abs()
                    > self.tolerance_mps
            })
            .copied()
            .collect();
        stats.removed = frame.len() - kept.len();
        (kept, stats)
    }

    /// The velocity fitted over the current window, when trusted.
    pub fn fit(&self) -> Option<EgoVelocity> {
        let pts: Vec<(f64, f64)> = self
            .window
            .iter()
            .flat_map(|f| f.1.iter().copied())
            .collect();
        fit_ego_velocity(&pts, self.tolerance_mps, self.cfg.min_span_deg.to_radians()).filter(|e| {
            e.inliers >= self.cfg.min_inliers
                && e.inliers as f64 >= self.cfg.min_inlier_share * e.of as f64
        })
    }
}

/// Robust fit of the static model v_r = −(v_x cos θ + v_y sin θ) to (azimuth, Doppler) points:
/// RANSAC over every single point (assuming v_y = 0) and every well-conditioned pair, the hypothesis
/// with the most points within `tolerance_mps` whose azimuths span at least `min_span_rad` kept
/// (ties: the smaller residual), refined by least squares on its inliers. `None` when no hypothesis
/// has that span.
pub fn fit_ego_velocity(
    points: &[(f64, f64)],
    tolerance_mps: f64,
    min_span_rad: f64,
) -> Option<EgoVelocity> {
    // (inliers, their residual sum), 0 inliers when they span less than `min_span_rad`.
    let score = |vx: f64, vy: f64| -> (usize, f64) {
        let (mut n, mut sum) = (0, 0.0);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &(th, v) in points {
            let r = (v + vx * th.cos() + vy * th.sin()).abs();
            if r <= tolerance_mps {
                n += 1;
                sum += r;
                lo = lo.min(th);
                hi = hi.max(th);
            }
        }
        if n == 0 || hi - lo < min_span_rad {
            (0, 0.0)
        } else {
            (n, sum)
        }
    };
    let mut best = (0usize, f64::INFINITY, 0.0, 0.0);
    let mut consider = |vx: f64, vy: f64| {
        if !(vx.is_finite() && vy.is_finite()) {
            return;
        }
        let (n, s) = score(vx, vy);
        if n > 0 && (n > best.0 || (n == best.0 && s < best.1)) {
            best = (n, s, vx, vy);
        }
    };
    // Pairs closer in azimuth than this give an ill-conditioned 2×2 system.
    let min_sin = 5f64.to_radians().sin();
    for (i, &(ti, vi)) in points.iter().enumerate() {
        consider(-vi / ti.cos(), 0.0);
        for &(tj, vj) in &points[i + 1..] {
            // −v_i = vx cos θi + vy sin θi, −v_j = vx cos θj + vy sin θj.
            let det = (tj - ti).sin();
            if det.abs() < min_sin {
                continue;
            }
            let vx = (-vi * tj.sin() + vj * ti.sin()) / det;
            let vy = (-vj * ti.cos() + vi * tj.cos()) / det;
            consider(vx, vy);
        }
    }
    if best.0 == 0 {
        return None;
    }
    let (_, _, vx, vy) = best;
    let inliers: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|&(th, v)| (v + vx * th.cos() + vy * th.sin()).abs() <= tolerance_mps)
        .collect();
    let (vx, vy) = least_squares(&inliers).unwrap_or((vx, vy));
    let n = score(vx, vy).0;
    // Keep the refinement only if it explains as many points (it can drift off a thin support).
    let (vx, vy, n) = if n >= best.0 {
        (vx, vy, n)
    } else {
        (best.2, best.3, best.0)
    };
    Some(EgoVelocity {
        forward_mps: vx,
        right_mps: vy,
        inliers: n,
        of: points.len(),
    })
}

/// Least squares (v_x, v_y) for −v = v_x cos θ + v_y sin θ; `None` when singular (all points at
/// one azimuth, or fewer than two).
fn least_squares(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    let (mut a, mut b, mut c, mut p, mut q) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &(th, v) in points {
        let (s, co) = th.sin_cos();
        a += co * co;
        b += co * s;
        c += s * s;
        p -= co * v;
        q -= s * v;
    }
    let det = a * c - b * b;
    if points.len() < 2 || det.abs() < 1e-9 * (a * c).max(1e-12) {
        return None;
    }
    Some(((c * p - b * q) / det, (a * q - b * p) / det))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const RES: f64 = 0.12;

    fn det(az: f64, doppler: f64) -> Detection {
        Detection {
            t_us: 0,
            frame: 0,
            range_m: 3.0,
            azimuth_rad: az as f32,
            // The chip reports Doppler in whole resolution cells.
            doppler_mps: ((doppler / RES).round() * RES) as f32,
            snr_db: 15.0,
        }
    }

    /// A drone flying at (vx, vy) past static reflectors spread over ±60°, and a person at 10°
    /// walking towards it at 1.1 m/s over the ground: every reflector is removed, the person stays.
    #[test]
    fn static_reflectors_go_and_a_walking_person_stays() {
        let (vx, vy) = (0.4, 0.08);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut f = ClutterFilter::new(ClutterConfig::default(), RES);
        let person_az = 10f64.to_radians();
        for k in 0..30i64 {
            let mut frame: Vec<Detection> = (0..3)
                .map(|_| {
                    let th: f64 = rng.random_range(-1.05..1.05);
                    det(th, -(vx * th.cos() + vy * th.sin()))
                })
                .collect();
            // The person's own velocity (−1.1 m/s radial) adds to the static part.
            let person = det(
                person_az,
                -(vx * person_az.cos() + vy * person_az.sin()) - 1.1,
            );
            frame.push(person);
            let (kept, stats) = f.push(k * 33_333, &frame);
            if k >= 3 {
                assert!(stats.fitted, "frame {k}: no fit");
                assert_eq!(kept, vec![person], "frame {k}");
            }
        }
        let ego = f.fit().unwrap();
        assert!((ego.forward_mps - vx).abs() < 0.05, "{ego:?}");
        assert!((ego.right_mps - vy).abs() < 0.08, "{ego:?}");
    }

    /// Too few detections to trust a fit: the filter removes nothing.
    #[test]
    fn without_support_nothing_is_removed() {
        let mut f = ClutterFilter::new(ClutterConfig::default(), RES);
        let frame = [det(0.1, -0.4), det(-0.3, -0.38)];
        let (kept, stats) = f.push(0, &frame);
        assert_eq!(kept.len(), 2);
        assert!(!stats.fitted);
        let (kept, _) = f.push(33_333, &[]);
        assert!(kept.is_empty());
    }

    /// Hovering (v = 0): static reflectors have zero Doppler and are below the chip's v_min anyway;
    /// the moving detections of a person who walks at different radial speeds are all kept.
    #[test]
    fn a_hovering_radar_fits_zero_and_keeps_what_moves() {
        let pts: Vec<(f64, f64)> = (0..12)
            .map(|i| ((i as f64 - 6.0) * 0.15, 0.0))
            .chain([(0.2, 0.9), (0.21, 1.0), (0.19, -0.8)])
            .collect();
        let ego = fit_ego_velocity(&pts, 1.25 * RES, 0.26).unwrap();
        assert!(ego.forward_mps.abs() < 1e-9 && ego.right_mps.abs() < 1e-9);
        assert_eq!(ego.inliers, 12);
    }

    /// A person walking steadily at one azimuth gives consistent Doppler but no azimuth span: with
    /// nothing else in view there is no fit, so the person's detections are never removed.
    #[test]
    fn a_steady_walker_alone_is_not_taken_for_the_world() {
        let mut f = ClutterFilter::new(ClutterConfig::default(), RES);
        for k in 0..20i64 {
            let frame = [det(0.30, -0.84), det(0.31, -0.84), det(0.29, -0.72)];
            let (kept, stats) = f.push(k * 33_333, &frame);
            assert_eq!(kept.len(), 3, "frame {k}");
            assert!(!stats.fitted);
        }
    }

    /// `calibration.toml`'s table: absent fields take their defaults, `keep` turns it off, a bad
    /// value is refused with its name.
    #[test]
    fn the_toml_table_reads_as_documented() {
        #[derive(Deserialize)]
        struct T {
            static_clutter: StaticClutter,
        }
        let t: T = toml::from_str("[static_clutter]\nmodel = \"ego_velocity\"\nmin_inliers = 9\n")
            .unwrap();
        let want = ClutterConfig {
            min_inliers: 9,
            ..ClutterConfig::default()
        };
        assert_eq!(t.static_clutter, StaticClutter::EgoVelocity(want));
        let t: T = toml::from_str("[static_clutter]\nmodel = \"keep\"\n").unwrap();
        assert_eq!(t.static_clutter.config(), None);
        assert!(
            toml::from_str::<T>("[static_clutter]\nmodel = \"ego_velocity\"\nwindow = 3\n")
                .is_err()
        );
        let bad = StaticClutter::EgoVelocity(ClutterConfig {
            tolerance_cells: -1.0,
            ..ClutterConfig::default()
        });
        assert!(bad.validate().unwrap_err().contains("tolerance_cells"));
    }

    /// Least squares recovers the exact velocity from noiseless static points.
    #[test]
    fn least_squares_is_exact_on_the_model() {
        let (vx, vy) = (-0.3, 0.2);
        let pts: Vec<(f64, f64)> = [-0.8, -0.2, 0.4, 1.0]
            .iter()
            .map(|&t: &f64| (t, -(vx * t.cos() + vy * t.sin())))
            .collect();
        let (a, b) = least_squares(&pts).unwrap();
        assert!((a - vx).abs() < 1e-12 && (b - vy).abs() < 1e-12);
        assert!(least_squares(&pts[..1]).is_none());
    }
}
