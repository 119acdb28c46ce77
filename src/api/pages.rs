//! The pages and summary plots: `GET /` (every stored material, linked to its page),
//! `GET /v1/materials/{id}/report.html` (the seed's per-material page) and
//! `GET /v1/summary/{eps,rmse}.{svg,png}` (ε or RMSE per material for each model over the
//! stored fits). They are made from the store's current contents, so their cache keys hash
//! those contents and clients revalidate them (`Cache-Control: no-cache`, `ETag`).
//!
//! Owns: these routes and what they gather from the store. Must not touch: markup and drawing
//! ([`crate::viz::html`], [`crate::viz::summary`]) or SQL.

use super::AppState;
use super::cache::{self, Freshness, Key};
use super::error::{ApiError, Query};
use super::pictures::{StoredFit, material_name, on_pool};
use super::renders::RenderQuery;
use crate::brdf::ModelKind;
use crate::fit::Preset;
use crate::store::FitFilter;
use crate::viz::html::{self, IndexMaterial, Report, ReportFit};
use crate::viz::summary::{self, Metric, MetricRow};
use axum::extract::{Path, State};
use axum::http::HeaderMap;
use axum::response::Response;
use serde::Deserialize;
use std::collections::BTreeMap;
use utoipa::IntoParams;

/// The most fits a page or a summary reads.
const MAX_FITS: i64 = 20_000;

/// The best stored fit (lowest ε) per (material, model) matching `filter`.
async fn best_fits(
    st: &AppState,
    filter: &FitFilter,
) -> Result<BTreeMap<(String, ModelKind), StoredFit>, ApiError> {
    let mut best: BTreeMap<(String, ModelKind), StoredFit> = BTreeMap::new();
    let mut offset = 0;
    loop {
        let (rows, total) = st.store.list_fits(filter, 1000, offset).await?;
        let n = rows.len() as i64;
        for row in rows {
            let fit = StoredFit::of(row)?;
            let k = (fit.row.material_sha256.clone(), fit.params.model);
            if best.get(&k).is_none_or(|b| fit.row.eps < b.row.eps) {
                best.insert(k, fit);
            }
        }
        offset += n;
        if n == 0 || offset >= total || offset >= MAX_FITS {
            break;
        }
    }
    Ok(best)
}

fn check_material(sha: &str) -> Result<(), ApiError> {
    if crate::store::is_sha256_hex(sha) {
        Ok(())
    } else {
        Err(ApiError::unprocessable(format!(
            "material must be a sha256 (64 lowercase hex digits); got '{sha}'"
        )))
    }
}

/// Query of the summary plots.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct SummaryQuery {
    /// Only fits of this preset (default: the best fit of any preset).
    #[param(inline)]
    pub preset: Option<Preset>,
    /// Only this material (its sha256).
    #[param(pattern = "^[0-9a-f]{64}$")]
    pub material: Option<String>,
}

async fn summary_plot(
    st: AppState,
    q: SummaryQuery,
    metric: Metric,
    png: bool,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    if let Some(m) = &q.material {
        check_material(m)?;
    }
    let filter = FitFilter {
        material: q.material.clone(),
        preset: q.preset.map(|p| p.name().to_string()),
        ..FitFilter::default()
    };
    let best = best_fits(&st, &filter).await?;
    let mut names: BTreeMap<String, String> = BTreeMap::new();
    let mut rows = Vec::with_capacity(best.len());
    for ((sha, model), fit) in &best {
        if !names.contains_key(sha) {
            names.insert(sha.clone(), material_name(&st, sha).await?);
        }
        rows.push(MetricRow {
            material: names.get(sha).cloned().unwrap_or_default(),
            model: model.name().to_string(),
            value: match metric {
                Metric::Eps => fit.row.eps,
                Metric::Rmse => fit.row.rmse,
            },
        });
    }
    let title = match q.preset {
        Some(p) => format!("best stored fit per model, preset {p}"),
        None => "best stored fit per model, any preset".to_string(),
    };
    let ext = if png { "png" } else { "svg" };
    let content_type = if png { "image/png" } else { "image/svg+xml" };
    let rows_json = serde_json::to_string(&rows).map_err(ApiError::internal)?;
    let key = Key::of(&["summary", metric.name(), ext, &title, &rows_json]);
    if st.pictures.not_modified(&headers, &key) {
        return Ok(cache::not_modified(
            content_type,
            &key,
            Freshness::Revalidate,
        ));
    }
    let bytes = st
        .pictures
        .get_or_make(&key, ext, async {
            on_pool(&st, move || {
                if png {
                    summary::summary_png(&rows, metric, &title)
                } else {
                    Ok(summary::summary_svg(&rows, metric, &title)?.into_bytes())
                }
            })
            .await
        })
        .await?;
    Ok(cache::response(
        bytes,
        content_type,
        &key,
        Freshness::Revalidate,
    ))
}

macro_rules! summary_route {
    ($name:ident, $path:literal, $metric:expr, $png:expr, $ct:literal, $what:literal) => {
        #[doc = $what]
        #[utoipa::path(
            get,
            path = $path,
            tag = "pictures",
            params(SummaryQuery),
            responses(
                (status = 200, description = $what, content_type = $ct, body = String),
                (status = 304, description = "Not modified (If-None-Match named the ETag)"),
                (status = 400, description = "A query parameter the route does not take", body = super::error::Problem, content_type = "application/problem+json"),
                (status = 422, description = "Invalid request, with the reason", body = super::error::Problem, content_type = "application/problem+json"),
            )
        )]
        pub async fn $name(
            State(st): State<AppState>,
            Query(q): Query<SummaryQuery>,
            headers: HeaderMap,
        ) -> Result<Response, ApiError> {
            summary_plot(st, q, $metric, $png, headers).await
        }
    };
}

summary_route!(
    summary_eps_svg,
    "/v1/summary/eps.svg",
    Metric::Eps,
    false,
    "image/svg+xml",
    "ε per material for each model (the best stored fit of each), SVG"
);
summary_route!(
    summary_eps_png,
    "/v1/summary/eps.png",
    Metric::Eps,
    true,
    "image/png",
    "ε per material for each model (the best stored fit of each), PNG"
);
summary_route!(
    summary_rmse_svg,
    "/v1/summary/rmse.svg",
    Metric::Rmse,
    false,
    "image/svg+xml",
    "RMSE per material for each model (the best stored fit of each), SVG"
);
summary_route!(
    summary_rmse_png,
    "/v1/summary/rmse.png",
    Metric::Rmse,
    true,
    "image/png",
    "RMSE per material for each model (the best stored fit of each), PNG"
);

/// Query of a material's page: which fits, and the renders' settings.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct ReportQuery {
    /// Only fits of this preset (default: each model's best fit of any preset).
    #[param(inline)]
    pub preset: Option<Preset>,
    /// Render size in pixels (see the render routes).
    #[param(minimum = 16, maximum = 1024)]
    pub size: Option<u32>,
    /// Render samples per pixel.
    #[param(minimum = 1, maximum = 1024)]
    pub spp: Option<u32>,
    /// Render environment.
    #[param(inline)]
    pub env: Option<crate::viz::render::Environment>,
}

/// A material's page: the curves of each model fitted, the parameters, the renders.
#[utoipa::path(
    get,
    path = "/v1/materials/{id}/report.html",
    tag = "pictures",
    params(("id" = String, Path, description = "Material sha256"), ReportQuery),
    responses(
        (status = 200, description = "The page (plain HTML; its pictures load from this server)", content_type = "text/html", body = String),
        (status = 304, description = "Not modified (If-None-Match named the ETag)"),
        (status = 400, description = "A query parameter the route does not take", body = super::error::Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such material", body = super::error::Problem, content_type = "application/problem+json"),
        (status = 422, description = "A render setting out of bounds, named", body = super::error::Problem, content_type = "application/problem+json"),
    )
)]
pub async fn report_html(
    State(st): State<AppState>,
    Path(id): Path<String>,
    Query(q): Query<ReportQuery>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let material = st
        .store
        .get_material(&id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("no material {id}")))?;
    let render = RenderQuery {
        size: q.size,
        spp: q.spp,
        env: q.env,
    };
    let settings = render.settings(st.render_limits)?;
    let suffix = render.query_string();
    let filter = FitFilter {
        material: Some(material.sha256.clone()),
        preset: q.preset.map(|p| p.name().to_string()),
        ..FitFilter::default()
    };
    let best = best_fits(&st, &filter).await?;
    let sha = material.sha256.clone();
    let name = material
        .name
        .clone()
        .unwrap_or_else(|| sha.chars().take(12).collect());
    let fits = best
        .values()
        .map(|f| ReportFit {
            model: f.params.model.name().to_string(),
            preset: f.row.preset.clone(),
            eps: f.row.eps,
            rmse: f.row.rmse,
            params: html::param_cells(&f.params),
            curves_href: format!("/v1/fits/{}/plot.svg", f.row.id),
            curves_json_href: Some(format!("/v1/fits/{}/curves.json", f.row.id)),
            render_href: format!("/v1/fits/{}/render.png{suffix}", f.row.id),
            difference_href: format!("/v1/fits/{}/difference.png{suffix}", f.row.id),
        })
        .collect();
    let page = Report {
        material: name,
        sha256: sha.clone(),
        measured_render_href: format!("/v1/materials/{sha}/render.png{suffix}"),
        render_settings: html::describe_settings(&settings),
        fits,
        links: vec![
            ("all materials".into(), "/".into()),
            ("material (JSON)".into(), format!("/v1/materials/{sha}")),
            ("its fits (JSON)".into(), format!("/v1/fits?material={sha}")),
        ],
    };
    Ok(page_response(&st, &headers, "report", html::report(&page)))
}

/// The index page: every stored material (newest first, up to 500) linked to its page.
#[utoipa::path(
    get,
    path = "/",
    tag = "pictures",
    responses(
        (status = 200, description = "The index page (plain HTML)", content_type = "text/html", body = String),
        (status = 304, description = "Not modified (If-None-Match named the ETag)"),
    )
)]
pub async fn index(State(st): State<AppState>, headers: HeaderMap) -> Result<Response, ApiError> {
    let (rows, total) = st.store.list_materials(500, 0).await?;
    let mut materials = Vec::with_capacity(rows.len());
    for m in rows {
        let filter = FitFilter {
            material: Some(m.sha256.clone()),
            ..FitFilter::default()
        };
        let (_, fits) = st.store.list_fits(&filter, 1, 0).await?;
        materials.push(IndexMaterial {
            name: m
                .name
                .unwrap_or_else(|| m.sha256.chars().take(12).collect()),
            sha256: m.sha256,
            fits,
        });
    }
    Ok(page_response(
        &st,
        &headers,
        "index",
        html::index(&materials, total),
    ))
}

/// A page's response: its `ETag` hashes the markup, so a client revalidating an unchanged page
/// gets a 304.
fn page_response(st: &AppState, headers: &HeaderMap, kind: &str, html: String) -> Response {
    const HTML: &str = "text/html; charset=utf-8";
    let key = Key::of(&[kind, &html]);
    if st.pictures.not_modified(headers, &key) {
        return cache::not_modified(HTML, &key, Freshness::Revalidate);
    }
    cache::response(
        std::sync::Arc::new(html.into_bytes()),
        HTML,
        &key,
        Freshness::Revalidate,
    )
}
