//! The in-plane plot of a fit: one panel per RGB channel, the measured values as dots and the
//! model as a line for each incidence angle, drawn once by code generic over the plotters
//! backend, so the SVG and the PNG show the same thing. A log scale plots log10 f and labels
//! the decades; a linear one starts at 0.
//!
//! Owns: the layout, colours and scales of the curve plots. Must not touch: what the curves
//! contain (curves.rs).

use super::curves::Curves;
use super::{VizError, font, image};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};

/// The vertical scale of a curve plot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum Scale {
    /// log10 of the BRDF: a narrow specular peak and the diffuse floor both stay visible.
    #[default]
    Log,
    /// The BRDF itself, from 0.
    Linear,
}

impl std::fmt::Display for Scale {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Scale::Log => "log",
            Scale::Linear => "linear",
        })
    }
}

impl std::str::FromStr for Scale {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "log" => Ok(Scale::Log),
            "linear" => Ok(Scale::Linear),
            other => Err(format!("unknown scale '{other}': expected log or linear")),
        }
    }
}

/// Plot size in pixels (SVG user units and PNG pixels alike).
pub const SIZE: (u32, u32) = (1200, 420);

/// The colours of the three incidence angles (Okabe–Ito blue, orange, bluish green: told apart
/// with every common colour-vision deficiency).
pub const INCIDENCE_COLOURS: [RGBColor; 3] = [
    RGBColor(0, 114, 178),
    RGBColor(230, 159, 0),
    RGBColor(0, 158, 115),
];

/// The log axis spans at most this many decades below the largest value, so a value near 0
/// (a grazing model value, say) does not squeeze the rest of the plot.
const LOG_DECADES: f64 = 6.0;

/// A figure drawn once by code generic over the plotters backend, so its SVG and its PNG
/// show the same thing.
pub(crate) trait Figure {
    /// Width and height in pixels (SVG user units and PNG pixels alike).
    fn size(&self) -> (u32, u32);
    /// Draw onto `root`.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), VizError>;
}

/// A figure as an SVG document.
pub(crate) fn svg_of(figure: &impl Figure) -> Result<String, VizError> {
    // plotters lays text out (legend boxes, centred captions) with the registered font
    font::register()?;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, figure.size()).into_drawing_area();
        figure.draw(&root)?;
        root.present().map_err(encode)?;
    }
    Ok(out)
}

/// A figure as a PNG, its text drawn with the embedded font.
pub(crate) fn png_of(figure: &impl Figure) -> Result<Vec<u8>, VizError> {
    font::register()?;
    let (w, h) = figure.size();
    let mut buf = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        figure.draw(&root)?;
        root.present().map_err(encode)?;
    }
    image::encode_png_rgb8(w, h, &buf)
}

struct CurvesFigure<'a>(&'a Curves, Scale);

impl Figure for CurvesFigure<'_> {
    fn size(&self) -> (u32, u32) {
        SIZE
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), VizError> {
        draw_curves(root, self.0, self.1)
    }
}

/// The plot as an SVG document.
pub fn curves_svg(curves: &Curves, scale: Scale) -> Result<String, VizError> {
    svg_of(&CurvesFigure(curves, scale))
}

/// The plot as a PNG, its text drawn with the embedded font.
pub fn curves_png(curves: &Curves, scale: Scale) -> Result<Vec<u8>, VizError> {
    png_of(&CurvesFigure(curves, scale))
}

/// The legend box every plot draws: the series' labels on a translucent white ground with a
/// grey border, at `position`, in `font_size` px.
pub(crate) fn legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    position: SeriesLabelPosition,
    font_size: u32,
) -> Result<(), VizError> {
    chart
        .configure_series_labels()
        .position(position)
        .label_font((font::FAMILY, font_size).into_font())
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(190, 190, 190))
        .draw()
        .map_err(encode)
}

/// A drawing error as a [`VizError`].
pub(crate) fn encode<E: std::fmt::Display>(e: E) -> VizError {
    VizError::Encode(e.to_string())
}

/// The y axis of a scale for values in `range` (positive min, max): the drawn range and the
/// map from a value to its y (`None`: not drawn).
pub(crate) struct Axis {
    pub lo: f64,
    pub hi: f64,
    pub log: bool,
}

impl Axis {
    pub(crate) fn new(scale: Scale, range: Option<(f64, f64)>) -> Axis {
        let (min, max) = range.unwrap_or((0.1, 1.0));
        match scale {
            Scale::Linear => Axis {
                lo: 0.0,
                hi: if max > 0.0 { max * 1.05 } else { 1.0 },
                log: false,
            },
            Scale::Log => {
                let hi = max.log10().ceil();
                let lo = min.log10().floor().max(hi - LOG_DECADES);
                Axis {
                    lo,
                    hi: if hi > lo { hi } else { lo + 1.0 },
                    log: true,
                }
            }
        }
    }

    /// The plotted y of a value.
    pub(crate) fn y(&self, v: f64) -> Option<f64> {
        if !v.is_finite() {
            return None;
        }
        if self.log {
            (v > 0.0).then(|| v.log10()).filter(|y| *y >= self.lo)
        } else {
            Some(v)
        }
    }

    /// A tick's label: decades as 10ⁿ on a log axis (other ticks unlabelled), the value on a
    /// linear one.
    pub(crate) fn label(&self, y: f64) -> String {
        if !self.log {
            return format!("{y}");
        }
        if (y - y.round()).abs() > 1e-9 {
            return String::new();
        }
        format!("10{}", superscript(y.round() as i64))
    }

    /// How many ticks to ask plotters for (one per decade on a log axis).
    pub(crate) fn ticks(&self) -> usize {
        if self.log {
            (self.hi - self.lo).round() as usize + 1
        } else {
            6
        }
    }
}

/// An integer in Unicode superscript digits (10⁻³).
pub(crate) fn superscript(n: i64) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::new();
    if n < 0 {
        s.push('⁻');
    }
    for d in n.unsigned_abs().to_string().bytes() {
        s.push(DIGITS[usize::from(d - b'0')]);
    }
    s
}

/// Split a curve into runs of drawable points (a missing value breaks the line).
fn runs(xs: &[f64], vs: &[Option<f64>], axis: &Axis) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for (x, v) in xs.iter().zip(vs) {
        match v.and_then(|v| axis.y(v)) {
            Some(y) => {
                if let Some(last) = out.last_mut() {
                    last.push((*x, y));
                }
            }
            None => {
                if out.last().is_some_and(|r| !r.is_empty()) {
                    out.push(Vec::new());
                }
            }
        }
    }
    out.retain(|r| !r.is_empty());
    out
}

fn draw_curves<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    curves: &Curves,
    scale: Scale,
) -> Result<(), VizError> {
    root.fill(&WHITE).map_err(encode)?;
    let title = format!(
        "{} — {} against the measured table, in the plane of incidence",
        curves.material, curves.model
    );
    let root = root
        .titled(&title, (font::FAMILY, 18).into_font())
        .map_err(encode)?;
    let axis = Axis::new(scale, curves.positive_range());
    let y_desc = if axis.log {
        "f (1/sr), log"
    } else {
        "f (1/sr)"
    };
    for (c, (panel, name)) in root
        .split_evenly((1, 3))
        .iter()
        .zip(["red", "green", "blue"])
        .enumerate()
    {
        let mut chart = ChartBuilder::on(panel)
            .caption(name, (font::FAMILY, 15).into_font())
            .margin(8)
            .x_label_area_size(36)
            .y_label_area_size(52)
            .build_cartesian_2d(-90f64..90f64, axis.lo..axis.hi)
            .map_err(encode)?;
        chart
            .configure_mesh()
            .x_labels(7)
            .y_labels(axis.ticks())
            .x_desc("θo (°)")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_desc(y_desc)
            .y_label_formatter(&|y| axis.label(*y))
            .label_style((font::FAMILY, 12).into_font())
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(encode)?;
        for (k, inc) in curves.incidences.iter().enumerate() {
            let colour = INCIDENCE_COLOURS[k % INCIDENCE_COLOURS.len()];
            let xs = &curves.theta_o_deg;
            let dots = runs(xs, inc.measured.channel(c), &axis)
                .into_iter()
                .flatten();
            let series = chart
                .draw_series(dots.map(|p| Circle::new(p, 2, colour.filled())))
                .map_err(encode)?;
            if c == 0 {
                series
                    .label(format!("measured, θi = {}°", inc.theta_i_deg))
                    .legend(move |(x, y)| Circle::new((x + 10, y), 3, colour.filled()));
            }
            for (r, run) in runs(xs, inc.model.channel(c), &axis)
                .into_iter()
                .enumerate()
            {
                let series = chart
                    .draw_series(LineSeries::new(run, colour.stroke_width(2)))
                    .map_err(encode)?;
                if c == 0 && r == 0 {
                    series
                        .label(format!("{}, θi = {}°", curves.model, inc.theta_i_deg))
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                        });
                }
            }
        }
        if c == 0 {
            legend(&mut chart, SeriesLabelPosition::UpperLeft, 11)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn superscripts_spell_the_exponent() {
        assert_eq!(superscript(-3), "⁻³");
        assert_eq!(superscript(12), "¹²");
        assert_eq!(superscript(0), "⁰");
    }

    #[test]
    fn the_log_axis_spans_whole_decades_and_at_most_six() {
        let a = Axis::new(Scale::Log, Some((0.003, 250.0)));
        assert_eq!((a.lo, a.hi), (-3.0, 3.0));
        let b = Axis::new(Scale::Log, Some((1e-12, 250.0)));
        assert_eq!((b.lo, b.hi), (-3.0, 3.0), "clipped at six decades");
        assert_eq!(b.y(1e-9), None);
        assert_eq!(b.y(100.0), Some(2.0));
        assert_eq!(b.label(2.0), "10²");
        assert_eq!(b.label(2.5), "");
    }

    #[test]
    fn a_missing_value_breaks_the_line() {
        let axis = Axis::new(Scale::Linear, Some((1.0, 2.0)));
        let xs = [0.0, 1.0, 2.0, 3.0];
        let vs = [Some(1.0), None, Some(2.0), Some(1.5)];
        let r = runs(&xs, &vs, &axis);
        assert_eq!(r, vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 1.5)]]);
    }
}
