//! Shared helpers of the fitting tests: analytic materials written through the MERL writer once
//! per test binary.
#![allow(dead_code)]

use facetfit::brdf::{ModelKind, ModelParams, Vec3};
use facetfit::merl::{Merl, SynthOptions};
use std::sync::{Arc, Mutex, OnceLock};

/// Cook–Torrance parameters.
pub fn ct(
    model: ModelKind,
    rho: [f64; 3],
    ks: [f64; 3],
    ni: f64,
    sigma: f64,
    gamma: Option<f64>,
) -> ModelParams {
    ModelParams::cook_torrance(model, rho, ks, ni, sigma, gamma)
}

/// The glossy STD material several fitting tests use (σ = 0.1, γ = 3, coloured factors).
pub fn glossy() -> ModelParams {
    ct(
        ModelKind::Std,
        [0.1, 0.2, 0.05],
        [1.0, 0.8, 0.6],
        1.5,
        0.1,
        Some(3.0),
    )
}

/// A black GGX material (every factor 0).
pub fn black() -> ModelParams {
    ct(ModelKind::Ggx, [0.0; 3], [0.0; 3], 1.5, 0.2, Some(2.0))
}

/// A purely Lambertian material (ρ = 0.5, 0.4, 0.3, no specular lobe).
pub fn lambertian() -> ModelParams {
    ct(
        ModelKind::Ggx,
        [0.5, 0.4, 0.3],
        [0.0; 3],
        1.5,
        0.2,
        Some(2.0),
    )
}

/// Löw parameters.
pub fn low(rho: [f64; 3], a: [f64; 3], ni: f64, b: f64, c: f64) -> ModelParams {
    ModelParams::low(rho, a, ni, b, c)
}

/// A MERL table written from a parameter set (bin centres, −1 below the horizon).
pub fn synth_with(p: &ModelParams, opts: &SynthOptions) -> Merl {
    let model = p.to_model().expect("test parameters are valid");
    Merl::from_fn(
        |i, o| model.eval(Vec3::new(i.x, i.y, i.z), Vec3::new(o.x, o.y, o.z)),
        opts,
    )
    .expect("synthesis succeeds")
}

/// Cached tables, generated once per test binary (35 MB each).
pub fn synth(p: &ModelParams) -> Arc<Merl> {
    type Cache = Mutex<Vec<(String, Arc<Merl>)>>;
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let key = serde_json::to_string(p).expect("params serialise");
    let cache = CACHE.get_or_init(|| Mutex::new(Vec::new()));
    if let Some((_, m)) = cache
        .lock()
        .expect("no poisoned lock")
        .iter()
        .find(|(k, _)| *k == key)
    {
        return m.clone();
    }
    let m = Arc::new(synth_with(p, &SynthOptions::default()));
    cache
        .lock()
        .expect("no poisoned lock")
        .push((key, m.clone()));
    m
}

/// The NBRDF networks that ship with the crate (`data/nbrdf/`).
pub fn nbrdf_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/nbrdf")
}
