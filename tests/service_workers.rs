//! Worker machines on PostgreSQL, with the real binary and a real (throw-away) PostgreSQL: one
//! `serve --database-url` that fits nothing and two `facetfit worker` processes run 12 jobs,
//! and one worker is killed with `kill -9` in the middle of a fit. Every job succeeds exactly
//! once, no fit is stored twice, the other worker re-runs the killed job once its lease has
//! expired (an interruption, not an attempt), and the fits equal those of the same 12 jobs run
//! by a `serve` on SQLite, to the bit.

mod pg_support;
mod service_support;

use pg_support::PgCluster;
use serde_json::{Value, json};
use service_support::{ggx_merl, sha256_hex};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::io::AsyncBufReadExt;

const JOBS: u64 = 12;

/// A running `facetfit` process and every line it logged.
struct Proc {
    child: tokio::process::Child,
    log: Arc<Mutex<Vec<String>>>,
}

impl Proc {
    fn spawn(args: &[&str]) -> Self {
        let mut child = tokio::process::Command::new(env!("CARGO_BIN_EXE_facetfit"))
            .args(args)
            .env("RUST_LOG", "info")
            .env("NO_COLOR", "1")
            .env_remove("FACETFIT_DATABASE_URL")
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .kill_on_drop(true)
            .spawn()
            .expect("the facetfit binary starts");
        let mut lines = tokio::io::BufReader::new(child.stderr.take().unwrap()).lines();
        let log = Arc::new(Mutex::new(Vec::new()));
        let sink = log.clone();
        tokio::spawn(async move {
            while let Ok(Some(l)) = lines.next_line().await {
                sink.lock().unwrap().push(l);
            }
        });
        Proc { child, log }
    }

    /// Wait (at most `secs`) for a log line containing `needle`; returns it.
    async fn wait_line(&self, needle: &str, secs: u64) -> String {
        let t0 = Instant::now();
        loop {
            if let Some(l) = self.log.lock().unwrap().iter().find(|l| l.contains(needle)) {
                return l.clone();
            }
            assert!(
                t0.elapsed() < Duration::from_secs(secs),
                "no '{needle}' in {secs} s: {:?}",
                self.log.lock().unwrap()
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    /// The base URL of a `serve`.
    async fn base(&self) -> String {
        let line = self.wait_line("facetfit serving", 60).await;
        let rest = line.split("addr=").nth(1).unwrap();
        format!("http://{}", rest.split_whitespace().next().unwrap())
    }
}

fn request(sha: &str, seed: u64) -> Value {
    json!({
        "material": sha,
        "models": ["ggx"],
        "preset": "paper",
        "seed": seed,
        "options": {"population": 300, "generations": 10},
    })
}

/// Upload `file` and post the 12 jobs (seeds 1…12); returns (seed, job id).
async fn submit_all(base: &str, file: &[u8]) -> Vec<(u64, i64)> {
    let client = reqwest::Client::new();
    let r = client
        .post(format!("{base}/v1/materials"))
        .header("content-type", "application/octet-stream")
        .body(file.to_vec())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 201);
    let mut ids = Vec::new();
    for seed in 1..=JOBS {
        let r = client
            .post(format!("{base}/v1/jobs"))
            .json(&request(&sha256_hex(file), seed))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 202);
        ids.push((
            seed,
            r.json::<Value>().await.unwrap()["id"].as_i64().unwrap(),
        ));
    }
    ids
}

async fn get(base: &str, path: &str) -> Value {
    reqwest::get(format!("{base}{path}"))
        .await
        .unwrap()
        .json()
        .await
        .unwrap()
}

/// Wait for every job to end; returns them by id.
async fn wait_all(base: &str, ids: &[(u64, i64)]) -> BTreeMap<i64, Value> {
    let t0 = Instant::now();
    let mut done = BTreeMap::new();
    while done.len() < ids.len() {
        for (_, id) in ids {
            if done.contains_key(id) {
                continue;
            }
            let j = get(base, &format!("/v1/jobs/{id}")).await;
            if j["status"] != "queued" && j["status"] != "running" {
                done.insert(*id, j);
            }
        }
        assert!(
            t0.elapsed() < Duration::from_secs(600),
            "jobs still open after 600 s: {done:?}"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    done
}

/// seed → what its fit computed, from a fits table.
fn by_seed(fits: &Value) -> BTreeMap<u64, Value> {
    let fields = [
        "model",
        "rho",
        "specular",
        "ni",
        "sigma",
        "eps",
        "rmse",
        "n_pairs",
        "evaluations",
        "warnings",
        "options_key",
    ];
    fits["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            let computed: serde_json::Map<String, Value> = fields
                .iter()
                .map(|k| (k.to_string(), f[*k].clone()))
                .collect();
            (f["seed"].as_u64().unwrap(), Value::Object(computed))
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_workers_one_killed_mid_fit_run_every_job_once_as_sqlite_does() {
    let Some(cluster) = PgCluster::start() else {
        return;
    };
    let url = cluster.url();
    let file = ggx_merl(0.2);
    let sha = sha256_hex(&file);

    // PostgreSQL: a serve that fits nothing, two workers with a 2 s lease
    let cache = tempfile::tempdir().unwrap();
    let data = cache.path().to_str().unwrap();
    let serve = Proc::spawn(&[
        "serve",
        "--listen",
        "127.0.0.1:0",
        "--data-dir",
        data,
        "--database-url",
        &url,
    ]);
    let base = serve.base().await;
    serve.wait_line("no fits in this process", 5).await;
    let worker = |_: u8| {
        Proc::spawn(&[
            "worker",
            "--database-url",
            &url,
            "--threads",
            "1",
            "--lease",
            "2",
        ])
    };
    let mut doomed = worker(0);
    let survivor = worker(1);
    doomed.wait_line("facetfit worker: fitting", 60).await;
    survivor.wait_line("facetfit worker: fitting", 60).await;
    let ids = submit_all(&base, &file).await;

    // kill -9 the first worker in the middle of a fit: the job it holds then is the killed one
    doomed.wait_line("fit started", 120).await;
    let pid = doomed.child.id().unwrap();
    doomed.child.start_kill().unwrap();
    doomed.child.wait().await.unwrap();
    let db = sqlx::PgPool::connect(&url).await.unwrap();
    let held: Vec<i64> =
        sqlx::query_scalar("SELECT id FROM jobs WHERE status = 'running' AND lease_owner LIKE $1")
            .bind(format!("%:{pid}-%"))
            .fetch_all(&db)
            .await
            .unwrap();
    assert_eq!(
        held.len(),
        1,
        "the killed worker held one running job: {held:?}"
    );
    let killed = held[0];

    let done = wait_all(&base, &ids).await;
    for (id, j) in &done {
        assert_eq!(j["status"], "succeeded", "job {id}: {j}");
        assert_eq!(j["attempts"], 1, "job {id}: a death uses no attempt: {j}");
        let interruptions = if *id == killed { 1 } else { 0 };
        assert_eq!(j["interruptions"], interruptions, "job {id}: {j}");
    }
    // the survivor ran the killed job again after its lease expired; every other job ran once
    let runs = |p: &Proc, id: i64| {
        p.log
            .lock()
            .unwrap()
            .iter()
            .filter(|l| l.contains("fit started") && l.contains(&format!("{{id={id} ")))
            .count()
    };
    // (the kill comes as the doomed worker's fit runs; should its fit end first, it dies
    // between its next claim and that fit's start, still holding the job)
    let doomed_runs = runs(&doomed, killed);
    assert!(doomed_runs <= 1);
    assert_eq!(
        runs(&survivor, killed),
        1,
        "the survivor re-ran the killed job"
    );
    for (_, id) in &ids {
        if *id != killed {
            assert_eq!(
                runs(&doomed, *id) + runs(&survivor, *id),
                1,
                "job {id} ran once"
            );
        }
    }
    assert!(
        survivor
            .log
            .lock()
            .unwrap()
            .iter()
            .any(|l| l.contains("took over jobs whose lease expired")),
        "the takeover is logged"
    );
    let stored: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM fits")
        .fetch_one(&db)
        .await
        .unwrap();
    assert_eq!(stored, JOBS as i64);
    let pg_fits = get(&base, &format!("/v1/fits?material={sha}&limit=100")).await;
    assert_eq!(
        pg_fits["total"], JOBS,
        "one fit per job, none twice: {pg_fits}"
    );
    let mut jobs_of_fits: Vec<i64> = pg_fits["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["job_id"].as_i64().unwrap())
        .collect();
    jobs_of_fits.sort();
    let mut all: Vec<i64> = ids.iter().map(|(_, id)| *id).collect();
    all.sort();
    assert_eq!(jobs_of_fits, all);
    let pg = by_seed(&pg_fits);

    // SQLite: the same jobs on a serve of its own, one fit thread as the workers had
    let lite_dir = tempfile::tempdir().unwrap();
    let lite = Proc::spawn(&[
        "serve",
        "--listen",
        "127.0.0.1:0",
        "--data-dir",
        lite_dir.path().to_str().unwrap(),
        "--fit-threads",
        "1",
    ]);
    let lite_base = lite.base().await;
    let lite_ids = submit_all(&lite_base, &file).await;
    let lite_done = wait_all(&lite_base, &lite_ids).await;
    assert!(lite_done.values().all(|j| j["status"] == "succeeded"));
    let lite_fits = get(&lite_base, &format!("/v1/fits?material={sha}&limit=100")).await;
    let sqlite = by_seed(&lite_fits);
    assert_eq!(pg.len(), JOBS as usize);
    assert_eq!(
        pg, sqlite,
        "the same seeds give the same fits on both stores"
    );
}

/// `facetfit ARGS`; returns (success, stdout, stderr).
fn cli(args: &[&str]) -> (bool, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_facetfit"))
        .args(args)
        .env_remove("FACETFIT_DATABASE_URL")
        .output()
        .expect("the facetfit binary runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[tokio::test]
async fn tokens_live_in_the_shared_database_and_workers_need_one() {
    let Some(cluster) = PgCluster::start() else {
        return;
    };
    let url = cluster.url();
    let (ok, secret, err) = cli(&["token", "create", "--name", "lab", "--database-url", &url]);
    assert!(ok, "{err}");
    let (ok, listed, err) = cli(&["token", "list", "--database-url", &url]);
    assert!(ok, "{err}");
    assert!(listed.contains("lab"), "{listed}");
    // the secret is stored as its hash, in PostgreSQL
    let db = sqlx::PgPool::connect(&url).await.unwrap();
    let stored: String = sqlx::query_scalar("SELECT secret_sha256 FROM tokens WHERE name = 'lab'")
        .fetch_one(&db)
        .await
        .unwrap();
    assert_eq!(stored, sha256_hex(secret.trim().as_bytes()));

    let (ok, _, err) = cli(&["worker"]);
    assert!(!ok);
    assert!(err.contains("--database-url"), "{err}");
    let (ok, _, err) = cli(&["serve", "--workers", "2"]);
    assert!(!ok);
    assert!(err.contains("--database-url"), "{err}");
    let (ok, _, err) = cli(&["worker", "--database-url", &url, "--lease", "1"]);
    assert!(!ok);
    assert!(err.contains("--lease 1 is too short"), "{err}");
}
