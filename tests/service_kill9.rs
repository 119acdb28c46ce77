//! Ten `kill -9` during one `paper` job, with the real binary on a real SQLite file: each
//! restart on the same data directory resumes the job with only the models not stored yet, the
//! crashes use no attempt and are counted as interruptions, every model is stored exactly once
//! and equals the same model of an uninterrupted run, and the database passes
//! `PRAGMA integrity_check`.
//!
//! The fit pool has one thread, so the four models run one after another (each a second or
//! so with the reduced population); the kill moments are drawn from a fixed seed, most of them
//! shorter than a model (they lose the model in progress) and some after a model is stored.

mod service_support;

use serde_json::{Value, json};
use service_support::*;
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::io::AsyncBufReadExt;

const KILLS: usize = 10;
/// Kills that wait for one more model to be stored first (the others may come at any time).
const AFTER_A_MODEL: usize = 3;
const MODELS: [&str; 4] = ["beckmann", "ggx", "low", "std"];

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

/// A running `facetfit serve` and every line it logged.
struct Server {
    child: tokio::process::Child,
    base: String,
    log: Arc<Mutex<Vec<String>>>,
}

async fn spawn_server(data: &std::path::Path) -> Server {
    let mut child = tokio::process::Command::new(env!("CARGO_BIN_EXE_facetfit"))
        .args(["serve", "--listen", "127.0.0.1:0", "--fit-threads", "1"])
        .env("FACETFIT_DATA_DIR", data)
        .env("RUST_LOG", "info")
        .env("NO_COLOR", "1")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .kill_on_drop(true)
        .spawn()
        .expect("the facetfit binary starts");
    let mut lines = tokio::io::BufReader::new(child.stderr.take().unwrap()).lines();
    let log = Arc::new(Mutex::new(Vec::new()));
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let line = tokio::time::timeout_at(deadline.into(), lines.next_line())
            .await
            .expect("the server serves within 30 s")
            .unwrap()
            .unwrap_or_else(|| panic!("the server exited: {:?}", log.lock().unwrap()));
        log.lock().unwrap().push(line.clone());
        if line.contains("facetfit serving")
            && let Some(rest) = line.split("addr=").nth(1)
        {
            let base = format!("http://{}", rest.split_whitespace().next().unwrap());
            let sink = log.clone();
            tokio::spawn(async move {
                while let Ok(Some(l)) = lines.next_line().await {
                    sink.lock().unwrap().push(l);
                }
            });
            return Server { child, base, log };
        }
    }
}

impl Server {
    async fn get(&self, path: &str) -> Value {
        reqwest::get(format!("{}{path}", self.base))
            .await
            .unwrap()
            .json()
            .await
            .unwrap()
    }

    async fn wait_job(&self, id: i64, timeout: Duration, pred: impl Fn(&Value) -> bool) -> Value {
        let t0 = Instant::now();
        loop {
            let j = self.get(&format!("/v1/jobs/{id}")).await;
            if pred(&j) {
                return j;
            }
            assert!(t0.elapsed() < timeout, "job {id} never got there: {j}");
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    }

    async fn fits(&self, sha: &str) -> Vec<Value> {
        self.get(&format!("/v1/fits?material={sha}&limit=100"))
            .await["items"]
            .as_array()
            .unwrap()
            .clone()
    }

    /// The model lists of the fits started so far (the server's "fit started" lines).
    fn fits_started(&self) -> Vec<Vec<String>> {
        self.log
            .lock()
            .unwrap()
            .iter()
            .filter(|l| l.contains("fit started"))
            .filter_map(|l| l.split("models=").nth(1))
            .map(|m| serde_json::from_str(m.split_whitespace().next().unwrap()).unwrap())
            .collect()
    }

    async fn kill(mut self) {
        self.child.start_kill().unwrap();
        self.child.wait().await.unwrap();
    }
}

/// What the database holds while no server runs: the job's (status, attempts, interruptions,
/// pending models) and the stored models.
async fn read_db(
    data: &std::path::Path,
    id: i64,
) -> ((String, i64, i64, Vec<String>), Vec<String>) {
    let opts = sqlx::sqlite::SqliteConnectOptions::new()
        .filename(data.join("facetfit.sqlite3"))
        .read_only(true);
    let pool = sqlx::SqlitePool::connect_with(opts).await.unwrap();
    let (status, attempts, interruptions, pending): (String, i64, i64, String) = sqlx::query_as(
        "SELECT status, attempts, interruptions, pending_models FROM jobs WHERE id = ?",
    )
    .bind(id)
    .fetch_one(&pool)
    .await
    .unwrap();
    let stored: Vec<String> = sqlx::query_scalar("SELECT model FROM fits ORDER BY model")
        .fetch_all(&pool)
        .await
        .unwrap();
    pool.close().await;
    let pending = serde_json::from_str(&pending).unwrap();
    ((status, attempts, interruptions, pending), stored)
}

fn request(sha: &str) -> Value {
    json!({
        "material": sha,
        "preset": "paper",
        "seed": 7,
        "options": {"population": 200, "generations": 8},
    })
}

/// Upload the material and post the request; returns the job id.
async fn submit(srv: &Server, file: &[u8]) -> i64 {
    let client = reqwest::Client::new();
    let r = client
        .post(format!("{}/v1/materials", srv.base))
        .header("content-type", "application/octet-stream")
        .body(file.to_vec())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 201);
    let r = client
        .post(format!("{}/v1/jobs", srv.base))
        .json(&request(&sha256_hex(file)))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 202);
    r.json::<Value>().await.unwrap()["id"].as_i64().unwrap()
}

/// model → what its fit computed (evaluations, ε, RMSE, parameters) in a fits table.
fn by_model(fits: &[Value]) -> BTreeMap<String, Value> {
    let fields = [
        "evaluations",
        "eps",
        "rmse",
        "rho",
        "specular",
        "ni",
        "sigma",
        "gamma",
        "b",
        "c",
    ];
    fits.iter()
        .map(|f| {
            let m = f["model"].as_str().unwrap().to_string();
            (
                m,
                fields
                    .iter()
                    .map(|k| (k.to_string(), f[*k].clone()))
                    .collect(),
            )
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ten_kill_9_during_a_paper_job_lose_no_finished_model_and_no_attempt() {
    let t_start = Instant::now();
    let file = ggx_merl(0.2);
    let sha = sha256_hex(&file);

    // the reference: the same request, uninterrupted, on a fresh data directory
    let reference_dir = tempfile::tempdir().unwrap();
    let srv = spawn_server(reference_dir.path()).await;
    let id = submit(&srv, &file).await;
    let done = srv
        .wait_job(id, Duration::from_secs(60), |j| j["status"] == "succeeded")
        .await;
    assert_eq!(
        (done["attempts"].as_i64(), done["interruptions"].as_i64()),
        (Some(1), Some(0))
    );
    let reference_fits = srv.fits(&sha).await;
    assert_eq!(reference_fits.len(), 4, "{reference_fits:?}");
    let reference = by_model(&reference_fits);
    // each model's own time in that run: a kill sooner than the shortest model left loses the
    // model in progress and stores nothing
    let wall: BTreeMap<String, f64> = reference_fits
        .iter()
        .map(|f| {
            (
                f["model"].as_str().unwrap().to_string(),
                f["wall_s"].as_f64().unwrap(),
            )
        })
        .collect();
    srv.kill().await;
    let walls: Vec<String> = reference_fits
        .iter()
        .map(|f| format!("{} {:.2} s", f["model"], f["wall_s"]))
        .collect();
    eprintln!("reference run: {:?}, models {walls:?}", t_start.elapsed());

    // the crashed run
    let data = tempfile::tempdir().unwrap();
    let mut rng = Rng(0x6b69_6c6c_2d39);
    let mut after_a_model = [false; KILLS];
    for _ in 0..AFTER_A_MODEL {
        loop {
            let k = (rng.next() % KILLS as u64) as usize;
            if !after_a_model[k] {
                after_a_model[k] = true;
                break;
            }
        }
    }
    let mut srv = spawn_server(data.path()).await;
    let id = submit(&srv, &file).await;
    // (the models stored when this server started, the models its fit ran)
    let mut lives: Vec<(Vec<String>, Vec<String>)> = Vec::new();
    let mut stored_before: Vec<String> = Vec::new();
    let mut hits = 0;
    let mut partial = 0;
    for (k, wait_for_model) in after_a_model.into_iter().enumerate() {
        // the moments are counted from the start of the fit (the job is claimed and running)
        let t0 = Instant::now();
        while srv.fits_started().is_empty() {
            assert!(t0.elapsed() < Duration::from_secs(30), "no fit started");
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
        let shortest_left = wall
            .iter()
            .filter(|(m, _)| !stored_before.contains(m))
            .map(|(_, w)| *w)
            .fold(f64::INFINITY, f64::min);
        // a kill after a model is stored needs two models left, so that one is still running
        if wait_for_model && MODELS.len() - stored_before.len() >= 2 {
            let t0 = Instant::now();
            while srv.fits(&sha).await.len() == stored_before.len() {
                assert!(
                    t0.elapsed() < Duration::from_secs(30),
                    "no model got stored"
                );
                tokio::time::sleep(Duration::from_millis(10)).await;
            }
            tokio::time::sleep(Duration::from_secs_f64(
                rng.uniform(0.0, 0.3) * shortest_left,
            ))
            .await;
        } else {
            tokio::time::sleep(Duration::from_secs_f64(
                rng.uniform(0.05, 0.5) * shortest_left,
            ))
            .await;
        }
        let started = srv.fits_started();
        srv.kill().await;
        assert_eq!(started.len(), 1, "one fit per life: {started:?}");
        lives.push((stored_before.clone(), started[0].clone()));

        let ((status, attempts, interruptions, pending), stored) = read_db(data.path(), id).await;
        eprintln!(
            "kill {k} at {:?}: {status}, attempts {attempts}, interruptions {interruptions}, \
             stored {stored:?}, pending {pending:?}",
            t_start.elapsed()
        );
        assert_eq!(
            interruptions, hits,
            "recovery has not run yet: the earlier crashes"
        );
        if status == "running" {
            hits += 1;
            assert_eq!(
                attempts, 1,
                "the crashed attempt is the only one counted so far"
            );
            if !stored.is_empty() {
                partial += 1;
            }
        }
        // what is stored and what is pending are the job's models, each in one of them
        let mut all = stored.clone();
        all.extend(pending.iter().cloned());
        all.sort();
        assert_eq!(all, MODELS, "stored {stored:?} + pending {pending:?}");
        stored_before = stored;
        srv = spawn_server(data.path()).await;
        if status == "succeeded" {
            break;
        }
    }
    let done = srv
        .wait_job(id, Duration::from_secs(60), |j| {
            j["status"] != "running" && j["status"] != "queued"
        })
        .await;
    let started = srv.fits_started();
    lives.push((
        stored_before.clone(),
        started.first().cloned().unwrap_or_default(),
    ));
    eprintln!("ended at {:?}: {done}", t_start.elapsed());
    assert_eq!(done["status"], "succeeded", "{done}");
    assert_eq!(done["attempts"], 1, "no crash used an attempt: {done}");
    assert_eq!(done["interruptions"], hits, "{done}");
    assert!(
        hits >= KILLS as i64 - 2,
        "most kills hit the running job: {hits}"
    );
    assert!(partial >= 1, "some kill came between two stored models");

    // each model stored exactly once, by this job, as in the uninterrupted run
    let fits = srv.fits(&sha).await;
    assert_eq!(fits.len(), 4, "{fits:?}");
    assert!(fits.iter().all(|f| f["job_id"] == id), "{fits:?}");
    assert_eq!(
        by_model(&fits),
        reference,
        "the same numbers as the uninterrupted run"
    );
    // no model finished before a crash was fitted again: each restart fitted only the rest
    for (k, (stored, ran)) in lives.iter().enumerate() {
        if ran.is_empty() {
            continue;
        }
        let mut expect: Vec<String> = MODELS
            .iter()
            .map(|m| m.to_string())
            .filter(|m| !stored.contains(m))
            .collect();
        expect.sort();
        let mut ran = ran.clone();
        ran.sort();
        assert_eq!(ran, expect, "life {k} (after {k} kills) fitted {ran:?}");
    }
    srv.kill().await;

    let pool = sqlx::SqlitePool::connect_with(
        sqlx::sqlite::SqliteConnectOptions::new().filename(data.path().join("facetfit.sqlite3")),
    )
    .await
    .unwrap();
    let check: Vec<String> = sqlx::query_scalar("PRAGMA integrity_check")
        .fetch_all(&pool)
        .await
        .unwrap();
    assert_eq!(check, ["ok"]);
    pool.close().await;
    eprintln!("total {:?}", t_start.elapsed());
}
