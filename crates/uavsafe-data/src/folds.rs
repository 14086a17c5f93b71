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
use crate::meta::{Difficulty, Mode};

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
    /// Test recordings.
    pub test: Vec<String>,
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
                    r.mode == Mode::Fly && r.difficulty == Difficulty::Challenging && r.set == *set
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
            test: vec![t.name.clone()],
        })
        .collect())
}

/// A small split for quick runs: the first paper test recording (or, without candidates, the last
/// recording by name) as test, and up to `train_count` others as training, one per set in turn.
pub fn quick_split(m: &DatasetManifest, train_count: usize) -> Result<Fold, DataError> {
    let test = match candidates(m).first() {
        Some(t) => t.name.clone(),
        None => m
            .recordings
            .iter()
            .map(|r| r.name.clone())
            .max_by_key(|n| natural_key(n))
            .ok_or_else(|| DataError::invalid("dataset.toml", "no recordings"))?,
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
                .filter(|r| r.set == *s && r.name != test)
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
        test: vec![test],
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
                        Mode::Hover
                    } else {
                        Mode::Fly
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
        let q = quick_split(&m, 3).unwrap();
        assert_eq!(q.test, ["f-aisles-1"]);
        assert_eq!(q.train.len(), 3);
        assert!(!q.train.contains(&q.test[0]));
        let hover_only = DatasetManifest {
            recordings: m
                .recordings
                .iter()
                .filter(|r| r.mode == Mode::Hover)
                .cloned()
                .collect(),
        };
        assert!(
            paper_folds(&hover_only)
                .unwrap_err()
                .to_string()
                .contains("no test fold")
        );
        assert_eq!(quick_split(&hover_only, 2).unwrap().test, ["h-aisles-7"]);
    }
}
