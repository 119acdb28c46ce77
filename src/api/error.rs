//! `application/problem+json` (RFC 9457) errors: one [`ApiError`] type every handler returns,
//! extractor wrappers whose rejections become problems, and a middleware that turns any other
//! error response (axum's 405, a panic's 500) into a problem too, so a client sees one shape.
//!
//! Owns: the mapping from failures to status codes and user-facing details. Must not touch: SQL.

use axum::extract::{FromRequest, FromRequestParts, Request};
use axum::http::{HeaderValue, StatusCode, header, request::Parts};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// The media type of every error body.
pub const PROBLEM_JSON: &str = "application/problem+json";

/// An RFC 9457 problem document.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Problem {
    /// A URI naming the problem type; `about:blank` means "see the status code".
    #[serde(rename = "type")]
    pub type_: String,
    /// Short summary (the status's reason phrase).
    pub title: String,
    /// The HTTP status code.
    pub status: u16,
    /// What went wrong and what to do about it.
    pub detail: String,
}

/// An error a handler returns: a status and a detail a user can act on. Server-side failures
/// are logged with their cause and answered with a generic detail.
#[derive(Debug, Clone)]
pub struct ApiError {
    /// Status code.
    pub status: StatusCode,
    /// User-facing detail.
    pub detail: String,
    /// Headers the answer carries besides the problem's (`WWW-Authenticate`, `Retry-After`).
    pub headers: Vec<(header::HeaderName, HeaderValue)>,
}

impl ApiError {
    /// An error with `status` and `detail`.
    pub fn new(status: StatusCode, detail: impl Into<String>) -> Self {
        Self {
            status,
            detail: detail.into(),
            headers: Vec::new(),
        }
    }

    /// The same error with one more header.
    pub fn with_header(mut self, name: header::HeaderName, value: HeaderValue) -> Self {
        self.headers.push((name, value));
        self
    }

    /// 429 with `Retry-After: retry_after_s`.
    pub fn too_many(detail: impl Into<String>, retry_after_s: u32) -> Self {
        Self::new(StatusCode::TOO_MANY_REQUESTS, detail)
            .with_header(header::RETRY_AFTER, HeaderValue::from(retry_after_s))
    }

    /// 404.
    pub fn not_found(detail: impl Into<String>) -> Self {
        Self::new(StatusCode::NOT_FOUND, detail)
    }

    /// 422.
    pub fn unprocessable(detail: impl Into<String>) -> Self {
        Self::new(StatusCode::UNPROCESSABLE_ENTITY, detail)
    }

    /// 500, logging the cause.
    pub fn internal(cause: impl std::fmt::Display) -> Self {
        tracing::error!(error = %cause, "internal error");
        Self::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "the server failed to handle this request; the error is in its log",
        )
    }
}

impl From<crate::store::StoreError> for ApiError {
    fn from(e: crate::store::StoreError) -> Self {
        use crate::store::StoreError as E;
        match e {
            E::Conflict(d) => Self::new(StatusCode::CONFLICT, d),
            E::ActiveJobsQuota => Self::too_many(
                "the quota of jobs queued or running is used up; wait until one finishes or \
                 cancel one",
                60,
            ),
            E::BadId(d) => Self::not_found(d),
            other => Self::internal(other),
        }
    }
}

impl From<crate::jobs::JobsError> for ApiError {
    fn from(e: crate::jobs::JobsError) -> Self {
        use crate::jobs::JobsError as E;
        match e {
            E::NotAMaterialId(m) => Self::unprocessable(format!(
                "`material` must be a material id (the sha256 returned by POST /v1/materials); \
                 got '{m}'"
            )),
            E::NoSuchMaterial(m) => Self::not_found(format!(
                "no material {m}; upload it with POST /v1/materials first"
            )),
            E::Invalid(e) if e.is_request_error() => Self::unprocessable(e.to_string()),
            E::Invalid(e) => Self::internal(e),
            E::OutOfBounds(e) => Self::unprocessable(e.to_string()),
            E::ActiveJobsQuota { .. } => Self::too_many(e.to_string(), 60),
            E::Store(e) => e.into(),
        }
    }
}

/// Build a problem response.
pub fn problem_response(status: StatusCode, detail: &str) -> Response {
    let body = Problem {
        type_: "about:blank".into(),
        title: status.canonical_reason().unwrap_or("Error").into(),
        status: status.as_u16(),
        detail: detail.into(),
    };
    let json = serde_json::to_vec(&body).unwrap_or_default();
    let mut resp = (status, json).into_response();
    resp.headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON));
    resp
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let mut resp = problem_response(self.status, &self.detail);
        for (name, value) in self.headers {
            resp.headers_mut().insert(name, value);
        }
        resp
    }
}

/// Turn any error response that is not already a problem (axum's bare 405, a rejected
/// request) into one, naming the request so the detail is actionable.
pub async fn problem_for_plain_errors(req: Request, next: Next) -> Response {
    let method = req.method().clone();
    let path = req.uri().path().to_string();
    let resp = next.run(req).await;
    let status = resp.status();
    if !(status.is_client_error() || status.is_server_error()) {
        return resp;
    }
    let is_problem = resp
        .headers()
        .get(header::CONTENT_TYPE)
        .is_some_and(|v| v.as_bytes().starts_with(PROBLEM_JSON.as_bytes()));
    if is_problem {
        return resp;
    }
    let detail = match status {
        StatusCode::METHOD_NOT_ALLOWED => {
            let allow = resp
                .headers()
                .get(header::ALLOW)
                .and_then(|v| v.to_str().ok())
                .unwrap_or("")
                .split(',')
                .map(str::trim)
                .filter(|m| !m.is_empty())
                .collect::<Vec<_>>()
                .join(", ");
            format!("{method} is not allowed on {path}; it takes {allow}")
        }
        StatusCode::PAYLOAD_TOO_LARGE => {
            format!("the request body to {path} is larger than allowed (2 MiB for JSON bodies)")
        }
        _ => format!("{method} {path} failed"),
    };
    let mut out = problem_response(status, &detail);
    if let Some(allow) = resp.headers().get(header::ALLOW) {
        out.headers_mut().insert(header::ALLOW, allow.clone());
    }
    out
}

/// 404 for every path no route matches.
pub async fn not_found_fallback(req: Request) -> ApiError {
    ApiError::not_found(format!(
        "no route for {} {}; the API is described at GET /openapi.yaml",
        req.method(),
        req.uri().path()
    ))
}

/// `axum::Json` whose rejections are problems with serde's reason.
#[derive(Debug, Clone, Copy, Default)]
pub struct Json<T>(pub T);

impl<T, S> FromRequest<S> for Json<T>
where
    axum::Json<T>: FromRequest<S, Rejection = axum::extract::rejection::JsonRejection>,
    S: Send + Sync,
{
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        match axum::Json::<T>::from_request(req, state).await {
            Ok(axum::Json(v)) => Ok(Json(v)),
            Err(rej) if rej.status() == StatusCode::PAYLOAD_TOO_LARGE => Err(ApiError::new(
                rej.status(),
                "the request body is larger than the 2 MiB allowed for JSON bodies",
            )),
            Err(rej) => Err(ApiError::new(rej.status(), rej.body_text())),
        }
    }
}

impl<T: Serialize> IntoResponse for Json<T> {
    fn into_response(self) -> Response {
        axum::Json(self.0).into_response()
    }
}

/// `axum::extract::Query` whose rejections are problems naming the bad parameter: 400 for a
/// parameter the route does not take (the query structs `deny_unknown_fields`), with the ones
/// it takes, and 422 for a bad value.
#[derive(Debug, Clone, Copy, Default)]
pub struct Query<T>(pub T);

impl<T, S> FromRequestParts<S> for Query<T>
where
    T: serde::de::DeserializeOwned,
    S: Send + Sync,
{
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, Self::Rejection> {
        match axum::extract::Query::<T>::from_request_parts(parts, state).await {
            Ok(axum::extract::Query(v)) => Ok(Query(v)),
            Err(rej) => {
                let text = rej.body_text();
                match unknown_parameter(&text) {
                    Some(detail) => Err(ApiError::new(StatusCode::BAD_REQUEST, detail)),
                    None => Err(ApiError::unprocessable(text)),
                }
            }
        }
    }
}

/// The detail of a 400 for serde's "unknown field `x`, expected one of `a`, `b`" (or
/// "expected `a`", "there are no fields"), naming the parameter and the ones the route takes.
fn unknown_parameter(text: &str) -> Option<String> {
    let rest = &text[text.find("unknown field `")? + "unknown field `".len()..];
    let (name, expected) = rest.split_once('`')?;
    let takes: Vec<&str> = expected.split('`').skip(1).step_by(2).collect();
    Some(if takes.is_empty() {
        format!("unknown query parameter '{name}': this route takes no query parameters")
    } else {
        format!(
            "unknown query parameter '{name}': this route takes {}",
            takes.join(", ")
        )
    })
}
