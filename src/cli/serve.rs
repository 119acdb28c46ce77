//! `facetfit serve`: run the HTTP fitting service (see [`crate::api::serve`]). Every flag is also
//! an environment variable, so a container is configured without a command line.
//!
//! Owns: the runtime, logging and signal handling of the server process. Must not touch: the
//! service's logic.

use anyhow::Context;
use std::path::PathBuf;
use std::sync::Arc;

/// Arguments of `facetfit serve`.
#[derive(Debug, clap::Args)]
pub struct ServeArgs {
    /// Directory of the SQLite database and the material bytes.
    #[arg(long, env = "FACETFIT_DATA_DIR", default_value = "./facetfit-data")]
    pub data_dir: PathBuf,
    /// Address to listen on.
    #[arg(long, env = "FACETFIT_LISTEN", default_value = "127.0.0.1:8080")]
    pub listen: String,
    /// Jobs fitted at the same time (they share the fit thread pool).
    #[arg(long, env = "FACETFIT_CONCURRENT_JOBS", default_value_t = 1)]
    pub concurrent_jobs: usize,
    /// Threads of the fit pool (0: one per core).
    #[arg(long, env = "FACETFIT_FIT_THREADS", default_value_t = 0)]
    pub fit_threads: usize,
    /// Niceness added to the fit threads (Linux; 0 keeps them at the server's priority), so
    /// HTTP requests preempt fits while fits still use every idle core.
    #[arg(long, env = "FACETFIT_FIT_NICE", default_value_t = crate::jobs::DEFAULT_FIT_NICE,
          value_parser = clap::value_parser!(i32).range(0..=19))]
    pub fit_nice: i32,
    /// Synthesise one material, upload it and fit it, so a newcomer sees a result at once.
    #[arg(long, env = "FACETFIT_DEMO", default_value_t = false)]
    pub demo: bool,
    /// Log as JSON lines instead of text.
    #[arg(long, env = "FACETFIT_LOG_JSON", default_value_t = false)]
    pub log_json: bool,
    /// Print the OpenAPI document (what `openapi.yaml` holds) and exit.
    #[arg(long)]
    pub print_openapi: bool,
}

/// Run `facetfit serve`.
pub fn run(args: ServeArgs) -> anyhow::Result<()> {
    if args.print_openapi {
        print!("{}", crate::api::openapi_yaml_text());
        return Ok(());
    }
    init_logging(args.log_json);
    if args.concurrent_jobs == 0 {
        anyhow::bail!("--concurrent-jobs must be at least 1");
    }
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("building the async runtime")?;
    rt.block_on(async move {
        let listener = tokio::net::TcpListener::bind(&args.listen)
            .await
            .with_context(|| format!("listening on {}", args.listen))?;
        let mut cfg = crate::api::ServerConfig::new(&args.data_dir);
        cfg.jobs.concurrent_jobs = args.concurrent_jobs;
        cfg.jobs.fit_threads = args.fit_threads;
        cfg.jobs.fit_nice = args.fit_nice;
        cfg.demo = args.demo;
        crate::api::serve(
            listener,
            cfg,
            Arc::new(crate::jobs::Engine),
            shutdown_signal(),
        )
        .await
        .context("the server failed")
    })
}

fn init_logging(json: bool) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr);
    let _ = if json {
        builder.json().try_init()
    } else {
        builder.try_init()
    };
}

/// Completes on SIGINT (Ctrl-C) or SIGTERM.
async fn shutdown_signal() {
    let ctrl_c = async {
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {}
        _ = term => {}
    }
}
