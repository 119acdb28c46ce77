//! Pure microfacet math: the STD, GGX and Beckmann normal distributions (D, Smith Λ and G1,
//! importance sampling and pdfs), exact dielectric Fresnel, the Torrance–Sparrow V-cavity term,
//! the Cook–Torrance and Löw (ABC) models built from them, and the sampler of Löw's lobe.
//!
//! Owns: every formula of `docs/std-math.md`. Must not touch: I/O, files, or any other module of
//! the crate — everything here is a pure function of its arguments.
//!
//! Conventions (docs/conventions.md): local frame with n = (0, 0, 1); i and o point away from the
//! surface; h = (i+o)/‖i+o‖; denominators |i·n||o·n|; separable Smith by default; Löw's lobe
//! divided by π.

mod fresnel;
mod low_sample;
mod model;
mod ndf;
mod params;
mod sample;
pub mod special;
mod vec3;

pub use fresnel::{fresnel_conductor, fresnel_dielectric, g_ts};
pub use model::{CookTorrance, FresnelTerm, Low, Model, Smith, Terms};
pub use ndf::{Beckmann, Distribution, Ggx, STD_BECKMANN_ABOVE, Std};
pub use params::{ModelKind, ModelParams, domain};
pub use sample::pdf_reflected;
pub use vec3::Vec3;

/// A number as messages and tables print it: the shortest form that round-trips, with an
/// exponent from 1e16 on (where the plain form spells out every digit: γ = 1e300 would take
/// 301 characters).
pub fn display_number(x: &f64) -> String {
    if x.is_finite() && x.abs() >= 1e16 {
        format!("{x:e}")
    } else {
        x.to_string()
    }
}

/// Why a parameter set or a distribution could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BrdfError {
    /// A value outside its allowed range (or not finite).
    #[error("parameter {name} = {} is outside the allowed range {range}", display_number(.value))]
    OutOfRange {
        /// The parameter, e.g. `sigma` or `rho (green)`.
        name: String,
        /// The rejected value.
        value: f64,
        /// The allowed range, as text.
        range: &'static str,
    },
    /// A parameter the model needs is absent.
    #[error("parameter {name} is required by model {model}")]
    Missing {
        /// The parameter.
        name: &'static str,
        /// The model.
        model: &'static str,
    },
    /// A parameter the model does not use is present.
    #[error("parameter {name} is not used by model {model}; leave it out")]
    Unused {
        /// The parameter.
        name: &'static str,
        /// The model.
        model: &'static str,
    },
    /// Parameters that exclude each other are both present.
    #[error("{what}")]
    Conflict {
        /// Which parameters, and what to do.
        what: &'static str,
    },
}
