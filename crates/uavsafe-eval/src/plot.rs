//! Plots: precision–recall curves (PNG or SVG, several curves with a legend, as the paper's
//! Figs. 6–7) and a sample frame with its predicted and labelled boxes drawn (PNG).
//!
//! Text needs a TrueType font found through fontconfig (Debian: `fonts-dejavu-core`). When the
//! requested font cannot be loaded, plots are still drawn, without any text, and the caller is told
//! so through [`Labels::Omitted`].

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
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
    let svg = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("svg"));
    let result = if svg {
        let root = SVGBackend::new(path, style.size).into_drawing_area();
        draw_pr(&root, title, curves, text)
            .and_then(|()| root.present())
            .map_err(|e| e.to_string())
    } else {
        let root = BitMapBackend::new(path, style.size).into_drawing_area();
        draw_pr(&root, title, curves, text)
            .and_then(|()| root.present())
            .map_err(|e| e.to_string())
    };
    result.map(|()| labels).map_err(|message| EvalError::Draw {
        path: path.to_owned(),
        message,
    })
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
    img.save_with_format(path, image::ImageFormat::Png)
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
