//! The user-facing parameter set of a model, in the JSON shape that `facetfit fit` prints and
//! `facetfit score --params` reads:
//! `{"model", "rho":[r,g,b], "ks":[r,g,b] or "A":[r,g,b], "ni", "sigma", "gamma" (null for
//! Beckmann), "B", "C"}`; a conductor Fresnel term has `"eta":[r,g,b], "kappa":[r,g,b]` instead
//! of `"ni"`.
//!
//! This is plain data; validation into an evaluable model lives beside the models.

use serde::{Deserialize, Serialize};

/// Which model a parameter set describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[derive(utoipa::ToSchema)]
#[schema(description = "A model name.")]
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
    /// Real refractive index of the dielectric Fresnel term (absent for a conductor).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ni: Option<f64>,
    /// Real part η of the conductor's complex index per channel (absent for a dielectric).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eta: Option<[f64; 3]>,
    /// Imaginary part κ of the conductor's complex index per channel (absent for a dielectric).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kappa: Option<[f64; 3]>,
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

use super::BrdfError;
use super::model::{CookTorrance, FresnelTerm, Low, Model, Smith};
use super::ndf::{Beckmann, Distribution, Ggx, Std};

/// The model domain (docs/conventions.md, Bounds), as `(name, lower, upper)`; the GA and the
/// fast path search inside it. γ is the exception: the model accepts any finite γ > 3/2 (see
/// [`ModelParams::check_user_range`]).
pub mod domain {
    /// ρ per channel.
    pub const RHO: (f64, f64) = (0.0, 1.0);
    /// ρs per channel.
    pub const KS: (f64, f64) = (0.0, 3.0);
    /// Refractive index.
    pub const NI: (f64, f64) = (1.0, 3.0);
    /// Real part η of a conductor's complex index, per channel (silver's 0.13 to chromium's 3.18
    /// and beyond, in the visible).
    pub const ETA: (f64, f64) = (0.05, 4.0);
    /// Imaginary part κ of a conductor's complex index, per channel; κ = 0 is a dielectric.
    pub const KAPPA: (f64, f64) = (0.0, 10.0);
    /// Roughness σ.
    pub const SIGMA: (f64, f64) = (0.005, 1.0);
    /// The user-facing γ range (1.5, 50] (the seed's fitted range); the lower end is open.
    pub const GAMMA_USER: (f64, f64) = (1.5, 50.0);
    /// Löw's A per channel.
    pub const A: (f64, f64) = (0.0, 100.0);
    /// Löw's B.
    pub const B: (f64, f64) = (0.0, 1e5);
    /// Löw's C.
    pub const C: (f64, f64) = (0.0, 2.0);
}

const CHANNELS: [&str; 3] = ["red", "green", "blue"];

fn check_closed(name: &str, v: f64, (lo, hi): (f64, f64)) -> Result<(), BrdfError> {
    // NaN fails both comparisons and is rejected here too.
    if v >= lo && v <= hi {
        Ok(())
    } else {
        Err(BrdfError::OutOfRange {
            name: name.to_string(),
            value: v,
            range: leak_range(lo, hi),
        })
    }
}

/// The closed ranges of [`domain`] as static text (a fixed, small set).
fn leak_range(lo: f64, hi: f64) -> &'static str {
    match (lo, hi) {
        (0.0, 1.0) => "[0, 1]",
        (0.0, 3.0) => "[0, 3]",
        (1.0, 3.0) => "[1, 3]",
        (0.005, 1.0) => "[0.005, 1]",
        (0.0, 100.0) => "[0, 100]",
        (0.0, 1e5) => "[0, 100000]",
        (0.0, 2.0) => "[0, 2]",
        (0.05, 4.0) => "[0.05, 4]",
        (0.0, 10.0) => "[0, 10]",
        _ => "the documented domain",
    }
}

fn check_rgb(name: &str, v: &[f64; 3], range: (f64, f64)) -> Result<(), BrdfError> {
    for (c, x) in CHANNELS.iter().zip(v) {
        check_closed(&format!("{name} ({c})"), *x, range)?;
    }
    Ok(())
}

fn required<T: Copy>(v: Option<T>, name: &'static str, model: ModelKind) -> Result<T, BrdfError> {
    v.ok_or(BrdfError::Missing {
        name,
        model: model.name(),
    })
}

fn unused<T>(v: &Option<T>, name: &'static str, model: ModelKind) -> Result<(), BrdfError> {
    if v.is_some() {
        Err(BrdfError::Unused {
            name,
            model: model.name(),
        })
    } else {
        Ok(())
    }
}

impl ModelParams {
    /// A Cook–Torrance parameter set: `model` is STD, GGX or Beckmann and `gamma` STD's γ
    /// (2 for GGX, `None` for Beckmann).
    pub fn cook_torrance(
        model: ModelKind,
        rho: [f64; 3],
        ks: [f64; 3],
        ni: f64,
        sigma: f64,
        gamma: Option<f64>,
    ) -> Self {
        ModelParams {
            model,
            rho,
            ks: Some(ks),
            a: None,
            ni: Some(ni),
            eta: None,
            kappa: None,
            sigma: Some(sigma),
            gamma,
            b: None,
            c: None,
        }
    }

    /// A Löw parameter set.
    pub fn low(rho: [f64; 3], a: [f64; 3], ni: f64, b: f64, c: f64) -> Self {
        ModelParams {
            model: ModelKind::Low,
            rho,
            ks: None,
            a: Some(a),
            ni: Some(ni),
            eta: None,
            kappa: None,
            sigma: None,
            gamma: None,
            b: Some(b),
            c: Some(c),
        }
    }

    /// The same parameters with the given Fresnel term in place of the present one.
    pub fn with_fresnel(mut self, fresnel: FresnelTerm) -> Self {
        (self.ni, self.eta, self.kappa) = match fresnel {
            FresnelTerm::Dielectric { ni } => (Some(ni), None, None),
            FresnelTerm::Conductor { eta, kappa } => (None, Some(eta), Some(kappa)),
        };
        self
    }

    /// The Fresnel term: `ni` alone is a dielectric, `eta` and `kappa` together a conductor
    /// (docs/conventions.md, Fresnel); the error says which field is missing or extra. Values
    /// are checked against the domain, each named with its channel.
    pub fn fresnel_term(&self) -> Result<FresnelTerm, BrdfError> {
        let kind = self.model;
        match (self.ni, self.eta, self.kappa) {
            (Some(ni), None, None) => {
                check_closed("ni", ni, domain::NI)?;
                Ok(FresnelTerm::Dielectric { ni })
            }
            (None, Some(eta), Some(kappa)) => {
                check_rgb("eta", &eta, domain::ETA)?;
                check_rgb("kappa", &kappa, domain::KAPPA)?;
                Ok(FresnelTerm::Conductor { eta, kappa })
            }
            (Some(_), Some(_), _) | (Some(_), _, Some(_)) => Err(BrdfError::Conflict {
                what: "ni (a dielectric) and eta, kappa (a conductor) are exclusive; give one",
            }),
            (None, None, None) => Err(BrdfError::Missing {
                name: "ni (or eta and kappa for a conductor)",
                model: kind.name(),
            }),
            (None, Some(_), None) => Err(BrdfError::Missing {
                name: "kappa (a conductor needs eta and kappa)",
                model: kind.name(),
            }),
            (None, None, Some(_)) => Err(BrdfError::Missing {
                name: "eta (a conductor needs eta and kappa)",
                model: kind.name(),
            }),
        }
    }

    /// The Fresnel parameters as text: `ni = x`, or `eta = [r, g, b]  kappa = [r, g, b]`.
    pub fn fresnel_text(&self) -> String {
        let mut parts = Vec::new();
        if let Some(ni) = self.ni {
            parts.push(format!("ni = {ni}"));
        }
        if let Some(eta) = self.eta {
            parts.push(format!("eta = {eta:?}"));
        }
        if let Some(kappa) = self.kappa {
            parts.push(format!("kappa = {kappa:?}"));
        }
        parts.join("  ")
    }

    /// The same parameters with every −0.0 made +0.0 (x + 0.0 changes no other value, NaN
    /// included): a factor solved to zero can come out as −0.0, and no output shows one.
    pub fn without_negative_zeros(self) -> Self {
        let z = |x: f64| x + 0.0;
        let z3 = |v: [f64; 3]| v.map(z);
        ModelParams {
            model: self.model,
            rho: z3(self.rho),
            ks: self.ks.map(z3),
            a: self.a.map(z3),
            ni: self.ni.map(z),
            eta: self.eta.map(z3),
            kappa: self.kappa.map(z3),
            sigma: self.sigma.map(z),
            gamma: self.gamma.map(z),
            b: self.b.map(z),
            c: self.c.map(z),
        }
    }

    /// Validate every parameter against the model domain (docs/conventions.md, Bounds) and build
    /// the evaluable model, with the default separable Smith G.
    ///
    /// Domain: ρ ∈ [0,1], ρs ∈ [0,3], ni ∈ [1,3], σ ∈ [0.005,1], A ∈ [0,100], B ∈ [0,1e5],
    /// C ∈ [0,2]; γ finite and > 1.5 for `std` (γ = null on `std` is the Beckmann limit and
    /// uses the exact Beckmann code path), absent or 2 for `ggx`, absent for `beckmann`.
    /// Fields that the model does not use must be absent. The error names the parameter and
    /// its allowed range. γ above 50 is accepted here (the fitter may return it); see
    /// [`Self::check_user_range`] for the narrower user-facing range.
    pub fn to_model(&self) -> Result<Model, BrdfError> {
        self.to_model_with(Smith::Separable)
    }

    /// [`Self::to_model`] with an explicit Smith G form (ignored by Löw's model).
    pub fn to_model_with(&self, smith: Smith) -> Result<Model, BrdfError> {
        let kind = self.model;
        check_rgb("rho", &self.rho, domain::RHO)?;
        let fresnel = self.fresnel_term()?;
        if kind == ModelKind::Low {
            return self.build_low(fresnel);
        }
        unused(&self.a, "A", kind)?;
        unused(&self.b, "B", kind)?;
        unused(&self.c, "C", kind)?;
        let ks = required(self.ks, "ks", kind)?;
        check_rgb("ks", &ks, domain::KS)?;
        let sigma = required(self.sigma, "sigma", kind)?;
        check_closed("sigma", sigma, domain::SIGMA)?;
        let dist: Distribution = match (kind, self.gamma) {
            (ModelKind::Std, Some(g)) => {
                // Smith's Λ is infinite for γ ≤ 3/2: no model exists there.
                if !(g.is_finite() && g > 1.5) {
                    return Err(BrdfError::OutOfRange {
                        name: "gamma".to_string(),
                        value: g,
                        range: "(1.5, ∞) (finite; null means the Beckmann limit)",
                    });
                }
                Std::isotropic(sigma, g)?.into()
            }
            (ModelKind::Std, None) | (ModelKind::Beckmann, None) => {
                Beckmann::isotropic(sigma)?.into()
            }
            (ModelKind::Ggx, None) => Ggx::isotropic(sigma)?.into(),
            (ModelKind::Ggx, Some(2.0)) => Ggx::isotropic(sigma)?.into(),
            (ModelKind::Ggx, Some(g)) => {
                return Err(BrdfError::OutOfRange {
                    name: "gamma".to_string(),
                    value: g,
                    range: "2 or null (GGX is STD at γ = 2)",
                });
            }
            (ModelKind::Beckmann, Some(g)) => {
                return Err(BrdfError::OutOfRange {
                    name: "gamma".to_string(),
                    value: g,
                    range: "null (Beckmann is STD at γ = ∞)",
                });
            }
            (ModelKind::Low, _) => return self.build_low(fresnel),
        };
        Ok(Model::CookTorrance(CookTorrance {
            rho: self.rho,
            ks,
            fresnel,
            dist,
            smith,
        }))
    }

    /// Löw's model: A, B, C required, the Cook–Torrance fields absent (ρ and the Fresnel term
    /// already checked).
    fn build_low(&self, fresnel: FresnelTerm) -> Result<Model, BrdfError> {
        let kind = self.model;
        unused(&self.ks, "ks", kind)?;
        unused(&self.sigma, "sigma", kind)?;
        unused(&self.gamma, "gamma", kind)?;
        let a = required(self.a, "A", kind)?;
        check_rgb("A", &a, domain::A)?;
        let b = required(self.b, "B", kind)?;
        check_closed("B", b, domain::B)?;
        let c = required(self.c, "C", kind)?;
        check_closed("C", c, domain::C)?;
        Ok(Model::Low(Low {
            rho: self.rho,
            a,
            fresnel,
            b,
            c,
        }))
    }

    /// The user-facing γ range (docs/conventions.md, Bounds), γ ∈ (1.5, 50] (the seed's fitted
    /// range), for parameters a person types (`facetfit synth` and `facetfit eval` warn outside
    /// it). It is separate from [`Self::to_model`] because the `fast` preset searches γ up to ∞
    /// and its fits must stay evaluable.
    pub fn check_user_range(&self) -> Result<(), BrdfError> {
        if let (ModelKind::Std, Some(g)) = (self.model, self.gamma) {
            let (lo, hi) = domain::GAMMA_USER;
            if !(g > lo && g <= hi) {
                return Err(BrdfError::OutOfRange {
                    name: "gamma".to_string(),
                    value: g,
                    range: "(1.5, 50] (the user-facing range; null means Beckmann)",
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ct(kind: ModelKind, gamma: Option<f64>) -> ModelParams {
        ModelParams {
            model: kind,
            rho: [0.1, 0.2, 0.3],
            ks: Some([1.0, 1.0, 1.0]),
            a: None,
            ni: Some(1.5),
            eta: None,
            kappa: None,
            sigma: Some(0.3),
            gamma,
            b: None,
            c: None,
        }
    }

    #[test]
    fn builds_each_model_and_rejects_outside_the_domain() {
        let m = ct(ModelKind::Std, Some(1.6)).to_model().unwrap();
        assert!(matches!(
            m,
            Model::CookTorrance(CookTorrance {
                dist: Distribution::Std(_),
                ..
            })
        ));
        let m = ct(ModelKind::Std, None).to_model().unwrap();
        assert!(matches!(
            m,
            Model::CookTorrance(CookTorrance {
                dist: Distribution::Beckmann(_),
                ..
            })
        ));
        assert!(ct(ModelKind::Ggx, None).to_model().is_ok());
        assert!(ct(ModelKind::Ggx, Some(3.0)).to_model().is_err());
        assert!(ct(ModelKind::Beckmann, Some(3.0)).to_model().is_err());
        // γ above the user range is a valid model but fails the user-range check.
        let p = ct(ModelKind::Std, Some(1e4));
        assert!(p.to_model().is_ok());
        let e = p.check_user_range().unwrap_err().to_string();
        assert!(e.contains("gamma") && e.contains("(1.5, 50]"), "{e}");
        assert!(ct(ModelKind::Std, Some(1.5)).to_model().is_err());

        let mut p = ct(ModelKind::Std, Some(2.0));
        p.ni = Some(3.5);
        let e = p.to_model().unwrap_err().to_string();
        assert!(e.contains("ni") && e.contains("[1, 3]"), "{e}");
        let mut p = ct(ModelKind::Std, Some(2.0));
        p.sigma = Some(0.001);
        let e = p.to_model().unwrap_err().to_string();
        assert!(e.contains("sigma") && e.contains("[0.005, 1]"), "{e}");
        let mut p = ct(ModelKind::Std, Some(2.0));
        p.rho[1] = f64::NAN;
        let e = p.to_model().unwrap_err().to_string();
        assert!(e.contains("rho (green)"), "{e}");
        let mut p = ct(ModelKind::Std, Some(2.0));
        p.ks = Some([0.0, 3.1, 0.0]);
        assert!(p.to_model().unwrap_err().to_string().contains("ks (green)"));

        let low = ModelParams {
            model: ModelKind::Low,
            rho: [0.1, 0.1, 0.1],
            ks: None,
            a: Some([10.0, 10.0, 10.0]),
            ni: Some(1.5),
            eta: None,
            kappa: None,
            sigma: None,
            gamma: None,
            b: Some(100.0),
            c: Some(0.5),
        };
        assert!(matches!(low.to_model().unwrap(), Model::Low(_)));
        let mut bad = low.clone();
        bad.c = Some(2.5);
        assert!(bad.to_model().unwrap_err().to_string().contains("C"));
        let mut bad = low.clone();
        bad.b = None;
        assert!(bad.to_model().unwrap_err().to_string().contains("B"));
        let mut bad = low;
        bad.sigma = Some(0.3);
        assert!(bad.to_model().unwrap_err().to_string().contains("sigma"));
    }

    #[test]
    fn negative_zeros_become_positive_and_nothing_else_changes() {
        let p = ModelParams::low([-0.0, 0.5, 0.0], [-0.0; 3], 1.5, -0.0, 2.0);
        let q = p.clone().without_negative_zeros();
        let s = serde_json::to_string(&q).unwrap();
        assert!(!s.contains("-0"), "{s}");
        assert_eq!(q, p, "−0.0 == +0.0, and every other value is unchanged");
        let p = ct(ModelKind::Std, Some(1.6000000000000003));
        assert_eq!(
            serde_json::to_string(&p.clone().without_negative_zeros()).unwrap(),
            serde_json::to_string(&p).unwrap()
        );
    }

    #[test]
    fn json_shape_round_trips() {
        let p = ct(ModelKind::Std, None);
        let s = serde_json::to_string(&p).unwrap();
        assert!(s.contains("\"gamma\":null"), "{s}");
        let back: ModelParams = serde_json::from_str(&s).unwrap();
        assert_eq!(back, p);
    }

    #[test]
    fn conductor_params_round_trip_and_name_what_is_wrong() {
        let eta = [0.18, 0.43, 1.3];
        let kappa = [3.42, 2.46, 1.85];
        let p = ct(ModelKind::Ggx, None).with_fresnel(FresnelTerm::Conductor { eta, kappa });
        let s = serde_json::to_string(&p).unwrap();
        assert!(
            s.contains("\"eta\":[0.18,0.43,1.3]") && !s.contains("\"ni\""),
            "{s}"
        );
        let back: ModelParams = serde_json::from_str(&s).unwrap();
        assert_eq!(back, p);
        assert!(matches!(
            back.to_model().unwrap(),
            Model::CookTorrance(CookTorrance {
                fresnel: FresnelTerm::Conductor { .. },
                ..
            })
        ));
        // a dielectric's JSON is unchanged: "ni" and no eta, kappa
        let d = serde_json::to_string(&ct(ModelKind::Ggx, None)).unwrap();
        assert!(
            d.contains("\"ni\":1.5") && !d.contains("eta") && !d.contains("kappa"),
            "{d}"
        );
        let err = |q: &ModelParams| q.to_model().unwrap_err().to_string();
        let mut q = p.clone();
        q.kappa = None;
        assert!(err(&q).contains("kappa"), "{}", err(&q));
        let mut q = p.clone();
        q.eta = None;
        assert!(err(&q).contains("eta"), "{}", err(&q));
        let mut q = p.clone();
        q.ni = Some(1.5);
        assert!(err(&q).contains("exclusive"), "{}", err(&q));
        let mut q = p.clone();
        q.ni = None;
        q.eta = None;
        q.kappa = None;
        assert!(err(&q).contains("ni (or eta and kappa"), "{}", err(&q));
        let mut q = p.clone();
        q.eta = Some([0.18, 4.5, 1.3]);
        let e = err(&q);
        assert!(e.contains("eta (green)") && e.contains("[0.05, 4]"), "{e}");
        let mut q = p.clone();
        q.kappa = Some([3.0, 2.0, -0.1]);
        let e = err(&q);
        assert!(e.contains("kappa (blue)") && e.contains("[0, 10]"), "{e}");
        let low = ModelParams::low([0.1; 3], [1.0; 3], 1.5, 10.0, 1.0)
            .with_fresnel(FresnelTerm::Conductor { eta, kappa });
        assert!(matches!(
            low.to_model().unwrap(),
            Model::Low(Low {
                fresnel: FresnelTerm::Conductor { .. },
                ..
            })
        ));
    }
}
