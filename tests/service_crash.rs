//! Crash recovery with the real binary: start `facetfit serve`, queue several jobs, `kill -9` it
//! while a fit runs, start it again on the same data directory: every job ends `succeeded`,
//! each fit is stored exactly once, and every upload is intact (its bytes hash to its id).

mod service_support;

use serde_json::json;
use service_support::*;
use std::process::Stdio;
use std::time::{Duration, Instant};
use tokio::io::{AsyncBufReadExt, BufReader};

/// Start the binary on an ephemeral port; returns the child and its base URL (read from its
/// start-up log line).
async fn spawn_server(data: &std::path::Path) -> (tokio::process::Child, String) {
    let mut child = tokio::process::Command::new(env!("CARGO_BIN_EXE_facetfit"))
        .args(["serve", "--listen", "127.0.0.1:0"])
        .env("FACETFIT_DATA_DIR", data)
        .env("RUST_LOG", "info")
        .env("NO_COLOR", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .kill_on_drop(true)
        .spawn()
        .expect("the facetfit binary starts");
    let stderr = child.stderr.take().unwrap();
    let mut lines = BufReader::new(stderr).lines();
    let deadline = Instant::now() + Duration::from_secs(30);
    let addr = loop {
        let line = tokio::time::timeout_at(deadline.into(), lines.next_line())
            .await
            .expect("the server logs its address within 30 s")
            .unwrap()
            .expect("the server exited before listening");
        if line.contains("facetfit serving")
            && let Some(rest) = line.split("addr=").nth(1)
        {
            break rest.split_whitespace().next().unwrap().to_string();
        }
    };
    // keep draining the log so the child never blocks on a full pipe
    tokio::spawn(async move { while let Ok(Some(_)) = lines.next_line().await {} });
    (child, format!("http://{addr}"))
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
