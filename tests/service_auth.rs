//! Authentication and ownership with the real binary: the default mode by listen address (read
//! off the start-up log), every refused case answered with problem+json and nothing changed
//! (no token, a made-up or revoked token, another owner's delete or cancel, an over-quota job
//! or upload), `?owner=me`, an admin's delete, and path-traversal attempts on every path or
//! query parameter that names a stored file. One test runs the server in this process with a
//! paced fitter, so that a job stays queued while another token tries to cancel it.

mod service_support;

use service_support::*;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A server of the real binary with its base URL; killed on drop.
struct Bin {
    _child: Box<tokio::process::Child>,
    base: String,
    log: Vec<String>,
    client: reqwest::Client,
}

async fn serve(data: &std::path::Path, args: &[&str]) -> Bin {
    match start_binary_with(data, args).await {
        Started::Serving(child, base, log) => Bin {
            _child: child,
            base,
            log,
            client: reqwest::Client::new(),
        },
        Started::Exited(status, log) => panic!("serve exited with {status}: {log:#?}"),
    }
}

impl Bin {
    fn req(
        &self,
        method: reqwest::Method,
        path: &str,
        token: Option<&str>,
    ) -> reqwest::RequestBuilder {
        let r = self.client.request(method, format!("{}{path}", self.base));
        match token {
            Some(t) => r.bearer_auth(t),
            None => r,
        }
    }

    async fn get(&self, path: &str, token: Option<&str>) -> reqwest::Response {
        self.req(reqwest::Method::GET, path, token)
            .send()
            .await
            .unwrap()
    }

    async fn delete(&self, path: &str, token: Option<&str>) -> reqwest::Response {
        self.req(reqwest::Method::DELETE, path, token)
            .send()
            .await
            .unwrap()
    }

    async fn upload(&self, bytes: Vec<u8>, token: Option<&str>) -> reqwest::Response {
        self.req(reqwest::Method::POST, "/v1/materials", token)
            .header("content-type", "application/octet-stream")
            .body(bytes)
            .send()
            .await
            .unwrap()
    }

    async fn post_job(&self, body: serde_json::Value, token: Option<&str>) -> reqwest::Response {
        self.req(reqwest::Method::POST, "/v1/jobs", token)
            .json(&body)
            .send()
            .await
            .unwrap()
    }

    async fn json(&self, path: &str, token: &str) -> serde_json::Value {
        let r = self.get(path, Some(token)).await;
        assert_eq!(r.status(), 200, "{path}");
        r.json().await.unwrap()
    }

    /// Job ids of `/v1/jobs` with `query`, newest first.
    async fn job_ids(&self, query: &str, token: &str) -> Vec<i64> {
        let page = self.json(&format!("/v1/jobs{query}"), token).await;
        page["items"]
            .as_array()
            .unwrap()
            .iter()
            .map(|j| j["id"].as_i64().unwrap())
            .collect()
    }

    async fn wait_succeeded(&self, id: i64, token: &str) -> serde_json::Value {
        let t0 = Instant::now();
        loop {
            let j = self.json(&format!("/v1/jobs/{id}"), token).await;
            if j["status"] == "succeeded" {
                return j;
            }
            assert!(
                j["status"] == "queued" || j["status"] == "running",
                "job {id}: {j}"
            );
            assert!(t0.elapsed() < Duration::from_secs(120), "job {id}: {j}");
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }
}

/// A 401 problem that asks for a bearer token.
async fn assert_401(resp: reqwest::Response, needle: &str) {
    assert_eq!(
        resp.headers()
            .get("www-authenticate")
            .map(|v| v.to_str().unwrap().to_string()),
        Some("Bearer realm=\"facetfit\"".to_string())
    );
    assert_problem(resp, 401, needle).await;
}

#[tokio::test]
async fn the_default_mode_follows_the_listen_address_and_the_log_says_which() {
    let dir = tempfile::tempdir().unwrap();
    let local = serve(dir.path(), &["--listen", "127.0.0.1:0"]).await;
    assert!(
        local
            .log
            .iter()
            .any(|l| l.contains("authentication: off, every request may change anything")),
        "{:#?}",
        local.log
    );
    // off: an anonymous upload is accepted and owned by nobody
    let r = local.upload(lambertian_merl([0.3, 0.3, 0.3]), None).await;
    assert_eq!(r.status(), 201);
    let m: serde_json::Value = r.json().await.unwrap();
    assert_eq!(m["owner"], serde_json::Value::Null);
    drop(local);

    let dir = tempfile::tempdir().unwrap();
    let wide = serve(dir.path(), &["--listen", "0.0.0.0:0"]).await;
    assert!(
        wide.log
            .iter()
            .any(|l| l.contains("authentication: tokens needed to change anything")),
        "{:#?}",
        wide.log
    );
    // writes: reads are open, an upload needs a token (refused before its body is read, so a
    // short body keeps the client from racing the answer)
    assert_eq!(wide.get("/v1/materials", None).await.status(), 200);
    let r = wide.upload(vec![0u8; 64], None).await;
    assert_401(r, "needs a token for every request that changes something").await;
    let page: serde_json::Value = wide.get("/v1/materials", None).await.json().await.unwrap();
    assert_eq!(page["total"], 0, "the refused upload stored nothing");
}

#[tokio::test]
async fn refused_requests_change_nothing_and_owners_and_admins_may_delete() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    std::fs::create_dir(&data).unwrap();
    let alice = create_token(&data, "alice", &[]);
    let bob = create_token(&data, "bob", &[]);
    let root = create_token(&data, "root", &["--admin"]);
    let revoked = create_token(&data, "mallory", &[]);
    let tiny = create_token(&data, "tiny", &["--max-jobs", "0", "--max-bytes", "1000"]);
    let (ok, _, _) = token_cli(&data, &["revoke", "mallory"]);
    assert!(ok);
    let srv = serve(&data, &["--listen", "127.0.0.1:0", "--auth", "all"]).await;
    assert!(
        srv.log
            .iter()
            .any(|l| l.contains("authentication: tokens needed for every request"))
    );

    // alice stores a material and fits it
    let bytes = lambertian_merl([0.5, 0.25, 0.125]);
    let sha = sha256_hex(&bytes);
    let r = srv.upload(bytes.clone(), Some(&alice)).await;
    assert_eq!(r.status(), 201);
    let m: serde_json::Value = r.json().await.unwrap();
    assert_eq!(m["owner"], "alice");
    let r = srv
        .post_job(
            serde_json::json!({"material": sha, "models": ["ggx"]}),
            Some(&alice),
        )
        .await;
    assert_eq!(r.status(), 202);
    let job: serde_json::Value = r.json().await.unwrap();
    assert_eq!(job["owner"], "alice");
    let id = job["id"].as_i64().unwrap();
    let done = srv.wait_succeeded(id, &alice).await;
    assert_eq!(done["fits"].as_array().unwrap().len(), 1);
    let fit = srv
        .json(&format!("/v1/fits/{}", done["fits"][0]), &alice)
        .await;
    assert_eq!(fit["owner"], "alice", "a fit records its job's owner");
    // bob uploads the same bytes: he gets alice's material, still hers (200, not 201)
    let r = srv.upload(bytes.clone(), Some(&bob)).await;
    assert_eq!(r.status(), 200);
    let again: serde_json::Value = r.json().await.unwrap();
    assert_eq!(again["owner"], "alice");

    let snapshot = || async {
        (
            srv.json(&format!("/v1/materials/{sha}"), &root).await,
            srv.json(&format!("/v1/fits?material={sha}"), &root).await["total"].clone(),
            srv.job_ids("", &root).await,
            srv.json(&format!("/v1/jobs/{id}"), &root).await,
        )
    };
    let before = snapshot().await;

    // no token, on a read and on writes
    assert_401(
        srv.get("/v1/materials", None).await,
        "needs a token for every request",
    )
    .await;
    assert_401(
        srv.delete(&format!("/v1/materials/{sha}"), None).await,
        "needs a token",
    )
    .await;
    assert_401(
        srv.delete(&format!("/v1/jobs/{id}"), None).await,
        "needs a token",
    )
    .await;
    // a made-up token, and a malformed header
    let fake = format!("ff_{}", "0".repeat(64));
    assert_401(
        srv.delete(&format!("/v1/materials/{sha}"), Some(&fake))
            .await,
        "not known to this server",
    )
    .await;
    let r = srv
        .client
        .delete(format!("{}/v1/materials/{sha}", srv.base))
        .header("authorization", format!("Basic {alice}"))
        .send()
        .await
        .unwrap();
    assert_401(r, "must be 'Bearer <token>'").await;
    // a revoked token, even on a read
    assert_401(
        srv.delete(&format!("/v1/materials/{sha}"), Some(&revoked))
            .await,
        "'mallory' was revoked",
    )
    .await;
    assert_401(srv.get("/v1/jobs", Some(&revoked)).await, "was revoked").await;
    // another owner's delete and cancel
    assert_problem(
        srv.delete(&format!("/v1/materials/{sha}"), Some(&bob))
            .await,
        403,
        "belongs to 'alice'; only its owner or an admin token may delete it",
    )
    .await;
    assert_problem(
        srv.delete(&format!("/v1/jobs/{id}"), Some(&bob)).await,
        403,
        "belongs to 'alice'; only its owner or an admin token may cancel it",
    )
    .await;
    // over quota: tiny may have no active job and store 1000 bytes
    let r = srv
        .post_job(
            serde_json::json!({"material": sha, "models": ["std"]}),
            Some(&tiny),
        )
        .await;
    assert!(r.headers().contains_key("retry-after"));
    assert_problem(r, 429, "quota of active jobs").await;
    let r = srv
        .upload(lambertian_merl([0.1, 0.2, 0.3]), Some(&tiny))
        .await;
    assert_eq!(r.headers()["retry-after"], "3600");
    assert_problem(r, 429, "quota of stored bytes").await;
    // nothing changed: the material, its fit, the jobs
    assert_eq!(snapshot().await, before);
    let page: serde_json::Value = srv.json("/v1/materials", &root).await;
    assert_eq!(page["total"], 1, "the refused upload stored nothing");

    // owner=me and owner=NAME
    assert_eq!(srv.job_ids("?owner=me", &alice).await, vec![id]);
    assert_eq!(srv.job_ids("?owner=alice", &bob).await, vec![id]);
    assert!(srv.job_ids("?owner=me", &bob).await.is_empty());
    assert_problem(
        srv.get("/v1/jobs?owner=a%20b", Some(&bob)).await,
        422,
        "owner must be",
    )
    .await;

    // the owner cancels nothing left to cancel (409, past the ownership check); an admin
    // deletes another token's material, with its fits
    assert_problem(
        srv.delete(&format!("/v1/jobs/{id}"), Some(&alice)).await,
        409,
        "already",
    )
    .await;
    assert_eq!(
        srv.delete(&format!("/v1/materials/{sha}"), Some(&root))
            .await
            .status(),
        204
    );
    assert_eq!(
        srv.get(&format!("/v1/materials/{sha}"), Some(&alice))
            .await
            .status(),
        404
    );
    let fits = srv.json(&format!("/v1/fits?material={sha}"), &alice).await;
    assert_eq!(fits["total"], 0);
}

#[tokio::test]
async fn no_path_or_query_parameter_reads_outside_the_data_directory() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    std::fs::create_dir(&data).unwrap();
    // a file beside the data directory, and one at a sha256-looking name beside it
    let marker = "TOP-SECRET-OUTSIDE-THE-DATA-DIR";
    std::fs::write(dir.path().join("secret.txt"), marker).unwrap();
    std::fs::write(dir.path().join("secret.binary"), marker).unwrap();
    let token = create_token(&data, "alice", &[]);
    let srv = serve(&data, &["--listen", "127.0.0.1:0", "--auth", "all"]).await;
    let bytes = lambertian_merl([0.5, 0.25, 0.125]);
    let sha = sha256_hex(&bytes);
    assert_eq!(srv.upload(bytes, Some(&token)).await.status(), 201);
    let r = srv
        .post_job(
            serde_json::json!({"material": sha, "models": ["ggx"]}),
            Some(&token),
        )
        .await;
    let job: serde_json::Value = r.json().await.unwrap();
    let done = srv
        .wait_succeeded(job["id"].as_i64().unwrap(), &token)
        .await;
    let fit = done["fits"][0].as_i64().unwrap();

    let escapes = [
        "..%2Fsecret.txt",
        "..%2F..%2Fsecret.txt",
        "%2E%2E%2F%2E%2E%2Fsecret.txt",
        "..%5C..%5Csecret.txt",
        "%2Fetc%2Fpasswd",
        "....%2F%2Fsecret.txt",
    ];
    let mut paths = Vec::new();
    for e in escapes {
        for route in [
            "/v1/materials/{}",
            "/v1/materials/{}/render.png",
            "/v1/materials/{}/report.html",
            "/v1/fits/{}",
            "/v1/fits/{}/plot.svg",
            "/v1/fits/{}/render.png",
            "/v1/fits/{}/export?format=mitsuba",
            "/v1/jobs/{}",
            "/v1/jobs/{}/events",
            "/v1/options/{}",
        ] {
            paths.push(route.replace("{}", e));
        }
        for query in [
            "/v1/fits?material={}",
            "/v1/fits?options_key={}",
            "/v1/jobs?material={}",
            "/v1/jobs?cursor={}",
            "/v1/jobs?owner={}",
            "/v1/materials?limit={}",
        ] {
            paths.push(query.replace("{}", e));
        }
        paths.push(format!("/v1/fits/{fit}/export?format={e}"));
        paths.push(format!("/v1/fits/{fit}/render.png?size={e}"));
        paths.push(format!("/{e}"));
        paths.push(format!("/v1/{e}"));
    }
    for p in &paths {
        let r = srv.get(p, Some(&token)).await;
        let status = r.status();
        let body = r.text().await.unwrap();
        assert!(
            status.is_client_error(),
            "GET {p} answered {status}: {body}"
        );
        assert!(
            !body.contains(marker),
            "GET {p} read the file outside: {body}"
        );
        assert!(!body.contains("root:"), "GET {p} read /etc/passwd: {body}");
    }
    // and the same for the deletes, which must remove nothing outside
    for e in escapes {
        for route in ["/v1/materials/{}", "/v1/jobs/{}"] {
            let p = route.replace("{}", e);
            let r = srv.delete(&p, Some(&token)).await;
            assert!(r.status().is_client_error(), "DELETE {p}: {}", r.status());
        }
    }
    assert_eq!(
        std::fs::read_to_string(dir.path().join("secret.txt")).unwrap(),
        marker
    );
    assert!(dir.path().join("secret.binary").is_file());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn another_tokens_cancel_of_a_queued_or_running_job_is_403_and_the_job_goes_on() {
    let dir = Arc::new(tempfile::tempdir().unwrap());
    let alice = create_token(dir.path(), "alice", &[]);
    let bob = create_token(dir.path(), "bob", &[]);
    let root = create_token(dir.path(), "root", &["--admin"]);
    // one job at a time, each generation 300 ms (the first job takes 1.8 s): the first runs
    // while the second is queued
    let srv = TestServer::start(Arc::new(PacedFitter::new(300)), Some(dir), |c| {
        c.auth = facetfit::api::auth::AuthMode::Writes;
        c.jobs.concurrent_jobs = 1;
    })
    .await;
    let bytes = lambertian_merl(TABLE_RHO);
    let sha = sha256_hex(&bytes);
    let r = srv
        .client
        .post(srv.url("/v1/materials"))
        .bearer_auth(&alice)
        .header("content-type", "application/octet-stream")
        .body(bytes)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 201);
    let mut ids = Vec::new();
    for seed in [1, 2] {
        let r = srv
            .client
            .post(srv.url("/v1/jobs"))
            .bearer_auth(&alice)
            .json(&serde_json::json!({"material": sha, "models": ["ggx"], "seed": seed}))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 202);
        ids.push(
            r.json::<serde_json::Value>().await.unwrap()["id"]
                .as_i64()
                .unwrap(),
        );
    }
    let running = srv
        .wait_job(ids[0], Duration::from_secs(20), |j| {
            j["status"] == "running"
        })
        .await;
    assert_eq!(running["owner"], "alice");
    let cancel = |id: i64, token: &str| {
        srv.client
            .delete(srv.url(&format!("/v1/jobs/{id}")))
            .bearer_auth(token)
            .send()
    };
    for id in &ids {
        assert_problem(
            cancel(*id, &bob).await.unwrap(),
            403,
            "belongs to 'alice'; only its owner or an admin token may cancel it",
        )
        .await;
    }
    // an anonymous cancel needs a token at all (writes mode)
    let r = srv.delete(&format!("/v1/jobs/{}", ids[1])).await;
    assert_problem(r, 401, "needs a token").await;
    let (_, queued) = srv.get_json(&format!("/v1/jobs/{}", ids[1])).await;
    assert_eq!(queued["status"], "queued");
    assert_eq!(queued["cancel_requested"], false);
    // an admin cancels the queued one; the running one finishes as its owner asked
    assert_eq!(cancel(ids[1], &root).await.unwrap().status(), 200);
    let first = srv
        .wait_job(ids[0], Duration::from_secs(20), |j| {
            j["status"] == "succeeded"
        })
        .await;
    assert_eq!(first["fits"].as_array().unwrap().len(), 1);
    let (_, second) = srv.get_json(&format!("/v1/jobs/{}", ids[1])).await;
    assert_eq!(second["status"], "cancelled");
    srv.stop().await;
}
