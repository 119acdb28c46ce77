//! Concurrency on a real server: 20 concurrent uploads and 200 polls while a fit keeps every
//! core of the fit pool busy. Every response must be a success or an expected 4xx: zero 5xx.
//! (Latencies under this load are measured by `cargo run --release --example service_bench`,
//! not asserted here.)

mod service_support;

use serde_json::json;
use service_support::*;
use std::sync::Arc;
use std::time::Duration;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn concurrent_uploads_and_polls_during_a_fit_see_no_5xx() {
    let mut fitter = PacedFitter::new(100);
    fitter.burn = true;
    let srv = Arc::new(TestServer::start(Arc::new(fitter), None, |c| c.jobs.fit_threads = 0).await);
    let first = lambertian_merl([0.5, 0.5, 0.5]);
    let sha = sha256_hex(&first);
    assert_eq!(srv.upload(first).await.status(), 201);
    // a long fit keeps the pool busy for the whole test
    let job: serde_json::Value = srv
        .post_job(json!({"material": sha, "models": ["std"], "seed": 1000}))
        .await
        .json()
        .await
        .unwrap();
    let id = job["id"].as_i64().unwrap();
    srv.wait_job(id, Duration::from_secs(10), |j| j["status"] == "running")
        .await;

    // 20 distinct materials (10 written twice more to exercise the dedupe path concurrently)
    // (one file from the writer, made distinct by the value of its first red cell)
    let base = lambertian_merl([0.2, 0.2, 0.3]);
    let files: Vec<Vec<u8>> = (0..20)
        .map(|k| {
            let mut b = base.clone();
            b[12..20].copy_from_slice(&(1.0 + (k % 10) as f64).to_le_bytes());
            b
        })
        .collect();
    let mut tasks = tokio::task::JoinSet::new();
    for bytes in files {
        let srv = srv.clone();
        tasks.spawn(async move {
            let r = srv.upload(bytes).await;
            vec![("upload", r.status().as_u16())]
        });
    }
    for t in 0..10 {
        let srv = srv.clone();
        tasks.spawn(async move {
            let mut statuses = Vec::new();
            for k in 0..20 {
                let path = match (t + k) % 4 {
                    0 => format!("/v1/jobs/{id}"),
                    1 => "/v1/fits?format=csv".to_string(),
                    2 => "/v1/materials".to_string(),
                    _ => "/healthz".to_string(),
                };
                let r = srv.client.get(srv.url(&path)).send().await.unwrap();
                statuses.push(("get", r.status().as_u16()));
                let _ = r.bytes().await;
            }
            statuses
        });
    }
    let mut all = Vec::new();
    while let Some(r) = tasks.join_next().await {
        all.extend(r.unwrap());
    }
    assert_eq!(all.len(), 20 + 200);
    let server_errors = all.iter().filter(|(_, s)| *s >= 500).count();
    assert_eq!(server_errors, 0, "statuses: {all:?}");
    let count = |kind: &str, status: u16| all.iter().filter(|x| **x == (kind, status)).count();
    assert_eq!(count("get", 200), 200, "{all:?}");
    // each distinct file is created exactly once, its twin answered 200 with the same row
    assert_eq!(
        (count("upload", 201), count("upload", 200)),
        (10, 10),
        "{all:?}"
    );
    let (_, list) = srv.get_json("/v1/materials").await;
    assert_eq!(
        list["total"], 11,
        "10 distinct new materials plus the first"
    );
    let (_, j) = srv.get_json(&format!("/v1/jobs/{id}")).await;
    assert_eq!(
        j["status"], "running",
        "the fit kept running through the load"
    );
    let srv = Arc::try_unwrap(srv).ok().expect("no other handle");
    srv.stop().await;
}

/// The niceness of the calling thread as the kernel reports it in `/proc/thread-self/stat`
/// (field 19), read independently of the code under test; `None` off Linux.
fn proc_thread_nice() -> Option<i32> {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
    // the command name (field 2) is in parentheses and may hold spaces: skip past it
    let rest = stat.get(stat.rfind(')')? + 2..)?;
    rest.split_whitespace().nth(16)?.parse().ok()
}

/// Records the name and niceness of every thread of the fit pool, then succeeds with no fits.
#[derive(Default)]
struct NiceProbe {
    seen: std::sync::Mutex<Vec<(String, Option<i32>)>>,
}

impl facetfit::jobs::Fitter for NiceProbe {
    fn fit(
        &self,
        _material: &[u8],
        _opts: &facetfit::fit::FitOptions,
        _progress: &(dyn Fn(&facetfit::fit::Progress) + Sync),
        _finished: &(dyn Fn(&facetfit::fit::ModelFit) + Sync),
        _cancel: &std::sync::atomic::AtomicBool,
    ) -> Result<Vec<facetfit::fit::ModelFit>, facetfit::fit::FitError> {
        let seen = rayon::broadcast(|_| {
            let name = std::thread::current().name().unwrap_or("").to_string();
            (name, proc_thread_nice())
        });
        self.seen.lock().unwrap().extend(seen);
        Ok(Vec::new())
    }
}

/// The fit pool's threads run `fit_nice` (default 10) above the server's niceness, at most 19;
/// with 0 they keep it. (Whether that shortens GETs is measured by the bench, not here.)
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fit_threads_run_at_the_configured_lower_priority() {
    let Some(base) = proc_thread_nice() else {
        eprintln!("skipping: no /proc/thread-self/stat (per-thread niceness is Linux-only)");
        return;
    };
    assert_eq!(
        facetfit::api::ServerConfig::new(".").jobs.fit_nice,
        10,
        "the documented default"
    );
    for nice in [None, Some(0), Some(3)] {
        let probe = Arc::new(NiceProbe::default());
        let srv = TestServer::start(probe.clone(), None, |c| {
            c.jobs.fit_threads = 2;
            if let Some(n) = nice {
                c.jobs.fit_nice = n;
            }
        })
        .await;
        let bytes = lambertian_merl([0.5, 0.5, 0.5]);
        let sha = sha256_hex(&bytes);
        assert_eq!(srv.upload(bytes).await.status(), 201);
        let job: serde_json::Value = srv
            .post_job(json!({"material": sha, "models": ["ggx"]}))
            .await
            .json()
            .await
            .unwrap();
        let id = job["id"].as_i64().unwrap();
        srv.wait_job(id, Duration::from_secs(20), |j| j["status"] == "succeeded")
            .await;
        let expected = (base + nice.unwrap_or(10)).min(19);
        let mut seen = probe.seen.lock().unwrap().clone();
        seen.sort();
        assert_eq!(
            seen,
            vec![
                ("fit-0".to_string(), Some(expected)),
                ("fit-1".to_string(), Some(expected)),
            ],
            "fit_nice {nice:?} over a server at niceness {base}"
        );
        // the runtime's threads keep the server's priority
        assert_eq!(proc_thread_nice(), Some(base));
        srv.stop().await;
    }
}
