//! A job request's way into the queue: normalisation (defaults filled in, models sorted and
//! deduplicated, every preset-dependent choice resolved, unknown option names refused), the
//! identical-request hash, and [`submit`], which returns the job of an identical request or
//! inserts a new one for the models not stored yet (docs/architecture.md, Dedupe and reuse).
//!
//! Owns: which job a request gets and which of its models it fits. Must not touch: HTTP, SQL
//! text (it calls [`crate::store`]).

use super::bounds::{JobBounds, OutOfBounds};
use crate::brdf::ModelKind;
use crate::fit::{FitError, FitOptions, Preset};
use crate::store::{JobRow, JobStatus, NewJob, Store, StoreError};
use sha2::{Digest, Sha256};

/// A request to fit models of a stored material; `None` takes the default (all four models,
/// the `fast` preset, seed 0, no further options).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Request {
    /// The material's id (its sha256).
    pub material: String,
    /// The models to fit, in any order, duplicates allowed.
    pub models: Option<Vec<ModelKind>>,
    /// The preset.
    pub preset: Option<Preset>,
    /// The seed of every random stream.
    pub seed: Option<u64>,
    /// Further [`FitOptions`] fields by name.
    pub options: Option<serde_json::Map<String, serde_json::Value>>,
    /// Who asks (a token's name), recorded on the job; `None` without authentication.
    pub owner: Option<String>,
    /// The most jobs `owner` may have queued plus running; `None`: no quota.
    pub max_active_jobs: Option<i64>,
}

/// What [`submit`] made of a request.
#[derive(Debug, Clone, PartialEq)]
pub enum Submitted {
    /// A new job, queued for the models not stored yet.
    Queued(JobRow),
    /// The job of an identical request (same material, same normalised options) that is
    /// queued, running or succeeded.
    Identical(JobRow),
    /// A new job created succeeded: every model is stored under its options already.
    AlreadyFitted(JobRow),
}

impl Submitted {
    /// The job.
    pub fn job(&self) -> &JobRow {
        match self {
            Submitted::Queued(j) | Submitted::Identical(j) | Submitted::AlreadyFitted(j) => j,
        }
    }

    /// The job, by value.
    pub fn into_job(self) -> JobRow {
        match self {
            Submitted::Queued(j) | Submitted::Identical(j) | Submitted::AlreadyFitted(j) => j,
        }
    }
}

/// Why a request was refused.
#[derive(Debug, thiserror::Error)]
pub enum JobsError {
    /// `material` is not a sha256 in lowercase hex.
    #[error("`material` must be a material id (64 lowercase hex digits); got '{0}'")]
    NotAMaterialId(String),
    /// No material has this id.
    #[error("no material {0}; store it first")]
    NoSuchMaterial(String),
    /// The models or options are invalid.
    #[error(transparent)]
    Invalid(#[from] NormaliseError),
    /// An option is past the server's bound.
    #[error(transparent)]
    OutOfBounds(#[from] OutOfBounds),
    /// The owner has as many jobs queued or running as its quota allows.
    #[error(
        "the quota of active jobs is used up: '{owner}' has {active} job(s) queued or running \
         and may have {quota}; wait until one finishes or cancel one (DELETE /v1/jobs/{{id}})"
    )]
    ActiveJobsQuota {
        /// The owner.
        owner: String,
        /// Its jobs queued or running.
        active: i64,
        /// Its quota.
        quota: i64,
    },
    /// The store failed.
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// Why a request's models or options are invalid; each message names what to change.
#[derive(Debug, thiserror::Error)]
pub enum NormaliseError {
    /// The model list is empty.
    #[error("`models` is empty; name at least one of std, ggx, beckmann, low")]
    NoModels,
    /// A top-level field was given inside the further options.
    #[error("`options.{0}` is not allowed: give `{0}` at the top level of the request")]
    TopLevelOption(&'static str),
    /// The options do not deserialise as [`FitOptions`] (a wrong type or value).
    #[error("invalid options: {0}")]
    Options(serde_json::Error),
    /// The options deserialise but [`FitOptions::validate`] refuses them.
    #[error(transparent)]
    Rejected(#[from] FitError),
    /// An option name [`FitOptions`] does not know (serde would ignore it silently).
    #[error("unknown option `{name}`; known options: {known}")]
    UnknownOption {
        /// The name, with its path (`samples.typo`).
        name: String,
        /// The known top-level names, comma-separated.
        known: String,
    },
    /// [`FitOptions`] did not serialise to a JSON object (a bug, not the request's fault).
    #[error("the normalised options are not a JSON object")]
    NotAnObject,
    /// [`FitOptions`] did not serialise (a bug, not the request's fault).
    #[error("the normalised options could not be written as JSON: {0}")]
    Encode(serde_json::Error),
}

impl NormaliseError {
    /// Whether the request is at fault (as opposed to a bug of the server).
    pub fn is_request_error(&self) -> bool {
        !matches!(
            self,
            NormaliseError::NotAnObject | NormaliseError::Encode(_)
        )
    }
}

/// The request fields that [`Request::options`] must not repeat.
const TOP_LEVEL: [&str; 3] = ["models", "preset", "seed"];

/// Queue `request`, or find its identical predecessor: check the material exists, normalise,
/// return the queued, running or succeeded job of an identical request if there is one, else
/// insert a job for the models not stored yet under the normalised options (created
/// succeeded when there are none). A job may be attempted `max_attempts` times. Options past
/// `bounds` are refused; so is a new queued job past the owner's quota of active jobs (an
/// identical request's job is returned whatever the quota).
pub async fn submit(
    store: &Store,
    request: Request,
    max_attempts: i64,
    bounds: &JobBounds,
) -> Result<Submitted, JobsError> {
    let Request {
        material,
        models,
        preset,
        seed,
        options,
        owner,
        max_active_jobs,
    } = request;
    if !crate::store::is_sha256_hex(&material) {
        return Err(JobsError::NotAMaterialId(material));
    }
    if store.get_material(&material).await?.is_none() {
        return Err(JobsError::NoSuchMaterial(material));
    }
    let norm = normalise(&material, models, preset, seed, options)?;
    bounds.check(&norm.options)?;
    if let Some(existing) = store.job_by_request(&norm.request_hash).await? {
        return Ok(Submitted::Identical(existing));
    }
    let fitted = store.fitted_models(&material, &norm.fit_key).await?;
    let pending: Vec<String> = norm
        .models
        .iter()
        .map(|m| m.name().to_string())
        .filter(|m| !fitted.contains(m))
        .collect();
    let quota_owner = owner.clone();
    let inserted = store
        .insert_job(&NewJob {
            material_sha256: material,
            options: norm.options_json,
            fit_key: norm.fit_key,
            request_hash: norm.request_hash,
            preset: norm.options.preset.name().to_string(),
            pending_models: pending,
            max_attempts,
            owner,
            max_active_jobs,
        })
        .await;
    let (row, inserted) = match (inserted, quota_owner, max_active_jobs) {
        (Err(StoreError::ActiveJobsQuota), Some(owner), Some(quota)) => {
            let active = store.usage(&owner).await?.active_jobs;
            return Err(JobsError::ActiveJobsQuota {
                owner,
                active,
                quota,
            });
        }
        (r, _, _) => r?,
    };
    Ok(match (inserted, row.status) {
        (true, JobStatus::Queued) => Submitted::Queued(row),
        (true, _) => Submitted::AlreadyFitted(row),
        (false, _) => Submitted::Identical(row),
    })
}

/// A job request after normalisation: what is stored, hashed and run.
#[derive(Debug, Clone, PartialEq)]
pub struct Normalised {
    /// The options the fit runs with (all requested models).
    pub options: FitOptions,
    /// Canonical JSON of `options` (sorted keys, defaults filled in).
    pub options_json: String,
    /// Canonical JSON of `options` without the model list: fits are stored per (material,
    /// model, this key), so a request for more models reuses the ones already fitted.
    pub fit_key: String,
    /// sha256 of the material sha256 and `options_json`: the identical-request shortcut.
    pub request_hash: String,
    /// The models, sorted and without duplicates.
    pub models: Vec<ModelKind>,
}

/// Normalise a job request: fill defaults (all four models, the `fast` preset, seed 0), sort and
/// dedupe the models, merge `extra` (further [`FitOptions`] fields), round-trip through
/// `FitOptions` so equal requests have equal JSON, and reject option names `FitOptions` does not
/// know (they would be silently ignored otherwise).
pub fn normalise(
    material_sha256: &str,
    models: Option<Vec<ModelKind>>,
    preset: Option<Preset>,
    seed: Option<u64>,
    extra: Option<serde_json::Map<String, serde_json::Value>>,
) -> Result<Normalised, NormaliseError> {
    let mut models = models.unwrap_or_else(|| ModelKind::ALL.to_vec());
    if models.is_empty() {
        return Err(NormaliseError::NoModels);
    }
    models.sort();
    models.dedup();
    let mut obj = extra.unwrap_or_default();
    for key in TOP_LEVEL {
        if obj.contains_key(key) {
            return Err(NormaliseError::TopLevelOption(key));
        }
    }
    obj.insert(
        "models".into(),
        serde_json::to_value(&models).map_err(NormaliseError::Encode)?,
    );
    obj.insert(
        "preset".into(),
        serde_json::Value::from(preset.unwrap_or_default().name()),
    );
    obj.insert("seed".into(), serde_json::Value::from(seed.unwrap_or(0)));
    let given = serde_json::Value::Object(obj);
    let options: FitOptions =
        serde_json::from_value(given.clone()).map_err(NormaliseError::Options)?;
    options.validate()?;
    // Fill in every preset-dependent choice, so that spelling a default out and omitting it
    // are the same request.
    let options = options.resolved();
    let canonical = serde_json::to_value(&options).map_err(NormaliseError::Encode)?;
    if let Some(unknown) = unknown_key(&given, &canonical, "") {
        let known: Vec<&str> = canonical
            .as_object()
            .map(|o| {
                o.keys()
                    .map(String::as_str)
                    .filter(|k| !TOP_LEVEL.contains(k))
                    .collect()
            })
            .unwrap_or_default();
        return Err(NormaliseError::UnknownOption {
            name: unknown,
            known: known.join(", "),
        });
    }
    let serde_json::Value::Object(mut canonical) = canonical else {
        return Err(NormaliseError::NotAnObject);
    };
    let options_json = serde_json::to_string(&canonical).map_err(NormaliseError::Encode)?;
    canonical.remove("models");
    let fit_key = serde_json::to_string(&canonical).map_err(NormaliseError::Encode)?;
    let mut h = Sha256::new();
    h.update(material_sha256.as_bytes());
    h.update(b"\n");
    h.update(options_json.as_bytes());
    let request_hash = hex::encode(h.finalize());
    Ok(Normalised {
        options,
        options_json,
        fit_key,
        request_hash,
        models,
    })
}

/// The first key path of `given` that `canonical` (the same options after a round trip through
/// [`FitOptions`]) lacks: a name serde ignored, at any depth.
fn unknown_key(
    given: &serde_json::Value,
    canonical: &serde_json::Value,
    path: &str,
) -> Option<String> {
    let (serde_json::Value::Object(g), serde_json::Value::Object(c)) = (given, canonical) else {
        return None;
    };
    for (k, v) in g {
        let here = if path.is_empty() {
            k.clone()
        } else {
            format!("{path}.{k}")
        };
        match c.get(k) {
            None => return Some(here),
            Some(cv) => {
                if let Some(u) = unknown_key(v, cv, &here) {
                    return Some(u);
                }
            }
        }
    }
    None
}

/// Deserialise a request's seed: a JSON integer from 0 to 2⁶⁴ − 1; an integral float such as `7.0` (JSON Schema's
/// integers include them) is accepted up to 2⁵³, where floats stop being exact.
pub fn de_seed<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<u64>, D::Error> {
    let n: Option<serde_json::Number> = serde::Deserialize::deserialize(d)?;
    let Some(n) = n else { return Ok(None) };
    if let Some(u) = n.as_u64() {
        return Ok(Some(u));
    }
    match n.as_f64() {
        Some(f) if f.fract() == 0.0 && (0.0..=9_007_199_254_740_992.0).contains(&f) => {
            Ok(Some(f as u64))
        }
        _ => Err(serde::de::Error::custom(format!(
            "seed must be an integer from 0 to 18446744073709551615; got {n}"
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_requests_normalise_equal_and_differ_otherwise() {
        let sha = "a".repeat(64);
        let a = normalise(
            &sha,
            Some(vec![ModelKind::Low, ModelKind::Ggx, ModelKind::Ggx]),
            None,
            Some(7),
            None,
        )
        .unwrap();
        let b = normalise(
            &sha,
            Some(vec![ModelKind::Ggx, ModelKind::Low]),
            Some(Preset::Fast),
            Some(7),
            Some(serde_json::Map::new()),
        )
        .unwrap();
        assert_eq!(a, b);
        assert_eq!(a.models, vec![ModelKind::Ggx, ModelKind::Low]);
        let c = normalise(&sha, Some(vec![ModelKind::Ggx]), None, Some(7), None).unwrap();
        assert_ne!(a.request_hash, c.request_hash);
        assert_eq!(a.fit_key, c.fit_key, "the fit key ignores the model list");
        assert!(!a.fit_key.contains("models"));
        let d = normalise(
            &"b".repeat(64),
            Some(vec![ModelKind::Ggx]),
            None,
            Some(7),
            None,
        )
        .unwrap();
        assert_ne!(
            c.request_hash, d.request_hash,
            "the material is part of the hash"
        );
        let e = normalise(&sha, Some(vec![ModelKind::Ggx]), None, Some(8), None).unwrap();
        assert_ne!(c.fit_key, e.fit_key);
        // the hash is sha256(material \n options_json), computed independently here
        let mut h = Sha256::new();
        h.update(format!("{sha}\n{}", c.options_json).as_bytes());
        assert_eq!(c.request_hash, hex::encode(h.finalize()));
    }

    #[test]
    fn defaults_and_rejections() {
        let sha = "a".repeat(64);
        let n = normalise(&sha, None, None, None, None).unwrap();
        assert_eq!(n.models, ModelKind::ALL.to_vec());
        assert_eq!(n.options.preset, Preset::Fast);
        assert_eq!(n.options.seed, 0);
        assert!(normalise(&sha, Some(vec![]), None, None, None).is_err());
        let mut extra = serde_json::Map::new();
        extra.insert("no_such_option".into(), serde_json::Value::from(1));
        let err = normalise(&sha, None, None, None, Some(extra)).unwrap_err();
        let err = err.to_string();
        assert!(err.contains("unknown option `no_such_option`"), "{err}");
        let mut extra = serde_json::Map::new();
        extra.insert("seed".into(), serde_json::Value::from(1));
        assert!(normalise(&sha, None, None, None, Some(extra)).is_err());
        let extra = serde_json::json!({"samples": {"n_incidence": 4, "typo": 1}});
        let err = normalise(&sha, None, None, None, extra.as_object().cloned()).unwrap_err();
        let err = err.to_string();
        assert!(err.contains("unknown option `samples.typo`"), "{err}");
        let extra = serde_json::json!({"population": 0});
        let err = normalise(&sha, None, None, None, extra.as_object().cloned()).unwrap_err();
        let err = err.to_string();
        assert!(err.contains("population"), "{err}");
    }

    #[test]
    fn spelled_out_preset_defaults_equal_omitted_ones() {
        let sha = "a".repeat(64);
        let omitted = normalise(&sha, None, Some(Preset::Fast), Some(3), None).unwrap();
        let extra = serde_json::json!({"population": 24, "polish_evals": 300,
                                       "samples": {"n_incidence": 40}});
        let spelled = normalise(
            &sha,
            None,
            Some(Preset::Fast),
            Some(3),
            extra.as_object().cloned(),
        )
        .unwrap();
        assert_eq!(omitted.request_hash, spelled.request_hash);
        let other = serde_json::json!({"population": 25});
        let differs = normalise(
            &sha,
            None,
            Some(Preset::Fast),
            Some(3),
            other.as_object().cloned(),
        )
        .unwrap();
        assert_ne!(omitted.fit_key, differs.fit_key);
    }

    #[tokio::test]
    async fn submit_reuses_identical_jobs_and_stored_fits() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(dir.path()).await.unwrap();
        let sha = "ab".repeat(32);
        store.insert_material(&sha, None, 1, None).await.unwrap();
        let req = |models: &[ModelKind]| Request {
            material: sha.clone(),
            models: Some(models.to_vec()),
            ..Request::default()
        };
        use ModelKind::{Ggx, Std};

        let Submitted::Queued(first) = submit(&store, req(&[Ggx]), 3, &JobBounds::default())
            .await
            .unwrap()
        else {
            panic!("a new request is queued");
        };
        assert_eq!(first.pending_models, r#"["ggx"]"#);
        assert_eq!(first.preset, "fast");
        assert_eq!(first.max_attempts, 3);
        let same = submit(&store, req(&[Ggx, Ggx]), 3, &JobBounds::default())
            .await
            .unwrap();
        assert_eq!(same, Submitted::Identical(first.clone()));

        store.claim_job("w", 60_000, 20).await.unwrap().unwrap();
        assert!(
            store
                .complete_job(first.id, "w", &[crate::store::NewFit::for_test("ggx")])
                .await
                .unwrap()
                .is_some()
        );
        let Submitted::Queued(more) = submit(&store, req(&[Std, Ggx]), 3, &JobBounds::default())
            .await
            .unwrap()
        else {
            panic!("a request with a model not stored yet is queued");
        };
        assert_eq!(more.pending_models, r#"["std"]"#, "ggx is stored already");

        store.claim_job("w", 60_000, 20).await.unwrap().unwrap();
        assert!(
            store
                .complete_job(more.id, "w", &[crate::store::NewFit::for_test("std")])
                .await
                .unwrap()
                .is_some()
        );
        let Submitted::AlreadyFitted(done) = submit(&store, req(&[Std]), 3, &JobBounds::default())
            .await
            .unwrap()
        else {
            panic!("a request whose models are all stored needs no fit");
        };
        assert_eq!(done.status, JobStatus::Succeeded);
        assert_ne!(done.id, more.id);
    }

    #[tokio::test]
    async fn submit_refuses_unknown_and_malformed_materials() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(dir.path()).await.unwrap();
        let req = |material: &str| Request {
            material: material.into(),
            ..Request::default()
        };
        let err = submit(&store, req("abc"), 3, &JobBounds::default())
            .await
            .unwrap_err();
        assert!(
            matches!(&err, JobsError::NotAMaterialId(m) if m == "abc"),
            "{err}"
        );
        let missing = "cd".repeat(32);
        let err = submit(&store, req(&missing), 3, &JobBounds::default())
            .await
            .unwrap_err();
        assert!(
            matches!(&err, JobsError::NoSuchMaterial(m) if *m == missing),
            "{err}"
        );
    }
}
