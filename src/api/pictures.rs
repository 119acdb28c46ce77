//! The pictures of one fit: `GET /v1/fits/{id}/plot.svg`, `/plot.png` and `/curves.json` (the
//! in-plane curves). Each is made on the fit pool on first request and then served from the
//! picture cache ([`super::cache`]).
//!
//! Owns: these routes, loading what a picture is made from (the fit's row, the material's
//! parsed table, kept for the last few materials) and the mapping of drawing errors to HTTP.
//! Must not touch: drawing (it calls [`crate::viz`]) or SQL.

use super::AppState;
use super::cache::{self, Freshness, Key};
use super::error::{ApiError, Query};
use crate::brdf::{ModelParams, Smith};
use crate::fit::SmithForm;
use crate::merl::Merl;
use crate::store::FitRow;
use crate::viz::VizError;
use crate::viz::curves::Curves;
use crate::viz::plot::{self, Scale};
use axum::extract::{Path, State};
use axum::http::HeaderMap;
use axum::response::Response;
use serde::Deserialize;
use std::sync::{Arc, Mutex};
use utoipa::IntoParams;

/// Parsed MERL tables of the materials pictured last (a table is 35 MB in memory; parsing one
/// takes a few hundred milliseconds, a page asks for it a dozen times).
#[derive(Debug, Default)]
pub struct Tables {
    recent: Mutex<Vec<(String, Arc<Merl>)>>,
}

/// How many parsed tables [`Tables`] keeps.
const TABLES_KEPT: usize = 2;

impl Tables {
    fn get(&self, sha: &str) -> Option<Arc<Merl>> {
        let recent = self.recent.lock().ok()?;
        recent
            .iter()
            .find(|(s, _)| s == sha)
            .map(|(_, m)| m.clone())
    }

    fn put(&self, sha: &str, merl: Arc<Merl>) {
        if let Ok(mut recent) = self.recent.lock() {
            recent.retain(|(s, _)| s != sha);
            recent.insert(0, (sha.to_string(), merl));
            recent.truncate(TABLES_KEPT);
        }
    }
}

/// A drawing error as an HTTP error: a bound a request broke is 422, anything else 500.
pub fn viz_error(e: VizError) -> ApiError {
    match e {
        VizError::OutOfBounds { .. } => ApiError::unprocessable(e.to_string()),
        other => ApiError::internal(other),
    }
}

/// Run `f` on the fit pool; a panic there is a 500.
pub async fn on_pool<T, F>(st: &AppState, f: F) -> Result<T, ApiError>
where
    T: Send + 'static,
    F: FnOnce() -> Result<T, VizError> + Send + 'static,
{
    st.runner
        .compute(f)
        .await
        .ok_or_else(|| ApiError::internal("making the picture failed on the fit pool"))?
        .map_err(viz_error)
}

/// The parsed table of material `sha`, from memory or parsed on the fit pool.
pub async fn table(st: &AppState, sha: &str) -> Result<Arc<Merl>, ApiError> {
    if let Some(m) = st.tables.get(sha) {
        return Ok(m);
    }
    let bytes = st.store.read_object(sha).await?;
    let merl = st
        .runner
        .compute(move || Merl::from_bytes(&bytes))
        .await
        .ok_or_else(|| ApiError::internal("parsing the material failed on the fit pool"))?
        .map_err(ApiError::internal)?;
    let merl = Arc::new(merl);
    st.tables.put(sha, merl.clone());
    Ok(merl)
}

/// A stored fit with what pictures need of it.
#[derive(Debug, Clone)]
pub struct StoredFit {
    /// The row.
    pub row: FitRow,
    /// Its model parameters.
    pub params: ModelParams,
    /// The Smith form it was fitted with.
    pub smith: Smith,
}

impl StoredFit {
    /// The parts of a cache key that name this fit's model exactly.
    pub fn key_parts(&self) -> [&str; 3] {
        [
            &self.row.material_sha256,
            &self.row.params,
            smith_name(self.smith),
        ]
    }
}

fn smith_name(s: Smith) -> &'static str {
    match s {
        Smith::Separable => "separable",
        Smith::HeightCorrelated => "height-correlated",
    }
}

/// Parse a fit id from the path.
pub fn fit_id(id: &str) -> Result<i64, ApiError> {
    id.parse::<i64>()
        .ok()
        .filter(|n| *n > 0)
        .ok_or_else(|| ApiError::not_found(format!("no fit '{id}': fit ids are positive integers")))
}

/// Load fit `id` or answer 404.
pub async fn stored_fit(st: &AppState, id: i64) -> Result<StoredFit, ApiError> {
    let row = st
        .store
        .get_fit(id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("no fit {id}")))?;
    StoredFit::of(row)
}

impl StoredFit {
    /// Parse a row's parameters and options.
    pub fn of(row: FitRow) -> Result<StoredFit, ApiError> {
        let params: ModelParams = serde_json::from_str(&row.params).map_err(ApiError::internal)?;
        Ok(StoredFit {
            smith: smith_of_key(&row.fit_key),
            row,
            params,
        })
    }
}

/// The Smith form of an options key: the canonical JSON of the fit's options without their
/// model list (so it is read as a field, not as a whole [`crate::fit::FitOptions`], which
/// needs the list); options stored without one are separable.
fn smith_of_key(fit_key: &str) -> Smith {
    serde_json::from_str::<serde_json::Value>(fit_key)
        .ok()
        .and_then(|v| serde_json::from_value::<SmithForm>(v.get("smith")?.clone()).ok())
        .unwrap_or_default()
        .into()
}

/// The material's display name: its upload name, else the start of its sha256.
pub async fn material_name(st: &AppState, sha: &str) -> Result<String, ApiError> {
    let row = st.store.get_material(sha).await?;
    Ok(row
        .and_then(|m| m.name)
        .unwrap_or_else(|| sha.chars().take(12).collect()))
}

/// Query of the curve routes.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct CurvesQuery {
    /// `log` (the default) or `linear`.
    #[param(inline)]
    pub scale: Option<Scale>,
}

/// The three forms of a fit's curves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum CurvesForm {
    Svg,
    Png,
    Json,
}

impl CurvesForm {
    fn ext(self) -> &'static str {
        match self {
            CurvesForm::Svg => "svg",
            CurvesForm::Png => "png",
            CurvesForm::Json => "json",
        }
    }

    fn content_type(self) -> &'static str {
        match self {
            CurvesForm::Svg => "image/svg+xml",
            CurvesForm::Png => "image/png",
            CurvesForm::Json => "application/json",
        }
    }
}

async fn curves(
    st: AppState,
    id: String,
    scale: Scale,
    form: CurvesForm,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let fit = stored_fit(&st, fit_id(&id)?).await?;
    let scale_text = match form {
        CurvesForm::Json => String::new(), // the numbers do not depend on the scale
        _ => scale.to_string(),
    };
    let name = material_name(&st, &fit.row.material_sha256).await?;
    let [sha, params, smith] = fit.key_parts();
    let key = Key::of(&["curves", form.ext(), &name, sha, params, smith, &scale_text]);
    if st.pictures.not_modified(&headers, &key) {
        return Ok(cache::not_modified(
            form.content_type(),
            &key,
            Freshness::Immutable,
        ));
    }
    let bytes = st
        .pictures
        .get_or_make(&key, form.ext(), async {
            let merl = table(&st, &fit.row.material_sha256).await?;
            let (p, smith) = (fit.params.clone(), fit.smith);
            on_pool(&st, move || {
                let c = Curves::compute(&name, &merl, &p, smith)?;
                match form {
                    CurvesForm::Svg => Ok(plot::curves_svg(&c, scale)?.into_bytes()),
                    CurvesForm::Png => plot::curves_png(&c, scale),
                    CurvesForm::Json => {
                        serde_json::to_vec(&c).map_err(|e| VizError::Encode(e.to_string()))
                    }
                }
            })
            .await
        })
        .await?;
    Ok(cache::response(
        bytes,
        form.content_type(),
        &key,
        Freshness::Immutable,
    ))
}

/// A fit's in-plane curves as SVG.
#[utoipa::path(
    get,
    path = "/v1/fits/{id}/plot.svg",
    tag = "pictures",
    params(("id" = i64, Path, description = "Fit id"), CurvesQuery),
    responses(
        (status = 200, description = "The measured table and the model in the plane of incidence at θi = 10°, 45° and 80°, one panel per channel", content_type = "image/svg+xml", body = String),
        (status = 304, description = "Not modified (If-None-Match named the ETag)"),
        (status = 400, description = "A query parameter the route does not take", body = super::error::Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such fit", body = super::error::Problem, content_type = "application/problem+json"),
        (status = 422, description = "A scale other than log or linear, named", body = super::error::Problem, content_type = "application/problem+json"),
    )
)]
pub async fn plot_svg(
    State(st): State<AppState>,
    Path(id): Path<String>,
    Query(q): Query<CurvesQuery>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    curves(
        st,
        id,
        q.scale.unwrap_or_default(),
        CurvesForm::Svg,
        headers,
    )
    .await
}

/// A fit's in-plane curves as PNG (text in the embedded font).
#[utoipa::path(
    get,
    path = "/v1/fits/{id}/plot.png",
    tag = "pictures",
    params(("id" = i64, Path, description = "Fit id"), CurvesQuery),
    responses(
        (status = 200, description = "The plot of plot.svg as a 1200×420 PNG", content_type = "image/png", body = Vec<u8>),
        (status = 304, description = "Not modified (If-None-Match named the ETag)"),
        (status = 400, description = "A query parameter the route does not take", body = super::error::Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such fit", body = super::error::Problem, content_type = "application/problem+json"),
        (status = 422, description = "A scale other than log or linear, named", body = super::error::Problem, content_type = "application/problem+json"),
    )
)]
pub async fn plot_png(
    State(st): State<AppState>,
    Path(id): Path<String>,
    Query(q): Query<CurvesQuery>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    curves(
        st,
        id,
        q.scale.unwrap_or_default(),
        CurvesForm::Png,
        headers,
    )
    .await
}

/// The numbers behind a fit's in-plane curves.
#[utoipa::path(
    get,
    path = "/v1/fits/{id}/curves.json",
    tag = "pictures",
    params(("id" = i64, Path, description = "Fit id")),
    responses(
        (status = 200, description = "θo and, per incidence angle and channel, the measured and the model's BRDF values (null where the measured cell is invalid)", body = Object),
        (status = 304, description = "Not modified (If-None-Match named the ETag)"),
        (status = 404, description = "No such fit", body = super::error::Problem, content_type = "application/problem+json"),
    )
)]
pub async fn curves_json(
    State(st): State<AppState>,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    curves(st, id, Scale::default(), CurvesForm::Json, headers).await
}

/// Make (or find cached) fit `id`'s default curves SVG, as its GET would.
pub(super) async fn make_curves_svg(st: &AppState, id: i64) -> Result<(), ApiError> {
    curves(
        st.clone(),
        id.to_string(),
        Scale::default(),
        CurvesForm::Svg,
        HeaderMap::new(),
    )
    .await
    .map(drop)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_smith_form_is_read_from_the_options_key() {
        let sha = "ab".repeat(32);
        let key = |smith: &str| {
            let extra = serde_json::json!({ "smith": smith });
            crate::jobs::normalise(&sha, None, None, None, extra.as_object().cloned())
                .unwrap()
                .fit_key
        };
        assert_eq!(
            smith_of_key(&key("height-correlated")),
            Smith::HeightCorrelated
        );
        assert_eq!(smith_of_key(&key("separable")), Smith::Separable);
        assert_eq!(smith_of_key("{}"), Smith::Separable);
    }
}
