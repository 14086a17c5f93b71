//! The paper's 5-fold protocol (§V): each fold tests on one fly acquisition with a challenging
//! background and trains on all the others; and a small split for quick runs.
//!
//! Choice of the test acquisitions (deterministic): the candidates are the recordings with mode
//! `fly`, difficulty `challenging` and set `f-aisles`, `f-aisles-gate` or `f-aisles-wall`; within a
//! set they are ordered by the number at the end of their name (then by name). Folds take them
//! round-robin over the sets in that order: with the paper's full table (4 + 2 + 3 acquisitions)
//! the test sets are f-aisles-1, f-aisles-gate-1, f-aisles-wall-1, f-aisles-2, f-aisles-gate-2,
//! so every challenging fly background is tested at least once. With fewer than five candidates
//! there are as many folds as candidates.

use serde::{Deserialize, Serialize};

use crate::dataset::{DatasetEntry, DatasetManifest};
use crate::error::DataError;
use crate::meta::{Difficulty, FlightMode};

/// Number of folds of the paper's protocol.
pub const FOLDS: usize = 5;
/// Sets whose fly acquisitions are test candidates, in round-robin order.
pub const TEST_SETS: [&str; 3] = ["f-aisles", "f-aisles-gate", "f-aisles-wall"];

/// One train/test split (recording names).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Fold {
    /// E.g. `fold-1` or `quick`.
    pub name: String,
    /// Training recordings.
    pub train: Vec<String>,
    /// Validation recordings: taken out of the training acquisitions, never trained on, used to
    /// pick epochs and recipes (the test recordings are only read to report).
    #[serde(default)]
    pub validation: Vec<String>,
    /// Test recordings.
    pub test: Vec<String>,
}

impl Fold {
    /// Moves `count` of the training recordings to `validation`: acquisitions like the test ones
    /// first (fly, challenging background, one per test set in turn), then one per other set in
    /// turn, each set's in natural name order, so validation resembles the test and no background
    /// loses all its training acquisitions while another has some left. At least one training
    /// recording always stays; `count = 0` leaves the fold as it is.
    pub fn with_validation(mut self, m: &DatasetManifest, count: usize) -> Self {
        let count = count.min(self.train.len().saturating_sub(1));
        if count == 0 {
            return self;
        }
        let entry = |n: &str| m.recordings.iter().find(|r| r.name == n);
        let test_like = |r: &DatasetEntry| {
            r.mode == FlightMode::Fly
                && r.difficulty == Difficulty::Challenging
                && TEST_SETS.contains(&r.set.as_str())
        };
        // Per set: its training recordings, test-like sets first (in TEST_SETS order).
        let mut sets: Vec<(bool, usize, String)> = Vec::new();
        for n in &self.train {
            if let Some(r) = entry(n)
                && !sets.iter().any(|(_, _, s)| *s == r.set)
            {
                let rank = TEST_SETS
                    .iter()
                    .position(|t| *t == r.set)
                    .unwrap_or(usize::MAX);
                sets.push((!test_like(r), rank, r.set.clone()));
            }
        }
        sets.sort();
        let mut per_set: Vec<Vec<String>> = sets
            .iter()
            .map(|(_, _, set)| {
                let mut v: Vec<String> = self
                    .train
                    .iter()
                    .filter(|n| entry(n).is_some_and(|r| r.set == *set))
                    .cloned()
                    .collect();
                v.sort_by_key(|n| natural_key(n));
                v
            })
            .collect();
        let mut picked = Vec::new();
        // Round-robin over the test-like sets, then over the others, each set keeping one
        // training acquisition; only if that is not enough, sets may give their last one.
        let groups = [
            sets.iter()
                .map(|(other, _, _)| !*other)
                .collect::<Vec<bool>>(),
            sets.iter().map(|(other, _, _)| *other).collect(),
            vec![true; sets.len()],
        ];
        for (g, members) in groups.iter().enumerate() {
            let keep = if g < 2 { 1 } else { 0 };
            loop {
                let mut any = false;
                for (v, _) in per_set.iter_mut().zip(members).filter(|(_, m)| **m) {
                    if picked.len() < count && v.len() > keep {
                        picked.push(v.remove(v.len() - 1));
                        any = true;
                    }
                }
                if !any || picked.len() >= count {
                    break;
                }
            }
        }
        self.train.retain(|n| !picked.contains(n));
        picked.sort_by_key(|n| natural_key(n));
        self.validation = picked;
        self
    }
}

fn natural_key(name: &str) -> (u64, String) {
    let digits: String = name
        .chars()
        .rev()
        .take_while(|c| c.is_ascii_digit())
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .collect();
    (digits.parse().unwrap_or(u64::MAX), name.to_string())
}

fn candidates(m: &DatasetManifest) -> Vec<&DatasetEntry> {
    let mut per_set: Vec<Vec<&DatasetEntry>> = TEST_SETS
        .iter()
        .map(|set| {
            let mut v: Vec<&DatasetEntry> = m
                .recordings
                .iter()
                .filter(|r| {
                    r.mode == FlightMode::Fly
                        && r.difficulty == Difficulty::Challenging
                        && r.set == *set
                })
                .collect();
            v.sort_by_key(|r| natural_key(&r.name));
            v
        })
        .collect();
    let mut out = Vec::new();
    let mut round = 0;
    while per_set.iter().any(|v| round < v.len()) {
        for v in &mut per_set {
            if let Some(r) = v.get(round) {
                out.push(*r);
            }
        }
        round += 1;
    }
    out
}

/// The paper's folds over the recordings of `m` (see the module docs). Error when no recording
/// is a test candidate.
pub fn paper_folds(m: &DatasetManifest) -> Result<Vec<Fold>, DataError> {
    let c = candidates(m);
    if c.is_empty() {
        return Err(DataError::invalid(
            "dataset.toml",
            format!(
                "no fly recording with a challenging background in sets {TEST_SETS:?}: no test fold"
            ),
        ));
    }
    Ok(c.iter()
        .take(FOLDS)
        .enumerate()
        .map(|(i, t)| Fold {
            name: format!("fold-{}", i + 1),
            train: m
                .recordings
                .iter()
                .filter(|r| r.name != t.name)
                .map(|r| r.name.clone())
                .collect(),
            validation: Vec::new(),
            test: vec![t.name.clone()],
        })
        .collect())
}

/// A small split for quick runs: the first `test_count` paper test candidates (round-robin over
/// the test sets; or, without candidates, the last recording by name) as test, and up to
/// `train_count` others as training, one per set in turn.
pub fn quick_split(
    m: &DatasetManifest,
    train_count: usize,
    test_count: usize,
) -> Result<Fold, DataError> {
    let c = candidates(m);
    let tests: Vec<String> = if c.is_empty() {
        vec![
            m.recordings
                .iter()
                .map(|r| r.name.clone())
                .max_by_key(|n| natural_key(n))
                .ok_or_else(|| DataError::invalid("dataset.toml", "no recordings"))?,
        ]
    } else {
        c.iter()
            .take(test_count.max(1))
            .map(|r| r.name.clone())
            .collect()
    };
    let mut sets: Vec<&str> = m.recordings.iter().map(|r| r.set.as_str()).collect();
    sets.sort();
    sets.dedup();
    let mut per_set: Vec<Vec<&DatasetEntry>> = sets
        .iter()
        .map(|s| {
            let mut v: Vec<&DatasetEntry> = m
                .recordings
                .iter()
                .filter(|r| r.set == *s && !tests.contains(&r.name))
                .collect();
            v.sort_by_key(|r| natural_key(&r.name));
            v
        })
        .collect();
    let mut train = Vec::new();
    let mut round = 0;
    while train.len() < train_count && per_set.iter().any(|v| round < v.len()) {
        for v in &mut per_set {
            if let Some(r) = v.get(round)
                && train.len() < train_count
            {
                train.push(r.name.clone());
            }
        }
        round += 1;
    }
    Ok(Fold {
        name: "quick".into(),
        train,
        validation: Vec::new(),
        test: tests,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's Table II: sets, difficulty, number of captures.
    fn paper_table() -> DatasetManifest {
        let table = [
            ("h-wall", Difficulty::Easy, 2),
            ("h-benches", Difficulty::Medium, 2),
            ("h-shelves", Difficulty::Medium, 2),
            ("h-aisles", Difficulty::Challenging, 7),
            ("f-wall", Difficulty::Easy, 4),
            ("f-shelves-benches", Difficulty::Medium, 2),
            ("f-gate", Difficulty::Medium, 2),
            ("f-aisles", Difficulty::Challenging, 4),
            ("f-aisles-gate", Difficulty::Challenging, 2),
            ("f-aisles-wall", Difficulty::Challenging, 3),
        ];
        let mut recordings = Vec::new();
        for (set, difficulty, n) in table {
            for i in 1..=n {
                recordings.push(DatasetEntry {
                    name: format!("{set}-{i}"),
                    path: format!("{set}-{i}").into(),
                    set: set.into(),
                    difficulty,
                    mode: if set.starts_with("h-") {
                        FlightMode::Hover
                    } else {
                        FlightMode::Fly
                    },
                });
            }
        }
        DatasetManifest { recordings }
    }

    #[test]
    fn five_folds_test_challenging_fly_and_train_on_all_others() {
        let m = paper_table();
        assert_eq!(m.recordings.len(), 30);
        let folds = paper_folds(&m).unwrap();
        let tests: Vec<&str> = folds.iter().map(|f| f.test[0].as_str()).collect();
        assert_eq!(
            tests,
            [
                "f-aisles-1",
                "f-aisles-gate-1",
                "f-aisles-wall-1",
                "f-aisles-2",
                "f-aisles-gate-2"
            ]
        );
        for f in &folds {
            assert_eq!(f.train.len(), 29);
            assert!(!f.train.contains(&f.test[0]));
        }
    }

    #[test]
    fn quick_split_is_small_and_disjoint_and_no_candidates_is_an_error() {
        let m = paper_table();
        let q = quick_split(&m, 3, 1).unwrap();
        assert_eq!(q.test, ["f-aisles-1"]);
        assert_eq!(q.train.len(), 3);
        assert!(!q.train.contains(&q.test[0]));
        let q = quick_split(&m, usize::MAX, 3).unwrap();
        assert_eq!(q.test, ["f-aisles-1", "f-aisles-gate-1", "f-aisles-wall-1"]);
        assert_eq!(q.train.len(), 27);
        let hover_only = DatasetManifest {
            recordings: m
                .recordings
                .iter()
                .filter(|r| r.mode == FlightMode::Hover)
                .cloned()
                .collect(),
        };
        assert!(
            paper_folds(&hover_only)
                .unwrap_err()
                .to_string()
                .contains("no test fold")
        );
        assert_eq!(quick_split(&hover_only, 2, 1).unwrap().test, ["h-aisles-7"]);
    }

    #[test]
    fn validation_comes_from_training_acquisitions_like_the_test_ones() {
        let m = paper_table();
        let f = paper_folds(&m).unwrap().remove(0);
        let v = f.clone().with_validation(&m, 3);
        // Disjoint from test and from the remaining training set; nothing lost.
        assert_eq!(v.validation.len(), 3);
        assert_eq!(v.train.len() + v.validation.len(), f.train.len());
        for n in &v.validation {
            assert!(!v.train.contains(n) && !v.test.contains(n), "{n}");
        }
        // One per challenging fly set, each of which keeps training acquisitions.
        let sets: Vec<&str> = v
            .validation
            .iter()
            .map(|n| n.rsplit_once('-').unwrap().0)
            .collect();
        let mut sorted = sets.clone();
        sorted.sort();
        assert_eq!(sorted, ["f-aisles", "f-aisles-gate", "f-aisles-wall"]);
        for set in TEST_SETS {
            assert!(v.train.iter().any(|n| n.rsplit_once('-').unwrap().0 == set));
        }
        // Never the whole training set; 0 changes nothing.
        assert_eq!(f.clone().with_validation(&m, 100).train.len(), 1);
        assert_eq!(f.clone().with_validation(&m, 0), f);
    }
}
