//! Experiment results (results.json) and the written report (report.md with PR plots).
//!
//! Peak F1 and AP of a run are those of its pooled curve (the test frames of all folds
//! concatenated); [`Results::peak_f1`] aggregates them over seeds, [`Results::fold_peak_f1`] over
//! every (seed, fold) pair. The report compares relative gains with the paper's, using the
//! cross-fusion model named by [`Results::fusion_model`] (default `saul`); single-modality models
//! are read at sensor set `all`.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::aggregate::{MeanStd, relative_gain_pct};
use crate::error::EvalError;
use crate::folds::{FoldEvaluation, Summary};
use crate::plot::{Labels, PlotCurve, PlotStyle, plot_pr_curves_png_svg};
use crate::pr::PrCurve;

/// Model names in report order: the paper's two curricula, then the architecture ablations.
pub const MODELS: [&str; 5] = ["blackin", "saul", "early_fusion", "rgb_only", "dvs_only"];
/// Sensor sets and conditions in report order (others follow alphabetically).
pub const SENSOR_SETS: [&str; 10] = [
    "all",
    "rgb_fault",
    "no_dvs",
    "no_radar",
    "rgb_fault_no_radar",
    "rgb_fault_no_dvs",
    "no_dvs_no_radar",
    "rgb_frozen",
    "low_light",
    "lens_dirt",
];
/// Points kept per stored curve.
pub const STORED_CURVE_POINTS: usize = 512;

/// File name of the JSON results.
pub const RESULTS_JSON: &str = "results.json";
/// File name of the report.
pub const REPORT_MD: &str = "report.md";

/// `{model: {sensors: value}}`.
pub type Table<T> = BTreeMap<String, BTreeMap<String, T>>;

/// The evaluation of one trained model (one seed) under one sensor set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// Model name (see [`MODELS`]).
    pub model: String,
    /// Sensor set or condition at test time (see [`SENSOR_SETS`]).
    pub sensors: String,
    /// Training seed.
    pub seed: u64,
    /// Figures of each fold.
    pub folds: Vec<Summary>,
    /// Figures of the pooled curve.
    pub pooled: Summary,
    /// The pooled curve, thinned to at most [`STORED_CURVE_POINTS`] points.
    pub curve: PrCurve,
}

impl RunResult {
    /// Packs an evaluation.
    pub fn new(model: &str, sensors: &str, seed: u64, eval: &FoldEvaluation) -> Self {
        Self {
            model: model.to_owned(),
            sensors: sensors.to_owned(),
            seed,
            folds: eval.folds.clone(),
            pooled: eval.pooled.clone(),
            curve: eval.pooled_curve.thinned(STORED_CURVE_POINTS),
        }
    }
}

/// A sample frame image written next to the report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SampleFrame {
    /// Path relative to the report folder.
    pub path: String,
    /// One line saying what it shows.
    pub caption: String,
}

/// Time a stage of the experiment took.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageTime {
    /// Wall-clock seconds.
    pub wall_s: f64,
    /// CPU seconds (user + system, all threads); NaN where the platform does not say.
    #[serde(with = "nan_as_null")]
    pub cpu_s: f64,
}

/// JSON has no NaN: an unknown CPU time is written as `null`.
mod nan_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f64(*v)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

/// Everything an experiment measured; serialised as results.json.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Results {
    /// Wall-clock time of the whole experiment, seconds.
    pub wall_s: f64,
    /// Model that stands for cross-fusion in the architecture comparisons.
    #[serde(default = "default_fusion_model")]
    pub fusion_model: String,
    /// Pooled peak F1 per model and sensor set, over seeds.
    pub peak_f1: Table<MeanStd>,
    /// Pooled average precision per model and sensor set, over seeds.
    pub ap: Table<MeanStd>,
    /// Per-fold peak F1 per model and sensor set, over every (seed, fold).
    #[serde(default)]
    pub fold_peak_f1: Table<MeanStd>,
    /// Every run, with per-fold figures and its pooled curve.
    #[serde(default)]
    pub runs: Vec<RunResult>,
    /// Sample frame images to link.
    #[serde(default)]
    pub sample_frames: Vec<SampleFrame>,
    /// Free-form lines added to the report (configuration, caveats).
    #[serde(default)]
    pub notes: Vec<String>,
    /// Where this experiment departs from the paper's protocol, one line each.
    #[serde(default)]
    pub deviations: Vec<String>,
    /// What each test-time condition key means (key → one sentence), for keys that are not sensor
    /// combinations (e.g. `low_light`).
    #[serde(default)]
    pub conditions: BTreeMap<String, String>,
    /// Time per stage of the experiment (`simulate`, `train`, `predict`, ...), summed over the
    /// invocations that did the work (a resumed stage that had finished adds nothing).
    #[serde(default)]
    pub stages: BTreeMap<String, StageTime>,
    /// Pooled peak F1 of the prior baseline (every test frame called present with the mean box
    /// of the training frames): the floor a trained model must clear.
    #[serde(default)]
    pub prior_peak_f1: Option<f64>,
}

fn default_fusion_model() -> String {
    "saul".to_owned()
}

impl Results {
    /// Aggregates runs: mean ± sample std over seeds of pooled peak F1 and AP, and over every
    /// (seed, fold) of per-fold peak F1.
    pub fn from_runs(wall_s: f64, runs: Vec<RunResult>) -> Result<Self, EvalError> {
        type Samples = BTreeMap<(String, String), Vec<f64>>;
        let (mut f1, mut ap, mut fold_f1) = (Samples::new(), Samples::new(), Samples::new());
        for r in &runs {
            let key = (r.model.clone(), r.sensors.clone());
            f1.entry(key.clone()).or_default().push(r.pooled.peak_f1.f1);
            ap.entry(key.clone())
                .or_default()
                .push(r.pooled.average_precision);
            fold_f1
                .entry(key)
                .or_default()
                .extend(r.folds.iter().map(|f| f.peak_f1.f1));
        }
        let table = |what: &str, s: Samples| -> Result<Table<MeanStd>, EvalError> {
            let mut t = Table::new();
            for ((m, s), v) in s {
                if v.is_empty() {
                    continue;
                }
                let agg = MeanStd::from_samples(&format!("{what} of {m}/{s}"), &v)?;
                t.entry(m).or_default().insert(s, agg);
            }
            Ok(t)
        };
        Ok(Self {
            wall_s,
            fusion_model: default_fusion_model(),
            peak_f1: table("peak F1", f1)?,
            ap: table("AP", ap)?,
            fold_peak_f1: table("per-fold peak F1", fold_f1)?,
            runs,
            sample_frames: Vec::new(),
            notes: Vec::new(),
            deviations: Vec::new(),
            conditions: BTreeMap::new(),
            stages: BTreeMap::new(),
            prior_peak_f1: None,
        })
    }

    /// Writes results.json.
    pub fn save_json(&self, path: &Path) -> Result<(), EvalError> {
        let text = serde_json::to_string_pretty(self).map_err(|source| EvalError::Json {
            path: path.to_owned(),
            source,
        })?;
        fs::write(path, text + "\n").map_err(|source| EvalError::Io {
            path: path.to_owned(),
            source,
        })
    }

    /// Reads results.json.
    pub fn load_json(path: &Path) -> Result<Self, EvalError> {
        let text = fs::read_to_string(path).map_err(|source| EvalError::Io {
            path: path.to_owned(),
            source,
        })?;
        serde_json::from_str(&text).map_err(|source| EvalError::Json {
            path: path.to_owned(),
            source,
        })
    }

    fn mean_f1(&self, model: &str, sensors: &str) -> Option<f64> {
        self.peak_f1.get(model)?.get(sensors).map(|m| m.mean)
    }

    /// The curve plotted for (model, sensors): the pooled curve of its lowest seed.
    fn curve(&self, model: &str, sensors: &str) -> Option<&RunResult> {
        self.runs
            .iter()
            .filter(|r| r.model == model && r.sensors == sensors)
            .min_by_key(|r| r.seed)
    }
}

/// A relative gain the paper reports, and ours.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GainComparison {
    /// What is compared.
    pub what: String,
    /// One word or two: "agrees", "opposite sign", "smaller", "larger", "not measured".
    pub kind: &'static str,
    /// Our gain in %, `None` when a figure is missing or the baseline is 0.
    pub ours_pct: Option<f64>,
    /// The paper's gain in %.
    pub paper_pct: f64,
    /// Plain-words verdict.
    pub verdict: String,
}

/// Whether a sensor-set key is an ablation of sensors ("all" or a combination of rgb_fault,
/// no_dvs, no_radar), as opposed to a condition such as low light.
pub fn is_sensor_combination(key: &str) -> bool {
    if key == "all" {
        return true;
    }
    let mut rest = key;
    while !rest.is_empty() {
        let Some(tail) = ["rgb_fault", "no_dvs", "no_radar"]
            .iter()
            .find_map(|t| rest.strip_prefix(t))
        else {
            return false;
        };
        rest = tail.strip_prefix('_').unwrap_or(tail);
        if tail.starts_with('_') && rest.is_empty() {
            return false;
        }
    }
    true
}

/// Our relative gains beside the paper's five (DESIGN.md §8).
pub fn gain_comparisons(r: &Results) -> Vec<GainComparison> {
    let fusion = r.fusion_model.as_str();
    let mut out = Vec::new();

    let combos: Vec<&String> = r
        .peak_f1
        .get("saul")
        .map(|s| {
            s.keys()
                .filter(|k| is_sensor_combination(k) && r.mean_f1("blackin", k).is_some())
                .collect()
        })
        .unwrap_or_default();
    let gains: Vec<f64> = combos
        .iter()
        .filter_map(|k| relative_gain_pct(r.mean_f1("saul", k)?, r.mean_f1("blackin", k)?))
        .collect();
    let avg = (!gains.is_empty() && gains.len() == combos.len())
        .then(|| gains.iter().sum::<f64>() / gains.len() as f64);
    let names: Vec<&str> = combos.iter().map(|s| s.as_str()).collect();
    out.push(compare(
        format!(
            "SAUL vs BlackIn, mean over sensor combinations ({})",
            if names.is_empty() {
                "none measured".to_owned()
            } else {
                names.join(", ")
            }
        ),
        "SAUL",
        "BlackIn",
        avg,
        15.0,
    ));
    let pair = |a: &str, sa: &str, b: &str, sb: &str| {
        relative_gain_pct(r.mean_f1(a, sa)?, r.mean_f1(b, sb)?)
    };
    out.push(compare(
        "SAUL vs BlackIn under RGB fault".to_owned(),
        "SAUL",
        "BlackIn",
        pair("saul", "rgb_fault", "blackin", "rgb_fault"),
        17.0,
    ));
    for (other, paper, what) in [
        ("early_fusion", 21.0, "cross-fusion vs early fusion"),
        ("rgb_only", 21.0, "fusion vs RGB only"),
        ("dvs_only", 37.0, "fusion vs DVS only"),
    ] {
        out.push(compare(
            format!(
                "{what} ({} vs {}, all sensors)",
                display_model(fusion),
                display_model(other)
            ),
            &display_model(fusion),
            &display_model(other),
            pair(fusion, "all", other, "all"),
            paper,
        ));
    }
    out
}

fn compare(what: String, a: &str, b: &str, ours: Option<f64>, paper: f64) -> GainComparison {
    let (kind, verdict) = match ours {
        None => (
            "not measured",
            format!("not measured: a peak F1 of {a} or {b} is missing (or {b}'s is 0)."),
        ),
        Some(g) if g <= 0.0 => (
            "opposite sign",
            format!(
                "here {a} does not beat {b} ({}), where the paper reports {}.",
                pct(g),
                pct0(paper)
            ),
        ),
        Some(g) if g < 0.5 * paper => (
            "smaller",
            format!(
                "{a} beats {b} by {}, less than half the paper's {}.",
                pct(g),
                pct0(paper)
            ),
        ),
        Some(g) if g > 2.0 * paper => (
            "larger",
            format!(
                "{a} beats {b} by {}, more than twice the paper's {}.",
                pct(g),
                pct0(paper)
            ),
        ),
        Some(g) => (
            "agrees",
            format!(
                "{a} beats {b} by {}, as the paper's {}.",
                pct(g),
                pct0(paper)
            ),
        ),
    };
    GainComparison {
        what,
        kind,
        ours_pct: ours,
        paper_pct: paper,
        verdict,
    }
}

fn pct(g: f64) -> String {
    format!("{g:+.1} %")
}

fn pct0(g: f64) -> String {
    format!("{g:+.0} %")
}

/// Display name of a model key.
pub fn display_model(key: &str) -> String {
    match key {
        "blackin" => "BlackIn".to_owned(),
        "saul" => "SAUL".to_owned(),
        "early_fusion" => "Early fusion".to_owned(),
        "rgb_only" => "RGB only".to_owned(),
        "dvs_only" => "DVS only".to_owned(),
        other => other.replace('_', " "),
    }
}

/// Display name of a sensor-set key.
pub fn display_sensors(key: &str) -> String {
    match key {
        "all" => "All sensors".to_owned(),
        "rgb_fault" => "RGB fault".to_owned(),
        "no_dvs" => "No DVS".to_owned(),
        "no_radar" => "No radar".to_owned(),
        "rgb_fault_no_radar" => "RGB fault + no radar".to_owned(),
        "rgb_fault_no_dvs" => "RGB fault + no DVS".to_owned(),
        "no_dvs_no_radar" => "No DVS + no radar".to_owned(),
        "rgb_frozen" => "RGB frozen".to_owned(),
        "low_light" => "Low light".to_owned(),
        "lens_dirt" => "Lens dirt".to_owned(),
        other => other.replace('_', " "),
    }
}

/// Keys in the order of `known`, then the rest alphabetically.
fn ordered<'a>(keys: impl IntoIterator<Item = &'a String>, known: &[&str]) -> Vec<String> {
    let mut keys: Vec<String> = keys.into_iter().cloned().collect();
    keys.sort();
    keys.dedup();
    keys.sort_by_key(|k| known.iter().position(|n| n == k).unwrap_or(known.len()));
    keys
}

/// "0.812 ± 0.031 (n=3)", or "0.812 (n=1)" where a std is undefined.
fn cell(m: &MeanStd) -> String {
    if m.n > 1 {
        format!("{:.3} ± {:.3} (n={})", m.mean, m.std, m.n)
    } else {
        format!("{:.3} (n={})", m.mean, m.n)
    }
}

fn table_md(out: &mut String, t: &Table<MeanStd>) {
    let models = ordered(t.keys(), &MODELS);
    let sensors = ordered(t.values().flat_map(|s| s.keys()), &SENSOR_SETS);
    out.push_str("| Model |");
    for s in &sensors {
        let _ = write!(out, " {} |", display_sensors(s));
    }
    out.push_str("\n|---|");
    out.push_str(&"---|".repeat(sensors.len()));
    out.push('\n');
    for m in &models {
        let _ = write!(out, "| {} |", display_model(m));
        for s in &sensors {
            match t.get(m).and_then(|row| row.get(s)) {
                Some(v) => {
                    let _ = write!(out, " {} |", cell(v));
                }
                None => out.push_str(" – |"),
            }
        }
        out.push('\n');
    }
}

/// Plots the PR figures of the paper's Figs. 6–7 into `dir`; returns (file stem, title, labels).
fn write_plots(dir: &Path, r: &Results) -> Result<Vec<(String, String, Labels)>, EvalError> {
    let sensors = ordered(r.runs.iter().map(|x| &x.sensors), &SENSOR_SETS);
    let fusion = r.fusion_model.as_str();
    // (model, sensors, colour, dashed) per curve.
    type Wanted<'a> = Vec<(&'a str, &'a str, usize, bool)>;
    let figures: [(&str, String, Wanted<'_>); 2] = [
        (
            "pr_curriculum",
            "SAUL vs BlackIn under sensor ablation (IoU 0.5)".to_owned(),
            ["saul", "blackin"]
                .iter()
                .flat_map(|m| {
                    sensors
                        .iter()
                        .enumerate()
                        .map(move |(i, s)| (*m, s.as_str(), i, *m == "blackin"))
                })
                .collect(),
        ),
        (
            "pr_architecture",
            "Cross-fusion vs early fusion and single modalities (IoU 0.5)".to_owned(),
            [fusion, "early_fusion", "rgb_only", "dvs_only"]
                .iter()
                .enumerate()
                .map(|(i, m)| (*m, "all", i, false))
                .collect(),
        ),
    ];
    let style = PlotStyle::default();
    let mut written = Vec::new();
    for (stem, title, wanted) in figures {
        let labels: Vec<(String, &RunResult, usize, bool)> = wanted
            .iter()
            .filter_map(|&(m, s, colour, dashed)| {
                let run = r.curve(m, s)?;
                let label = format!(
                    "{}, {}, seed {}",
                    display_model(m),
                    display_sensors(s),
                    run.seed
                );
                Some((label, run, colour, dashed))
            })
            .collect();
        if labels.is_empty() {
            continue;
        }
        let curves: Vec<PlotCurve<'_>> = labels
            .iter()
            .map(|(l, run, colour, dashed)| PlotCurve {
                label: l,
                curve: &run.curve,
                colour: *colour,
                dashed: *dashed,
            })
            .collect();
        let drawn = plot_pr_curves_png_svg(&dir.join(stem), &title, &curves, &style)?;
        written.push((stem.to_owned(), title, drawn));
    }
    Ok(written)
}

/// Writes `dir/results.json`, the PR plots (`pr_curriculum`, `pr_architecture`, PNG and SVG) and
/// `dir/report.md`; creates `dir` if needed. Returns the paths written.
pub fn write_report(dir: &Path, r: &Results) -> Result<Vec<PathBuf>, EvalError> {
    fs::create_dir_all(dir).map_err(|source| EvalError::Io {
        path: dir.to_owned(),
        source,
    })?;
    let mut files = Vec::new();
    let json = dir.join(RESULTS_JSON);
    r.save_json(&json)?;
    files.push(json);
    let plots = write_plots(dir, r)?;
    for (stem, ..) in &plots {
        files.push(dir.join(format!("{stem}.png")));
        files.push(dir.join(format!("{stem}.svg")));
    }
    let md = dir.join(REPORT_MD);
    fs::write(&md, render_markdown(r, &plots)).map_err(|source| EvalError::Io {
        path: md.clone(),
        source,
    })?;
    files.push(md);
    Ok(files)
}

/// The text of report.md (plots as returned by the plotting step).
fn render_markdown(r: &Results, plots: &[(String, String, Labels)]) -> String {
    let mut o = String::new();
    o.push_str("# uavsafe experiment report\n\n");
    let seeds: std::collections::BTreeSet<u64> = r.runs.iter().map(|x| x.seed).collect();
    let _ = writeln!(
        o,
        "Wall time {:.1} s; {} runs (model × sensor set × seed), seeds {:?}; results in [{RESULTS_JSON}]({RESULTS_JSON}).\n",
        r.wall_s,
        r.runs.len(),
        seeds
    );
    for n in &r.notes {
        let _ = writeln!(o, "- {n}");
    }
    if !r.notes.is_empty() {
        o.push('\n');
    }
    if !r.deviations.is_empty() {
        o.push_str("## Deviations from the paper's protocol\n\n");
        for d in &r.deviations {
            let _ = writeln!(o, "- {d}");
        }
        o.push('\n');
    }
    o.push_str("## Test-time sensor sets and faults\n\n");
    o.push_str(
        "A sensor combination (all sensors, RGB fault, no DVS, no radar and their pairs) zeroes the \
         channels of the failed sensors, as modality dropout did in training. The other columns are \
         faults that are not zeros:\n\n",
    );
    if r.conditions.is_empty() {
        o.push_str("- none were evaluated in this experiment.\n");
    }
    for (key, what) in &r.conditions {
        let _ = writeln!(o, "- {}: {what}", display_sensors(key));
    }
    o.push('\n');
    o.push_str("## Peak F1\n\n");
    o.push_str(
        "Peak F1 of the precision–recall curve at IoU 0.5 (presence threshold swept over every score), \
         over the test frames of all folds pooled; mean ± sample standard deviation over n seeds.\n\n",
    );
    table_md(&mut o, &r.peak_f1);
    if let Some(prior) = r.prior_peak_f1 {
        let _ = writeln!(
            o,
            "\nFloor: a detector that ignores its input, calling every test frame present with the \
             mean box of the training frames, reaches a peak F1 of {prior:.3} on the same frames. \
             A model near that figure has learned little about where the person is; differences \
             between models smaller than their standard deviations are not findings."
        );
    }
    o.push_str("\n## Average precision\n\n");
    o.push_str("All-point interpolated AP (VOC 2010+) of the same pooled curves; mean ± std over n seeds.\n\n");
    table_md(&mut o, &r.ap);
    if !r.fold_peak_f1.is_empty() {
        o.push_str("\n## Peak F1 per fold\n\n");
        o.push_str("Each fold's own peak F1; mean ± std over every (seed, fold).\n\n");
        table_md(&mut o, &r.fold_peak_f1);
    }
    o.push_str("\n## Relative gains beside the paper's\n\n");
    let _ = writeln!(
        o,
        "Gain of A over B = 100·(F1_A − F1_B)/F1_B on the mean peak F1. Cross-fusion is the {} model; \
         single-modality models are read at \"all sensors\". A gain \"agrees\" when it has the paper's \
         sign and lies within a factor of two of it.\n",
        display_model(&r.fusion_model)
    );
    o.push_str("| Comparison | Ours | Paper | |\n|---|---|---|---|\n");
    let comparisons = gain_comparisons(r);
    for g in &comparisons {
        let _ = writeln!(
            o,
            "| {} | {} | {} | {} |",
            g.what,
            g.ours_pct.map_or_else(|| "–".to_owned(), pct),
            pct0(g.paper_pct),
            g.kind
        );
    }
    o.push('\n');
    for g in comparisons.iter().filter(|g| g.kind != "agrees") {
        let _ = writeln!(o, "- {}: {}", g.what, g.verdict);
    }
    if !plots.is_empty() || !r.sample_frames.is_empty() {
        o.push_str("\n## Plots\n\n");
    }
    for (stem, title, labels) in plots {
        let _ = writeln!(
            o,
            "- {title}: [{stem}.png]({stem}.png), [{stem}.svg]({stem}.svg){}\n\n  ![{title}]({stem}.png)\n",
            if *labels == Labels::Omitted {
                " (no font found: drawn without text)"
            } else {
                ""
            }
        );
    }
    for s in &r.sample_frames {
        let _ = writeln!(
            o,
            "- {}: [{}]({})\n\n  ![{}]({})\n",
            s.caption, s.path, s.path, s.caption, s.path
        );
    }
    if !r.stages.is_empty() {
        o.push_str("\n## Time per stage\n\n");
        o.push_str(
            "Wall-clock and CPU (user + system, all threads) seconds; on an unloaded machine with c \
             cores a stage's wall time is about its CPU time / c.\n\n| Stage | Wall s | CPU s |\n|---|---|---|\n",
        );
        for (name, t) in &r.stages {
            let cpu = if t.cpu_s.is_finite() {
                format!("{:.1}", t.cpu_s)
            } else {
                "–".to_owned()
            };
            let _ = writeln!(o, "| {name} | {:.1} | {cpu} |", t.wall_s);
        }
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_cpu_time_is_null_in_json_and_reads_back_as_nan() {
        let t = StageTime {
            wall_s: 2.0,
            cpu_s: f64::NAN,
        };
        let json = serde_json::to_string(&t).unwrap();
        assert_eq!(json, r#"{"wall_s":2.0,"cpu_s":null}"#);
        let back: StageTime = serde_json::from_str(&json).unwrap();
        assert!(back.cpu_s.is_nan() && back.wall_s == 2.0);
    }
}
