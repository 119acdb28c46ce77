//! `/v1/jobs`: queue a fit (through [`crate::jobs::Runner::submit`], which decides the
//! identical-request shortcut and the reuse of models already fitted), read its status and
//! progress, follow it as server-sent events, cancel it.
//!
//! Owns: the HTTP side of jobs. Must not touch: SQL, job policy, the worker pool's internals.

use super::AppState;
use super::auth::Caller;
use super::error::{ApiError, Json, Problem, Query};
use super::types::{Job, JobPage, JobRequest};
use crate::jobs::Submitted;
use crate::store::{JobFilter, JobRow, JobStatus};
use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use futures_util::{Stream, StreamExt};
use serde::Deserialize;
use std::convert::Infallible;
use std::time::Duration;
use utoipa::IntoParams;

/// The view of a job with the stored fits of its request.
pub(crate) async fn job_view(st: &AppState, row: JobRow) -> Result<Job, ApiError> {
    let fits = st.store.fits_of_job(&row).await?;
    Job::from_row(row, &fits)
}

/// Query of `GET /v1/jobs`.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct JobsQuery {
    /// Only jobs in this status.
    #[param(inline)]
    pub status: Option<JobStatus>,
    /// Only jobs of this material (its sha256).
    #[param(pattern = "^[0-9a-f]{64}$")]
    pub material: Option<String>,
    /// Page size, 1–1000 (default 100).
    #[param(minimum = 1, maximum = 1000)]
    pub limit: Option<i64>,
    /// Where the page starts: the `next_cursor` of the previous page (omit for the newest).
    #[param(pattern = "^[0-9]{1,19}$")]
    pub cursor: Option<String>,
    /// Only jobs of this owner: a token's name, or `me` for the caller's own (without a token,
    /// the jobs queued without one).
    #[param(pattern = "^[A-Za-z0-9._-]{1,64}$")]
    pub owner: Option<String>,
}

/// Jobs, newest first, filtered by status and material. Pages follow `next_cursor`, so a page
/// boundary does not move when new jobs arrive.
#[utoipa::path(
    get,
    path = "/v1/jobs",
    tag = "jobs",
    params(JobsQuery),
    responses(
        (status = 200, description = "OK", body = JobPage),
        (status = 400, description = "A query parameter the route does not take, with the ones it takes", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid request, with the reason", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn list_jobs(
    State(st): State<AppState>,
    caller: Caller,
    Query(q): Query<JobsQuery>,
) -> Result<Json<JobPage>, ApiError> {
    let owner = match q.owner.as_deref() {
        None => None,
        Some("me") => Some(caller.name.clone()),
        Some(name) if crate::store::is_token_name(name) => Some(Some(name.to_string())),
        Some(name) => {
            return Err(ApiError::unprocessable(format!(
                "owner must be `me` or a token's name (1–64 letters, digits, '.', '_', '-'); \
                 got '{name}'"
            )));
        }
    };
    let (limit, _) = super::materials::page(q.limit, None)?;
    if let Some(m) = &q.material
        && !crate::store::is_sha256_hex(m)
    {
        return Err(ApiError::unprocessable(format!(
            "material must be a sha256 (64 lowercase hex digits); got '{m}'"
        )));
    }
    let before = super::materials::cursor(q.cursor.as_deref())?;
    let filter = JobFilter {
        status: q.status,
        material: q.material,
        owner,
    };
    let (rows, next) = st.store.list_jobs(&filter, limit, before).await?;
    let mut items = Vec::with_capacity(rows.len());
    for row in rows {
        items.push(job_view(&st, row).await?);
    }
    Ok(Json(JobPage {
        items,
        limit,
        next_cursor: next.map(|id| id.to_string()),
    }))
}

fn parse_job_id(id: &str) -> Result<i64, ApiError> {
    id.parse::<i64>()
        .ok()
        .filter(|n| *n > 0)
        .ok_or_else(|| ApiError::not_found(format!("no job '{id}': job ids are positive integers")))
}

async fn load_job(st: &AppState, id: &str) -> Result<JobRow, ApiError> {
    let n = parse_job_id(id)?;
    st.store
        .get_job(n)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("no job {n}")))
}

fn with_location(status: StatusCode, job: Job) -> Response {
    let loc = job.links.self_.clone();
    (status, [(header::LOCATION, loc)], Json(job)).into_response()
}

/// Queue a fit of a stored material.
///
/// An identical request (same material bytes, same normalised options) returns the existing
/// job (200) instead of fitting again; models already fitted with the same options are reused
/// and only the missing ones run. A request whose models are all stored already returns a
/// succeeded job at once (200).
#[utoipa::path(
    post,
    path = "/v1/jobs",
    tag = "jobs",
    request_body = JobRequest,
    responses(
        (status = 202, description = "Queued", body = Job,
            links(
                ("GetJob" = (operation_id = "get_job", parameters(("id" = "$response.body#/id")))),
                ("JobEvents" = (operation_id = "job_events", parameters(("id" = "$response.body#/id")))),
                ("CancelJob" = (operation_id = "cancel_job", parameters(("id" = "$response.body#/id")))),
            )),
        (status = 200, description = "An identical request exists, or every model is fitted already", body = Job,
            links(("GetJob" = (operation_id = "get_job", parameters(("id" = "$response.body#/id")))))),
        (status = 400, description = "The body is not JSON", body = Problem, content_type = "application/problem+json"),
        (status = 408, description = "The body arrived too slowly (by default, fewer than 1024 bytes in 10 s)", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "The body is larger than 2 MiB", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "The body is not declared application/json", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such material", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid request, or an option past the server's bound (named, with its value and the bound)", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "The token's quota of jobs queued plus running is used up (with Retry-After)", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn create_job(
    State(st): State<AppState>,
    caller: Caller,
    Json(req): Json<JobRequest>,
) -> Result<Response, ApiError> {
    let mut request: crate::jobs::Request = req.into();
    request.max_active_jobs = caller.quotas.map(|q| q.active_jobs);
    request.owner = caller.name;
    let submitted = st.runner.submit(request).await?;
    let status = match submitted {
        Submitted::Queued(_) => StatusCode::ACCEPTED,
        Submitted::Identical(_) | Submitted::AlreadyFitted(_) => StatusCode::OK,
    };
    let job = job_view(&st, submitted.into_job()).await?;
    Ok(with_location(status, job))
}

/// A job: status, progress, timings, the fits stored so far and, once ended, its summary.
#[utoipa::path(
    get,
    path = "/v1/jobs/{id}",
    tag = "jobs",
    operation_id = "get_job",
    params(("id" = i64, Path, description = "Job id")),
    responses(
        (status = 200, description = "OK", body = Job),
        (status = 404, description = "No such resource", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn get_job(
    State(st): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<Job>, ApiError> {
    let row = load_job(&st, &id).await?;
    Ok(Json(job_view(&st, row).await?))
}

/// Cancel a job: a queued job is cancelled at once (200); a running one stops within one
/// generation (202, `cancel_requested` is true until it has).
#[utoipa::path(
    delete,
    path = "/v1/jobs/{id}",
    tag = "jobs",
    operation_id = "cancel_job",
    params(("id" = i64, Path, description = "Job id")),
    responses(
        (status = 200, description = "Cancelled", body = Job),
        (status = 202, description = "Running; it stops within one generation", body = Job),
        (status = 403, description = "The job belongs to another token (only its owner or an admin may cancel it)", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such resource", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "Already finished", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn cancel_job(
    State(st): State<AppState>,
    caller: Caller,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let n = parse_job_id(&id)?;
    let before = st
        .store
        .get_job(n)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("no job {n}")))?;
    caller.check_may_change(&format!("job {n}"), before.owner.as_deref(), "cancel")?;
    if matches!(before.status, JobStatus::Succeeded | JobStatus::Failed) {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            format!(
                "job {n} already {}; there is nothing to cancel",
                before.status
            ),
        ));
    }
    let row = st
        .store
        .request_cancel(n)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("no job {n}")))?;
    st.runner.cancel_local(n);
    let status = if row.status == JobStatus::Running {
        StatusCode::ACCEPTED
    } else {
        StatusCode::OK
    };
    Ok((status, Json(job_view(&st, row).await?)).into_response())
}

/// The job as server-sent events: an `job` event whenever its status or progress changes,
/// then a `done` event with the final state, and the stream ends. Streams close when the
/// server shuts down.
#[utoipa::path(
    get,
    path = "/v1/jobs/{id}/events",
    tag = "jobs",
    operation_id = "job_events",
    params(("id" = i64, Path, description = "Job id")),
    responses(
        (status = 200, description = "`job` events with the Job JSON, then one `done` event", content_type = "text/event-stream", body = String),
        (status = 404, description = "No such resource", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn job_events(
    State(st): State<AppState>,
    Path(id): Path<String>,
) -> Result<Sse<impl Stream<Item = Result<Event, Infallible>>>, ApiError> {
    let first = load_job(&st, &id).await?;
    let id = first.id;
    let stop = st.shutdown.clone();
    let poll = st.sse_poll;
    // State: (last JSON sent, finished, first poll done).
    let stream = futures_util::stream::unfold(
        (st, None::<String>, false, false),
        move |(st, last, done, started)| async move {
            if done {
                return None;
            }
            let mut started = started;
            loop {
                if started {
                    tokio::time::sleep(poll).await;
                }
                started = true;
                let row = match st.store.get_job(id).await {
                    Ok(Some(r)) => r,
                    Ok(None) => {
                        let ev = Event::default()
                            .event("done")
                            .data("{\"status\":\"deleted\"}");
                        return Some((Ok(ev), (st, last, true, true)));
                    }
                    Err(e) => {
                        tracing::warn!(error = %e, "SSE poll failed");
                        continue;
                    }
                };
                let Ok(view) = job_view(&st, row).await else {
                    continue;
                };
                let Ok(json) = serde_json::to_string(&view) else {
                    continue;
                };
                if view.is_terminal() {
                    let ev = Event::default().event("done").data(json);
                    return Some((Ok(ev), (st, None, true, true)));
                }
                if last.as_deref() != Some(json.as_str()) {
                    let ev = Event::default().event("job").data(json.clone());
                    return Some((Ok(ev), (st, Some(json), false, true)));
                }
            }
        },
    )
    .take_until(stop.cancelled_owned());
    Ok(Sse::new(stream).keep_alive(KeepAlive::new().interval(Duration::from_secs(15))))
}
