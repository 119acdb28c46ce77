//! The job queue's policy (request normalisation, the identical-request hash, which models a
//! job fits, retries, leases), the worker pool that runs fits on a dedicated rayon pool, off
//! the async runtime, and the demo material of `serve --demo`.
//!
//! Owns: what a job runs and how its state moves (through [`crate::store`]'s atomic
//! transitions). Must not touch: HTTP, SQL text, fitting internals (it calls
//! [`crate::fit::fit_material`] through the [`Fitter`] trait).

mod bounds;
pub mod demo;
mod metrics;
pub mod priority;
mod runner;
pub mod scenes;
mod submit;

pub use bounds::{JobBounds, OutOfBounds};
pub use metrics::{BUCKETS_S, Histogram, Metrics};
pub use runner::Runner;
pub use submit::{
    JobsError, NormaliseError, Normalised, Request, Submitted, de_seed, normalise, submit,
};

use crate::fit::{FitError, FitOptions, ModelFit, Progress};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// Tuning of the queue and the worker pool.
#[derive(Debug, Clone)]
pub struct JobsConfig {
    /// Jobs fitted at the same time (each on the shared rayon pool).
    pub concurrent_jobs: usize,
    /// Threads of the rayon pool fits run on (0: one per core).
    pub fit_threads: usize,
    /// Niceness added to the fit pool's threads (Linux; at most 19 in all, 0: unchanged), so
    /// the async runtime that answers HTTP preempts a fit at once while fits still use every
    /// core when the API is idle. Where the kernel refuses, the server warns and fits run at
    /// normal priority.
    pub fit_nice: i32,
    /// A claim holds the job this long without a heartbeat.
    pub lease: Duration,
    /// Heartbeat (and progress persistence) period.
    pub heartbeat: Duration,
    /// Attempts allowed per job before it fails for good. An attempt the server's stopping
    /// interrupted (a crash, a shutdown) is not counted.
    pub max_attempts: i64,
    /// Crashes a job may see before it fails for good: a job whose fit keeps taking the
    /// process down would otherwise come back for ever.
    pub max_interruptions: i64,
    /// Back-off before a failed attempt is retried.
    pub retry_delay: Duration,
    /// How often an idle slot looks for work when nothing woke it.
    pub poll: Duration,
    /// How long a shutdown waits for a running fit to stop at a generation boundary before it
    /// puts the job back anyway.
    pub stop_grace: Duration,
    /// This node's lease-owner prefix; leases with it found at start-up belong to a process
    /// of this node that died, and are recovered at once.
    pub node_id: String,
    /// The largest value of each bounded job option.
    pub bounds: JobBounds,
}

impl Default for JobsConfig {
    fn default() -> Self {
        Self {
            concurrent_jobs: 1,
            fit_threads: 0,
            fit_nice: DEFAULT_FIT_NICE,
            lease: Duration::from_secs(30),
            heartbeat: Duration::from_secs(1),
            max_attempts: 3,
            max_interruptions: MAX_INTERRUPTIONS,
            retry_delay: Duration::from_secs(2),
            poll: Duration::from_millis(500),
            stop_grace: Duration::from_secs(5),
            node_id: "node".into(),
            bounds: JobBounds::default(),
        }
    }
}

/// The default of [`JobsConfig::max_interruptions`]: far more server stops than one job sees
/// unless it is the cause.
pub const MAX_INTERRUPTIONS: i64 = 20;

/// The default of [`JobsConfig::fit_nice`]: with the runtime at 0 and the fits at 10, the kernel
/// weighs a runtime worker about ten times a fit thread (CFS weights 1024 and 110).
pub const DEFAULT_FIT_NICE: i32 = 10;

/// Runs one fit. The production implementation is [`Engine`]; the trait exists so that the
/// queue's own behaviour (retries, cancel, shutdown) can be exercised with fits of a chosen
/// duration and outcome.
pub trait Fitter: Send + Sync + 'static {
    /// Fit `opts.models` to the MERL bytes `material`, reporting progress, handing each model
    /// to `finished` as soon as its fit is done (so the queue stores it before the others end;
    /// a model not handed over is stored from the returned list) and stopping within a
    /// generation of `cancel` becoming true.
    fn fit(
        &self,
        material: &[u8],
        opts: &FitOptions,
        progress: &(dyn Fn(&Progress) + Sync),
        finished: &(dyn Fn(&ModelFit) + Sync),
        cancel: &AtomicBool,
    ) -> Result<Vec<ModelFit>, FitError>;
}

/// The real fitting engine: parse the bytes, then [`crate::fit::fit_material_reporting`].
#[derive(Debug, Clone, Copy, Default)]
pub struct Engine;

impl Fitter for Engine {
    fn fit(
        &self,
        material: &[u8],
        opts: &FitOptions,
        progress: &(dyn Fn(&Progress) + Sync),
        finished: &(dyn Fn(&ModelFit) + Sync),
        cancel: &AtomicBool,
    ) -> Result<Vec<ModelFit>, FitError> {
        let merl = crate::merl::Merl::from_bytes(material)
            .map_err(|e| FitError::NotFittable(e.to_string()))?;
        crate::fit::fit_material_reporting(&merl, opts, progress, finished, cancel)
    }
}

/// Size of a MERL file in bytes (the upload limit is set above it).
pub const MERL_FILE_BYTES: usize = crate::merl::FILE_BYTES;
