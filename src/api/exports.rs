//! `GET /v1/fits/{id}/export?format=mitsuba3|pbrt-v4|blender|gltf`: a stored fit as a
//! renderer's material file. When the format lacks the fit's distribution (STD and Löw
//! anywhere, Beckmann outside Mitsuba 3), the best-ε stored fit of a model the format takes,
//! of the same material under the same options, is exported instead, and the response says so
//! in `X-Facetfit-Note` and in the file.
//!
//! Owns: this route and its response headers. Must not touch: the mappings (it calls
//! [`crate::export`]) or SQL.

use super::AppState;
use super::error::{ApiError, Query};
use super::pictures::{StoredFit, fit_id, material_name, stored_fit};
use crate::export::{self, Candidate, ExportError, Format, Material};
use axum::extract::{Path, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use utoipa::IntoParams;

/// Query of the export route.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct ExportQuery {
    /// The renderer's format: `mitsuba3` (GGX, Beckmann), `pbrt-v4`, `blender` or `gltf` (GGX).
    /// Required (a request without it is 422, naming the formats).
    // an `Option` only so that the 422 says what to give; the schema marks it required
    #[param(inline, required = true)]
    pub format: Option<Format>,
}

/// The name of the note header.
pub const NOTE_HEADER: &str = "x-facetfit-note";

/// `s` as a header value: printable ASCII (ε spelt `eps`, other letters outside ASCII `?`).
pub(super) fn ascii(s: &str) -> String {
    s.replace('ε', "eps")
        .replace('ö', "o")
        .chars()
        .map(|c| if (' '..='~').contains(&c) { c } else { '?' })
        .collect()
}

/// A file name from a material name: letters, digits, `-`, `_` and `.` kept, others `_`.
fn file_stem(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    let s = s.trim_start_matches('.');
    if s.is_empty() {
        "material".into()
    } else {
        s.into()
    }
}

/// A fit as a renderer's material file.
#[utoipa::path(
    get,
    path = "/v1/fits/{id}/export",
    tag = "fits",
    params(("id" = i64, Path, description = "Fit id"), ExportQuery),
    responses(
        (status = 200, description = "The file, as an attachment. X-Facetfit-Note says which fit was exported when it is not the one asked for (the format lacks its model), and why.", content(
            (String = "application/xml"),
            (String = "text/plain"),
            (String = "text/x-python"),
            (String = "model/gltf+json"),
        ), headers(
            ("x-facetfit-note" = String, description = "Which fit was exported instead of the one asked for, and why (absent when it is the one asked for)"),
            ("content-disposition" = String, description = "attachment; filename=NAME-MODEL.EXT"),
        )),
        (status = 400, description = "A query parameter the route does not take", body = super::error::Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such fit", body = super::error::Problem, content_type = "application/problem+json"),
        (status = 422, description = "No format given, an unknown one, or no stored fit of the material under the fit's options has a model the format takes; the detail names them", body = super::error::Problem, content_type = "application/problem+json"),
    )
)]
pub async fn fit_export(
    State(st): State<AppState>,
    Path(id): Path<String>,
    Query(q): Query<ExportQuery>,
) -> Result<Response, ApiError> {
    let format = q.format.ok_or_else(|| {
        ApiError::unprocessable(
            "give the renderer's format: format=mitsuba3, pbrt-v4, blender or gltf",
        )
    })?;
    let asked = stored_fit(&st, fit_id(&id)?).await?;
    let mut fits = vec![asked.clone()];
    if !format.expresses(asked.params.model) {
        let rows = st
            .store
            .fits_for_key(&asked.row.material_sha256, &asked.row.fit_key)
            .await?;
        for row in rows.into_iter().filter(|r| r.id != asked.row.id) {
            fits.push(StoredFit::of(row)?);
        }
    }
    let candidates: Vec<Candidate> = fits
        .iter()
        .map(|f| Candidate {
            label: format!("fit {}", f.row.id),
            params: f.params.clone(),
            eps: Some(f.row.eps),
        })
        .collect();
    let choice = export::choose(&candidates, format, Some(0)).map_err(|e| match e {
        ExportError::NoExpressibleFit { .. } => ApiError::unprocessable(format!(
            "fit {} is a {} fit and {} takes {} fits; the material has none under the same \
             options: queue a job with models [{}] and the same options, then export that fit",
            asked.row.id,
            asked.params.model,
            format.renderer(),
            format.models_text(),
            format
                .models()
                .iter()
                .map(|m| format!("\"{m}\""))
                .collect::<Vec<_>>()
                .join(", ")
        )),
        other => ApiError::unprocessable(other.to_string()),
    })?;
    let chosen = &fits[choice.index];
    let name = material_name(&st, &chosen.row.material_sha256).await?;
    let text = export::write(
        format,
        &[Material {
            name: name.clone(),
            params: chosen.params.clone(),
            smith: chosen.smith,
            note: choice.note.clone(),
        }],
    )
    .map_err(|e| ApiError::unprocessable(e.to_string()))?;
    let mut resp = (StatusCode::OK, text).into_response();
    let h = resp.headers_mut();
    h.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static(format.content_type()),
    );
    let filename = format!(
        "{}-{}.{}",
        file_stem(&name),
        chosen.params.model,
        format.extension()
    );
    if let Ok(v) = HeaderValue::from_str(&format!("attachment; filename=\"{filename}\"")) {
        h.insert(header::CONTENT_DISPOSITION, v);
    }
    if !choice.note.is_empty()
        && let Ok(v) = HeaderValue::from_str(&ascii(&choice.note))
    {
        h.insert(NOTE_HEADER, v);
    }
    Ok(resp)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_values_are_printable_ascii() {
        assert_eq!(ascii("STD … ε 0.01, Löw"), "STD ? eps 0.01, Low");
        assert_eq!(file_stem("../red plastic"), "_red_plastic");
        assert_eq!(file_stem("..."), "material");
    }
}
