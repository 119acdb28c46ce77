//! PostgreSQL queue benchmark (a measurement, not a test), on a throw-away cluster of its own
//! (the tests' `pg_support`: `initdb` and `pg_ctl` on a free loopback port, removed at the end):
//!
//! 1. claim rate: 200 empty jobs inserted through the store, then 1, 2 and 8 claimers (each a
//!    store of its own, as worker processes are) claim and complete until none is left;
//!    claims per second, median of 3 runs;
//! 2. `LISTEN/NOTIFY` wake-up latency: a listener waits on the store's wake-ups while another
//!    store inserts one queued job at a time; the time from the start of the insert to the
//!    wake-up (the commit happens inside it; the insert's own duration is shown beside), over
//!    100 inserts;
//! 3. `-- --load`: 50 clients with tokens (`--auth all`) for 60 s against the release binary's
//!    `serve --database-url --workers 1` on a database of its own, mixing uploads (Lambertian
//!    tables, 35 MB as every MERL file), job submissions and polls while real fits run: 5xx
//!    count and p50/p99 per route. It runs `target/release/facetfit`: build it first.
//!
//! `cargo run --release --example queue_bench [-- [--load] [--jobs N]]` (`--jobs`: jobs per claim
//! run, default 200). The load average at start and end
//! is printed: other work on the machine moves these numbers more than anything here.

#[path = "../tests/pg_support/mod.rs"]
mod pg_support;

use facetfit::store::{NewJob, Store};
use std::time::{Duration, Instant};

/// Jobs per claim run, unless `--jobs N` says otherwise.
const JOBS: usize = 200;
const WAKEUPS: usize = 100;

fn load() -> String {
    std::fs::read_to_string("/proc/loadavg").unwrap_or_default()
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn empty_job(sha: &str, n: usize) -> NewJob {
    let fit_key = format!("{{\"bench\":{n}}}");
    NewJob {
        material_sha256: sha.to_string(),
        options: fit_key.clone(),
        request_hash: format!("bench-{n}-{}", facetfit::store::now_ms()),
        fit_key,
        preset: "fast".into(),
        pending_models: vec!["ggx".into()],
        max_attempts: 3,
        owner: None,
        max_active_jobs: None,
    }
}

/// Insert `jobs` queued jobs, then claim and complete them with `claimers` stores; claims/s.
async fn claim_run(url: &str, sha: &str, claimers: usize, run: usize, jobs: usize) -> f64 {
    let store = Store::connect(url).await.expect("connect");
    for n in 0..jobs {
        store
            .insert_job(&empty_job(sha, run * jobs + n))
            .await
            .expect("insert");
    }
    let mut stores = Vec::new();
    for _ in 0..claimers {
        stores.push(Store::connect(url).await.expect("connect"));
    }
    let t0 = Instant::now();
    let mut set = tokio::task::JoinSet::new();
    for (k, s) in stores.into_iter().enumerate() {
        set.spawn(async move {
            let owner = format!("bench-{k}");
            let mut claimed = 0usize;
            while let Some(job) = s.claim_job(&owner, 30_000, 100).await.expect("claim") {
                s.complete_job(job.id, &owner, &[]).await.expect("complete");
                claimed += 1;
            }
            claimed
        });
    }
    let mut total = 0;
    while let Some(n) = set.join_next().await {
        total += n.expect("claimer");
    }
    let secs = t0.elapsed().as_secs_f64();
    assert_eq!(total, jobs, "every job claimed once");
    total as f64 / secs
}

async fn wakeup_latency(url: &str, sha: &str) -> (Vec<f64>, Vec<f64>) {
    let listener_store = Store::connect(url).await.expect("connect");
    let mut wakeups = listener_store
        .job_wakeups()
        .await
        .expect("listen")
        .expect("PostgreSQL wakes workers");
    let store = Store::connect(url).await.expect("connect");
    let (mut wake_ms, mut insert_ms) = (Vec::new(), Vec::new());
    for n in 0..WAKEUPS {
        let job = empty_job(sha, 1_000_000 + n);
        let t0 = Instant::now();
        let (row, _) = store.insert_job(&job).await.expect("insert");
        let inserted = t0.elapsed();
        loop {
            let id = tokio::time::timeout(Duration::from_secs(5), wakeups.next())
                .await
                .expect("a wake-up within 5 s")
                .expect("listen");
            if id == Some(row.id) {
                break;
            }
        }
        wake_ms.push(t0.elapsed().as_secs_f64() * 1e3);
        insert_ms.push(inserted.as_secs_f64() * 1e3);
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    wake_ms.sort_by(f64::total_cmp);
    insert_ms.sort_by(f64::total_cmp);
    (wake_ms, insert_ms)
}

#[tokio::main]
async fn main() {
    let args: Vec<String> = std::env::args().collect();
    let with_load = args.iter().any(|a| a == "--load");
    let jobs = args
        .iter()
        .position(|a| a == "--jobs")
        .and_then(|k| args.get(k + 1))
        .map(|n| n.parse::<usize>().expect("--jobs takes a number"))
        .unwrap_or(JOBS);
    println!("load average at start: {}", load().trim());
    let cluster = pg_support::PgCluster::start().expect("PostgreSQL is installed");
    let url = cluster.url();
    let store = Store::connect(&url).await.expect("connect");
    let sha = "0".repeat(64);
    store
        .insert_material(&sha, Some("bench"), 0, None)
        .await
        .expect("material");

    println!("\n## claim rate, {jobs} empty jobs, claim + complete");
    println!("| claimers | runs (claims/s) | median |");
    println!("|---|---|---|");
    let mut run = 0;
    for claimers in [1, 2, 8] {
        let mut rates = Vec::new();
        for _ in 0..3 {
            rates.push(claim_run(&url, &sha, claimers, run, jobs).await);
            run += 1;
        }
        let shown: Vec<String> = rates.iter().map(|r| format!("{r:.0}")).collect();
        rates.sort_by(f64::total_cmp);
        println!("| {claimers} | {} | {:.0} |", shown.join(", "), rates[1]);
    }

    let (wake, insert) = wakeup_latency(&url, &sha).await;
    println!("\n## LISTEN/NOTIFY wake-up, {WAKEUPS} inserts, ms");
    println!("| | p50 | p99 | max |");
    println!("|---|---|---|---|");
    for (what, v) in [
        ("insert start → wake-up", &wake),
        ("insert (incl. commit)", &insert),
    ] {
        println!(
            "| {what} | {:.2} | {:.2} | {:.2} |",
            quantile(v, 0.5),
            quantile(v, 0.99),
            v[v.len() - 1]
        );
    }
    if with_load {
        // a database of its own, so the empty jobs above are not in its queue
        load_bench(&cluster.create_database("load")).await;
    }
    println!("\nload average at end: {}", load().trim());
}

/// splitmix64, for the clients' mix.
struct Rng(u64);

impl Rng {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

const CLIENTS: usize = 50;
const LOAD_SECS: u64 = 60;
const MATERIALS: usize = 10;

/// A MERL file of a Lambertian material of albedo `rho` (grey).
fn lambertian(rho: f64) -> Vec<u8> {
    let f = rho / std::f64::consts::PI;
    facetfit::merl::Merl::from_fn(|_, _| [f, f, f], &Default::default())
        .expect("a Lambertian table is valid")
        .to_bytes()
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    hex::encode(sha2::Sha256::digest(bytes))
}

/// 50 token-holding clients for 60 s against `serve --database-url --workers 1 --auth all`.
async fn load_bench(url: &str) {
    let bin = std::env::current_exe()
        .expect("own path")
        .parent()
        .and_then(|p| p.parent())
        .expect("target/<profile>/examples")
        .join("facetfit");
    let data = tempfile::tempdir().expect("tempdir");
    let mut secrets = Vec::new();
    for k in 0..CLIENTS {
        let out = std::process::Command::new(&bin)
            .args([
                "token",
                "create",
                "--name",
                &format!("client{k}"),
                "--database-url",
                url,
            ])
            .output()
            .expect("facetfit token create");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        secrets.push(String::from_utf8_lossy(&out.stdout).trim().to_string());
    }
    let mut serve = std::process::Command::new(&bin)
        .args([
            "serve",
            "--listen",
            "127.0.0.1:0",
            "--auth",
            "all",
            "--workers",
            "1",
        ])
        .args(["--database-url", url, "--data-dir"])
        .arg(data.path())
        .env("NO_COLOR", "1")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("facetfit serve");
    let stderr = serve.stderr.take().expect("piped");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        use std::io::BufRead;
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            if let Some(rest) = line
                .split("addr=")
                .nth(1)
                .filter(|_| line.contains("facetfit serving"))
            {
                let _ = tx.send(rest.split_whitespace().next().unwrap_or("").to_string());
            }
        }
    });
    let addr = rx
        .recv_timeout(Duration::from_secs(60))
        .expect("serve starts");
    let base = format!("http://{addr}");
    let files: Vec<Vec<u8>> = (0..MATERIALS)
        .map(|i| lambertian(0.1 + 0.08 * i as f64))
        .collect();
    let shas: Vec<String> = files.iter().map(|f| sha256_hex(f)).collect();
    let http = reqwest::Client::new();
    for (i, f) in files.iter().enumerate() {
        let r = http
            .post(format!("{base}/v1/materials"))
            .bearer_auth(&secrets[i])
            .body(f.clone())
            .send()
            .await
            .expect("upload");
        assert!(r.status().is_success(), "{}", r.status());
    }
    let files = std::sync::Arc::new(files);
    let shas = std::sync::Arc::new(shas);
    let load0 = load();
    let t_end = Instant::now() + Duration::from_secs(LOAD_SECS);
    let mut set = tokio::task::JoinSet::new();
    for (k, secret) in secrets.into_iter().enumerate() {
        let (base, files, shas, http) = (base.clone(), files.clone(), shas.clone(), http.clone());
        set.spawn(async move {
            let mut rng = Rng(k as u64 + 1);
            let mut seen = Vec::new();
            let mut last_job: Option<i64> = None;
            let mut seed = (k as u64) << 32;
            while Instant::now() < t_end {
                let r = rng.unit();
                let m = (rng.unit() * MATERIALS as f64) as usize % MATERIALS;
                let t0 = Instant::now();
                let (route, resp) = if r < 0.02 {
                    let req = http
                        .post(format!("{base}/v1/materials"))
                        .body(files[m].clone());
                    ("POST /v1/materials", req.bearer_auth(&secret).send().await)
                } else if r < 0.07 {
                    seed += 1;
                    let body = serde_json::json!({
                        "material": shas[m], "models": ["ggx"], "preset": "fast", "seed": seed,
                        "options": {"population": 60, "generations": 8},
                    });
                    let req = http.post(format!("{base}/v1/jobs")).json(&body);
                    ("POST /v1/jobs", req.bearer_auth(&secret).send().await)
                } else if let (Some(id), true) = (last_job, r < 0.7) {
                    let req = http.get(format!("{base}/v1/jobs/{id}"));
                    ("GET /v1/jobs/{id}", req.bearer_auth(&secret).send().await)
                } else {
                    let req = http.get(format!("{base}/v1/fits?material={}&limit=20", shas[m]));
                    ("GET /v1/fits", req.bearer_auth(&secret).send().await)
                };
                let status = match resp {
                    Ok(resp) => {
                        let status = resp.status().as_u16();
                        let body = resp.bytes().await.unwrap_or_default();
                        if route == "POST /v1/jobs" && status == 202 {
                            last_job = serde_json::from_slice::<serde_json::Value>(&body)
                                .ok()
                                .and_then(|j| j["id"].as_i64());
                        }
                        status
                    }
                    Err(_) => 0,
                };
                seen.push((route, status, t0.elapsed().as_secs_f64() * 1e3));
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
            seen
        });
    }
    let mut by_route: std::collections::BTreeMap<&str, Vec<(u16, f64)>> = Default::default();
    while let Some(seen) = set.join_next().await {
        for (route, status, ms) in seen.expect("client") {
            by_route.entry(route).or_default().push((status, ms));
        }
    }
    let load1 = load();
    let store = Store::connect(url).await.expect("connect");
    let counts = store.job_counts().await.expect("job counts");
    let _ = serve.kill();
    let _ = serve.wait();
    println!("\n## {CLIENTS} clients with tokens (--auth all) for {LOAD_SECS} s, ms");
    println!(
        "load average before: {}, after: {}",
        load0.trim(),
        load1.trim()
    );
    println!("jobs at the end: {counts:?}");
    println!("| route | requests | 2xx | 429 | other 4xx | 5xx | no answer | p50 | p99 |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for (route, v) in &by_route {
        let count = |f: &dyn Fn(u16) -> bool| v.iter().filter(|(s, _)| f(*s)).count();
        let mut ms: Vec<f64> = v.iter().map(|(_, ms)| *ms).collect();
        ms.sort_by(f64::total_cmp);
        println!(
            "| `{route}` | {} | {} | {} | {} | {} | {} | {:.1} | {:.1} |",
            v.len(),
            count(&|s| (200..300).contains(&s)),
            count(&|s| s == 429),
            count(&|s| (400..500).contains(&s) && s != 429),
            count(&|s| s >= 500),
            count(&|s| s == 0),
            quantile(&ms, 0.5),
            quantile(&ms, 0.99)
        );
    }
}
