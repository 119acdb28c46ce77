//! Authentication and ownership: the `--auth` mode, the middleware that turns an
//! `Authorization: Bearer <token>` header into a [`Caller`] (or a 401 problem with
//! `WWW-Authenticate: Bearer`), and the rules of who may delete or cancel what.
//!
//! * `off`: no token is looked at; every request acts as the anonymous owner with every right
//!   (one user on loopback, as before tokens existed).
//! * `writes`: reads need no token, every other method needs a valid one.
//! * `all`: every request needs a valid one (except `GET /healthz`, for probes).
//!
//! A token that is sent is always checked, so a revoked or made-up one is refused even on a
//! read. `GET /healthz` is never authenticated.
//!
//! Owns: who the caller is and what it may change. Must not touch: SQL (it calls the store's
//! token lookup).

use super::error::ApiError;
use crate::store::Store;
use axum::extract::{FromRequestParts, Request, State};
use axum::http::{HeaderValue, Method, StatusCode, header, request::Parts};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

/// Which requests need a token.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AuthMode {
    /// None: every request is the anonymous owner's, with every right.
    Off,
    /// Every method but GET, HEAD and OPTIONS.
    Writes,
    /// Every request but `GET /healthz`.
    All,
}

impl AuthMode {
    /// The mode's name, as `--auth` takes it.
    pub fn as_str(self) -> &'static str {
        match self {
            AuthMode::Off => "off",
            AuthMode::Writes => "writes",
            AuthMode::All => "all",
        }
    }

    /// The default for a server listening on `addr`: `off` on a loopback address (only this
    /// machine can connect), `writes` beyond it.
    pub fn default_for(addr: std::net::SocketAddr) -> AuthMode {
        if addr.ip().is_loopback() {
            AuthMode::Off
        } else {
            AuthMode::Writes
        }
    }
}

impl std::str::FromStr for AuthMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "off" => Ok(AuthMode::Off),
            "writes" => Ok(AuthMode::Writes),
            "all" => Ok(AuthMode::All),
            other => Err(format!(
                "unknown auth mode '{other}': expected off, writes or all"
            )),
        }
    }
}

/// The quotas of a token that sets none of its own.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Quotas {
    /// Jobs queued plus running at a time.
    pub active_jobs: i64,
    /// Bytes of materials stored (a MERL file is about 34 MB).
    pub stored_bytes: i64,
}

impl Default for Quotas {
    fn default() -> Self {
        Self {
            active_jobs: 100,
            stored_bytes: 4 * 1024 * 1024 * 1024,
        }
    }
}

/// What the middleware needs: the mode, the store holding the tokens and the default quotas.
#[derive(Debug, Clone)]
pub struct Auth {
    /// The mode.
    pub mode: AuthMode,
    /// The store.
    pub store: Store,
    /// Quotas of tokens without their own.
    pub quotas: Quotas,
}

/// Who sends a request.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Caller {
    /// The token's name; `None`: anonymous (auth off, or a read without a token).
    pub name: Option<String>,
    /// May change what others own.
    pub admin: bool,
    /// The caller's quotas; `None` for the anonymous owner of a server without auth.
    pub quotas: Option<Quotas>,
}

impl Caller {
    /// The anonymous owner of a server running without authentication.
    fn local() -> Caller {
        Caller {
            name: None,
            admin: true,
            quotas: None,
        }
    }

    /// Whether the caller may delete or cancel what `owner` owns.
    pub fn may_change(&self, owner: Option<&str>) -> bool {
        self.admin || (self.name.is_some() && self.name.as_deref() == owner)
    }

    /// 403 unless the caller may change `what` (e.g. "material ab…"), owned by `owner`;
    /// `verb` is what it asked to do ("delete", "cancel").
    pub fn check_may_change(
        &self,
        what: &str,
        owner: Option<&str>,
        verb: &str,
    ) -> Result<(), ApiError> {
        if self.may_change(owner) {
            return Ok(());
        }
        let whose = owner.map_or_else(
            || "the anonymous owner (it was created without a token)".to_string(),
            |o| format!("'{o}'"),
        );
        Err(ApiError::new(
            StatusCode::FORBIDDEN,
            format!("{what} belongs to {whose}; only its owner or an admin token may {verb} it"),
        ))
    }
}

impl<S: Send + Sync> FromRequestParts<S> for Caller {
    type Rejection = ApiError;
    async fn from_request_parts(parts: &mut Parts, _: &S) -> Result<Self, ApiError> {
        // the middleware runs on every route; a request it did not see has no rights
        Ok(parts.extensions.get::<Caller>().cloned().unwrap_or(Caller {
            name: None,
            admin: false,
            quotas: None,
        }))
    }
}

/// A 401 problem with `WWW-Authenticate: Bearer`.
fn unauthorized(detail: impl Into<String>) -> ApiError {
    ApiError::new(StatusCode::UNAUTHORIZED, detail).with_header(
        header::WWW_AUTHENTICATE,
        HeaderValue::from_static("Bearer realm=\"facetfit\""),
    )
}

/// The caller of a request with `headers`, `method` and `path`, or why it is refused.
async fn resolve(
    auth: &Auth,
    method: &Method,
    path: &str,
    authorization: Option<&HeaderValue>,
) -> Result<Caller, ApiError> {
    if auth.mode == AuthMode::Off || path == "/healthz" {
        return Ok(Caller::local());
    }
    let Some(value) = authorization else {
        let read = matches!(*method, Method::GET | Method::HEAD | Method::OPTIONS);
        if auth.mode == AuthMode::Writes && read {
            return Ok(Caller {
                name: None,
                admin: false,
                quotas: None,
            });
        }
        return Err(unauthorized(format!(
            "this server needs a token for {}: send 'Authorization: Bearer <token>' \
             (its operator creates one with `facetfit token create --name NAME`)",
            if auth.mode == AuthMode::All {
                "every request"
            } else {
                "every request that changes something"
            }
        )));
    };
    let secret = value
        .to_str()
        .ok()
        .and_then(|v| v.split_once(' '))
        .filter(|(scheme, _)| scheme.eq_ignore_ascii_case("bearer"))
        .map(|(_, s)| s.trim())
        .filter(|s| !s.is_empty())
        .ok_or_else(|| unauthorized("the Authorization header must be 'Bearer <token>'"))?;
    let row = auth
        .store
        .token_by_secret(secret)
        .await
        .map_err(ApiError::internal)?
        .ok_or_else(|| {
            unauthorized(
                "this token is not known to this server; check it, or ask the operator for \
                 one (`facetfit token create`)",
            )
        })?;
    if row.revoked_at.is_some() {
        return Err(unauthorized(format!(
            "the token '{}' was revoked; ask the operator for a new one",
            row.name
        )));
    }
    Ok(Caller {
        quotas: Some(Quotas {
            active_jobs: row.max_active_jobs.unwrap_or(auth.quotas.active_jobs),
            stored_bytes: row.max_stored_bytes.unwrap_or(auth.quotas.stored_bytes),
        }),
        name: Some(row.name),
        admin: row.admin,
    })
}

/// Middleware: find the request's [`Caller`] and hand it to the handler, or answer 401.
pub async fn authenticate(State(auth): State<Auth>, mut req: Request, next: Next) -> Response {
    let caller = resolve(
        &auth,
        req.method(),
        req.uri().path(),
        req.headers().get(header::AUTHORIZATION),
    )
    .await;
    match caller {
        Ok(caller) => {
            req.extensions_mut().insert(caller);
            next.run(req).await
        }
        Err(e) => e.into_response(),
    }
}

/// Add the bearer scheme to the OpenAPI document: the `bearer` security scheme, a token as
/// optional at the top level (the server's `--auth` decides), and the 401 every operation but
/// `GET /healthz` can answer; `GET /healthz` needs none.
pub(super) fn document(doc: &mut utoipa::openapi::OpenApi) {
    use utoipa::openapi::security::{Http, HttpAuthScheme, SecurityRequirement, SecurityScheme};
    use utoipa::openapi::{ContentBuilder, Ref, ResponseBuilder, header::HeaderBuilder};
    let mut bearer = Http::new(HttpAuthScheme::Bearer);
    bearer.bearer_format = Some("ff_ and 64 hex digits, made by `facetfit token create`".into());
    bearer.description = Some(
        "A token made by `facetfit token create`. Whether one is needed depends on the \
         server's --auth: off (never), writes (every method but GET, HEAD and OPTIONS) or all."
            .into(),
    );
    doc.components
        .get_or_insert_with(Default::default)
        .add_security_scheme("bearer", SecurityScheme::Http(bearer));
    let token = SecurityRequirement::new("bearer", Vec::<String>::new());
    doc.security = Some(vec![token, SecurityRequirement::default()]);
    let unauthorized = ResponseBuilder::new()
        .description(
            "No token where the server's --auth needs one, or a malformed, unknown or revoked \
             token",
        )
        .header(
            "WWW-Authenticate",
            HeaderBuilder::new()
                .schema(Some(utoipa::openapi::schema::Object::with_type(
                    utoipa::openapi::schema::Type::String,
                )))
                .description(Some("Bearer realm=\"facetfit\""))
                .build(),
        )
        .content(
            super::error::PROBLEM_JSON,
            ContentBuilder::new()
                .schema(Some(Ref::from_schema_name("Problem")))
                .build(),
        )
        .build();
    for (path, item) in doc.paths.paths.iter_mut() {
        let ops = [
            &mut item.get,
            &mut item.put,
            &mut item.post,
            &mut item.delete,
            &mut item.patch,
        ];
        for op in ops.into_iter().flatten() {
            if path == "/healthz" {
                op.security = Some(vec![SecurityRequirement::default()]);
            } else {
                op.responses
                    .responses
                    .insert("401".into(), unauthorized.clone().into());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loopback_defaults_to_off_and_anything_else_to_writes() {
        let at = |s: &str| AuthMode::default_for(s.parse().unwrap());
        assert_eq!(at("127.0.0.1:8080"), AuthMode::Off);
        assert_eq!(at("[::1]:8080"), AuthMode::Off);
        assert_eq!(at("0.0.0.0:8080"), AuthMode::Writes);
        assert_eq!(at("192.168.1.5:80"), AuthMode::Writes);
    }

    #[test]
    fn owners_and_admins_may_change_others_may_not() {
        let alice = Caller {
            name: Some("alice".into()),
            admin: false,
            quotas: None,
        };
        assert!(alice.may_change(Some("alice")));
        assert!(!alice.may_change(Some("bob")));
        assert!(!alice.may_change(None));
        let reader = Caller {
            name: None,
            admin: false,
            quotas: None,
        };
        assert!(!reader.may_change(None));
        assert!(Caller::local().may_change(Some("bob")));
    }
}
