//! Service benchmark (a measurement, not a test): runs the server in-process on port 0 over a
//! tempdir, then measures
//!
//! 1. upload-to-queued latency: `POST /v1/materials` (a 35 MB MERL file) followed by
//!    `POST /v1/jobs` until its 202, per material, on an idle server and while a fit runs;
//! 2. GET latency (p50, p99, max, in all and per route) of `/v1/jobs/{id}`, `/v1/fits`,
//!    `/v1/materials`, `/healthz` while a fit runs on every core, first alone, then with 20
//!    uploads running concurrently.
//!
//! `cargo run --release --example service_bench` uses the real fitting engine (a `paper`
//! preset fit as the background load). `-- --synthetic-load` replaces the background fit by a
//! job that keeps every core busy without fitting (for builds whose engine is missing);
//! `-- --fit-nice N` sets the fit threads' niceness increment (default 10; 0 for the old
//! behaviour). The load average at start and end is printed: other work on the machine moves
//! the tail latencies more than anything here.

use facetfit::api::{ServerConfig, serve};
use facetfit::brdf::{ModelKind, ModelParams};
use facetfit::fit::{FitError, FitOptions, ModelFit, Progress};
use facetfit::jobs::{Engine, Fitter};
use facetfit::merl::{Merl, SynthOptions};
use serde_json::json;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Keeps every thread of the fit pool busy until cancelled (the synthetic load).
struct Burn;

impl Fitter for Burn {
    fn fit(
        &self,
        _material: &[u8],
        opts: &FitOptions,
        progress: &(dyn Fn(&Progress) + Sync),
        _finished: &(dyn Fn(&ModelFit) + Sync),
        cancel: &AtomicBool,
    ) -> Result<Vec<ModelFit>, FitError> {
        let mut g = 0;
        while !cancel.load(Ordering::Relaxed) {
            g += 1;
            let until = Instant::now() + Duration::from_millis(100);
            rayon::broadcast(|_| {
                let mut x = 1.0f64;
                while Instant::now() < until {
                    for _ in 0..1000 {
                        x = (x * 1.000_001).sqrt() + 1.0;
                    }
                }
                std::hint::black_box(x);
            });
            progress(&Progress {
                model: opts.models.first().copied().unwrap_or(ModelKind::Ggx),
                channel: 0,
                generation: g,
                evaluations: u64::from(g),
                best_eps: 1.0,
            });
        }
        Err(FitError::Cancelled)
    }
}

fn ggx_file(sigma: f64) -> Vec<u8> {
    let params = ModelParams {
        model: ModelKind::Ggx,
        rho: [0.1, 0.08, 0.05],
        ks: Some([0.6, 0.5, 0.4]),
        a: None,
        ni: Some(1.5),
        eta: None,
        kappa: None,
        sigma: Some(sigma),
        gamma: None,
        b: None,
        c: None,
    };
    let model = params.to_model().expect("valid parameters");
    Merl::from_fn(|i, o| model.eval(i, o), &SynthOptions::default())
        .expect("valid table")
        .to_bytes()
}

/// `base` with its first red value changed: a distinct, valid file.
fn variant(base: &[u8], k: usize) -> Vec<u8> {
    let mut b = base.to_vec();
    let v = f64::from_le_bytes(b[12..20].try_into().expect("8 bytes"))
        * (1.0 + 1e-6 * (k as f64 + 1.0));
    b[12..20].copy_from_slice(&v.to_le_bytes());
    b
}

fn pct(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let idx = ((p / 100.0) * (sorted.len() - 1) as f64).round() as usize;
    sorted[idx.min(sorted.len() - 1)]
}

async fn upload_to_queued(client: &reqwest::Client, base: &str, bytes: Vec<u8>, seed: u64) -> f64 {
    let t0 = Instant::now();
    let m: serde_json::Value = client
        .post(format!("{base}/v1/materials"))
        .header("content-type", "application/octet-stream")
        .body(bytes)
        .send()
        .await
        .expect("upload")
        .json()
        .await
        .expect("material json");
    let r = client
        .post(format!("{base}/v1/jobs"))
        .json(&json!({"material": m["id"], "models": ["ggx"], "seed": seed}))
        .send()
        .await
        .expect("job");
    assert_eq!(r.status(), 202, "the job was not queued");
    t0.elapsed().as_secs_f64()
}

fn summary(name: &str, mut v: Vec<f64>) {
    v.sort_by(f64::total_cmp);
    println!(
        "{name:<44} n={:<5} p50={:>8.2} ms  p99={:>8.2} ms  max={:>8.2} ms",
        v.len(),
        1e3 * pct(&v, 50.0),
        1e3 * pct(&v, 99.0),
        1e3 * v.last().copied().unwrap_or(f64::NAN)
    );
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let args: Vec<String> = std::env::args().collect();
    let synthetic = args.iter().any(|a| a == "--synthetic-load");
    let dir = tempfile::tempdir().expect("tempdir");
    let mut cfg = ServerConfig::new(dir.path());
    cfg.jobs.concurrent_jobs = 1;
    if let Some(n) = args
        .iter()
        .position(|a| a == "--fit-nice")
        .and_then(|i| args.get(i + 1))
    {
        cfg.jobs.fit_nice = n.parse().expect("--fit-nice takes an integer 0-19");
    }
    if let Some(n) = args
        .iter()
        .position(|a| a == "--concurrent-uploads")
        .and_then(|i| args.get(i + 1))
    {
        cfg.concurrent_uploads = n.parse().expect("--concurrent-uploads takes an integer");
    }
    let fit_nice = cfg.jobs.fit_nice;
    let uploads = cfg.concurrent_uploads;
    let fitter: Arc<dyn Fitter> = if synthetic {
        Arc::new(Burn)
    } else {
        Arc::new(Engine)
    };
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let base = format!("http://{}", listener.local_addr().expect("addr"));
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(serve(listener, cfg, fitter, async move {
        let _ = stop_rx.await;
    }));
    let client = reqwest::Client::new();
    tokio::time::sleep(Duration::from_millis(300)).await;
    println!(
        "facetfit service benchmark ({} background load, {} cores)",
        if synthetic {
            "synthetic all-core"
        } else {
            "real paper-preset fit"
        },
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    println!("fit threads' niceness increment: {fit_nice}; uploads at a time: {uploads}");
    println!("load average at start: {}", loadavg());

    let base_file = ggx_file(0.2);
    // 1a. upload-to-queued on an idle server (each job is cancelled at once so none runs)
    let mut idle = Vec::new();
    for k in 0..5 {
        idle.push(upload_to_queued(&client, &base, variant(&base_file, k), 1).await);
        let jobs = k as i64 + 1;
        let _ = client.delete(format!("{base}/v1/jobs/{jobs}")).send().await;
    }
    summary("upload-to-queued, idle server", idle);

    // background load: one long fit
    let bg: serde_json::Value = client
        .post(format!("{base}/v1/materials"))
        .header("content-type", "application/octet-stream")
        .body(variant(&base_file, 1000))
        .send()
        .await
        .expect("upload")
        .json()
        .await
        .expect("json");
    let job: serde_json::Value = client
        .post(format!("{base}/v1/jobs"))
        .json(&json!({"material": bg["id"], "models": ["std"], "preset": "paper", "seed": 7}))
        .send()
        .await
        .expect("job")
        .json()
        .await
        .expect("json");
    let job_id = job["id"].as_i64().expect("id");
    let t0 = Instant::now();
    loop {
        let j: serde_json::Value = client
            .get(format!("{base}/v1/jobs/{job_id}"))
            .send()
            .await
            .expect("poll")
            .json()
            .await
            .expect("json");
        if j["status"] == "running" {
            break;
        }
        if j["status"] != "queued" || t0.elapsed() > Duration::from_secs(30) {
            println!("the background fit did not start: {j}");
            return;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }

    // 1b. upload-to-queued while the fit runs
    let mut busy = Vec::new();
    for k in 0..5 {
        busy.push(upload_to_queued(&client, &base, variant(&base_file, 100 + k), 1).await);
    }
    summary("upload-to-queued, during a fit", busy);

    // 2a. GETs during the fit alone
    let mut set = tokio::task::JoinSet::new();
    for t in 0..8 {
        set.spawn(get_loop(client.clone(), base.clone(), job_id, t, 50, None));
    }
    let mut gets = Vec::new();
    while let Some(r) = set.join_next().await {
        gets.extend(r.expect("task").1);
    }
    per_route("GET during a fit", &gets);

    // 2b. GETs during the fit and 20 concurrent uploads, for as long as any upload runs (the
    // server takes them a few at a time)
    let mut set = tokio::task::JoinSet::new();
    let burst = Instant::now();
    let uploading = Arc::new(std::sync::atomic::AtomicUsize::new(20));
    for k in 0..20 {
        let (client, base, bytes) = (client.clone(), base.clone(), variant(&base_file, 200 + k));
        let uploading = uploading.clone();
        set.spawn(async move {
            let r = client
                .post(format!("{base}/v1/materials"))
                .header("content-type", "application/octet-stream")
                .body(bytes)
                .send()
                .await
                .expect("upload");
            uploading.fetch_sub(1, Ordering::Relaxed);
            (r.status().as_u16(), Vec::new())
        });
    }
    for t in 0..8 {
        set.spawn(get_loop(
            client.clone(),
            base.clone(),
            job_id,
            t,
            100,
            Some(uploading.clone()),
        ));
    }
    let mut gets = Vec::new();
    let mut worst = 0;
    while let Some(r) = set.join_next().await {
        let (s, lat) = r.expect("task");
        worst = worst.max(s);
        gets.extend(lat);
    }
    println!(
        "20 concurrent uploads took {:.2} s in all",
        burst.elapsed().as_secs_f64()
    );
    per_route("GET during a fit + 20 concurrent uploads", &gets);
    println!("highest status seen: {worst}");
    let j: serde_json::Value = client
        .get(format!("{base}/v1/jobs/{job_id}"))
        .send()
        .await
        .expect("poll")
        .json()
        .await
        .expect("json");
    println!(
        "background job still {} (progress {})",
        j["status"], j["progress"]
    );
    println!("load average at end: {}", loadavg());
    let _ = stop_tx.send(());
    let _ = server.await;
}

/// At least `n` GETs in sequence (and more while `until_zero` is above 0), cycling through four
/// routes; returns the highest status and the (route, seconds) of each.
async fn get_loop(
    client: reqwest::Client,
    base: String,
    job_id: i64,
    t: usize,
    n: usize,
    until_zero: Option<Arc<std::sync::atomic::AtomicUsize>>,
) -> (u16, Vec<(usize, f64)>) {
    let mut lat = Vec::new();
    let mut worst = 200;
    let mut k = 0;
    while k < n
        || until_zero
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed) > 0)
    {
        k += 1;
        let route = (t + k) % 4;
        let path = match route {
            0 => format!("/v1/jobs/{job_id}"),
            1 => "/v1/fits".to_string(),
            2 => "/v1/materials".to_string(),
            _ => "/healthz".to_string(),
        };
        let t0 = Instant::now();
        let r = client
            .get(format!("{base}{path}"))
            .send()
            .await
            .expect("get");
        let s = r.status().as_u16();
        let _ = r.bytes().await;
        lat.push((route, t0.elapsed().as_secs_f64()));
        worst = worst.max(s);
    }
    (worst, lat)
}

/// All GETs, then each route.
fn per_route(title: &str, gets: &[(usize, f64)]) {
    summary(title, gets.iter().map(|&(_, l)| l).collect());
    for (route, name) in [
        "  GET /v1/jobs/{id}",
        "  GET /v1/fits",
        "  GET /v1/materials",
        "  GET /healthz",
    ]
    .into_iter()
    .enumerate()
    {
        summary(
            name,
            gets.iter()
                .filter(|&&(r, _)| r == route)
                .map(|&(_, l)| l)
                .collect(),
        );
    }
}

/// The 1, 5 and 15 minute load averages (Linux), so a run says how busy the machine was.
fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg").map_or_else(
        |_| "unknown".into(),
        |s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "),
    )
}
