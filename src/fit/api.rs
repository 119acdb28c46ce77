//! The fitting engine's public contract: the options a fit is run with (all recorded with the
//! result), the progress reports it emits, and the per-model result. The service (`jobs`, `api`,
//! `store`) depends only on these types and on [`fit_material`].

use crate::brdf::{ModelKind, ModelParams};
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;

/// The two presets of design.md.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// The default: reach the paper preset's ε or lower in the least time.
    #[default]
    Fast,
    /// The seed's genetic algorithm exactly (population 5,000, 100 loops).
    Paper,
}

/// Everything that determines a fit besides the material bytes. Two requests with equal
/// normalised options on the same bytes give bit-identical results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitOptions {
    /// Models to fit, in order.
    pub models: Vec<ModelKind>,
    /// Preset.
    pub preset: Preset,
    /// Seed of every random stream.
    pub seed: u64,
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
}

/// Fit every model of `opts` to `merl`, calling `progress` at least once per generation and
/// returning [`FitError::Cancelled`] within one generation of `cancel` becoming true.
pub fn fit_material(
    merl: &crate::merl::Merl,
    opts: &FitOptions,
    progress: &(dyn Fn(&Progress) + Sync),
    cancel: &AtomicBool,
) -> Result<Vec<ModelFit>, FitError> {
    let _ = (merl, opts, progress, cancel);
    Err(FitError::InvalidOptions(
        "the fitting engine is not built yet".into(),
    ))
}
