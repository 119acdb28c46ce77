//! `facetfit serve`: run the HTTP fitting service (see [`crate::api::serve`]). Every flag is also
//! an environment variable, so a container is configured without a command line.
//!
//! Owns: the runtime, logging and signal handling of the server process. Must not touch: the
//! service's logic.

use anyhow::Context;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

/// Arguments of `facetfit serve`.
#[derive(Debug, clap::Args)]
pub struct ServeArgs {
    /// Directory of the SQLite database and the material bytes.
    #[arg(long, env = "FACETFIT_DATA_DIR", default_value = "./facetfit-data")]
    pub data_dir: PathBuf,
    /// Address to listen on.
    /// Keep materials, jobs, fits and tokens in this shared PostgreSQL database
    /// (`postgres://user@host:port/db`) instead of the data directory's SQLite; the data
    /// directory then holds only caches. `facetfit worker` processes on any machine fit its jobs.
    #[arg(long, env = "FACETFIT_DATABASE_URL")]
    pub database_url: Option<String>,
    /// With --database-url: fit this many jobs at a time in this process too (default: none,
    /// the workers fit).
    #[arg(long, env = "FACETFIT_WORKERS", requires = "database_url")]
    pub workers: Option<usize>,
    /// A running job's lease, seconds: a process that stops heartbeating for this long (a
    /// crash, a lost machine) loses the job to another worker.
    #[arg(long, env = "FACETFIT_LEASE", default_value_t = 30.0, value_parser = seconds)]
    pub lease: f64,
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
    /// Seconds a connection has to send a complete request head (from its accept, or from the
    /// first byte of its next request); past it the connection is closed.
    #[arg(long, env = "FACETFIT_HEADER_TIMEOUT", default_value_t = 10.0, value_parser = seconds)]
    pub header_timeout: f64,
    /// Seconds a connection may stay idle between requests before it is closed.
    #[arg(long, env = "FACETFIT_KEEP_ALIVE_TIMEOUT", default_value_t = 60.0, value_parser = seconds)]
    pub keep_alive_timeout: f64,
    /// Minimum request-body rate: a body that delivers fewer than this many bytes in a window
    /// of --body-rate-window seconds (before it ends) is answered 408.
    #[arg(long, env = "FACETFIT_BODY_MIN_BYTES", default_value_t = 1024)]
    pub body_min_bytes: u64,
    /// The window of --body-min-bytes, in seconds.
    #[arg(long, env = "FACETFIT_BODY_RATE_WINDOW", default_value_t = 10.0, value_parser = seconds)]
    pub body_rate_window: f64,
    /// Seconds an upload's body may take in all before it is answered 408.
    #[arg(long, env = "FACETFIT_UPLOAD_DEADLINE", default_value_t = 120.0, value_parser = seconds)]
    pub upload_deadline: f64,
    /// Connections served at a time; past it a connection is answered 503 with Retry-After
    /// (0: min(10000, descriptor limit − a reserve of 64 + a quarter of it)).
    #[arg(long, env = "FACETFIT_MAX_CONNECTIONS", default_value_t = 0)]
    pub max_connections: usize,
    /// Which requests need a token: off, writes (every method but GET/HEAD/OPTIONS) or all
    /// (every request but /healthz). Default: off on a loopback address, writes beyond it.
    #[arg(long, env = "FACETFIT_AUTH", value_parser = clap::value_parser!(crate::api::auth::AuthMode))]
    pub auth: Option<crate::api::auth::AuthMode>,
    /// Jobs a token may have queued plus running at a time, unless the token sets its own.
    #[arg(long, env = "FACETFIT_QUOTA_JOBS", default_value_t = crate::api::auth::Quotas::default().active_jobs as u32)]
    pub quota_jobs: u32,
    /// Bytes of materials a token may store, unless the token sets its own.
    #[arg(long, env = "FACETFIT_QUOTA_BYTES", default_value_t = crate::api::auth::Quotas::default().stored_bytes as u64)]
    pub quota_bytes: u64,
    /// The largest `population` a job may ask for.
    #[arg(long, env = "FACETFIT_MAX_POPULATION", default_value_t = crate::jobs::JobBounds::default().population)]
    pub max_population: u64,
    /// The largest `generations` a job may ask for.
    #[arg(long, env = "FACETFIT_MAX_GENERATIONS", default_value_t = crate::jobs::JobBounds::default().generations)]
    pub max_generations: u64,
    /// The largest `polish_starts` a job may ask for.
    #[arg(long, env = "FACETFIT_MAX_POLISH_STARTS", default_value_t = crate::jobs::JobBounds::default().polish_starts)]
    pub max_polish_starts: u64,
    /// The largest `polish_evals` a job may ask for.
    #[arg(long, env = "FACETFIT_MAX_POLISH_EVALS", default_value_t = crate::jobs::JobBounds::default().polish_evals)]
    pub max_polish_evals: u64,
    /// The largest `samples.n_incidence` a job may ask for.
    #[arg(long, env = "FACETFIT_MAX_INCIDENCE", default_value_t = crate::jobs::JobBounds::default().n_incidence)]
    pub max_incidence: u64,
    /// The largest `samples.n_outgoing` a job may ask for.
    #[arg(long, env = "FACETFIT_MAX_OUTGOING", default_value_t = crate::jobs::JobBounds::default().n_outgoing)]
    pub max_outgoing: u64,
    /// The largest render (width and height in pixels) a request may ask for, 16–1024.
    #[arg(long, env = "FACETFIT_MAX_RENDER_SIZE", default_value_t = 1024,
          value_parser = clap::value_parser!(u32).range(16..=1024))]
    pub max_render_size: u32,
    /// The most samples per pixel a render may ask for, 1–1024.
    #[arg(long, env = "FACETFIT_MAX_RENDER_SPP", default_value_t = 1024,
          value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub max_render_spp: u32,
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
    raise_nofile_limit();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("building the async runtime")?;
    rt.block_on(async move {
        let listener = tokio::net::TcpListener::bind(&args.listen)
            .await
            .with_context(|| format!("listening on {}", args.listen))?;
        let addr = listener
            .local_addr()
            .context("reading the listener's address")?;
        let mut cfg = crate::api::ServerConfig::new(&args.data_dir);
        cfg.auth = args
            .auth
            .unwrap_or_else(|| crate::api::auth::AuthMode::default_for(addr));
        cfg.quotas = crate::api::auth::Quotas {
            active_jobs: i64::from(args.quota_jobs),
            stored_bytes: i64::try_from(args.quota_bytes).unwrap_or(i64::MAX),
        };
        cfg.render_limits = crate::api::renders::RenderLimits {
            size: args.max_render_size,
            spp: args.max_render_spp,
        };
        cfg.jobs.bounds = crate::jobs::JobBounds {
            population: args.max_population,
            generations: args.max_generations,
            polish_starts: args.max_polish_starts,
            polish_evals: args.max_polish_evals,
            n_incidence: args.max_incidence,
            n_outgoing: args.max_outgoing,
        };
        cfg.jobs.concurrent_jobs = args.concurrent_jobs;
        cfg.jobs.lease = lease(args.lease)?;
        cfg.database_url = args.database_url.clone();
        cfg.shared_workers = args.workers.unwrap_or(0);
        cfg.jobs.fit_threads = args.fit_threads;
        cfg.jobs.fit_nice = args.fit_nice;
        cfg.demo = args.demo;
        cfg.header_timeout = Duration::from_secs_f64(args.header_timeout);
        cfg.keep_alive_idle = Duration::from_secs_f64(args.keep_alive_timeout);
        cfg.body_min_bytes = args.body_min_bytes;
        cfg.body_rate_window = Duration::from_secs_f64(args.body_rate_window);
        cfg.upload_deadline = Duration::from_secs_f64(args.upload_deadline);
        cfg.max_connections = (args.max_connections > 0).then_some(args.max_connections);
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

/// A number of seconds, above 0 and at most a day.
/// A lease of `secs`, which must outlast the heartbeat that renews it.
pub(crate) fn lease(secs: f64) -> anyhow::Result<Duration> {
    let lease = Duration::from_secs_f64(secs);
    let heartbeat = crate::jobs::JobsConfig::default().heartbeat;
    if lease < heartbeat * 2 {
        anyhow::bail!(
            "--lease {secs} is too short: give at least {} s, twice the heartbeat",
            (heartbeat * 2).as_secs_f64()
        );
    }
    Ok(lease)
}

pub(crate) fn seconds(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .parse()
        .map_err(|_| format!("'{s}' is not a number of seconds"))?;
    if v > 0.0 && v <= 86_400.0 {
        Ok(v)
    } else {
        Err(format!(
            "{s} is out of range: give seconds above 0 and at most 86400"
        ))
    }
}

/// Raise the soft descriptor limit to the hard one (Linux), so the connection bound derived
/// from it is as high as the system allows; log what was done.
fn raise_nofile_limit() {
    #[cfg(target_os = "linux")]
    {
        use rustix::process::{Resource, Rlimit, getrlimit, setrlimit};
        let old = getrlimit(Resource::Nofile);
        if old.current != old.maximum {
            let new = Rlimit {
                current: old.maximum,
                maximum: old.maximum,
            };
            match setrlimit(Resource::Nofile, new) {
                Ok(()) => tracing::info!(
                    from = old.current,
                    to = old.maximum,
                    "raised the soft descriptor limit to the hard limit"
                ),
                Err(e) => {
                    tracing::warn!(error = %e, soft = old.current, "could not raise the descriptor limit")
                }
            }
        }
    }
}

pub(crate) fn init_logging(json: bool) {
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
pub(crate) async fn shutdown_signal() {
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
