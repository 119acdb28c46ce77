//! `/v1/jobs` on a real server (port 0, a real SQLite file in a tempdir, MERL files written by
//! the project's writer): the lifecycle with progress seen mid-run, server-sent events, the
//! identical-request shortcut and reuse of fitted models, cancel, retries, shutdown and restart,
//! the demo, and every refused job request with its message.
//!
//! These tests drive the queue with a fitter of known pace (tests/service_support), so what is
//! checked is the service; the real engine runs in tests/service_engine.rs.

mod service_support;

use futures_util::StreamExt;
use serde_json::json;
use service_support::*;
use std::sync::Arc;
use std::time::Duration;

/// A server whose fits take 40 ms a generation (a seed-20 fit runs 1 s per model).
async fn paced_server() -> TestServer {
    TestServer::start(Arc::new(PacedFitter::new(40)), None, |_| {}).await
}

/// A server with a fitted `ggx` model (seed 20) of a Lambertian material; returns the server,
/// the material's id and the job's id.
async fn server_with_ggx_fit() -> (TestServer, String, i64) {
    let srv = TestServer::start(Arc::new(PacedFitter::new(5)), None, |_| {}).await;
    let sha = srv.upload_lambertian(TABLE_RHO).await;
    let job = srv
        .fit_to_success(json!({"material": sha, "models": ["ggx"], "seed": 20}))
        .await;
    let id = job["id"].as_i64().unwrap();
    (srv, sha, id)
}

/// A paced server that has just been asked to fit `ggx` (seed 20) to a Lambertian material;
/// returns the server and the answer to the job request.
async fn server_fitting_ggx() -> (TestServer, reqwest::Response) {
    let srv = paced_server().await;
    let sha = srv.upload_lambertian(TABLE_RHO).await;
    let r = srv
        .post_job(json!({"material": sha, "models": ["ggx"], "seed": 20}))
        .await;
    (srv, r)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_reports_progress_while_it_runs_and_its_fit_when_done() {
    let (srv, r) = server_fitting_ggx().await;
    assert_eq!(r.status(), 202);
    let job: serde_json::Value = r.json().await.unwrap();
    let id = job["id"].as_i64().unwrap();
    assert_eq!(job["links"]["self"], format!("/v1/jobs/{id}"));
    assert_eq!(job["links"]["events"], format!("/v1/jobs/{id}/events"));
    assert_eq!(job["options"]["preset"], "fast");

    let mid = srv
        .wait_job(id, Duration::from_secs(10), |j| {
            j["status"] == "running" && j["progress"]["generation"].as_u64().unwrap_or(0) >= 2
        })
        .await;
    assert_eq!(mid["progress"]["model"], "ggx");
    assert!(mid["progress"]["best_eps"].as_f64().unwrap() > 0.0);
    assert!(mid["fits"].as_array().unwrap().is_empty());
    let done = srv
        .wait_job(id, Duration::from_secs(10), |j| j["status"] == "succeeded")
        .await;
    assert_eq!(done["fits"].as_array().unwrap().len(), 1);
    assert_eq!(done["attempts"], 1);
    // a finished job shows its account, not its last heartbeat
    assert!(done["progress"].is_null(), "{done}");
    assert!(mid["summary"].is_null());
    let summary = &done["summary"];
    assert_eq!(summary["fitted"], json!(["ggx"]));
    assert_eq!(summary["unfitted"], json!([]));
    let (_, fit) = srv.get_json(&format!("/v1/fits/{}", done["fits"][0])).await;
    assert_eq!(summary["evaluations"], fit["evaluations"]);
    assert_eq!(
        summary["evaluations"], 2500,
        "25 generations of 100 (the paced fitter)"
    );
    assert_eq!(summary["best_eps"], fit["eps"]);
    let ran_ms = done["finished_at_ms"].as_i64().unwrap() - done["started_at_ms"].as_i64().unwrap();
    assert_eq!(summary["seconds"].as_f64(), Some(ran_ms as f64 / 1000.0));
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_event_stream_sends_job_events_then_done() {
    let (srv, r) = server_fitting_ggx().await;
    let job: serde_json::Value = r.json().await.unwrap();
    let id = job["id"].as_i64().unwrap();

    // opened while the job runs
    let sse = srv.get(&format!("/v1/jobs/{id}/events")).await;
    assert_eq!(sse.headers()["content-type"], "text/event-stream");
    let sse_task = tokio::spawn(async move {
        let mut text = String::new();
        let mut body = sse.bytes_stream();
        while let Some(chunk) = body.next().await {
            text.push_str(std::str::from_utf8(&chunk.unwrap()).unwrap());
        }
        text
    });

    srv.wait_job(id, Duration::from_secs(10), |j| j["status"] == "succeeded")
        .await;
    let sse_text = tokio::time::timeout(Duration::from_secs(5), sse_task)
        .await
        .expect("the SSE stream did not end after the job finished")
        .unwrap();
    let events: Vec<&str> = sse_text
        .lines()
        .filter_map(|l| l.strip_prefix("event: "))
        .collect();
    assert!(
        events.iter().filter(|e| **e == "job").count() >= 2,
        "{sse_text}"
    );
    assert_eq!(events.last(), Some(&"done"));
    let last_data = sse_text
        .lines()
        .filter_map(|l| l.strip_prefix("data: "))
        .next_back()
        .unwrap();
    let last: serde_json::Value = serde_json::from_str(last_data).unwrap();
    assert_eq!(last["status"], "succeeded");
    assert!(sse_text.contains("\"status\":\"running\""));
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_identical_request_returns_the_existing_job() {
    let (srv, sha, id) = server_with_ggx_fit().await;
    // models duplicated, defaults spelt out: the same request
    let r = srv
        .post_job(
            json!({"material": sha, "models": ["ggx", "ggx"], "seed": 20,
                          "preset": "fast", "options": {}}),
        )
        .await;
    assert_eq!(r.status(), 200);
    let same: serde_json::Value = r.json().await.unwrap();
    assert_eq!(same["id"], id);
    assert_eq!(same["status"], "succeeded");
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_partly_fitted_request_runs_only_the_missing_models() {
    let (srv, sha, _) = server_with_ggx_fit().await;
    let r = srv
        .post_job(json!({"material": sha, "models": ["std", "ggx", "low"], "seed": 20}))
        .await;
    assert_eq!(r.status(), 202);
    let more: serde_json::Value = r.json().await.unwrap();
    assert_eq!(more["pending_models"], json!(["std", "low"]));
    let more_id = more["id"].as_i64().unwrap();
    let more_done = srv
        .wait_job(more_id, Duration::from_secs(20), |j| {
            j["status"] == "succeeded"
        })
        .await;
    assert_eq!(more_done["fits"].as_array().unwrap().len(), 3);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_request_whose_models_are_all_stored_succeeds_at_once() {
    let (srv, sha, _) = server_with_ggx_fit().await;
    srv.fit_to_success(json!({"material": sha, "models": ["std", "ggx", "low"], "seed": 20}))
        .await;
    let r = srv
        .post_job(json!({"material": sha, "models": ["low", "std"], "seed": 20}))
        .await;
    assert_eq!(r.status(), 200);
    let instant: serde_json::Value = r.json().await.unwrap();
    assert_eq!(instant["status"], "succeeded");
    assert_eq!(instant["fits"].as_array().unwrap().len(), 2);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cancel_stops_within_a_generation() {
    // a heartbeat far slower than a generation: the cancel must reach the fit directly
    let srv = TestServer::start(Arc::new(PacedFitter::new(100)), None, |c| {
        c.jobs.heartbeat = Duration::from_secs(3)
    })
    .await;
    let sha = srv.upload_lambertian([0.3, 0.3, 0.3]).await;
    // first job runs (long), second waits in the queue (one concurrent job)
    let a = srv
        .post_job_json(json!({"material": sha, "models": ["std"], "seed": 1000}))
        .await;
    let b = srv
        .post_job_json(json!({"material": sha, "models": ["std"], "seed": 1001}))
        .await;
    let (a_id, b_id) = (a["id"].as_i64().unwrap(), b["id"].as_i64().unwrap());
    srv.wait_job(a_id, Duration::from_secs(10), |j| j["status"] == "running")
        .await;
    tokio::time::sleep(Duration::from_millis(300)).await;

    // queued: cancelled at once
    let r = srv.delete(&format!("/v1/jobs/{b_id}")).await;
    assert_eq!(r.status(), 200);
    let bj: serde_json::Value = r.json().await.unwrap();
    assert_eq!(bj["status"], "cancelled");
    assert_eq!(bj["summary"]["unfitted"], json!(["std"]));
    assert!(bj["summary"]["seconds"].is_null(), "it never ran: {bj}");

    // running: 202, then cancelled within a generation (100 ms), well before a heartbeat (3 s)
    let t0 = std::time::Instant::now();
    let r = srv.delete(&format!("/v1/jobs/{a_id}")).await;
    assert_eq!(r.status(), 202);
    let aj: serde_json::Value = r.json().await.unwrap();
    assert_eq!(aj["cancel_requested"], true);
    let end = srv
        .wait_job(a_id, Duration::from_secs(5), |j| j["status"] == "cancelled")
        .await;
    assert!(
        t0.elapsed() < Duration::from_secs(1),
        "took {:?}",
        t0.elapsed()
    );
    assert_eq!(end["cancel_requested"], true);
    let (_, table) = srv.get_json("/v1/fits").await;
    assert_eq!(table["total"], 0, "a cancelled fit stores nothing");

    // cancelling again is harmless; a cancelled job does not block a new identical request
    let r = srv.delete(&format!("/v1/jobs/{a_id}")).await;
    assert_eq!(r.status(), 200);
    let r = srv
        .post_job(json!({"material": sha, "models": ["std"], "seed": 1000}))
        .await;
    assert_eq!(r.status(), 202);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn jobs_are_listed_newest_first_by_status_and_material_in_cursor_pages() {
    let srv = TestServer::start(Arc::new(PacedFitter::new(5)), None, |_| {}).await;
    let a = srv.upload_lambertian([0.2; 3]).await;
    let b = srv.upload_lambertian([0.4; 3]).await;
    let mut ids = Vec::new();
    for (sha, seed) in [(&a, 1), (&b, 2), (&a, 3)] {
        let job = srv
            .fit_to_success(json!({"material": sha, "models": ["ggx"], "seed": seed}))
            .await;
        ids.push(job["id"].as_i64().unwrap());
    }
    // a fourth job is cancelled at once: still queued (200) or already claimed by the idle
    // worker (202, it stops within a generation), as the race goes; either way it ends
    // cancelled
    let q = srv
        .post_job_json(json!({"material": b, "models": ["ggx"], "seed": 1000}))
        .await;
    let q_id = q["id"].as_i64().unwrap();
    let cancel = srv.delete(&format!("/v1/jobs/{q_id}")).await.status();
    assert!(cancel == 200 || cancel == 202, "cancel answered {cancel}");
    srv.wait_job(q_id, Duration::from_secs(10), |j| {
        j["status"] == "cancelled"
    })
    .await;
    ids.push(q_id);

    let ids_of = |page: &serde_json::Value| -> Vec<i64> {
        page["items"]
            .as_array()
            .unwrap()
            .iter()
            .map(|j| j["id"].as_i64().unwrap())
            .collect()
    };
    // every job once, newest first, two per page
    let mut seen = Vec::new();
    let mut path = "/v1/jobs?limit=2".to_string();
    loop {
        let (s, page) = srv.get_json(&path).await;
        assert_eq!(s, 200, "{page}");
        seen.extend(ids_of(&page));
        match page["next_cursor"].as_str() {
            Some(c) => path = format!("/v1/jobs?limit=2&cursor={c}"),
            None => break,
        }
    }
    let mut newest_first = ids.clone();
    newest_first.reverse();
    assert_eq!(seen, newest_first);
    let (_, of_a) = srv.get_json(&format!("/v1/jobs?material={a}")).await;
    assert_eq!(ids_of(&of_a), [ids[2], ids[0]]);
    let (_, done_b) = srv
        .get_json(&format!("/v1/jobs?material={b}&status=succeeded"))
        .await;
    assert_eq!(ids_of(&done_b), [ids[1]]);
    let (_, cancelled) = srv.get_json("/v1/jobs?status=cancelled").await;
    assert_eq!(ids_of(&cancelled), [q_id]);
    // a listed job is the job as GET /v1/jobs/{id} shows it
    let (_, one) = srv.get_json(&format!("/v1/jobs/{}", ids[1])).await;
    assert_eq!(done_b["items"][0], one);

    for (query, status, needle) in [
        (
            "cursor=abc",
            422,
            "cursor must be the next_cursor of a previous page",
        ),
        ("status=done", 422, "status"),
        ("material=zz", 422, "sha256"),
        ("limit=0", 422, "limit must be between 1 and 1000"),
        (
            "offset=2",
            400,
            "this route takes status, material, limit, cursor",
        ),
    ] {
        assert_problem(srv.get(&format!("/v1/jobs?{query}")).await, status, needle).await;
    }
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cancelling_a_finished_job_is_409() {
    let (srv, _, id) = server_with_ggx_fit().await;
    assert_problem(
        srv.delete(&format!("/v1/jobs/{id}")).await,
        409,
        "already succeeded",
    )
    .await;
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn failed_attempts_retry_then_fail_with_the_error() {
    let mut fitter = PacedFitter::new(10);
    fitter.fail_first = 4;
    let srv = TestServer::start(Arc::new(fitter), None, |c| c.jobs.max_attempts = 3).await;
    let sha = srv.upload_lambertian([0.2; 3]).await;
    // first job: 3 attempts, all fail (calls 1-3)
    let a = srv
        .post_job_json(json!({"material": sha, "models": ["ggx"]}))
        .await;
    let a = srv
        .wait_job(a["id"].as_i64().unwrap(), Duration::from_secs(10), |j| {
            j["status"] == "failed"
        })
        .await;
    assert_eq!(a["attempts"], 3);
    assert_eq!(a["error"], "induced failure 3");
    // second job: call 4 fails, call 5 succeeds; the job succeeds on its second attempt
    let b = srv
        .post_job_json(json!({"material": sha, "models": ["ggx"]}))
        .await;
    assert_ne!(
        b["id"], a["id"],
        "a failed job does not shortcut a new request"
    );
    let b = srv
        .wait_job(b["id"].as_i64().unwrap(), Duration::from_secs(10), |j| {
            j["status"] == "succeeded"
        })
        .await;
    assert_eq!(b["attempts"], 2);
    assert_eq!(
        b["error"], "induced failure 4",
        "the earlier error stays on record"
    );
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_puts_the_running_job_back_and_a_restart_finishes_it() {
    let dir = Arc::new(tempfile::tempdir().unwrap());
    let srv = TestServer::start(Arc::new(PacedFitter::new(50)), Some(dir.clone()), |_| {}).await;
    let sha = srv.upload_lambertian([0.4; 3]).await;
    let job = srv
        .post_job_json(json!({"material": sha, "models": ["beckmann"], "seed": 60}))
        .await;
    let id = job["id"].as_i64().unwrap();
    srv.wait_job(id, Duration::from_secs(10), |j| j["status"] == "running")
        .await;
    // an open SSE stream must not hold the shutdown up
    let sse = srv.get(&format!("/v1/jobs/{id}/events")).await;
    let took = srv.stop().await;
    assert!(took < Duration::from_secs(10), "shutdown took {took:?}");
    drop(sse);

    let srv = TestServer::start(Arc::new(PacedFitter::new(5)), Some(dir), |_| {}).await;
    let (_, j) = srv.get_json(&format!("/v1/jobs/{id}")).await;
    assert_ne!(j["status"], "failed");
    let j = srv
        .wait_job(id, Duration::from_secs(10), |j| j["status"] == "succeeded")
        .await;
    assert_eq!(
        j["attempts"], 1,
        "a shutdown does not count as a failed attempt"
    );
    assert_eq!(j["interruptions"], 1, "it counts as an interruption");
    let (_, table) = srv.get_json("/v1/fits").await;
    assert_eq!(table["total"], 1);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn models_finished_before_a_shutdown_are_kept_and_not_fitted_again() {
    let dir = Arc::new(tempfile::tempdir().unwrap());
    let srv = TestServer::start(Arc::new(PacedFitter::new(60)), Some(dir.clone()), |_| {}).await;
    let sha = srv.upload_lambertian([0.4; 3]).await;
    let job = srv
        .post_job_json(json!({"material": sha, "models": ["ggx", "low", "std"], "seed": 0}))
        .await;
    let id = job["id"].as_i64().unwrap();
    // each model takes 5 generations of 60 ms: stop once the first is stored
    let t0 = std::time::Instant::now();
    loop {
        let (_, table) = srv.get_json("/v1/fits").await;
        if table["total"] == 1 {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(10), "{table}");
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let (_, mid) = srv.get_json(&format!("/v1/jobs/{id}")).await;
    assert_eq!(mid["status"], "running", "{mid}");
    let (_, table) = srv.get_json("/v1/fits").await;
    let first = table["items"][0].clone();
    srv.stop().await;
    // (a second model may have finished before the shutdown reached the fit)
    let restart_ms = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_millis() as i64;

    let fitter = Arc::new(PacedFitter::new(5));
    let srv = TestServer::start(fitter.clone(), Some(dir), |_| {}).await;
    let j = srv
        .wait_job(id, Duration::from_secs(10), |j| j["status"] == "succeeded")
        .await;
    assert_eq!(
        (j["attempts"].as_i64(), j["interruptions"].as_i64()),
        (Some(1), Some(1)),
        "{j}"
    );
    let (_, table) = srv.get_json("/v1/fits").await;
    assert_eq!(table["total"], 3, "{table}");
    assert_eq!(
        table["items"][0], first,
        "the first model is kept as stored before"
    );
    let left: Vec<&str> = table["items"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["created_at_ms"].as_i64().unwrap() >= restart_ms)
        .map(|f| f["model"].as_str().unwrap())
        .collect();
    let asked = fitter.asked.lock().unwrap().clone();
    assert_eq!(asked.len(), 1, "{asked:?}");
    let mut asked: Vec<&str> = asked[0].iter().map(|m| m.name()).collect();
    asked.sort();
    let mut left = left;
    left.sort();
    assert!(left.len() < 3 && !left.is_empty(), "{table}");
    assert_eq!(asked, left, "only the models left are fitted");
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn demo_stores_a_synthesised_material_and_fits_it() {
    let srv = TestServer::start(Arc::new(PacedFitter::new(5)), None, |c| c.demo = true).await;
    let (_, list) = srv.get_json("/v1/materials").await;
    assert_eq!(list["total"], 1);
    let m = &list["items"][0];
    assert!(m["name"].as_str().unwrap().starts_with("demo"));
    assert_eq!(m["bytes"], MERL_BYTES);
    let job = srv
        .wait_job(1, Duration::from_secs(20), |j| j["status"] == "succeeded")
        .await;
    assert_eq!(job["material"], m["id"]);
    assert_eq!(job["fits"].as_array().unwrap().len(), 4, "all four models");
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unknown_job_ids_are_404() {
    let srv = paced_server().await;
    for (path, needle) in [
        ("/v1/jobs/12345", "no job 12345"),
        ("/v1/jobs/abc", "positive integers"),
        ("/v1/jobs/7/events", "no job 7"),
    ] {
        assert_problem(srv.get(path).await, 404, needle).await;
    }
    assert_problem(srv.delete("/v1/jobs/7").await, 404, "no job 7").await;
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_on_a_missing_or_malformed_material_id_is_refused() {
    let srv = paced_server().await;
    for (material, status, needle) in [
        (
            "0".repeat(64),
            404,
            "upload it with POST /v1/materials first",
        ),
        ("abc".into(), 422, "must be a material id"),
    ] {
        let r = srv.post_job(json!({ "material": material })).await;
        assert_problem(r, status, needle).await;
    }
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_invalid_job_request_is_422_with_the_reason() {
    let srv = paced_server().await;
    let sha = srv.upload_lambertian([0.2; 3]).await;
    for (body, needle) in [
        (
            json!({"material": sha, "models": ["phong"]}),
            "unknown variant `phong`",
        ),
        (json!({"material": sha, "models": []}), "`models` is empty"),
        (
            json!({"material": sha, "options": {"no_such": 1}}),
            "unknown option `no_such`",
        ),
        (
            json!({"material": sha, "colour": 1}),
            "unknown field `colour`",
        ),
        (json!({"material": sha, "seed": -1}), "seed"),
    ] {
        assert_problem(srv.post_job(body).await, 422, needle).await;
    }
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_body_must_be_declared_json_and_parse() {
    let srv = paced_server().await;
    let c = &srv.client;
    let r = c
        .post(srv.url("/v1/jobs"))
        .header("content-type", "application/json")
        .body("{not json")
        .send()
        .await
        .unwrap();
    assert_problem(r, 400, "").await;
    let r = c.post(srv.url("/v1/jobs")).body("{}").send().await.unwrap();
    assert_problem(r, 415, "application/json").await;
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_body_past_2_mib_is_413() {
    let srv = paced_server().await;
    let big = format!("{{\"material\":\"{}\"}}", "a".repeat(3 * 1024 * 1024));
    let r = srv
        .client
        .post(srv.url("/v1/jobs"))
        .header("content-type", "application/json")
        .body(big)
        .send()
        .await
        .unwrap();
    // JSON bodies keep the 2 MiB default limit
    assert_problem(r, 413, "larger than the 2 MiB allowed for JSON bodies").await;
    srv.stop().await;
}
