//! The HTTP API: axum routes, `application/problem+json` errors, the OpenAPI document (generated
//! from the handlers' annotations with utoipa), and [`serve`], which runs the whole service on a
//! listener it is given until a shutdown future completes (so tests run it on port 0).
//!
//! Owns: request parsing, response shapes and the picture cache. Must not touch: SQL, fitting
//! internals or drawing (it calls [`crate::store`], [`crate::jobs`] and [`crate::viz`], whose
//! CPU work runs on the fit pool through [`Runner::compute`]).

pub mod auth;
mod body_rate;
mod cache;
mod drain;
pub mod error;
mod exports;
mod fits;
mod jobs;
mod listen;
mod materials;
mod pages;
mod pictures;
pub mod renders;
mod scene_view;
mod scenes;
pub mod types;

use crate::jobs::{Fitter, JobsConfig, Metrics, Runner};
use crate::store::{Store, StoreError};
use axum::Router;
use axum::extract::State;
use axum::http::{HeaderValue, Request, StatusCode, header};
use axum::response::{IntoResponse, Response};
use error::{ApiError, Json, Problem};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;
use tokio_util::sync::CancellationToken;
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::trace::TraceLayer;
use types::Health;
use utoipa::OpenApi;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// Everything a handler needs.
#[derive(Debug, Clone)]
pub struct AppState {
    store: Store,
    runner: Runner,
    metrics: Arc<Metrics>,
    shutdown: CancellationToken,
    max_upload_bytes: usize,
    upload_deadline: Duration,
    sse_poll: Duration,
    /// Uploads parsed, validated and hashed at the same time (the CPU step; the bodies of all
    /// uploads stream to their temporary files meanwhile).
    upload_permits: Arc<tokio::sync::Semaphore>,
    /// Plots, renders and pages made so far, on disk under the data directory.
    pictures: Arc<cache::Pictures>,
    /// Parsed tables of the materials pictured last.
    tables: Arc<pictures::Tables>,
    /// The largest render a request may ask for.
    render_limits: renders::RenderLimits,
}

/// Configuration of one service instance.
#[derive(Debug, Clone)]
pub struct ServerConfig {
    /// The data directory (database and material bytes).
    pub data_dir: PathBuf,
    /// Queue and worker-pool tuning.
    pub jobs: JobsConfig,
    /// Upload size limit (default 36 MiB: one MERL file and some slack).
    pub max_upload_bytes: usize,
    /// Uploads parsed, validated and hashed at the same time (default: half the cores, at
    /// least one); the others wait with their bodies already in temporary files, so a burst
    /// of uploads leaves cores to the runtime that answers GETs (on 2 cores, 1 at a time halved
    /// GET p99 against 2 in `examples/service_bench.rs`). Reading a body takes no permit, so a
    /// slow client never holds back another upload.
    pub concurrent_uploads: usize,
    /// An upload whose body has not fully arrived this long after its head is refused with
    /// 408 (default 120 s).
    pub upload_deadline: Duration,
    /// Every request body must deliver at least `body_min_bytes` in each window of
    /// `body_rate_window` until it ends, or the request is answered 408 (default 1024 bytes in
    /// 10 s).
    pub body_min_bytes: u64,
    /// See `body_min_bytes`.
    pub body_rate_window: Duration,
    /// A request head must be complete within this long of the connection's accept or of the
    /// next request's first byte, or the connection is closed (default 10 s).
    pub header_timeout: Duration,
    /// A connection idle between requests for this long is closed (default 60 s).
    pub keep_alive_idle: Duration,
    /// Connections served at a time; one past it is answered 503 with `Retry-After`
    /// (default `None`: derived from the descriptor limit, see `listen::Limits`).
    pub max_connections: Option<usize>,
    /// How often an SSE stream looks at its job.
    pub sse_poll: Duration,
    /// The hard deadline of a shutdown: past it, open connections are dropped.
    pub shutdown_deadline: Duration,
    /// Store the demo material ([`crate::jobs::demo`]) and queue its fit at start-up
    /// (`serve --demo`).
    pub demo: bool,
    /// Which requests need a token (default `off`; `facetfit serve` chooses by its listen
    /// address, see [`auth::AuthMode::default_for`]).
    pub auth: auth::AuthMode,
    /// Quotas of tokens that set none of their own.
    pub quotas: auth::Quotas,
    /// The largest render (size, samples per pixel) a request may ask for.
    pub render_limits: renders::RenderLimits,
    /// A shared PostgreSQL store (`postgres://…`) instead of the data directory's SQLite; the
    /// data directory then holds only caches.
    pub database_url: Option<String>,
    /// With `database_url`: how many jobs this process fits at a time (default 0: it only
    /// serves, and `facetfit worker` processes fit).
    pub shared_workers: usize,
}

impl ServerConfig {
    /// Defaults for `data_dir`.
    pub fn new(data_dir: impl Into<PathBuf>) -> Self {
        Self {
            data_dir: data_dir.into(),
            database_url: None,
            shared_workers: 0,
            jobs: JobsConfig::default(),
            max_upload_bytes: 36 * 1024 * 1024,
            upload_deadline: Duration::from_secs(120),
            body_min_bytes: 1024,
            body_rate_window: Duration::from_secs(10),
            header_timeout: Duration::from_secs(10),
            keep_alive_idle: Duration::from_secs(60),
            max_connections: None,
            concurrent_uploads: std::thread::available_parallelism()
                .map_or(1, |n| (n.get() / 2).max(1)),
            sse_poll: Duration::from_millis(250),
            shutdown_deadline: Duration::from_secs(8),
            demo: false,
            auth: auth::AuthMode::Off,
            quotas: auth::Quotas::default(),
            render_limits: renders::RenderLimits::default(),
        }
    }
}

/// Errors that stop the server.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The store failed to open or migrate.
    #[error("{0}")]
    Store(#[from] StoreError),
    /// The fit thread pool could not be built.
    #[error("building the fit thread pool failed: {0}")]
    Pool(#[from] rayon::ThreadPoolBuildError),
    /// The listener failed.
    #[error("the HTTP listener failed: {0}")]
    Io(#[from] std::io::Error),
}

#[derive(OpenApi)]
#[openapi(
    info(
        title = "facetfit",
        description = "Fit measured BRDFs (MERL .binary files) with STD, GGX, Beckmann \
                       Cook–Torrance and Löw models: upload a material, queue a fit job, poll \
                       it, read the fits table as JSON or CSV. Errors are \
                       application/problem+json with an actionable `detail`.",
        license(name = "MIT OR Apache-2.0")
    ),
    tags(
        (name = "materials", description = "MERL files, content-addressed by sha256"),
        (name = "jobs", description = "Fit jobs: queue, progress, events, cancel"),
        (name = "fits", description = "The stored fits table"),
        (name = "scenes", description = "Scenes: the fits a renderer needs for a set of materials, and one export file for them all"),
        (name = "pictures", description = "Plots, renders and pages of materials and fits, made on first request and cached by content"),
        (name = "ops", description = "Health, metrics, this document"),
    )
)]
struct ApiDoc;

/// The routes and the OpenAPI document they generate.
fn routes() -> (Router<AppState>, utoipa::openapi::OpenApi) {
    let (router, doc) = OpenApiRouter::with_openapi(ApiDoc::openapi())
        .routes(routes!(
            materials::list_materials,
            materials::upload_material
        ))
        .routes(routes!(materials::get_material, materials::delete_material))
        .routes(routes!(jobs::list_jobs, jobs::create_job))
        .routes(routes!(jobs::get_job, jobs::cancel_job))
        .routes(routes!(jobs::job_events))
        .routes(routes!(fits::list_fits))
        .routes(routes!(fits::get_fit))
        .routes(routes!(fits::get_options))
        .routes(routes!(exports::fit_export))
        .routes(routes!(scenes::list_scenes, scenes::create_scene))
        .routes(routes!(scenes::get_scene))
        .routes(routes!(scenes::scene_export))
        .routes(routes!(pictures::plot_svg))
        .routes(routes!(pictures::plot_png))
        .routes(routes!(pictures::curves_json))
        .routes(routes!(renders::fit_render_png))
        .routes(routes!(renders::fit_render_exr))
        .routes(routes!(renders::fit_difference_png))
        .routes(routes!(renders::material_render_png))
        .routes(routes!(pages::report_html))
        .routes(routes!(pages::summary_eps_svg))
        .routes(routes!(pages::summary_eps_png))
        .routes(routes!(pages::summary_rmse_svg))
        .routes(routes!(pages::summary_rmse_png))
        .routes(routes!(pages::index))
        .routes(routes!(healthz))
        .routes(routes!(metrics))
        .routes(routes!(openapi_yaml))
        .split_for_parts();
    let mut doc = doc;
    auth::document(&mut doc);
    (router, doc)
}

/// The OpenAPI document as YAML: what `openapi.yaml` at the repository root must contain.
/// Regenerate the file with `cargo run -- serve --print-openapi > openapi.yaml`.
pub fn openapi_yaml_text() -> String {
    routes()
        .1
        .to_yaml()
        .unwrap_or_else(|e| format!("# error: {e}\n"))
}

/// The OpenAPI document as JSON (same content as [`openapi_yaml_text`]).
pub fn openapi_json_text() -> String {
    routes()
        .1
        .to_pretty_json()
        .unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
}

/// The full application with its layers.
fn app(state: AppState, rate: body_rate::BodyRate, auth: auth::Auth) -> Router {
    let (router, _) = routes();
    // The routes are one service inside the layers: a layer on the routing router itself runs
    // inside each route, before axum adds the `Allow` header of a 405, so the problem
    // middleware would not see which methods the path takes.
    let routed = router.fallback(error::not_found_fallback).with_state(state);
    Router::new()
        .fallback_service(routed)
        .layer(axum::middleware::from_fn_with_state(
            rate,
            body_rate::enforce_body_rate,
        ))
        .layer(axum::middleware::from_fn_with_state(
            auth,
            auth::authenticate,
        ))
        .layer(axum::middleware::from_fn(error::problem_for_plain_errors))
        .layer(axum::middleware::from_fn(drain::drain_unread_body))
        .layer(tower_http::catch_panic::CatchPanicLayer::custom(
            |_: Box<dyn std::any::Any + Send>| {
                error::problem_response(
                    StatusCode::INTERNAL_SERVER_ERROR,
                    "the handler panicked; the error is in the server log",
                )
            },
        ))
        .layer(
            TraceLayer::new_for_http().make_span_with(|req: &Request<axum::body::Body>| {
                let id = req
                    .headers()
                    .get("x-request-id")
                    .and_then(|v| v.to_str().ok())
                    .unwrap_or("-");
                tracing::info_span!("request", id, method = %req.method(), path = %req.uri().path())
            }),
        )
        .layer(PropagateRequestIdLayer::x_request_id())
        .layer(SetRequestIdLayer::x_request_id(MakeRequestUuid))
}

/// Liveness and readiness: the database answers.
#[utoipa::path(
    get,
    path = "/healthz",
    tag = "ops",
    responses(
        (status = 200, description = "OK", body = Health),
        (status = 503, description = "The database does not answer", body = Problem, content_type = "application/problem+json"),
    )
)]
async fn healthz(State(st): State<AppState>) -> Result<Json<Health>, ApiError> {
    match st.store.ping().await {
        Ok(()) => Ok(Json(Health {
            status: "ok".into(),
        })),
        Err(e) => Err(ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            format!("the database does not answer: {e}"),
        )),
    }
}

/// Prometheus metrics: jobs by status, queue depth, fit and attempt durations.
#[utoipa::path(
    get,
    path = "/metrics",
    tag = "ops",
    responses((status = 200, description = "Prometheus text format 0.0.4", content_type = "text/plain", body = String))
)]
async fn metrics(State(st): State<AppState>) -> Result<Response, ApiError> {
    use std::fmt::Write;
    let counts = st.store.job_counts().await?;
    let (fits, attempts_h, outcomes) = st.metrics.snapshot();
    let mut out = String::new();
    let w = &mut out;
    let _ = writeln!(
        w,
        "# HELP facetfit_jobs Jobs by status.\n# TYPE facetfit_jobs gauge"
    );
    for (status, n) in &counts {
        let _ = writeln!(w, "facetfit_jobs{{status=\"{}\"}} {n}", status.as_str());
    }
    let queued = counts
        .iter()
        .find(|(s, _)| *s == crate::store::JobStatus::Queued)
        .map_or(0, |(_, n)| *n);
    let _ = writeln!(
        w,
        "# HELP facetfit_queue_depth Jobs waiting for a worker.\n# TYPE facetfit_queue_depth gauge\nfacetfit_queue_depth {queued}"
    );
    let _ = writeln!(
        w,
        "# HELP facetfit_fit_duration_seconds Wall time of stored fits, per model.\n# TYPE facetfit_fit_duration_seconds histogram"
    );
    for (model, h) in &fits {
        write_histogram(
            w,
            "facetfit_fit_duration_seconds",
            &format!("model=\"{model}\""),
            h,
        );
    }
    let _ = writeln!(
        w,
        "# HELP facetfit_job_attempt_duration_seconds Run time of job attempts.\n# TYPE facetfit_job_attempt_duration_seconds histogram"
    );
    write_histogram(w, "facetfit_job_attempt_duration_seconds", "", &attempts_h);
    let _ = writeln!(
        w,
        "# HELP facetfit_job_attempts_total Job attempts by outcome.\n# TYPE facetfit_job_attempts_total counter"
    );
    for (outcome, n) in &outcomes {
        let _ = writeln!(
            w,
            "facetfit_job_attempts_total{{outcome=\"{outcome}\"}} {n}"
        );
    }
    st.pictures.write_metrics(w);
    Ok((
        [(
            header::CONTENT_TYPE,
            HeaderValue::from_static("text/plain; version=0.0.4; charset=utf-8"),
        )],
        out,
    )
        .into_response())
}

fn write_histogram(w: &mut String, name: &str, labels: &str, h: &crate::jobs::Histogram) {
    use std::fmt::Write;
    let sep = if labels.is_empty() { "" } else { "," };
    for (bound, n) in crate::jobs::BUCKETS_S.iter().zip(h.buckets) {
        let _ = writeln!(w, "{name}_bucket{{{labels}{sep}le=\"{bound}\"}} {n}");
    }
    let _ = writeln!(w, "{name}_bucket{{{labels}{sep}le=\"+Inf\"}} {}", h.count);
    let braces = if labels.is_empty() {
        String::new()
    } else {
        format!("{{{labels}}}")
    };
    let _ = writeln!(w, "{name}_sum{braces} {}", h.sum);
    let _ = writeln!(w, "{name}_count{braces} {}", h.count);
}

/// This API's OpenAPI 3.1 document.
#[utoipa::path(
    get,
    path = "/openapi.yaml",
    tag = "ops",
    responses((status = 200, description = "The OpenAPI document", content_type = "application/yaml", body = Object))
)]
async fn openapi_yaml() -> Response {
    (
        [(
            header::CONTENT_TYPE,
            HeaderValue::from_static("application/yaml"),
        )],
        openapi_yaml_text(),
    )
        .into_response()
}

/// Run the service on `listener` until `shutdown` completes: open (and migrate) the store,
/// recover jobs a dead process left running, start the worker pool and serve HTTP. On shutdown
/// the pool stops claiming and puts its running jobs back, SSE streams close, in-flight
/// requests drain, and the call returns within `cfg.shutdown_deadline` plus the pool's grace.
pub async fn serve(
    listener: tokio::net::TcpListener,
    cfg: ServerConfig,
    fitter: Arc<dyn Fitter>,
    shutdown: impl std::future::Future<Output = ()> + Send + 'static,
) -> Result<(), ServeError> {
    let addr = listener.local_addr()?;
    // one process per data directory: taken before the migrations and the recovery, held until
    // this function returns (and released by the kernel if the process dies)
    // (a shared store needs no lock: its processes coordinate through the database)
    let (store, _lock) = match &cfg.database_url {
        Some(url) => (Store::connect(url).await?, None),
        None => {
            let lock = crate::store::DataDirLock::acquire(&cfg.data_dir, &addr.to_string())?;
            (Store::open(&cfg.data_dir).await?, Some(lock))
        }
    };
    let mut cfg = cfg;
    cfg.jobs.node_id = store.node_id()?;
    let fits_here = !store.is_shared() || cfg.shared_workers > 0;
    if store.is_shared() {
        cfg.jobs.concurrent_jobs = cfg.shared_workers;
    }
    let metrics = Arc::new(Metrics::default());
    let runner = Runner::new(store.clone(), fitter, cfg.jobs.clone(), metrics.clone())?;
    runner.recover().await?;
    let token = CancellationToken::new();
    let workers = if fits_here {
        runner.start(token.clone())
    } else {
        tracing::info!("no fits in this process (shared store, --workers 0): workers fit the jobs");
        tokio::spawn(async {})
    };
    let state = AppState {
        store: store.clone(),
        runner,
        metrics,
        shutdown: token.clone(),
        max_upload_bytes: cfg.max_upload_bytes,
        upload_deadline: cfg.upload_deadline,
        sse_poll: cfg.sse_poll,
        upload_permits: Arc::new(tokio::sync::Semaphore::new(cfg.concurrent_uploads.max(1))),
        pictures: Arc::new(cache::Pictures::new(cfg.data_dir.join("cache"))),
        tables: Arc::default(),
        render_limits: cfg.render_limits,
    };
    if cfg.demo {
        match crate::jobs::demo::seed(&state.store, &state.runner).await {
            Ok((sha, job)) => tracing::info!(
                material = %sha,
                job,
                "demo material queued: curl http://{addr}/v1/jobs/{job}, then \
                 curl 'http://{addr}/v1/fits?material={sha}&format=csv'"
            ),
            Err(e) => tracing::warn!(error = %e, "the demo could not be set up"),
        }
    }
    let nofile = listen::nofile_limit();
    let limits = listen::Limits {
        header_timeout: cfg.header_timeout,
        keep_alive_idle: cfg.keep_alive_idle,
        max_connections: cfg
            .max_connections
            .unwrap_or_else(|| listen::Limits::default_max_connections(nofile)),
    };
    let rate = body_rate::BodyRate {
        min_bytes: cfg.body_min_bytes,
        window: cfg.body_rate_window,
    };
    tracing::info!(
        max_connections = limits.max_connections,
        nofile,
        header_timeout_s = limits.header_timeout.as_secs_f64(),
        keep_alive_idle_s = limits.keep_alive_idle.as_secs_f64(),
        body_min_bytes = rate.min_bytes,
        body_rate_window_s = rate.window.as_secs_f64(),
        upload_deadline_s = cfg.upload_deadline.as_secs_f64(),
        "connection limits"
    );
    let auth = auth::Auth {
        mode: cfg.auth,
        store: store.clone(),
        quotas: cfg.quotas,
    };
    tracing::info!(
        auth = cfg.auth.as_str(),
        quota_jobs = cfg.quotas.active_jobs,
        quota_bytes = cfg.quotas.stored_bytes,
        "authentication: {}",
        match cfg.auth {
            auth::AuthMode::Off => "off, every request may change anything",
            auth::AuthMode::Writes => "tokens needed to change anything, reads are open",
            auth::AuthMode::All => "tokens needed for every request but /healthz",
        }
    );
    if cfg.auth == auth::AuthMode::Off && !addr.ip().is_loopback() {
        tracing::warn!(
            %addr,
            "authentication is off on an address beyond loopback: anyone who can connect may \
             delete anything; use --auth writes or --auth all with tokens"
        );
    }
    tracing::info!(%addr, data_dir = %cfg.data_dir.display(), "facetfit serving");
    let signal_token = token.clone();
    let watcher = tokio::spawn(async move {
        shutdown.await;
        tracing::info!("shutting down: no new claims, running jobs go back to the queue");
        signal_token.cancel();
    });
    let server = listen::run(listener, app(state, rate, auth), limits, token.clone());
    let deadline_token = token.clone();
    let deadline = cfg.shutdown_deadline;
    tokio::select! {
        r = server => r?,
        _ = async move {
            deadline_token.cancelled().await;
            tokio::time::sleep(deadline).await;
        } => tracing::warn!("connections still open at the shutdown deadline; dropping them"),
    }
    watcher.abort();
    token.cancel();
    let grace = cfg.jobs.stop_grace + Duration::from_secs(1);
    if tokio::time::timeout(grace, workers).await.is_err() {
        tracing::warn!("workers did not stop in time");
    }
    store.close().await;
    tracing::info!("facetfit stopped");
    Ok(())
}
