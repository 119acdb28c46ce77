//! `serve --demo`: synthesise one material (a GGX Cook–Torrance paint written by the MERL
//! writer), store it and queue a fit of all four models through the same code paths as
//! `POST /v1/materials` and `POST /v1/jobs` ([`crate::jobs::Runner::submit`]), so a newcomer
//! sees a result at once.
//!
//! Owns: the demo material's parameters. Must not touch: SQL.

use super::AppState;
use super::error::ApiError;
use crate::brdf::{ModelKind, ModelParams};
use crate::merl::{Merl, SynthOptions, Vec3};
use std::sync::Arc;

/// The demo material: a blue-ish glossy dielectric.
fn demo_params() -> ModelParams {
    ModelParams {
        model: ModelKind::Ggx,
        rho: [0.05, 0.1, 0.3],
        ks: Some([0.8, 0.8, 0.8]),
        a: None,
        ni: 1.5,
        sigma: Some(0.15),
        gamma: None,
        b: None,
        c: None,
    }
}

/// Store the demo material and queue its fit; returns (material id, job id).
pub(crate) async fn seed(st: &AppState) -> Result<(String, i64), ApiError> {
    let bytes = tokio::task::spawn_blocking(|| -> Result<Vec<u8>, String> {
        let model = demo_params().to_model().map_err(|e| e.to_string())?;
        let to_brdf = |d: Vec3| crate::brdf::Vec3::new(d.x, d.y, d.z);
        let merl = Merl::from_fn(
            |i, o| model.eval(to_brdf(i), to_brdf(o)),
            &SynthOptions::default(),
        )
        .map_err(|e| e.to_string())?;
        Ok(merl.to_bytes())
    })
    .await
    .map_err(ApiError::internal)?
    .map_err(ApiError::internal)?;
    let sha = {
        use sha2::Digest;
        hex::encode(sha2::Sha256::digest(&bytes))
    };
    let len = bytes.len() as i64;
    st.store.put_object(&sha, Arc::new(bytes)).await?;
    st.store
        .insert_material(&sha, Some("demo: GGX σ = 0.15, ni = 1.5"), len)
        .await?;
    let job = st
        .runner
        .submit(crate::jobs::Request {
            material: sha.clone(),
            ..Default::default()
        })
        .await?;
    Ok((sha, job.job().id))
}
