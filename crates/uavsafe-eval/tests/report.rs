//! results.json, report.md and the plots, on hand-made results.

use std::collections::BTreeMap;
use std::path::Path;

use uavsafe_eval::plot::{
    Labels, PREDICTED_COLOUR, PlotCurve, PlotStyle, TRUTH_COLOUR, font_available, plot_pr_curves,
    write_sample_frame,
};
use uavsafe_eval::report::Table;
use uavsafe_eval::{
    FoldData, MeanStd, PrCurve, Prediction, Results, RunResult, StageTime, Truth, evaluate_folds,
    write_report,
};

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

/// SAUL beats BlackIn by exactly +15 % (all) and +17 % (RGB fault); early fusion beats
/// cross-fusion; RGB only is 21 % below; DVS only is missing.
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
        fusion_model: "saul".to_owned(),
        ap: f1.clone(),
        peak_f1: f1,
        fold_peak_f1: BTreeMap::new(),
        runs: Vec::new(),
        sample_frames: Vec::new(),
        notes: vec!["preset quick".to_owned()],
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
    }
}

#[test]
fn report_md_holds_the_paper_form_table_and_gain_rows() {
    let dir = tempfile::tempdir().unwrap();
    let files = write_report(dir.path(), &hand_made()).unwrap();
    let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(files.iter().any(|f| f.ends_with("report.md")));
    // Column order: the paper's sensor sets first, conditions after.
    assert!(
        md.contains("| Model | All sensors | RGB fault | Low light |\n|---|---|---|---|\n"),
        "{md}"
    );
    assert!(
        md.contains("| BlackIn | 0.600 ± 0.010 (n=3) | 0.500 (n=1) | – |\n"),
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
    // (+15 % + 17 %) / 2 = +16 %: low light is a condition, not a sensor combination.
    assert!(md.contains(
        "| SAUL vs BlackIn, mean over sensor combinations (all, rgb_fault) | +16.0 % | +15 % | agrees |"
    ), "{md}");
    assert!(md.contains("| SAUL vs BlackIn under RGB fault | +17.0 % | +17 % | agrees |"));
    // 0.69 / 0.75 − 1 = −8 %: the opposite sign is said in plain words.
    assert!(md.contains("| cross-fusion vs early fusion (SAUL vs Early fusion, all sensors) | -8.0 % | +21 % | opposite sign |"));
    assert!(md.contains("- cross-fusion vs early fusion (SAUL vs Early fusion, all sensors): here SAUL does not beat Early fusion (-8.0 %), where the paper reports +21 %."));
    // 0.69 / 0.57 − 1 = +21.05 %.
    assert!(md.contains(
        "| fusion vs RGB only (SAUL vs RGB only, all sensors) | +21.1 % | +21 % | agrees |"
    ));
    assert!(md.contains(
        "| fusion vs DVS only (SAUL vs DVS only, all sensors) | – | +37 % | not measured |"
    ));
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
fn a_smaller_gain_is_named_smaller() {
    let mut r = hand_made();
    r.peak_f1
        .get_mut("saul")
        .unwrap()
        .insert("rgb_fault".into(), ms(0.52, 0.0, 1));
    let dir = tempfile::tempdir().unwrap();
    write_report(dir.path(), &r).unwrap();
    let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(
        md.contains("SAUL beats BlackIn by +4.0 %, less than half the paper's +17 %."),
        "{md}"
    );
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

    let dir = tempfile::tempdir().unwrap();
    let files = write_report(dir.path(), &r).unwrap();
    assert_eq!(
        Results::load_json(&dir.path().join("results.json")).unwrap(),
        r
    );
    if let Ok(keep) = std::env::var("UAVSAFE_EVAL_KEEP") {
        write_report(Path::new(&keep), &r).unwrap();
        let nofont = PlotStyle {
            size: (400, 300),
            font_family: "uavsafe-no-such-font-family".into(),
            text: false,
        };
        let c = [PlotCurve {
            label: "x",
            curve: &r.runs[0].curve,
            colour: 1,
            dashed: false,
        }];
        eprintln!(
            "{:?}",
            plot_pr_curves(&Path::new(&keep).join("nofont.png"), "t", &c, &nofont)
        );
    }
    for stem in ["pr_curriculum", "pr_architecture"] {
        assert_png(&dir.path().join(format!("{stem}.png")), (800, 600));
        let svg = std::fs::read_to_string(dir.path().join(format!("{stem}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("<polyline"), "curves drawn as polylines");
        if font_available("sans-serif") {
            assert!(svg.contains("Recall") && svg.contains("Precision"));
            assert!(
                svg.contains("SAUL, All sensors, seed 1"),
                "legend names the lowest seed"
            );
        }
        assert!(files.iter().any(|f| f.ends_with(format!("{stem}.svg"))));
    }
    let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(md.contains("[pr_curriculum.png](pr_curriculum.png)"));
    assert!(md.contains(
        "![Cross-fusion vs early fusion and single modalities (IoU 0.5)](pr_architecture.png)"
    ));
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
    // An unwritable path is an error naming it, not a panic.
    let bad = dir.path().join("no/such/dir/p.png");
    let e = plot_pr_curves(&bad, "t", &[], &PlotStyle::default()).unwrap_err();
    assert!(e.to_string().contains("no/such/dir"), "{e}");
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
