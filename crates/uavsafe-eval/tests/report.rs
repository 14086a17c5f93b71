//! results.json, report.md and the plots, on hand-made results.

use std::collections::BTreeMap;
use std::path::Path;

use uavsafe_eval::bootstrap::{Contrast, SampleSize};
use uavsafe_eval::plot::{
    GridStyle, Labels, PREDICTED_COLOUR, PlotCurve, PlotStyle, TRUTH_COLOUR, font_available,
    plot_pr_curves, write_sample_frame,
};
use uavsafe_eval::report::{PrFigure, Table};
use uavsafe_eval::{
    BootstrapConfig, Claim, FoldData, Interim, MeanStd, PrCurve, Prediction, Results, RunResult,
    StageTime, Truth, Verdict, Vocabulary, evaluate_folds, write_report,
};

/// The paper's names, as uavsafe-experiment gives them (this crate knows none of its own).
fn names() -> Vocabulary {
    let pairs = |v: &[(&str, &str)]| -> Vec<(String, String)> {
        v.iter()
            .map(|&(k, n)| (k.to_owned(), n.to_owned()))
            .collect()
    };
    Vocabulary {
        models: pairs(&[
            ("blackin", "BlackIn"),
            ("saul", "SAUL"),
            ("early_fusion", "Early fusion"),
            ("rgb_only", "RGB only"),
            ("dvs_only", "DVS only"),
        ]),
        sensors: pairs(&[
            ("all", "All sensors"),
            ("rgb_fault", "RGB fault"),
            ("no_dvs", "No DVS"),
            ("no_radar", "No radar"),
            ("rgb_fault_no_radar", "RGB fault + no radar"),
            ("rgb_fault_no_dvs", "RGB fault + no DVS"),
            ("no_dvs_no_radar", "No DVS + no radar"),
            ("rgb_frozen", "RGB frozen"),
            ("low_light", "Low light"),
            ("lens_dirt", "Lens dirt"),
        ]),
    }
}

const B: [f32; 4] = [0.2, 0.1, 0.5, 0.9];

fn ms(mean: f64, std: f64, n: usize) -> MeanStd {
    MeanStd { mean, std, n }
}

fn table(rows: &[(&str, &str, MeanStd)]) -> Table<MeanStd> {
    let mut t: Table<MeanStd> = BTreeMap::new();
    for (m, s, v) in rows {
        t.entry(m.to_string())
            .or_default()
            .insert(s.to_string(), *v);
    }
    t
}

/// A claim judged on an interval (A − B) of `ci`, relative interval `rel`.
fn claim(name: &str, paper: f64, a: f64, b: f64, ci: [f64; 2], rel: Option<[f64; 2]>) -> Claim {
    let sample = SampleSize {
        seeds: 3,
        test_frames: 600,
        recordings: 1,
        blocks: 20,
        block_frames: 30,
        resamples: 2000,
    };
    let c = Contrast {
        a,
        b,
        diff: a - b,
        ci,
        rel_pct: Some(100.0 * (a - b) / b),
        ci_rel_pct: rel,
    };
    Claim::new(name, &format!("{name} in words"), paper, &c, &sample)
}

/// SAUL beats BlackIn by exactly +15 % (all) and +17 % (RGB fault); early fusion beats
/// cross-fusion; RGB only is 21 % below; DVS only is missing. Claims: one of each verdict.
fn hand_made() -> Results {
    let f1 = table(&[
        ("saul", "all", ms(0.69, 0.02, 3)),
        ("blackin", "all", ms(0.60, 0.01, 3)),
        ("saul", "rgb_fault", ms(0.585, 0.03, 3)),
        ("blackin", "rgb_fault", ms(0.50, 0.0, 1)),
        ("early_fusion", "all", ms(0.75, 0.05, 3)),
        ("rgb_only", "all", ms(0.57, 0.04, 3)),
        ("saul", "low_light", ms(0.40, 0.04, 3)),
    ]);
    Results {
        wall_s: 12.5,
        ap: f1.clone(),
        peak_f1: f1,
        peak_f1_ci95: BTreeMap::from([(
            "blackin".to_owned(),
            BTreeMap::from([("all".to_owned(), [0.57, 0.63])]),
        )]),
        claims: vec![
            claim("gain", 15.0, 0.69, 0.60, [0.02, 0.16], Some([3.0, 27.0])),
            claim("loss", 21.0, 0.69, 0.75, [-0.1, -0.02], Some([-13.0, -3.0])),
            claim(
                "unclear",
                37.0,
                0.61,
                0.60,
                [-0.05, 0.07],
                Some([-8.0, 12.0]),
            ),
        ],
        bootstrap: Some(BootstrapConfig::default()),
        figures: Vec::new(),
        fold_peak_f1: BTreeMap::new(),
        localised: BTreeMap::new(),
        localised_by_height: BTreeMap::new(),
        runs: Vec::new(),
        sample_frames: Vec::new(),
        notes: vec!["preset quick".to_owned()],
        learning_curves: None,
        deviations: vec!["4 + 2 epochs instead of the paper's 300 + 40.".to_owned()],
        conditions: BTreeMap::from([(
            "low_light".to_owned(),
            "scene illumination × 0.1".to_owned(),
        )]),
        stages: BTreeMap::from([
            (
                "simulate".to_owned(),
                StageTime {
                    wall_s: 80.0,
                    cpu_s: 150.5,
                },
            ),
            (
                "train".to_owned(),
                StageTime {
                    wall_s: 900.0,
                    cpu_s: 1530.31,
                },
            ),
        ]),
        prior_peak_f1: Some(0.125),
        interim: None,
    }
}

#[test]
fn report_md_holds_the_paper_form_table_and_gain_rows() {
    let dir = tempfile::tempdir().unwrap();
    let files = write_report(dir.path(), &hand_made(), &names()).unwrap();
    let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(files.iter().any(|f| f.ends_with("report.md")));
    // Column order: the paper's sensor sets first, conditions after.
    assert!(
        md.contains("| Model | All sensors | RGB fault | Low light |\n|---|---|---|---|\n"),
        "{md}"
    );
    assert!(
        md.contains("| SAUL | 0.690 ± 0.020 (n=3) | 0.585 ± 0.030 (n=3) | 0.400 ± 0.040 (n=3) |\n")
    );
    assert!(md.contains("| Early fusion | 0.750 ± 0.050 (n=3) | – | – |\n"));
    assert!(
        md.contains("reaches a peak F1 of 0.125 on the same frames"),
        "{md}"
    );
    // Rows in model order.
    let pos = |s: &str| md.find(s).unwrap();
    assert!(pos("| BlackIn |") < pos("| SAUL |") && pos("| SAUL |") < pos("| Early fusion |"));
    // The claims: verdict by where the interval lies against 0, on the paper's side.
    let h = hand_made();
    let verdicts: Vec<Verdict> = h.claims.iter().map(|c| c.verdict).collect();
    assert_eq!(
        verdicts,
        [
            Verdict::Reproduced,
            Verdict::Contradicted,
            Verdict::Inconclusive
        ]
    );
    assert!(
        md.contains("| gain | gain in words | +0.090 [+0.020, +0.160] | +15.0 % [+3.0, +27.0] % | +15 % | **reproduced** |"),
        "{md}"
    );
    assert!(md.contains("| **contradicted** |") && md.contains("| **inconclusive** |"));
    assert!(md.contains("the paper's +15 % lies inside our relative interval"));
    assert!(md.contains("the paper's +21 % lies outside our relative interval"));
    assert!(
        md.contains("2000 bootstrap resamples") && md.contains("blocks of 30 consecutive frames")
    );
    // The old average of per-combination ratios is gone.
    assert!(!md.contains("Relative gains") && !md.contains("mean over sensor combinations ("));
    // A cell with an interval shows it; one without does not.
    assert!(
        md.contains("| BlackIn | 0.600 ± 0.010 (n=3) [0.570, 0.630] | 0.500 (n=1) | – |\n"),
        "{md}"
    );
    assert!(md.contains("- preset quick"));
    assert!(md.contains(
        "## Deviations from the paper's protocol\n\n- 4 + 2 epochs instead of the paper's 300 + 40.\n"
    ));
    assert!(
        md.contains("- Low light: scene illumination × 0.1\n"),
        "{md}"
    );
    assert!(
        md.contains("| simulate | 80.0 | 150.5 |\n| train | 900.0 | 1530.3 |\n"),
        "{md}"
    );
    // results.json round-trips.
    let back = Results::load_json(&dir.path().join("results.json")).unwrap();
    assert_eq!(back, hand_made());
}

#[test]
fn an_interim_report_says_so_and_names_its_folds() {
    let dir = tempfile::tempdir().unwrap();
    let whole = hand_made();
    write_report(dir.path(), &whole, &names()).unwrap();
    let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(md.starts_with("# uavsafe experiment report\n") && !md.contains("Interim"));
    let json = std::fs::read_to_string(dir.path().join("results.json")).unwrap();
    assert!(
        !json.contains("interim"),
        "a whole report has no interim field"
    );

    let mut part = hand_made();
    part.interim = Some(Interim {
        folds_done: vec!["fold-1".into(), "fold-2".into()],
        folds_total: 5,
    });
    write_report(dir.path(), &part, &names()).unwrap();
    let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(
        md.starts_with("# uavsafe experiment report (interim: 2 of 5 folds)\n"),
        "{md}"
    );
    assert!(md.contains("test frames of fold-1, fold-2 only"), "{md}");
    let back = Results::load_json(&dir.path().join("results.json")).unwrap();
    assert_eq!(back.interim, part.interim);
}

#[test]
fn thin_evidence_is_said_in_the_report() {
    let mut r = hand_made();
    let mut c = claim("thin", 15.0, 0.7, 0.6, [0.01, 0.2], None);
    (c.seeds, c.blocks) = (1, 4);
    r.claims = vec![c];
    let dir = tempfile::tempdir().unwrap();
    write_report(dir.path(), &r, &names()).unwrap();
    let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(md.contains("With one seed, seed-to-seed variation is not in the interval."));
    assert!(md.contains("Only 4 blocks"), "{md}");
    assert!(md.contains("interval undefined"), "{md}");
}

fn frames(scores: &[(f32, bool)]) -> (Vec<Prediction>, Vec<Truth>) {
    scores
        .iter()
        .map(|&(score, present)| (Prediction { score, bbox: B }, Truth { present, bbox: B }))
        .unzip()
}

fn run(model: &str, sensors: &str, seed: u64, a: &[(f32, bool)], b: &[(f32, bool)]) -> RunResult {
    let (pa, ta) = frames(a);
    let (pb, tb) = frames(b);
    let ev = evaluate_folds(&[
        FoldData {
            name: "aisle",
            predictions: &pa,
            truths: &ta,
        },
        FoldData {
            name: "shelves",
            predictions: &pb,
            truths: &tb,
        },
    ])
    .unwrap();
    RunResult::new(model, sensors, seed, &ev)
}

fn assert_png(path: &Path, size: (u32, u32)) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", path.display());
    let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png).unwrap();
    assert_eq!((img.width(), img.height()), size);
}

#[test]
fn runs_aggregate_over_seeds_and_folds_and_plots_are_valid() {
    let perfect = [(0.9, true), (0.8, true), (0.1, false)];
    let half = [(0.9, false), (0.8, true)]; // peak F1 2/3
    let runs = vec![
        run("saul", "all", 1, &perfect, &perfect),
        run("saul", "all", 2, &perfect, &half),
        run("blackin", "all", 1, &half, &half),
        run("blackin", "rgb_fault", 1, &half, &perfect),
        run("early_fusion", "all", 1, &perfect, &half),
    ];
    let r = Results::from_runs(3.0, runs).unwrap();
    let saul = r.peak_f1["saul"]["all"];
    assert_eq!(saul.n, 2);
    assert_eq!(r.fold_peak_f1["saul"]["all"].n, 4);
    let fold_mean = r.fold_peak_f1["saul"]["all"].mean;
    assert!((fold_mean - (3.0 + 2.0 / 3.0) / 4.0).abs() < 1e-12);
    assert_eq!(r.peak_f1["blackin"]["all"], ms(2.0 / 3.0, 0.0, 1));
    // Pooled over folds for seed 2: P.9 P.8 A.1 + A.9 P.8: at 0.8: TP 3, FP 1 → F1 6/7.
    let s2 = 6.0 / 7.0;
    assert!((saul.mean - (1.0 + s2) / 2.0).abs() < 1e-12);
    let expected_std = ((1.0 - s2) * (1.0 - s2) / 2.0).sqrt();
    assert!((saul.std - expected_std).abs() < 1e-12);
    // Every person frame of these runs has its true box: all localised, whatever the scores.
    assert_eq!(r.localised["saul"]["all"], ms(1.0, 0.0, 2));

    // No figures asked for: one grid of every model in every sensor set.
    let dir = tempfile::tempdir().unwrap();
    let files = write_report(dir.path(), &r, &names()).unwrap();
    assert_eq!(
        Results::load_json(&dir.path().join("results.json")).unwrap(),
        r
    );
    assert_grid(
        &dir.path().join("pr_sensor_sets"),
        2,
        &["SAUL", "BlackIn", "Early fusion"],
    );
    assert!(files.iter().any(|f| f.ends_with("pr_sensor_sets.svg")));
    let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(md.contains("## Localisation"), "{md}");
    assert!(
        md.contains("All sensors, by the labelled box's height"),
        "{md}"
    );
    assert!(
        md.contains("[pr_sensor_sets.png](pr_sensor_sets.png)"),
        "{md}"
    );
    assert!(
        md.contains("![Precision–recall per sensor set (IoU 0.5, 2 seeds)](pr_sensor_sets.png)"),
        "{md}"
    );

    // Figures asked for: only their models; a model keeps its colour across figures.
    let mut r = r;
    r.figures = vec![
        PrFigure {
            stem: "curricula".into(),
            title: "Curricula".into(),
            models: vec!["blackin".into(), "saul".into()],
            sensors: Vec::new(),
        },
        PrFigure {
            stem: "all_sensors".into(),
            title: "Architectures".into(),
            models: vec!["saul".into(), "early_fusion".into(), "no_such_model".into()],
            sensors: vec!["all".into()],
        },
    ];
    let dir = tempfile::tempdir().unwrap();
    write_report(dir.path(), &r, &names()).unwrap();
    assert_grid(&dir.path().join("curricula"), 2, &["SAUL", "BlackIn"]);
    assert_grid(
        &dir.path().join("all_sensors"),
        1,
        &["SAUL", "Early fusion"],
    );
    let svg = std::fs::read_to_string(dir.path().join("curricula.svg")).unwrap();
    assert!(!svg.contains("Early fusion"));
    // SAUL is tab10 colour 1 (orange, second of the runs' models in report order) in both.
    for stem in ["curricula", "all_sensors"] {
        let svg = std::fs::read_to_string(dir.path().join(format!("{stem}.svg"))).unwrap();
        assert!(svg.contains("#FF7F0E"), "{stem}");
    }
    if let Ok(keep) = std::env::var("UAVSAFE_EVAL_KEEP") {
        write_report(Path::new(&keep), &r, &names()).unwrap();
    }
}

/// A grid figure `<stem>.png|svg` of `panels` panels: a valid PNG as wide as the panels, an SVG
/// with a band (polygon) and a line (polyline) per curve and, where a font exists, the legend.
fn assert_grid(stem: &Path, panels: usize, legend: &[&str]) {
    let png = stem.with_extension("png");
    let bytes = std::fs::read(&png).unwrap();
    let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png).unwrap();
    let cols = uavsafe_eval::plot::grid_columns(panels) as u32;
    assert_eq!(
        img.width(),
        cols * GridStyle::default().panel_size.0,
        "{}",
        png.display()
    );
    let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(svg.matches("<polygon").count() >= panels, "bands drawn");
    assert!(
        svg.matches("<polyline").count() >= panels,
        "median lines drawn"
    );
    if font_available("sans-serif") {
        assert!(svg.contains("Recall") && svg.contains("Precision"));
        for l in legend {
            assert!(svg.contains(l), "legend names {l}");
        }
        assert!(
            svg.contains("All sensors"),
            "panel titled by its sensor set"
        );
    }
}

#[test]
fn a_missing_font_still_gives_a_plot() {
    let (p, t) = frames(&[(0.9, true), (0.4, false)]);
    let c = PrCurve::compute("x", &p, &t).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nofont.png");
    let style = PlotStyle {
        size: (320, 240),
        font_family: "uavsafe-no-such-font-family".to_owned(),
        text: true,
    };
    let curves = [PlotCurve {
        label: "x",
        curve: &c,
        colour: 0,
        dashed: true,
    }];
    let labels = plot_pr_curves(&path, "t", &curves, &style).unwrap();
    assert_eq!(
        labels == Labels::Drawn,
        font_available("uavsafe-no-such-font-family")
    );
    assert_png(&path, (320, 240));
    // Text switched off: the no-font path, whatever fonts this machine has.
    let svg = dir.path().join("notext.svg");
    let style = PlotStyle {
        text: false,
        ..style
    };
    assert_eq!(
        plot_pr_curves(&svg, "title", &curves, &style).unwrap(),
        Labels::Omitted
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && !text.contains("<text") && text.contains("<polyline"));
    // An unwritable path is an error naming it, not a panic (a missing folder is created, as
    // for every atomic write; a file in the way of the folder is not).
    std::fs::write(dir.path().join("blocker"), b"a file").unwrap();
    let bad = dir.path().join("blocker/sub/p.png");
    let e = plot_pr_curves(&bad, "t", &[], &PlotStyle::default()).unwrap_err();
    assert!(e.to_string().contains("blocker/sub"), "{e}");
}

#[test]
fn sample_frame_has_both_boxes_in_their_colours() {
    let (w, h) = (346_u32, 260_u32);
    let rgb = vec![128_u8; (w * h * 3) as usize];
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sample.png");
    // Truth: x 34.6..173 px, y 26..234 px; prediction: x 86.5..259.5, y 52..208.
    write_sample_frame(
        &path,
        w,
        h,
        &rgb,
        Some([0.25, 0.2, 0.75, 0.8]),
        Some([0.1, 0.1, 0.5, 0.9]),
    )
    .unwrap();
    assert_png(&path, (w, h));
    let img = image::open(&path).unwrap().to_rgb8();
    assert_eq!(img.get_pixel(35, 130).0, TRUTH_COLOUR, "truth left edge");
    assert_eq!(img.get_pixel(100, 26).0, TRUTH_COLOUR, "truth top edge");
    assert_eq!(
        img.get_pixel(260, 130).0,
        PREDICTED_COLOUR,
        "prediction right edge"
    );
    assert_eq!(
        img.get_pixel(200, 208).0,
        PREDICTED_COLOUR,
        "prediction bottom edge"
    );
    assert_eq!(
        img.get_pixel(130, 130).0,
        [128; 3],
        "inside stays untouched"
    );
    assert_eq!(img.get_pixel(5, 5).0, [128; 3]);
    let e = write_sample_frame(&path, w, h, &rgb[1..], None, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("sample.png") && e.contains("269880"), "{e}");
    // A zero-sized image is refused by the encoder with an error, not a panic.
    assert!(
        write_sample_frame(
            &dir.path().join("empty.png"),
            0,
            0,
            &[],
            Some([0.0; 4]),
            None
        )
        .is_err()
    );
}

/// The figures as an experiment draws them: five synthetic detectors of graded skill, three seeds,
/// ten sensor sets. Set UAVSAFE_EVAL_KEEP to a folder to keep them and look at them.
#[test]
fn a_full_grid_of_synthetic_seeds_is_drawn() {
    use rand::{Rng, SeedableRng};
    let models = ["blackin", "saul", "early_fusion", "rgb_only", "dvs_only"];
    let sets = [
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
    let mut runs = Vec::new();
    for (mi, m) in models.iter().enumerate() {
        for (si, s) in sets.iter().enumerate() {
            for seed in 0..3u64 {
                let mut rng =
                    rand_chacha::ChaCha8Rng::seed_from_u64(seed * 1000 + (mi * 10 + si) as u64);
                // Skill 0 = scores unrelated to presence, 1 = present and absent frames apart.
                let skill = (0.95 - 0.12 * mi as f32 - 0.06 * si as f32 + 0.04 * seed as f32)
                    .clamp(0.0, 1.0);
                let (p, t): (Vec<_>, Vec<_>) = (0..400)
                    .map(|_| {
                        let present = rng.random_bool(0.6);
                        let u: f32 = rng.random();
                        let score = (skill * 0.6 * f32::from(u8::from(present))
                            + u * (1.0 - 0.6 * skill))
                            .clamp(0.0, 1.0);
                        let right = rng.random_bool(0.7 + 0.3 * f64::from(skill));
                        let bbox = if right { B } else { [0.6, 0.0, 0.9, 0.2] };
                        (Prediction { score, bbox }, Truth { present, bbox: B })
                    })
                    .unzip();
                let ev = evaluate_folds(&[FoldData {
                    name: "quick",
                    predictions: &p,
                    truths: &t,
                }])
                .unwrap();
                runs.push(RunResult::new(m, s, seed, &ev));
            }
        }
    }
    let mut r = Results::from_runs(1.0, runs).unwrap();
    let keys = |k: &[&str]| k.iter().map(|s| s.to_string()).collect();
    r.figures = vec![
        PrFigure {
            stem: "pr_curriculum".into(),
            title: "SAUL vs BlackIn per sensor set and fault".into(),
            models: keys(&["blackin", "saul"]),
            sensors: Vec::new(),
        },
        PrFigure {
            stem: "pr_architecture".into(),
            title: "Cross-fusion (SAUL) vs early fusion and single modalities".into(),
            models: keys(&["saul", "early_fusion", "rgb_only", "dvs_only"]),
            sensors: Vec::new(),
        },
    ];
    let dir = tempfile::tempdir().unwrap();
    let out = std::env::var("UAVSAFE_EVAL_KEEP").map_or_else(|_| dir.path().to_owned(), Into::into);
    write_report(&out, &r, &names()).unwrap();
    assert_grid(&out.join("pr_curriculum"), sets.len(), &["SAUL", "BlackIn"]);
    assert_grid(
        &out.join("pr_architecture"),
        sets.len(),
        &["SAUL", "RGB only", "DVS only"],
    );
    let svg = std::fs::read_to_string(out.join("pr_architecture.svg")).unwrap();
    for s in ["RGB fault + no radar", "Lens dirt", "Low light"] {
        assert!(
            !font_available("sans-serif") || svg.contains(s),
            "panel {s}"
        );
    }
}
