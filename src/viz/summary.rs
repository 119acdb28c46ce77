//! The plots over many fits: the seed's two summary figures (ε and RMSE per material for each
//! model; one row per material, one marker per model, a log axis) and `bench`'s wall time
//! against ε (one panel per model, one colour per preset, both axes log).
//!
//! Owns: the layout of these plots. Must not touch: where the rows come from (the store or
//! `bench` gather them).

use super::plot::{Axis, Figure, Scale, encode, legend, png_of, svg_of};
use super::{VizError, font};
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::Serialize;

/// Which figure of a fit a summary plot shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metric {
    /// The seed's ε (its relative error metric).
    Eps,
    /// The RMSE of the BRDF values.
    Rmse,
}

impl Metric {
    /// The axis title.
    pub fn label(self) -> &'static str {
        match self {
            Metric::Eps => "ε, log",
            Metric::Rmse => "RMSE (1/sr), log",
        }
    }

    /// The name in titles and file names.
    pub fn name(self) -> &'static str {
        match self {
            Metric::Eps => "eps",
            Metric::Rmse => "rmse",
        }
    }
}

/// One fit's figure in a summary plot.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetricRow {
    /// The material's name.
    pub material: String,
    /// The model's name.
    pub model: String,
    /// ε or RMSE.
    pub value: f64,
}

/// One fit in `bench`'s wall-time plot.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchPoint {
    /// The preset's name.
    pub preset: String,
    /// The model's name.
    pub model: String,
    /// The material's name.
    pub material: String,
    /// The model's own wall time, s.
    pub wall_s: f64,
    /// ε.
    pub eps: f64,
}

/// The models in the order of the legend, and their colours (Okabe–Ito vermillion, blue,
/// bluish green, reddish purple).
pub const MODELS: [(&str, RGBColor); 4] = [
    ("std", RGBColor(213, 94, 0)),
    ("ggx", RGBColor(0, 114, 178)),
    ("beckmann", RGBColor(0, 158, 115)),
    ("low", RGBColor(204, 121, 167)),
];

/// The presets' colours in `bench`'s plot.
const PRESETS: [(&str, RGBColor); 3] = [
    ("fast", RGBColor(213, 94, 0)),
    ("thorough", RGBColor(0, 114, 178)),
    ("paper", RGBColor(90, 90, 90)),
];

fn colour_of(table: &[(&str, RGBColor)], name: &str) -> RGBColor {
    table
        .iter()
        .find(|(n, _)| *n == name)
        .map_or(RGBColor(0, 0, 0), |(_, c)| *c)
}

/// The plot's size for `n` materials.
fn summary_size(n: usize) -> (u32, u32) {
    (900, 110 + 24 * n.max(1) as u32)
}

struct SummaryFigure<'a> {
    rows: &'a [MetricRow],
    names: Vec<String>,
    metric: Metric,
    title: &'a str,
}

impl Figure for SummaryFigure<'_> {
    fn size(&self) -> (u32, u32) {
        summary_size(self.names.len())
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), VizError> {
        draw_summary(root, self.rows, &self.names, self.metric, self.title)
    }
}

fn summary_figure<'a>(rows: &'a [MetricRow], metric: Metric, title: &'a str) -> SummaryFigure<'a> {
    SummaryFigure {
        rows,
        names: materials(rows),
        metric,
        title,
    }
}

/// The summary plot as SVG. `title` says what the rows are (filters, preset).
pub fn summary_svg(rows: &[MetricRow], metric: Metric, title: &str) -> Result<String, VizError> {
    svg_of(&summary_figure(rows, metric, title))
}

/// The summary plot as PNG.
pub fn summary_png(rows: &[MetricRow], metric: Metric, title: &str) -> Result<Vec<u8>, VizError> {
    png_of(&summary_figure(rows, metric, title))
}

/// The distinct materials, sorted by name (the rows from top to bottom).
fn materials(rows: &[MetricRow]) -> Vec<String> {
    let mut names: Vec<String> = rows.iter().map(|r| r.material.clone()).collect();
    names.sort();
    names.dedup();
    names
}

fn positive_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

fn draw_summary<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    rows: &[MetricRow],
    names: &[String],
    metric: Metric,
    title: &str,
) -> Result<(), VizError> {
    root.fill(&WHITE).map_err(encode)?;
    let axis = Axis::new(Scale::Log, positive_range(rows.iter().map(|r| r.value)));
    let n = names.len().max(1) as f64;
    let mut chart = ChartBuilder::on(root)
        .caption(
            format!("{} per material — {title}", metric.name()),
            (font::FAMILY, 17).into_font(),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(190)
        .build_cartesian_2d(axis.lo..axis.hi, -0.5..n - 0.5)
        .map_err(encode)?;
    // rows top to bottom in name order: row k sits at y = n − 1 − k
    let row_y = |material: &str| {
        names
            .iter()
            .position(|m| m == material)
            .map(|k| n - 1.0 - k as f64)
    };
    chart
        .configure_mesh()
        .x_labels(axis.ticks())
        .x_label_formatter(&|x| axis.label(*x))
        .y_labels(names.len().max(1))
        .y_label_formatter(&|y| {
            let k = n - 1.0 - y.round();
            if (y - y.round()).abs() < 1e-6 && k >= 0.0 {
                names.get(k as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .x_desc(metric.label())
        .label_style((font::FAMILY, 12).into_font())
        .light_line_style(RGBColor(238, 238, 238))
        .draw()
        .map_err(encode)?;
    for (k, (model, colour)) in MODELS.iter().enumerate() {
        // a small vertical offset per model keeps equal values apart
        let dy = (k as f64 - 1.5) * 0.12;
        let points: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.model == *model)
            .filter_map(|r| Some((axis.y(r.value)?, row_y(&r.material)? + dy)))
            .collect();
        let colour = *colour;
        chart
            .draw_series(
                points
                    .into_iter()
                    .map(|p| Circle::new(p, 4, colour.filled())),
            )
            .map_err(encode)?
            .label(*model)
            .legend(move |(x, y)| Circle::new((x + 8, y), 4, colour.filled()));
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight, 12)?;
    Ok(())
}

/// `bench`'s plot size.
pub const BENCH_SIZE: (u32, u32) = (1200, 420);

struct BenchFigure<'a>(&'a [BenchPoint]);

impl Figure for BenchFigure<'_> {
    fn size(&self) -> (u32, u32) {
        BENCH_SIZE
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), VizError> {
        draw_bench(root, self.0)
    }
}

/// `bench`'s wall time against ε as SVG.
pub fn bench_svg(points: &[BenchPoint]) -> Result<String, VizError> {
    svg_of(&BenchFigure(points))
}

/// `bench`'s wall time against ε as PNG.
pub fn bench_png(points: &[BenchPoint]) -> Result<Vec<u8>, VizError> {
    png_of(&BenchFigure(points))
}

fn draw_bench<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    points: &[BenchPoint],
) -> Result<(), VizError> {
    root.fill(&WHITE).map_err(encode)?;
    let root = root
        .titled(
            "bench: each model's wall time against its ε, per material and preset",
            (font::FAMILY, 17).into_font(),
        )
        .map_err(encode)?;
    let x_axis = Axis::new(Scale::Log, positive_range(points.iter().map(|p| p.wall_s)));
    let y_axis = Axis::new(Scale::Log, positive_range(points.iter().map(|p| p.eps)));
    let mut presets: Vec<&str> = PRESETS.iter().map(|(n, _)| *n).collect();
    for p in points {
        if !presets.contains(&p.preset.as_str()) {
            presets.push(&p.preset);
        }
    }
    // the legend goes in the first panel with points
    let legend_panel = MODELS
        .iter()
        .position(|(m, _)| points.iter().any(|p| p.model == *m))
        .unwrap_or(0);
    for (c, (panel, (model, _))) in root.split_evenly((1, 4)).iter().zip(MODELS).enumerate() {
        let mut chart = ChartBuilder::on(panel)
            .caption(model, (font::FAMILY, 15).into_font())
            .margin(8)
            .x_label_area_size(36)
            .y_label_area_size(48)
            .build_cartesian_2d(x_axis.lo..x_axis.hi, y_axis.lo..y_axis.hi)
            .map_err(encode)?;
        chart
            .configure_mesh()
            .x_labels(x_axis.ticks())
            .y_labels(y_axis.ticks())
            .x_label_formatter(&|x| x_axis.label(*x))
            .y_label_formatter(&|y| y_axis.label(*y))
            .x_desc("wall time (s), log")
            .y_desc("ε, log")
            .label_style((font::FAMILY, 12).into_font())
            .light_line_style(RGBColor(238, 238, 238))
            .draw()
            .map_err(encode)?;
        for preset in &presets {
            let colour = colour_of(&PRESETS, preset);
            let xy: Vec<(f64, f64)> = points
                .iter()
                .filter(|p| p.model == model && p.preset == *preset)
                .filter_map(|p| Some((x_axis.y(p.wall_s)?, y_axis.y(p.eps)?)))
                .collect();
            if xy.is_empty() {
                continue;
            }
            let series = chart
                .draw_series(xy.into_iter().map(|p| Circle::new(p, 3, colour.filled())))
                .map_err(encode)?;
            if c == legend_panel {
                series
                    .label(*preset)
                    .legend(move |(x, y)| Circle::new((x + 8, y), 4, colour.filled()));
            }
        }
        if c == legend_panel {
            legend(&mut chart, SeriesLabelPosition::UpperRight, 12)?;
        }
    }
    Ok(())
}
