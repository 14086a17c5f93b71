//! A row of `uavsafe bench all`: our figure and each peer's, measured in alternating rounds, with
//! the median and range of the per-round ratios.

use serde::Serialize;

/// One measurement of a figure; `Err` says why it could not be taken.
pub(crate) type Measure<'a> = Box<dyn FnMut() -> Result<f64, String> + 'a>;

/// One comparison: our figure and each peer's, in the same unit.
#[derive(Serialize)]
pub(crate) struct Row {
    /// What is measured, on what input.
    pub comparison: String,
    /// The unit of `ours` and of every peer's value.
    pub unit: String,
    /// `true` for rates (more is faster), `false` for times.
    pub higher_is_faster: bool,
    /// Which of our implementations.
    pub ours_name: String,
    /// Our figure: the median of `ours_rounds`.
    pub ours: f64,
    /// Our figure in each round.
    pub ours_rounds: Vec<f64>,
    /// The peers.
    pub peers: Vec<Peer>,
}

/// A peer's figure, or why it was not measured.
#[derive(Serialize)]
pub(crate) struct Peer {
    /// The peer and its version where known.
    pub name: String,
    /// Its figure, in the row's unit: the median of `rounds`.
    pub value: Option<f64>,
    /// Its figure in each round; round i was measured right after our round i.
    pub rounds: Vec<f64>,
    /// How many times faster ours is (> 1: ours is faster): the median of the per-round ratios.
    pub ours_speedup: Option<f64>,
    /// The smallest and the largest per-round ratio.
    pub ours_speedup_range: Option<[f64; 2]>,
    /// Why it was not measured.
    pub skipped: Option<String>,
}

/// The median (the mean of the middle two for an even count); `None` when empty.
pub(crate) fn median(v: &[f64]) -> Option<f64> {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(s[n / 2]),
        _ => Some((s[n / 2 - 1] + s[n / 2]) / 2.0),
    }
}

impl Row {
    /// A row with our figure from `ours_rounds` (at least one) and no peers yet.
    pub(crate) fn new(
        comparison: String,
        unit: &str,
        higher_is_faster: bool,
        ours_name: &str,
        ours_rounds: Vec<f64>,
    ) -> Row {
        let mut row = Row {
            comparison,
            unit: unit.to_string(),
            higher_is_faster,
            ours_name: ours_name.to_string(),
            ours: f64::NAN,
            ours_rounds: Vec::new(),
            peers: Vec::new(),
        };
        row.set_ours(ours_rounds);
        row
    }

    /// Our figure in each round, and their median as `ours`.
    fn set_ours(&mut self, rounds: Vec<f64>) {
        self.ours = median(&rounds).unwrap_or(f64::NAN);
        self.ours_rounds = rounds;
    }

    /// Adds a peer with its figure in each round (paired with ours round by round), or why it
    /// was not measured.
    pub(crate) fn peer(&mut self, name: &str, rounds: Result<Vec<f64>, String>) {
        let rounds = rounds.and_then(|v| match v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
            Some(bad) => Err(format!("measured {bad}, not a positive figure")),
            None if v.is_empty() => Err("no figure".into()),
            None => Ok(v),
        });
        let rounds = match rounds {
            Ok(v) => v,
            Err(e) => {
                // A traceback's last line says what went wrong.
                let why = e
                    .lines()
                    .rev()
                    .find(|l| !l.trim().is_empty())
                    .unwrap_or("unknown")
                    .trim()
                    .to_string();
                self.peers.push(Peer {
                    name: name.to_string(),
                    value: None,
                    rounds: Vec::new(),
                    ours_speedup: None,
                    ours_speedup_range: None,
                    skipped: Some(why),
                });
                return;
            }
        };
        let ratios: Vec<f64> = self
            .ours_rounds
            .iter()
            .zip(&rounds)
            .map(|(&ours, &peer)| {
                if self.higher_is_faster {
                    ours / peer
                } else {
                    peer / ours
                }
            })
            .collect();
        let range = ratios.iter().fold(None, |r: Option<[f64; 2]>, &x| {
            Some(r.map_or([x, x], |[lo, hi]| [lo.min(x), hi.max(x)]))
        });
        self.peers.push(Peer {
            name: name.to_string(),
            value: median(&rounds),
            rounds,
            ours_speedup: median(&ratios),
            ours_speedup_range: range,
            skipped: None,
        });
    }
}

/// Measures `ours` and each peer in `rounds` alternating rounds (ours, then each peer in turn,
/// then ours again): a host whose speed drifts during the run slows both sides of a round alike,
/// where one long measurement of each side after the other would credit the drift to whichever
/// ran in the faster minutes. A peer that fails is not tried again; an error of ours ends the run.
pub(crate) fn compare(
    mut row: Row,
    rounds: usize,
    mut ours: impl FnMut() -> anyhow::Result<f64>,
    mut peers: Vec<(String, Measure<'_>)>,
) -> anyhow::Result<Row> {
    let mut ours_rounds = Vec::new();
    let mut peer_rounds: Vec<Result<Vec<f64>, String>> = peers.iter().map(|_| Ok(vec![])).collect();
    for _ in 0..rounds.max(1) {
        ours_rounds.push(ours()?);
        for ((_, measure), figures) in peers.iter_mut().zip(&mut peer_rounds) {
            if let Ok(v) = figures {
                match measure() {
                    Ok(x) => v.push(x),
                    Err(e) => *figures = Err(e),
                }
            }
        }
    }
    row.set_ours(ours_rounds);
    for ((name, _), figures) in peers.into_iter().zip(peer_rounds) {
        row.peer(&name, figures);
    }
    Ok(row)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&[]), None);
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), Some(2.5));
    }

    #[test]
    fn speedup_is_the_median_of_paired_ratios_and_times_invert() {
        // Ours 10, 20, 40 against a peer at 5, 20, 10: ratios 2, 1, 4.
        let mut r = Row::new("x".into(), "1/s", true, "ours", vec![10.0, 20.0, 40.0]);
        r.peer("p", Ok(vec![5.0, 20.0, 10.0]));
        assert_eq!(r.ours, 20.0);
        assert_eq!(r.peers[0].value, Some(10.0));
        assert_eq!(r.peers[0].ours_speedup, Some(2.0));
        assert_eq!(r.peers[0].ours_speedup_range, Some([1.0, 4.0]));
        // For times a smaller figure is faster: 2 ms against the peer's 6 is 3x.
        let mut t = Row::new("y".into(), "ms", false, "ours", vec![2.0]);
        t.peer("p", Ok(vec![6.0]));
        assert_eq!(t.peers[0].ours_speedup, Some(3.0));
    }

    #[test]
    fn a_failed_or_non_positive_peer_is_skipped_with_the_reason() {
        let mut r = Row::new("x".into(), "1/s", true, "ours", vec![1.0]);
        r.peer(
            "gone",
            Err("Traceback\n  ...\nModuleNotFoundError: x\n".into()),
        );
        r.peer("zero", Ok(vec![0.0]));
        assert_eq!(
            r.peers[0].skipped.as_deref(),
            Some("ModuleNotFoundError: x")
        );
        assert!(
            r.peers[1]
                .skipped
                .as_deref()
                .unwrap()
                .contains("measured 0")
        );
        assert!(
            r.peers
                .iter()
                .all(|p| p.value.is_none() && p.ours_speedup.is_none())
        );
    }

    #[test]
    fn rounds_alternate_and_a_failing_peer_is_not_retried() {
        let log = std::cell::RefCell::new(Vec::new());
        let mut calls = 0;
        let row = compare(
            Row::new("x".into(), "1/s", true, "ours", vec![]),
            3,
            || {
                log.borrow_mut().push("ours");
                Ok(2.0)
            },
            vec![
                (
                    "a".into(),
                    Box::new(|| {
                        log.borrow_mut().push("a");
                        Ok(1.0)
                    }),
                ),
                (
                    "b".into(),
                    Box::new(|| {
                        log.borrow_mut().push("b");
                        calls += 1;
                        Err("not installed".into())
                    }),
                ),
            ],
        )
        .unwrap();
        assert_eq!(*log.borrow(), ["ours", "a", "b", "ours", "a", "ours", "a"]);
        assert_eq!(calls, 1);
        assert_eq!(row.ours_rounds, [2.0, 2.0, 2.0]);
        assert_eq!(row.peers[0].rounds, [1.0, 1.0, 1.0]);
        assert_eq!(row.peers[1].skipped.as_deref(), Some("not installed"));
    }
}
