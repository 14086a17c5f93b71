//! The experiment folder `OUT/`: every path the runner reads or writes, built here and nowhere
//! else, so that a run folder or a file name is spelled once (the learning curves and the claims
//! find their runs through it too).

use std::path::{Path, PathBuf};

use crate::plan::ModelKind;

/// The paths of an experiment folder (see the layout in [`crate::runner`]).
#[derive(Debug, Clone)]
pub(crate) struct Layout {
    out: PathBuf,
}

impl Layout {
    /// The layout of the experiment folder `out`.
    pub(crate) fn new(out: &Path) -> Self {
        Self {
            out: out.to_path_buf(),
        }
    }

    /// `OUT/` itself.
    pub(crate) fn out(&self) -> &Path {
        &self.out
    }

    /// `MODEL/seed-S/FOLD`: a training run's name in events, notes and errors; also its folder
    /// under `OUT/runs/` ([`Layout::run_dir`]).
    pub(crate) fn run_label(model: ModelKind, seed: u64, fold: &str) -> String {
        format!("{}/seed-{seed}/{fold}", model.key())
    }

    /// `OUT/runs/MODEL/seed-S/FOLD/`: one training run (the uavsafe-nn checkpoint layout).
    pub(crate) fn run_dir(&self, model: ModelKind, seed: u64, fold: &str) -> PathBuf {
        self.out
            .join("runs")
            .join(model.key())
            .join(format!("seed-{seed}"))
            .join(fold)
    }

    /// `OUT/runs/MODEL/seed-S/FOLD/predictions.json`: that run's test predictions.
    pub(crate) fn predictions(&self, model: ModelKind, seed: u64, fold: &str) -> PathBuf {
        Self::predictions_in(&self.run_dir(model, seed, fold))
    }

    /// The predictions file of the run folder `run_dir`.
    pub(crate) fn predictions_in(run_dir: &Path) -> PathBuf {
        run_dir.join("predictions.json")
    }

    /// `OUT/runs/MODEL/seed-S/FOLD/losses.csv`: that run's losses per epoch (written by
    /// uavsafe-nn).
    pub(crate) fn losses(&self, model: ModelKind, seed: u64, fold: &str) -> PathBuf {
        self.run_dir(model, seed, fold).join("losses.csv")
    }

    /// `OUT/data/`: the simulated dataset (only without `--data`).
    pub(crate) fn data(&self) -> PathBuf {
        self.out.join("data")
    }

    /// `OUT/cache/`: the tensor cache shared by all runs.
    pub(crate) fn cache(&self) -> PathBuf {
        self.out.join("cache")
    }

    /// `OUT/conditions/KEY/`: the test acquisitions simulated again under condition `key`.
    pub(crate) fn condition(&self, key: &str) -> PathBuf {
        self.out.join("conditions").join(key)
    }

    /// `OUT/plan.toml`: the plan the folder was started with.
    pub(crate) fn plan(&self) -> PathBuf {
        self.out.join("plan.toml")
    }

    /// `OUT/timings.json`: wall and CPU seconds per stage, kept over resumes.
    pub(crate) fn timings(&self) -> PathBuf {
        self.out.join("timings.json")
    }

    /// `OUT/wall_s`: wall seconds of the earlier invocations, so that a resumed run reports the
    /// whole.
    pub(crate) fn wall(&self) -> PathBuf {
        self.out.join("wall_s")
    }

    /// `OUT/samples/`: the sample frames.
    pub(crate) fn samples(&self) -> PathBuf {
        self.out.join("samples")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_folder_is_its_label_under_runs() {
        let l = Layout::new(Path::new("/x"));
        let label = Layout::run_label(ModelKind::Saul, 3, "fold-a");
        assert_eq!(label, "saul/seed-3/fold-a");
        assert_eq!(
            l.run_dir(ModelKind::Saul, 3, "fold-a"),
            Path::new("/x/runs").join(&label)
        );
        assert_eq!(
            l.predictions(ModelKind::Saul, 3, "fold-a"),
            Path::new("/x/runs/saul/seed-3/fold-a/predictions.json")
        );
    }
}
