//! Environmental conditions and hard sensor faults applied to an acquisition (low light, lens dirt,
//! water drops, RGB blackout, frozen RGB frame, DVS silence, DVS hot pixels, radar dropout,
//! altimeter dropout, stuck or jumping altimeter readings), each over a time span; recorded in the
//! recording meta.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// A time span in seconds from the start of the recording; `to_s = None` means "until the end".
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TimeSpan {
    /// Start, seconds.
    #[serde(default)]
    pub from_s: f64,
    /// End, seconds (exclusive); `None` = the end of the recording.
    #[serde(default)]
    pub to_s: Option<f64>,
}

impl TimeSpan {
    /// The whole recording.
    pub const ALWAYS: TimeSpan = TimeSpan {
        from_s: 0.0,
        to_s: None,
    };

    /// `true` when `t_s` lies in the span.
    pub fn contains(&self, t_s: f64) -> bool {
        t_s >= self.from_s && self.to_s.is_none_or(|e| t_s < e)
    }
}

/// One condition. Light and lens effects act on what both the APS and the DVS see; blackout and
/// frozen frame are faults of the RGB (APS) output only, as in the paper's RGB-fault scenario.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Condition {
    /// Scene illumination multiplied by `factor` (e.g. 0.05 for a dim hall).
    LowLight {
        /// Illumination factor in (0, 1].
        factor: f64,
        /// When.
        #[serde(default)]
        span: TimeSpan,
    },
    /// Dirt blotches covering about `coverage` (0–1) of the lens: they scatter light into a grey
    /// veil and hide what lies behind them.
    LensDirt {
        /// Covered fraction of the image.
        coverage: f64,
        /// When.
        #[serde(default)]
        span: TimeSpan,
    },
    /// `drops` water drops on the lens, each a small blurred, inverted lens image.
    WaterDrops {
        /// Number of drops.
        drops: u32,
        /// When.
        #[serde(default)]
        span: TimeSpan,
    },
    /// The RGB frames are black.
    Blackout {
        /// When.
        #[serde(default)]
        span: TimeSpan,
    },
    /// The RGB sensor keeps delivering the last frame before the span.
    FrozenFrame {
        /// When.
        #[serde(default)]
        span: TimeSpan,
    },
    /// The event camera delivers no events (link lost, bias fault).
    DvsOff {
        /// When.
        #[serde(default)]
        span: TimeSpan,
    },
    /// `pixels` hot pixels (drawn at random) fire ON events at [`HOT_PIXEL_RATE_HZ`] each,
    /// whatever the scene does.
    HotPixels {
        /// Number of hot pixels.
        pixels: u32,
        /// When.
        #[serde(default)]
        span: TimeSpan,
    },
    /// The radar delivers no frames: no detections and no frame-start pulse on the sync input.
    RadarOff {
        /// When.
        #[serde(default)]
        span: TimeSpan,
    },
    /// The altimeter delivers no readings.
    AltimeterOff {
        /// When.
        #[serde(default)]
        span: TimeSpan,
    },
    /// Every altimeter reading is `metres` (stuck or out-of-range output).
    AltimeterValue {
        /// The reading, metres.
        metres: f64,
        /// When.
        #[serde(default)]
        span: TimeSpan,
    },
    /// `metres` is added to every altimeter reading (a sudden jump at the span's start).
    AltimeterJump {
        /// Offset, metres.
        metres: f64,
        /// When.
        #[serde(default)]
        span: TimeSpan,
    },
}

/// Event rate of one pixel under [`Condition::HotPixels`], Hz: 1 kHz, a typical DAVIS hot pixel
/// (one event per millisecond, well below the 100 µs refractory limit of the pixel model).
pub const HOT_PIXEL_RATE_HZ: f64 = 1000.0;

impl Condition {
    /// The span the condition applies to.
    pub fn span(&self) -> TimeSpan {
        match *self {
            Condition::LowLight { span, .. }
            | Condition::LensDirt { span, .. }
            | Condition::WaterDrops { span, .. }
            | Condition::Blackout { span }
            | Condition::FrozenFrame { span }
            | Condition::DvsOff { span }
            | Condition::HotPixels { span, .. }
            | Condition::RadarOff { span }
            | Condition::AltimeterOff { span }
            | Condition::AltimeterValue { span, .. }
            | Condition::AltimeterJump { span, .. } => span,
        }
    }
}

/// The hard faults of DVS, radar and altimeter among an acquisition's conditions, applied to the
/// sensors' outputs as they are written.
#[derive(Debug, Clone)]
pub struct SensorFaults {
    conditions: Vec<Condition>,
    /// Per hot-pixel condition: its span and its pixels.
    hot: Vec<(TimeSpan, Vec<HotPixel>)>,
}

/// A hot pixel: (x, y, phase of its firing in µs).
type HotPixel = (u16, u16, i64);

impl SensorFaults {
    /// The faults among `conditions` for a `width` × `height` sensor; hot pixels are drawn from `rng`.
    pub fn new(
        conditions: &[Condition],
        width: usize,
        height: usize,
        rng: &mut impl rand::Rng,
    ) -> Self {
        let period = (1e6 / HOT_PIXEL_RATE_HZ) as i64;
        let hot = conditions
            .iter()
            .filter_map(|c| match *c {
                Condition::HotPixels { pixels, span } => Some((
                    span,
                    (0..pixels)
                        .map(|_| {
                            (
                                rng.random_range(0..width) as u16,
                                rng.random_range(0..height) as u16,
                                rng.random_range(0..period),
                            )
                        })
                        .collect(),
                )),
                _ => None,
            })
            .collect();
        SensorFaults {
            conditions: conditions.to_vec(),
            hot,
        }
    }

    fn active(&self, t_s: f64, f: impl Fn(&Condition) -> bool) -> Option<&Condition> {
        self.conditions
            .iter()
            .find(|c| f(c) && c.span().contains(t_s))
    }

    /// Applies DVS faults to `events`, the sensor's output over `(from_us, to_us]` in time order:
    /// drops events while [`Condition::DvsOff`] is active and adds hot-pixel events; the result
    /// stays in time order.
    pub fn apply_dvs(&self, events: &mut Vec<uavsafe_sensors::Event>, from_us: i64, to_us: i64) {
        if self
            .conditions
            .iter()
            .any(|c| matches!(c, Condition::DvsOff { .. }))
        {
            events.retain(|e| {
                self.active(e.t_us as f64 * 1e-6, |c| {
                    matches!(c, Condition::DvsOff { .. })
                })
                .is_none()
            });
        }
        if self.hot.is_empty() {
            return;
        }
        let period = (1e6 / HOT_PIXEL_RATE_HZ) as i64;
        let before = events.len();
        for (span, pixels) in &self.hot {
            for &(x, y, phase) in pixels {
                // First t = phase + k·period strictly after from_us.
                let k = (from_us - phase).div_euclid(period) + 1;
                let mut t = phase + k.max(0) * period;
                while t <= to_us {
                    let t_s = t as f64 * 1e-6;
                    if span.contains(t_s)
                        && self
                            .active(t_s, |c| matches!(c, Condition::DvsOff { .. }))
                            .is_none()
                    {
                        events.push(uavsafe_sensors::Event {
                            t_us: t,
                            x,
                            y,
                            on: true,
                        });
                    }
                    t += period;
                }
            }
        }
        if events.len() > before {
            events.sort_by_key(|e| e.t_us);
        }
    }

    /// `true` when the radar frame at `t_s` is lost ([`Condition::RadarOff`]).
    pub fn radar_off(&self, t_s: f64) -> bool {
        self.active(t_s, |c| matches!(c, Condition::RadarOff { .. }))
            .is_some()
    }

    /// The altimeter reading written at `t_s` for a sensor reading `reading` (`None`: no row).
    pub fn altimeter(&self, t_s: f64, reading: Option<f32>) -> Option<f32> {
        if self
            .active(t_s, |c| matches!(c, Condition::AltimeterOff { .. }))
            .is_some()
        {
            return None;
        }
        if let Some(Condition::AltimeterValue { metres, .. }) =
            self.active(t_s, |c| matches!(c, Condition::AltimeterValue { .. }))
        {
            return Some(*metres as f32);
        }
        let v = reading?;
        match self.active(t_s, |c| matches!(c, Condition::AltimeterJump { .. })) {
            Some(Condition::AltimeterJump { metres, .. }) => Some((v as f64 + metres) as f32),
            _ => Some(v),
        }
    }
}

/// Error of [`Condition::from_str`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "bad condition {input:?}: {reason} (expected e.g. low-light:0.1, lens-dirt:0.3, water-drops:8, blackout@2-5, frozen@4, dvs-off@1, hot-pixels:20@1, radar-off@1-2, altimeter-off@1, altimeter-value:0@1, altimeter-jump:5@1)"
)]
pub struct ConditionParseError {
    /// The text given.
    pub input: String,
    /// What was wrong.
    pub reason: String,
}

impl FromStr for Condition {
    type Err = ConditionParseError;

    /// Parses `NAME[:VALUE][@FROM[-TO]]`, times in seconds: `low-light:0.1`, `lens-dirt:0.3@0-10`,
    /// `water-drops:8`, `blackout@2-5`, `frozen@4`, `dvs-off@1`, `hot-pixels:20@1`, `radar-off@1-2`,
    /// `altimeter-off@1`, `altimeter-value:0@1`, `altimeter-jump:5@1`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let err = |reason: &str| ConditionParseError {
            input: s.to_string(),
            reason: reason.to_string(),
        };
        let (head, span) = match s.split_once('@') {
            None => (s, TimeSpan::ALWAYS),
            Some((h, t)) => {
                let (a, b) = match t.split_once('-') {
                    Some((a, b)) => (a, Some(b)),
                    None => (t, None),
                };
                let from_s: f64 = a
                    .trim()
                    .parse()
                    .map_err(|_| err("start time is not a number"))?;
                let to_s = match b {
                    Some(b) => Some(
                        b.trim()
                            .parse::<f64>()
                            .map_err(|_| err("end time is not a number"))?,
                    ),
                    None => None,
                };
                if !from_s.is_finite()
                    || from_s < 0.0
                    || to_s.is_some_and(|e| {
                        e.partial_cmp(&from_s) != Some(std::cmp::Ordering::Greater)
                    })
                {
                    return Err(err("the span must satisfy 0 <= from < to"));
                }
                (h, TimeSpan { from_s, to_s })
            }
        };
        let (name, value) = match head.split_once(':') {
            Some((n, v)) => (n.trim(), Some(v.trim())),
            None => (head.trim(), None),
        };
        let num = |default: f64| -> Result<f64, ConditionParseError> {
            match value {
                None => Ok(default),
                Some(v) => v.parse::<f64>().map_err(|_| err("value is not a number")),
            }
        };
        let c = match name {
            "low-light" | "low_light" => {
                let factor = num(0.1)?;
                if !(factor > 0.0 && factor <= 1.0) {
                    return Err(err("low-light factor must be in (0, 1]"));
                }
                Condition::LowLight { factor, span }
            }
            "lens-dirt" | "lens_dirt" | "dirt" => {
                let coverage = num(0.2)?;
                if !(0.0..=1.0).contains(&coverage) {
                    return Err(err("lens-dirt coverage must be in [0, 1]"));
                }
                Condition::LensDirt { coverage, span }
            }
            "water-drops" | "water_drops" | "drops" => {
                let n = num(8.0)?;
                if !(0.0..=1000.0).contains(&n) || n.fract() != 0.0 {
                    return Err(err("water-drops count must be a whole number 0..1000"));
                }
                Condition::WaterDrops {
                    drops: n as u32,
                    span,
                }
            }
            "blackout" => Condition::Blackout { span },
            "frozen" | "frozen-frame" | "frozen_frame" => Condition::FrozenFrame { span },
            "dvs-off" | "dvs_off" => Condition::DvsOff { span },
            "hot-pixels" | "hot_pixels" => {
                let n = num(20.0)?;
                if !(1.0..=100_000.0).contains(&n) || n.fract() != 0.0 {
                    return Err(err("hot-pixels count must be a whole number 1..100000"));
                }
                Condition::HotPixels {
                    pixels: n as u32,
                    span,
                }
            }
            "radar-off" | "radar_off" => Condition::RadarOff { span },
            "altimeter-off" | "altimeter_off" => Condition::AltimeterOff { span },
            "altimeter-value" | "altimeter_value" => {
                let metres = value
                    .ok_or_else(|| err("altimeter-value needs the reading in metres"))
                    .and_then(|_| num(0.0))?;
                if !metres.is_finite() || metres < 0.0 {
                    return Err(err("altimeter-value must be a finite distance >= 0"));
                }
                Condition::AltimeterValue { metres, span }
            }
            "altimeter-jump" | "altimeter_jump" => {
                let metres = value
                    .ok_or_else(|| err("altimeter-jump needs the offset in metres"))
                    .and_then(|_| num(0.0))?;
                if !metres.is_finite() {
                    return Err(err("altimeter-jump must be a finite offset"));
                }
                Condition::AltimeterJump { metres, span }
            }
            _ => return Err(err("unknown condition name")),
        };
        if value.is_some()
            && matches!(
                c,
                Condition::Blackout { .. }
                    | Condition::FrozenFrame { .. }
                    | Condition::DvsOff { .. }
                    | Condition::RadarOff { .. }
                    | Condition::AltimeterOff { .. }
            )
        {
            return Err(err("this condition takes no value"));
        }
        Ok(c)
    }
}

impl fmt::Display for Condition {
    /// The same syntax [`Condition::from_str`] reads.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Condition::LowLight { factor, .. } => write!(f, "low-light:{factor}")?,
            Condition::LensDirt { coverage, .. } => write!(f, "lens-dirt:{coverage}")?,
            Condition::WaterDrops { drops, .. } => write!(f, "water-drops:{drops}")?,
            Condition::Blackout { .. } => write!(f, "blackout")?,
            Condition::FrozenFrame { .. } => write!(f, "frozen")?,
            Condition::DvsOff { .. } => write!(f, "dvs-off")?,
            Condition::HotPixels { pixels, .. } => write!(f, "hot-pixels:{pixels}")?,
            Condition::RadarOff { .. } => write!(f, "radar-off")?,
            Condition::AltimeterOff { .. } => write!(f, "altimeter-off")?,
            Condition::AltimeterValue { metres, .. } => write!(f, "altimeter-value:{metres}")?,
            Condition::AltimeterJump { metres, .. } => write!(f, "altimeter-jump:{metres}")?,
        }
        let s = self.span();
        match s.to_s {
            _ if s == TimeSpan::ALWAYS => Ok(()),
            None => write!(f, "@{}", s.from_s),
            Some(e) => write!(f, "@{}-{}", s.from_s, e),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_prints_the_same_syntax() {
        for s in [
            "low-light:0.1",
            "lens-dirt:0.3@0-10",
            "water-drops:8",
            "blackout@2-5",
            "frozen@4",
            "dvs-off@1",
            "hot-pixels:20@1-2",
            "radar-off@1.5",
            "altimeter-off@1",
            "altimeter-value:0@1",
            "altimeter-jump:-2.5@1",
        ] {
            let c: Condition = s.parse().unwrap();
            assert_eq!(c.to_string(), s);
        }
        let c: Condition = "blackout@2-5".parse().unwrap();
        assert!(!c.span().contains(1.9) && c.span().contains(2.0) && !c.span().contains(5.0));
        for bad in [
            "fog",
            "low-light:2",
            "blackout@5-2",
            "water-drops:1.5",
            "blackout:1",
            "frozen@x",
            "dvs-off:3",
            "hot-pixels:0",
            "radar-off:1",
            "altimeter-value",
            "altimeter-value:-1",
            "altimeter-jump:nan",
        ] {
            let e = bad.parse::<Condition>().unwrap_err();
            assert!(e.to_string().contains(bad), "{e}");
        }
    }

    #[test]
    fn serde_round_trip_in_toml() {
        #[derive(Serialize, Deserialize)]
        struct W {
            c: Vec<Condition>,
        }
        let w = W {
            c: vec![
                "low-light:0.2@1-3".parse().unwrap(),
                "frozen".parse().unwrap(),
            ],
        };
        let text = toml::to_string(&w).unwrap();
        let back: W = toml::from_str(&text).unwrap();
        assert_eq!(back.c, w.c);
    }
}
