//! The fault loop, with the real binary on both stores: a client keeps uploading distinct
//! materials and submitting jobs while the process that serves and fits is killed with
//! `kill -9` twenty times at random moments (a seeded schedule) and restarted each time — one
//! `serve` on a SQLite data directory, and one `serve --database-url --workers 1` on a
//! throw-away PostgreSQL.
//!
//! A request answered with a success status (200, 201, 202) is acknowledged. After a last
//! restart and the queue drained: every acknowledged upload is stored with its exact bytes (the
//! sha256 of the stored object is its name), every acknowledged job succeeded and stored its one
//! fit, no (material, model, fit key) is stored twice, and the SQLite file passes
//! `PRAGMA integrity_check`.

mod pg_support;
mod service_support;

use pg_support::PgCluster;
use serde_json::{Value, json};
use service_support::{lambertian_merl, sha256_hex};
use sha2::{Digest, Sha256};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::io::AsyncBufReadExt;

const KILLS: usize = 20;
/// Distinct materials the client uploads (35 MB each).
const MATERIALS: usize = 5;
/// Jobs the client gets acknowledged at most, so the queue drains soon after the last kill.
const MAX_JOBS: usize = 60;

/// splitmix64: the kill schedule's deterministic random numbers.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A running `facetfit serve` and its base URL.
struct Server {
    child: tokio::process::Child,
    base: String,
}

async fn spawn_server(args: &[String]) -> Server {
    let mut child = tokio::process::Command::new(env!("CARGO_BIN_EXE_facetfit"))
        .args(args)
        .env("RUST_LOG", "info")
        .env("NO_COLOR", "1")
        .env_remove("FACETFIT_DATABASE_URL")
        .env_remove("FACETFIT_DATA_DIR")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .kill_on_drop(true)
        .spawn()
        .expect("the facetfit binary starts");
    let mut lines = tokio::io::BufReader::new(child.stderr.take().unwrap()).lines();
    let mut log = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let line = tokio::time::timeout_at(deadline.into(), lines.next_line())
            .await
            .expect("the server serves within 30 s")
            .unwrap()
            .unwrap_or_else(|| panic!("the server exited: {log:?}"));
        log.push(line.clone());
        if line.contains("facetfit serving")
            && let Some(rest) = line.split("addr=").nth(1)
        {
            let base = format!("http://{}", rest.split_whitespace().next().unwrap());
            // keep draining stderr so the server never blocks on a full pipe
            tokio::spawn(async move { while let Ok(Some(_)) = lines.next_line().await {} });
            return Server { child, base };
        }
    }
}

impl Server {
    async fn kill(mut self) {
        self.child.start_kill().unwrap();
        self.child.wait().await.unwrap();
    }
}

/// What the client got acknowledged.
#[derive(Default)]
struct Acked {
    /// sha256 of each acknowledged upload.
    uploads: BTreeSet<String>,
    /// job id → (material, seed).
    jobs: BTreeMap<i64, (String, u64)>,
    /// Requests that got no answer or an error status (during kills).
    failed: usize,
}

fn request(sha: &str, seed: u64) -> Value {
    json!({
        "material": sha,
        "models": ["ggx"],
        "preset": "fast",
        "seed": seed,
        "options": {
            "population": 60,
            "generations": 8,
        },
    })
}

/// The client: uploads the materials (each until acknowledged) and posts jobs with fresh seeds
/// on acknowledged materials, against whichever server runs now, until `stop`.
async fn client(
    files: Arc<Vec<Vec<u8>>>,
    base: Arc<Mutex<Option<String>>>,
    acked: Arc<Mutex<Acked>>,
    stop: Arc<AtomicBool>,
) {
    let http = reqwest::Client::builder()
        .timeout(Duration::from_secs(20))
        .build()
        .unwrap();
    let mut seed = 0u64;
    let mut turn = 0usize;
    while !stop.load(Ordering::SeqCst) {
        let Some(b) = base.lock().unwrap().clone() else {
            tokio::time::sleep(Duration::from_millis(20)).await;
            continue;
        };
        turn += 1;
        let shas: Vec<String> = acked.lock().unwrap().uploads.iter().cloned().collect();
        let upload_next = files
            .iter()
            .find(|f| !shas.contains(&sha256_hex(f)))
            .filter(|_| turn.is_multiple_of(3) || shas.is_empty());
        let ok = if let Some(file) = upload_next {
            let r = http
                .post(format!("{b}/v1/materials"))
                .header("content-type", "application/octet-stream")
                .body(file.clone())
                .send()
                .await;
            match r {
                Ok(r) if r.status() == 200 || r.status() == 201 => {
                    acked.lock().unwrap().uploads.insert(sha256_hex(file));
                    true
                }
                _ => false,
            }
        } else if acked.lock().unwrap().jobs.len() < MAX_JOBS && !shas.is_empty() {
            seed += 1;
            let sha = shas[seed as usize % shas.len()].clone();
            let r = http
                .post(format!("{b}/v1/jobs"))
                .json(&request(&sha, seed))
                .send()
                .await;
            let id = match r {
                Ok(r) if [200, 201, 202].contains(&r.status().as_u16()) => {
                    r.json::<Value>().await.ok().and_then(|j| j["id"].as_i64())
                }
                _ => None,
            };
            if let Some(id) = id {
                acked.lock().unwrap().jobs.insert(id, (sha, seed));
            }
            id.is_some()
        } else {
            true
        };
        if !ok {
            acked.lock().unwrap().failed += 1;
        }
        tokio::time::sleep(Duration::from_millis(150)).await;
    }
}

/// A stored fit's (material, model, fit key, job id).
type StoredFit = (String, String, String, Option<i64>);

/// How the test reads what a store holds, once no server runs.
enum Store<'a> {
    Sqlite(&'a Path),
    Postgres(&'a str),
}

/// One fault loop: the server of `args` killed `KILLS` times under the client; then the checks.
async fn fault_loop(args: Vec<String>, store: Store<'_>, rng_seed: u64) {
    let t0 = Instant::now();
    let files: Arc<Vec<Vec<u8>>> = Arc::new(
        (0..MATERIALS)
            .map(|i| lambertian_merl([0.1 + 0.1 * i as f64, 0.2, 0.3]))
            .collect(),
    );
    let base = Arc::new(Mutex::new(None));
    let acked = Arc::new(Mutex::new(Acked::default()));
    let stop = Arc::new(AtomicBool::new(false));
    let client = tokio::spawn(client(
        files.clone(),
        base.clone(),
        acked.clone(),
        stop.clone(),
    ));
    let mut rng = Rng(rng_seed);
    for _ in 0..KILLS {
        let srv = spawn_server(&args).await;
        *base.lock().unwrap() = Some(srv.base.clone());
        tokio::time::sleep(Duration::from_secs_f64(rng.uniform(0.05, 1.5))).await;
        srv.kill().await;
        *base.lock().unwrap() = None;
    }
    stop.store(true, Ordering::SeqCst);
    client.await.unwrap();
    let (uploads, jobs, failed) = {
        let a = acked.lock().unwrap();
        (a.uploads.clone(), a.jobs.clone(), a.failed)
    };
    eprintln!(
        "{KILLS} kills in {:?}: {} uploads and {} jobs acknowledged, {failed} requests failed",
        t0.elapsed(),
        uploads.len(),
        jobs.len()
    );
    assert!(
        !uploads.is_empty() && !jobs.is_empty(),
        "the client got work acknowledged"
    );
    assert!(failed > 0, "some kill came during a request");

    // the last life: the queue drains
    let srv = spawn_server(&args).await;
    let http = reqwest::Client::new();
    let drain = Instant::now();
    let mut ended: BTreeMap<i64, Value> = BTreeMap::new();
    while ended.len() < jobs.len() {
        for id in jobs.keys() {
            if ended.contains_key(id) {
                continue;
            }
            let j: Value = http
                .get(format!("{}/v1/jobs/{id}", srv.base))
                .send()
                .await
                .unwrap()
                .json()
                .await
                .unwrap();
            if j["status"] != "queued" && j["status"] != "running" {
                ended.insert(*id, j);
            }
        }
        assert!(
            drain.elapsed() < Duration::from_secs(90),
            "jobs still open after 90 s: {} of {} ended",
            ended.len(),
            jobs.len()
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    eprintln!("drained in {:?}", drain.elapsed());
    let mut interrupted = 0;
    for (id, j) in &ended {
        assert_eq!(j["status"], "succeeded", "job {id}: {j}");
        assert_eq!(j["attempts"], 1, "job {id}: a kill uses no attempt: {j}");
        interrupted += (j["interruptions"].as_i64().unwrap() > 0) as usize;
        assert_eq!(j["material"], jobs[id].0, "job {id}: {j}");
    }
    eprintln!("{interrupted} jobs were interrupted by a kill and resumed");
    assert!(interrupted > 0, "some kill came during a fit");
    for sha in &uploads {
        let r = http
            .get(format!("{}/v1/materials/{sha}", srv.base))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 200, "material {sha}");
        let m: Value = r.json().await.unwrap();
        assert_eq!(m["bytes"], service_support::MERL_BYTES, "{m}");
    }
    srv.kill().await;

    // what the store holds: (material, model, fit key, job id) of every fit, and the bytes
    let (fits, objects): (Vec<StoredFit>, BTreeMap<String, String>) = match store {
        Store::Sqlite(data) => {
            let opts = sqlx::sqlite::SqliteConnectOptions::new()
                .filename(data.join("facetfit.sqlite3"))
                .read_only(true);
            let pool = sqlx::SqlitePool::connect_with(opts).await.unwrap();
            let check: Vec<String> = sqlx::query_scalar("PRAGMA integrity_check")
                .fetch_all(&pool)
                .await
                .unwrap();
            assert_eq!(check, ["ok"], "the SQLite file is intact");
            let fits = sqlx::query_as("SELECT material_sha256, model, fit_key, job_id FROM fits")
                .fetch_all(&pool)
                .await
                .unwrap();
            pool.close().await;
            let objects = uploads
                .iter()
                .map(|sha| {
                    let bytes = std::fs::read(data.join("objects").join(&sha[..2]).join(&sha[2..]))
                        .unwrap_or_else(|e| panic!("object {sha}: {e}"));
                    (sha.clone(), hex::encode(Sha256::digest(&bytes)))
                })
                .collect();
            (fits, objects)
        }
        Store::Postgres(url) => {
            let pool = sqlx::PgPool::connect(url).await.unwrap();
            let fits = sqlx::query_as("SELECT material_sha256, model, fit_key, job_id FROM fits")
                .fetch_all(&pool)
                .await
                .unwrap();
            let mut objects = BTreeMap::new();
            for sha in &uploads {
                let bytes: Vec<u8> =
                    sqlx::query_scalar("SELECT data FROM objects WHERE sha256 = $1")
                        .bind(sha)
                        .fetch_one(&pool)
                        .await
                        .unwrap_or_else(|e| panic!("object {sha}: {e}"));
                objects.insert(sha.clone(), hex::encode(Sha256::digest(&bytes)));
            }
            pool.close().await;
            (fits, objects)
        }
    };
    for (sha, stored) in &objects {
        assert_eq!(stored, sha, "the stored bytes of {sha} hash to their name");
    }
    let mut keys = BTreeSet::new();
    for (sha, model, key, _) in &fits {
        assert!(
            keys.insert((sha.clone(), model.clone(), key.clone())),
            "({sha}, {model}, {key}) stored twice"
        );
    }
    for id in jobs.keys() {
        let of_job: Vec<_> = fits.iter().filter(|f| f.3 == Some(*id)).collect();
        assert_eq!(of_job.len(), 1, "job {id} stored one ggx fit: {of_job:?}");
        assert_eq!(of_job[0].0, jobs[id].0);
        assert_eq!(of_job[0].1, "ggx");
    }
    eprintln!("total {:?}", t0.elapsed());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn twenty_kill_9_on_sqlite_lose_no_upload_and_no_fit() {
    let data = tempfile::tempdir().unwrap();
    let args: Vec<String> = [
        "serve",
        "--listen",
        "127.0.0.1:0",
        "--fit-threads",
        "1",
        "--data-dir",
        data.path().to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec();
    fault_loop(args, Store::Sqlite(data.path()), 16).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn twenty_kill_9_on_postgres_lose_no_upload_and_no_fit() {
    let Some(cluster) = PgCluster::start() else {
        return;
    };
    let url = cluster.url();
    let cache = tempfile::tempdir().unwrap();
    let args: Vec<String> = [
        "serve",
        "--listen",
        "127.0.0.1:0",
        "--fit-threads",
        "1",
        "--data-dir",
        cache.path().to_str().unwrap(),
        "--database-url",
        &url,
        "--workers",
        "1",
        "--lease",
        "2",
    ]
    .map(String::from)
    .to_vec();
    fault_loop(args, Store::Postgres(&url), 61).await;
}
