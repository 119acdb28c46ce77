//! The JSON of a scene: per material its options key, status, job, fits with their ε, and
//! links (the export, the job, the fits, and the pictures when the scene asked for them).
//!
//! Owns: the scene response shapes and how a material's status follows from its job and its
//! stored fits. Must not touch: SQL (it is handed rows), job policy.

use crate::brdf::ModelKind;
use crate::jobs::scenes::{Domain, Manifest, Output, Renderer};
use crate::store::{FitRow, JobRow, JobStatus, OptionSet, SceneMaterialRow, SceneRow};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// Where a scene is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum SceneStatus {
    /// Some material's fits are queued or running.
    Fitting,
    /// Every material has the fits the scene needs: the export is ready.
    Ready,
    /// Some material's job failed or was cancelled (post the scene again to requeue it).
    Failed,
}

/// One fit of a scene's material.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SceneFit {
    /// Fit id.
    pub id: i64,
    /// Its model.
    pub model: ModelKind,
    /// Its ε over the sample set it was fitted on.
    pub eps: f64,
    /// The fit's URL.
    pub href: String,
}

/// Links of a scene's material.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SceneMaterialLinks {
    /// The material.
    pub material: String,
    /// Its fits under the scene's options.
    pub fits: String,
    /// The job fitting it (null when every model was stored already).
    pub job: Option<String>,
    /// The measured render (with outputs `renders` or `report`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub measured_render: Option<String>,
    /// The chosen fit's render (with outputs `renders` or `report`, once fitted).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub render: Option<String>,
    /// The material's page (with output `report`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub report: Option<String>,
}

/// One material of a scene and its progress.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SceneMaterialView {
    /// Its alias in the scene.
    #[serde(rename = "as")]
    pub alias: String,
    /// Its sha256.
    pub material: String,
    /// The options key its fits are stored under.
    pub options_key: String,
    /// The models the scene needs of it.
    pub models: Vec<ModelKind>,
    /// `succeeded` once every model needed is stored, else its job's status.
    pub status: JobStatus,
    /// The job fitting it; null when every model was stored already.
    pub job: Option<i64>,
    /// Whether this scene's request queued that job (false: an identical request's job, or
    /// none).
    pub queued: bool,
    /// Fits stored before the scene was submitted and reused by it (in the response to the
    /// POST only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reused_fits: Option<Vec<i64>>,
    /// The stored fits of the models it needs, with their ε.
    pub fits: Vec<SceneFit>,
    /// The chosen fit (the best-ε fit the renderer expresses; for `any`, the best-ε fit), once
    /// fitted.
    pub chosen_fit: Option<i64>,
    /// Links.
    pub links: SceneMaterialLinks,
}

/// Counts over a scene's materials.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SceneCounts {
    /// Materials.
    pub materials: usize,
    /// Materials whose fits are all stored.
    pub ready: usize,
    /// Jobs this scene's request queued.
    pub queued_jobs: usize,
}

/// Links of a scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SceneLinks {
    /// This scene.
    #[serde(rename = "self")]
    pub self_: String,
    /// The export file (in the renderer's format; for `any`, add `?format=`).
    pub export: String,
}

/// A scene with its materials' progress.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Scene {
    /// Scene id.
    pub id: i64,
    /// Its name.
    pub name: String,
    /// Its renderer.
    pub renderer: Renderer,
    /// Where it is.
    pub status: SceneStatus,
    /// The models fitted per material.
    pub models: Vec<ModelKind>,
    /// Its domain (null: the whole hemisphere).
    pub domain: Option<Domain>,
    /// What it makes.
    pub outputs: Vec<Output>,
    /// Creation time, Unix ms.
    pub created_at: i64,
    /// Counts.
    pub counts: SceneCounts,
    /// The materials, in manifest order.
    pub materials: Vec<SceneMaterialView>,
    /// Links.
    pub links: SceneLinks,
}

/// A scene in a listing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SceneSummary {
    /// Scene id.
    pub id: i64,
    /// Its name.
    pub name: String,
    /// Its renderer's name.
    pub renderer: String,
    /// Creation time, Unix ms.
    pub created_at: i64,
    /// Links.
    pub links: SceneLinks,
}

/// A page of scenes, newest first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ScenePage {
    /// The scenes.
    pub items: Vec<SceneSummary>,
    /// Page size used.
    pub limit: i64,
    /// Pass as `cursor` for the next page; null on the last page.
    pub next_cursor: Option<String>,
}

/// The links of scene `id`.
pub fn scene_links(id: i64) -> SceneLinks {
    SceneLinks {
        self_: format!("/v1/scenes/{id}"),
        export: format!("/v1/scenes/{id}/export"),
    }
}

/// What the view of one material is made from.
pub struct MaterialState<'a> {
    /// Its row.
    pub row: &'a SceneMaterialRow,
    /// Its job, if it has one.
    pub job: Option<&'a JobRow>,
    /// The stored fits under its key (every model).
    pub fits: &'a [FitRow],
    /// The fits reused at submission (POST only).
    pub reused: Option<Vec<i64>>,
}

/// The models a material row needs (names the store was handed by jobs).
pub fn row_models(row: &SceneMaterialRow) -> Vec<ModelKind> {
    let names: Vec<String> = serde_json::from_str(&row.models).unwrap_or_default();
    names
        .iter()
        .filter_map(|n| serde_json::from_value(serde_json::Value::from(n.as_str())).ok())
        .collect()
}

/// The status of a material: `succeeded` once every needed model is stored, else its job's.
pub fn material_status(models: &[ModelKind], job: Option<&JobRow>, fits: &[FitRow]) -> JobStatus {
    let all = models
        .iter()
        .all(|m| fits.iter().any(|f| f.model == m.name()));
    match job {
        _ if all => JobStatus::Succeeded,
        Some(j) if j.status == JobStatus::Succeeded => JobStatus::Failed,
        Some(j) => j.status,
        None => JobStatus::Failed,
    }
}

/// The fit a scene's pictures show: the best-ε stored fit of a needed model the renderer
/// expresses (for `any`, of any needed model).
pub fn chosen_fit<'a>(
    renderer: Renderer,
    models: &[ModelKind],
    fits: &'a [FitRow],
) -> Option<&'a FitRow> {
    fits.iter()
        .filter(|f| {
            models.iter().any(|m| {
                m.name() == f.model && renderer.format().is_none_or(|fmt| fmt.expresses(*m))
            })
        })
        .min_by(|a, b| a.eps.total_cmp(&b.eps))
}

/// The view of a scene.
pub fn scene_view(scene: &SceneRow, manifest: &Manifest, materials: Vec<MaterialState>) -> Scene {
    let outputs = manifest
        .outputs
        .clone()
        .filter(|o| !o.is_empty())
        .unwrap_or_else(|| vec![Output::Export]);
    let pictures = outputs.contains(&Output::Renders) || outputs.contains(&Output::Report);
    let report = outputs.contains(&Output::Report);
    let mut views = Vec::with_capacity(materials.len());
    let mut models_all = Vec::new();
    for m in materials {
        let models = row_models(m.row);
        let status = material_status(&models, m.job, m.fits);
        let needed: Vec<&FitRow> = m
            .fits
            .iter()
            .filter(|f| models.iter().any(|k| k.name() == f.model))
            .collect();
        let fits = needed
            .iter()
            .filter_map(|f| {
                Some(SceneFit {
                    id: f.id,
                    model: serde_json::from_value(serde_json::Value::from(f.model.as_str()))
                        .ok()?,
                    eps: f.eps,
                    href: format!("/v1/fits/{}", f.id),
                })
            })
            .collect();
        let chosen = chosen_fit(manifest.renderer, &models, m.fits).map(|f| f.id);
        let sha = m.row.material_sha256.clone();
        let options_key = OptionSet::of(&m.row.fit_key).options_key;
        views.push(SceneMaterialView {
            alias: m.row.alias.clone(),
            material: sha.clone(),
            options_key: options_key.clone(),
            models: models.clone(),
            status,
            job: m.row.job_id,
            queued: m.row.queued,
            reused_fits: m.reused,
            fits,
            chosen_fit: chosen,
            links: SceneMaterialLinks {
                material: format!("/v1/materials/{sha}"),
                fits: format!("/v1/fits?material={sha}&options_key={options_key}"),
                job: m.row.job_id.map(|j| format!("/v1/jobs/{j}")),
                measured_render: pictures.then(|| format!("/v1/materials/{sha}/render.png")),
                render: chosen
                    .filter(|_| pictures)
                    .map(|id| format!("/v1/fits/{id}/render.png")),
                report: report.then(|| format!("/v1/materials/{sha}/report.html")),
            },
        });
        models_all = models;
    }
    let ready = views
        .iter()
        .filter(|v| v.status == JobStatus::Succeeded)
        .count();
    let failed = views
        .iter()
        .any(|v| matches!(v.status, JobStatus::Failed | JobStatus::Cancelled));
    let status = if ready == views.len() {
        SceneStatus::Ready
    } else if failed {
        SceneStatus::Failed
    } else {
        SceneStatus::Fitting
    };
    let mut outputs = outputs;
    outputs.sort();
    outputs.dedup();
    Scene {
        id: scene.id,
        name: scene.name.clone(),
        renderer: manifest.renderer,
        status,
        models: models_all,
        domain: manifest.domain,
        outputs,
        created_at: scene.created_at,
        counts: SceneCounts {
            materials: views.len(),
            ready,
            queued_jobs: views.iter().filter(|v| v.queued).count(),
        },
        materials: views,
        links: scene_links(scene.id),
    }
}
