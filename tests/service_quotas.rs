//! Quotas, option bounds and fairness across owners, on a server in this process with
//! `--auth writes` (reads open) and tokens made by `facetfit token create`:
//! * a job past the owner's quota of active jobs, or an upload past its quota of bytes, is 429
//!   with `Retry-After` and a detail naming the quota, and fits again once one is freed;
//! * an option past its bound is 422 naming the option, its value and the bound, for the
//!   default bounds and for configured ones, and queues nothing;
//! * with one worker, owner A queues 20 jobs, then owner B one: B's starts before A's third;
//! * a render past the configured size or samples per pixel is 422 naming it;
//! * a scene's jobs are its caller's and count against its quota of active jobs.

mod service_support;

use facetfit::api::auth::AuthMode;
use service_support::*;
use std::sync::Arc;
use std::time::Duration;

async fn post_job(srv: &TestServer, token: &str, body: serde_json::Value) -> reqwest::Response {
    srv.client
        .post(srv.url("/v1/jobs"))
        .bearer_auth(token)
        .json(&body)
        .send()
        .await
        .unwrap()
}

async fn upload(srv: &TestServer, token: &str, bytes: Vec<u8>) -> reqwest::Response {
    srv.client
        .post(srv.url("/v1/materials"))
        .bearer_auth(token)
        .header("content-type", "application/octet-stream")
        .body(bytes)
        .send()
        .await
        .unwrap()
}

/// Upload the Lambertian material [`TABLE_RHO`] with `token`; returns its id.
async fn upload_as(srv: &TestServer, token: &str) -> String {
    let bytes = lambertian_merl(TABLE_RHO);
    let sha = sha256_hex(&bytes);
    assert_eq!(upload(srv, token, bytes).await.status(), 201);
    sha
}

async fn job_total(srv: &TestServer) -> usize {
    let (_, page) = srv.get_json("/v1/jobs?limit=1000").await;
    page["items"].as_array().unwrap().len()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_active_jobs_quota_is_429_with_retry_after_until_a_job_is_cancelled() {
    let dir = Arc::new(tempfile::tempdir().unwrap());
    let alice = create_token(dir.path(), "alice", &["--max-jobs", "2"]);
    let srv = TestServer::start(Arc::new(PacedFitter::new(200)), Some(dir), |c| {
        c.auth = AuthMode::Writes;
    })
    .await;
    let sha = {
        let r = upload(&srv, &alice, lambertian_merl([0.5, 0.25, 0.125])).await;
        assert_eq!(r.status(), 201);
        r.json::<serde_json::Value>().await.unwrap()["id"]
            .as_str()
            .unwrap()
            .to_string()
    };
    let job = |seed: u64| serde_json::json!({"material": sha, "models": ["ggx"], "seed": seed});
    let first = post_job(&srv, &alice, job(1)).await;
    assert_eq!(first.status(), 202);
    let first: serde_json::Value = first.json().await.unwrap();
    assert_eq!(post_job(&srv, &alice, job(2)).await.status(), 202);
    let over = post_job(&srv, &alice, job(3)).await;
    assert_eq!(over.headers()["retry-after"], "60");
    assert_problem(
        over,
        429,
        "quota of active jobs is used up: 'alice' has 2 job(s) queued or running and may have 2",
    )
    .await;
    assert_eq!(job_total(&srv).await, 2, "the refused job was not queued");
    // an identical request returns its job whatever the quota
    assert_eq!(post_job(&srv, &alice, job(2)).await.status(), 200);
    // cancelling one frees a place
    let id = first["id"].as_i64().unwrap();
    let r = srv
        .client
        .delete(srv.url(&format!("/v1/jobs/{id}")))
        .bearer_auth(&alice)
        .send()
        .await
        .unwrap();
    assert!(r.status() == 200 || r.status() == 202, "{}", r.status());
    srv.wait_job(id, Duration::from_secs(20), |j| j["status"] == "cancelled")
        .await;
    assert_eq!(post_job(&srv, &alice, job(3)).await.status(), 202);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_stored_bytes_quota_counts_new_bytes_only() {
    let dir = Arc::new(tempfile::tempdir().unwrap());
    // room for one MERL file (34,992,012 bytes), not two
    let bob = create_token(dir.path(), "bob", &["--max-bytes", "40000000"]);
    let srv = TestServer::start(Arc::new(PacedFitter::new(10)), Some(dir), |c| {
        c.auth = AuthMode::Writes;
    })
    .await;
    let first = lambertian_merl([0.5, 0.25, 0.125]);
    let sha = sha256_hex(&first);
    assert_eq!(upload(&srv, &bob, first.clone()).await.status(), 201);
    // the same bytes again are no new bytes
    assert_eq!(upload(&srv, &bob, first).await.status(), 200);
    let r = upload(&srv, &bob, lambertian_merl([0.1, 0.2, 0.3])).await;
    assert_eq!(r.headers()["retry-after"], "3600");
    assert_problem(
        r,
        429,
        "quota of stored bytes is used up: 'bob' stores 34992012 bytes of materials and may \
         store 40000000",
    )
    .await;
    let (_, page) = srv.get_json("/v1/materials").await;
    assert_eq!(page["total"], 1);
    let r = srv
        .client
        .delete(srv.url(&format!("/v1/materials/{sha}")))
        .bearer_auth(&bob)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 204);
    assert_eq!(
        upload(&srv, &bob, lambertian_merl([0.1, 0.2, 0.3]))
            .await
            .status(),
        201
    );
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn options_past_their_bound_are_422_naming_option_value_and_bound() {
    let dir = Arc::new(tempfile::tempdir().unwrap());
    let alice = create_token(dir.path(), "alice", &[]);
    let srv = TestServer::start(Arc::new(PacedFitter::new(10)), Some(dir), |c| {
        c.auth = AuthMode::Writes;
        c.jobs.bounds.n_outgoing = 2000;
    })
    .await;
    let sha = upload_as(&srv, &alice).await;
    // the request: it would hold the worker for days
    let r = post_job(
        &srv,
        &alice,
        serde_json::json!({"material": sha, "preset": "paper",
            "options": {"population": 100000, "generations": 10000}}),
    )
    .await;
    assert_problem(
        r,
        422,
        "`population` = 100000 is above this server's bound of 5000",
    )
    .await;
    let r = post_job(
        &srv,
        &alice,
        serde_json::json!({"material": sha, "preset": "paper", "options": {"generations": 101}}),
    )
    .await;
    assert_problem(
        r,
        422,
        "`generations` = 101 is above this server's bound of 100",
    )
    .await;
    // a configured bound
    let r = post_job(
        &srv,
        &alice,
        serde_json::json!({"material": sha, "options": {"samples": {"n_outgoing": 2001}}}),
    )
    .await;
    assert_problem(
        r,
        422,
        "`samples.n_outgoing` = 2001 is above this server's bound of 2000",
    )
    .await;
    let r = post_job(
        &srv,
        &alice,
        serde_json::json!({"material": sha, "preset": "thorough", "options": {"polish_evals": 3001}}),
    )
    .await;
    assert_problem(r, 422, "`polish_evals` = 3001").await;
    assert_eq!(job_total(&srv).await, 0, "nothing was queued");
    // the paper preset as it ships is within the default bounds
    let r = post_job(
        &srv,
        &alice,
        serde_json::json!({"material": sha, "preset": "paper", "models": ["ggx"]}),
    )
    .await;
    assert_eq!(r.status(), 202);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn one_owners_twenty_jobs_do_not_hold_back_anothers_one() {
    let dir = Arc::new(tempfile::tempdir().unwrap());
    let a = create_token(dir.path(), "owner-a", &[]);
    let b = create_token(dir.path(), "owner-b", &[]);
    let srv = TestServer::start(Arc::new(PacedFitter::new(20)), Some(dir), |c| {
        c.auth = AuthMode::Writes;
        c.jobs.concurrent_jobs = 1;
    })
    .await;
    let sha = upload_as(&srv, &a).await;
    let mut a_jobs = Vec::new();
    for seed in 0..20 {
        let r = post_job(
            &srv,
            &a,
            serde_json::json!({"material": sha, "models": ["ggx"], "seed": seed}),
        )
        .await;
        assert_eq!(r.status(), 202);
        a_jobs.push(
            r.json::<serde_json::Value>().await.unwrap()["id"]
                .as_i64()
                .unwrap(),
        );
    }
    let r = post_job(
        &srv,
        &b,
        serde_json::json!({"material": sha, "models": ["ggx"], "seed": 100}),
    )
    .await;
    assert_eq!(r.status(), 202);
    let b_job = r.json::<serde_json::Value>().await.unwrap()["id"]
        .as_i64()
        .unwrap();
    let b_done = srv
        .wait_job(b_job, Duration::from_secs(60), |j| {
            j["status"] == "succeeded"
        })
        .await;
    assert_eq!(b_done["owner"], "owner-b");
    let a_third = srv
        .wait_job(a_jobs[2], Duration::from_secs(60), |j| {
            j["status"] == "succeeded"
        })
        .await;
    let started = |j: &serde_json::Value| j["started_at_ms"].as_i64().unwrap();
    assert!(
        started(&b_done) < started(&a_third),
        "B's job started at {} ms, after A's third at {} ms",
        started(&b_done),
        started(&a_third)
    );
    // one worker runs one job at a time: B's ended before A's third began
    assert!(b_done["finished_at_ms"].as_i64().unwrap() <= started(&a_third));
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn renders_past_the_configured_size_or_samples_are_422() {
    let srv = TestServer::start(Arc::new(PacedFitter::new(10)), None, |c| {
        c.render_limits.size = 32;
        c.render_limits.spp = 4;
    })
    .await;
    let sha = srv.upload_lambertian(TABLE_RHO).await;
    let render = |q: &str| {
        let url = srv.url(&format!("/v1/materials/{sha}/render.png?{q}"));
        srv.client.get(url).send()
    };
    assert_problem(
        render("size=33&spp=4").await.unwrap(),
        422,
        "`size` = 33 is above this server's bound of 32",
    )
    .await;
    assert_problem(
        render("size=32&spp=5").await.unwrap(),
        422,
        "`spp` = 5 is above this server's bound of 4",
    )
    .await;
    // the default size (256) is past this server's bound too, on the page as on the render
    assert_problem(render("").await.unwrap(), 422, "`size` = 256").await;
    assert_problem(
        srv.get(&format!("/v1/materials/{sha}/report.html?size=64"))
            .await,
        422,
        "`size` = 64",
    )
    .await;
    // the renderer's own bound still comes first
    assert_problem(render("size=2000").await.unwrap(), 422, "size").await;
    let ok = render("size=32&spp=4").await.unwrap();
    assert_eq!(ok.status(), 200);
    let png = ok.bytes().await.unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    // width and height in the IHDR chunk
    assert_eq!(&png[16..24], [0, 0, 0, 32, 0, 0, 0, 32]);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_scenes_jobs_are_its_callers_and_count_against_its_quota() {
    let dir = Arc::new(tempfile::tempdir().unwrap());
    let carol = create_token(dir.path(), "carol", &["--max-jobs", "2"]);
    let srv = TestServer::start(Arc::new(PacedFitter::new(200)), Some(dir), |c| {
        c.auth = AuthMode::Writes;
    })
    .await;
    let mut shas = Vec::new();
    for rho in [0.5, 0.4, 0.3] {
        let bytes = lambertian_merl([rho, 0.25, 0.125]);
        shas.push(sha256_hex(&bytes));
        assert_eq!(upload(&srv, &carol, bytes).await.status(), 201);
    }
    let materials: Vec<serde_json::Value> = shas
        .iter()
        .enumerate()
        .map(|(k, sha)| serde_json::json!({"material": sha, "as": format!("m{k}")}))
        .collect();
    let over = srv
        .client
        .post(srv.url("/v1/scenes"))
        .bearer_auth(&carol)
        .json(&serde_json::json!({"name": "three", "renderer": "gltf", "materials": materials}))
        .send()
        .await
        .unwrap();
    assert_eq!(over.headers()["retry-after"], "60");
    assert_problem(
        over,
        429,
        "`materials[2]`: the quota of active jobs is used up: 'carol' has 2 job(s) queued or running and may have 2",
    )
    .await;
    // the two jobs queued before the quota was reached are carol's
    let mine = srv
        .client
        .get(srv.url("/v1/jobs?owner=me"))
        .bearer_auth(&carol)
        .send()
        .await
        .unwrap();
    assert_eq!(mine.status(), 200);
    let mine: serde_json::Value = mine.json().await.unwrap();
    let items = mine["items"].as_array().unwrap();
    assert_eq!(items.len(), 2, "{mine}");
    assert!(items.iter().all(|j| j["owner"] == "carol"), "{mine}");
    assert_eq!(
        job_total(&srv).await,
        2,
        "the third material queued nothing"
    );
    let (_, scenes) = srv.get_json("/v1/scenes").await;
    assert_eq!(
        scenes["items"].as_array().unwrap().len(),
        0,
        "no scene was stored"
    );
    srv.stop().await;
}
