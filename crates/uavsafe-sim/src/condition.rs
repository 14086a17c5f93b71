//! Environmental conditions and hard sensor faults applied to an acquisition (low light, lens dirt,
//! water drops, RGB blackout, frozen RGB frame), each over a time span; recorded in the recording meta.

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
}

impl Condition {
    /// The span the condition applies to.
    pub fn span(&self) -> TimeSpan {
        match *self {
            Condition::LowLight { span, .. }
            | Condition::LensDirt { span, .. }
            | Condition::WaterDrops { span, .. }
            | Condition::Blackout { span }
            | Condition::FrozenFrame { span } => span,
        }
    }
}

/// Error of [`Condition::from_str`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "bad condition {input:?}: {reason} (expected e.g. low-light:0.1, lens-dirt:0.3, water-drops:8, blackout@2-5, frozen@4)"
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
    /// `water-drops:8`, `blackout@2-5`, `frozen@4`.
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
            _ => return Err(err("unknown condition name")),
        };
        if value.is_some()
            && matches!(
                c,
                Condition::Blackout { .. } | Condition::FrozenFrame { .. }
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
