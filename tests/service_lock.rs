//! One process per data directory, with the real binary: a second `serve` on a live data
//! directory exits non-zero naming the holder while the first keeps serving and its running job
//! keeps its attempt count; two started at the same instant on an empty directory: one serves.

mod service_support;

use serde_json::json;
use service_support::*;
use std::time::{Duration, Instant};

fn assert_names_holder(log: &[String], data: &std::path::Path, pid: u32, base: &str) {
    let text = log.join("\n");
    assert!(
        text.contains("in use by another facetfit process"),
        "{text}"
    );
    assert!(text.contains(&format!("PID {pid}")), "{text}");
    assert!(text.contains(base.trim_start_matches("http://")), "{text}");
    assert!(text.contains(&data.display().to_string()), "{text}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_second_serve_exits_naming_the_holder_and_the_first_job_keeps_its_attempt() {
    let data = tempfile::tempdir().unwrap();
    let client = reqwest::Client::new();
    let Started::Serving(mut first, base, _) = start_binary(data.path()).await else {
        panic!("the first server did not start");
    };
    let pid = first.id().unwrap();
    let bytes = ggx_merl(0.2);
    let r = client
        .post(format!("{base}/v1/materials"))
        .header("content-type", "application/octet-stream")
        .body(bytes.clone())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 201);
    let body = json!({"material": sha256_hex(&bytes), "preset": "paper",
                      "options": {"population": 300, "generations": 6}});
    let job: serde_json::Value = client
        .post(format!("{base}/v1/jobs"))
        .json(&body)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let id = job["id"].as_i64().unwrap();
    let t0 = Instant::now();
    loop {
        let j = job_json(&client, &base, id).await;
        if j["status"] == "running" {
            break;
        }
        assert_eq!(j["status"], "queued", "{j}");
        assert!(t0.elapsed() < Duration::from_secs(30), "{j}");
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    match start_binary(data.path()).await {
        Started::Exited(status, log) => {
            assert!(!status.success(), "{status}");
            assert_names_holder(&log, data.path(), pid, &base);
        }
        Started::Serving(..) => panic!("a second server served the same data directory"),
    }
    // the first one still serves, and its job finishes on its first claim
    let t0 = Instant::now();
    loop {
        let j = job_json(&client, &base, id).await;
        if j["status"] == "succeeded" {
            assert_eq!(j["attempts"], 1, "{j}");
            break;
        }
        assert_eq!(j["status"], "running", "{j}");
        assert_eq!(j["attempts"], 1, "{j}");
        assert!(t0.elapsed() < Duration::from_secs(120), "{j}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    first.start_kill().unwrap();
    first.wait().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_serves_started_at_once_on_an_empty_dir_one_serves() {
    for _ in 0..3 {
        let data = tempfile::tempdir().unwrap();
        let dir = data.path().join("fresh");
        let (a, b) = tokio::join!(start_binary(&dir), start_binary(&dir));
        let (mut child, base, serving_log, status, exited_log) = match (a, b) {
            (Started::Serving(c, u, l), Started::Exited(s, e))
            | (Started::Exited(s, e), Started::Serving(c, u, l)) => (c, u, l, s, e),
            (Started::Serving(..), Started::Serving(..)) => panic!("both served"),
            (Started::Exited(_, a), Started::Exited(_, b)) => panic!("neither served: {a:?} {b:?}"),
        };
        assert!(!status.success());
        assert_names_holder(&exited_log, &dir, child.id().unwrap(), &base);
        for line in serving_log.iter().chain(&exited_log) {
            assert!(!line.contains("migration"), "{line}");
        }
        let r = reqwest::get(format!("{base}/healthz")).await.unwrap();
        assert_eq!(r.status(), 200);
        child.start_kill().unwrap();
        child.wait().await.unwrap();
    }
}

async fn job_json(client: &reqwest::Client, base: &str, id: i64) -> serde_json::Value {
    let r = client.get(format!("{base}/v1/jobs/{id}")).send().await;
    r.unwrap().json().await.unwrap()
}
