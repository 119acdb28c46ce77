//! Pictures benchmark (a measurement, not a test): runs the server in-process on port 0 over a
//! tempdir, stores an NBRDF material (`data/nbrdf/`, default `blue-acrylic`) and fits it with
//! the four models (`fast` preset), then measures
//!
//! 1. the in-process cost of one plot: `Curves::compute` plus the SVG, and plus the PNG
//!    (median of 21 runs each);
//! 2. first requests over HTTP: each fit's `plot.svg` and `plot.png`, the measured table's
//!    render and each model's render at 256×256, 64 samples per pixel (the renders requested
//!    one after the other, and their total), each difference image (both renders cached), and
//!    the material's page;
//! 3. cached requests: every route above again, 21 times, median and max;
//! 4. GET latency (p50, p99, max) of `/v1/fits/{id}` and `/healthz` while the five renders of
//!    a second environment run, against the same GETs on the idle server.
//!
//! `cargo run --release --example pictures_bench [-- MATERIAL]`. The load average is printed at
//! start and end: other work on the machine moves every figure here.

use facetfit::api::{ServerConfig, serve};
use facetfit::jobs::Engine;
use facetfit::merl::{Merl, Nbrdf, SynthOptions};
use facetfit::viz::curves::Curves;
use facetfit::viz::plot::{Scale, curves_png, curves_svg};
use serde_json::json;
use std::sync::Arc;
use std::time::{Duration, Instant};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn pct(sorted: &[f64], p: f64) -> f64 {
    let k = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[k.min(sorted.len() - 1)]
}

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .unwrap_or_default()
        .trim()
        .to_string()
}

async fn timed_get(client: &reqwest::Client, url: &str) -> (f64, usize) {
    let t = Instant::now();
    let r = client.get(url).send().await.expect("a response");
    assert!(r.status().is_success(), "{url}: {}", r.status());
    let n = r.bytes().await.expect("a body").len();
    (t.elapsed().as_secs_f64() * 1e3, n)
}

async fn get_loop(
    client: reqwest::Client,
    urls: Vec<String>,
    stop: Arc<tokio::sync::Notify>,
) -> Vec<f64> {
    let mut out = Vec::new();
    let stopped = stop.notified();
    tokio::pin!(stopped);
    let mut k = 0;
    loop {
        tokio::select! {
            _ = &mut stopped => break,
            r = timed_get(&client, &urls[k % urls.len()]) => out.push(r.0),
        }
        k += 1;
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    out
}

fn latency(name: &str, mut v: Vec<f64>) {
    v.sort_by(f64::total_cmp);
    println!(
        "{name}: n {} p50 {:.2} ms p99 {:.2} ms max {:.2} ms",
        v.len(),
        pct(&v, 0.5),
        pct(&v, 0.99),
        v[v.len() - 1]
    );
}

#[tokio::main]
async fn main() {
    let name = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "blue-acrylic".into());
    println!("load average at start: {}", loadavg());
    let net = Nbrdf::from_file(format!(
        "{}/data/nbrdf/{name}.json",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("an NBRDF material of data/nbrdf/");
    let (merl, _) = Merl::from_nbrdf(&net, &SynthOptions::default()).expect("the table");
    let bytes = merl.to_bytes();

    let dir = tempfile::tempdir().expect("a temp dir");
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("a port");
    let base = format!("http://{}", listener.local_addr().expect("an address"));
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(serve(
        listener,
        ServerConfig::new(dir.path()),
        Arc::new(Engine),
        async move {
            let _ = rx.await;
        },
    ));
    let client = reqwest::Client::new();
    for _ in 0..200 {
        if client.get(format!("{base}/healthz")).send().await.is_ok() {
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let up: serde_json::Value = client
        .post(format!("{base}/v1/materials?name={name}"))
        .body(bytes)
        .send()
        .await
        .expect("upload")
        .json()
        .await
        .expect("JSON");
    let sha = up["id"].as_str().expect("an id").to_string();
    let job: serde_json::Value = client
        .post(format!("{base}/v1/jobs"))
        .json(&json!({"material": sha, "models": ["std", "ggx", "beckmann", "low"]}))
        .send()
        .await
        .expect("a job")
        .json()
        .await
        .expect("JSON");
    let job_id = job["id"].as_i64().expect("a job id");
    let fits: Vec<i64> = loop {
        let j: serde_json::Value = client
            .get(format!("{base}/v1/jobs/{job_id}"))
            .send()
            .await
            .expect("the job")
            .json()
            .await
            .expect("JSON");
        if j["status"] == "succeeded" {
            break j["fits"]
                .as_array()
                .expect("fits")
                .iter()
                .filter_map(|v| v.as_i64())
                .collect();
        }
        assert!(j["status"] != "failed", "{j}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    println!("material {name}, fits {fits:?}");

    // 1. in process
    let fit: serde_json::Value = client
        .get(format!("{base}/v1/fits/{}", fits[0]))
        .send()
        .await
        .expect("a fit")
        .json()
        .await
        .expect("JSON");
    let spec = |kind: &str| {
        if fit["specular_kind"] == kind {
            fit["specular"].clone()
        } else {
            serde_json::Value::Null
        }
    };
    let params: facetfit::brdf::ModelParams = serde_json::from_value(json!({
        "model": fit["model"], "rho": fit["rho"], "ks": spec("ks"), "A": spec("A"), "ni": fit["ni"],
        "sigma": fit["sigma"], "gamma": fit["gamma"], "B": fit["B"], "C": fit["C"],
    }))
    .expect("parameters");
    let (mut svg, mut png) = (Vec::new(), Vec::new());
    for _ in 0..21 {
        let t = Instant::now();
        let c = Curves::compute(&name, &merl, &params, Default::default()).expect("curves");
        let s = curves_svg(&c, Scale::Log).expect("svg");
        svg.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        let c = Curves::compute(&name, &merl, &params, Default::default()).expect("curves");
        let p = curves_png(&c, Scale::Log).expect("png");
        png.push(t.elapsed().as_secs_f64() * 1e3);
        assert!(!s.is_empty() && !p.is_empty());
    }
    println!(
        "in process, {} curves + SVG: median {:.2} ms",
        fit["model"],
        median(svg)
    );
    println!(
        "in process, {} curves + PNG: median {:.2} ms",
        fit["model"],
        median(png)
    );

    // 2. first requests
    let render_q = "size=256&spp=64";
    let mut cached_routes = Vec::new();
    for id in &fits {
        for f in ["plot.svg", "plot.png"] {
            let url = format!("{base}/v1/fits/{id}/{f}");
            let (ms, n) = timed_get(&client, &url).await;
            println!("first GET /v1/fits/{id}/{f}: {ms:.1} ms ({n} bytes)");
            cached_routes.push(url);
        }
    }
    let mut total = 0.0;
    let url = format!("{base}/v1/materials/{sha}/render.png?{render_q}");
    let (ms, _) = timed_get(&client, &url).await;
    println!("first GET measured render.png (256×256, 64 spp): {ms:.0} ms");
    total += ms;
    cached_routes.push(url);
    for id in &fits {
        let url = format!("{base}/v1/fits/{id}/render.png?{render_q}");
        let (ms, _) = timed_get(&client, &url).await;
        println!("first GET /v1/fits/{id}/render.png (256×256, 64 spp): {ms:.0} ms");
        total += ms;
        cached_routes.push(url);
    }
    println!(
        "renders of the measured table and the four models: {:.2} s in all",
        total / 1e3
    );
    for id in &fits {
        let url = format!("{base}/v1/fits/{id}/difference.png?{render_q}");
        let (ms, _) = timed_get(&client, &url).await;
        println!("first GET /v1/fits/{id}/difference.png (renders cached): {ms:.1} ms");
        cached_routes.push(url);
    }
    let url = format!("{base}/v1/materials/{sha}/report.html");
    let (ms, n) = timed_get(&client, &url).await;
    println!("first GET report.html: {ms:.1} ms ({n} bytes; its pictures are cached already)");
    cached_routes.push(url);

    // 3. cached
    let mut all = Vec::new();
    for url in &cached_routes {
        let mut v = Vec::new();
        for _ in 0..21 {
            v.push(timed_get(&client, url).await.0);
        }
        all.extend(v.iter().copied());
        let route = url.trim_start_matches(&base);
        println!(
            "cached GET {route}: median {:.2} ms max {:.2} ms",
            median(v.clone()),
            v.iter().copied().fold(0.0, f64::max)
        );
    }
    println!(
        "cached, all routes: median {:.2} ms, max {:.2} ms",
        median(all.clone()),
        all.iter().copied().fold(0.0, f64::max)
    );

    // 4. GETs idle, then during five renders (the studio environment: nothing cached)
    let gets = vec![
        format!("{base}/v1/fits/{}", fits[0]),
        format!("{base}/healthz"),
    ];
    let stop = Arc::new(tokio::sync::Notify::new());
    let idle = tokio::spawn(get_loop(client.clone(), gets.clone(), stop.clone()));
    tokio::time::sleep(Duration::from_secs(3)).await;
    stop.notify_waiters();
    latency("GET idle", idle.await.expect("the loop"));
    let stop = Arc::new(tokio::sync::Notify::new());
    let busy = tokio::spawn(get_loop(client.clone(), gets, stop.clone()));
    let t = Instant::now();
    let mut renders = vec![format!(
        "{base}/v1/materials/{sha}/render.png?{render_q}&env=studio"
    )];
    renders.extend(
        fits.iter()
            .map(|id| format!("{base}/v1/fits/{id}/render.png?{render_q}&env=studio")),
    );
    for url in &renders {
        timed_get(&client, url).await;
    }
    let render_s = t.elapsed().as_secs_f64();
    stop.notify_waiters();
    latency(
        &format!("GET during {render_s:.1} s of renders"),
        busy.await.expect("the loop"),
    );
    println!("load average at end: {}", loadavg());
    let _ = tx.send(());
    let _ = server.await;
}
