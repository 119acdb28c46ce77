//! `facetfit worker --database-url …`: fit the jobs of a shared PostgreSQL store on this
//! machine. It claims queued jobs under a lease it renews by heartbeat, is woken by the
//! database's notice of a queued job and polls as well; on SIGTERM or Ctrl-C it puts its
//! running jobs back. A worker that dies instead loses its jobs to another worker once their
//! leases expire, without using up an attempt.
//!
//! Owns: the worker process's runtime and flags. Must not touch: the queue's logic
//! ([`crate::jobs::Runner`] runs the jobs).

use anyhow::Context;
use std::sync::Arc;
use std::time::Duration;

/// Arguments of `facetfit worker`.
#[derive(Debug, clap::Args)]
pub struct WorkerArgs {
    /// The shared PostgreSQL database of `facetfit serve --database-url`.
    #[arg(long, env = "FACETFIT_DATABASE_URL")]
    pub database_url: String,
    /// Jobs fitted at a time.
    #[arg(long, env = "FACETFIT_CONCURRENT_JOBS", default_value_t = 1)]
    pub concurrent_jobs: usize,
    /// Threads of the fit pool (0: one per core).
    #[arg(long, env = "FACETFIT_FIT_THREADS", default_value_t = 0)]
    pub threads: usize,
    /// Niceness added to the fit threads (0–19).
    #[arg(long, env = "FACETFIT_FIT_NICE", default_value_t = 0,
          value_parser = clap::value_parser!(i32).range(0..=19))]
    pub fit_nice: i32,
    /// A running job's lease, seconds (see `serve --lease`).
    #[arg(long, env = "FACETFIT_LEASE", default_value_t = 30.0, value_parser = super::serve::seconds)]
    pub lease: f64,
    /// Log as JSON lines.
    #[arg(long, env = "FACETFIT_LOG_JSON", default_value_t = false)]
    pub log_json: bool,
}

pub fn run(args: WorkerArgs) -> anyhow::Result<()> {
    super::serve::init_logging(args.log_json);
    if args.concurrent_jobs == 0 {
        anyhow::bail!("--concurrent-jobs must be at least 1");
    }
    let lease = super::serve::lease(args.lease)?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("building the async runtime")?;
    rt.block_on(async move {
        let store = crate::store::Store::connect(&args.database_url)
            .await
            .context("connecting to the database of --database-url")?;
        let cfg = crate::jobs::JobsConfig {
            concurrent_jobs: args.concurrent_jobs,
            fit_threads: args.threads,
            fit_nice: args.fit_nice,
            lease,
            node_id: store.node_id()?,
            ..crate::jobs::JobsConfig::default()
        };
        let grace = cfg.stop_grace + Duration::from_secs(1);
        let metrics = Arc::new(crate::jobs::Metrics::default());
        let runner =
            crate::jobs::Runner::new(store.clone(), Arc::new(crate::jobs::Engine), cfg, metrics)
                .context("building the fit thread pool")?;
        runner.recover().await?;
        let token = tokio_util::sync::CancellationToken::new();
        let workers = runner.start(token.clone());
        tracing::info!(
            concurrent_jobs = args.concurrent_jobs,
            lease_s = lease.as_secs_f64(),
            "facetfit worker: fitting the jobs of the shared store"
        );
        super::serve::shutdown_signal().await;
        tracing::info!("stopping: no new claims, running jobs go back to the queue");
        token.cancel();
        if tokio::time::timeout(grace, workers).await.is_err() {
            tracing::warn!("workers did not stop in time");
        }
        store.close().await;
        tracing::info!("facetfit worker stopped");
        Ok(())
    })
}
