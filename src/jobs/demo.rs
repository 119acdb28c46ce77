//! `serve --demo`: one synthesised material (a GGX Cook–Torrance dielectric written by the MERL
//! writer), stored and queued for a fit of all four models through the same store calls as an
//! upload and the same [`Runner::submit`] as `POST /v1/jobs`, so a first run shows a result at
//! once.
//!
//! Owns: the demo material's parameters and its seeding. Must not touch: HTTP, SQL text.

use super::{JobsError, Request, Runner};
use crate::brdf::{BrdfError, ModelKind, ModelParams};
use crate::merl::{Merl, MerlError, SynthOptions};
use crate::store::{Store, StoreError};
use std::sync::Arc;

/// The demo material's name in the store.
pub const NAME: &str = "demo: GGX σ = 0.15, ni = 1.5";

/// Why the demo could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    /// The demo parameters do not make a model.
    #[error("the demo parameters are not a valid model: {0}")]
    Model(#[from] BrdfError),
    /// The MERL writer refused the table.
    #[error("the demo table could not be written: {0}")]
    Table(#[from] MerlError),
    /// The blocking task that builds the table failed.
    #[error("building the demo material failed: {0}")]
    Task(String),
    /// Storing the material failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// Queueing its fit failed.
    #[error(transparent)]
    Submit(#[from] JobsError),
}

/// The demo material: a blue-ish glossy dielectric.
fn params() -> ModelParams {
    ModelParams {
        model: ModelKind::Ggx,
        rho: [0.05, 0.1, 0.3],
        ks: Some([0.8, 0.8, 0.8]),
        a: None,
        ni: Some(1.5),
        eta: None,
        kappa: None,
        sigma: Some(0.15),
        gamma: None,
        b: None,
        c: None,
    }
}

/// The demo material as a MERL table (CPU-bound: about a second on one core).
pub fn material() -> Result<Merl, DemoError> {
    let model = params().to_model()?;
    Ok(Merl::from_fn(
        |i, o| model.eval(i, o),
        &SynthOptions::default(),
    )?)
}

/// Store the demo material and queue its fit; returns (material id, job id).
pub async fn seed(store: &Store, runner: &Runner) -> Result<(String, i64), DemoError> {
    let merl = tokio::task::spawn_blocking(material)
        .await
        .map_err(|e| DemoError::Task(e.to_string()))??;
    let sha = merl.sha256_hex();
    let bytes = merl.to_bytes();
    let len = bytes.len() as i64;
    store.put_object(&sha, Arc::new(bytes)).await?;
    store.insert_material(&sha, Some(NAME), len, None).await?;
    let job = runner
        .submit(Request {
            material: sha.clone(),
            ..Request::default()
        })
        .await?;
    Ok((sha, job.job().id))
}
