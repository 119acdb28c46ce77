//! The service with the real fitting engine: a GGX material written by the project's MERL
//! writer is uploaded, fitted through the queue with cheap options (a small sample set and
//! budget), and the stored table carries the engine's numbers; the same request twice is
//! answered from the store, and a request for one more model runs only that model.

mod service_support;

use facetfit::jobs::Engine;
use serde_json::json;
use service_support::*;
use std::sync::Arc;
use std::time::Duration;

/// Options that keep a real fit well under a second on two cores.
pub fn cheap() -> serde_json::Value {
    json!({"samples": {"n_incidence": 6, "n_outgoing": 200}, "population": 8, "polish_evals": 60})
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn real_fits_through_the_queue() {
    let srv = TestServer::start(Arc::new(Engine), None, |c| c.jobs.fit_threads = 0).await;
    let bytes = ggx_merl(0.2);
    let sha = sha256_hex(&bytes);
    assert_eq!(srv.upload(bytes).await.status(), 201);
    let r = srv
        .post_job(json!({"material": sha, "models": ["ggx"], "seed": 3, "options": cheap()}))
        .await;
    assert_eq!(r.status(), 202);
    let job: serde_json::Value = r.json().await.unwrap();
    let id = job["id"].as_i64().unwrap();
    assert_eq!(job["options"]["population"], 8);
    let done = srv
        .wait_job(id, Duration::from_secs(120), |j| {
            j["status"] == "succeeded" || j["status"] == "failed"
        })
        .await;
    assert_eq!(done["status"], "succeeded", "{done}");
    let fit_id = done["fits"][0].as_i64().unwrap();
    let (_, fit) = srv.get_json(&format!("/v1/fits/{fit_id}")).await;
    assert_eq!(fit["model"], "ggx");
    assert_eq!(fit["gamma"], 2.0);
    assert_eq!(fit["specular_kind"], "ks");
    // the sample set is 6 × 200 pairs minus the invalid ones
    let n = fit["n_pairs"].as_i64().unwrap();
    assert!(n > 0 && n <= 1200, "{fit}");
    let eps = fit["eps"].as_f64().unwrap();
    assert!(eps.is_finite() && eps >= 0.0, "{fit}");
    assert!(fit["evaluations"].as_i64().unwrap() > 0);
    let sigma = fit["sigma"].as_f64().unwrap();
    assert!((0.005..=1.0).contains(&sigma), "{fit}");

    // identical request: answered from the store
    let r = srv
        .post_job(json!({"material": sha, "models": ["ggx"], "seed": 3, "options": cheap()}))
        .await;
    assert_eq!(r.status(), 200);
    assert_eq!(r.json::<serde_json::Value>().await.unwrap()["id"], id);
    // one more model: only it runs
    let r = srv
        .post_job(json!({"material": sha, "models": ["ggx", "low"], "seed": 3, "options": cheap()}))
        .await;
    assert_eq!(r.status(), 202);
    let more: serde_json::Value = r.json().await.unwrap();
    assert_eq!(more["pending_models"], json!(["low"]));
    let more = srv
        .wait_job(
            more["id"].as_i64().unwrap(),
            Duration::from_secs(120),
            |j| j["status"] == "succeeded" || j["status"] == "failed",
        )
        .await;
    assert_eq!(more["status"], "succeeded", "{more}");
    let (_, table) = srv.get_json(&format!("/v1/fits?material={sha}")).await;
    assert_eq!(table["total"], 2);
    let csv = srv
        .client
        .get(srv.url(&format!("/v1/fits?material={sha}&format=csv")))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert_eq!(csv.lines().count(), 3);
    assert!(
        csv.lines()
            .any(|l| l.contains(",low,fast,") && l.contains(",A,"))
    );
    srv.stop().await;
}
