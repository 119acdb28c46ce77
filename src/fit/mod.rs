//! Fitting: sample sets, the ε and RMSE metrics, the paper's genetic algorithm and the fast
//! preset. CPU-parallel with rayon, reproducible for a given seed.
//!
//! Owns: everything between a parsed MERL file and a set of fitted parameters. Must not touch:
//! async runtimes, storage, HTTP.

// The contract types' file is options.rs; inside src/fit its module is still named `api`.
#[path = "options.rs"]
mod api;
pub(crate) mod engine;
pub(crate) mod ga;
pub(crate) mod kernel;
pub(crate) mod lad;
pub mod metrics;
pub(crate) mod nearby;
pub(crate) mod nm;
pub(crate) mod rng;
pub mod samples;
pub mod score;

pub use api::{
    Bounds, Comparison, FitError, FitOptions, Lookup, ModelFit, Preset, Progress, RhoRule,
    SmithForm, fit_material,
};
pub use samples::SampleSpec;
