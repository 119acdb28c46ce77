//! The worker pool: N slots, each claiming a job with a lease, running its fit on a dedicated
//! rayon pool (a oneshot channel brings the result back to tokio, an mpsc channel each model
//! as soon as it is done), heartbeating every second or so (lease extension, progress
//! persistence, the cancel flag), storing each finished model at once (so a crash keeps it),
//! and settling the job: stored, retried, failed, cancelled or — on shutdown — put back in the
//! queue.
//!
//! Owns: the lifetime of a claimed job. Must not touch: HTTP.

use super::{Fitter, JobsConfig, JobsError, Metrics, Request, Submitted};
use crate::brdf::ModelKind;
use crate::fit::{FitError, FitOptions, ModelFit, Progress};
use crate::store::{Interrupted, JobRow, JobStatus, NewFit, Store, StoreError};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use tokio::sync::{Notify, mpsc, oneshot, watch};
use tokio_util::sync::CancellationToken;
use tracing::Instrument;

/// The worker pool of one server process.
#[derive(Clone)]
pub struct Runner {
    inner: Arc<Inner>,
}

struct Inner {
    store: Store,
    fitter: Arc<dyn Fitter>,
    pool: rayon::ThreadPool,
    cfg: JobsConfig,
    wake: Notify,
    metrics: Arc<Metrics>,
    owner_base: String,
    /// Cancel flags of the jobs running in this process, so a cancel reaches the fit at its
    /// next generation instead of at the next heartbeat.
    running: std::sync::Mutex<std::collections::HashMap<i64, Arc<AtomicBool>>>,
}

impl std::fmt::Debug for Runner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Runner")
            .field("cfg", &self.inner.cfg)
            .field("owner", &self.inner.owner_base)
            .finish()
    }
}

/// How an attempt ended, for the log and the metrics. Not a [`JobStatus`]: an attempt can
/// also be retried, released by a shutdown or lose its lease, and each leaves the job in a
/// state the store decides.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Outcome {
    Succeeded,
    Retried,
    Failed,
    Cancelled,
    Released,
    LeaseLost,
}

impl Outcome {
    fn name(self) -> &'static str {
        match self {
            Outcome::Succeeded => "succeeded",
            Outcome::Retried => "retried",
            Outcome::Failed => "failed",
            Outcome::Cancelled => "cancelled",
            Outcome::Released => "released",
            Outcome::LeaseLost => "lease_lost",
        }
    }
}

impl Runner {
    /// Build the pool (its rayon threads are named `fit-N`, and each lowers its own priority by
    /// `cfg.fit_nice` when it starts; see [`super::priority`]).
    pub fn new(
        store: Store,
        fitter: Arc<dyn Fitter>,
        cfg: JobsConfig,
        metrics: Arc<Metrics>,
    ) -> Result<Self, rayon::ThreadPoolBuildError> {
        let nice = cfg.fit_nice;
        if nice > 0 {
            tracing::info!(
                nice_increment = nice,
                "fit threads run at a lower scheduling priority, so the API answers while fits \
                 use every core"
            );
        }
        // Only the first thread that fails says so: the reason is the same for all.
        let warned = Arc::new(AtomicBool::new(false));
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(cfg.fit_threads)
            .thread_name(|i| format!("fit-{i}"))
            .start_handler(move |i| match super::priority::lower_current_thread(nice) {
                Ok(now) => tracing::debug!(thread = i, nice = now, "fit thread started"),
                Err(e) => {
                    if !warned.swap(true, Ordering::Relaxed) {
                        tracing::warn!(
                            error = %e,
                            "could not lower the fit threads' priority; fits run at normal \
                             priority and GETs may wait behind them"
                        );
                    }
                }
            })
            .build()?;
        let owner_base = format!(
            "{}:{}-{}",
            cfg.node_id,
            std::process::id(),
            crate::store::now_ms()
        );
        Ok(Self {
            inner: Arc::new(Inner {
                store,
                fitter,
                pool,
                cfg,
                wake: Notify::new(),
                metrics,
                owner_base,
                running: Default::default(),
            }),
        })
    }

    /// Submit a request ([`super::submit`] with this pool's attempt limit), and wake an idle
    /// slot when it queued a job: the one way a job enters the queue.
    pub async fn submit(&self, request: Request) -> Result<Submitted, JobsError> {
        let submitted = super::submit(
            &self.inner.store,
            request,
            self.inner.cfg.max_attempts,
            &self.inner.cfg.bounds,
        )
        .await?;
        if let Submitted::Queued(job) = &submitted {
            tracing::info!(job = job.id, "job queued");
            self.inner.wake.notify_one();
        }
        Ok(submitted)
    }

    /// Run CPU work `f` (a render, a plot) on the fit pool, at the fit threads' priority, and
    /// await its result without holding a runtime thread; rayon calls inside `f` use the same
    /// pool. `None` when `f` panicked (the panic is logged).
    pub async fn compute<T, F>(&self, f: F) -> Option<T>
    where
        T: Send + 'static,
        F: FnOnce() -> T + Send + 'static,
    {
        let (tx, rx) = oneshot::channel();
        self.inner.pool.spawn(move || {
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
            // the receiver is gone only if the request was dropped; nothing to do then
            let _ = tx.send(result);
        });
        match rx.await {
            Ok(Ok(v)) => Some(v),
            Ok(Err(_)) => {
                tracing::error!("work on the fit pool panicked");
                None
            }
            Err(_) => None,
        }
    }

    /// Raise the cancel flag of job `id` if it runs in this process (the store's
    /// `cancel_requested` reaches workers elsewhere through their heartbeat).
    pub fn cancel_local(&self, id: i64) {
        if let Ok(running) = self.inner.running.lock()
            && let Some(flag) = running.get(&id)
        {
            flag.store(true, Ordering::Relaxed);
        }
    }

    /// Put back every job a dead process of this node (or anyone, if the lease expired) left
    /// `running`, without counting the interrupted attempt (a job interrupted
    /// [`JobsConfig::max_interruptions`] times fails instead). Returns (requeued, failed). Call
    /// before [`Runner::start`].
    pub async fn recover(&self) -> Result<(u64, u64), StoreError> {
        let prefix = format!("{}:", self.inner.cfg.node_id);
        let Interrupted { requeued, failed } = self
            .inner
            .store
            .recover_leases(&prefix, self.inner.cfg.max_interruptions)
            .await?;
        if requeued + failed > 0 {
            tracing::info!(
                requeued,
                failed,
                "recovered jobs left running by a stopped process"
            );
        }
        Ok((requeued, failed))
    }

    /// Start the slots. They stop claiming when `shutdown` is cancelled, put their running job
    /// back, and the returned handle completes when all have.
    pub fn start(&self, shutdown: CancellationToken) -> tokio::task::JoinHandle<()> {
        let mut set = tokio::task::JoinSet::new();
        for slot in 0..self.inner.cfg.concurrent_jobs.max(1) {
            let inner = self.inner.clone();
            let token = shutdown.clone();
            set.spawn(async move { inner.slot_loop(slot, token).await });
        }
        let inner = self.inner.clone();
        set.spawn(async move { inner.wake_on_queued(shutdown).await });
        tokio::spawn(async move { while set.join_next().await.is_some() {} })
    }
}

impl Inner {
    /// On a shared store, wake the idle slots whenever another process queues a job (the
    /// store's `LISTEN`); they poll as well, so a lost connection only delays a claim.
    async fn wake_on_queued(&self, shutdown: CancellationToken) {
        let mut wakeups = match self.store.job_wakeups().await {
            Ok(Some(w)) => w,
            Ok(None) => return,
            Err(e) => {
                tracing::warn!(error = %e, "cannot listen for queued jobs; polling only");
                return;
            }
        };
        loop {
            tokio::select! {
                next = wakeups.next() => match next {
                    Ok(_) => self.wake.notify_waiters(),
                    Err(e) => {
                        tracing::warn!(error = %e, "listening for queued jobs failed; retrying");
                        tokio::select! {
                            _ = tokio::time::sleep(self.cfg.poll) => {}
                            _ = shutdown.cancelled() => return,
                        }
                    }
                },
                _ = shutdown.cancelled() => return,
            }
        }
    }

    async fn slot_loop(self: Arc<Self>, slot: usize, shutdown: CancellationToken) {
        let owner = format!("{}:{slot}", self.owner_base);
        let lease_ms = self.cfg.lease.as_millis() as i64;
        while !shutdown.is_cancelled() {
            let claimed = self
                .store
                .claim_job(&owner, lease_ms, self.cfg.max_interruptions)
                .await;
            match claimed {
                Ok(Some(job)) => self.run_job(job, &owner, &shutdown).await,
                Ok(None) => {
                    tokio::select! {
                        _ = self.wake.notified() => {}
                        _ = tokio::time::sleep(self.cfg.poll) => {}
                        _ = shutdown.cancelled() => {}
                    }
                }
                Err(e) => {
                    tracing::warn!(error = %e, "claiming a job failed; retrying");
                    tokio::select! {
                        _ = tokio::time::sleep(self.cfg.poll) => {}
                        _ = shutdown.cancelled() => {}
                    }
                }
            }
        }
    }

    /// Run one claimed job to its next state.
    async fn run_job(&self, job: JobRow, owner: &str, shutdown: &CancellationToken) {
        let started = Instant::now();
        let span = tracing::info_span!("job", id = job.id, attempt = job.attempts);
        let outcome = self
            .attempt(&job, owner, shutdown)
            .instrument(span.clone())
            .await;
        let _enter = span.enter();
        let outcome = match outcome {
            Ok(o) => o,
            Err(e) => {
                tracing::error!(error = %e, "the store failed while settling the job");
                Outcome::LeaseLost
            }
        };
        let secs = started.elapsed().as_secs_f64();
        self.metrics.observe_attempt(outcome.name(), secs);
        tracing::info!(
            outcome = outcome.name(),
            seconds = secs,
            "job attempt ended"
        );
    }

    async fn attempt(
        &self,
        job: &JobRow,
        owner: &str,
        shutdown: &CancellationToken,
    ) -> Result<Outcome, StoreError> {
        tracing::info!(material = %job.material_sha256, models = %job.pending_models, "job claimed");
        let retry_ms = self.cfg.retry_delay.as_millis() as i64;
        let opts = match job_options(job) {
            Ok(o) => o,
            Err(e) => return self.fail(job, owner, &e.to_string(), retry_ms).await,
        };
        let bytes = match self.store.read_object(&job.material_sha256).await {
            Ok(b) => b,
            Err(e) => {
                let msg = format!("the material's bytes could not be read: {e}");
                return self.fail(job, owner, &msg, retry_ms).await;
            }
        };

        // the models the fit runs: the job's pending ones (those stored before are not refitted)
        let models = serde_json::to_string(&opts.models).unwrap_or_default();
        tracing::info!(models = %models, interruptions = job.interruptions, "fit started");
        let cancel = Arc::new(AtomicBool::new(false));
        if let Ok(mut running) = self.running.lock() {
            running.insert(job.id, cancel.clone());
        }
        let result = self
            .supervise(job, owner, shutdown, opts, bytes, cancel)
            .await;
        if let Ok(mut running) = self.running.lock() {
            running.remove(&job.id);
        }
        result
    }

    /// Run the fit on the pool and heartbeat until it ends, then settle the job.
    async fn supervise(
        &self,
        job: &JobRow,
        owner: &str,
        shutdown: &CancellationToken,
        opts: FitOptions,
        bytes: Vec<u8>,
        cancel: Arc<AtomicBool>,
    ) -> Result<Outcome, StoreError> {
        let retry_ms = self.cfg.retry_delay.as_millis() as i64;
        let (progress_tx, progress_rx) = watch::channel::<Option<Progress>>(None);
        let (done_tx, mut done_rx) = oneshot::channel();
        let (finished_tx, mut finished_rx) = mpsc::unbounded_channel::<ModelFit>();
        {
            let fitter = self.fitter.clone();
            let cancel = cancel.clone();
            self.pool.spawn(move || {
                let report = |p: &Progress| {
                    progress_tx.send_replace(Some(p.clone()));
                };
                // the receiver is gone only if the slot gave the job up
                let finished = |f: &ModelFit| {
                    let _ = finished_tx.send(f.clone());
                };
                let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    fitter.fit(&bytes, &opts, &report, &finished, &cancel)
                }));
                // The receiver is gone only if the slot gave the job up; nothing to do then.
                let _ = done_tx.send(result);
            });
        }

        let lease_ms = self.cfg.lease.as_millis() as i64;
        let mut beat = tokio::time::interval(self.cfg.heartbeat);
        beat.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let mut stopping = false;
        let mut user_cancel = false;
        let mut last_sent: Option<Progress> = None;
        // the models stored as they finished
        let mut stored: Vec<ModelKind> = Vec::new();
        let result = loop {
            tokio::select! {
                r = &mut done_rx => break r.ok(),
                Some(fit) = finished_rx.recv() => {
                    if !self.store_finished(job, owner, &fit, &mut stored).await {
                        cancel.store(true, Ordering::Relaxed);
                        return Ok(Outcome::LeaseLost);
                    }
                }
                _ = beat.tick() => {
                    let current = progress_rx.borrow().clone();
                    let json = if current != last_sent {
                        current.as_ref().and_then(|p| serde_json::to_string(p).ok())
                    } else {
                        None
                    };
                    match self.store.heartbeat(job.id, owner, lease_ms, json.as_deref()).await {
                        Ok(Some(cancel_requested)) => {
                            last_sent = current;
                            if cancel_requested && !user_cancel {
                                tracing::info!("cancel requested");
                                user_cancel = true;
                                cancel.store(true, Ordering::Relaxed);
                            }
                        }
                        Ok(None) => {
                            tracing::warn!("lease lost; abandoning the fit");
                            cancel.store(true, Ordering::Relaxed);
                            return Ok(Outcome::LeaseLost);
                        }
                        Err(e) => tracing::warn!(error = %e, "heartbeat failed"),
                    }
                }
                _ = shutdown.cancelled(), if !stopping => {
                    stopping = true;
                    cancel.store(true, Ordering::Relaxed);
                    match tokio::time::timeout(self.cfg.stop_grace, &mut done_rx).await {
                        Ok(r) => break r.ok(),
                        Err(_) => {
                            tracing::warn!("the fit did not stop in time; putting the job back");
                            self.store_rest(job, owner, &mut finished_rx, &mut stored).await;
                            self.store.release_job(job.id, owner).await?;
                            return Ok(Outcome::Released);
                        }
                    }
                }
            }
        };

        // a model finished just before the fit ended is kept whatever happens to the job
        self.store_rest(job, owner, &mut finished_rx, &mut stored)
            .await;
        match result {
            None => {
                self.fail(job, owner, "the fit's worker thread vanished", retry_ms)
                    .await
            }
            Some(Err(panic)) => {
                let what = panic
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| panic.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "unknown panic".into());
                let msg = format!("the fit panicked: {what}");
                self.fail(job, owner, &msg, retry_ms).await
            }
            Some(Ok(Err(FitError::Cancelled))) if stopping => {
                self.store.release_job(job.id, owner).await?;
                Ok(Outcome::Released)
            }
            Some(Ok(Err(FitError::Cancelled))) => {
                // not a shutdown: a user's cancel (seen by the heartbeat or raised directly)
                if !user_cancel {
                    tracing::info!("cancel requested");
                }
                self.store.cancel_running(job.id, owner).await?;
                Ok(Outcome::Cancelled)
            }
            Some(Ok(Err(e))) => self.fail(job, owner, &e.to_string(), retry_ms).await,
            Some(Ok(Ok(fits))) => {
                let rest: Vec<ModelFit> = fits
                    .into_iter()
                    .filter(|f| !stored.contains(&f.params.model))
                    .collect();
                match to_new_fits(&rest) {
                    Ok(new) => match self.store.complete_job(job.id, owner, &new).await? {
                        Some(models) => {
                            for f in rest.iter().filter(|f| {
                                models.iter().any(|m| m.as_str() == f.params.model.name())
                            }) {
                                self.metrics.observe_fit(f.params.model.name(), f.wall_s);
                            }
                            Ok(Outcome::Succeeded)
                        }
                        None => Ok(Outcome::LeaseLost),
                    },
                    Err(e) => self.fail(job, owner, &e.to_string(), retry_ms).await,
                }
            }
        }
    }

    /// Store one model the fit finished, and remove it from the job's pending models. Returns
    /// false when the lease is lost. A fit that cannot be stored (non-finite, a store error) is
    /// left pending: the job's end stores it or fails with the reason.
    async fn store_finished(
        &self,
        job: &JobRow,
        owner: &str,
        fit: &ModelFit,
        stored: &mut Vec<ModelKind>,
    ) -> bool {
        let model = fit.params.model;
        let new = match to_new_fit(fit) {
            Ok(new) => new,
            Err(e) => {
                tracing::warn!(error = %e, "a finished model is not stored");
                return true;
            }
        };
        match self.store.store_model_fit(job.id, owner, &new).await {
            Ok(Some(written)) => {
                stored.push(model);
                if written {
                    self.metrics.observe_fit(model.name(), fit.wall_s);
                }
                tracing::info!(model = %model, written, "model finished and stored");
                true
            }
            Ok(None) => {
                tracing::warn!(model = %model, "lease lost; the finished model is not stored");
                false
            }
            Err(e) => {
                tracing::warn!(error = %e, model = %model, "storing a finished model failed");
                true
            }
        }
    }

    /// Store the finished models still in the channel (the fit has ended or been given up).
    async fn store_rest(
        &self,
        job: &JobRow,
        owner: &str,
        finished_rx: &mut mpsc::UnboundedReceiver<ModelFit>,
        stored: &mut Vec<ModelKind>,
    ) {
        while let Ok(fit) = finished_rx.try_recv() {
            if !self.store_finished(job, owner, &fit, stored).await {
                return;
            }
        }
    }

    async fn fail(
        &self,
        job: &JobRow,
        owner: &str,
        error: &str,
        retry_ms: i64,
    ) -> Result<Outcome, StoreError> {
        tracing::warn!(error, "job attempt failed");
        Ok(
            match self.store.fail_job(job.id, owner, error, retry_ms).await? {
                Some(JobStatus::Queued) => Outcome::Retried,
                Some(_) => Outcome::Failed,
                None => Outcome::LeaseLost,
            },
        )
    }
}

/// Why a claimed job cannot run, or its result cannot be stored; the message becomes the
/// job's `error`.
#[derive(Debug, thiserror::Error)]
enum AttemptError {
    /// The job's stored options are not [`FitOptions`] of this version.
    #[error("the job's stored options no longer parse ({0}); submit the request again")]
    StoredOptions(serde_json::Error),
    /// The job's stored model list is not a list of model names.
    #[error("the job's stored model list no longer parses ({0}); submit the request again")]
    StoredModels(serde_json::Error),
    /// A fit result holds NaN or an infinity.
    #[error("the {0} fit produced a non-finite number; not stored")]
    NonFinite(ModelKind),
    /// A fit result did not serialise (a bug, not the request's fault).
    #[error("the {model} fit could not be written as JSON: {error}")]
    Encode {
        /// The model fitted.
        model: ModelKind,
        /// What serde said.
        error: serde_json::Error,
    },
}

/// The options a claimed job runs with: its stored options, restricted to the pending models.
fn job_options(job: &JobRow) -> Result<FitOptions, AttemptError> {
    let mut opts: FitOptions =
        serde_json::from_str(&job.options).map_err(AttemptError::StoredOptions)?;
    opts.models = serde_json::from_str(&job.pending_models).map_err(AttemptError::StoredModels)?;
    Ok(opts)
}

/// Every number of a fit result is finite (no NaN or Inf leaves the crate through the store).
fn check_finite(fit: &ModelFit) -> Result<(), AttemptError> {
    let p = &fit.params;
    let mut values: Vec<f64> = vec![fit.eps, fit.rmse, fit.wall_s];
    values.extend(p.ni);
    values.extend(p.eta.into_iter().chain(p.kappa).flatten());
    values.extend(p.rho);
    values.extend(p.ks.into_iter().flatten());
    values.extend(p.a.into_iter().flatten());
    values.extend([p.sigma, p.gamma, p.b, p.c].into_iter().flatten());
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(AttemptError::NonFinite(p.model))
    }
}

fn to_new_fits(fits: &[ModelFit]) -> Result<Vec<NewFit>, AttemptError> {
    fits.iter().map(to_new_fit).collect()
}

fn to_new_fit(f: &ModelFit) -> Result<NewFit, AttemptError> {
    check_finite(f)?;
    let model = f.params.model;
    let encode = |error| AttemptError::Encode { model, error };
    Ok(NewFit {
        model: model.name().to_string(),
        params: serde_json::to_string(&f.params).map_err(encode)?,
        eps: f.eps,
        rmse: f.rmse,
        n_pairs: f.n_pairs as i64,
        wall_s: f.wall_s,
        evaluations: f.evaluations as i64,
        warnings: serde_json::to_string(&f.warnings).map_err(encode)?,
    })
}
