//! `openapi.yaml` at the repository root is generated from the code: this test fails when the
//! file differs from what the handlers' annotations generate now.
//!
//! Regenerate it with: `cargo run -- serve --print-openapi > openapi.yaml`

#[test]
fn openapi_yaml_matches_the_code() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/openapi.yaml");
    let committed = std::fs::read_to_string(path).unwrap_or_default();
    let generated = facetfit::api::openapi_yaml_text();
    assert!(
        committed == generated,
        "openapi.yaml is out of date with the code; regenerate it with \
         `cargo run -- serve --print-openapi > openapi.yaml` and commit it"
    );
}

#[test]
fn every_operation_is_documented() {
    let doc: serde_json::Value = serde_json::from_str(&facetfit::api::openapi_json_text()).unwrap();
    assert_eq!(doc["openapi"], "3.1.0");
    let paths = doc["paths"].as_object().unwrap();
    let expected = [
        ("/v1/materials", "post"),
        ("/v1/materials", "get"),
        ("/v1/materials/{id}", "get"),
        ("/v1/materials/{id}", "delete"),
        ("/v1/jobs", "get"),
        ("/v1/jobs", "post"),
        ("/v1/jobs/{id}", "get"),
        ("/v1/jobs/{id}", "delete"),
        ("/v1/jobs/{id}/events", "get"),
        ("/v1/fits", "get"),
        ("/v1/fits/{id}", "get"),
        ("/v1/options/{key}", "get"),
        ("/healthz", "get"),
        ("/metrics", "get"),
        ("/openapi.yaml", "get"),
        ("/v1/fits/{id}/plot.svg", "get"),
        ("/v1/fits/{id}/plot.png", "get"),
        ("/v1/fits/{id}/curves.json", "get"),
        ("/v1/fits/{id}/render.png", "get"),
        ("/v1/fits/{id}/render.exr", "get"),
        ("/v1/fits/{id}/difference.png", "get"),
        ("/v1/fits/{id}/export", "get"),
        ("/v1/scenes", "get"),
        ("/v1/scenes", "post"),
        ("/v1/scenes/{id}", "get"),
        ("/v1/scenes/{id}/export", "get"),
        ("/v1/materials/{id}/render.png", "get"),
        ("/v1/materials/{id}/report.html", "get"),
        ("/v1/summary/eps.svg", "get"),
        ("/v1/summary/eps.png", "get"),
        ("/v1/summary/rmse.svg", "get"),
        ("/v1/summary/rmse.png", "get"),
        ("/", "get"),
    ];
    for (p, m) in expected {
        let op = &paths[p][m];
        assert!(op.is_object(), "{m} {p} is missing from the document");
        for (code, resp) in op["responses"].as_object().unwrap() {
            assert!(
                resp["description"].as_str().is_some_and(|d| !d.is_empty()),
                "{m} {p} response {code} has no description"
            );
        }
    }
    let n_ops: usize = paths.values().map(|p| p.as_object().unwrap().len()).sum();
    assert_eq!(
        n_ops,
        expected.len(),
        "an operation is documented but not listed here"
    );
}

mod service_support;

use service_support::*;
use std::sync::Arc;

/// A valid example value for a documented query parameter, read off its schema: the first
/// enum value, the minimum of an integer, the existing material for a sha256 pattern.
fn example_value(schema: &serde_json::Value, material: &str) -> String {
    let variants = schema["oneOf"].as_array().cloned().unwrap_or_default();
    for s in std::iter::once(schema).chain(variants.iter()) {
        if let Some(first) = s["enum"].as_array().and_then(|e| e.first()) {
            return first.as_str().unwrap().to_string();
        }
    }
    let types = match &schema["type"] {
        serde_json::Value::Array(a) => a.clone(),
        t => vec![t.clone()],
    };
    if types.iter().any(|t| t == "integer") {
        return schema["minimum"].as_i64().unwrap_or(1).to_string();
    }
    if schema["pattern"].is_string() {
        return material.to_string();
    }
    "example".to_string()
}

/// Every query parameter of openapi.yaml is `in: query`, and each list route answers each of
/// them, set to a valid example value, with a 2xx or a 4xx its operation documents.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_documented_query_url_is_answered_as_documented() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/openapi.yaml");
    let text = std::fs::read_to_string(path).unwrap();
    let doc: serde_json::Value = yaml_serde::from_str(&text).unwrap();
    let srv = TestServer::start(Arc::new(PacedFitter::new(5)), None, |_| {}).await;
    let material = srv.upload_lambertian([0.5, 0.5, 0.5]).await;
    let mut checked = 0;
    for (route, ops) in doc["paths"].as_object().unwrap() {
        for (method, op) in ops.as_object().unwrap() {
            for p in op["parameters"].as_array().into_iter().flatten() {
                let name = p["name"].as_str().unwrap();
                if p["in"] == "path" {
                    assert!(
                        route.contains(&format!("{{{name}}}")),
                        "{method} {route}: `{name}` is declared in: path but is not in the path"
                    );
                    continue;
                }
                assert_eq!(p["in"], "query", "{method} {route}: `{name}`");
                // the one required query parameter: an export needs its format
                let required = (route.as_str(), name) == ("/v1/fits/{id}/export", "format");
                assert_eq!(
                    p["required"] == true,
                    required,
                    "{method} {route}: `{name}` is optional (only an export's format is required)"
                );
                if method != "get" || route.contains('{') {
                    continue;
                }
                let value = example_value(&p["schema"], &material);
                let url = format!("{route}?{name}={value}");
                let resp = srv.get(&url).await;
                let status = resp.status();
                let documented = op["responses"]
                    .as_object()
                    .unwrap()
                    .contains_key(status.as_str());
                assert!(
                    status.is_success() || (status.is_client_error() && documented),
                    "GET {url} answered {status}: {}",
                    resp.text().await.unwrap_or_default()
                );
                checked += 1;
            }
        }
    }
    assert!(checked >= 8, "only {checked} query URLs were checked");
    srv.stop().await;
}
