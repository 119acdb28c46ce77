//! The user-facing parameter set of a model, in the JSON shape that `facetfit fit` prints and
//! `facetfit score --params` reads:
//! `{"model", "rho":[r,g,b], "ks":[r,g,b] or "A":[r,g,b], "ni", "sigma", "gamma" (null for
//! Beckmann), "B", "C"}`.
//!
//! This is plain data; validation into an evaluable model lives beside the models.

use serde::{Deserialize, Serialize};

/// Which model a parameter set describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// Cook–Torrance with the STD distribution (σ, γ); γ = null means the Beckmann limit γ = ∞.
    Std,
    /// Cook–Torrance with GGX (STD at γ = 2).
    Ggx,
    /// Cook–Torrance with Beckmann (STD as γ → ∞), its own exact code path.
    Beckmann,
    /// Löw et al.'s ABC model with the Torrance–Sparrow V-cavity term.
    Low,
}

impl ModelKind {
    /// All four models, in the order the tables list them.
    pub const ALL: [ModelKind; 4] = [
        ModelKind::Std,
        ModelKind::Ggx,
        ModelKind::Beckmann,
        ModelKind::Low,
    ];

    /// The lowercase name used on the command line, in JSON and in the API.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Std => "std",
            ModelKind::Ggx => "ggx",
            ModelKind::Beckmann => "beckmann",
            ModelKind::Low => "low",
        }
    }
}

impl std::fmt::Display for ModelKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ModelKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "std" => Ok(ModelKind::Std),
            "ggx" => Ok(ModelKind::Ggx),
            "beckmann" => Ok(ModelKind::Beckmann),
            "low" | "löw" | "abc" => Ok(ModelKind::Low),
            other => Err(format!(
                "unknown model '{other}': expected one of std, ggx, beckmann, low"
            )),
        }
    }
}

/// A model's parameters, RGB where the model is per channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelParams {
    /// The model.
    pub model: ModelKind,
    /// Diffuse albedo ρ per channel (the Lambertian term is ρ/π).
    pub rho: [f64; 3],
    /// Cook–Torrance specular factor ρs per channel (absent for Löw).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ks: Option<[f64; 3]>,
    /// Löw's lobe height A per channel (absent for Cook–Torrance).
    #[serde(rename = "A", default, skip_serializing_if = "Option::is_none")]
    pub a: Option<[f64; 3]>,
    /// Real refractive index of the dielectric Fresnel term.
    pub ni: f64,
    /// Roughness σ of the distribution (Cook–Torrance models).
    #[serde(default)]
    pub sigma: Option<f64>,
    /// STD shape γ; 2 for GGX; null for Beckmann (γ = ∞).
    #[serde(default)]
    pub gamma: Option<f64>,
    /// Löw's B.
    #[serde(rename = "B", default)]
    pub b: Option<f64>,
    /// Löw's C.
    #[serde(rename = "C", default)]
    pub c: Option<f64>,
}
