//! The one font of every raster image: DejaVu Sans, embedded in the binary
//! (`assets/fonts/`, with its license), registered with plotters' ab_glyph text renderer as
//! the family `sans-serif`. SVG output names the same family and lets the viewer draw it.

use std::sync::OnceLock;

/// The font's bytes.
pub const DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The family name plots use.
pub const FAMILY: &str = "sans-serif";

/// Register the embedded font with plotters once per process (every bitmap drawing calls
/// this first). Fails only if the embedded bytes are not a font, which a unit test rules out.
pub fn register() -> Result<(), super::VizError> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        plotters::style::register_font(FAMILY, plotters::style::FontStyle::Normal, DEJAVU_SANS)
            .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(super::VizError::Font)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_embedded_font_registers() {
        assert!(super::register().is_ok());
        assert!(super::register().is_ok(), "a second call is a no-op");
    }
}
