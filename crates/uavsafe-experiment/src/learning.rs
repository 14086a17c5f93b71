//! Learning curves of an experiment: every run's `losses.csv` drawn as one panel per model and
//! fold, one line per seed — the validation metric that picked the kept epochs, and for the fusion
//! models the same metric with the RGB camera failed (top row), and the training loss of the box
//! phase against its validation loss (bottom row).

use std::fs;
use std::path::{Path, PathBuf};

use uavsafe_data::folds::Fold;
use uavsafe_eval::panels::{LegendEntry, Panel, PanelCurve, PanelFigure, plot_panels_png_svg};

use crate::error::ExperimentError;
use crate::plan::ExperimentPlan;

/// One row of `losses.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct LossRow {
    /// `box` or `presence`.
    pub phase: String,
    /// Epoch within the phase, 0-based.
    pub epoch: usize,
    /// Mean training loss.
    pub train_loss: f64,
    /// Validation loss, if a validation set was given.
    pub val_loss: Option<f64>,
    /// Validation share of person frames boxed at IoU ≥ 0.5.
    pub val_box_hits: Option<f64>,
    /// Validation peak F1 (presence phase).
    pub val_peak_f1: Option<f64>,
    /// The validation metric of the phase with the RGB channels zeroed (fusion models only).
    pub val_rgb_fault: Option<f64>,
}

/// Reads a run's `losses.csv` (the columns `uavsafe_nn::train` writes; an older file without the
/// validation metric columns reads with them empty).
pub fn read_losses(path: &Path) -> Result<Vec<LossRow>, ExperimentError> {
    let text = fs::read_to_string(path).map_err(|e| ExperimentError::io(path, e))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let bad = |line: usize, what: &str| {
        ExperimentError::Plan(format!("{}: line {line}: {what}", path.display()))
    };
    let (Some(ip), Some(ie), Some(it)) = (col("phase"), col("epoch"), col("train_loss")) else {
        return Err(bad(1, "expected a header with phase,epoch,train_loss"));
    };
    let opt = |fields: &[&str], c: Option<usize>| -> Option<f64> {
        c.and_then(|c| fields.get(c))
            .filter(|s| !s.is_empty())
            .and_then(|s| s.parse().ok())
    };
    let mut rows = Vec::new();
    for (k, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let f: Vec<&str> = line.split(',').collect();
        let n = k + 2;
        rows.push(LossRow {
            phase: f
                .get(ip)
                .ok_or_else(|| bad(n, "missing phase"))?
                .to_string(),
            epoch: f
                .get(ie)
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| bad(n, "epoch is not a whole number"))?,
            train_loss: f
                .get(it)
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| bad(n, "train_loss is not a number"))?,
            val_loss: opt(&f, col("val_loss")),
            val_box_hits: opt(&f, col("val_box_hits")),
            val_peak_f1: opt(&f, col("val_peak_f1")),
            val_rgb_fault: opt(&f, col("val_rgb_fault")),
        });
    }
    Ok(rows)
}

/// Writes `OUT/learning_curves.{png,svg}` from the runs under `OUT/runs`; returns the PNG's path,
/// or `None` when no run has a `losses.csv`.
pub fn write_learning_curves(
    out: &Path,
    plan: &ExperimentPlan,
    folds: &[Fold],
) -> Result<Option<PathBuf>, ExperimentError> {
    let layout = crate::runner::layout::Layout::new(out);
    let mut top = Vec::new();
    let mut bottom = Vec::new();
    let mut any = false;
    for fold in folds {
        for model in &plan.models {
            let mut metric = Vec::new();
            let mut losses = Vec::new();
            let mut marks = Vec::new();
            for (s, seed) in plan.seeds.iter().enumerate() {
                let path = layout.losses(*model, *seed, &fold.name);
                if !path.exists() {
                    continue;
                }
                let rows = read_losses(&path)?;
                any = true;
                let boxes = rows.iter().filter(|r| r.phase == "box").count();
                marks = vec![boxes as f64 + 0.5];
                let x = |r: &LossRow| {
                    (if r.phase == "box" {
                        r.epoch
                    } else {
                        boxes + r.epoch
                    }) as f64
                        + 1.0
                };
                metric.push(PanelCurve {
                    colour: s,
                    dashed: false,
                    points: rows
                        .iter()
                        .filter_map(|r| {
                            let v = if r.phase == "box" {
                                r.val_box_hits
                            } else {
                                r.val_peak_f1
                            };
                            v.map(|v| (x(r), v))
                        })
                        .collect(),
                });
                if rows.iter().any(|r| r.val_rgb_fault.is_some()) {
                    metric.push(PanelCurve {
                        colour: s,
                        dashed: true,
                        points: rows
                            .iter()
                            .filter_map(|r| r.val_rgb_fault.map(|v| (x(r), v)))
                            .collect(),
                    });
                }
                let box_rows = || rows.iter().filter(|r| r.phase == "box");
                losses.push(PanelCurve {
                    colour: s,
                    dashed: false,
                    points: box_rows().map(|r| (x(r), r.train_loss)).collect(),
                });
                losses.push(PanelCurve {
                    colour: s,
                    dashed: true,
                    points: box_rows()
                        .filter_map(|r| r.val_loss.map(|v| (x(r), v)))
                        .collect(),
                });
            }
            let name = if folds.len() > 1 {
                format!("{} · {}", model.key(), fold.name)
            } else {
                model.key().to_string()
            };
            top.push(Panel {
                title: name.clone(),
                y_label: "val boxed, then val peak F1".into(),
                y_range: Some((0.0, 1.0)),
                curves: metric,
                marks: marks.clone(),
            });
            bottom.push(Panel {
                title: format!("{name}: box loss"),
                y_label: "berHu".into(),
                y_range: None,
                curves: losses,
                marks: Vec::new(),
            });
        }
    }
    if !any {
        return Ok(None);
    }
    let columns = plan.models.len();
    // Rows of metric panels, then rows of loss panels, fold by fold.
    let mut panels = Vec::new();
    for (t, b) in top.chunks(columns).zip(bottom.chunks(columns)) {
        panels.extend_from_slice(t);
        panels.extend_from_slice(b);
    }
    let mut legend: Vec<LegendEntry> = plan
        .seeds
        .iter()
        .enumerate()
        .map(|(s, seed)| LegendEntry {
            label: format!("seed {seed}"),
            colour: s,
            dashed: false,
        })
        .collect();
    // Dashed lines mean one thing per row; two short entries fit the legend strip.
    for label in ["RGB fault (top)", "val loss (bottom)"] {
        legend.push(LegendEntry {
            label: label.into(),
            colour: 7,
            dashed: true,
        });
    }
    let figure = PanelFigure {
        // Short enough for the figure's width; the y labels say what each panel plots.
        title: "Learning curves (grey line: box phase ends, presence phase starts)".into(),
        x_label: "epoch".into(),
        columns,
        panels,
        legend,
    };
    let stem = out.join("learning_curves");
    plot_panels_png_svg(&stem, &figure)?;
    Ok(Some(stem.with_extension("png")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_old_and_new_loss_files_and_names_bad_lines() {
        let dir = tempfile::tempdir().unwrap();
        let new = dir.path().join("new.csv");
        fs::write(
            &new,
            "phase,epoch,train_loss,val_loss,val_box_hits,val_peak_f1,steps,val_rgb_fault\nbox,0,0.5,0.6,0.25,,10,0.125\npresence,0,0.1,0.2,0.25,0.75,10,0.5\n",
        )
        .unwrap();
        let rows = read_losses(&new).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].val_box_hits, Some(0.25));
        assert_eq!(rows[0].val_peak_f1, None);
        assert_eq!(rows[1].val_peak_f1, Some(0.75));
        assert_eq!(rows[0].val_rgb_fault, Some(0.125));
        assert_eq!(rows[1].val_rgb_fault, Some(0.5));
        let old = dir.path().join("old.csv");
        fs::write(
            &old,
            "phase,epoch,train_loss,val_loss,steps\nbox,0,0.5,,10\n",
        )
        .unwrap();
        let rows = read_losses(&old).unwrap();
        assert_eq!(rows[0].val_loss, None);
        assert_eq!(rows[0].val_box_hits, None);
        assert_eq!(rows[0].val_rgb_fault, None);
        let bad = dir.path().join("bad.csv");
        fs::write(&bad, "phase,epoch,train_loss\nbox,x,0.5\n").unwrap();
        let e = read_losses(&bad).unwrap_err().to_string();
        assert!(e.contains("bad.csv") && e.contains("line 2"), "{e}");
    }
}
