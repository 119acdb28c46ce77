//! What every route of the service shares, on a real server (port 0, a real SQLite file in a
//! tempdir): problem+json for unknown routes and wrong methods, request ids, the metrics and
//! the served OpenAPI document. The routes themselves are tested by area in
//! tests/service_materials.rs, tests/service_jobs.rs and tests/service_fits.rs.
//!
//! These tests drive the queue with a fitter of known pace (tests/service_support), so what is
//! checked is the service; the real engine runs in tests/service_engine.rs.

mod service_support;

use service_support::*;
use std::sync::Arc;

/// A server whose fits take 100 ms a generation.
async fn server() -> TestServer {
    TestServer::start(Arc::new(PacedFitter::new(100)), None, |_| {}).await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn metrics_count_jobs_by_status_fits_and_attempts() {
    let srv = TestServer::start(Arc::new(PacedFitter::new(5)), None, |_| {}).await;
    srv.three_fits().await;
    let metrics = srv.get_text("/metrics").await;
    assert!(
        metrics.contains("facetfit_jobs{status=\"succeeded\"} 3"),
        "{metrics}"
    );
    assert!(metrics.contains("facetfit_queue_depth 0"));
    assert!(metrics.contains("facetfit_fit_duration_seconds_count{model=\"ggx\"} 1"));
    assert!(metrics.contains("facetfit_job_attempts_total{outcome=\"succeeded\"} 2"));
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_served_openapi_document_is_the_generated_one() {
    let srv = server().await;
    let served = srv.get_text("/openapi.yaml").await;
    assert_eq!(served, facetfit::api::openapi_yaml_text());
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unknown_route_is_a_404_problem() {
    let srv = server().await;
    assert_problem(srv.get("/nope").await, 404, "no route for GET /nope").await;
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_wrong_method_is_a_405_problem_naming_the_allowed_ones() {
    let srv = server().await;
    let r = srv.client.put(srv.url("/v1/jobs")).send().await.unwrap();
    assert_eq!(r.headers()["allow"], "GET,HEAD,POST");
    assert_problem(
        r,
        405,
        "PUT is not allowed on /v1/jobs; it takes GET, HEAD, POST",
    )
    .await;
    let r = srv.client.post(srv.url("/v1/fits/1")).send().await.unwrap();
    assert_problem(
        r,
        405,
        "POST is not allowed on /v1/fits/1; it takes GET, HEAD",
    )
    .await;
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_response_carries_a_request_id() {
    let srv = server().await;
    let c = &srv.client;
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
async fn an_unknown_query_parameter_is_a_400_naming_the_ones_the_route_takes() {
    let srv = server().await;
    assert_problem(
        srv.get("/v1/fits?materal=x").await,
        400,
        "unknown query parameter 'materal': this route takes material, model, preset",
    )
    .await;
    assert_problem(
        srv.get("/v1/materials?limt=5").await,
        400,
        "unknown query parameter 'limt': this route takes limit, offset",
    )
    .await;
    srv.stop().await;
}
