//! The fitting engine's public contract: the options a fit is run with (all recorded with the
//! result), the progress reports it emits, and the per-model result. The service (`jobs`, `api`,
//! `store`) depends only on these types and on [`super::fit_material`].
//!
//! Owns: the contract types and their defaults. Must not touch: the algorithms.

use super::samples::{SampleSpec, SampleSpecError};
use crate::brdf::{ModelKind, ModelParams};
use serde::{Deserialize, Serialize};

/// The three presets (docs/conventions.md, Presets).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, Default,
)]
#[serde(rename_all = "lowercase")]
#[derive(clap::ValueEnum, utoipa::ToSchema)]
#[schema(
    description = "A preset name: `fast` (the default), `thorough` (the fast engine spending about 10 times more) or `paper` (the seed's GA)."
)]
pub enum Preset {
    /// The default: reach the paper preset's ε or lower in the least time.
    #[default]
    Fast,
    /// The fast preset's engine spending about 10× more: more screened points, more distinct
    /// regions, every one polished on the full set to convergence. The in-project "best
    /// known" that `fast` is measured against.
    Thorough,
    /// The seed's genetic algorithm exactly (population 5,000, 100 loops).
    Paper,
}

impl Preset {
    /// The lowercase name.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Fast => "fast",
            Preset::Thorough => "thorough",
            Preset::Paper => "paper",
        }
    }

    /// Whether the preset runs the search engine of `fast.rs` (fast and thorough) rather than
    /// the seed's GA.
    pub fn is_search(self) -> bool {
        self != Preset::Paper
    }
}

impl std::fmt::Display for Preset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Preset {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "fast" => Ok(Preset::Fast),
            "thorough" => Ok(Preset::Thorough),
            "paper" => Ok(Preset::Paper),
            other => Err(format!(
                "unknown preset '{other}': expected one of fast, thorough, paper"
            )),
        }
    }
}

/// Where the model is evaluated for each pair of the sample set (docs/conventions.md, Binning
/// floor).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
#[derive(clap::ValueEnum)]
pub enum Comparison {
    /// At the exact pair (i, o), against the value of the pair's MERL cell: the seed's way. A
    /// perfect model still scores ε > 0 (the binning floor).
    #[default]
    #[value(alias = "exact")]
    ExactPair,
    /// At the centre of the pair's MERL cell: no binning floor (ε of the true parameters of a
    /// synthetic file is 0 to round-off). Needs the nearest-cell lookup.
    #[value(alias = "cell-center", alias = "centre")]
    CellCentre,
}

/// How the measured value of a pair is read from the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
#[derive(clap::ValueEnum)]
pub enum Lookup {
    /// The reference nearest-cell lookup.
    #[default]
    Nearest,
    /// Trilinear interpolation between bin centres.
    Trilinear,
}

/// The Smith masking–shadowing form of the Cook–Torrance models.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
#[derive(clap::ValueEnum)]
pub enum SmithForm {
    /// G1(i)·G1(o), the default (docs/conventions.md, Smith form).
    #[default]
    #[value(alias = "uncorrelated")]
    Separable,
    /// 1/(1 + Λ(i) + Λ(o)).
    #[value(alias = "correlated")]
    HeightCorrelated,
}

impl From<SmithForm> for crate::brdf::Smith {
    fn from(s: SmithForm) -> Self {
        match s {
            SmithForm::Separable => crate::brdf::Smith::Separable,
            SmithForm::HeightCorrelated => crate::brdf::Smith::HeightCorrelated,
        }
    }
}

/// The Fresnel term a fit uses (docs/conventions.md, Fresnel).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
#[derive(clap::ValueEnum, utoipa::ToSchema)]
#[schema(
    description = "The Fresnel term: `dielectric` (the default, the seed's real index ni) or \
`conductor` (a complex index η + iκ per channel; fast engine only)."
)]
pub enum Fresnel {
    /// The seed's exact dielectric Fresnel with one real index ni.
    #[default]
    Dielectric,
    /// The exact conductor Fresnel with a complex index η_c + iκ_c per channel; κ = 0 is the
    /// dielectric.
    Conductor,
}

impl Fresnel {
    /// The lowercase name.
    pub fn name(self) -> &'static str {
        match self {
            Fresnel::Dielectric => "dielectric",
            Fresnel::Conductor => "conductor",
        }
    }
}

/// How the diffuse ρ is obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RhoRule {
    /// The seed's rule: ρ = π × the mean of the measured values over the valid pairs of the
    /// sample set at normal incidence (θi = 0; the lowest incidence angle with valid pairs when
    /// θi = 0 has none, with a warning). It includes the specular peak.
    NormalIncidenceMean,
    /// Fitted with the specular factor: the exact L1-optimal (ρ, factor) per channel.
    Fitted,
}

/// Parameter bounds of the search (the ranges of docs/conventions.md, Bounds, by default; each must lie inside them,
/// since the results must be valid `ModelParams`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    /// Refractive index [lo, hi].
    #[serde(default = "b_ni")]
    pub ni: [f64; 2],
    /// Roughness σ [lo, hi].
    #[serde(default = "b_sigma")]
    pub sigma: [f64; 2],
    /// STD γ (lo, hi] for the paper preset; the fast preset searches (lo, ∞].
    #[serde(default = "b_gamma")]
    pub gamma: [f64; 2],
    /// Upper bound of ρ.
    #[serde(default = "b_one")]
    pub rho_max: f64,
    /// Upper bound of ρs.
    #[serde(default = "b_ks")]
    pub ks_max: f64,
    /// Upper bound of Löw's A.
    #[serde(default = "b_a")]
    pub a_max: f64,
    /// Upper bound of Löw's B.
    #[serde(default = "b_b")]
    pub b_max: f64,
    /// Upper bound of Löw's C.
    #[serde(default = "b_c")]
    pub c_max: f64,
    /// Conductor Fresnel: η of every channel [lo, hi].
    #[serde(default = "b_eta")]
    pub eta: [f64; 2],
    /// Conductor Fresnel: κ of every channel [lo, hi].
    #[serde(default = "b_kappa")]
    pub kappa: [f64; 2],
}

fn b_ni() -> [f64; 2] {
    [1.0, 3.0]
}
fn b_sigma() -> [f64; 2] {
    [0.005, 1.0]
}
fn b_gamma() -> [f64; 2] {
    [1.5, 50.0]
}
fn b_one() -> f64 {
    1.0
}
fn b_ks() -> f64 {
    3.0
}
fn b_a() -> f64 {
    100.0
}
fn b_b() -> f64 {
    1e5
}
fn b_c() -> f64 {
    2.0
}
fn b_eta() -> [f64; 2] {
    [crate::brdf::domain::ETA.0, crate::brdf::domain::ETA.1]
}
fn b_kappa() -> [f64; 2] {
    [crate::brdf::domain::KAPPA.0, crate::brdf::domain::KAPPA.1]
}

impl Default for Bounds {
    fn default() -> Self {
        Bounds {
            ni: b_ni(),
            sigma: b_sigma(),
            gamma: b_gamma(),
            rho_max: b_one(),
            ks_max: b_ks(),
            a_max: b_a(),
            b_max: b_b(),
            c_max: b_c(),
            eta: b_eta(),
            kappa: b_kappa(),
        }
    }
}

impl Bounds {
    /// Check the bounds lie inside the model domain and are ordered.
    pub fn validate(&self) -> Result<(), BoundsError> {
        use crate::brdf::domain;
        let within = |name: &'static str, [lo, hi]: [f64; 2], (dlo, dhi): (f64, f64)| {
            if lo.is_finite() && hi.is_finite() && dlo <= lo && lo < hi && hi <= dhi {
                Ok(())
            } else {
                Err(BoundsError {
                    name,
                    range: [lo, hi],
                    domain: [dlo, dhi],
                })
            }
        };
        within("ni", self.ni, domain::NI)?;
        within("sigma", self.sigma, domain::SIGMA)?;
        within("gamma", self.gamma, (1.5, f64::MAX))?;
        within("rho_max", [0.0, self.rho_max], domain::RHO)?;
        within("ks_max", [0.0, self.ks_max], domain::KS)?;
        within("a_max", [0.0, self.a_max], domain::A)?;
        within("b_max", [0.0, self.b_max], domain::B)?;
        within("c_max", [0.0, self.c_max], domain::C)?;
        within("eta", self.eta, domain::ETA)?;
        within("kappa", self.kappa, domain::KAPPA)?;
        Ok(())
    }
}

/// A bound that is unordered or reaches outside the model's domain.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("bounds.{name} = [{}, {}] must be ordered and inside [{}, {}]", range[0], range[1], domain[0], domain[1])]
pub struct BoundsError {
    /// The bound's name.
    pub name: &'static str,
    /// Its range as given.
    pub range: [f64; 2],
    /// The domain it must lie in.
    pub domain: [f64; 2],
}

/// Everything that determines a fit besides the material bytes. Two requests with equal
/// normalised options ([`FitOptions::resolved`]) on the same bytes give bit-identical results.
/// Every field but the first three may be omitted (serde defaults); `None` means "the preset's
/// choice", which [`FitOptions::resolved`] fills in and every result records.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitOptions {
    /// Models to fit, in order.
    pub models: Vec<ModelKind>,
    /// Preset.
    pub preset: Preset,
    /// Seed of every random stream.
    pub seed: u64,
    /// The sample set: counts and angle cut-offs (default 40 × 1,229, θi ≤ 87.75°, θo ≤ 90°).
    #[serde(default)]
    pub samples: SampleSpec,
    /// Where the model is evaluated (default: the exact pair).
    #[serde(default)]
    pub comparison: Comparison,
    /// How measured values are read (default: nearest cell).
    #[serde(default)]
    pub lookup: Lookup,
    /// Smith form of the Cook–Torrance models (default: separable).
    #[serde(default)]
    pub smith: SmithForm,
    /// The Fresnel term (default: dielectric; options stored without it are dielectric).
    #[serde(default)]
    pub fresnel: Fresnel,
    /// Diffuse rule; `None`: the preset's (fast: fitted; paper: the seed's normal-incidence mean).
    #[serde(default)]
    pub rho_rule: Option<RhoRule>,
    /// Whether the red specular factor is fitted; `None`: the preset's (fast: yes; paper: no,
    /// fixed to 1 for Cook–Torrance as in the seed; Löw's red A is always fitted).
    #[serde(default)]
    pub fit_red_ks: Option<bool>,
    /// Whether the shape search scores a shape by the ε of all three channels (each with its exact
    /// factors) instead of the red channel alone; `None`: the preset's (fast: all three, since
    /// the shape is common to the channels and a red-only optimum can explain red's diffuse
    /// with a broad lobe that fails green and blue; paper: red alone, as in the seed).
    #[serde(default)]
    pub shape_on_all_channels: Option<bool>,
    /// Population; `None`: the preset's (paper 5,000; fast 24 screened points; thorough 1,000).
    #[serde(default)]
    pub population: Option<usize>,
    /// GA loops; `None`: the preset's (paper 100; unused by fast).
    #[serde(default)]
    pub generations: Option<u32>,
    /// Fast and thorough: local searches started from the best screened points of distinct
    /// regions; `None`: fast 2 (STD 1, its search also starts from the GGX and Beckmann
    /// optima), thorough 16.
    #[serde(default)]
    pub polish_starts: Option<usize>,
    /// Fast and thorough: evaluation budget of each local search; `None`: fast 300, thorough
    /// 3,000.
    #[serde(default)]
    pub polish_evals: Option<u64>,
    /// Parameter bounds (the ranges of docs/conventions.md, Bounds, by default).
    #[serde(default)]
    pub bounds: Bounds,
}

impl Default for FitOptions {
    /// All four models, fast preset, seed 0, every other option at its default.
    fn default() -> Self {
        FitOptions {
            models: ModelKind::ALL.to_vec(),
            preset: Preset::Fast,
            seed: 0,
            samples: SampleSpec::default(),
            comparison: Comparison::default(),
            lookup: Lookup::default(),
            smith: SmithForm::default(),
            fresnel: Fresnel::default(),
            rho_rule: None,
            fit_red_ks: None,
            shape_on_all_channels: None,
            population: None,
            generations: None,
            polish_starts: None,
            polish_evals: None,
            bounds: Bounds::default(),
        }
    }
}

impl FitOptions {
    /// The options with every preset-dependent choice filled in (what a result records).
    pub fn resolved(&self) -> FitOptions {
        let paper = self.preset == Preset::Paper;
        // (paper, fast, thorough)
        let by = |p: u64, f: u64, t: u64| match self.preset {
            Preset::Paper => p,
            Preset::Fast => f,
            Preset::Thorough => t,
        };
        FitOptions {
            rho_rule: Some(self.rho_rule.unwrap_or(if paper {
                RhoRule::NormalIncidenceMean
            } else {
                RhoRule::Fitted
            })),
            fit_red_ks: Some(self.fit_red_ks.unwrap_or(!paper)),
            shape_on_all_channels: Some(self.shape_on_all_channels.unwrap_or(!paper)),
            population: Some(self.population.unwrap_or(by(5000, 24, 1000) as usize)),
            generations: Some(self.generations.unwrap_or(by(100, 0, 0) as u32)),
            polish_starts: Some(self.polish_starts.unwrap_or(by(0, 2, 16) as usize)),
            polish_evals: Some(self.polish_evals.unwrap_or(by(0, 300, 3000))),
            ..self.clone()
        }
    }

    /// Check everything a request can get wrong; the message names the option.
    pub fn validate(&self) -> Result<(), FitError> {
        let bad = |m: String| Err(FitError::InvalidOptions(m));
        if self.models.is_empty() {
            return bad("models must name at least one model".into());
        }
        let mut seen = self.models.clone();
        seen.sort();
        seen.dedup();
        if seen.len() != self.models.len() {
            return bad("models lists a model twice".into());
        }
        self.samples.validate()?;
        self.bounds.validate()?;
        if self.fresnel == Fresnel::Conductor && self.preset == Preset::Paper {
            return bad(
                "fresnel conductor is fitted by the fast and thorough presets; the paper preset \
                 is the seed's GA with a real index ni"
                    .into(),
            );
        }
        if self.comparison == Comparison::CellCentre && self.lookup == Lookup::Trilinear {
            return bad("comparison cell-centre needs the nearest-cell lookup".into());
        }
        if let Some(p) = self.population
            && !(1..=100_000).contains(&p)
        {
            return bad(format!("population must be in [1, 100000], got {p}"));
        }
        if let Some(g) = self.generations
            && g > 10_000
        {
            return bad(format!("generations must be at most 10000, got {g}"));
        }
        if let Some(s) = self.polish_starts
            && s > 64
        {
            return bad(format!("polish_starts must be at most 64, got {s}"));
        }
        if let Some(e) = self.polish_evals
            && e > 1_000_000
        {
            return bad(format!("polish_evals must be at most 1000000, got {e}"));
        }
        Ok(())
    }
}

/// A progress report, emitted at least once per generation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    /// Model being fitted.
    pub model: ModelKind,
    /// Channel being fitted: 0 red, 1 green, 2 blue.
    pub channel: u8,
    /// Generation (or iteration) within this channel.
    pub generation: u32,
    /// Model evaluations so far in this model's fit.
    pub evaluations: u64,
    /// Best ε of this channel so far.
    pub best_eps: f64,
}

/// The result of fitting one model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelFit {
    /// Fitted parameters.
    pub params: ModelParams,
    /// Normalised distance ε (seed eq. 4).
    pub eps: f64,
    /// RMSE (seed eq. 5).
    pub rmse: f64,
    /// Direction pairs actually used.
    pub n_pairs: usize,
    /// Wall time of this model's fit, seconds.
    pub wall_s: f64,
    /// Model evaluations spent.
    pub evaluations: u64,
    /// Warnings (degenerate inputs and what was done about them).
    pub warnings: Vec<String>,
    /// The options the fit ran with, every preset choice resolved ([`FitOptions::resolved`]).
    #[serde(default)]
    pub options: FitOptions,
}

/// Errors of the fitting engine.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// The fit was cancelled through the cancellation flag.
    #[error("the fit was cancelled")]
    Cancelled,
    /// The material has too few valid pairs in the sample set to fit anything.
    #[error("{0}")]
    NotFittable(String),
    /// The options are invalid.
    #[error("invalid fit options: {0}")]
    InvalidOptions(String),
    /// The sample set is invalid.
    #[error("invalid fit options: {0}")]
    Samples(#[from] SampleSpecError),
    /// A bound is invalid.
    #[error("invalid fit options: {0}")]
    Bounds(#[from] BoundsError),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn preset_names_parse_back_and_match_serde() {
        for p in [Preset::Fast, Preset::Thorough, Preset::Paper] {
            assert_eq!(p.name().parse::<Preset>(), Ok(p));
            assert_eq!(
                serde_json::to_value(p).ok(),
                Some(serde_json::Value::from(p.name()))
            );
        }
        assert!("Thorough ".parse::<Preset>().is_ok());
        let e = "slow".parse::<Preset>().err().unwrap_or_default();
        assert!(e.contains("fast, thorough, paper"), "{e}");
    }

    #[test]
    fn thorough_resolves_to_the_fast_engine_at_larger_budgets() {
        let of = |preset| {
            FitOptions {
                preset,
                ..FitOptions::default()
            }
            .resolved()
        };
        let (f, t) = (of(Preset::Fast), of(Preset::Thorough));
        assert_eq!((f.population, t.population), (Some(24), Some(1000)));
        assert_eq!((f.polish_starts, t.polish_starts), (Some(2), Some(16)));
        assert_eq!((f.polish_evals, t.polish_evals), (Some(300), Some(3000)));
        // the engine's other choices are fast's
        assert_eq!(t.rho_rule, f.rho_rule);
        assert_eq!(t.fit_red_ks, f.fit_red_ks);
        assert_eq!(t.shape_on_all_channels, f.shape_on_all_channels);
        assert_eq!(t.generations, Some(0));
        // an explicit choice wins over the preset's
        let own = FitOptions {
            preset: Preset::Thorough,
            population: Some(50),
            ..FitOptions::default()
        }
        .resolved();
        assert_eq!(own.population, Some(50));
    }

    #[test]
    fn fresnel_defaults_to_dielectric_and_paper_refuses_a_conductor() {
        // options stored before the option existed parse, and mean a dielectric
        let old = r#"{"models":["ggx"],"preset":"fast","seed":3,"bounds":{"ni":[1,2]}}"#;
        let o: FitOptions = serde_json::from_str(old).unwrap();
        assert_eq!(o.fresnel, Fresnel::Dielectric);
        assert_eq!(o.bounds.eta, [0.05, 4.0]);
        assert_eq!(o.bounds.kappa, [0.0, 10.0]);
        let c: FitOptions =
            serde_json::from_str(&old.replace("\"seed\"", "\"fresnel\":\"conductor\",\"seed\""))
                .unwrap();
        assert_eq!(c.fresnel, Fresnel::Conductor);
        assert!(c.validate().is_ok());
        assert_ne!(
            c.resolved(),
            o.resolved(),
            "conductor and dielectric differ when resolved"
        );
        let paper = FitOptions {
            preset: Preset::Paper,
            ..c
        };
        let e = paper.validate().unwrap_err().to_string();
        assert!(
            e.contains("fresnel conductor is fitted by the fast and thorough presets")
                && e.contains("real index ni"),
            "{e}"
        );
    }

    #[test]
    fn conductor_bounds_are_validated() {
        for (eta, kappa) in [
            ([0.01, 4.0], [0.0, 10.0]),
            ([0.05, 4.5], [0.0, 10.0]),
            ([2.0, 1.0], [0.0, 10.0]),
            ([0.05, 4.0], [-1.0, 10.0]),
            ([0.05, 4.0], [0.0, 11.0]),
            ([0.05, 4.0], [0.0, f64::NAN]),
        ] {
            let b = Bounds {
                eta,
                kappa,
                ..Bounds::default()
            };
            let e = b.validate().unwrap_err().to_string();
            assert!(
                e.contains("bounds.eta") || e.contains("bounds.kappa"),
                "{e}"
            );
        }
        let narrow = Bounds {
            eta: [0.1, 3.5],
            kappa: [0.0, 8.0],
            ..Bounds::default()
        };
        assert!(narrow.validate().is_ok());
    }
}
