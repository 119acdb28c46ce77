//! Sphere renders of a measured table and of fitted models under a procedural environment
//! (docs/rendering.md): the request's settings and their bounds, and the two entry points.
//!
//! Renders are plain CPU functions, parallel over rows with the global rayon API (the service
//! calls them inside its fit pool, the CLI on rayon's default pool), and bit-identical for any
//! thread count.
//!
//! Owns: [`RenderSettings`], [`Environment`], [`Strategy`], [`render_measured`],
//! [`render_model`]. Must not touch: encoding (image.rs), the difference image
//! (difference.rs), storage or HTTP.

mod env;
mod integrator;
mod material;

pub use env::EnvLight;
pub use integrator::{BACKGROUND, FRAME_HALF, SPHERE_FILL, image_to_world};

use super::VizError;
use super::image::{Image, ToneMap};
use crate::brdf::{ModelParams, Smith};
use crate::merl::Merl;
use material::{Analytic, Measured};

/// The tone map of every PNG render, measured and model alike: Reinhard's x/(1 + x) at
/// +1 stop, which keeps MERL's dark diffuse albedos (0.02–0.3) visible and rolls the sun's and
/// the softboxes' highlights off instead of clipping them.
pub const TONE_MAP: ToneMap = ToneMap::Reinhard { exposure: 1.0 };

/// The lighting of a render request.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    Default,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
    utoipa::ToSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum Environment {
    /// A clear sky over a dim ground, with a warm sun disk (2.5° half-angle).
    #[default]
    Sky,
    /// A dim grey studio with three softboxes (key, fill, rim).
    Studio,
}

impl Environment {
    /// The lowercase name of requests and file names.
    pub fn name(self) -> &'static str {
        match self {
            Environment::Sky => "sky",
            Environment::Studio => "studio",
        }
    }

    /// The analytic environment this names.
    pub fn light(self) -> EnvLight {
        match self {
            Environment::Sky => EnvLight::sky(),
            Environment::Studio => EnvLight::studio(),
        }
    }
}

impl std::fmt::Display for Environment {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Environment {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "sky" => Ok(Environment::Sky),
            "studio" => Ok(Environment::Studio),
            other => Err(format!(
                "unknown environment '{other}': expected sky or studio"
            )),
        }
    }
}

/// Which estimator a render uses per sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Strategy {
    /// BRDF sampling only (the model's own sampler, cosine sampling for a table).
    Bsdf,
    /// Light sampling only (the environment's sampler).
    Light,
    /// One BRDF sample and one light sample, combined by the power heuristic.
    #[default]
    Mis,
}

/// The parameters of one render.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RenderSettings {
    /// Width and height in pixels.
    pub size: u32,
    /// Samples per pixel.
    pub spp: u32,
    /// The lighting.
    pub env: Environment,
    /// Seed of the per-pixel random streams.
    pub seed: u64,
    /// The estimator.
    pub strategy: Strategy,
}

impl Default for RenderSettings {
    /// 256×256 pixels, 64 samples per pixel, the sky, seed 0, MIS.
    fn default() -> Self {
        RenderSettings {
            size: 256,
            spp: 64,
            env: Environment::Sky,
            seed: 0,
            strategy: Strategy::Mis,
        }
    }
}

impl RenderSettings {
    /// Inclusive bounds of `size` (the image is size×size).
    pub const SIZE: (u32, u32) = (16, 1024);
    /// Inclusive bounds of `spp`.
    pub const SPP: (u32, u32) = (1, 1024);

    /// [`VizError::OutOfBounds`] naming `size` or `spp` when either is outside its bounds.
    pub fn check(&self) -> Result<(), VizError> {
        for (name, value, (min, max)) in [
            ("size", self.size, Self::SIZE),
            ("spp", self.spp, Self::SPP),
        ] {
            if !(min..=max).contains(&value) {
                return Err(VizError::OutOfBounds {
                    name,
                    value: u64::from(value),
                    min: u64::from(min),
                    max: u64::from(max),
                });
            }
        }
        Ok(())
    }
}

fn image(s: &RenderSettings, pixels: Vec<[f32; 3]>) -> Image {
    Image {
        width: s.size,
        height: s.size,
        pixels,
    }
}

/// The sphere rendered with a measured table (nearest-cell lookup; cosine sampling).
pub fn render_measured(merl: &Merl, s: &RenderSettings) -> Result<Image, VizError> {
    render_measured_in(merl, s, &s.env.light())
}

/// The sphere rendered with a model (its own sampler for the specular lobe).
pub fn render_model(params: &ModelParams, s: &RenderSettings) -> Result<Image, VizError> {
    render_model_in(params, s, &s.env.light())
}

/// [`render_measured`] under any [`EnvLight`] (`s.env` is ignored): the tests' hook for the
/// uniform white furnace, which is not a request option.
pub fn render_measured_in(
    merl: &Merl,
    s: &RenderSettings,
    env: &EnvLight,
) -> Result<Image, VizError> {
    s.check()?;
    let px = integrator::render(&Measured(merl), env, s.size, s.spp, s.seed, s.strategy);
    Ok(image(s, px))
}

/// [`render_model`] with an explicit Smith G form, for a fit made with the height-correlated
/// one (`render_model` uses the default separable form, as `ModelParams::to_model` does).
pub fn render_model_with(
    params: &ModelParams,
    smith: Smith,
    s: &RenderSettings,
) -> Result<Image, VizError> {
    render_model_in_with(params, smith, s, &s.env.light())
}

/// [`render_model`] under any [`EnvLight`] (`s.env` is ignored).
pub fn render_model_in(
    params: &ModelParams,
    s: &RenderSettings,
    env: &EnvLight,
) -> Result<Image, VizError> {
    render_model_in_with(params, Smith::Separable, s, env)
}

fn render_model_in_with(
    params: &ModelParams,
    smith: Smith,
    s: &RenderSettings,
    env: &EnvLight,
) -> Result<Image, VizError> {
    s.check()?;
    let model = params.to_model_with(smith)?;
    let px = integrator::render(&Analytic(model), env, s.size, s.spp, s.seed, s.strategy);
    Ok(image(s, px))
}
