//! Where a trained model goes wrong, frame by frame, and what its inputs held: a diagnostic for
//! the validation acquisitions of a run.
//!
//! ```text
//! cargo run --release -p uavsafe-experiment --example frame_errors -- \
//!     RUN/model DATA f-aisles-3,f-aisles-wall-3,f-aisles-4 [STEP] > frames.csv
//! ```
//!
//! Every STEP-th frame (default 2) becomes a CSV row on stdout: the truth, the predicted box and
//! presence, their IoU, and three counts of the input tensor (radar columns drawn, those inside
//! the person's box, DVS pixels with an event). A summary goes to stderr: the share of person
//! frames boxed at IoU ≥ 0.5, the median errors of the box centre (as fractions of the image) and
//! of its size (as ratios), the median presence on frames with and without a person, how often
//! the radar and the DVS carry a cue, and how much denser the DVS fires inside the box than
//! outside it.

use std::path::PathBuf;

use uavsafe_experiment::{DatasetSource, open_test_dataset};
use uavsafe_nn::burn::tensor::Device;
use uavsafe_nn::{SampleSource, load_model_with_state, predict};

/// One evaluated frame.
struct Row {
    present: bool,
    presence: f32,
    iou: f32,
    truth: [f32; 4],
    pred: [f32; 4],
    radar_cols: usize,
    radar_in_box: usize,
    dvs_share: f32,
    /// Share of the person box's pixels with an event, and of the pixels outside it (NaN for a
    /// frame without a person).
    dvs_in_box: f32,
    dvs_outside: f32,
}

fn median(mut v: Vec<f32>) -> f32 {
    if v.is_empty() {
        return f32::NAN;
    }
    v.sort_by(f32::total_cmp);
    v[v.len() / 2]
}

fn mean(v: impl Iterator<Item = f32>) -> f32 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n == 0 { f32::NAN } else { s / n as f32 }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    if a.len() < 3 {
        return Err("usage: frame_errors MODEL DATA REC[,REC...] [STEP]".into());
    }
    let model = PathBuf::from(&a[0]);
    let data = PathBuf::from(&a[1]);
    let recs: Vec<String> = a[2].split(',').map(String::from).collect();
    let step: usize = a.get(3).map_or(Ok(2), |s| s.parse())?;
    let (m, state) = load_model_with_state(&model, &Device::flex())?;
    let scratch = std::env::temp_dir().join(format!("uavsafe-frame-errors-{}", std::process::id()));
    let (_, ds) = open_test_dataset(
        &data,
        Some(&recs),
        (state.config.model.height, state.config.model.width),
        &scratch,
    )?;
    let src = DatasetSource::new(&ds);
    let mut rows = Vec::new();
    let idx: Vec<usize> = (0..src.len()).step_by(step.max(1)).collect();
    for chunk in idx.chunks(32) {
        let s: Vec<_> = chunk
            .iter()
            .map(|&i| src.get(i))
            .collect::<Result<_, _>>()?;
        for (s, p) in s.iter().zip(predict(&m, &s)?) {
            let (h, w) = (s.height, s.width);
            let plane = |c: usize| &s.tensor[c * h * w..(c + 1) * h * w];
            let radar = plane(5);
            let cols: Vec<usize> = (0..w)
                .filter(|&x| (0..h).any(|y| radar[y * w + x] > 0.0))
                .collect();
            let t = s.bbox;
            let radar_in_box = cols
                .iter()
                .filter(|&&x| {
                    let u = (x as f32 + 0.5) / w as f32;
                    s.present && u >= t[0] && u <= t[2]
                })
                .count();
            let fired: Vec<bool> = plane(3)
                .iter()
                .zip(plane(4))
                .map(|(a, b)| *a > 0.0 || *b > 0.0)
                .collect();
            let mut in_box = [0usize; 2];
            let mut outside = [0usize; 2];
            for (i, &f) in fired.iter().enumerate() {
                let (u, v) = (
                    ((i % w) as f32 + 0.5) / w as f32,
                    ((i / w) as f32 + 0.5) / h as f32,
                );
                let inside = s.present && u >= t[0] && u <= t[2] && v >= t[1] && v <= t[3];
                let slot = if inside { &mut in_box } else { &mut outside };
                slot[0] += 1;
                slot[1] += f as usize;
            }
            let share = |c: [usize; 2]| {
                if s.present && c[0] > 0 {
                    c[1] as f32 / c[0] as f32
                } else {
                    f32::NAN
                }
            };
            rows.push(Row {
                present: s.present,
                presence: p.score,
                iou: uavsafe_eval::iou(p.bbox, t) as f32,
                truth: t,
                pred: p.bbox,
                radar_cols: cols.len(),
                radar_in_box,
                dvs_share: fired.iter().filter(|f| **f).count() as f32 / (h * w) as f32,
                dvs_in_box: share(in_box),
                dvs_outside: share(outside),
            });
        }
    }
    let _ = std::fs::remove_dir_all(&scratch);

    println!(
        "present,presence,iou,tx1,ty1,tx2,ty2,px1,py1,px2,py2,radar_cols,radar_in_box,dvs_share"
    );
    for r in &rows {
        let (t, b) = (r.truth, r.pred);
        println!(
            "{},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{},{},{:.3}",
            r.present as u8,
            r.presence,
            r.iou,
            t[0],
            t[1],
            t[2],
            t[3],
            b[0],
            b[1],
            b[2],
            b[3],
            r.radar_cols,
            r.radar_in_box,
            r.dvs_share
        );
    }
    let person: Vec<&Row> = rows.iter().filter(|r| r.present).collect();
    let empty: Vec<&Row> = rows.iter().filter(|r| !r.present).collect();
    let centre = |b: [f32; 4], k: usize| (b[k] + b[k + 2]) / 2.0;
    eprintln!(
        "{} frames ({} with a person); boxed at IoU >= 0.5: {:.3}",
        rows.len(),
        person.len(),
        mean(person.iter().map(|r| (r.iou >= 0.5) as u8 as f32))
    );
    eprintln!(
        "median |centre error| x {:.3}, y {:.3}; median size ratio width {:.2}, height {:.2}",
        median(
            person
                .iter()
                .map(|r| (centre(r.pred, 0) - centre(r.truth, 0)).abs())
                .collect()
        ),
        median(
            person
                .iter()
                .map(|r| (centre(r.pred, 1) - centre(r.truth, 1)).abs())
                .collect()
        ),
        median(
            person
                .iter()
                .map(|r| (r.pred[2] - r.pred[0]) / (r.truth[2] - r.truth[0]).max(1e-3))
                .collect()
        ),
        median(
            person
                .iter()
                .map(|r| (r.pred[3] - r.pred[1]) / (r.truth[3] - r.truth[1]).max(1e-3))
                .collect()
        ),
    );
    eprintln!(
        "median presence: {:.3} with a person, {:.3} without",
        median(person.iter().map(|r| r.presence).collect()),
        median(empty.iter().map(|r| r.presence).collect())
    );
    eprintln!(
        "radar columns per frame: {:.2} with a person ({:.3} of them with one inside the box), {:.2} without",
        mean(person.iter().map(|r| r.radar_cols as f32)),
        mean(person.iter().map(|r| (r.radar_in_box > 0) as u8 as f32)),
        mean(empty.iter().map(|r| r.radar_cols as f32))
    );
    eprintln!(
        "DVS pixels with an event: {:.3} with a person, {:.3} without",
        mean(person.iter().map(|r| r.dvs_share)),
        mean(empty.iter().map(|r| r.dvs_share))
    );
    eprintln!(
        "with a person, DVS pixels with an event: {:.3} inside the box, {:.3} outside it",
        mean(
            person
                .iter()
                .filter(|r| r.dvs_in_box.is_finite())
                .map(|r| r.dvs_in_box)
        ),
        mean(
            person
                .iter()
                .filter(|r| r.dvs_outside.is_finite())
                .map(|r| r.dvs_outside)
        )
    );
    Ok(())
}
