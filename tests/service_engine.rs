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

/// `fresnel: conductor` in the options: stored with them, the fit's table row carries η and κ
/// per channel (JSON and CSV) and no ni, and the dielectric request of the same material, models
/// and seed is another job with other fits (the dedupe keys on the resolved options).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_conductor_fit_is_its_own_job_and_its_row_carries_eta_and_kappa() {
    let srv = TestServer::start(Arc::new(Engine), None, |c| c.jobs.fit_threads = 0).await;
    let bytes = ggx_merl(0.2);
    let sha = sha256_hex(&bytes);
    assert_eq!(srv.upload(bytes).await.status(), 201);
    let mut conductor = cheap();
    conductor["fresnel"] = json!("conductor");
    let mut jobs = Vec::new();
    for options in [cheap(), conductor] {
        let body = json!({"material": sha, "models": ["ggx"], "seed": 3, "options": options});
        let r = srv.post_job(body).await;
        assert_eq!(r.status(), 202, "a new job for each Fresnel term");
        let job: serde_json::Value = r.json().await.unwrap();
        let done = srv
            .wait_job(job["id"].as_i64().unwrap(), Duration::from_secs(120), |j| {
                j["status"] == "succeeded" || j["status"] == "failed"
            })
            .await;
        assert_eq!(done["status"], "succeeded", "{done}");
        jobs.push(done);
    }
    assert_eq!(jobs[0]["options"]["fresnel"], "dielectric");
    assert_eq!(jobs[1]["options"]["fresnel"], "conductor");
    assert_ne!(jobs[0]["fits"], jobs[1]["fits"]);
    let fit = |j: &serde_json::Value| j["fits"][0].as_i64().unwrap();
    let (_, d) = srv.get_json(&format!("/v1/fits/{}", fit(&jobs[0]))).await;
    let (_, c) = srv.get_json(&format!("/v1/fits/{}", fit(&jobs[1]))).await;
    assert!(
        d["ni"].is_f64() && d["eta"].is_null() && d["kappa"].is_null(),
        "{d}"
    );
    assert!(c["ni"].is_null(), "{c}");
    assert_eq!(c["eta"].as_array().map(Vec::len), Some(3), "{c}");
    assert_eq!(c["kappa"].as_array().map(Vec::len), Some(3), "{c}");
    assert_eq!(c["options"]["fresnel"], "conductor");
    assert!(
        c["eps"].as_f64().unwrap() <= d["eps"].as_f64().unwrap(),
        "nesting: {c} {d}"
    );
    let csv = srv
        .get_text(&format!("/v1/fits?material={sha}&format=csv"))
        .await;
    let lines: Vec<&str> = csv.lines().collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let rows: Vec<Vec<&str>> = lines[1..].iter().map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2);
    for row in rows {
        let conductor = row[col("ni")].is_empty();
        for name in ["eta_r", "eta_g", "eta_b", "kappa_r", "kappa_g", "kappa_b"] {
            assert_eq!(
                row[col(name)].parse::<f64>().is_ok(),
                conductor,
                "{name}: {row:?}"
            );
        }
    }
    // an identical conductor request is answered from the store
    let mut again = cheap();
    again["fresnel"] = json!("conductor");
    let r = srv
        .post_job(json!({"material": sha, "models": ["ggx"], "seed": 3, "options": again}))
        .await;
    assert_eq!(r.status(), 200);
    assert_eq!(
        r.json::<serde_json::Value>().await.unwrap()["id"],
        jobs[1]["id"]
    );
    srv.stop().await;
}
