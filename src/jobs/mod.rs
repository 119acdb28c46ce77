//! The job queue's policy (request normalisation, the identical-request hash, retries, leases)
//! and the worker pool that runs fits on a dedicated rayon pool, off the async runtime.
//!
//! Owns: what a job runs and how its state moves (through [`crate::store`]'s atomic
//! transitions). Must not touch: HTTP, SQL text, fitting internals (it calls
//! [`crate::fit::fit_material`] through the [`Fitter`] trait).

mod metrics;
pub mod priority;
mod runner;

pub use metrics::{BUCKETS_S, Histogram, Metrics};
pub use runner::Runner;

use crate::brdf::ModelKind;
use crate::fit::{FitError, FitOptions, ModelFit, Preset, Progress};
use sha2::{Digest, Sha256};
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// Tuning of the queue and the worker pool.
#[derive(Debug, Clone)]
pub struct JobsConfig {
    /// Jobs fitted at the same time (each on the shared rayon pool).
    pub concurrent_jobs: usize,
    /// Threads of the rayon pool fits run on (0: one per core).
    pub fit_threads: usize,
    /// Niceness added to the fit pool's threads (Linux; at most 19 in all, 0: unchanged), so
    /// the async runtime that answers HTTP preempts a fit at once while fits still use every
    /// core when the API is idle. Where the kernel refuses, the server warns and fits run at
    /// normal priority.
    pub fit_nice: i32,
    /// A claim holds the job this long without a heartbeat.
    pub lease: Duration,
    /// Heartbeat (and progress persistence) period.
    pub heartbeat: Duration,
    /// Claims allowed per job before it fails for good.
    pub max_attempts: i64,
    /// Back-off before a failed attempt is retried.
    pub retry_delay: Duration,
    /// How often an idle slot looks for work when nothing woke it.
    pub poll: Duration,
    /// How long a shutdown waits for a running fit to stop at a generation boundary before it
    /// puts the job back anyway.
    pub stop_grace: Duration,
    /// This node's lease-owner prefix; leases with it found at start-up belong to a process
    /// of this node that died, and are recovered at once.
    pub node_id: String,
}

impl Default for JobsConfig {
    fn default() -> Self {
        Self {
            concurrent_jobs: 1,
            fit_threads: 0,
            fit_nice: DEFAULT_FIT_NICE,
            lease: Duration::from_secs(30),
            heartbeat: Duration::from_secs(1),
            max_attempts: 3,
            retry_delay: Duration::from_secs(2),
            poll: Duration::from_millis(500),
            stop_grace: Duration::from_secs(5),
            node_id: "node".into(),
        }
    }
}

/// The default of [`JobsConfig::fit_nice`]: with the runtime at 0 and the fits at 10, the kernel
/// weighs a runtime worker about ten times a fit thread (CFS weights 1024 and 110).
pub const DEFAULT_FIT_NICE: i32 = 10;

/// Runs one fit. The production implementation is [`Engine`]; the trait exists so that the
/// queue's own behaviour (retries, cancel, shutdown) can be exercised with fits of a chosen
/// duration and outcome.
pub trait Fitter: Send + Sync + 'static {
    /// Fit `opts.models` to the MERL bytes `material`, reporting progress and stopping within a
    /// generation of `cancel` becoming true.
    fn fit(
        &self,
        material: &[u8],
        opts: &FitOptions,
        progress: &(dyn Fn(&Progress) + Sync),
        cancel: &AtomicBool,
    ) -> Result<Vec<ModelFit>, FitError>;
}

/// The real fitting engine: parse the bytes, then [`crate::fit::fit_material`].
#[derive(Debug, Clone, Copy, Default)]
pub struct Engine;

impl Fitter for Engine {
    fn fit(
        &self,
        material: &[u8],
        opts: &FitOptions,
        progress: &(dyn Fn(&Progress) + Sync),
        cancel: &AtomicBool,
    ) -> Result<Vec<ModelFit>, FitError> {
        let merl = crate::merl::Merl::from_bytes(material)
            .map_err(|e| FitError::NotFittable(e.to_string()))?;
        crate::fit::fit_material(&merl, opts, progress, cancel)
    }
}

/// Size of a MERL file in bytes (the upload limit is set above it).
pub const MERL_FILE_BYTES: usize = crate::merl::FILE_BYTES;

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
) -> Result<Normalised, String> {
    let mut models = models.unwrap_or_else(|| ModelKind::ALL.to_vec());
    if models.is_empty() {
        return Err("`models` is empty; name at least one of std, ggx, beckmann, low".into());
    }
    models.sort();
    models.dedup();
    let mut obj = extra.unwrap_or_default();
    for key in ["models", "preset", "seed"] {
        if obj.contains_key(key) {
            return Err(format!(
                "`options.{key}` is not allowed: give `{key}` at the top level of the request"
            ));
        }
    }
    let json_err = |e: serde_json::Error| e.to_string();
    obj.insert(
        "models".into(),
        serde_json::to_value(&models).map_err(json_err)?,
    );
    obj.insert(
        "preset".into(),
        serde_json::to_value(preset.unwrap_or_default()).map_err(json_err)?,
    );
    obj.insert("seed".into(), serde_json::Value::from(seed.unwrap_or(0)));
    let given = serde_json::Value::Object(obj);
    let options: FitOptions =
        serde_json::from_value(given.clone()).map_err(|e| format!("invalid options: {e}"))?;
    options.validate().map_err(|e| e.to_string())?;
    // Fill in every preset-dependent choice, so that spelling a default out and omitting it
    // are the same request.
    let options = options.resolved();
    let canonical = serde_json::to_value(&options).map_err(|e| e.to_string())?;
    if let Some(unknown) = unknown_key(&given, &canonical, "") {
        let known: Vec<&str> = canonical
            .as_object()
            .map(|o| {
                o.keys()
                    .map(String::as_str)
                    .filter(|k| !["models", "preset", "seed"].contains(k))
                    .collect()
            })
            .unwrap_or_default();
        return Err(format!(
            "unknown option `{unknown}`; known options: {}",
            known.join(", ")
        ));
    }
    let serde_json::Value::Object(mut canonical) = canonical else {
        return Err("FitOptions did not serialise to an object".into());
    };
    let options_json = serde_json::to_string(&canonical).map_err(|e| e.to_string())?;
    canonical.remove("models");
    let fit_key = serde_json::to_string(&canonical).map_err(|e| e.to_string())?;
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

/// Every number of a fit result is finite (no NaN or Inf leaves the crate through the store).
pub(crate) fn check_finite(fit: &ModelFit) -> Result<(), String> {
    let p = &fit.params;
    let mut values: Vec<f64> = vec![fit.eps, fit.rmse, fit.wall_s, p.ni];
    values.extend(p.rho);
    values.extend(p.ks.into_iter().flatten());
    values.extend(p.a.into_iter().flatten());
    values.extend([p.sigma, p.gamma, p.b, p.c].into_iter().flatten());
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(format!(
            "the {} fit produced a non-finite number; not stored",
            p.model
        ))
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
        assert!(err.contains("unknown option `no_such_option`"), "{err}");
        let mut extra = serde_json::Map::new();
        extra.insert("seed".into(), serde_json::Value::from(1));
        assert!(normalise(&sha, None, None, None, Some(extra)).is_err());
        let extra = serde_json::json!({"samples": {"n_incidence": 4, "typo": 1}});
        let err = normalise(&sha, None, None, None, extra.as_object().cloned()).unwrap_err();
        assert!(err.contains("unknown option `samples.typo`"), "{err}");
        let extra = serde_json::json!({"population": 0});
        let err = normalise(&sha, None, None, None, extra.as_object().cloned()).unwrap_err();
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
}
