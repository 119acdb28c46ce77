//! Linear RGB images and their encodings: PNG (8-bit sRGB, after a tone map) and OpenEXR
//! (32-bit float, linear, uncompressed scan lines).

use super::VizError;

/// A linear-RGB image, row-major from the top-left pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width·height` pixels, each linear RGB.
    pub pixels: Vec<[f32; 3]>,
}

impl Image {
    /// A black image.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            pixels: vec![[0.0; 3]; width as usize * height as usize],
        }
    }

    /// The pixel at column `x`, row `y`.
    pub fn get(&self, x: u32, y: u32) -> [f32; 3] {
        self.pixels[y as usize * self.width as usize + x as usize]
    }

    /// Set the pixel at column `x`, row `y`.
    pub fn set(&mut self, x: u32, y: u32, rgb: [f32; 3]) {
        self.pixels[y as usize * self.width as usize + x as usize] = rgb;
    }

    /// The image as 8-bit sRGB after `tone_map` (clamped to [0, 1] first, then the sRGB
    /// transfer curve).
    pub fn to_srgb8(&self, tone_map: ToneMap) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.pixels.len() * 3);
        for p in &self.pixels {
            for &c in p {
                out.push(srgb8(tone_map.apply(c)));
            }
        }
        out
    }
}

/// How linear radiance maps to display values before the sRGB curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ToneMap {
    /// Values as they are, clipped at 1 (false-colour images, already in [0, 1]).
    Clip,
    /// Scale by 2^`exposure`, then Reinhard's x/(1+x), so highlights roll off instead of clipping.
    Reinhard {
        /// Exposure in stops.
        exposure: f32,
    },
}

impl ToneMap {
    fn apply(self, c: f32) -> f32 {
        let c = if c.is_finite() { c.max(0.0) } else { 0.0 };
        match self {
            ToneMap::Clip => c.min(1.0),
            ToneMap::Reinhard { exposure } => {
                let x = c * exposure.exp2();
                x / (1.0 + x)
            }
        }
    }
}

/// Linear [0, 1] → 8-bit sRGB (IEC 61966-2-1 transfer curve, rounded).
pub fn srgb8(linear: f32) -> u8 {
    let c = linear.clamp(0.0, 1.0);
    let v = if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (v * 255.0 + 0.5).clamp(0.0, 255.0) as u8
}

/// Encode 8-bit RGB rows (`3·width·height` bytes) as a PNG tagged sRGB.
pub fn encode_png_rgb8(width: u32, height: u32, rgb: &[u8]) -> Result<Vec<u8>, VizError> {
    if width == 0 || height == 0 || rgb.len() != 3 * width as usize * height as usize {
        return Err(VizError::Size {
            what: "PNG pixel buffer",
            width,
            height,
        });
    }
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let mut w = enc
            .write_header()
            .map_err(|e| VizError::Encode(e.to_string()))?;
        w.write_image_data(rgb)
            .map_err(|e| VizError::Encode(e.to_string()))?;
        w.finish().map_err(|e| VizError::Encode(e.to_string()))?;
    }
    Ok(out)
}

/// Encode an image as PNG after a tone map.
pub fn encode_png(image: &Image, tone_map: ToneMap) -> Result<Vec<u8>, VizError> {
    encode_png_rgb8(image.width, image.height, &image.to_srgb8(tone_map))
}

/// Encode an image as a linear, 32-bit float, uncompressed RGB OpenEXR file. Non-finite
/// values (none should reach here) are written as 0.
pub fn encode_exr(image: &Image) -> Result<Vec<u8>, VizError> {
    use exr::prelude::*;
    let (w, h) = (image.width as usize, image.height as usize);
    if w == 0 || h == 0 || image.pixels.len() != w * h {
        return Err(VizError::Size {
            what: "EXR image",
            width: image.width,
            height: image.height,
        });
    }
    let clean = |v: f32| if v.is_finite() { v } else { 0.0 };
    let channels = SpecificChannels::rgb(|pos: Vec2<usize>| {
        let p = image.pixels[pos.y() * w + pos.x()];
        (clean(p[0]), clean(p[1]), clean(p[2]))
    });
    let layer = Layer::new(
        (w, h),
        LayerAttributes::named("rgb"),
        Encoding::UNCOMPRESSED,
        channels,
    );
    let mut out = std::io::Cursor::new(Vec::new());
    exr::image::Image::from_layer(layer)
        .write()
        .non_parallel()
        .to_buffered(&mut out)
        .map_err(|e| VizError::Encode(e.to_string()))?;
    Ok(out.into_inner())
}

/// Decode an RGB OpenEXR file (what [`encode_exr`] writes) back into an image.
pub fn decode_exr(bytes: &[u8]) -> Result<Image, VizError> {
    use exr::prelude::{ReadChannels, ReadLayers};
    let read = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .rgb_channels(
            |res, _| Image::new(res.width() as u32, res.height() as u32),
            |img: &mut Image, pos, (r, g, b): (f32, f32, f32)| {
                img.set(pos.x() as u32, pos.y() as u32, [r, g, b])
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))
        .map_err(|e| VizError::Encode(e.to_string()))?;
    Ok(read.layer_data.channel_data.pixels)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_curve_hits_its_fixed_points() {
        assert_eq!(srgb8(0.0), 0);
        assert_eq!(srgb8(1.0), 255);
        // sRGB 128/255 decodes to linear ((128/255 + 0.055)/1.055)^2.4 = 0.21586
        assert_eq!(srgb8(0.21586), 128);
        assert_eq!(srgb8(0.2140), 127);
        assert_eq!(srgb8(f32::NAN.max(0.0)), 0);
    }

    #[test]
    fn a_png_decodes_to_its_pixels() {
        let mut img = Image::new(3, 2);
        img.set(2, 1, [1.0, 0.0, 0.5]);
        let bytes = encode_png(&img, ToneMap::Clip).expect("encodes");
        let dec = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut r = dec.read_info().expect("header");
        let mut buf = vec![0; r.output_buffer_size().expect("size")];
        let info = r.next_frame(&mut buf).expect("frame");
        assert_eq!((info.width, info.height), (3, 2));
        let last = &buf[15..18];
        assert_eq!(last, &[255, 0, srgb8(0.5)]);
        assert_eq!(&buf[0..3], &[0, 0, 0]);
    }

    #[test]
    fn an_exr_reads_back_linear() {
        let mut img = Image::new(4, 3);
        img.set(1, 2, [2.5, 0.25, 7.0]);
        let bytes = encode_exr(&img).expect("encodes");
        let back = decode_exr(&bytes).expect("decodes");
        assert_eq!((back.width, back.height), (4, 3));
        assert_eq!(back.get(1, 2), [2.5, 0.25, 7.0]);
        assert_eq!(back.get(0, 0), [0.0; 3]);
    }
}
