//! The renders: `GET /v1/materials/{id}/render.png` (the sphere with the measured table),
//! `GET /v1/fits/{id}/render.png` and `/render.exr` (with the fitted model) and
//! `/difference.png` (the model's relative difference from the measured render). A render runs
//! once per (material or fit, size, samples, environment) on the fit pool; its linear image
//! is cached as OpenEXR and its PNG beside it, so a difference image reuses both renders.
//!
//! Owns: these routes and their query (bounds → 422 naming the parameter). Must not touch:
//! the renderer ([`crate::viz::render`]) or SQL.

use super::AppState;
use super::cache::{self, Freshness, Key};
use super::error::{ApiError, Query};
use super::pictures::{StoredFit, fit_id, on_pool, stored_fit, table, viz_error};
use crate::viz::difference::difference_png;
use crate::viz::image::{Image, decode_exr, encode_exr, encode_png};
use crate::viz::render::{self, Environment, RenderSettings};
use axum::extract::{Path, State};
use axum::http::HeaderMap;
use axum::response::Response;
use serde::Deserialize;
use std::sync::Arc;
use utoipa::IntoParams;

/// Query of the render routes.
#[derive(Debug, Clone, Default, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct RenderQuery {
    /// Width and height in pixels, 16–1024 (default 256).
    #[param(minimum = 16, maximum = 1024)]
    pub size: Option<u32>,
    /// Samples per pixel, 1–1024 (default 64).
    #[param(minimum = 1, maximum = 1024)]
    pub spp: Option<u32>,
    /// The lighting: `sky` (default) or `studio`.
    #[param(inline)]
    pub env: Option<Environment>,
}

/// This server's largest render: size and samples per pixel (`serve --max-render-size`,
/// `--max-render-spp`), at most the renderer's own bounds ([`RenderSettings::SIZE`],
/// [`RenderSettings::SPP`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RenderLimits {
    /// Largest `size`.
    pub size: u32,
    /// Largest `spp`.
    pub spp: u32,
}

impl Default for RenderLimits {
    fn default() -> Self {
        Self {
            size: RenderSettings::SIZE.1,
            spp: RenderSettings::SPP.1,
        }
    }
}

impl RenderQuery {
    /// The settings, with defaults filled in and bounds checked: the renderer's, then this
    /// server's `limits` (422 names the parameter, its value and the bound).
    pub fn settings(&self, limits: RenderLimits) -> Result<RenderSettings, ApiError> {
        let d = RenderSettings::default();
        let s = RenderSettings {
            size: self.size.unwrap_or(d.size),
            spp: self.spp.unwrap_or(d.spp),
            env: self.env.unwrap_or(d.env),
            ..d
        };
        s.check().map_err(viz_error)?;
        for (name, value, bound) in [("size", s.size, limits.size), ("spp", s.spp, limits.spp)] {
            if value > bound {
                return Err(ApiError::unprocessable(format!(
                    "`{name}` = {value} is above this server's bound of {bound}; ask for at \
                     most {bound}"
                )));
            }
        }
        Ok(s)
    }

    /// The query as given, for links that must render the same (`""` when none was given).
    pub fn query_string(&self) -> String {
        let mut parts = Vec::new();
        if let Some(s) = self.size {
            parts.push(format!("size={s}"));
        }
        if let Some(s) = self.spp {
            parts.push(format!("spp={s}"));
        }
        if let Some(e) = self.env {
            parts.push(format!("env={e}"));
        }
        if parts.is_empty() {
            String::new()
        } else {
            format!("?{}", parts.join("&"))
        }
    }
}

fn settings_part(s: &RenderSettings) -> String {
    format!(
        "size={} spp={} env={} seed={}",
        s.size, s.spp, s.env, s.seed
    )
}

/// What a render shows.
enum Subject {
    Measured(String),
    Fit(Box<StoredFit>),
}

impl Subject {
    fn key(&self, s: &RenderSettings) -> Key {
        let settings = settings_part(s);
        match self {
            Subject::Measured(sha) => Key::of(&["render", "measured", sha, &settings]),
            Subject::Fit(f) => {
                let [sha, params, smith] = f.key_parts();
                Key::of(&["render", "model", sha, params, smith, &settings])
            }
        }
    }
}

/// The linear render of `subject`: the cached EXR decoded, or rendered on the fit pool (its
/// EXR and PNG then cached).
async fn linear(
    st: &AppState,
    subject: &Subject,
    s: RenderSettings,
) -> Result<Arc<Image>, ApiError> {
    let key = subject.key(&s);
    if let Some(bytes) = st.pictures.lookup(&key, "exr").await {
        return Ok(Arc::new(on_pool(st, move || decode_exr(&bytes)).await?));
    }
    let exr = st
        .pictures
        .get_or_make(&key, "exr", async {
            let image = match subject {
                Subject::Measured(sha) => {
                    let merl = table(st, sha).await?;
                    on_pool(st, move || render::render_measured(&merl, &s)).await?
                }
                Subject::Fit(f) => {
                    let (p, smith) = (f.params.clone(), f.smith);
                    on_pool(st, move || render::render_model_with(&p, smith, &s)).await?
                }
            };
            let image = Arc::new(image);
            let img = image.clone();
            let (exr, png) = on_pool(st, move || {
                Ok((encode_exr(&img)?, encode_png(&img, render::TONE_MAP)?))
            })
            .await?;
            st.pictures.store(&key, "png", &png).await;
            Ok(exr)
        })
        .await?;
    Ok(Arc::new(on_pool(st, move || decode_exr(&exr)).await?))
}

/// The PNG or EXR of a render (made if missing).
async fn render_file(
    st: AppState,
    subject: Subject,
    q: RenderQuery,
    exr: bool,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let s = q.settings(st.render_limits)?;
    let key = subject.key(&s);
    let (ext, content_type) = if exr {
        ("exr", "image/x-exr")
    } else {
        ("png", "image/png")
    };
    if st.pictures.not_modified(&headers, &key) {
        return Ok(cache::not_modified(
            content_type,
            &key,
            Freshness::Immutable,
        ));
    }
    let bytes = match st.pictures.cached(&key, ext).await {
        Some(bytes) => bytes,
        None => {
            linear(&st, &subject, s).await?;
            st.pictures.lookup(&key, ext).await.ok_or_else(|| {
                ApiError::internal("the render's file could not be written to the cache")
            })?
        }
    };
    Ok(cache::response(
        Arc::new(bytes),
        content_type,
        &key,
        Freshness::Immutable,
    ))
}

/// The sphere rendered with a material's measured table.
#[utoipa::path(
    get,
    path = "/v1/materials/{id}/render.png",
    tag = "pictures",
    params(("id" = String, Path, description = "Material sha256"), RenderQuery),
    responses(
        (status = 200, description = "Tone-mapped sRGB PNG of the sphere lit by the environment, shaded by the table's nearest-cell lookup", content_type = "image/png", body = Vec<u8>),
        (status = 304, description = "Not modified (If-None-Match named the ETag)"),
        (status = 400, description = "A query parameter the route does not take", body = super::error::Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such material", body = super::error::Problem, content_type = "application/problem+json"),
        (status = 422, description = "size or spp out of bounds, named", body = super::error::Problem, content_type = "application/problem+json"),
    )
)]
pub async fn material_render_png(
    State(st): State<AppState>,
    Path(id): Path<String>,
    Query(q): Query<RenderQuery>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    if st.store.get_material(&id).await?.is_none() {
        return Err(ApiError::not_found(format!("no material {id}")));
    }
    render_file(st, Subject::Measured(id), q, false, headers).await
}

async fn fit_subject(st: &AppState, id: &str) -> Result<Subject, ApiError> {
    Ok(Subject::Fit(Box::new(stored_fit(st, fit_id(id)?).await?)))
}

/// The sphere rendered with a fitted model, PNG.
#[utoipa::path(
    get,
    path = "/v1/fits/{id}/render.png",
    tag = "pictures",
    params(("id" = i64, Path, description = "Fit id"), RenderQuery),
    responses(
        (status = 200, description = "Tone-mapped sRGB PNG of the sphere shaded by the model (its own importance sampling, MIS with the light)", content_type = "image/png", body = Vec<u8>),
        (status = 304, description = "Not modified (If-None-Match named the ETag)"),
        (status = 400, description = "A query parameter the route does not take", body = super::error::Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such fit", body = super::error::Problem, content_type = "application/problem+json"),
        (status = 422, description = "size or spp out of bounds, named", body = super::error::Problem, content_type = "application/problem+json"),
    )
)]
pub async fn fit_render_png(
    State(st): State<AppState>,
    Path(id): Path<String>,
    Query(q): Query<RenderQuery>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let subject = fit_subject(&st, &id).await?;
    render_file(st, subject, q, false, headers).await
}

/// The sphere rendered with a fitted model, linear OpenEXR.
#[utoipa::path(
    get,
    path = "/v1/fits/{id}/render.exr",
    tag = "pictures",
    params(("id" = i64, Path, description = "Fit id"), RenderQuery),
    responses(
        (status = 200, description = "Linear RGB (32-bit float, uncompressed) OpenEXR of the render", content_type = "image/x-exr", body = Vec<u8>),
        (status = 304, description = "Not modified (If-None-Match named the ETag)"),
        (status = 400, description = "A query parameter the route does not take", body = super::error::Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such fit", body = super::error::Problem, content_type = "application/problem+json"),
        (status = 422, description = "size or spp out of bounds, named", body = super::error::Problem, content_type = "application/problem+json"),
    )
)]
pub async fn fit_render_exr(
    State(st): State<AppState>,
    Path(id): Path<String>,
    Query(q): Query<RenderQuery>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let subject = fit_subject(&st, &id).await?;
    render_file(st, subject, q, true, headers).await
}

/// The false-colour relative difference of a fit's render from the measured render.
#[utoipa::path(
    get,
    path = "/v1/fits/{id}/difference.png",
    tag = "pictures",
    params(("id" = i64, Path, description = "Fit id"), RenderQuery),
    responses(
        (status = 200, description = "|model − measured| / measured per pixel in false colour, with its colour bar", content_type = "image/png", body = Vec<u8>),
        (status = 304, description = "Not modified (If-None-Match named the ETag)"),
        (status = 400, description = "A query parameter the route does not take", body = super::error::Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such fit", body = super::error::Problem, content_type = "application/problem+json"),
        (status = 422, description = "size or spp out of bounds, named", body = super::error::Problem, content_type = "application/problem+json"),
    )
)]
pub async fn fit_difference_png(
    State(st): State<AppState>,
    Path(id): Path<String>,
    Query(q): Query<RenderQuery>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let s = q.settings(st.render_limits)?;
    let fit = stored_fit(&st, fit_id(&id)?).await?;
    let measured = Subject::Measured(fit.row.material_sha256.clone());
    let model = Subject::Fit(Box::new(fit));
    let key = Key::of(&[
        "difference",
        model.key(&s).as_str(),
        measured.key(&s).as_str(),
    ]);
    if st.pictures.not_modified(&headers, &key) {
        return Ok(cache::not_modified("image/png", &key, Freshness::Immutable));
    }
    let bytes = st
        .pictures
        .get_or_make(&key, "png", async {
            let (m, r) = tokio::try_join!(linear(&st, &model, s), linear(&st, &measured, s))?;
            on_pool(&st, move || difference_png(&m, &r)).await
        })
        .await?;
    Ok(cache::response(
        bytes,
        "image/png",
        &key,
        Freshness::Immutable,
    ))
}

/// Make (or find cached) the default render of material `sha`'s measured table, as its GET
/// would: the scene pictures task calls it so a later GET is a cache hit.
pub(super) async fn make_measured(st: &AppState, sha: &str) -> Result<(), ApiError> {
    let subject = Subject::Measured(sha.to_string());
    render_file(
        st.clone(),
        subject,
        RenderQuery::default(),
        false,
        HeaderMap::new(),
    )
    .await
    .map(drop)
}

/// Make (or find cached) the default render of `fit`.
pub(super) async fn make_fit_render(st: &AppState, fit: StoredFit) -> Result<(), ApiError> {
    let subject = Subject::Fit(Box::new(fit));
    render_file(
        st.clone(),
        subject,
        RenderQuery::default(),
        false,
        HeaderMap::new(),
    )
    .await
    .map(drop)
}

/// Make (or find cached) the default difference image of fit `id`.
pub(super) async fn make_difference(st: &AppState, id: i64) -> Result<(), ApiError> {
    fit_difference_png(
        State(st.clone()),
        Path(id.to_string()),
        Query(RenderQuery::default()),
        HeaderMap::new(),
    )
    .await
    .map(drop)
}
