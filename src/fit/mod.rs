//! Fitting: sample sets, the ε and RMSE metrics, the paper's genetic algorithm and the fast
//! preset. CPU-parallel with rayon, reproducible for a given seed.
//!
//! Owns: everything between a parsed MERL file and a set of fitted parameters. Must not touch:
//! async runtimes, storage, HTTP.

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
mod warnings;

pub use options::{
    Bounds, BoundsError, Comparison, FitError, FitOptions, Lookup, ModelFit, Preset, Progress,
    RhoRule, SmithForm,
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
    run::fit_material(merl, opts, progress, cancel)
}
