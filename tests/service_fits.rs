//! `/v1/fits` on a real server: the results table as JSON (content, one fit, filters and pages)
//! and as CSV (by `Accept` and by `?format=csv`), fits told apart by seed and options key, and
//! the refused queries with their messages.
//! Each test reads the three-fit table of [`TestServer::three_fits`], fitted by the paced
//! fitter of tests/service_support, whose ρ is read off the file.

mod service_support;

use service_support::*;
use std::sync::Arc;

/// A server holding the three-fit table; returns it and the material's id.
async fn server_with_table() -> (TestServer, String) {
    let srv = TestServer::start(Arc::new(PacedFitter::new(5)), None, |_| {}).await;
    let (sha, _) = srv.three_fits().await;
    (srv, sha)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_table_holds_one_fit_per_model_with_the_files_albedo() {
    let (srv, sha) = server_with_table().await;
    let (s, table) = srv.get_json(&format!("/v1/fits?material={sha}")).await;
    assert_eq!(s, 200);
    assert_eq!(table["total"], 3);
    let items = table["items"].as_array().unwrap();
    let mut models: Vec<&str> = items.iter().map(|f| f["model"].as_str().unwrap()).collect();
    models.sort();
    assert_eq!(models, ["ggx", "low", "std"]);
    for f in items {
        let rho: Vec<f64> = serde_json::from_value(f["rho"].clone()).unwrap();
        for (got, want) in rho.iter().zip(TABLE_RHO) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
    }
    let low = items.iter().find(|f| f["model"] == "low").unwrap();
    assert_eq!(low["specular_kind"], "A");
    assert_eq!(low["B"], 1.0);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_fit_is_served_alone_as_the_table_shows_it() {
    let (srv, sha) = server_with_table().await;
    let (_, table) = srv.get_json(&format!("/v1/fits?material={sha}")).await;
    let low = table["items"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["model"] == "low")
        .unwrap();
    let (s, one) = srv.get_json(&format!("/v1/fits/{}", low["id"])).await;
    assert_eq!(s, 200);
    assert_eq!(&one, low);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_table_filters_by_model_and_preset_and_pages() {
    let (srv, _) = server_with_table().await;
    let (_, filtered) = srv.get_json("/v1/fits?model=low&preset=fast").await;
    assert_eq!(filtered["total"], 1);
    let (_, paged) = srv.get_json("/v1/fits?limit=2&offset=2").await;
    assert_eq!(paged["items"].as_array().unwrap().len(), 1);
    assert_eq!(paged["total"], 3);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_table_is_csv_by_accept_and_by_format() {
    let (srv, sha) = server_with_table().await;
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
    let csv_b = srv.get_text("/v1/fits?format=csv").await;
    assert_eq!(csv_a, csv_b);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_csv_table_has_a_header_and_a_row_per_fit() {
    let (srv, sha) = server_with_table().await;
    let csv = srv.get_text("/v1/fits?format=csv").await;
    let lines: Vec<&str> = csv.lines().collect();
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
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fits_with_other_seeds_are_told_apart_filtered_and_their_options_resolved() {
    let srv = TestServer::start(Arc::new(PacedFitter::new(5)), None, |_| {}).await;
    let sha = srv.upload_lambertian(TABLE_RHO).await;
    let mut jobs = Vec::new();
    for seed in [1, 2] {
        let job = srv
            .fit_to_success(serde_json::json!({"material": sha, "models": ["ggx"], "seed": seed}))
            .await;
        jobs.push(job["id"].as_i64().unwrap());
    }
    let (_, table) = srv.get_json(&format!("/v1/fits?material={sha}")).await;
    let rows = table["items"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(
        (rows[0]["seed"].as_u64(), rows[1]["seed"].as_u64()),
        (Some(1), Some(2))
    );
    let keys: Vec<&str> = rows
        .iter()
        .map(|f| f["options_key"].as_str().unwrap())
        .collect();
    assert_ne!(keys[0], keys[1], "other options, other keys");
    for (row, key) in rows.iter().zip(&keys) {
        assert_eq!(key.len(), 12);
        // the key resolves to the very options the row shows
        let (s, opts) = srv
            .get_json(row["links"]["options"].as_str().unwrap())
            .await;
        assert_eq!(s, 200);
        assert_eq!(opts["options_key"], *key);
        assert_eq!(opts["options"], row["options"]);
        assert_eq!(opts["seed"], row["seed"]);
        let (_, by_link) = srv.get_json(opts["links"]["fits"].as_str().unwrap()).await;
        assert_eq!(by_link["items"][0]["id"], row["id"]);
    }
    // each filter picks out one row
    for query in [
        "seed=2".to_string(),
        format!("options_key={}", keys[1]),
        format!("job={}", jobs[1]),
    ] {
        let (_, t) = srv.get_json(&format!("/v1/fits?{query}")).await;
        assert_eq!(t["total"], 1, "{query}");
        assert_eq!(t["items"][0]["id"], rows[1]["id"], "{query}");
    }
    let (_, none) = srv.get_json("/v1/fits?seed=3&model=ggx").await;
    assert_eq!(none["total"], 0);
    // the CSV rows differ in the same cells
    let csv = srv
        .get_text(&format!("/v1/fits?material={sha}&format=csv"))
        .await;
    let lines: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    let col = |n: &str| lines[0].iter().position(|h| *h == n).unwrap();
    for (line, (row, key)) in lines[1..].iter().zip(rows.iter().zip(&keys)) {
        assert_eq!(line[col("seed")], row["seed"].to_string());
        assert_eq!(line[col("options_key")], *key);
        assert_eq!(line[col("job_id")], row["job_id"].to_string());
    }
    assert_problem(
        srv.get("/v1/options/abc").await,
        404,
        "12 lowercase hex digits",
    )
    .await;
    assert_problem(srv.get("/v1/options/000000000000").await, 404, "no options").await;
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_invalid_table_query_is_422_naming_the_parameter() {
    let srv = TestServer::start(Arc::new(PacedFitter::new(100)), None, |_| {}).await;
    for (query, needle) in [
        ("limit=0", "limit must be between 1 and 1000"),
        ("offset=-1", "offset"),
        ("model=phong", "model"),
        ("material=zz", "sha256"),
        ("format=xml", "format"),
        ("seed=-1", "seed"),
        (
            "options_key=xyz",
            "options_key must be 12 lowercase hex digits",
        ),
        ("job=0", "job must be a job id"),
    ] {
        let r = srv.get(&format!("/v1/fits?{query}")).await;
        assert_problem(r, 422, needle).await;
    }
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unknown_fit_id_is_404() {
    let srv = TestServer::start(Arc::new(PacedFitter::new(100)), None, |_| {}).await;
    assert_problem(srv.get("/v1/fits/99").await, 404, "no fit 99").await;
    srv.stop().await;
}
