//! Sample frames for the report: a few test frames of the first fold drawn with one run's boxes
//! (all sensors, and the RGB fault) and the labelled box.

use std::path::Path;

use uavsafe_data::Recording;
use uavsafe_data::folds::Fold;
use uavsafe_eval::report::SampleFrame;

use super::Context;
use super::layout::Layout;
use super::predict::read_predictions;
use crate::error::ExperimentError;
use crate::plan::ModelKind;
use crate::sensor_set::SensorSet;

/// A few test frames of the first fold with SAUL's boxes (all sensors and RGB fault) and the truth.
pub(crate) fn sample_frames(
    ctx: &Context,
    layout: &Layout,
    data: &Path,
    folds: &[Fold],
) -> Result<Vec<SampleFrame>, ExperimentError> {
    let model = if ctx.plan.models.contains(&ModelKind::Saul) {
        ModelKind::Saul
    } else {
        match ctx.plan.models.first() {
            Some(&m) => m,
            None => return Ok(Vec::new()),
        }
    };
    let (Some(fold), Some(&seed)) = (folds.first(), ctx.plan.seeds.first()) else {
        return Ok(Vec::new());
    };
    let preds = read_predictions(&layout.predictions(model, seed, &fold.name))?;
    let present: Vec<usize> = (0..preds.truths.len())
        .filter(|&i| preds.truths[i].present)
        .collect();
    let absent: Vec<usize> = (0..preds.truths.len())
        .filter(|&i| !preds.truths[i].present)
        .collect();
    let mut picks: Vec<usize> = Vec::new();
    for k in 1..=3 {
        if let Some(&i) = present.get(present.len() * k / 4) {
            picks.push(i);
        }
    }
    if let Some(&i) = absent.get(absent.len() / 2) {
        picks.push(i);
    }
    let dir = layout.samples();
    let mut written = Vec::new();
    for i in picks {
        let (rec_name, frame_no) = &preds.frames[i];
        let rec = Recording::open(&data.join(rec_name))?;
        let Some(frame) = rec.frames()?.nth(*frame_no as usize).transpose()? else {
            continue;
        };
        let (w, h) = (frame.width as usize, frame.height as usize);
        let mut rgb = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            for x in 0..w {
                rgb.extend_from_slice(&frame.rgb(x, y));
            }
        }
        let truth = preds.truths[i].present.then_some(preds.truths[i].bbox);
        for set in [SensorSet::All, SensorSet::RgbFault] {
            let Some(p) = preds.sensors.get(set.key()).and_then(|v| v.get(i)) else {
                continue;
            };
            let name = format!("{rec_name}-{frame_no:05}-{}.png", set.key());
            let path = dir.join(&name);
            let shown = (p.score >= 0.5).then_some(p.bbox);
            uavsafe_eval::plot::write_sample_frame(&path, w as u32, h as u32, &rgb, shown, truth)?;
            written.push(SampleFrame {
                path: format!("samples/{name}"),
                caption: format!(
                    "{} frame {frame_no}, {} model, sensors {}: presence {:.2} (box drawn when ≥ 0.5); truth {}",
                    rec_name,
                    model.key(),
                    set.key(),
                    p.score,
                    if truth.is_some() { "present" } else { "absent" }
                ),
            });
        }
    }
    Ok(written)
}
