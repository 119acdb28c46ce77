//! Scenes benchmark (a measurement, not a test): the server in-process on port 0, the 20 NBRDF
//! materials of `data/nbrdf/` (tables synthesised by `Merl::from_nbrdf`), the `fast` preset at
//! seed 0, and
//!
//! 1. the wall time of a 20-material `mitsuba3` scene (GGX and Beckmann per material) from an
//!    empty store until every fit is stored, against a scene of renderer `any` (all four
//!    models) over the same 20 in a second, fresh store;
//! 2. the latency of the identical `mitsuba3` scene posted again (every fit reused, nothing
//!    queued), median and p90 over 25 requests;
//! 3. per material and model (GGX, Beckmann): ε on the θi, θo ≤ 60° sample set of the fit of a
//!    scene with domain 60/60 against the whole-hemisphere fit, both scored independently
//!    (`fit::score::score_params`, the reference evaluation) on that same in-domain set.
//!
//! `cargo run --release --example scene_bench`. The load average is printed at start and end:
//! other work on the machine moves the timings.

use facetfit::api::{ServerConfig, serve};
use facetfit::brdf::ModelParams;
use facetfit::fit::score::score_params;
use facetfit::fit::{FitOptions, SampleSpec};
use facetfit::jobs::Engine;
use facetfit::merl::{Merl, Nbrdf, SynthOptions};
use facetfit::store::Store;
use serde_json::{Value, json};
use std::sync::Arc;
use std::time::{Duration, Instant};

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .unwrap_or_default()
        .trim()
        .to_string()
}

fn pct(sorted: &[f64], p: f64) -> f64 {
    let k = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[k.min(sorted.len() - 1)]
}

struct Server {
    base: String,
    client: reqwest::Client,
    stop: tokio::sync::oneshot::Sender<()>,
    handle: tokio::task::JoinHandle<Result<(), facetfit::api::ServeError>>,
}

async fn start(dir: &std::path::Path) -> Server {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("a port");
    let base = format!("http://{}", listener.local_addr().expect("an address"));
    let (stop, rx) = tokio::sync::oneshot::channel::<()>();
    let handle = tokio::spawn(serve(
        listener,
        ServerConfig::new(dir),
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
    Server {
        base,
        client,
        stop,
        handle,
    }
}

impl Server {
    async fn upload(&self, name: &str, bytes: &[u8]) -> String {
        let up: Value = self
            .client
            .post(format!("{}/v1/materials?name={name}", self.base))
            .body(bytes.to_vec())
            .send()
            .await
            .expect("upload")
            .json()
            .await
            .expect("JSON");
        up["id"].as_str().expect("an id").to_string()
    }

    async fn post_scene(&self, body: &Value) -> Value {
        let r = self
            .client
            .post(format!("{}/v1/scenes", self.base))
            .json(body)
            .send()
            .await
            .expect("POST /v1/scenes");
        assert_eq!(r.status(), 202, "{}", r.text().await.unwrap_or_default());
        r.json().await.expect("scene JSON")
    }

    async fn wait_ready(&self, id: i64) -> Value {
        loop {
            let v: Value = self
                .client
                .get(format!("{}/v1/scenes/{id}", self.base))
                .send()
                .await
                .expect("GET scene")
                .json()
                .await
                .expect("JSON");
            if v["status"] == "ready" {
                return v;
            }
            assert_ne!(v["status"], "failed", "{v}");
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    async fn stop(self) {
        let _ = self.stop.send(());
        let _ = self.handle.await;
    }
}

fn manifest(name: &str, renderer: &str, shas: &[(String, String)], domain: bool) -> Value {
    let materials: Vec<Value> = shas
        .iter()
        .map(|(alias, sha)| json!({"material": sha, "as": alias}))
        .collect();
    let mut m = json!({"name": name, "renderer": renderer, "materials": materials});
    if domain {
        m["domain"] = json!({"theta_i_max_deg": 60, "theta_o_max_deg": 60});
    }
    m
}

#[tokio::main(flavor = "multi_thread")]
async fn main() {
    println!("load average at start: {}", loadavg());
    let dir = format!("{}/data/nbrdf", env!("CARGO_MANIFEST_DIR"));
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .expect("data/nbrdf")
        .filter_map(|e| {
            let p = e.ok()?.path();
            if p.extension()? != "json" {
                return None;
            }
            Some(p.file_stem()?.to_str()?.to_string())
        })
        .collect();
    names.sort();
    let mut tables = Vec::new();
    for name in &names {
        let net = Nbrdf::from_file(format!("{dir}/{name}.json")).expect("an NBRDF network");
        let (merl, _) = Merl::from_nbrdf(&net, &SynthOptions::default()).expect("the table");
        tables.push((name.clone(), merl));
    }
    println!("{} materials: {}", tables.len(), names.join(", "));

    // 1. the mitsuba3 scene, then `any`, each in a fresh store
    let store_a = tempfile::tempdir().expect("a temp dir");
    let a = start(store_a.path()).await;
    let mut shas = Vec::new();
    for (name, merl) in &tables {
        let sha = a.upload(name, &merl.to_bytes()).await;
        shas.push((name.replace('-', "_"), sha));
    }
    let mitsuba = manifest("nbrdf20", "mitsuba3", &shas, false);
    let t = Instant::now();
    let scene = a.post_scene(&mitsuba).await;
    let full = a.wait_ready(scene["id"].as_i64().expect("id")).await;
    let wall_mitsuba = t.elapsed().as_secs_f64();

    let store_b = tempfile::tempdir().expect("a temp dir");
    let b = start(store_b.path()).await;
    for (name, merl) in &tables {
        b.upload(name, &merl.to_bytes()).await;
    }
    let t = Instant::now();
    let any = b
        .post_scene(&manifest("nbrdf20", "any", &shas, false))
        .await;
    let any = b.wait_ready(any["id"].as_i64().expect("id")).await;
    let wall_any = t.elapsed().as_secs_f64();
    let fits_of = |scene: &Value| -> usize {
        scene["materials"]
            .as_array()
            .expect("materials")
            .iter()
            .map(|m| m["fits"].as_array().expect("fits").len())
            .sum()
    };
    let (n_mitsuba, n_any) = (fits_of(&full), fits_of(&any));
    b.stop().await;

    // 2. the identical scene again: every fit reused
    let mut lat = Vec::new();
    for _ in 0..25 {
        let t = Instant::now();
        let again = a.post_scene(&mitsuba).await;
        lat.push(t.elapsed().as_secs_f64() * 1e3);
        assert_eq!(
            again["counts"]["queued_jobs"], 0,
            "a reused scene queues nothing"
        );
        assert_eq!(again["status"], "ready");
    }
    lat.sort_by(f64::total_cmp);

    // 3. the domain scene
    let t = Instant::now();
    let dscene = a
        .post_scene(&manifest("nbrdf20_60", "mitsuba3", &shas, true))
        .await;
    let domain = a.wait_ready(dscene["id"].as_i64().expect("id")).await;
    let wall_domain = t.elapsed().as_secs_f64();
    a.stop().await;

    println!();
    println!("## 1. Wall time, 20 materials, fast, seed 0 (POST until every fit is stored)");
    println!();
    println!("| scene | models per material | fits | wall |");
    println!("|---|---|---|---|");
    println!("| `mitsuba3` | GGX, Beckmann | {n_mitsuba} | {wall_mitsuba:.1} s |");
    println!("| `any` | STD, GGX, Beckmann, Löw | {n_any} | {wall_any:.1} s |");
    println!("| ratio | | | {:.2} |", wall_mitsuba / wall_any);
    println!();
    println!("## 2. A fully reused identical scene request (25 requests, 20 materials)");
    println!();
    println!("| median | p90 | max |");
    println!("|---|---|---|");
    println!(
        "| {:.1} ms | {:.1} ms | {:.1} ms |",
        pct(&lat, 0.5),
        pct(&lat, 0.9),
        lat[lat.len() - 1]
    );

    // score both fits of every material on the in-domain set, independently of the fitter
    let store = Store::open(store_a.path()).await.expect("the store");
    let spec = SampleSpec {
        theta_i_max_deg: 60.0,
        theta_o_max_deg: 60.0,
        ..SampleSpec::default()
    };
    println!();
    println!(
        "## 3. In-domain ε (θi, θo ≤ 60°, 40 × 1,229 pairs): domain fit against whole-hemisphere fit"
    );
    println!();
    println!(
        "| material | ε GGX full | ε GGX domain | gain GGX | ε Beckmann full | ε Beckmann domain | gain Beckmann |"
    );
    println!("|---|---|---|---|---|---|---|");
    let mut worse = Vec::new();
    let mut gains = Vec::new();
    let full_ms = full["materials"].as_array().expect("materials");
    let dom_ms = domain["materials"].as_array().expect("materials");
    for ((f, d), (name, merl)) in full_ms.iter().zip(dom_ms).zip(&tables) {
        let sha = f["material"].as_str().expect("sha");
        let key_of = |v: &Value| v["options_key"].as_str().expect("key").to_string();
        let rows = |key: String| {
            let store = store.clone();
            let sha = sha.to_string();
            async move {
                let set = store
                    .option_set(&key)
                    .await
                    .expect("the store")
                    .expect("an option set");
                store
                    .fits_for_key(&sha, &set.fit_key)
                    .await
                    .expect("the fits")
            }
        };
        let (fr, dr) = (rows(key_of(f)).await, rows(key_of(d)).await);
        let mut cells = vec![format!("{name}")];
        for model in ["ggx", "beckmann"] {
            let eps = |rows: &[facetfit::store::FitRow]| {
                let row = rows.iter().find(|r| r.model == model).expect("a fit");
                let params: ModelParams = serde_json::from_str(&row.params).expect("params");
                // the options key is the options without their model list
                let mut key: Value = serde_json::from_str(&row.fit_key).expect("options");
                key["models"] = json!([model]);
                let opts: FitOptions = serde_json::from_value(key).expect("options");
                score_params(
                    merl,
                    &params,
                    &spec,
                    opts.comparison,
                    opts.lookup,
                    opts.smith,
                )
                .expect("a score")
                .eps
            };
            let (ef, ed) = (eps(&fr), eps(&dr));
            let gain = ef / ed;
            gains.push(gain);
            if ed > ef {
                worse.push(format!("{name} {model}"));
            }
            cells.push(format!("{ef:.5}"));
            cells.push(format!("{ed:.5}"));
            cells.push(format!("{gain:.3} ×"));
        }
        println!("| {} |", cells.join(" | "));
    }
    gains.sort_by(f64::total_cmp);
    println!();
    println!(
        "gain = ε full / ε domain: median {:.3}, min {:.3}, max {:.3}; domain fit worse in-domain: {}",
        pct(&gains, 0.5),
        gains[0],
        gains[gains.len() - 1],
        if worse.is_empty() {
            "none".to_string()
        } else {
            worse.join(", ")
        }
    );
    println!("domain scene wall time (20 materials × 2 models): {wall_domain:.1} s");
    println!("load average at end: {}", loadavg());
}
