//! False-colour relative-difference images between a model's render and the measured render,
//! and the PNG of one with its labelled colour bar.
//!
//! Per pixel, on luminance Y = 0.2126 R + 0.7152 G + 0.0722 B (Rec. 709):
//! d = |Y_model − Y_ref| / Y_ref, mapped through viridis over the fixed range [0, 50 %]
//! ([`RANGE`]; 50 % and above saturate to yellow), so that images of different models compare
//! directly. Pixels where the reference is the render's background ([`super::render::BACKGROUND`]
//! in every channel) or below [`FLOOR`] of the reference's mean sphere luminance are drawn in
//! neutral grey: a relative difference means nothing there.
//!
//! Owns: the difference, the colour map and the bar. Must not touch: rendering, storage.

use super::VizError;
use super::font;
use super::image::{Image, ToneMap, encode_png_rgb8};
use super::render::BACKGROUND;

/// The relative difference mapped to the top of the colour map.
pub const RANGE: f64 = 0.5;

/// Reference luminances below this fraction of the reference's mean (over non-background
/// pixels) are shown neutral.
pub const FLOOR: f64 = 1e-3;

/// The colour of pixels without a meaningful difference (linear; sRGB ≈ 0.5).
pub const NEUTRAL: [f32; 3] = [0.214; 3];

/// Viridis at nine evenly spaced points (matplotlib's table, 8-bit sRGB).
const VIRIDIS: [[u8; 3]; 9] = [
    [68, 1, 84],
    [71, 45, 123],
    [59, 82, 139],
    [44, 114, 142],
    [33, 145, 140],
    [40, 174, 128],
    [94, 201, 98],
    [173, 220, 48],
    [253, 231, 37],
];

/// sRGB [0, 1] → linear.
fn srgb_to_linear(v: f64) -> f64 {
    if v <= 0.040_45 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// The colour map at t ∈ [0, 1] (clamped), linear RGB: the table interpolated in sRGB, then
/// linearised, so that the PNG's sRGB curve gives back the table's colours.
pub fn colour_map(t: f64) -> [f32; 3] {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        1.0
    };
    let x = t * (VIRIDIS.len() - 1) as f64;
    let k = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let w = x - k as f64;
    std::array::from_fn(|c| {
        let a = f64::from(VIRIDIS[k][c]) / 255.0;
        let b = f64::from(VIRIDIS[k + 1][c]) / 255.0;
        srgb_to_linear(a + w * (b - a)) as f32
    })
}

fn luminance(p: [f32; 3]) -> f64 {
    0.2126 * f64::from(p[0]) + 0.7152 * f64::from(p[1]) + 0.0722 * f64::from(p[2])
}

fn is_background(p: [f32; 3]) -> bool {
    p == [BACKGROUND; 3]
}

/// The relative difference |Y_model − Y_ref|/Y_ref per pixel (`None`: neutral), for two
/// images of the same size.
pub fn relative_values(model: &Image, reference: &Image) -> Result<Vec<Option<f64>>, VizError> {
    if model.width != reference.width
        || model.height != reference.height
        || model.pixels.len() != reference.pixels.len()
    {
        return Err(VizError::Size {
            what: "a difference against a reference of another size: the model render",
            width: model.width,
            height: model.height,
        });
    }
    let (mut sum, mut n) = (0.0, 0usize);
    for &p in &reference.pixels {
        let y = luminance(p);
        if !is_background(p) && y.is_finite() {
            sum += y;
            n += 1;
        }
    }
    let floor = if n > 0 { FLOOR * sum / n as f64 } else { 0.0 };
    Ok(model
        .pixels
        .iter()
        .zip(&reference.pixels)
        .map(|(&m, &r)| {
            let yr = luminance(r);
            if is_background(r) || !yr.is_finite() || yr <= floor {
                return None;
            }
            let d = (luminance(m) - yr).abs() / yr;
            d.is_finite().then_some(d)
        })
        .collect())
}

/// The false-colour relative difference of `model` against `reference` (same size): viridis
/// over [0, [`RANGE`]], [`NEUTRAL`] where the reference is background or about 0.
pub fn relative_difference(model: &Image, reference: &Image) -> Result<Image, VizError> {
    let values = relative_values(model, reference)?;
    Ok(Image {
        width: model.width,
        height: model.height,
        pixels: values
            .into_iter()
            .map(|d| d.map_or(NEUTRAL, |d| colour_map(d / RANGE)))
            .collect(),
    })
}

/// The width of the colour-bar panel right of the image, in pixels.
pub const BAR_PANEL: u32 = 96;
/// The least height of the PNG, so the bar's labels fit beside a small image.
const MIN_HEIGHT: u32 = 200;
/// The bar's margins and width inside the panel.
const BAR_X: u32 = 12;
const BAR_W: u32 = 20;
const BAR_MARGIN: u32 = 14;

/// The bar's labels: relative difference and text.
const TICKS: [(f64, &str); 4] = [(0.0, "0 %"), (0.1, "10 %"), (0.25, "25 %"), (0.5, "≥ 50 %")];

/// The false-colour image with a labelled colour bar on its right (0 % at the bottom, ≥ 50 %
/// at the top) as one PNG; the canvas is dark grey where neither is drawn.
pub fn difference_png(model: &Image, reference: &Image) -> Result<Vec<u8>, VizError> {
    font::register()?;
    let diff = relative_difference(model, reference)?;
    let (w, h) = (diff.width + BAR_PANEL, diff.height.max(MIN_HEIGHT));
    let srgb = diff.to_srgb8(ToneMap::Clip);
    let mut buf = vec![32u8; 3 * w as usize * h as usize];
    let put = |buf: &mut [u8], x: u32, y: u32, rgb: [u8; 3]| {
        let o = 3 * (y as usize * w as usize + x as usize);
        buf[o..o + 3].copy_from_slice(&rgb);
    };
    for y in 0..diff.height {
        for x in 0..diff.width {
            let o = 3 * (y as usize * diff.width as usize + x as usize);
            put(&mut buf, x, y, [srgb[o], srgb[o + 1], srgb[o + 2]]);
        }
    }
    // the bar: t = 1 at the top row, 0 at the bottom row
    let (top, bottom) = (BAR_MARGIN, h - BAR_MARGIN - 1);
    let x0 = diff.width + BAR_X;
    let row_of = |t: f64| bottom - ((bottom - top) as f64 * t).round() as u32;
    for y in top..=bottom {
        let t = f64::from(bottom - y) / f64::from(bottom - top);
        let c = colour_map(t).map(super::image::srgb8);
        for x in x0..x0 + BAR_W {
            put(&mut buf, x, y, c);
        }
    }
    {
        use plotters::prelude::*;
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let style = (font::FAMILY, 13)
            .into_font()
            .color(&RGBColor(230, 230, 230));
        for (d, label) in TICKS {
            let y = row_of(d / RANGE) as i32;
            let x = (x0 + BAR_W) as i32;
            root.draw(&PathElement::new(
                vec![(x, y), (x + 4, y)],
                RGBColor(230, 230, 230),
            ))
            .map_err(encode)?;
            root.draw_text(label, &style, (x + 7, y - 7))
                .map_err(encode)?;
        }
        root.present().map_err(encode)?;
    }
    encode_png_rgb8(w, h, &buf)
}

fn encode<E: std::fmt::Display>(e: E) -> VizError {
    VizError::Encode(e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_colour_map_hits_its_table_and_is_monotone_in_lightness() {
        let ends = [colour_map(0.0), colour_map(1.0)];
        let s = |c: [f32; 3]| c.map(super::super::image::srgb8);
        assert_eq!(s(ends[0]), VIRIDIS[0]);
        assert_eq!(s(ends[1]), VIRIDIS[8]);
        assert_eq!(s(colour_map(0.5)), VIRIDIS[4]);
        let mut last = -1.0;
        for k in 0..=100 {
            let y = luminance(colour_map(k as f64 / 100.0));
            assert!(y > last, "lightness falls at {k}");
            last = y;
        }
    }

    #[test]
    fn differences_are_relative_and_background_is_neutral() {
        let mut r = Image::new(3, 1);
        let mut m = Image::new(3, 1);
        r.pixels = vec![[BACKGROUND; 3], [0.5; 3], [0.0; 3]];
        m.pixels = vec![[1.0; 3], [0.6; 3], [0.3; 3]];
        let v = relative_values(&m, &r).expect("same size");
        assert_eq!(v[0], None);
        assert!((v[1].expect("valid") - 0.2).abs() < 1e-6);
        assert_eq!(v[2], None, "a zero reference is neutral");
        let img = relative_difference(&m, &r).expect("same size");
        assert_eq!(img.pixels[0], NEUTRAL);
        let (got, want) = (img.pixels[1], colour_map(0.2 / RANGE));
        assert!(
            (0..3).all(|c| (got[c] - want[c]).abs() < 1e-5),
            "{got:?} vs {want:?}"
        );
        assert!(relative_difference(&Image::new(2, 1), &r).is_err());
    }
}
