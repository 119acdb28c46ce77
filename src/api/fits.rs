//! `/v1/fits`: the result table (filters, pagination, JSON or CSV) and single fits.
//!
//! Owns: the table's shapes and content negotiation. Must not touch: SQL.

use super::AppState;
use super::error::{ApiError, Json, Problem, Query};
use super::materials::page;
use super::types::{FITS_CSV_HEADER, Fit, FitPage, OptionsView};
use crate::brdf::ModelKind;
use crate::fit::Preset;
use crate::store::FitFilter;
use axum::extract::{Path, State};
use axum::http::{HeaderMap, header};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use utoipa::{IntoParams, ToSchema};

/// Response format of the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// JSON (the default).
    Json,
    /// CSV with a header line.
    Csv,
}

/// Query of `GET /v1/fits`.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct FitsQuery {
    /// Only this material (its sha256).
    #[param(pattern = "^[0-9a-f]{64}$")]
    pub material: Option<String>,
    /// Only this model.
    #[param(inline)]
    pub model: Option<ModelKind>,
    /// Only this preset.
    #[param(inline)]
    pub preset: Option<Preset>,
    /// Only fits with this seed.
    #[param(minimum = 0, maximum = 18446744073709551615_u64)]
    pub seed: Option<u64>,
    /// Only fits that ran with these options (the `options_key` of a row).
    #[param(pattern = "^[0-9a-f]{12}$")]
    pub options_key: Option<String>,
    /// Only fits stored by this job.
    #[param(minimum = 1)]
    pub job: Option<i64>,
    /// Page size, 1–1000 (default 100).
    #[param(minimum = 1, maximum = 1000)]
    pub limit: Option<i64>,
    /// Rows to skip (default 0).
    #[param(minimum = 0, maximum = 1000000000)]
    pub offset: Option<i64>,
    /// `csv` for CSV (same as `Accept: text/csv`), `json` for JSON.
    #[param(inline)]
    pub format: Option<Format>,
}

fn wants_csv(format: Option<Format>, headers: &HeaderMap) -> bool {
    match format {
        Some(Format::Csv) => true,
        Some(Format::Json) => false,
        None => headers
            .get(header::ACCEPT)
            .and_then(|v| v.to_str().ok())
            .is_some_and(|a| a.contains("text/csv")),
    }
}

/// The fits table: ρ, specular factor (ρs or A), ni, σ, γ (or B, C), ε, RMSE, N, wall time,
/// evaluations, seed and options key per fit, and a conductor Fresnel term's η and κ per
/// channel, as JSON or CSV, filtered by material, model, preset, seed, options key and job.
#[utoipa::path(
    get,
    path = "/v1/fits",
    tag = "fits",
    params(FitsQuery),
    responses(
        (status = 200, description = "The table", content(
            (FitPage = "application/json"),
            (String = "text/csv"),
        )),
        (status = 400, description = "A query parameter the route does not take, with the ones it takes", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid request, with the reason", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn list_fits(
    State(st): State<AppState>,
    Query(q): Query<FitsQuery>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let (limit, offset) = page(q.limit, q.offset)?;
    if let Some(m) = &q.material
        && !crate::store::is_sha256_hex(m)
    {
        return Err(ApiError::unprocessable(format!(
            "material must be a sha256 (64 lowercase hex digits); got '{m}'"
        )));
    }
    if let Some(k) = &q.options_key
        && !crate::store::is_options_key(k)
    {
        return Err(ApiError::unprocessable(format!(
            "options_key must be {} lowercase hex digits, as in a fit's options_key; got '{k}'",
            crate::store::OPTIONS_KEY_DIGITS
        )));
    }
    if let Some(j) = q.job
        && j < 1
    {
        return Err(ApiError::unprocessable(format!(
            "job must be a job id (a positive integer); got {j}"
        )));
    }
    let filter = FitFilter {
        material: q.material.clone(),
        model: q.model.map(|m| m.name().to_string()),
        preset: q.preset.map(|p| p.name().to_string()),
        options_key: q.options_key.clone(),
        seed: q.seed.map(|s| s.to_string()),
        job: q.job,
    };
    let (rows, total) = st.store.list_fits(&filter, limit, offset).await?;
    let items = rows
        .into_iter()
        .map(Fit::from_row)
        .collect::<Result<Vec<_>, _>>()?;
    if wants_csv(q.format, &headers) {
        let mut out = String::from(FITS_CSV_HEADER);
        out.push('\n');
        for f in &items {
            out.push_str(&f.csv_line());
            out.push('\n');
        }
        return Ok((
            [
                (header::CONTENT_TYPE, "text/csv; charset=utf-8".to_string()),
                (
                    header::HeaderName::from_static("x-total-count"),
                    total.to_string(),
                ),
            ],
            out,
        )
            .into_response());
    }
    Ok(Json(FitPage {
        items,
        total,
        limit,
        offset,
    })
    .into_response())
}

/// One stored fit.
#[utoipa::path(
    get,
    path = "/v1/fits/{id}",
    tag = "fits",
    params(("id" = i64, Path, description = "Fit id")),
    responses(
        (status = 200, description = "OK", body = Fit),
        (status = 404, description = "No such resource", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn get_fit(
    State(st): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<Fit>, ApiError> {
    let n = super::pictures::fit_id(&id)?;
    let row = st
        .store
        .get_fit(n)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("no fit {n}")))?;
    Ok(Json(Fit::from_row(row)?))
}

/// The options a fit ran with, by the fit's `options_key`: every option with its default
/// filled in, without the model list.
#[utoipa::path(
    get,
    path = "/v1/options/{key}",
    tag = "fits",
    params(("key" = String, Path, description = "An options key, as in a fit's options_key")),
    responses(
        (status = 200, description = "OK", body = OptionsView),
        (status = 404, description = "No such resource", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn get_options(
    State(st): State<AppState>,
    Path(key): Path<String>,
) -> Result<Json<OptionsView>, ApiError> {
    if !crate::store::is_options_key(&key) {
        return Err(ApiError::not_found(format!(
            "no options '{key}': options keys are {} lowercase hex digits, as in a fit's \
             options_key",
            crate::store::OPTIONS_KEY_DIGITS
        )));
    }
    let set = st.store.option_set(&key).await?.ok_or_else(|| {
        ApiError::not_found(format!(
            "no options {key}; the fits table lists the keys in use"
        ))
    })?;
    Ok(Json(OptionsView::from_set(set)?))
}
