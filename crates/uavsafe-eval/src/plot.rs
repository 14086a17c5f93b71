//! Plots: precision–recall curves (PNG or SVG, several curves with a legend, as the paper's
//! Figs. 6–7), a grid of PR panels (one per sensor set, one curve per model: the median over
//! seeds with the seeds' range as a translucent band, the legend below the panels) and a sample
//! frame with its predicted and labelled boxes drawn (PNG).
//!
//! Text needs a TrueType font found through fontconfig (Debian: `fonts-dejavu-core`). When the
//! requested font cannot be loaded, plots are still drawn, without any text, and the caller is told
//! so through [`Labels::Omitted`].

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontFamily, FontStyle};

use crate::error::EvalError;
use crate::metrics::BBox;
use crate::pr::PrCurve;

/// Colour of predicted boxes in sample frames (red).
pub const PREDICTED_COLOUR: [u8; 3] = [230, 25, 25];
/// Colour of labelled (true) boxes in sample frames (green).
pub const TRUTH_COLOUR: [u8; 3] = [25, 200, 25];

/// Whether text could be drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Labels {
    /// Title, axis names, tick labels and legend are drawn.
    Drawn,
    /// No font could be loaded: the curves and axes are drawn without text.
    Omitted,
}

/// Line colours of PR curves (the "tab10" palette), picked by [`PlotCurve::colour`].
pub const CURVE_COLOURS: [(u8, u8, u8); 10] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

/// One curve of a PR plot.
#[derive(Clone, Copy, Debug)]
pub struct PlotCurve<'a> {
    /// Legend text.
    pub label: &'a str,
    /// The curve.
    pub curve: &'a PrCurve,
    /// Index into [`CURVE_COLOURS`] (taken modulo its length).
    pub colour: usize,
    /// Dashed instead of solid line.
    pub dashed: bool,
}

/// Layout of a PR plot.
#[derive(Clone, Debug)]
pub struct PlotStyle {
    /// Image size in pixels (PNG) or user units (SVG).
    pub size: (u32, u32),
    /// Font family for all text (a fontconfig name, or "sans-serif", "serif", "monospace").
    pub font_family: String,
    /// Draw text at all; when false, or when the font cannot be loaded, only lines are drawn.
    pub text: bool,
}

impl Default for PlotStyle {
    fn default() -> Self {
        Self {
            size: (800, 600),
            font_family: "sans-serif".to_owned(),
            text: true,
        }
    }
}

/// Whether `family` can be loaded and measured.
pub fn font_available(family: &str) -> bool {
    FontDesc::new(FontFamily::from(family), 14.0, FontStyle::Normal)
        .box_size("Precision 0.5")
        .is_ok()
}

/// Draws precision (y) against recall (x) for each curve, marking each curve's peak F1, to `path`:
/// SVG if it ends in `.svg`, PNG otherwise.
pub fn plot_pr_curves(
    path: &Path,
    title: &str,
    curves: &[PlotCurve<'_>],
    style: &PlotStyle,
) -> Result<Labels, EvalError> {
    let labels = if style.text && font_available(&style.font_family) {
        Labels::Drawn
    } else {
        Labels::Omitted
    };
    let text = (labels == Labels::Drawn).then_some(style.font_family.as_str());
    render_atomic(
        path,
        style.size,
        &PrFigure {
            title,
            curves,
            font: text,
        },
    )?;
    Ok(labels)
}

/// A figure that draws itself on any plotters backend: the SVG one and the bitmap one.
pub(crate) trait Drawing {
    /// Draws the whole figure on `root`.
    fn draw_on<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>;
}

/// Renders `figure` at `size` pixels into `path`, as SVG when its extension is `.svg`, else as the
/// bitmap its extension names, drawn into a temporary of the same extension (the bitmap backend
/// picks the format by it) and published when complete.
pub(crate) fn render_atomic(
    path: &Path,
    size: (u32, u32),
    figure: &impl Drawing,
) -> Result<(), EvalError> {
    let svg = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("svg"));
    uavsafe_fs::write_atomic_with(path, |tmp| {
        let result = if svg {
            let root = SVGBackend::new(tmp, size).into_drawing_area();
            figure
                .draw_on(&root)
                .and_then(|()| root.present())
                .map_err(|e| e.to_string())
        } else {
            let root = BitMapBackend::new(tmp, size).into_drawing_area();
            figure
                .draw_on(&root)
                .and_then(|()| root.present())
                .map_err(|e| e.to_string())
        };
        result.map_err(|message| EvalError::Draw {
            path: path.to_owned(),
            message,
        })
    })?;
    Ok(())
}

/// One PR plot, as [`plot_pr_curves`] draws it.
struct PrFigure<'a> {
    title: &'a str,
    curves: &'a [PlotCurve<'a>],
    font: Option<&'a str>,
}

impl Drawing for PrFigure<'_> {
    fn draw_on<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        draw_pr(root, self.title, self.curves, self.font)
    }
}

impl Drawing for GridLayout<'_, '_> {
    fn draw_on<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        draw_grid(root, self)
    }
}

/// Writes the plot twice, as `<stem>.png` and `<stem>.svg`.
pub fn plot_pr_curves_png_svg(
    stem: &Path,
    title: &str,
    curves: &[PlotCurve<'_>],
    style: &PlotStyle,
) -> Result<Labels, EvalError> {
    plot_pr_curves(&stem.with_extension("png"), title, curves, style)?;
    plot_pr_curves(&stem.with_extension("svg"), title, curves, style)
}

fn draw_pr<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    curves: &[PlotCurve<'_>],
    font: Option<&str>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let mut builder = ChartBuilder::on(root);
    builder.margin(15);
    if let Some(f) = font {
        builder
            .caption(title, (f, 22))
            .x_label_area_size(45)
            .y_label_area_size(55);
    } else {
        builder.x_label_area_size(5).y_label_area_size(5);
    }
    let mut chart = builder.build_cartesian_2d(0.0..1.0_f64, 0.0..1.02_f64)?;
    let mut mesh = chart.configure_mesh();
    if let Some(f) = font {
        mesh.x_desc("Recall")
            .y_desc("Precision")
            .label_style((f, 14))
            .axis_desc_style((f, 16));
    } else {
        mesh.x_labels(0).y_labels(0);
    }
    mesh.draw()?;

    for c in curves {
        let (r, g, b) = CURVE_COLOURS[c.colour % CURVE_COLOURS.len()];
        let colour = RGBColor(r, g, b).to_rgba();
        let line = colour.stroke_width(2);
        let pts: Vec<(f64, f64)> = c
            .curve
            .points
            .iter()
            .map(|p| (p.recall, p.precision))
            .collect();
        let series = if c.dashed {
            chart.draw_series(DashedLineSeries::new(pts, 8, 5, line))?
        } else {
            chart.draw_series(LineSeries::new(pts, line))?
        };
        let peak = c.curve.peak_f1();
        if font.is_some() {
            let dashed = c.dashed;
            series
                .label(format!("{} (peak F1 {:.3})", c.label, peak.f1))
                .legend(move |(x, y)| {
                    let tail = if dashed {
                        vec![(12, 0), (20, 0)]
                    } else {
                        vec![(8, 0), (20, 0)]
                    };
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(0, 0), (8, 0)], line)
                        + PathElement::new(tail, line)
                });
        }
        chart.draw_series(std::iter::once(Circle::new(
            (peak.recall, peak.precision),
            5,
            colour.filled(),
        )))?;
    }
    if let Some(f) = font.filter(|_| !curves.is_empty()) {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerLeft)
            .label_font((f, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
    }
    Ok(())
}

/// Points of the common recall grid the seeds' curves are read on (steps of 0.01).
pub const RECALL_GRID_POINTS: usize = 101;

/// Interpolated precision p̂(r) = max precision over the curve's points with recall ≥ r (the
/// envelope VOC's AP integrates) at each recall of `recall`; 0 where the curve never reaches r
/// (VOC's convention for recall levels a detector never attains).
pub fn precision_envelope(curve: &PrCurve, recall: &[f64]) -> Vec<f64> {
    // Suffix maxima of precision, points in order of non-decreasing recall.
    let mut suffix: Vec<f64> = curve.points.iter().map(|p| p.precision).collect();
    for i in (0..suffix.len().saturating_sub(1)).rev() {
        suffix[i] = suffix[i].max(suffix[i + 1]);
    }
    recall
        .iter()
        .map(|&r| {
            // First point reaching r; recalls are ratios of counts, so allow rounding.
            let i = curve.points.partition_point(|p| p.recall < r - 1e-12);
            suffix.get(i).copied().unwrap_or(0.0)
        })
        .collect()
}

/// One model's PR curves over seeds, read on a common recall grid: the median curve and the
/// seeds' range (min to max), pointwise.
#[derive(Clone, Debug, PartialEq)]
pub struct SeedBand {
    /// Recall grid, 0 to 1.
    pub recall: Vec<f64>,
    /// Median over seeds of the interpolated precision (mean of the middle two for an even count).
    pub median: Vec<f64>,
    /// Lowest seed.
    pub low: Vec<f64>,
    /// Highest seed.
    pub high: Vec<f64>,
    /// Number of curves.
    pub seeds: usize,
}

impl SeedBand {
    /// The band of `curves` on [`RECALL_GRID_POINTS`] recalls from 0 to 1 (all zero for none).
    pub fn of(curves: &[&PrCurve]) -> Self {
        let n = RECALL_GRID_POINTS;
        let recall: Vec<f64> = (0..n).map(|i| i as f64 / (n - 1) as f64).collect();
        let per_seed: Vec<Vec<f64>> = curves
            .iter()
            .map(|c| precision_envelope(c, &recall))
            .collect();
        let (mut median, mut low, mut high) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for i in 0..n {
            let mut v: Vec<f64> = per_seed.iter().map(|s| s[i]).collect();
            if v.is_empty() {
                continue;
            }
            v.sort_by(f64::total_cmp);
            let k = v.len();
            median[i] = if k % 2 == 1 {
                v[k / 2]
            } else {
                (v[k / 2 - 1] + v[k / 2]) / 2.0
            };
            (low[i], high[i]) = (v[0], v[k - 1]);
        }
        Self {
            recall,
            median,
            low,
            high,
            seeds: curves.len(),
        }
    }
}

/// One model's curve in a panel of [`plot_pr_grid`].
#[derive(Clone, Copy, Debug)]
pub struct BandCurve<'a> {
    /// Legend text (the same label in several panels is one legend entry).
    pub label: &'a str,
    /// Median and range over seeds.
    pub band: &'a SeedBand,
    /// Index into [`CURVE_COLOURS`] (taken modulo its length).
    pub colour: usize,
}

/// One panel of [`plot_pr_grid`].
#[derive(Clone, Debug)]
pub struct Panel<'a> {
    /// Panel title (e.g. the sensor set).
    pub title: &'a str,
    /// Its curves, drawn in order.
    pub curves: Vec<BandCurve<'a>>,
}

/// Layout of a grid of PR panels.
#[derive(Clone, Debug)]
pub struct GridStyle {
    /// Size of one panel in pixels (PNG) or user units (SVG); the image is sized to the grid.
    pub panel_size: (u32, u32),
    /// Font family for all text (a fontconfig name, or "sans-serif", "serif", "monospace").
    pub font_family: String,
    /// Draw text at all; when false, or when the font cannot be loaded, only lines are drawn.
    pub text: bool,
}

impl Default for GridStyle {
    fn default() -> Self {
        Self {
            panel_size: (330, 300),
            font_family: "sans-serif".to_owned(),
            text: true,
        }
    }
}

/// Columns of a grid of `panels` panels: as square as a landscape page allows (10 → 5 × 2).
pub fn grid_columns(panels: usize) -> usize {
    match panels {
        0..=3 => panels.max(1),
        4 => 2,
        5 | 6 => 3,
        7 | 8 => 4,
        _ => 5,
    }
}

/// Height of the title strip and of one legend row, pixels.
const GRID_TITLE_H: u32 = 44;
const LEGEND_ROW_H: u32 = 30;

/// Draws `panels` in a grid (see [`grid_columns`]) to `path`, SVG if it ends in `.svg`, PNG
/// otherwise: in each panel precision (y, 0–1) against recall (x, 0–1), each curve its median
/// line over a translucent band of the seeds' range; one legend for all panels below them.
pub fn plot_pr_grid(
    path: &Path,
    title: &str,
    panels: &[Panel<'_>],
    style: &GridStyle,
) -> Result<Labels, EvalError> {
    let labels = if style.text && font_available(&style.font_family) {
        Labels::Drawn
    } else {
        Labels::Omitted
    };
    let font = (labels == Labels::Drawn).then_some(style.font_family.as_str());
    let cols = grid_columns(panels.len());
    let rows = panels.len().div_ceil(cols).max(1);
    let (pw, ph) = style.panel_size;
    let width = pw * cols as u32;
    let legend = legend_entries(panels);
    // Entries per legend row: a swatch of 36 px and about 8 px per character.
    let entry_w = legend
        .iter()
        .map(|(l, _)| 52 + 8 * l.chars().count() as u32)
        .max()
        .unwrap_or(0);
    let per_row = (width / entry_w.max(1)).max(1) as usize;
    let legend_rows = if font.is_some() {
        legend.len().div_ceil(per_row) as u32 + 1
    } else {
        0
    };
    let title_h = if font.is_some() { GRID_TITLE_H } else { 0 };
    let size = (
        width,
        title_h + ph * rows as u32 + LEGEND_ROW_H * legend_rows + 8,
    );
    let layout = GridLayout {
        title,
        panels,
        legend: &legend,
        font,
        rows,
        cols,
        title_h,
        grid_h: ph * rows as u32,
        per_row,
        entry_w,
    };
    render_atomic(path, size, &layout)?;
    Ok(labels)
}

/// Writes the grid twice, as `<stem>.png` and `<stem>.svg`.
pub fn plot_pr_grid_png_svg(
    stem: &Path,
    title: &str,
    panels: &[Panel<'_>],
    style: &GridStyle,
) -> Result<Labels, EvalError> {
    plot_pr_grid(&stem.with_extension("png"), title, panels, style)?;
    plot_pr_grid(&stem.with_extension("svg"), title, panels, style)
}

/// Distinct labels of all panels in order of first appearance, with their colours.
fn legend_entries<'a>(panels: &[Panel<'a>]) -> Vec<(&'a str, usize)> {
    let mut out: Vec<(&str, usize)> = Vec::new();
    for c in panels.iter().flat_map(|p| &p.curves) {
        if !out.iter().any(|(l, _)| *l == c.label) {
            out.push((c.label, c.colour));
        }
    }
    out
}

struct GridLayout<'a, 'b> {
    title: &'a str,
    panels: &'a [Panel<'b>],
    legend: &'a [(&'b str, usize)],
    font: Option<&'a str>,
    rows: usize,
    cols: usize,
    title_h: u32,
    grid_h: u32,
    per_row: usize,
    entry_w: u32,
}

fn rgb(colour: usize) -> RGBColor {
    let (r, g, b) = CURVE_COLOURS[colour % CURVE_COLOURS.len()];
    RGBColor(r, g, b)
}

fn draw_grid<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    l: &GridLayout<'_, '_>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let (top, rest) = root.split_vertically(l.title_h);
    let (grid, legend) = rest.split_vertically(l.grid_h);
    if let Some(f) = l.font {
        let (w, h) = top.dim_in_pixel();
        let style = TextStyle::from((f, 22))
            .pos(Pos::new(HPos::Center, VPos::Center))
            .color(&BLACK);
        top.draw_text(l.title, &style, (w as i32 / 2, h as i32 / 2))?;
    }
    for (panel, area) in l.panels.iter().zip(grid.split_evenly((l.rows, l.cols))) {
        draw_panel(&area, panel, l.font)?;
    }
    let Some(f) = l.font else {
        return Ok(());
    };
    let text = TextStyle::from((f, 15))
        .pos(Pos::new(HPos::Left, VPos::Center))
        .color(&BLACK);
    let row_h = LEGEND_ROW_H as i32;
    let (legend_w, _) = legend.dim_in_pixel();
    let used = l.entry_w as i32 * l.per_row.min(l.legend.len()) as i32;
    let x0 = ((legend_w as i32 - used) / 2).max(8);
    for (i, (label, colour)) in l.legend.iter().enumerate() {
        let x = x0 + (i % l.per_row) as i32 * l.entry_w as i32;
        let y = row_h / 2 + (i / l.per_row) as i32 * row_h;
        let c = rgb(*colour);
        legend.draw(&Rectangle::new(
            [(x, y - 7), (x + 32, y + 7)],
            c.mix(0.2).filled(),
        ))?;
        legend.draw(&PathElement::new(
            vec![(x, y), (x + 32, y)],
            c.stroke_width(2),
        ))?;
        legend.draw_text(label, &text, (x + 40, y))?;
    }
    let note_y = row_h / 2 + l.legend.len().div_ceil(l.per_row) as i32 * row_h;
    let note = TextStyle::from((f, 13))
        .pos(Pos::new(HPos::Center, VPos::Center))
        .color(&RGBColor(90, 90, 90));
    legend.draw_text(
        "Line: median over seeds of the precision at each recall; band: range over seeds (where all reach that recall).",
        &note,
        (legend_w as i32 / 2, note_y),
    )?;
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel<'_>,
    font: Option<&str>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let mut builder = ChartBuilder::on(area);
    builder.margin(8).margin_right(14);
    if let Some(f) = font {
        builder
            .caption(panel.title, (f, 16))
            .x_label_area_size(38)
            .y_label_area_size(46);
    } else {
        builder.x_label_area_size(4).y_label_area_size(4);
    }
    // A hair above 1, so that a curve at precision 1 is not hidden under the frame.
    let mut chart = builder.build_cartesian_2d(0.0..1.0_f64, 0.0..1.015_f64)?;
    let mut mesh = chart.configure_mesh();
    mesh.max_light_lines(1)
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(210, 210, 210));
    let tick = |v: &f64| format!("{v:.1}");
    if let Some(f) = font {
        mesh.x_desc("Recall")
            .y_desc("Precision")
            .x_labels(6)
            .y_labels(6)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .label_style((f, 12))
            .axis_desc_style((f, 13));
    } else {
        mesh.x_labels(0).y_labels(0);
    }
    mesh.draw()?;
    // Bands first, so that every median line lies above every band.
    for c in &panel.curves {
        let b = c.band;
        // Only where every seed reaches the recall (the envelope does not rise with recall, so
        // that is a prefix): past it the band would drop to 0 in a tall strip that hides the
        // other curves, while the median line goes on as far as most seeds do.
        let reached = b.low.iter().take_while(|&&p| p > 0.0).count();
        if reached == 0 {
            continue;
        }
        let mut pts: Vec<(f64, f64)> = (0..reached).map(|i| (b.recall[i], b.low[i])).collect();
        pts.extend((0..reached).rev().map(|i| (b.recall[i], b.high[i])));
        chart.draw_series(std::iter::once(Polygon::new(
            pts,
            rgb(c.colour).mix(0.18).filled(),
        )))?;
    }
    for c in &panel.curves {
        let b = c.band;
        let pts: Vec<(f64, f64)> = (0..b.recall.len())
            .take_while(|&i| b.median[i] > 0.0)
            .map(|i| (b.recall[i], b.median[i]))
            .collect();
        chart.draw_series(LineSeries::new(pts, rgb(c.colour).stroke_width(2)))?;
    }
    // A model that never found the person has no line to draw; say so rather than leave the
    // reader looking for it.
    let missing: Vec<&str> = panel
        .curves
        .iter()
        .filter(|c| c.band.high.get(1).is_none_or(|&p| p == 0.0))
        .map(|c| c.label)
        .collect();
    if let (Some(f), false) = (font, missing.is_empty()) {
        let style = TextStyle::from((f, 12))
            .pos(Pos::new(HPos::Center, VPos::Center))
            .color(&RGBColor(90, 90, 90));
        chart.plotting_area().draw(&Text::new(
            format!("recall 0 (no box at IoU ≥ 0.5): {}", missing.join(", ")),
            (0.5, 0.5),
            style,
        ))?;
    }
    Ok(())
}

/// Writes an RGB image (`width`×`height`, row-major R,G,B bytes) as PNG with the predicted box in
/// [`PREDICTED_COLOUR`] and the labelled box in [`TRUTH_COLOUR`] drawn as outlines (normalised
/// x1,y1,x2,y2; the labelled box is drawn first so the prediction stays visible where they meet).
pub fn write_sample_frame(
    path: &Path,
    width: u32,
    height: u32,
    rgb: &[u8],
    predicted: Option<BBox>,
    truth: Option<BBox>,
) -> Result<(), EvalError> {
    let expected = (width as usize)
        .checked_mul(height as usize)
        .and_then(|n| n.checked_mul(3));
    if expected != Some(rgb.len()) {
        return Err(EvalError::ImageSize {
            path: path.to_owned(),
            width,
            height,
            len: rgb.len(),
            expected: expected.map_or_else(|| "more than usize::MAX".to_owned(), |n| n.to_string()),
        });
    }
    let mut img =
        image::RgbImage::from_raw(width, height, rgb.to_vec()).ok_or_else(|| EvalError::Draw {
            path: path.to_owned(),
            message: "image buffer rejected".to_owned(),
        })?;
    let thickness = (width.min(height) / 130).max(1);
    for (bbox, colour) in [(truth, TRUTH_COLOUR), (predicted, PREDICTED_COLOUR)] {
        if let Some(b) = bbox {
            draw_outline(&mut img, b, thickness, image::Rgb(colour));
        }
    }
    uavsafe_fs::write_atomic_with(path, |tmp| {
        img.save_with_format(tmp, image::ImageFormat::Png)
            .map_err(|e| match e {
                image::ImageError::IoError(source) => EvalError::Io {
                    path: path.to_owned(),
                    source,
                },
                other => EvalError::Draw {
                    path: path.to_owned(),
                    message: other.to_string(),
                },
            })
    })
}

/// Pixel column or row of a normalised coordinate, clamped to the image.
fn to_pixel(v: f32, size: u32) -> u32 {
    let v = if v.is_finite() { v } else { 0.0 };
    ((v * size as f32).round().max(0.0) as u32).min(size - 1)
}

fn draw_outline(img: &mut image::RgbImage, b: BBox, thickness: u32, colour: image::Rgb<u8>) {
    let (w, h) = img.dimensions();
    if w == 0 || h == 0 {
        return;
    }
    let (x1, x2) = (to_pixel(b[0].min(b[2]), w), to_pixel(b[0].max(b[2]), w));
    let (y1, y2) = (to_pixel(b[1].min(b[3]), h), to_pixel(b[1].max(b[3]), h));
    for t in 0..thickness {
        for x in x1..=x2 {
            for y in [y1.saturating_add(t).min(y2), y2.saturating_sub(t).max(y1)] {
                img.put_pixel(x, y, colour);
            }
        }
        for y in y1..=y2 {
            for x in [x1.saturating_add(t).min(x2), x2.saturating_sub(t).max(x1)] {
                img.put_pixel(x, y, colour);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::{Prediction, Truth};

    const BOX: [f32; 4] = [0.2, 0.2, 0.6, 0.8];

    /// A curve from (score, present, box right) frames.
    fn curve_boxed(frames: &[(f32, bool, bool)]) -> PrCurve {
        let (p, t): (Vec<_>, Vec<_>) = frames
            .iter()
            .map(|&(score, present, right)| {
                let bbox = if right { BOX } else { [0.7, 0.0, 0.9, 0.1] };
                let truth = Truth { present, bbox: BOX };
                (Prediction { score, bbox }, truth)
            })
            .unzip();
        PrCurve::compute("t", &p, &t).unwrap()
    }

    fn curve(frames: &[(f32, bool)]) -> PrCurve {
        let f: Vec<_> = frames.iter().map(|&(s, p)| (s, p, true)).collect();
        curve_boxed(&f)
    }

    #[test]
    fn envelope_is_the_best_precision_at_or_beyond_each_recall() {
        // By score: P A P A: (recall, precision) = (0.5, 1), (0.5, 0.5), (1, 2/3), (1, 0.5).
        let c = curve(&[(0.9, true), (0.8, false), (0.7, true), (0.6, false)]);
        let p = precision_envelope(&c, &[0.0, 0.25, 0.5, 0.51, 1.0]);
        assert_eq!(p, vec![1.0, 1.0, 1.0, 2.0 / 3.0, 2.0 / 3.0]);
        // The second person's box is always wrong: recall stops at 1/2, beyond it precision is 0.
        let c = curve_boxed(&[(0.9, true, true), (0.5, true, false)]);
        assert_eq!(
            precision_envelope(&c, &[0.5, 0.6, 1.0]),
            vec![1.0, 0.0, 0.0]
        );
    }

    #[test]
    fn band_is_median_and_range_of_the_seeds() {
        // Four present frames, each followed by m absent frames scored just below it. After the
        // k-th present frame precision is k / (k + (k − 1)m); it falls with k, so the envelope at
        // recall r in ((k − 1)/4, k/4] is that value.
        let detector = |m: usize| {
            let mut frames = Vec::new();
            for k in 0..4 {
                let s = 0.9 - 0.2 * k as f32;
                frames.push((s, true));
                for j in 0..m {
                    frames.push((s - 0.01 * (j + 1) as f32, false));
                }
            }
            curve(&frames)
        };
        let (a, b, c) = (detector(3), detector(1), detector(0));
        let band = SeedBand::of(&[&a, &b, &c]);
        assert_eq!(band.seeds, 3);
        assert_eq!(band.recall.len(), RECALL_GRID_POINTS);
        assert_eq!((band.recall[0], band.recall[100]), (0.0, 1.0));
        // (low, median, high) = (m = 3, m = 1, m = 0) at recall 0.3 (k = 2), 0.6 (k = 3), 1 (k = 4).
        let at = |i: usize| (band.low[i], band.median[i], band.high[i]);
        assert_eq!(at(30), (2.0 / 5.0, 2.0 / 3.0, 1.0));
        assert_eq!(at(60), (3.0 / 9.0, 3.0 / 5.0, 1.0));
        assert_eq!(at(100), (4.0 / 13.0, 4.0 / 7.0, 1.0));
        assert_eq!(at(0), (1.0, 1.0, 1.0));
        // Two seeds: the median is their mean.
        let two = SeedBand::of(&[&a, &c]);
        assert_eq!(two.median[100], (4.0 / 13.0 + 1.0) / 2.0);
    }

    #[test]
    fn grid_columns_keep_panels_near_square() {
        assert_eq!(grid_columns(1), 1);
        assert_eq!(grid_columns(4), 2);
        assert_eq!(grid_columns(7), 4);
        assert_eq!(grid_columns(10), 5);
        for n in 1..=20 {
            let c = grid_columns(n);
            assert!(c * n.div_ceil(c) >= n && c <= 5);
        }
    }

    #[test]
    fn outline_lands_on_the_box_edges_and_nowhere_else() {
        let (w, h) = (100_u32, 50_u32);
        let rgb = vec![0_u8; (w * h * 3) as usize];
        let mut img = image::RgbImage::from_raw(w, h, rgb).unwrap();
        // x from 10 to 50 px, y from 10 to 25 px.
        draw_outline(&mut img, [0.1, 0.2, 0.5, 0.5], 1, image::Rgb([255, 0, 0]));
        let red = |x, y| img.get_pixel(x, y).0 == [255, 0, 0];
        assert!(red(10, 10) && red(50, 25) && red(30, 10) && red(10, 20) && red(50, 15));
        assert!(!red(30, 17) && !red(9, 10) && !red(51, 25) && !red(30, 26));
        let lit = img.pixels().filter(|p| p.0 == [255, 0, 0]).count();
        // Perimeter of a 41 x 16 px rectangle outline.
        assert_eq!(lit, 2 * 41 + 2 * 16 - 4);
    }
}
