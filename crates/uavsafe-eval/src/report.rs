//! Experiment results (results.json) and the written report (report.md with PR plots).
//!
//! Peak F1 and AP of a run are those of its pooled curve (the test frames of all folds
//! concatenated); [`Results::peak_f1`] aggregates them over seeds, [`Results::fold_peak_f1`] over
//! every (seed, fold) pair. Intervals ([`Results::peak_f1_ci95`], [`Results::claims`]) come from
//! the paired block bootstrap of [`crate::bootstrap`](mod@crate::bootstrap); which comparisons are claims, and what the
//! PR figures ([`Results::figures`]) show, is the caller's to say.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::aggregate::MeanStd;
use crate::bootstrap::{BootstrapConfig, Claim, Verdict};
use crate::error::EvalError;
use crate::folds::{FoldEvaluation, Summary};
use crate::plot::{BandCurve, GridStyle, Labels, Panel, SeedBand, plot_pr_grid_png_svg};
use crate::pr::PrCurve;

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
    /// Model key (named for the report by a [`Vocabulary`]).
    pub model: String,
    /// Sensor set or condition at test time (named for the report by a [`Vocabulary`]).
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

/// A figure of PR panels: one panel per sensor set, in each one curve per model (the median over
/// seeds, with the seeds' range as a band).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrFigure {
    /// Written as `<stem>.png` and `<stem>.svg` next to the report.
    pub stem: String,
    /// Title.
    pub title: String,
    /// Models drawn, in order; empty = every model of the runs.
    #[serde(default)]
    pub models: Vec<String>,
    /// Sensor sets (and conditions), one panel each, in order; empty = every one of the runs.
    #[serde(default)]
    pub sensors: Vec<String>,
}

/// The figure drawn when [`Results::figures`] is empty: every model in every sensor set.
pub const DEFAULT_FIGURE_STEM: &str = "pr_sensor_sets";

/// Everything an experiment measured; serialised as results.json.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Results {
    /// Wall-clock time of the whole experiment, seconds.
    pub wall_s: f64,
    /// Pooled peak F1 per model and sensor set, over seeds.
    pub peak_f1: Table<MeanStd>,
    /// 95 % interval of each pooled peak F1 (mean over seeds) from the paired block bootstrap.
    #[serde(default)]
    pub peak_f1_ci95: Table<[f64; 2]>,
    /// Published comparisons tested against the bootstrap.
    #[serde(default)]
    pub claims: Vec<Claim>,
    /// How the intervals were resampled; `None` when there are none.
    #[serde(default)]
    pub bootstrap: Option<BootstrapConfig>,
    /// PR figures to draw; empty = one figure of every model in every sensor set.
    #[serde(default)]
    pub figures: Vec<PrFigure>,
    /// Pooled average precision per model and sensor set, over seeds.
    pub ap: Table<MeanStd>,
    /// Per-fold peak F1 per model and sensor set, over every (seed, fold).
    #[serde(default)]
    pub fold_peak_f1: Table<MeanStd>,
    /// Pooled share of person frames boxed at IoU ≥ 0.5 whatever the presence score
    /// ([`crate::PrCurve::localised`]) per model and sensor set, over seeds.
    #[serde(default)]
    pub localised: Table<MeanStd>,
    /// The same per box-height bin ([`crate::HEIGHT_BINS`]): model → `SENSORS/BIN` → over seeds.
    #[serde(default)]
    pub localised_by_height: Table<MeanStd>,
    /// Every run, with per-fold figures and its pooled curve.
    #[serde(default)]
    pub runs: Vec<RunResult>,
    /// Sample frame images to link.
    #[serde(default)]
    pub sample_frames: Vec<SampleFrame>,
    /// Free-form lines added to the report (configuration, caveats).
    #[serde(default)]
    pub notes: Vec<String>,
    /// Learning-curve figure (a PNG next to the report, with an SVG of the same stem), if drawn.
    #[serde(default)]
    pub learning_curves: Option<String>,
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
    /// Set while the experiment has test folds still to do: the figures cover only the folds
    /// listed. `None` (and absent from results.json) once every fold is in.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interim: Option<Interim>,
}

/// Which folds an interim report covers.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Interim {
    /// The folds whose every run has its test predictions, in plan order: all the report reads.
    pub folds_done: Vec<String>,
    /// Folds in the plan.
    pub folds_total: usize,
}

impl Results {
    /// Aggregates runs: mean ± sample std over seeds of pooled peak F1 and AP, and over every
    /// (seed, fold) of per-fold peak F1.
    pub fn from_runs(wall_s: f64, runs: Vec<RunResult>) -> Result<Self, EvalError> {
        type Samples = BTreeMap<(String, String), Vec<f64>>;
        let (mut f1, mut ap, mut fold_f1) = (Samples::new(), Samples::new(), Samples::new());
        let (mut localised, mut by_height) = (Samples::new(), Samples::new());
        for r in &runs {
            let key = (r.model.clone(), r.sensors.clone());
            localised
                .entry(key.clone())
                .or_default()
                .push(r.pooled.localised);
            for b in &r.pooled.by_height {
                if b.positives > 0 {
                    by_height
                        .entry((r.model.clone(), format!("{}/{}", r.sensors, b.bin)))
                        .or_default()
                        .push(b.localised);
                }
            }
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
            peak_f1: table("peak F1", f1)?,
            peak_f1_ci95: Table::new(),
            claims: Vec::new(),
            bootstrap: None,
            figures: Vec::new(),
            ap: table("AP", ap)?,
            fold_peak_f1: table("per-fold peak F1", fold_f1)?,
            localised: table("localised share", localised)?,
            localised_by_height: table("localised share by height", by_height)?,
            runs,
            sample_frames: Vec::new(),
            notes: Vec::new(),
            learning_curves: None,
            deviations: Vec::new(),
            conditions: BTreeMap::new(),
            stages: BTreeMap::new(),
            prior_peak_f1: None,
            interim: None,
        })
    }

    /// Writes results.json.
    pub fn save_json(&self, path: &Path) -> Result<(), EvalError> {
        let text = serde_json::to_string_pretty(self).map_err(|source| EvalError::Json {
            path: path.to_owned(),
            source,
        })?;
        Ok(uavsafe_fs::write_atomic(path, (text + "\n").as_bytes())?)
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
}

fn pct0(g: f64) -> String {
    format!("{g:+.0} %")
}

/// How a report names and orders the caller's models and sensor sets (or conditions): this crate
/// knows none of them, so that renaming one touches the crate that defines it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Vocabulary {
    /// (key, display name) of each model, in report order.
    pub models: Vec<(String, String)>,
    /// (key, display name) of each sensor set or condition, in report order.
    pub sensors: Vec<(String, String)>,
}

impl Vocabulary {
    /// The display name of model `key`; an unknown key is shown with spaces for underscores.
    pub fn model(&self, key: &str) -> String {
        Self::name(&self.models, key)
    }

    /// The display name of sensor set or condition `key` (as [`Vocabulary::model`]).
    pub fn sensors(&self, key: &str) -> String {
        Self::name(&self.sensors, key)
    }

    fn name(names: &[(String, String)], key: &str) -> String {
        names
            .iter()
            .find(|(k, _)| k == key)
            .map_or_else(|| key.replace('_', " "), |(_, n)| n.clone())
    }

    fn model_keys(&self) -> Vec<&str> {
        self.models.iter().map(|(k, _)| k.as_str()).collect()
    }

    fn sensor_keys(&self) -> Vec<&str> {
        self.sensors.iter().map(|(k, _)| k.as_str()).collect()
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

/// The localised share per box-height bin, one table for all sensors and one for an RGB fault
/// (where the runs have them), with the person frames of each bin in the header.
fn by_height_md(out: &mut String, r: &Results, names: &Vocabulary) {
    for set in ["all", "rgb_fault"] {
        let mut t: Table<MeanStd> = Table::new();
        for (m, row) in &r.localised_by_height {
            for (key, v) in row {
                if let Some(bin) = key.strip_prefix(set).and_then(|k| k.strip_prefix('/')) {
                    t.entry(m.clone()).or_default().insert(bin.to_owned(), *v);
                }
            }
        }
        if t.is_empty() {
            continue;
        }
        // Every run of a set sees the same frames: the first one's counts stand for all.
        let count = |bin: &str| {
            r.runs
                .iter()
                .find(|x| x.sensors == set)
                .and_then(|x| x.pooled.by_height.iter().find(|b| b.bin == bin))
                .map_or(0, |b| b.positives)
        };
        let bins = Vocabulary {
            models: names.models.clone(),
            sensors: crate::folds::HEIGHT_BINS
                .iter()
                .map(|&(bin, lo, hi)| {
                    let range = if hi.is_finite() {
                        format!("{lo}–{hi}")
                    } else {
                        format!("≥ {lo}")
                    };
                    (
                        bin.to_owned(),
                        format!("{bin}, h {range} ({} frames)", count(bin)),
                    )
                })
                .collect(),
        };
        let _ = writeln!(
            out,
            "\n{}, by the labelled box's height h as a share of the image's (about 1.6 m / \
             distance for a whole person):\n",
            names.sensors(set)
        );
        table_md(out, &t, &Table::new(), &bins);
    }
}

/// A table of `t`, each cell followed by its interval in `ci` where there is one.
fn table_md(out: &mut String, t: &Table<MeanStd>, ci: &Table<[f64; 2]>, names: &Vocabulary) {
    let models = ordered(t.keys(), &names.model_keys());
    let sensors = ordered(t.values().flat_map(|s| s.keys()), &names.sensor_keys());
    out.push_str("| Model |");
    for s in &sensors {
        let _ = write!(out, " {} |", names.sensors(s));
    }
    out.push_str("\n|---|");
    out.push_str(&"---|".repeat(sensors.len()));
    out.push('\n');
    for m in &models {
        let _ = write!(out, "| {} |", names.model(m));
        for s in &sensors {
            match t.get(m).and_then(|row| row.get(s)) {
                Some(v) => {
                    let _ = write!(out, " {}", cell(v));
                    if let Some([lo, hi]) = ci.get(m).and_then(|row| row.get(s)) {
                        let _ = write!(out, " [{lo:.3}, {hi:.3}]");
                    }
                    out.push_str(" |");
                }
                None => out.push_str(" – |"),
            }
        }
        out.push('\n');
    }
}

/// A model's legend label, its band over seeds and its colour index.
type LabelledBand = (String, SeedBand, usize);

/// Draws each of [`Results::figures`] (or the default figure) into `dir` from the stored curves
/// of the runs; returns (file stem, title, labels) of each figure drawn. A model keeps its colour
/// in every figure.
fn write_plots(
    dir: &Path,
    r: &Results,
    names: &Vocabulary,
) -> Result<Vec<(String, String, Labels)>, EvalError> {
    let all_models = ordered(r.runs.iter().map(|x| &x.model), &names.model_keys());
    let all_sensors = ordered(r.runs.iter().map(|x| &x.sensors), &names.sensor_keys());
    let default = [PrFigure {
        stem: DEFAULT_FIGURE_STEM.to_owned(),
        title: "Precision–recall per sensor set".to_owned(),
        models: Vec::new(),
        sensors: Vec::new(),
    }];
    let figures = if r.figures.is_empty() {
        &default[..]
    } else {
        &r.figures[..]
    };
    let style = GridStyle::default();
    let mut written = Vec::new();
    for fig in figures {
        let pick = |wanted: &[String], all: &[String]| -> Vec<String> {
            if wanted.is_empty() {
                all.to_vec()
            } else {
                wanted.iter().filter(|k| all.contains(k)).cloned().collect()
            }
        };
        let models = pick(&fig.models, &all_models);
        let sensors = pick(&fig.sensors, &all_sensors);
        // (panel title, [(label, band, colour)]) per sensor set that has a run.
        let mut panels: Vec<(String, Vec<LabelledBand>)> = Vec::new();
        for s in &sensors {
            let mut curves = Vec::new();
            for m in &models {
                let seeds: Vec<&PrCurve> = r
                    .runs
                    .iter()
                    .filter(|x| &x.model == m && &x.sensors == s)
                    .map(|x| &x.curve)
                    .collect();
                if seeds.is_empty() {
                    continue;
                }
                let colour = all_models.iter().position(|k| k == m).unwrap_or(0);
                curves.push((names.model(m), SeedBand::of(&seeds), colour));
            }
            if !curves.is_empty() {
                panels.push((names.sensors(s), curves));
            }
        }
        if panels.is_empty() {
            continue;
        }
        let seeds = panels
            .iter()
            .flat_map(|(_, c)| c.iter().map(|(_, b, _)| b.seeds))
            .max()
            .unwrap_or(0);
        let title = format!(
            "{} (IoU 0.5, {seeds} seed{})",
            fig.title,
            if seeds == 1 { "" } else { "s" }
        );
        let drawn_panels: Vec<Panel<'_>> = panels
            .iter()
            .map(|(t, curves)| Panel {
                title: t,
                curves: curves
                    .iter()
                    .map(|(label, band, colour)| BandCurve {
                        label,
                        band,
                        colour: *colour,
                    })
                    .collect(),
            })
            .collect();
        let drawn = plot_pr_grid_png_svg(&dir.join(&fig.stem), &title, &drawn_panels, &style)?;
        written.push((fig.stem.clone(), title, drawn));
    }
    Ok(written)
}

/// Writes `dir/results.json`, the PR figures (PNG and SVG; see [`Results::figures`]) and
/// `dir/report.md`, with the models and sensor sets named and ordered by `names`; creates `dir`
/// if needed. Returns the paths written.
pub fn write_report(
    dir: &Path,
    r: &Results,
    names: &Vocabulary,
) -> Result<Vec<PathBuf>, EvalError> {
    uavsafe_fs::create_dir_all(dir)?;
    let mut files = Vec::new();
    let json = dir.join(RESULTS_JSON);
    r.save_json(&json)?;
    files.push(json);
    let plots = write_plots(dir, r, names)?;
    for (stem, ..) in &plots {
        files.push(dir.join(format!("{stem}.png")));
        files.push(dir.join(format!("{stem}.svg")));
    }
    let md = dir.join(REPORT_MD);
    uavsafe_fs::write_atomic(&md, render_markdown(r, &plots, names).as_bytes())?;
    files.push(md);
    Ok(files)
}

/// "+0.052 [−0.010, +0.110]".
fn signed_interval(v: f64, [lo, hi]: [f64; 2], digits: usize) -> String {
    format!("{v:+.digits$} [{lo:+.digits$}, {hi:+.digits$}]")
}

/// Below this many blocks per resample the frame part of an interval rests on few independent
/// pieces of test data.
const FEW_BLOCKS: usize = 20;

/// The claims table, how its intervals were computed, and one line per claim.
fn claims_md(o: &mut String, r: &Results) {
    if r.claims.is_empty() {
        return;
    }
    o.push_str("\n## Claims: the paper's comparisons\n\n");
    if let Some(b) = &r.bootstrap {
        let _ = writeln!(
            o,
            "Each claim is a paired difference of peak F1 (side A − side B; a side spanning several \
             sensor sets is their mean, and its relative gain is (mean A − mean B) / mean B, not a mean \
             of ratios). Its {:.0} % interval is the percentile interval of {} bootstrap resamples, each \
             drawing the training seeds with replacement and, within every test recording, circular \
             blocks of {} consecutive frames ({:.1} s at 30 FPS) so that correlated neighbouring frames \
             are not counted as independent; both sides see the same resample. A claim is reproduced \
             when its interval excludes 0 on the paper's side, contradicted when it excludes 0 on the \
             other side, inconclusive when it contains 0.\n",
            100.0 * b.level,
            b.resamples,
            b.block_frames,
            b.block_frames as f64 / 30.0
        );
    }
    o.push_str(
        "| Claim | Compared | Δ peak F1 [95 % CI] | Relative [95 % CI] | Paper | Verdict |\n\
         |---|---|---|---|---|---|\n",
    );
    for c in &r.claims {
        let rel = match (c.ours_rel_pct, c.ci95_rel_pct) {
            (Some(v), Some([lo, hi])) => format!("{v:+.1} % [{lo:+.1}, {hi:+.1}] %"),
            (Some(v), None) => format!("{v:+.1} % (interval undefined: B is 0 in a resample)"),
            _ => "– (B is 0)".to_owned(),
        };
        let _ = writeln!(
            o,
            "| {} | {} | {} | {rel} | {} | **{}** |",
            c.name,
            c.what,
            signed_interval(c.ours, c.ci95, 3),
            pct0(c.paper),
            c.verdict.as_str()
        );
    }
    o.push('\n');
    for c in &r.claims {
        let magnitude = match c.paper_in_ci {
            Some(true) => format!(
                "the paper's {} lies inside our relative interval",
                pct0(c.paper)
            ),
            Some(false) => format!(
                "the paper's {} lies outside our relative interval",
                pct0(c.paper)
            ),
            None => format!("the paper reports {}", pct0(c.paper)),
        };
        let what = match c.verdict {
            Verdict::Reproduced => "the sign holds",
            Verdict::Contradicted => "the opposite sign holds",
            Verdict::Inconclusive => "this experiment cannot tell the sign",
        };
        let _ = write!(
            o,
            "- {}: A {:.3} vs B {:.3}; {what}, and {magnitude}. {} seed{}, {} test frames in {} recording{} ({} block{} of {}), {} resamples.",
            c.name,
            c.a_peak_f1,
            c.b_peak_f1,
            c.seeds,
            if c.seeds == 1 { "" } else { "s" },
            c.test_frames,
            c.recordings,
            if c.recordings == 1 { "" } else { "s" },
            c.blocks,
            if c.blocks == 1 { "" } else { "s" },
            c.block_frames,
            c.resamples
        );
        if c.seeds == 1 {
            o.push_str(" With one seed, seed-to-seed variation is not in the interval.");
        }
        if c.blocks < FEW_BLOCKS {
            let _ = write!(
                o,
                " Only {} block{}: the interval understates the test-sampling error; read it as a rough guide.",
                c.blocks,
                if c.blocks == 1 { "" } else { "s" }
            );
        }
        o.push('\n');
    }
}

/// The text of report.md (plots as returned by the plotting step).
fn render_markdown(r: &Results, plots: &[(String, String, Labels)], names: &Vocabulary) -> String {
    let mut o = String::new();
    match &r.interim {
        None => o.push_str("# uavsafe experiment report\n\n"),
        Some(i) => {
            let _ = writeln!(
                o,
                "# uavsafe experiment report (interim: {} of {} folds)\n\n\
                 **Interim.** The experiment has folds still to train: every figure below covers the \
                 test frames of {} only, and its intervals and verdicts are those of fewer test \
                 recordings than the plan's. Running the same command again goes on where it \
                 stopped and replaces this report with the whole one.\n",
                i.folds_done.len(),
                i.folds_total,
                i.folds_done.join(", ")
            );
        }
    }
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
        let _ = writeln!(o, "- {}: {what}", names.sensors(key));
    }
    o.push('\n');
    o.push_str("## Peak F1\n\n");
    o.push_str(
        "Peak F1 of the precision–recall curve at IoU 0.5 (presence threshold swept over every score), \
         over the test frames of all folds pooled; mean ± sample standard deviation over n seeds",
    );
    if r.peak_f1_ci95.is_empty() {
        o.push_str(".\n\n");
    } else {
        o.push_str(
            ", then in brackets the 95 % interval of the mean from the bootstrap described under \
             Claims (seeds and test frames resampled: the std sees only the seeds).\n\n",
        );
    }
    table_md(&mut o, &r.peak_f1, &r.peak_f1_ci95, names);
    if let Some(prior) = r.prior_peak_f1 {
        let _ = writeln!(
            o,
            "\nFloor: a detector that ignores its input, calling every test frame present with the \
             mean box of the training frames, reaches a peak F1 of {prior:.3} on the same frames. \
             A model near that figure has learned little about where the person is; a difference \
             between models is a finding only where its own interval (Claims) excludes 0."
        );
    }
    o.push_str("\n## Average precision\n\n");
    o.push_str("All-point interpolated AP (VOC 2010+) of the same pooled curves; mean ± std over n seeds.\n\n");
    table_md(&mut o, &r.ap, &Table::new(), names);
    if !r.localised.is_empty() {
        o.push_str("\n## Localisation\n\n");
        o.push_str(
            "Share L of the person frames whose box has IoU ≥ 0.5, whatever the presence score: \
             the recall of the same pooled curves at threshold 0, which no threshold exceeds, so \
             peak F1 ≤ 2L / (1 + L) even with a perfect presence head. Where peak F1 is near that \
             bound the box limits it; well below, the presence scores do. Mean ± std over n \
             seeds.\n\n",
        );
        table_md(&mut o, &r.localised, &Table::new(), names);
        by_height_md(&mut o, r, names);
    }
    if !r.fold_peak_f1.is_empty() {
        o.push_str("\n## Peak F1 per fold\n\n");
        o.push_str("Each fold's own peak F1; mean ± std over every (seed, fold).\n\n");
        table_md(&mut o, &r.fold_peak_f1, &Table::new(), names);
    }
    claims_md(&mut o, r);
    if !plots.is_empty() || !r.sample_frames.is_empty() || r.learning_curves.is_some() {
        o.push_str("\n## Plots\n\n");
    }
    if let Some(png) = &r.learning_curves {
        let svg = png.strip_suffix(".png").map(|s| format!("{s}.svg"));
        let _ = writeln!(
            o,
            "- Learning curves, every run (validation metric by epoch; box-phase train and validation loss): [{png}]({png}){}\n\n  ![learning curves]({png})\n",
            svg.map_or(String::new(), |s| format!(", [{s}]({s})"))
        );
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
