//! A grid of small line plots that share one legend drawn outside the axes, in a strip on the
//! right: learning curves (one panel per model, one line per seed) and any other family of
//! curves that reads better side by side than stacked in one panel. PNG or SVG by extension.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::EvalError;
use crate::plot::{CURVE_COLOURS, Labels, font_available};

/// One line of a panel.
#[derive(Clone, Debug, PartialEq)]
pub struct PanelCurve {
    /// Index into [`CURVE_COLOURS`] (modulo its length); the legend entry of the same colour
    /// and dash names it.
    pub colour: usize,
    /// Dashed instead of solid.
    pub dashed: bool,
    /// (x, y) points in order; non-finite points are skipped.
    pub points: Vec<(f64, f64)>,
}

/// One panel.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// Title above the panel.
    pub title: String,
    /// Name of the y axis.
    pub y_label: String,
    /// Fixed y range; `None`: from 0 to the largest value (at least 1e-6).
    pub y_range: Option<(f64, f64)>,
    /// The lines.
    pub curves: Vec<PanelCurve>,
    /// x positions of thin vertical grey lines (e.g. where a training phase ends).
    pub marks: Vec<f64>,
}

/// A legend entry: text, colour index, dashed.
#[derive(Clone, Debug, PartialEq)]
pub struct LegendEntry {
    /// Text.
    pub label: String,
    /// Index into [`CURVE_COLOURS`].
    pub colour: usize,
    /// Dashed line.
    pub dashed: bool,
}

/// The figure: `panels` in rows of `columns`, the shared x axis named `x_label`, `legend` in a
/// strip on the right.
#[derive(Clone, Debug, PartialEq)]
pub struct PanelFigure {
    /// Figure title.
    pub title: String,
    /// Name of the x axis (every panel).
    pub x_label: String,
    /// Panels per row.
    pub columns: usize,
    /// The panels, row by row.
    pub panels: Vec<Panel>,
    /// The shared legend.
    pub legend: Vec<LegendEntry>,
}

/// Draws `figure` to `path` (SVG if it ends in `.svg`, PNG otherwise).
pub fn plot_panels(path: &Path, figure: &PanelFigure) -> Result<Labels, EvalError> {
    let labels = if font_available("sans-serif") {
        Labels::Drawn
    } else {
        Labels::Omitted
    };
    let font = (labels == Labels::Drawn).then_some("sans-serif");
    let cols = figure.columns.max(1);
    let rows = figure.panels.len().div_ceil(cols).max(1);
    let size = (
        (cols as u32) * 330 + 190,
        (rows as u32) * 260 + if font.is_some() { 40 } else { 0 },
    );
    crate::plot::render_atomic(path, size, &PanelDrawing { figure, font })?;
    Ok(labels)
}

/// Writes `figure` twice, as `<stem>.png` and `<stem>.svg`.
pub fn plot_panels_png_svg(stem: &Path, figure: &PanelFigure) -> Result<Labels, EvalError> {
    plot_panels(&stem.with_extension("png"), figure)?;
    plot_panels(&stem.with_extension("svg"), figure)
}

fn style(colour: usize, dashed: bool) -> (ShapeStyle, bool) {
    let (r, g, b) = CURVE_COLOURS[colour % CURVE_COLOURS.len()];
    (RGBColor(r, g, b).stroke_width(2), dashed)
}

/// A [`PanelFigure`] with the font its labels use, as [`plot_panels`] draws it.
struct PanelDrawing<'a> {
    figure: &'a PanelFigure,
    font: Option<&'a str>,
}

impl crate::plot::Drawing for PanelDrawing<'_> {
    fn draw_on<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        draw(root, self.figure, self.font)
    }
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    figure: &PanelFigure,
    font: Option<&str>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let root = match font {
        Some(f) => root.titled(&figure.title, (f, 20))?,
        None => root.clone(),
    };
    let (w, _) = root.dim_in_pixel();
    let (plots, legend) = root.split_horizontally(w.saturating_sub(190));
    let cols = figure.columns.max(1);
    let rows = figure.panels.len().div_ceil(cols).max(1);
    let areas = plots.split_evenly((rows, cols));
    let x_max = figure
        .panels
        .iter()
        .flat_map(|p| p.curves.iter().flat_map(|c| c.points.iter().map(|q| q.0)))
        .filter(|x| x.is_finite())
        .fold(1.0f64, f64::max);
    for (panel, area) in figure.panels.iter().zip(areas.iter()) {
        let (y0, y1) = panel.y_range.unwrap_or_else(|| {
            let top = panel
                .curves
                .iter()
                .flat_map(|c| c.points.iter().map(|q| q.1))
                .filter(|y| y.is_finite())
                .fold(1e-6f64, f64::max);
            (0.0, top * 1.05)
        });
        let mut builder = ChartBuilder::on(area);
        builder.margin(8);
        if let Some(f) = font {
            builder
                .caption(&panel.title, (f, 15))
                .x_label_area_size(32)
                .y_label_area_size(48);
        } else {
            builder.x_label_area_size(4).y_label_area_size(4);
        }
        let mut chart = builder.build_cartesian_2d(0.0..x_max, y0..y1)?;
        let mut mesh = chart.configure_mesh();
        mesh.max_light_lines(2);
        if let Some(f) = font {
            mesh.x_desc(figure.x_label.as_str())
                .y_desc(panel.y_label.as_str())
                .label_style((f, 11))
                .axis_desc_style((f, 12));
        } else {
            mesh.x_labels(0).y_labels(0);
        }
        mesh.draw()?;
        for &x in &panel.marks {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x, y0), (x, y1)],
                RGBColor(160, 160, 160).stroke_width(1),
            )))?;
        }
        for c in &panel.curves {
            let pts: Vec<(f64, f64)> = c
                .points
                .iter()
                .copied()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .collect();
            let (line, dashed) = style(c.colour, c.dashed);
            if dashed {
                chart.draw_series(DashedLineSeries::new(pts.clone(), 6, 4, line))?;
            } else {
                chart.draw_series(LineSeries::new(pts.clone(), line))?;
            }
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 2, line.color.filled())))?;
        }
    }
    if let Some(f) = font {
        for (i, e) in figure.legend.iter().enumerate() {
            let y = 30 + 22 * i as i32;
            let (line, dashed) = style(e.colour, e.dashed);
            let segs: Vec<Vec<(i32, i32)>> = if dashed {
                vec![vec![(10, y), (18, y)], vec![(24, y), (34, y)]]
            } else {
                vec![vec![(10, y), (34, y)]]
            };
            for s in segs {
                legend.draw(&PathElement::new(s, line))?;
            }
            legend.draw(&Text::new(e.label.clone(), (40, y - 7), (f, 13)))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn figure() -> PanelFigure {
        let panel = |title: &str, k: f64| Panel {
            title: title.into(),
            y_label: "val peak F1".into(),
            y_range: Some((0.0, 1.0)),
            curves: (0..3)
                .map(|s| PanelCurve {
                    colour: s,
                    dashed: false,
                    points: (0..10)
                        .map(|e| (e as f64 + 1.0, 1.0 - (-(e as f64) / (k + s as f64)).exp()))
                        .collect(),
                })
                .collect(),
            marks: vec![8.5],
        };
        PanelFigure {
            title: "Learning curves".into(),
            x_label: "epoch".into(),
            columns: 3,
            panels: vec![
                panel("saul", 2.0),
                panel("blackin", 3.0),
                panel("rgb_only", 4.0),
            ],
            legend: (0..3)
                .map(|s| LegendEntry {
                    label: format!("seed {s}"),
                    colour: s,
                    dashed: false,
                })
                .collect(),
        }
    }

    #[test]
    fn writes_a_png_and_an_svg_with_the_legend_outside_the_axes() {
        let dir = tempfile::tempdir().unwrap();
        let stem = dir.path().join("learning");
        let labels = plot_panels_png_svg(&stem, &figure()).unwrap();
        let png = image::open(stem.with_extension("png")).unwrap().to_rgb8();
        // 3 panels in one row plus the legend strip.
        assert_eq!(png.width(), 3 * 330 + 190);
        let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
        if labels == Labels::Drawn {
            assert!(svg.contains("seed 2") && svg.contains("rgb_only"));
            // The legend strip: coloured pixels right of the last panel (the seeds' lines).
            let strip_has_colour = (png.width() - 190..png.width()).any(|x| {
                (0..png.height()).any(|y| {
                    let p = png.get_pixel(x, y).0;
                    let (r, g, b) = CURVE_COLOURS[0];
                    p == [r, g, b]
                })
            });
            assert!(strip_has_colour);
        }
    }
}
