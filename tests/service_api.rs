//! The service walkthrough on a real server (port 0, a real SQLite file in a tempdir, MERL
//! files written byte by byte): upload and dedupe, the job lifecycle with progress seen mid-run,
//! SSE, cancel, the identical-request shortcut and reuse of fitted models, the table as JSON and
//! CSV, every 4xx with its message, metrics, and shutdown that puts the running job back.
//!
//! These tests drive the queue with a fitter of known pace (tests/service_support), so what is
//! checked is the service; the real engine runs in tests/service_engine.rs.

mod service_support;

use futures_util::StreamExt;
use serde_json::json;
use service_support::*;
use std::sync::Arc;
use std::time::Duration;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn walkthrough_upload_jobs_progress_sse_table() {
    let srv = TestServer::start(Arc::new(PacedFitter::new(40)), None, |_| {}).await;
    let bytes = lambertian_merl([0.5, 0.25, 0.125]);
    let sha = sha256_hex(&bytes);

    // upload: 201 new, 200 same bytes, same id (the sha256 we computed)
    let r = srv.upload(bytes.clone()).await;
    assert_eq!(r.status(), 201);
    assert_eq!(r.headers()["location"], format!("/v1/materials/{sha}"));
    let m: serde_json::Value = r.json().await.unwrap();
    assert_eq!(m["id"], sha);
    assert_eq!(m["bytes"], MERL_BYTES);
    let r = srv.upload(bytes.clone()).await;
    assert_eq!(r.status(), 200);
    let m2: serde_json::Value = r.json().await.unwrap();
    assert_eq!(m, m2);
    let (s, list) = srv.get_json("/v1/materials").await;
    assert_eq!((s, list["total"].as_i64()), (200, Some(1)));
    // the object on disk is the upload, byte for byte, at its content address
    let on_disk = std::fs::read(
        srv.dir
            .path()
            .join("objects")
            .join(&sha[..2])
            .join(&sha[2..]),
    )
    .unwrap();
    assert!(on_disk == bytes);

    // a job: 202 with links, progress observed while running, then succeeded
    let r = srv
        .post_job(json!({"material": sha, "models": ["ggx"], "seed": 20}))
        .await;
    assert_eq!(r.status(), 202);
    let job: serde_json::Value = r.json().await.unwrap();
    let id = job["id"].as_i64().unwrap();
    assert_eq!(job["links"]["self"], format!("/v1/jobs/{id}"));
    assert_eq!(job["links"]["events"], format!("/v1/jobs/{id}/events"));
    assert_eq!(job["options"]["preset"], "fast");

    // SSE, opened while the job runs
    let sse = srv
        .client
        .get(srv.url(&format!("/v1/jobs/{id}/events")))
        .send()
        .await
        .unwrap();
    assert_eq!(sse.headers()["content-type"], "text/event-stream");
    let sse_task = tokio::spawn(async move {
        let mut text = String::new();
        let mut body = sse.bytes_stream();
        while let Some(chunk) = body.next().await {
            text.push_str(std::str::from_utf8(&chunk.unwrap()).unwrap());
        }
        text
    });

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

    // identical request (models in another order, duplicated, defaults spelt out): same job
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

    // a request whose models are partly fitted runs only the missing one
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
    // and a request whose every model is stored is succeeded at once
    let r = srv
        .post_job(json!({"material": sha, "models": ["low", "std"], "seed": 20}))
        .await;
    assert_eq!(r.status(), 200);
    let instant: serde_json::Value = r.json().await.unwrap();
    assert_eq!(instant["status"], "succeeded");
    assert_eq!(instant["fits"].as_array().unwrap().len(), 2);

    // the table as JSON: three fits, one per model, ρ as written into the file
    let (s, table) = srv.get_json(&format!("/v1/fits?material={sha}")).await;
    assert_eq!(s, 200);
    assert_eq!(table["total"], 3);
    let items = table["items"].as_array().unwrap();
    let mut models: Vec<&str> = items.iter().map(|f| f["model"].as_str().unwrap()).collect();
    models.sort();
    assert_eq!(models, ["ggx", "low", "std"]);
    for f in items {
        let rho: Vec<f64> = serde_json::from_value(f["rho"].clone()).unwrap();
        for (got, want) in rho.iter().zip([0.5, 0.25, 0.125]) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
    }
    let low = items.iter().find(|f| f["model"] == "low").unwrap();
    assert_eq!(low["specular_kind"], "A");
    assert_eq!(low["B"], 1.0);
    let (s, one) = srv.get_json(&format!("/v1/fits/{}", low["id"])).await;
    assert_eq!(s, 200);
    assert_eq!(&one, low);
    let (_, filtered) = srv.get_json("/v1/fits?model=low&preset=fast").await;
    assert_eq!(filtered["total"], 1);
    let (_, paged) = srv.get_json("/v1/fits?limit=2&offset=2").await;
    assert_eq!(paged["items"].as_array().unwrap().len(), 1);
    assert_eq!(paged["total"], 3);

    // ... and as CSV, by Accept and by ?format=csv, the same rows
    let csv_accept = srv
        .client
        .get(srv.url(&format!("/v1/fits?material={sha}")))
        .header("accept", "text/csv")
        .send()
        .await
        .unwrap();
    assert!(
        csv_accept.headers()["content-type"]
            .to_str()
            .unwrap()
            .starts_with("text/csv")
    );
    let csv_a = csv_accept.text().await.unwrap();
    let csv_b = srv
        .client
        .get(srv.url("/v1/fits?format=csv"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert_eq!(csv_a, csv_b);
    let lines: Vec<&str> = csv_a.lines().collect();
    assert_eq!(lines.len(), 4);
    let header: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(header[..4], ["id", "material", "model", "preset"]);
    for name in [
        "rho_r",
        "specular_r",
        "ni",
        "sigma",
        "gamma",
        "B",
        "C",
        "eps",
        "rmse",
        "n",
        "wall_s",
        "evaluations",
    ] {
        assert!(header.contains(&name), "CSV header lacks {name}");
    }
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    for line in &lines[1..] {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells.len(), header.len());
        assert_eq!(cells[col("material")], sha);
        assert!((cells[col("rho_g")].parse::<f64>().unwrap() - 0.25).abs() < 1e-12);
        assert_eq!(cells[col("n")], "49160");
        match cells[col("model")] {
            "low" => assert_eq!(
                (cells[col("specular_kind")], cells[col("sigma")]),
                ("A", "")
            ),
            "ggx" => assert_eq!(cells[col("gamma")], "2"),
            _ => assert_eq!(cells[col("specular_kind")], "ks"),
        }
    }

    // metrics: jobs by status and fit durations
    let metrics = srv
        .client
        .get(srv.url("/metrics"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert!(
        metrics.contains("facetfit_jobs{status=\"succeeded\"} 3"),
        "{metrics}"
    );
    assert!(metrics.contains("facetfit_queue_depth 0"));
    assert!(metrics.contains("facetfit_fit_duration_seconds_count{model=\"ggx\"} 1"));
    assert!(metrics.contains("facetfit_job_attempts_total{outcome=\"succeeded\"} 2"));

    // the served OpenAPI document is the generated one
    let served = srv
        .client
        .get(srv.url("/openapi.yaml"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert_eq!(served, facetfit::api::openapi_yaml_text());

    // deleting the material removes it, its jobs and its fits
    let r = srv
        .client
        .delete(srv.url(&format!("/v1/materials/{sha}")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 204);
    let (_, table) = srv.get_json("/v1/fits").await;
    assert_eq!(table["total"], 0);
    assert_problem(
        srv.client
            .get(srv.url(&format!("/v1/jobs/{id}")))
            .send()
            .await
            .unwrap(),
        404,
        &format!("no job {id}"),
    )
    .await;
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cancel_stops_within_a_generation() {
    // a heartbeat far slower than a generation: the cancel must reach the fit directly
    let srv = TestServer::start(Arc::new(PacedFitter::new(100)), None, |c| {
        c.jobs.heartbeat = Duration::from_secs(3)
    })
    .await;
    let bytes = lambertian_merl([0.3, 0.3, 0.3]);
    let sha = sha256_hex(&bytes);
    assert_eq!(srv.upload(bytes).await.status(), 201);
    // first job runs (long), second waits in the queue (one concurrent job)
    let a: serde_json::Value = srv
        .post_job(json!({"material": sha, "models": ["std"], "seed": 1000}))
        .await
        .json()
        .await
        .unwrap();
    let b: serde_json::Value = srv
        .post_job(json!({"material": sha, "models": ["std"], "seed": 1001}))
        .await
        .json()
        .await
        .unwrap();
    let (a_id, b_id) = (a["id"].as_i64().unwrap(), b["id"].as_i64().unwrap());
    srv.wait_job(a_id, Duration::from_secs(10), |j| j["status"] == "running")
        .await;
    tokio::time::sleep(Duration::from_millis(300)).await;

    // queued: cancelled at once
    let r = srv
        .client
        .delete(srv.url(&format!("/v1/jobs/{b_id}")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let bj: serde_json::Value = r.json().await.unwrap();
    assert_eq!(bj["status"], "cancelled");

    // running: 202, then cancelled within a generation (100 ms), well before a heartbeat (3 s)
    let t0 = std::time::Instant::now();
    let r = srv
        .client
        .delete(srv.url(&format!("/v1/jobs/{a_id}")))
        .send()
        .await
        .unwrap();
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
    let r = srv
        .client
        .delete(srv.url(&format!("/v1/jobs/{a_id}")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let r = srv
        .post_job(json!({"material": sha, "models": ["std"], "seed": 1000}))
        .await;
    assert_eq!(r.status(), 202);
    srv.stop().await;
}

/// Read one HTTP/1.1 response (head and a Content-Length body) from `s`, waiting at most
/// `wait` for each read; returns the head (lowercased) and the body.
async fn read_response(s: &mut tokio::net::TcpStream, wait: Duration) -> (String, String) {
    use tokio::io::AsyncReadExt;
    let mut out = Vec::new();
    let mut buf = vec![0u8; 4096];
    loop {
        let text = String::from_utf8_lossy(&out).to_string();
        if let Some(end) = text.find("\r\n\r\n") {
            let head = text[..end].to_ascii_lowercase();
            let len: usize = head
                .lines()
                .find_map(|l| l.strip_prefix("content-length:"))
                .map(|v| v.trim().parse().unwrap())
                .unwrap_or(0);
            if out.len() >= end + 4 + len {
                let body = String::from_utf8_lossy(&out[end + 4..end + 4 + len]).into_owned();
                return (head, body);
            }
        }
        let n = tokio::time::timeout(wait, s.read(&mut buf))
            .await
            .expect("the server did not answer in time")
            .expect("read failed");
        assert!(n > 0, "connection closed mid-response: {text}");
        out.extend_from_slice(&buf[..n]);
    }
}

/// One HTTP/1.1 chunk of the chunked transfer coding.
fn http_chunk(data: &[u8]) -> Vec<u8> {
    let mut c = format!("{:x}\r\n", data.len()).into_bytes();
    c.extend_from_slice(data);
    c.extend_from_slice(b"\r\n");
    c
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn oversize_bodies_are_drained_and_stalled_uploads_time_out() {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let limit = 1024 * 1024;
    let srv = TestServer::start(Arc::new(PacedFitter::new(100)), None, |c| {
        c.max_upload_bytes = limit;
        c.upload_idle_timeout = Duration::from_millis(300);
    })
    .await;
    let addr = srv.base.trim_start_matches("http://").to_string();
    let head = "POST /v1/materials HTTP/1.1\r\nHost: x\r\n\
                Content-Type: application/octet-stream\r\nTransfer-Encoding: chunked\r\n\r\n";
    let piece = vec![7u8; 64 * 1024];

    // 1.5 × the limit, chunked, complete: the server reads it to its end, answers 413, and the
    // same connection then serves another request
    let mut s = tokio::net::TcpStream::connect(&addr).await.unwrap();
    s.write_all(head.as_bytes()).await.unwrap();
    for _ in 0..24 {
        s.write_all(&http_chunk(&piece)).await.unwrap();
    }
    s.write_all(b"0\r\n\r\n").await.unwrap();
    let (h, body) = read_response(&mut s, Duration::from_secs(10)).await;
    assert!(h.starts_with("http/1.1 413"), "{h}");
    assert!(
        body.contains("larger than the limit of 1048576 bytes"),
        "{body}"
    );
    assert!(
        !h.contains("connection: close"),
        "a drained body keeps the connection: {h}"
    );
    s.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
        .await
        .unwrap();
    let (h, body) = read_response(&mut s, Duration::from_secs(10)).await;
    assert!(h.starts_with("http/1.1 200"), "{h}");
    assert!(body.contains("\"ok\""), "{body}");

    // the same for a JSON body past the 2 MiB limit of the other routes, sent whole without
    // waiting for an answer
    let json_body = format!("{{\"material\":\"{}\"}}", "a".repeat(3 * 1024 * 1024));
    s.write_all(
        format!(
            "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\
             Content-Length: {}\r\n\r\n{json_body}",
            json_body.len()
        )
        .as_bytes(),
    )
    .await
    .unwrap();
    let (h, body) = read_response(&mut s, Duration::from_secs(10)).await;
    assert!(h.starts_with("http/1.1 413"), "{h}");
    assert!(body.contains("2 MiB allowed for JSON bodies"), "{body}");
    assert!(!h.contains("connection: close"), "{h}");
    s.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
        .await
        .unwrap();
    let (h, _) = read_response(&mut s, Duration::from_secs(10)).await;
    assert!(h.starts_with("http/1.1 200"), "{h}");

    // past the limit and then stalled: the drain gives up after its timeout, answers 413 and
    // closes the connection
    let mut s = tokio::net::TcpStream::connect(&addr).await.unwrap();
    s.write_all(head.as_bytes()).await.unwrap();
    for _ in 0..17 {
        s.write_all(&http_chunk(&piece)).await.unwrap();
    }
    let (h, body) = read_response(&mut s, Duration::from_secs(10)).await;
    assert!(h.starts_with("http/1.1 413"), "{h}");
    assert!(body.contains("larger than the limit"), "{body}");
    assert!(h.contains("connection: close"), "{h}");
    let mut rest = [0u8; 16];
    let n = tokio::time::timeout(Duration::from_secs(10), s.read(&mut rest))
        .await
        .expect("the server did not close the connection")
        .unwrap_or(0);
    assert_eq!(
        n, 0,
        "the server closes after a body it did not read to the end"
    );

    // within the limit but stalled mid-body: 408 with the reason
    let mut s = tokio::net::TcpStream::connect(&addr).await.unwrap();
    s.write_all(
        format!(
            "POST /v1/materials HTTP/1.1\r\nHost: x\r\n\
             Content-Type: application/octet-stream\r\nContent-Length: {limit}\r\n\r\n"
        )
        .as_bytes(),
    )
    .await
    .unwrap();
    s.write_all(&piece).await.unwrap();
    let (h, body) = read_response(&mut s, Duration::from_secs(10)).await;
    assert!(h.starts_with("http/1.1 408"), "{h}");
    assert!(h.contains("content-type: application/problem+json"), "{h}");
    assert!(
        body.contains("no part of the upload body arrived for 0.3 s"),
        "{body}"
    );

    // none of it was committed, and no temporary file is left
    let (_, list) = srv.get_json("/v1/materials").await;
    assert_eq!(list["total"], 0);
    for sub in ["objects", "tmp"] {
        let n = std::fs::read_dir(srv.dir.path().join(sub)).unwrap().count();
        assert_eq!(n, 0, "{sub}/ is not empty");
    }
    srv.stop().await;
}

/// Send raw request bytes (headers only) and read what the server answers before any body.
async fn raw_request(base: &str, head: &str) -> String {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let addr = base.trim_start_matches("http://");
    let mut s = tokio::net::TcpStream::connect(addr).await.unwrap();
    s.write_all(head.as_bytes()).await.unwrap();
    let mut buf = vec![0u8; 4096];
    let mut out = Vec::new();
    while let Ok(Ok(n)) = tokio::time::timeout(Duration::from_secs(2), s.read(&mut buf)).await {
        if n == 0 {
            break;
        }
        out.extend_from_slice(&buf[..n]);
        if String::from_utf8_lossy(&out).contains("\"detail\"") {
            break;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_4xx_is_a_problem_with_an_actionable_detail() {
    let srv = TestServer::start(Arc::new(PacedFitter::new(100)), None, |_| {}).await;
    let c = &srv.client;

    // uploads: 422 with the parser's reason, 413 past the limit
    assert_problem(
        srv.upload(b"hello".to_vec()).await,
        422,
        "shorter than a MERL file",
    )
    .await;
    let mut bad_header = lambertian_merl([0.1; 3]);
    bad_header[8..12].copy_from_slice(&360i32.to_le_bytes());
    assert_problem(srv.upload(bad_header).await, 422, "not (90, 90, 180)").await;
    // Content-Length past the limit: 413 before the body is sent (as curl sees it, with
    // `Expect: 100-continue`)
    let head = raw_request(
        &srv.base,
        "POST /v1/materials HTTP/1.1\r\nHost: x\r\nContent-Type: application/octet-stream\r\n\
         Content-Length: 38797312\r\nExpect: 100-continue\r\n\r\n",
    )
    .await;
    assert!(head.starts_with("HTTP/1.1 413"), "{head}");
    assert!(head.contains("application/problem+json") && head.contains("larger than the limit"));
    // chunked (no Content-Length) past the limit: 413 too, on the first try (the server reads
    // and discards the rest of the body before it answers, so the client is never reset
    // mid-send)
    let chunks: Vec<Result<Vec<u8>, std::io::Error>> =
        (0..40).map(|_| Ok(vec![0u8; 1024 * 1024])).collect();
    let r = reqwest::Client::new()
        .post(srv.url("/v1/materials"))
        .body(reqwest::Body::wrap_stream(futures_util::stream::iter(
            chunks,
        )))
        .send()
        .await
        .expect("the chunked oversize upload must be answered, not reset");
    assert_problem(r, 413, "larger than the limit").await;
    let (_, list) = srv.get_json("/v1/materials").await;
    assert_eq!(list["total"], 0, "nothing rejected was committed");
    let leftovers = std::fs::read_dir(srv.dir.path().join("objects"))
        .unwrap()
        .count();
    assert_eq!(leftovers, 0);
    let temporaries = std::fs::read_dir(srv.dir.path().join("tmp"))
        .unwrap()
        .count();
    assert_eq!(temporaries, 0);

    // unknown routes and ids
    assert_problem(
        c.get(srv.url("/nope")).send().await.unwrap(),
        404,
        "no route for GET /nope",
    )
    .await;
    assert_problem(
        c.get(srv.url("/v1/jobs/12345")).send().await.unwrap(),
        404,
        "no job 12345",
    )
    .await;
    assert_problem(
        c.get(srv.url("/v1/jobs/abc")).send().await.unwrap(),
        404,
        "positive integers",
    )
    .await;
    assert_problem(
        c.get(srv.url("/v1/jobs/7/events")).send().await.unwrap(),
        404,
        "no job 7",
    )
    .await;
    assert_problem(
        c.delete(srv.url("/v1/jobs/7")).send().await.unwrap(),
        404,
        "no job 7",
    )
    .await;
    assert_problem(
        c.get(srv.url("/v1/fits/99")).send().await.unwrap(),
        404,
        "no fit 99",
    )
    .await;
    let missing = "0".repeat(64);
    assert_problem(
        c.get(srv.url(&format!("/v1/materials/{missing}")))
            .send()
            .await
            .unwrap(),
        404,
        "upload it with POST /v1/materials",
    )
    .await;
    assert_problem(
        c.get(srv.url("/v1/materials/xyz")).send().await.unwrap(),
        404,
        "64 lowercase hex",
    )
    .await;
    assert_problem(
        c.delete(srv.url(&format!("/v1/materials/{missing}")))
            .send()
            .await
            .unwrap(),
        404,
        "no material",
    )
    .await;
    // wrong method
    assert_problem(
        c.put(srv.url("/v1/jobs")).send().await.unwrap(),
        405,
        "PUT is not allowed on /v1/jobs",
    )
    .await;

    // job requests
    assert_problem(
        srv.post_job(json!({"material": missing})).await,
        404,
        "upload it with POST /v1/materials first",
    )
    .await;
    assert_problem(
        srv.post_job(json!({"material": "abc"})).await,
        422,
        "must be a material id",
    )
    .await;
    let bytes = lambertian_merl([0.2; 3]);
    let sha = sha256_hex(&bytes);
    assert_eq!(srv.upload(bytes).await.status(), 201);
    assert_problem(
        srv.post_job(json!({"material": sha, "models": ["phong"]}))
            .await,
        422,
        "unknown variant `phong`",
    )
    .await;
    assert_problem(
        srv.post_job(json!({"material": sha, "models": []})).await,
        422,
        "`models` is empty",
    )
    .await;
    assert_problem(
        srv.post_job(json!({"material": sha, "options": {"no_such": 1}}))
            .await,
        422,
        "unknown option `no_such`",
    )
    .await;
    assert_problem(
        srv.post_job(json!({"material": sha, "colour": 1})).await,
        422,
        "unknown field `colour`",
    )
    .await;
    assert_problem(
        srv.post_job(json!({"material": sha, "seed": -1})).await,
        422,
        "seed",
    )
    .await;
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
    let big = format!("{{\"material\":\"{}\"}}", "a".repeat(3 * 1024 * 1024));
    let r = c
        .post(srv.url("/v1/jobs"))
        .header("content-type", "application/json")
        .body(big)
        .send()
        .await
        .unwrap();
    // JSON bodies keep the 2 MiB default limit
    assert_problem(r, 413, "larger than the 2 MiB allowed for JSON bodies").await;

    // table queries
    assert_problem(
        c.get(srv.url("/v1/fits?limit=0")).send().await.unwrap(),
        422,
        "limit must be between 1 and 1000",
    )
    .await;
    assert_problem(
        c.get(srv.url("/v1/fits?offset=-1")).send().await.unwrap(),
        422,
        "offset",
    )
    .await;
    assert_problem(
        c.get(srv.url("/v1/fits?model=phong")).send().await.unwrap(),
        422,
        "model",
    )
    .await;
    assert_problem(
        c.get(srv.url("/v1/fits?material=zz")).send().await.unwrap(),
        422,
        "sha256",
    )
    .await;
    assert_problem(
        c.get(srv.url("/v1/fits?format=xml")).send().await.unwrap(),
        422,
        "format",
    )
    .await;

    // conflicts: deleting a material under a running job, cancelling a finished one
    let job: serde_json::Value = srv
        .post_job(json!({"material": sha, "models": ["ggx"], "seed": 5}))
        .await
        .json()
        .await
        .unwrap();
    let id = job["id"].as_i64().unwrap();
    assert_problem(
        c.delete(srv.url(&format!("/v1/materials/{sha}")))
            .send()
            .await
            .unwrap(),
        409,
        "cancel them",
    )
    .await;
    srv.wait_job(id, Duration::from_secs(10), |j| j["status"] == "succeeded")
        .await;
    assert_problem(
        c.delete(srv.url(&format!("/v1/jobs/{id}")))
            .send()
            .await
            .unwrap(),
        409,
        "already succeeded",
    )
    .await;

    // every response carries a request id
    let r = c.get(srv.url("/healthz")).send().await.unwrap();
    assert!(r.headers().contains_key("x-request-id"));
    let r = c
        .get(srv.url("/healthz"))
        .header("x-request-id", "abc-123")
        .send()
        .await
        .unwrap();
    assert_eq!(r.headers()["x-request-id"], "abc-123");
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn failed_attempts_retry_then_fail_with_the_error() {
    let mut fitter = PacedFitter::new(10);
    fitter.fail_first = 4;
    let srv = TestServer::start(Arc::new(fitter), None, |c| c.jobs.max_attempts = 3).await;
    let bytes = lambertian_merl([0.2; 3]);
    let sha = sha256_hex(&bytes);
    srv.upload(bytes).await;
    // first job: 3 attempts, all fail (calls 1-3)
    let a: serde_json::Value = srv
        .post_job(json!({"material": sha, "models": ["ggx"]}))
        .await
        .json()
        .await
        .unwrap();
    let a = srv
        .wait_job(a["id"].as_i64().unwrap(), Duration::from_secs(10), |j| {
            j["status"] == "failed"
        })
        .await;
    assert_eq!(a["attempts"], 3);
    assert_eq!(a["error"], "induced failure 3");
    // second job: call 4 fails, call 5 succeeds; the job succeeds on its second attempt
    let b: serde_json::Value = srv
        .post_job(json!({"material": sha, "models": ["ggx"]}))
        .await
        .json()
        .await
        .unwrap();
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
    let bytes = lambertian_merl([0.4; 3]);
    let sha = sha256_hex(&bytes);
    srv.upload(bytes).await;
    let job: serde_json::Value = srv
        .post_job(json!({"material": sha, "models": ["beckmann"], "seed": 60}))
        .await
        .json()
        .await
        .unwrap();
    let id = job["id"].as_i64().unwrap();
    srv.wait_job(id, Duration::from_secs(10), |j| j["status"] == "running")
        .await;
    // an open SSE stream must not hold the shutdown up
    let sse = srv
        .client
        .get(srv.url(&format!("/v1/jobs/{id}/events")))
        .send()
        .await
        .unwrap();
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
    let (_, table) = srv.get_json("/v1/fits").await;
    assert_eq!(table["total"], 1);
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
