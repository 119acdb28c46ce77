//! Slow-client benchmark (a measurement, not a test): runs the server in-process on port 0 over
//! a tempdir with the default limits, then measures
//!
//! 1. the latency of a normal upload (`POST /v1/materials`, a 35 MB MERL file, one at a time)
//!    alone, then beside 10 drip clients (each declares a whole file and sends 1 byte a second;
//!    the server cuts it off after the rate window and it starts again), then alone again;
//! 2. `GET /healthz` latency (on one keep-alive connection) with no other connection open, then
//!    with 2,000 idle keep-alive connections open.
//!
//! `cargo run --release --locked --example slow_clients_bench [-- --uploads N --gets N]`. The
//! load average at start and end is printed: other work on the machine moves the tail latencies
//! more than anything here.

use facetfit::api::{ServerConfig, serve};
use facetfit::brdf::{ModelKind, ModelParams};
use facetfit::jobs::Engine;
use facetfit::merl::{Merl, SynthOptions};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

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

fn row(name: &str, mut v: Vec<f64>) {
    v.sort_by(f64::total_cmp);
    println!(
        "| {name} | {} | {:.2} | {:.2} | {:.2} |",
        v.len(),
        1e3 * pct(&v, 50.0),
        1e3 * pct(&v, 99.0),
        1e3 * v.last().copied().unwrap_or(f64::NAN)
    );
}

fn arg(args: &[String], name: &str, default: usize) -> usize {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .map_or(default, |v| v.parse().expect("an integer"))
}

/// Uploads `files` one after another; returns each one's seconds.
async fn uploads(client: &reqwest::Client, base: &str, files: Vec<Vec<u8>>) -> Vec<f64> {
    let mut out = Vec::new();
    for f in files {
        let t0 = Instant::now();
        let r = client
            .post(format!("{base}/v1/materials"))
            .header("content-type", "application/octet-stream")
            .body(f)
            .send()
            .await
            .expect("upload");
        assert_eq!(r.status(), 201, "the upload was not stored");
        let _ = r.bytes().await;
        out.push(t0.elapsed().as_secs_f64());
    }
    out
}

/// A drip client: declare a whole MERL file, send 1 byte a second until answered, start over,
/// until `stop`. Counts the answers it got.
async fn drip(addr: String, stop: Arc<AtomicBool>, answered: Arc<AtomicUsize>) {
    let head = format!(
        "POST /v1/materials HTTP/1.1\r\nHost: x\r\nContent-Type: application/octet-stream\r\n\
         Content-Length: {}\r\n\r\n",
        facetfit::merl::FILE_BYTES
    );
    while !stop.load(Ordering::Relaxed) {
        let Ok(mut s) = TcpStream::connect(&addr).await else {
            return;
        };
        if s.write_all(head.as_bytes()).await.is_err() {
            continue;
        }
        let mut buf = [0u8; 4096];
        while !stop.load(Ordering::Relaxed) {
            tokio::select! {
                r = s.read(&mut buf) => {
                    if matches!(r, Ok(n) if n > 0) {
                        answered.fetch_add(1, Ordering::Relaxed);
                    }
                    break;
                }
                () = tokio::time::sleep(Duration::from_secs(1)) => {
                    if s.write_all(&[0u8]).await.is_err() {
                        break;
                    }
                }
            }
        }
    }
}

async fn gets(client: &reqwest::Client, base: &str, n: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        let t0 = Instant::now();
        let r = client
            .get(format!("{base}/healthz"))
            .send()
            .await
            .expect("healthz");
        assert_eq!(r.status(), 200);
        let _ = r.bytes().await;
        out.push(t0.elapsed().as_secs_f64());
    }
    out
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n_uploads = arg(&args, "--uploads", 10);
    let n_gets = arg(&args, "--gets", 2000);
    #[cfg(target_os = "linux")]
    {
        use rustix::process::{Resource, Rlimit, getrlimit, setrlimit};
        let l = getrlimit(Resource::Nofile);
        let _ = setrlimit(
            Resource::Nofile,
            Rlimit {
                current: l.maximum,
                maximum: l.maximum,
            },
        );
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let cfg = ServerConfig::new(dir.path());
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let addr = listener.local_addr().expect("addr").to_string();
    let base = format!("http://{addr}");
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(serve(listener, cfg, Arc::new(Engine), async move {
        let _ = stop_rx.await;
    }));
    let client = reqwest::Client::new();
    tokio::time::sleep(Duration::from_millis(300)).await;
    println!(
        "facetfit slow-client benchmark ({} cores), load average at start: {}",
        std::thread::available_parallelism().map_or(0, |n| n.get()),
        loadavg()
    );
    println!("| what | n | p50 ms | p99 ms | max ms |\n|---|---|---|---|---|");

    // 1. uploads alone, then beside 10 drips
    let base_file = ggx_file(0.2);
    let alone = uploads(
        &client,
        &base,
        (0..n_uploads).map(|k| variant(&base_file, k)).collect(),
    )
    .await;
    row("35 MB upload, alone", alone);
    let stop = Arc::new(AtomicBool::new(false));
    let answered = Arc::new(AtomicUsize::new(0));
    let drips: Vec<_> = (0..10)
        .map(|_| tokio::spawn(drip(addr.clone(), stop.clone(), answered.clone())))
        .collect();
    tokio::time::sleep(Duration::from_secs(1)).await;
    let t0 = Instant::now();
    let beside = uploads(
        &client,
        &base,
        (0..n_uploads)
            .map(|k| variant(&base_file, 1000 + k))
            .collect(),
    )
    .await;
    let took = t0.elapsed();
    row("35 MB upload, beside 10 drip clients", beside);
    // hold the drips until each was cut off at least once, so the table says they were live
    while answered.load(Ordering::Relaxed) < 10 && t0.elapsed() < Duration::from_secs(30) {
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    stop.store(true, Ordering::Relaxed);
    for d in drips {
        let _ = d.await;
    }
    // alone again: the first uploads of a run are the slowest (a cold data directory)
    let again = uploads(
        &client,
        &base,
        (0..n_uploads)
            .map(|k| variant(&base_file, 2000 + k))
            .collect(),
    )
    .await;
    row("35 MB upload, alone again after the drips", again);

    // 2. /healthz with no other connection, then with 2,000 idle keep-alive ones
    let alone = gets(&client, &base, n_gets).await;
    let mut idle = Vec::with_capacity(2000);
    for _ in 0..2000 {
        let mut s = TcpStream::connect(&addr).await.expect("connect");
        s.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
            .await
            .expect("write");
        let mut buf = [0u8; 1024];
        let n = s.read(&mut buf).await.expect("read");
        assert!(buf[..n].starts_with(b"HTTP/1.1 200"));
        idle.push(s);
    }
    let t1 = Instant::now();
    let with_idle = gets(&client, &base, n_gets).await;
    let healthz_took = t1.elapsed();
    // every idle connection is still open (the measurement ran within the keep-alive timeout)
    let mut open = 0;
    for s in &mut idle {
        let mut b = [0u8; 1];
        if tokio::time::timeout(Duration::from_millis(1), s.read(&mut b))
            .await
            .is_err()
        {
            open += 1;
        }
    }
    row("GET /healthz, no other connection", alone);
    row("GET /healthz, 2,000 idle connections open", with_idle);
    println!(
        "\nuploads beside the drips took {:.1} s in all; the drips were answered 408 {} times",
        took.as_secs_f64(),
        answered.load(Ordering::Relaxed)
    );
    println!(
        "{open} of 2000 idle connections still open after the {:.1} s of GETs",
        healthz_took.as_secs_f64()
    );
    println!("load average at end: {}", loadavg());
    drop(idle);
    let _ = stop_tx.send(());
    let _ = server.await;
}

/// The 1, 5 and 15 minute load averages (Linux), so a run says how busy the machine was.
fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg").map_or_else(
        |_| "unknown".into(),
        |s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "),
    )
}
