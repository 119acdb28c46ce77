//! Fitting: from a parsed MERL file to fitted parameters of the four models, with the `paper`
//! preset (the seed's genetic algorithm) and the `fast` preset (exact factors, a search over the
//! shape alone). CPU-parallel with rayon; a fit is a pure function of the bytes and the resolved
//! options, bit for bit whatever the thread count.
//!
//! For every model the red channel fits the shape (ni, σ, γ for STD; ni, σ for GGX and
//! Beckmann; ni, B, C for Löw) with its factors; green and blue then fit only their factors with
//! the shape fixed (docs/conventions.md, Fitting procedure).
//!
//! # The plan, by layer (each file one idea)
//!
//! | file | idea |
//! |---|---|
//! | `options` (re-exported) | the contract: [`FitOptions`], [`Progress`], [`ModelFit`], [`FitError`] |
//! | `run` | orchestration: which models run, side by side, and their evaluation counts |
//! | `fast`, `paper` | the search engine of `fast` and `thorough`, and the GA of `paper` (which also holds its O(log N) objective) |
//! | `conductor` | the fast engine's conductor Fresnel: the dielectric anchor, κ, per-channel (η, κ) |
//! | `context` | one model's fit: prepared data, factor rules, progress, scoring a candidate |
//! | `warnings` | the notes and warnings a fit carries |
//! | `prepare` | a material's sample set looked up once (also the reference score's loop) |
//! | `lad` | exact L1-optimal factors: medians, descent, box, band, warm start |
//! | `nm`, `nearby`, `ga`, `rng` | Nelder–Mead, warm starts from nearby shapes, the GA, random streams |
//! | `kernel` | the shape s_k of a lobe over the sample set (vectorised passes, shape adapters) |
//! | `samples`, `metrics`, `score` | the sample set, ε and RMSE, the reference score |
//!
//! Imports run down this table and never back up: `run` calls the presets, which call
//! `context`, which calls `lad` and `kernel`.
//!
//! Owns: everything between a parsed MERL file and a set of fitted parameters. Must not touch:
//! async runtimes, storage, HTTP.

mod conductor;
mod context;
mod fast;
pub(crate) mod ga;
pub(crate) mod kernel;
pub(crate) mod lad;
pub mod metrics;
pub(crate) mod nearby;
pub(crate) mod nm;
mod options;
pub(crate) mod paper;
pub(crate) mod prepare;
pub(crate) mod rng;
mod run;
pub mod samples;
pub mod score;
mod screen;
mod warnings;

pub use options::{
    Bounds, BoundsError, Comparison, FitError, FitOptions, Fresnel, Lookup, ModelFit, Preset,
    Progress, RhoRule, SmithForm,
};
pub use samples::{SampleSpec, SampleSpecError};

#[doc(hidden)]
pub use kernel::probe::{KernelProbe, Pass as KernelPass};

/// Fit every model of `opts` to `merl`, calling `progress` at least once per generation and
/// returning [`FitError::Cancelled`] within one generation of `cancel` becoming true.
pub fn fit_material(
    merl: &crate::merl::Merl,
    opts: &FitOptions,
    progress: &(dyn Fn(&Progress) + Sync),
    cancel: &std::sync::atomic::AtomicBool,
) -> Result<Vec<ModelFit>, FitError> {
    run::fit_material(merl, opts, progress, &|_| {}, cancel)
}

/// [`fit_material`], handing each model asked for to `finished` as soon as its fit is done
/// (from the fit's own threads, before the call returns; the returned list holds it too), so a
/// caller can keep what is finished when the rest is interrupted. A model's parameters do not
/// depend on which other models are fitted or interrupted (a `fast` STD's evaluation count
/// includes its GGX and Beckmann starts when those were not asked for).
pub fn fit_material_reporting(
    merl: &crate::merl::Merl,
    opts: &FitOptions,
    progress: &(dyn Fn(&Progress) + Sync),
    finished: &(dyn Fn(&ModelFit) + Sync),
    cancel: &std::sync::atomic::AtomicBool,
) -> Result<Vec<ModelFit>, FitError> {
    run::fit_material(merl, opts, progress, finished, cancel)
}
