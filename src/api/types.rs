//! The JSON shapes of the API (what the OpenAPI document describes) and their conversion from
//! stored rows. Model, preset and job status are the domain's own enums
//! ([`ModelKind`], [`Preset`], [`JobStatus`]), whose serde names are the wire names.
//!
//! Owns: response and request bodies. Must not touch: SQL, fitting internals.

use super::error::ApiError;
use crate::brdf::{ModelKind, ModelParams};
use crate::fit::{Preset, Progress};
use crate::store::{FitRow, JobRow, JobStatus, MaterialRow, OptionSet};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// A stored material.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Material {
    /// The sha256 of the bytes (lowercase hex): the material's id.
    pub id: String,
    /// The name given at upload (`?name=`).
    pub name: Option<String>,
    /// Size in bytes.
    pub bytes: i64,
    /// Upload time, Unix milliseconds.
    pub created_at_ms: i64,
    /// The token that uploaded these bytes first (`null`: uploaded without a token); only it
    /// or an admin may delete the material.
    pub owner: Option<String>,
    /// Related resources.
    pub links: MaterialLinks,
}

/// Links of a material.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct MaterialLinks {
    /// This material.
    #[serde(rename = "self")]
    pub self_: String,
    /// Its stored fits.
    pub fits: String,
    /// Its page: parameters, curves, renders and differences.
    pub report: String,
    /// The sphere rendered with its measured table.
    pub render: String,
}

impl From<MaterialRow> for Material {
    fn from(r: MaterialRow) -> Self {
        Material {
            links: MaterialLinks {
                self_: format!("/v1/materials/{}", r.sha256),
                fits: format!("/v1/fits?material={}", r.sha256),
                report: format!("/v1/materials/{}/report.html", r.sha256),
                render: format!("/v1/materials/{}/render.png", r.sha256),
            },
            id: r.sha256,
            name: r.name,
            bytes: r.bytes,
            created_at_ms: r.created_at,
            owner: r.owner,
        }
    }
}

/// A page of materials.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct MaterialPage {
    /// The materials, newest first.
    pub items: Vec<Material>,
    /// Materials in total.
    pub total: i64,
    /// Page size used.
    pub limit: i64,
    /// Offset used.
    pub offset: i64,
}

/// `POST /v1/jobs`: what to fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct JobRequest {
    /// The material's id (sha256), as returned by `POST /v1/materials`.
    #[schema(pattern = "^[0-9a-f]{64}$")]
    pub material: String,
    /// Models to fit (default: all four). Order and duplicates do not matter.
    #[serde(default)]
    pub models: Option<Vec<ModelKind>>,
    /// Preset (default `fast`).
    #[serde(default)]
    pub preset: Option<Preset>,
    /// Seed of every random stream (default 0): the same seed gives the same fit.
    #[serde(default, deserialize_with = "crate::jobs::de_seed")]
    #[schema(minimum = 0, maximum = 18446744073709551615_u64)]
    pub seed: Option<u64>,
    /// Further fitting options (sample counts, budgets, …) by name; unknown names are
    /// rejected with the list of known ones. Among them `fresnel`: `dielectric` (the default,
    /// the seed's real index ni) or `conductor` (a complex index η + iκ per channel, reported
    /// as `eta` and `kappa`; the fast and thorough presets), with the search bounds `bounds.eta`
    /// (default [0.05, 4]) and `bounds.kappa` (default [0, 10]).
    #[serde(default)]
    #[schema(value_type = Option<Object>)]
    pub options: Option<serde_json::Map<String, serde_json::Value>>,
}

impl From<JobRequest> for crate::jobs::Request {
    fn from(r: JobRequest) -> Self {
        crate::jobs::Request {
            material: r.material,
            models: r.models,
            preset: r.preset,
            seed: r.seed,
            options: r.options,
            ..crate::jobs::Request::default()
        }
    }
}

/// Progress of a running fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct JobProgress {
    /// Model being fitted.
    pub model: ModelKind,
    /// Channel: 0 red, 1 green, 2 blue.
    pub channel: u8,
    /// Generation (or iteration) within the channel.
    pub generation: u32,
    /// Model evaluations so far in this model's fit.
    pub evaluations: u64,
    /// Best ε of this channel so far.
    pub best_eps: f64,
}

impl From<Progress> for JobProgress {
    fn from(p: Progress) -> Self {
        JobProgress {
            model: p.model,
            channel: p.channel,
            generation: p.generation,
            evaluations: p.evaluations,
            best_eps: p.best_eps,
        }
    }
}

/// A fit job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Job {
    /// Job id.
    pub id: i64,
    /// Status.
    pub status: JobStatus,
    /// The token that queued it (`null`: queued without a token); only it or an admin may
    /// cancel the job.
    pub owner: Option<String>,
    /// The material's id.
    pub material: String,
    /// The models requested.
    pub models: Vec<ModelKind>,
    /// The models this job fits itself (the others were stored already).
    pub pending_models: Vec<ModelKind>,
    /// The normalised options the fit runs with (defaults filled in).
    #[schema(value_type = Object)]
    pub options: serde_json::Value,
    /// Attempts so far: claims by a worker, less those interrupted by the server stopping.
    pub attempts: i64,
    /// Attempts allowed (an error of the fit uses one; an interruption does not).
    pub max_attempts: i64,
    /// Attempts interrupted by the server stopping (a crash, a shutdown, an expired lease);
    /// the models finished before are kept. A job that sees too many crashes fails.
    pub interruptions: i64,
    /// A cancel was requested and the worker will stop within one generation.
    pub cancel_requested: bool,
    /// Progress of the running fit (persisted every second or so); null once the job has
    /// ended, when `summary` says how it ended.
    pub progress: Option<JobProgress>,
    /// What a finished job did; null while it is queued or running.
    pub summary: Option<JobSummary>,
    /// The last attempt's error.
    pub error: Option<String>,
    /// Creation time, Unix ms.
    pub created_at_ms: i64,
    /// First start, Unix ms.
    pub started_at_ms: Option<i64>,
    /// End, Unix ms.
    pub finished_at_ms: Option<i64>,
    /// Ids of the request's stored fits: those reused from earlier jobs and those this job
    /// stored so far.
    pub fits: Vec<i64>,
    /// Related resources.
    pub links: JobLinks,
}

/// The final account of a finished job (succeeded, failed or cancelled).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct JobSummary {
    /// Models of the request whose fits are stored under its options (by this job or reused
    /// from an earlier one).
    pub fitted: Vec<ModelKind>,
    /// Models of the request without a stored fit (a failed or cancelled job's remainder).
    pub unfitted: Vec<ModelKind>,
    /// Model evaluations spent by the fits this job stored.
    pub evaluations: i64,
    /// Lowest ε among the request's stored fits (null when none is stored).
    pub best_eps: Option<f64>,
    /// From the first claim to the end, s (null when the job never ran: cancelled while
    /// queued, or born succeeded with every model stored).
    pub seconds: Option<f64>,
}

/// Links of a job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct JobLinks {
    /// This job.
    #[serde(rename = "self")]
    pub self_: String,
    /// Its server-sent event stream.
    pub events: String,
    /// Its material.
    pub material: String,
    /// The fits table of its material.
    pub fits: String,
}

fn models_of(json: &str) -> Vec<ModelKind> {
    serde_json::from_str(json).unwrap_or_default()
}

impl Job {
    /// Build the view of `row` with the stored fits of its request (its models under its
    /// options key).
    pub fn from_row(row: JobRow, fits: &[FitRow]) -> Result<Self, ApiError> {
        let options: serde_json::Value =
            serde_json::from_str(&row.options).map_err(ApiError::internal)?;
        let models = options
            .get("models")
            .map(|m| models_of(&m.to_string()))
            .unwrap_or_default();
        let terminal = row.status.is_terminal();
        // a finished job's last heartbeat is history, not progress
        let progress = row
            .progress
            .as_deref()
            .filter(|_| !terminal)
            .and_then(|p| serde_json::from_str::<Progress>(p).ok())
            .map(JobProgress::from);
        let summary = terminal.then(|| JobSummary::of(&row, &models, fits));
        Ok(Job {
            links: JobLinks {
                self_: format!("/v1/jobs/{}", row.id),
                events: format!("/v1/jobs/{}/events", row.id),
                material: format!("/v1/materials/{}", row.material_sha256),
                fits: format!("/v1/fits?material={}", row.material_sha256),
            },
            id: row.id,
            status: row.status,
            owner: row.owner.clone(),
            pending_models: models_of(&row.pending_models),
            material: row.material_sha256,
            models,
            options,
            attempts: row.attempts,
            max_attempts: row.max_attempts,
            interruptions: row.interruptions,
            cancel_requested: row.cancel_requested,
            progress,
            summary,
            error: row.error,
            created_at_ms: row.created_at,
            started_at_ms: row.started_at,
            finished_at_ms: row.finished_at,
            fits: fits.iter().map(|f| f.id).collect(),
        })
    }

    /// Whether the job will not change any more.
    pub fn is_terminal(&self) -> bool {
        self.status.is_terminal()
    }
}

impl JobSummary {
    fn of(row: &JobRow, models: &[ModelKind], fits: &[FitRow]) -> Self {
        let stored = |m: &ModelKind| fits.iter().any(|f| f.model == m.name());
        let (fitted, unfitted) = models.iter().partition(|m| stored(m));
        let seconds = match (row.started_at, row.finished_at) {
            (Some(start), Some(end)) => Some((end - start).max(0) as f64 / 1000.0),
            _ => None,
        };
        JobSummary {
            fitted,
            unfitted,
            evaluations: fits
                .iter()
                .filter(|f| f.job_id == Some(row.id))
                .map(|f| f.evaluations)
                .sum(),
            best_eps: fits.iter().map(|f| f.eps).min_by(f64::total_cmp),
            seconds,
        }
    }
}

/// A page of jobs, newest first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct JobPage {
    /// The jobs.
    pub items: Vec<Job>,
    /// Page size used.
    pub limit: i64,
    /// Pass as `cursor` for the next page; null on the last page.
    pub next_cursor: Option<String>,
}

/// One stored fit: the seed's table row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Fit {
    /// Fit id.
    pub id: i64,
    /// The material's id.
    pub material: String,
    /// Model.
    pub model: ModelKind,
    /// Preset.
    pub preset: Preset,
    /// Diffuse albedo ρ (R, G, B).
    pub rho: [f64; 3],
    /// Which specular factor `specular` holds: `ks` (ρs, Cook–Torrance) or `A` (Löw).
    pub specular_kind: String,
    /// Specular factor (R, G, B): ρs for Cook–Torrance models, A for Löw.
    pub specular: [f64; 3],
    /// Refractive index of the dielectric Fresnel term (null for a conductor).
    pub ni: Option<f64>,
    /// Conductor Fresnel: η of the complex index per channel (null for a dielectric).
    pub eta: Option<[f64; 3]>,
    /// Conductor Fresnel: κ of the complex index per channel (null for a dielectric).
    pub kappa: Option<[f64; 3]>,
    /// Roughness σ (Cook–Torrance).
    pub sigma: Option<f64>,
    /// STD shape γ (2 for GGX, null for Beckmann: γ = ∞).
    pub gamma: Option<f64>,
    /// Löw's B.
    #[serde(rename = "B")]
    pub b: Option<f64>,
    /// Löw's C.
    #[serde(rename = "C")]
    pub c: Option<f64>,
    /// Normalised distance ε (seed eq. 4).
    pub eps: f64,
    /// RMSE (seed eq. 5).
    pub rmse: f64,
    /// Direction pairs used (N).
    pub n_pairs: i64,
    /// Wall time of the fit, s.
    pub wall_s: f64,
    /// Model evaluations spent.
    pub evaluations: i64,
    /// Warnings of the fit.
    pub warnings: Vec<String>,
    /// The seed of every random stream of the fit.
    #[schema(minimum = 0, maximum = 18446744073709551615_u64)]
    pub seed: u64,
    /// A short name of the options the fit ran with: fits with equal keys ran with equal
    /// options (`GET /v1/options/{key}` shows them, `?options_key=` filters by them).
    pub options_key: String,
    /// The options the fit ran with (without the model list).
    #[schema(value_type = Object)]
    pub options: serde_json::Value,
    /// The job that produced it.
    pub job_id: Option<i64>,
    /// The owner of that job (`null`: queued without a token).
    pub owner: Option<String>,
    /// Time stored, Unix ms.
    pub created_at_ms: i64,
    /// Related resources.
    pub links: FitLinks,
}

/// Links of a fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FitLinks {
    /// This fit.
    #[serde(rename = "self")]
    pub self_: String,
    /// Its options, in full.
    pub options: String,
    /// Its material.
    pub material: String,
    /// The job that stored it (null for a fit without one).
    pub job: Option<String>,
    /// Its in-plane curves against the measured table (also `plot.png`, `curves.json`).
    pub plot: String,
    /// The sphere rendered with it (also `render.exr`).
    pub render: String,
    /// Its render's relative difference from the measured render.
    pub difference: String,
}

impl Fit {
    /// Build the view of a stored fit.
    pub fn from_row(r: FitRow) -> Result<Self, ApiError> {
        let params: ModelParams = serde_json::from_str(&r.params).map_err(ApiError::internal)?;
        let (specular_kind, specular) = match (params.ks, params.a) {
            (Some(ks), _) => ("ks", ks),
            (None, Some(a)) => ("A", a),
            (None, None) => ("ks", [0.0; 3]),
        };
        let preset: Preset = r.preset.parse().map_err(ApiError::internal)?;
        // every query of the fits table joins the option sets; a row that missed it (a set
        // not yet registered) gets the same names computed here
        let set = match (r.options_key, r.seed) {
            (Some(options_key), Some(seed)) => OptionSet {
                fit_key: String::new(),
                options_key,
                seed,
            },
            _ => OptionSet::of(&r.fit_key),
        };
        let seed = set.seed.parse::<u64>().map_err(ApiError::internal)?;
        Ok(Fit {
            links: FitLinks {
                self_: format!("/v1/fits/{}", r.id),
                options: format!("/v1/options/{}", set.options_key),
                material: format!("/v1/materials/{}", r.material_sha256),
                job: r.job_id.map(|j| format!("/v1/jobs/{j}")),
                plot: format!("/v1/fits/{}/plot.svg", r.id),
                render: format!("/v1/fits/{}/render.png", r.id),
                difference: format!("/v1/fits/{}/difference.png", r.id),
            },
            seed,
            options_key: set.options_key,
            id: r.id,
            material: r.material_sha256,
            model: params.model,
            preset,
            rho: params.rho,
            specular_kind: specular_kind.into(),
            specular,
            ni: params.ni,
            eta: params.eta,
            kappa: params.kappa,
            sigma: params.sigma,
            gamma: params.gamma,
            b: params.b,
            c: params.c,
            eps: r.eps,
            rmse: r.rmse,
            n_pairs: r.n_pairs,
            wall_s: r.wall_s,
            evaluations: r.evaluations,
            warnings: serde_json::from_str(&r.warnings).unwrap_or_default(),
            options: serde_json::from_str(&r.fit_key).unwrap_or(serde_json::Value::Null),
            job_id: r.job_id,
            owner: r.owner,
            created_at_ms: r.created_at,
        })
    }
}

/// A page of fits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FitPage {
    /// The fits, in id order.
    pub items: Vec<Fit>,
    /// Fits matching the filters in total.
    pub total: i64,
    /// Page size used.
    pub limit: i64,
    /// Offset used.
    pub offset: i64,
}

/// The CSV header of the fits table.
pub const FITS_CSV_HEADER: &str = "id,material,model,preset,rho_r,rho_g,rho_b,specular_kind,\
specular_r,specular_g,specular_b,ni,sigma,gamma,B,C,eps,rmse,n,wall_s,evaluations,seed,\
options_key,job_id,eta_r,eta_g,eta_b,kappa_r,kappa_g,kappa_b";

fn opt(v: Option<f64>) -> String {
    v.map(|x| x.to_string()).unwrap_or_default()
}

impl Fit {
    /// This fit as one CSV line (no newline). Empty cells are parameters the model does not
    /// have (and γ of Beckmann, which is ∞).
    pub fn csv_line(&self) -> String {
        [
            self.id.to_string(),
            self.material.clone(),
            self.model.name().to_string(),
            self.preset.name().to_string(),
            self.rho[0].to_string(),
            self.rho[1].to_string(),
            self.rho[2].to_string(),
            self.specular_kind.clone(),
            self.specular[0].to_string(),
            self.specular[1].to_string(),
            self.specular[2].to_string(),
            opt(self.ni),
            opt(self.sigma),
            opt(self.gamma),
            opt(self.b),
            opt(self.c),
            self.eps.to_string(),
            self.rmse.to_string(),
            self.n_pairs.to_string(),
            self.wall_s.to_string(),
            self.evaluations.to_string(),
            self.seed.to_string(),
            self.options_key.clone(),
            self.job_id.map(|j| j.to_string()).unwrap_or_default(),
        ]
        .into_iter()
        .chain((0..3).map(|c| opt(self.eta.map(|v| v[c]))))
        .chain((0..3).map(|c| opt(self.kappa.map(|v| v[c]))))
        .collect::<Vec<_>>()
        .join(",")
    }
}

/// `GET /v1/options/{key}`: an option set by its key.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct OptionsView {
    /// The key.
    pub options_key: String,
    /// The seed.
    #[schema(minimum = 0, maximum = 18446744073709551615_u64)]
    pub seed: u64,
    /// The normalised options (every default filled in), without the model list.
    #[schema(value_type = Object)]
    pub options: serde_json::Value,
    /// Related resources.
    pub links: OptionsLinks,
}

/// Links of an option set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct OptionsLinks {
    /// This option set.
    #[serde(rename = "self")]
    pub self_: String,
    /// The fits that ran with it.
    pub fits: String,
}

impl OptionsView {
    /// The view of a stored option set.
    pub fn from_set(set: OptionSet) -> Result<Self, ApiError> {
        Ok(OptionsView {
            links: OptionsLinks {
                self_: format!("/v1/options/{}", set.options_key),
                fits: format!("/v1/fits?options_key={}", set.options_key),
            },
            seed: set.seed.parse::<u64>().map_err(ApiError::internal)?,
            options: serde_json::from_str(&set.fit_key).map_err(ApiError::internal)?,
            options_key: set.options_key,
        })
    }
}

/// `GET /healthz`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Health {
    /// `ok` when the database answers.
    pub status: String,
}
