//! `/v1/scenes`: submit a scene's manifest (through [`crate::jobs::scenes::submit_scene`],
//! which fits only the models the renderer expresses and reuses identical jobs and stored
//! fits), list scenes, show a scene's progress per material, and export the whole scene as one
//! renderer file. With outputs `renders` or `report`, a task makes each material's pictures
//! once its fits are stored, through the picture cache, so a later GET is a cache hit.
//!
//! Owns: the HTTP side of scenes and the pictures task. Must not touch: SQL, which models a
//! scene fits (jobs), the file formats (export).

use super::AppState;
use super::auth::Caller;
use super::error::{ApiError, Json, Problem, Query};
use super::exports::{NOTE_HEADER, ascii};
use super::pictures::StoredFit;
use super::scene_view::{
    MaterialState, Scene, ScenePage, SceneSummary, chosen_fit, material_status, row_models,
    scene_links, scene_view,
};
use crate::export::{self, Candidate, Format, Material};
use crate::jobs::scenes::{Manifest, Output, SceneError, submit_scene};
use crate::store::{FitRow, JobRow, JobStatus, SceneMaterialRow, SceneRow};
use axum::extract::{Path, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use std::time::Duration;
use utoipa::IntoParams;

impl From<SceneError> for ApiError {
    fn from(e: SceneError) -> Self {
        use crate::jobs::JobsError;
        match e {
            SceneError::Material {
                index,
                source: JobsError::NoSuchMaterial(m),
            } => ApiError::not_found(format!(
                "`materials[{index}].material`: no material {m}; upload it with POST \
                 /v1/materials first"
            )),
            SceneError::Material {
                index,
                source: JobsError::NotAMaterialId(m),
            } => ApiError::unprocessable(format!(
                "`materials[{index}].material` must be a material id (the sha256 returned by \
                 POST /v1/materials); got '{m}'"
            )),
            SceneError::Material { index, source } => match ApiError::from(source) {
                e if e.status.is_server_error() => e,
                mut e => {
                    // the status's headers (a 429's Retry-After) stay
                    e.detail = format!("`materials[{index}]`: {}", e.detail);
                    e
                }
            },
            SceneError::Options(n) if !n.is_request_error() => ApiError::internal(n),
            SceneError::Store(s) => s.into(),
            other => ApiError::unprocessable(other.to_string()),
        }
    }
}

/// A scene row's manifest, as stored.
fn manifest_of(scene: &SceneRow) -> Result<Manifest, ApiError> {
    serde_json::from_str(&scene.manifest).map_err(ApiError::internal)
}

/// A scene's materials with their jobs and stored fits.
struct Loaded {
    scene: SceneRow,
    manifest: Manifest,
    materials: Vec<(SceneMaterialRow, Option<JobRow>, Vec<FitRow>)>,
}

async fn load(st: &AppState, id: i64) -> Result<Loaded, ApiError> {
    let scene = st
        .store
        .get_scene(id)
        .await?
        .ok_or_else(|| ApiError::not_found(format!("no scene {id}")))?;
    let manifest = manifest_of(&scene)?;
    let rows = st.store.scene_materials(id).await?;
    let mut materials = Vec::with_capacity(rows.len());
    for row in rows {
        let job = match row.job_id {
            Some(j) => st.store.get_job(j).await?,
            None => None,
        };
        let fits = st
            .store
            .fits_for_key(&row.material_sha256, &row.fit_key)
            .await?;
        materials.push((row, job, fits));
    }
    Ok(Loaded {
        scene,
        manifest,
        materials,
    })
}

fn view(l: &Loaded, reused: Option<Vec<Vec<i64>>>) -> Scene {
    let mut reused = reused.map(Vec::into_iter);
    let states = l
        .materials
        .iter()
        .map(|(row, job, fits)| MaterialState {
            row,
            job: job.as_ref(),
            fits,
            reused: reused.as_mut().and_then(Iterator::next),
        })
        .collect();
    scene_view(&l.scene, &l.manifest, states)
}

fn scene_id(id: &str) -> Result<i64, ApiError> {
    id.parse::<i64>().ok().filter(|n| *n > 0).ok_or_else(|| {
        ApiError::not_found(format!("no scene '{id}': scene ids are positive integers"))
    })
}

/// Submit a scene: one fit request per material, of the models the renderer expresses (or
/// those listed in `models`), under the scene's options; identical requests and stored fits
/// are reused, so a scene whose fits are all stored queues nothing.
#[utoipa::path(
    post,
    path = "/v1/scenes",
    tag = "scenes",
    request_body = Manifest,
    responses(
        (status = 202, description = "The scene, with per material the fits it reuses and the job it queued (or follows)", body = Scene,
            headers(("location" = String, description = "The scene's URL"))),
        (status = 400, description = "The body is not JSON", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "A material is not stored; the detail names its index", body = Problem, content_type = "application/problem+json"),
        (status = 408, description = "The body arrived too slowly", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "The body is larger than 2 MiB", body = Problem, content_type = "application/problem+json"),
        (status = 415, description = "The body is not declared application/json", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "An invalid manifest (unknown renderer, field or output, bad or repeated alias, no or too many materials, domain out of range, invalid options, an option past the server's bound); the detail names the field", body = Problem, content_type = "application/problem+json"),
        (status = 429, description = "The token's quota of jobs queued plus running is used up (with Retry-After); jobs queued before it stay queued and a retry reuses them", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn create_scene(
    State(st): State<AppState>,
    caller: Caller,
    Json(manifest): Json<Manifest>,
) -> Result<Response, ApiError> {
    let quota = caller.quotas.map(|q| q.active_jobs);
    let submitted = submit_scene(&st.runner, &st.store, manifest, caller.name, quota).await?;
    let id = submitted.scene.id;
    let reused = submitted
        .materials
        .iter()
        .map(|m| m.reused_fits.clone())
        .collect();
    if submitted
        .plan
        .outputs
        .iter()
        .any(|o| matches!(o, Output::Renders | Output::Report))
    {
        let report = submitted.plan.outputs.contains(&Output::Report);
        tokio::spawn(make_pictures(st.clone(), id, report));
    }
    let loaded = load(&st, id).await?;
    let scene = view(&loaded, Some(reused));
    let loc = scene.links.self_.clone();
    Ok((StatusCode::ACCEPTED, [(header::LOCATION, loc)], Json(scene)).into_response())
}

/// Make the pictures of scene `id`'s materials as their fits are stored: the measured render
/// and the chosen fit's render, and with `report` every needed fit's curves, render and
/// difference image. Ends when every material is done or failed, or at shutdown.
async fn make_pictures(st: AppState, id: i64, report: bool) {
    let mut done = std::collections::HashSet::new();
    loop {
        let loaded = match load(&st, id).await {
            Ok(l) => l,
            Err(e) => {
                tracing::warn!(scene = id, detail = %e.detail, "scene pictures stopped");
                return;
            }
        };
        let mut pending = false;
        for (row, job, fits) in &loaded.materials {
            if done.contains(&row.position) {
                continue;
            }
            let models = row_models(row);
            match material_status(&models, job.as_ref(), fits) {
                JobStatus::Succeeded => {
                    done.insert(row.position);
                    if let Err(e) =
                        material_pictures(&st, &loaded.manifest, row, &models, fits, report).await
                    {
                        tracing::warn!(scene = id, alias = %row.alias, detail = %e.detail,
                            "a scene picture could not be made");
                    }
                }
                JobStatus::Queued | JobStatus::Running => pending = true,
                JobStatus::Failed | JobStatus::Cancelled => {
                    done.insert(row.position);
                }
            }
        }
        if !pending {
            return;
        }
        tokio::select! {
            _ = st.shutdown.cancelled() => return,
            _ = tokio::time::sleep(st.sse_poll.max(Duration::from_millis(50))) => {}
        }
    }
}

async fn material_pictures(
    st: &AppState,
    manifest: &Manifest,
    row: &SceneMaterialRow,
    models: &[crate::brdf::ModelKind],
    fits: &[FitRow],
    report: bool,
) -> Result<(), ApiError> {
    super::renders::make_measured(st, &row.material_sha256).await?;
    if let Some(chosen) = chosen_fit(manifest.renderer, models, fits) {
        super::renders::make_fit_render(st, StoredFit::of(chosen.clone())?).await?;
    }
    if report {
        for f in fits
            .iter()
            .filter(|f| models.iter().any(|m| m.name() == f.model))
        {
            let fit = StoredFit::of(f.clone())?;
            super::renders::make_fit_render(st, fit.clone()).await?;
            super::renders::make_difference(st, f.id).await?;
            super::pictures::make_curves_svg(st, f.id).await?;
        }
    }
    Ok(())
}

/// Query of `GET /v1/scenes`.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct ScenesQuery {
    /// Page size, 1–1000 (default 100).
    #[param(minimum = 1, maximum = 1000)]
    pub limit: Option<i64>,
    /// Where the page starts: the `next_cursor` of the previous page (omit for the newest).
    #[param(pattern = "^[0-9]{1,19}$")]
    pub cursor: Option<String>,
}

/// Scenes, newest first. Pages follow `next_cursor`.
#[utoipa::path(
    get,
    path = "/v1/scenes",
    tag = "scenes",
    params(ScenesQuery),
    responses(
        (status = 200, description = "OK", body = ScenePage),
        (status = 400, description = "A query parameter the route does not take", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "limit or cursor out of range, named", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn list_scenes(
    State(st): State<AppState>,
    Query(q): Query<ScenesQuery>,
) -> Result<Json<ScenePage>, ApiError> {
    let (limit, _) = super::materials::page(q.limit, None)?;
    let before = super::materials::cursor(q.cursor.as_deref())?;
    let (rows, next) = st.store.list_scenes(limit, before).await?;
    Ok(Json(ScenePage {
        items: rows
            .into_iter()
            .map(|r| SceneSummary {
                links: scene_links(r.id),
                id: r.id,
                name: r.name,
                renderer: r.renderer,
                created_at: r.created_at,
            })
            .collect(),
        limit,
        next_cursor: next.map(|id| id.to_string()),
    }))
}

/// A scene: per material its status, job, fits with their ε, and links.
#[utoipa::path(
    get,
    path = "/v1/scenes/{id}",
    tag = "scenes",
    params(("id" = i64, Path, description = "Scene id")),
    responses(
        (status = 200, description = "OK", body = Scene),
        (status = 404, description = "No such scene", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn get_scene(
    State(st): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<Scene>, ApiError> {
    let loaded = load(&st, scene_id(&id)?).await?;
    Ok(Json(view(&loaded, None)))
}

/// Query of the scene export.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct SceneExportQuery {
    /// The format: `mitsuba3`, `pbrt-v4`, `blender` or `gltf`. Default: the scene's renderer;
    /// required when the renderer is `any`.
    #[param(inline)]
    pub format: Option<Format>,
}

/// The whole scene as one renderer file: one material per alias (a Mitsuba 3 `<bsdf id>`, a
/// pbrt-v4 `MakeNamedMaterial`, a Blender node material, a glTF material), each the best-ε
/// stored fit of a model the format expresses, with a note where the choice needs one.
#[utoipa::path(
    get,
    path = "/v1/scenes/{id}/export",
    tag = "scenes",
    params(("id" = i64, Path, description = "Scene id"), SceneExportQuery),
    responses(
        (status = 200, description = "The file, as an attachment; X-Facetfit-Note carries the notes of the choices (`alias: note; …`), which the file has as comments", content(
            (String = "application/xml"),
            (String = "text/plain"),
            (String = "text/x-python"),
            (String = "model/gltf+json"),
        ), headers(
            ("x-facetfit-note" = String, description = "Which fit each material exports and why, where a note is due"),
            ("content-disposition" = String, description = "attachment; filename=SCENE.EXT"),
        )),
        (status = 400, description = "A query parameter the route does not take", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such scene", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "Some material's fits are unfinished (or failed); the detail names them", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "No format given for a scene of renderer `any`, an unknown format, or a material without a fit the format takes", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn scene_export(
    State(st): State<AppState>,
    Path(id): Path<String>,
    Query(q): Query<SceneExportQuery>,
) -> Result<Response, ApiError> {
    let loaded = load(&st, scene_id(&id)?).await?;
    let format = q
        .format
        .or(loaded.manifest.renderer.format())
        .ok_or_else(|| {
            ApiError::unprocessable(
                "the scene's renderer is `any`: give the format, format=mitsuba3, pbrt-v4, \
             blender or gltf",
            )
        })?;
    let mut unfinished = Vec::new();
    for (row, job, fits) in &loaded.materials {
        let status = material_status(&row_models(row), job.as_ref(), fits);
        if status != JobStatus::Succeeded {
            unfinished.push(format!("{} ({status})", row.alias));
        }
    }
    if !unfinished.is_empty() {
        let n = unfinished.len();
        unfinished.truncate(10);
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            format!(
                "{n} of the scene's {} materials are not fitted yet: {}{}; poll GET \
                 /v1/scenes/{} until its status is ready (a failed or cancelled material is \
                 queued again by posting the scene again)",
                loaded.materials.len(),
                unfinished.join(", "),
                if n > 10 { ", …" } else { "" },
                loaded.scene.id
            ),
        ));
    }
    let mut materials = Vec::with_capacity(loaded.materials.len());
    let mut notes = Vec::new();
    for (row, _, fits) in &loaded.materials {
        let stored: Vec<StoredFit> = fits
            .iter()
            .cloned()
            .map(StoredFit::of)
            .collect::<Result<_, _>>()?;
        let candidates: Vec<Candidate> = stored
            .iter()
            .map(|f| Candidate {
                label: format!("fit {}", f.row.id),
                params: f.params.clone(),
                eps: Some(f.row.eps),
            })
            .collect();
        let choice = export::choose(&candidates, format, None).map_err(|e| {
            ApiError::unprocessable(format!(
                "material '{}': {e}; post a scene with renderer {} to fit them",
                row.alias,
                format.name()
            ))
        })?;
        let chosen = &stored[choice.index];
        if !choice.note.is_empty() {
            notes.push(format!("{}: {}", row.alias, choice.note));
        }
        materials.push(Material {
            name: row.alias.clone(),
            params: chosen.params.clone(),
            smith: chosen.smith,
            note: choice.note,
        });
    }
    let text =
        export::write(format, &materials).map_err(|e| ApiError::unprocessable(e.to_string()))?;
    let mut resp = (StatusCode::OK, text).into_response();
    let h = resp.headers_mut();
    h.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static(format.content_type()),
    );
    let stem: String = loaded
        .scene
        .name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    if let Ok(v) = HeaderValue::from_str(&format!(
        "attachment; filename=\"{stem}.{}\"",
        format.extension()
    )) {
        h.insert(header::CONTENT_DISPOSITION, v);
    }
    if !notes.is_empty()
        && let Ok(v) = HeaderValue::from_str(&ascii(&notes.join("; ")))
    {
        h.insert(NOTE_HEADER, v);
    }
    Ok(resp)
}
