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
        ("/v1/jobs", "post"),
        ("/v1/jobs/{id}", "get"),
        ("/v1/jobs/{id}", "delete"),
        ("/v1/jobs/{id}/events", "get"),
        ("/v1/fits", "get"),
        ("/v1/fits/{id}", "get"),
        ("/healthz", "get"),
        ("/metrics", "get"),
        ("/openapi.yaml", "get"),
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
