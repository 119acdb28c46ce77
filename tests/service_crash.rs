//! Crash recovery with the real binary: start `facetfit serve`, queue several jobs, `kill -9` it
//! while a fit runs, start it again on the same data directory: every job ends `succeeded`,
//! each fit is stored exactly once, and every upload is intact (its bytes hash to its id).

mod service_support;

use serde_json::json;
use service_support::*;
use std::time::{Duration, Instant};

/// Start the binary on an ephemeral port; returns the child and its base URL.
async fn spawn_server(data: &std::path::Path) -> (tokio::process::Child, String) {
    match start_binary(data).await {
        Started::Serving(child, base, _) => (*child, base),
        Started::Exited(status, log) => panic!("the server exited ({status}): {log:?}"),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn kill_9_during_a_fit_loses_nothing() {
    let data = tempfile::tempdir().unwrap();
    let client = reqwest::Client::new();
    let (mut child, base) = spawn_server(data.path()).await;

    let files = [ggx_merl(0.1), ggx_merl(0.3)];
    let mut shas = Vec::new();
    for f in &files {
        let r = client
            .post(format!("{base}/v1/materials"))
            .header("content-type", "application/octet-stream")
            .body(f.clone())
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 201);
        shas.push(sha256_hex(f));
    }
    let mut jobs = Vec::new();
    for (k, sha) in shas.iter().enumerate() {
        for seed in [1u64, 2] {
            let models = if k == 0 {
                json!(["ggx", "beckmann"])
            } else {
                json!(["std"])
            };
            let r = client
                .post(format!("{base}/v1/jobs"))
                .json(&json!({"material": sha, "models": models, "seed": seed}))
                .send()
                .await
                .unwrap();
            assert_eq!(r.status(), 202);
            let j: serde_json::Value = r.json().await.unwrap();
            jobs.push((
                j["id"].as_i64().unwrap(),
                j["models"].as_array().unwrap().len(),
            ));
        }
    }
    // wait until a fit is running, then kill -9
    let t0 = Instant::now();
    loop {
        let j: serde_json::Value = client
            .get(format!("{base}/v1/jobs/{}", jobs[0].0))
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        if j["status"] == "running" {
            break;
        }
        assert!(j["status"] == "queued", "job 1 before the kill: {j}");
        assert!(t0.elapsed() < Duration::from_secs(30));
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    child.start_kill().unwrap();
    child.wait().await.unwrap();

    let (mut child, base) = spawn_server(data.path()).await;
    let t0 = Instant::now();
    for (id, _) in &jobs {
        loop {
            let j: serde_json::Value = client
                .get(format!("{base}/v1/jobs/{id}"))
                .send()
                .await
                .unwrap()
                .json()
                .await
                .unwrap();
            if j["status"] == "succeeded" {
                if *id == jobs[0].0 {
                    // it was running when killed: the crash is an interruption, not an attempt
                    assert_eq!(j["attempts"], 1, "job {id}: {j}");
                    assert_eq!(j["interruptions"], 1, "job {id}: {j}");
                }
                break;
            }
            assert!(
                j["status"] == "queued" || j["status"] == "running",
                "job {id} after the restart: {j}"
            );
            assert!(
                t0.elapsed() < Duration::from_secs(240),
                "job {id} never finished: {j}"
            );
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }
    // each fit exactly once: one row per (material, model, options) and no more
    let table: serde_json::Value = client
        .get(format!("{base}/v1/fits?limit=1000"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let expected: usize = jobs.iter().map(|(_, n)| n).sum();
    assert_eq!(table["total"], expected, "{table}");
    let mut keys: Vec<String> = table["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| format!("{} {} {}", f["material"], f["model"], f["options"]))
        .collect();
    keys.sort();
    keys.dedup();
    assert_eq!(keys.len(), expected);
    // uploads intact: listed, and the stored bytes hash to the id
    for sha in &shas {
        let r = client
            .get(format!("{base}/v1/materials/{sha}"))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 200);
        let path = data.path().join("objects").join(&sha[..2]).join(&sha[2..]);
        assert_eq!(&sha256_hex(&std::fs::read(path).unwrap()), sha);
    }
    child.start_kill().unwrap();
    child.wait().await.unwrap();
}
