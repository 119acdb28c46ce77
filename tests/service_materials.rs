//! `/v1/materials` on a real server (port 0, a real SQLite file in a tempdir, MERL files written
//! by the project's writer): upload and dedupe, the object on disk, refused uploads (invalid,
//! too large, stalled) that commit nothing, the drained bodies that keep the connection, and
//! deletion with its conflicts.

mod service_support;

use serde_json::json;
use service_support::*;
use std::sync::Arc;
use std::time::Duration;

/// A server whose fits take 100 ms a generation.
async fn server() -> TestServer {
    TestServer::start(Arc::new(PacedFitter::new(100)), None, |_| {}).await
}

/// Assert that nothing was committed: no material, no object, no temporary file.
async fn assert_nothing_stored(srv: &TestServer) {
    let (_, list) = srv.get_json("/v1/materials").await;
    assert_eq!(list["total"], 0, "nothing rejected was committed");
    for sub in ["objects", "tmp"] {
        let n = std::fs::read_dir(srv.dir.path().join(sub)).unwrap().count();
        assert_eq!(n, 0, "{sub}/ is not empty");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_upload_is_201_then_200_with_the_same_material() {
    let srv = server().await;
    let bytes = lambertian_merl(TABLE_RHO);
    let sha = sha256_hex(&bytes);
    let r = srv.upload(bytes.clone()).await;
    assert_eq!(r.status(), 201);
    assert_eq!(r.headers()["location"], format!("/v1/materials/{sha}"));
    let m: serde_json::Value = r.json().await.unwrap();
    assert_eq!(m["id"], sha);
    assert_eq!(m["bytes"], MERL_BYTES);
    let r = srv.upload(bytes).await;
    assert_eq!(r.status(), 200);
    let m2: serde_json::Value = r.json().await.unwrap();
    assert_eq!(m, m2);
    let (s, list) = srv.get_json("/v1/materials").await;
    assert_eq!((s, list["total"].as_i64()), (200, Some(1)));
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_upload_is_stored_byte_for_byte_at_its_content_address() {
    let srv = server().await;
    let bytes = lambertian_merl(TABLE_RHO);
    let sha = sha256_hex(&bytes);
    assert_eq!(srv.upload(bytes.clone()).await.status(), 201);
    let on_disk = std::fs::read(
        srv.dir
            .path()
            .join("objects")
            .join(&sha[..2])
            .join(&sha[2..]),
    )
    .unwrap();
    assert!(on_disk == bytes);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_invalid_upload_is_422_with_the_parsers_reason() {
    let srv = server().await;
    assert_problem(
        srv.upload(b"hello".to_vec()).await,
        422,
        "shorter than a MERL file",
    )
    .await;
    let mut bad_header = lambertian_merl([0.1; 3]);
    bad_header[8..12].copy_from_slice(&360i32.to_le_bytes());
    assert_problem(srv.upload(bad_header).await, 422, "not (90, 90, 180)").await;
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_upload_is_raw_bytes_octet_stream_or_undeclared_else_415() {
    let srv = server().await;
    // refused on the header, before the body is read: these bytes would otherwise be a 422
    for ct in [
        "text/plain",
        "application/x-www-form-urlencoded",
        "application/json",
    ] {
        let r = srv
            .client
            .post(srv.url("/v1/materials"))
            .header("content-type", ct)
            .body(b"not a MERL file".to_vec())
            .send()
            .await
            .unwrap();
        assert_problem(r, 415, "Content-Type: application/octet-stream").await;
    }
    assert_nothing_stored(&srv).await;
    // no Content-Type at all is the raw bytes too, and parameters do not matter
    let bytes = lambertian_merl([0.3; 3]);
    let r = srv
        .client
        .post(srv.url("/v1/materials"))
        .body(bytes.clone())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 201);
    let r = srv
        .client
        .post(srv.url("/v1/materials"))
        .header("content-type", "Application/Octet-Stream; charset=binary")
        .body(bytes)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200, "the same bytes again");
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_upload_declared_past_the_limit_is_413_before_its_body() {
    let srv = server().await;
    // as curl sees it, with `Expect: 100-continue`
    let head = raw_request(
        &srv.base,
        "POST /v1/materials HTTP/1.1\r\nHost: x\r\nContent-Type: application/octet-stream\r\n\
         Content-Length: 38797312\r\nExpect: 100-continue\r\n\r\n",
    )
    .await;
    assert!(head.starts_with("HTTP/1.1 413"), "{head}");
    assert!(head.contains("application/problem+json") && head.contains("larger than the limit"));
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_chunked_upload_past_the_limit_is_answered_413_not_reset() {
    let srv = server().await;
    // no Content-Length: 413 on the first try (the server reads and discards the rest of the
    // body before it answers, so the client is never reset mid-send)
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
    assert_nothing_stored(&srv).await;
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
        c.body_rate_window = Duration::from_millis(300);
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
    assert!(body.contains("fewer than 1024 bytes in 0.3 s"), "{body}");

    // none of it was committed, and no temporary file is left
    assert_nothing_stored(&srv).await;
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
async fn an_unknown_material_is_404() {
    let srv = server().await;
    let missing = format!("/v1/materials/{}", "0".repeat(64));
    for (path, needle) in [
        (missing.as_str(), "upload it with POST /v1/materials"),
        ("/v1/materials/xyz", "64 lowercase hex"),
    ] {
        assert_problem(srv.get(path).await, 404, needle).await;
    }
    assert_problem(srv.delete(&missing).await, 404, "no material").await;
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn deleting_a_material_under_a_live_job_is_409() {
    let srv = server().await;
    let sha = srv.upload_lambertian([0.2; 3]).await;
    let job = srv
        .post_job_json(json!({"material": sha, "models": ["ggx"], "seed": 5}))
        .await;
    assert!(job["id"].as_i64().is_some(), "{job}");
    assert_problem(
        srv.delete(&format!("/v1/materials/{sha}")).await,
        409,
        "cancel them",
    )
    .await;
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn deleting_a_material_removes_its_jobs_and_fits() {
    let srv = TestServer::start(Arc::new(PacedFitter::new(5)), None, |_| {}).await;
    let (sha, id) = srv.three_fits().await;
    let r = srv.delete(&format!("/v1/materials/{sha}")).await;
    assert_eq!(r.status(), 204);
    let (_, table) = srv.get_json("/v1/fits").await;
    assert_eq!(table["total"], 0);
    assert_problem(
        srv.get(&format!("/v1/jobs/{id}")).await,
        404,
        &format!("no job {id}"),
    )
    .await;
    srv.stop().await;
}
