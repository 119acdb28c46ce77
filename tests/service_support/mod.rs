//! Shared helpers of the service integration tests: MERL files written byte by byte, a server
//! started in-process on port 0 over a tempdir data directory, a fitter with a chosen duration
//! for the queue's own behaviour (progress, cancel, shutdown), request shorthands, and the
//! three-fit table the read-side tests share.
#![allow(dead_code)]

use facetfit::api::{ServerConfig, serve};
use facetfit::brdf::{ModelKind, ModelParams};
use facetfit::fit::{FitError, FitOptions, ModelFit, Progress};
use facetfit::jobs::Fitter;
use facetfit::merl::{Merl, SynthOptions, Vec3};
use sha2::{Digest, Sha256};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};
use tokio::io::AsyncBufReadExt;

/// Bytes of a MERL file.
pub const MERL_BYTES: usize = facetfit::merl::FILE_BYTES;

/// A MERL file of a Lambertian material with albedo `rho`, written by the project's MERL
/// writer (f = ρ/π in every cell above the horizon).
pub fn lambertian_merl(rho: [f64; 3]) -> Vec<u8> {
    let pi = std::f64::consts::PI;
    let f = move |_i: Vec3, _o: Vec3| [rho[0] / pi, rho[1] / pi, rho[2] / pi];
    Merl::from_fn(f, &SynthOptions::default())
        .expect("a Lambertian table is valid")
        .to_bytes()
}

/// A MERL file of a GGX Cook–Torrance material, written by the project's writer.
pub fn ggx_merl(sigma: f64) -> Vec<u8> {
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
        .expect("a GGX table is valid")
        .to_bytes()
}

/// sha256 hex of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex::encode(Sha256::digest(bytes))
}

/// A fitter for the queue's behaviour: `5 + seed` generations of `gen_ms` each per model,
/// reporting progress every generation, handing each model over as it finishes and honouring
/// the cancel flag between generations. Its result is a Lambertian fit read straight off the first cell of each channel, so a test can
/// check the stored numbers against the file it wrote.
pub struct PacedFitter {
    pub gen_ms: u64,
    pub calls: AtomicUsize,
    /// Fail the first `fail_first` calls with this message.
    pub fail_first: usize,
    /// Keep every thread of the fit pool busy during each generation instead of sleeping, as
    /// a real fit does.
    pub burn: bool,
    /// The models of each call, in call order.
    pub asked: std::sync::Mutex<Vec<Vec<ModelKind>>>,
}

impl PacedFitter {
    pub fn new(gen_ms: u64) -> Self {
        Self {
            gen_ms,
            calls: AtomicUsize::new(0),
            fail_first: 0,
            burn: false,
            asked: Default::default(),
        }
    }
}

impl Fitter for PacedFitter {
    fn fit(
        &self,
        material: &[u8],
        opts: &FitOptions,
        progress: &(dyn Fn(&Progress) + Sync),
        finished: &(dyn Fn(&ModelFit) + Sync),
        cancel: &AtomicBool,
    ) -> Result<Vec<ModelFit>, FitError> {
        let call = self.calls.fetch_add(1, Ordering::SeqCst);
        if let Ok(mut asked) = self.asked.lock() {
            asked.push(opts.models.clone());
        }
        if call < self.fail_first {
            return Err(FitError::NotFittable(format!(
                "induced failure {}",
                call + 1
            )));
        }
        let merl = Merl::from_bytes(material).map_err(|e| FitError::NotFittable(e.to_string()))?;
        let v = merl
            .cell_value(0)
            .ok_or_else(|| FitError::NotFittable("cell 0 is invalid".into()))?;
        let pi = std::f64::consts::PI;
        let rho = [v[0] * pi, v[1] * pi, v[2] * pi];
        let mut fits = Vec::new();
        for &model in &opts.models {
            let t0 = Instant::now();
            let gens = 5 + opts.seed as u32;
            for g in 0..gens {
                if cancel.load(Ordering::Relaxed) {
                    return Err(FitError::Cancelled);
                }
                if self.burn {
                    let until = Instant::now() + Duration::from_millis(self.gen_ms);
                    rayon::broadcast(|_| {
                        let mut x = 1.0f64;
                        while Instant::now() < until {
                            for _ in 0..1000 {
                                x = (x * 1.000_001).sqrt() + 1.0;
                            }
                        }
                        std::hint::black_box(x);
                    });
                } else {
                    std::thread::sleep(Duration::from_millis(self.gen_ms));
                }
                progress(&Progress {
                    model,
                    channel: 0,
                    generation: g + 1,
                    evaluations: u64::from(g + 1) * 100,
                    best_eps: 1.0 / f64::from(g + 2),
                });
            }
            let low = model == ModelKind::Low;
            let fit = ModelFit {
                params: ModelParams {
                    model,
                    rho,
                    ks: (!low).then_some([0.0; 3]),
                    a: low.then_some([0.0; 3]),
                    ni: Some(1.5),
                    eta: None,
                    kappa: None,
                    sigma: (!low).then_some(0.1),
                    gamma: match model {
                        ModelKind::Std => Some(3.0),
                        ModelKind::Ggx => Some(2.0),
                        _ => None,
                    },
                    b: low.then_some(1.0),
                    c: low.then_some(0.5),
                },
                eps: 0.01,
                rmse: 0.02,
                n_pairs: 49_160,
                wall_s: t0.elapsed().as_secs_f64(),
                evaluations: u64::from(gens) * 100,
                warnings: vec![],
                options: FitOptions {
                    models: vec![model],
                    ..opts.clone()
                },
            };
            finished(&fit);
            fits.push(fit);
        }
        Ok(fits)
    }
}

/// The albedo of the material of [`TestServer::three_fits`].
pub const TABLE_RHO: [f64; 3] = [0.5, 0.25, 0.125];

/// A server running in this process.
pub struct TestServer {
    pub base: String,
    pub client: reqwest::Client,
    pub dir: Arc<tempfile::TempDir>,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    handle: tokio::task::JoinHandle<Result<(), facetfit::api::ServeError>>,
}

/// Test-speed queue settings: fast heartbeats and polls.
pub fn fast_config(dir: &std::path::Path) -> ServerConfig {
    let mut cfg = ServerConfig::new(dir);
    cfg.jobs.heartbeat = Duration::from_millis(200);
    cfg.jobs.poll = Duration::from_millis(50);
    cfg.jobs.retry_delay = Duration::from_millis(100);
    cfg.jobs.fit_threads = 2;
    cfg.sse_poll = Duration::from_millis(50);
    cfg
}

impl TestServer {
    /// Start a server on 127.0.0.1:0 over `dir` (a fresh tempdir when `None`).
    pub async fn start(
        fitter: Arc<dyn Fitter>,
        dir: Option<Arc<tempfile::TempDir>>,
        tweak: impl FnOnce(&mut ServerConfig),
    ) -> TestServer {
        let dir = dir.unwrap_or_else(|| Arc::new(tempfile::tempdir().unwrap()));
        let mut cfg = fast_config(dir.path());
        tweak(&mut cfg);
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = listener.local_addr().unwrap();
        let (tx, rx) = tokio::sync::oneshot::channel::<()>();
        let handle = tokio::spawn(serve(listener, cfg, fitter, async move {
            let _ = rx.await;
        }));
        let base = format!("http://{addr}");
        let client = reqwest::Client::new();
        // wait until it answers
        for _ in 0..100 {
            if let Ok(r) = client.get(format!("{base}/healthz")).send().await
                && r.status() == 200
            {
                break;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        TestServer {
            base,
            client,
            dir,
            stop: Some(tx),
            handle,
        }
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{}", self.base, path)
    }

    /// Ask the server to stop and wait for it; returns how long it took.
    pub async fn stop(mut self) -> Duration {
        let t0 = Instant::now();
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
        let r = tokio::time::timeout(Duration::from_secs(20), &mut self.handle)
            .await
            .expect("server did not stop within 20 s")
            .expect("server task panicked");
        r.expect("server returned an error");
        t0.elapsed()
    }

    pub async fn upload(&self, bytes: Vec<u8>) -> reqwest::Response {
        self.client
            .post(self.url("/v1/materials"))
            .header("content-type", "application/octet-stream")
            .body(bytes)
            .send()
            .await
            .unwrap()
    }

    pub async fn post_job(&self, body: serde_json::Value) -> reqwest::Response {
        self.client
            .post(self.url("/v1/jobs"))
            .json(&body)
            .send()
            .await
            .unwrap()
    }

    pub async fn get(&self, path: &str) -> reqwest::Response {
        self.client.get(self.url(path)).send().await.unwrap()
    }

    pub async fn delete(&self, path: &str) -> reqwest::Response {
        self.client.delete(self.url(path)).send().await.unwrap()
    }

    pub async fn get_text(&self, path: &str) -> String {
        let r = self.client.get(self.url(path)).send().await.unwrap();
        r.text().await.unwrap()
    }

    /// Upload a Lambertian material with albedo `rho` (asserting it is new); returns its id.
    pub async fn upload_lambertian(&self, rho: [f64; 3]) -> String {
        let bytes = lambertian_merl(rho);
        let sha = sha256_hex(&bytes);
        assert_eq!(self.upload(bytes).await.status(), 201);
        sha
    }

    /// Post a job request and return the job's JSON (whatever the status code).
    pub async fn post_job_json(&self, body: serde_json::Value) -> serde_json::Value {
        self.post_job(body).await.json().await.unwrap()
    }

    /// Post a job request and wait until the job has succeeded; returns its final JSON.
    pub async fn fit_to_success(&self, body: serde_json::Value) -> serde_json::Value {
        let job = self.post_job_json(body).await;
        let id = job["id"].as_i64().expect("a job id");
        self.wait_job(id, Duration::from_secs(20), |j| j["status"] == "succeeded")
            .await
    }

    /// The three-fit table most read-side tests look at: the Lambertian material
    /// [`TABLE_RHO`] with a `ggx` job, then a `std, ggx, low` job (which fits only `std` and
    /// `low`), then a `low, std` job (succeeded at once), all with seed 20. Returns the
    /// material's id and the first job's id.
    pub async fn three_fits(&self) -> (String, i64) {
        let sha = self.upload_lambertian(TABLE_RHO).await;
        let first = self
            .fit_to_success(serde_json::json!({"material": sha, "models": ["ggx"], "seed": 20}))
            .await;
        self.fit_to_success(
            serde_json::json!({"material": sha, "models": ["std", "ggx", "low"], "seed": 20}),
        )
        .await;
        let last = self
            .post_job_json(
                serde_json::json!({"material": sha, "models": ["low", "std"], "seed": 20}),
            )
            .await;
        assert_eq!(last["status"], "succeeded", "{last}");
        (sha, first["id"].as_i64().unwrap())
    }

    pub async fn get_json(&self, path: &str) -> (u16, serde_json::Value) {
        let r = self.client.get(self.url(path)).send().await.unwrap();
        let status = r.status().as_u16();
        (status, r.json().await.unwrap_or(serde_json::Value::Null))
    }

    /// Poll a job until `pred` holds on it or `timeout` passes.
    pub async fn wait_job(
        &self,
        id: i64,
        timeout: Duration,
        pred: impl Fn(&serde_json::Value) -> bool,
    ) -> serde_json::Value {
        let t0 = Instant::now();
        loop {
            let (s, j) = self.get_json(&format!("/v1/jobs/{id}")).await;
            assert_eq!(s, 200, "{j}");
            if pred(&j) {
                return j;
            }
            assert!(
                t0.elapsed() < timeout,
                "job {id} never reached the state: {j}"
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }
}

/// Assert a problem+json response with `status` whose detail contains `needle`.
pub async fn assert_problem(resp: reqwest::Response, status: u16, needle: &str) {
    assert_eq!(resp.status().as_u16(), status);
    let ct = resp
        .headers()
        .get("content-type")
        .map(|v| v.to_str().unwrap().to_string())
        .unwrap_or_default();
    assert_eq!(ct, "application/problem+json");
    let body: serde_json::Value = resp.json().await.unwrap();
    assert_eq!(body["status"], status);
    let detail = body["detail"].as_str().unwrap();
    assert!(
        detail.contains(needle),
        "detail {detail:?} does not mention {needle:?}"
    );
}

/// What became of a started `serve`.
pub enum Started {
    /// It serves at this base URL; the log lines so far.
    Serving(Box<tokio::process::Child>, String, Vec<String>),
    /// It exited with this status before serving; its whole log.
    Exited(std::process::ExitStatus, Vec<String>),
}

/// Start the real binary on an ephemeral port over `data`; wait until it serves or exits.
pub async fn start_binary(data: &std::path::Path) -> Started {
    start_binary_with(data, &["--listen", "127.0.0.1:0"]).await
}

/// [`start_binary`] with `serve`'s arguments `args` (which name the listen address).
pub async fn start_binary_with(data: &std::path::Path, args: &[&str]) -> Started {
    let mut child = tokio::process::Command::new(env!("CARGO_BIN_EXE_facetfit"))
        .arg("serve")
        .args(args)
        .env("FACETFIT_DATA_DIR", data)
        .env("RUST_LOG", "info")
        .env("NO_COLOR", "1")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .kill_on_drop(true)
        .spawn()
        .expect("the facetfit binary starts");
    let mut lines = tokio::io::BufReader::new(child.stderr.take().unwrap()).lines();
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut log = Vec::new();
    loop {
        let line = tokio::time::timeout_at(deadline.into(), lines.next_line())
            .await
            .expect("the server serves or exits within 60 s")
            .unwrap();
        let Some(line) = line else {
            let status = child.wait().await.unwrap();
            return Started::Exited(status, log);
        };
        log.push(line.clone());
        if line.contains("facetfit serving")
            && let Some(rest) = line.split("addr=").nth(1)
        {
            let base = format!("http://{}", rest.split_whitespace().next().unwrap());
            tokio::spawn(async move { while let Ok(Some(_)) = lines.next_line().await {} });
            return Started::Serving(Box::new(child), base, log);
        }
    }
}

/// Run `facetfit token ARGS` over the data directory `data`; returns (success, stdout, stderr).
pub fn token_cli(data: &std::path::Path, args: &[&str]) -> (bool, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_facetfit"))
        .arg("token")
        .args(args)
        .arg("--data-dir")
        .arg(data)
        .output()
        .expect("the facetfit binary runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Create the token `name` (with `extra` arguments such as `--admin`); returns its secret.
pub fn create_token(data: &std::path::Path, name: &str, extra: &[&str]) -> String {
    let mut args = vec!["create", "--name", name];
    args.extend_from_slice(extra);
    let (ok, stdout, stderr) = token_cli(data, &args);
    assert!(ok, "token create failed: {stderr}");
    stdout.trim().to_string()
}
