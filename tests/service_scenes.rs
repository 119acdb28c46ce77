//! `/v1/scenes` on a real server (port 0):
//! - a Mitsuba 3 scene asks the fitter for GGX and Beckmann only (2 models per material, not
//!   4), answers 202 with each material's queued job, shows progress per material, and once
//!   ready exports one file for the whole scene: one `<bsdf id=alias>` per material whose α and
//!   diffuse are the documented mapping of the chosen (best-ε) fit, read back from
//!   `/v1/fits/{id}`; pbrt-v4, glTF and Blender files name every alias, and the pbrt-v4 one
//!   says Beckmann has no pbrt-v4 equivalent where Beckmann won;
//! - a second identical scene queues no job and answers with the same jobs and fits;
//! - materials fitted before queue nothing; a domain scene fits anew under another options
//!   key, and a second domain scene reuses those fits; a height-correlated scene's Mitsuba file
//!   says its G differs from Mitsuba's separable one;
//! - an export while fits run is 409 naming the materials; bad manifests are 422 (404 for an
//!   unknown material) naming the field;
//! - an export-only scene makes no picture; a renders scene makes the renders, and the GET of
//!   its render link is then a cache hit; a report scene also makes its fit's curves and
//!   difference image, which are then cache hits too.

mod service_support;

use facetfit::jobs::Engine;
use serde_json::{Value, json};
use service_support::*;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

fn cheap() -> Value {
    json!({"samples": {"n_incidence": 6, "n_outgoing": 200}, "population": 8, "polish_evals": 60})
}

async fn post_scene(srv: &TestServer, body: Value) -> reqwest::Response {
    srv.client
        .post(srv.url("/v1/scenes"))
        .json(&body)
        .send()
        .await
        .expect("POST /v1/scenes")
}

async fn post_scene_json(srv: &TestServer, body: Value) -> Value {
    let r = post_scene(srv, body).await;
    assert_eq!(r.status(), 202);
    assert!(r.headers().get("location").is_some());
    r.json().await.expect("scene JSON")
}

async fn wait_ready(srv: &TestServer, id: i64) -> Value {
    let t0 = Instant::now();
    loop {
        let (s, v) = srv.get_json(&format!("/v1/scenes/{id}")).await;
        assert_eq!(s, 200, "{v}");
        if v["status"] == "ready" {
            return v;
        }
        assert_ne!(v["status"], "failed", "{v}");
        assert!(t0.elapsed() < Duration::from_secs(60), "never ready: {v}");
        tokio::time::sleep(Duration::from_millis(30)).await;
    }
}

async fn job_count(srv: &TestServer) -> usize {
    let (s, v) = srv.get_json("/v1/jobs?limit=1000").await;
    assert_eq!(s, 200);
    v["items"].as_array().expect("items").len()
}

fn header(r: &reqwest::Response, name: &str) -> Option<String> {
    r.headers()
        .get(name)
        .map(|v| v.to_str().expect("ASCII").to_string())
}

/// The Mitsuba blocks of a file: id → (distribution, alpha, diffuse colour text).
fn mitsuba_blocks(xml: &str) -> Vec<(String, String, f64, String)> {
    xml.split("<bsdf type=\"blendbsdf\" id=\"")
        .skip(1)
        .map(|b| {
            let id = b.split('"').next().expect("id").to_string();
            let attr = |name: &str| {
                let tag = format!("name=\"{name}\" value=\"");
                let rest = b.split(&tag).nth(1).expect(name);
                rest.split('"').next().expect("value").to_string()
            };
            let alpha: f64 = attr("alpha").parse().expect("alpha");
            (id, attr("distribution"), alpha, attr("color"))
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_mitsuba_scene_fits_two_models_and_exports_one_bsdf_per_alias() {
    let srv = TestServer::start(Arc::new(Engine), None, |c| c.jobs.fit_threads = 0).await;
    let mut shas = Vec::new();
    for sigma in [0.12, 0.3] {
        let bytes = ggx_merl(sigma);
        shas.push(sha256_hex(&bytes));
        assert_eq!(srv.upload(bytes).await.status(), 201);
    }
    let manifest = json!({"name": "shelf", "renderer": "mitsuba3",
        "materials": [{"material": shas[0], "as": "bottle"}, {"material": shas[1], "as": "cup"}],
        "seed": 1, "options": cheap()});
    let jobs_before = job_count(&srv).await;
    let first = post_scene_json(&srv, manifest.clone()).await;
    assert_eq!(first["renderer"], "mitsuba3");
    assert_eq!(first["models"], json!(["ggx", "beckmann"]));
    assert_eq!(first["counts"]["queued_jobs"], 2);
    for m in first["materials"].as_array().expect("materials") {
        assert_eq!(m["queued"], true, "{m}");
        assert_eq!(m["reused_fits"], json!([]), "{m}");
        let job = m["job"].as_i64().expect("a job");
        let (_, j) = srv.get_json(&format!("/v1/jobs/{job}")).await;
        assert_eq!(j["models"], json!(["ggx", "beckmann"]), "{j}");
    }
    assert_eq!(job_count(&srv).await, jobs_before + 2);
    let id = first["id"].as_i64().expect("id");
    let ready = wait_ready(&srv, id).await;
    let mut chosen = Vec::new();
    for m in ready["materials"].as_array().expect("materials") {
        let fits = m["fits"].as_array().expect("fits");
        let models: Vec<&str> = fits.iter().map(|f| f["model"].as_str().unwrap()).collect();
        assert_eq!(models.len(), 2, "{m}");
        assert!(
            models.contains(&"ggx") && models.contains(&"beckmann"),
            "{m}"
        );
        let best = fits
            .iter()
            .min_by(|a, b| {
                a["eps"]
                    .as_f64()
                    .unwrap()
                    .total_cmp(&b["eps"].as_f64().unwrap())
            })
            .expect("a fit");
        assert_eq!(m["chosen_fit"], best["id"], "{m}");
        let (_, row) = srv.get_json(best["href"].as_str().unwrap()).await;
        chosen.push((m["as"].as_str().unwrap().to_string(), row));
    }

    // the whole scene in the renderer's format (the default)
    let r = srv.get(&format!("/v1/scenes/{id}/export")).await;
    assert_eq!(r.status(), 200);
    assert_eq!(
        header(&r, "content-type").as_deref(),
        Some("application/xml")
    );
    assert_eq!(
        header(&r, "content-disposition").as_deref(),
        Some("attachment; filename=\"shelf.xml\"")
    );
    let note = header(&r, "x-facetfit-note").expect("notes: the choice between two models");
    assert!(
        note.contains("bottle: exported the") && note.contains("cup: exported the"),
        "{note}"
    );
    let xml = r.text().await.expect("body");
    let blocks = mitsuba_blocks(&xml);
    assert_eq!(blocks.len(), 2, "one bsdf per material: {xml}");
    for ((id, dist, alpha, colour), (alias, row)) in blocks.iter().zip(&chosen) {
        assert_eq!(id, alias);
        assert_eq!(dist, row["model"].as_str().unwrap());
        assert_eq!(*alpha, row["sigma"].as_f64().unwrap(), "α = σ");
        let rho: Vec<f64> = (0..3).map(|c| row["rho"][c].as_f64().unwrap()).collect();
        let want: Vec<String> = rho.iter().map(|x| (2.0 * x).to_string()).collect();
        assert_eq!(*colour, want.join(", "), "diffuse = 2ρ");
    }
    assert!(xml.contains("exported the"), "the file carries the notes");

    // pbrt-v4 takes GGX only: each material exports its GGX fit, with a note where Beckmann
    // won the ε ranking
    let r = srv
        .get(&format!("/v1/scenes/{id}/export?format=pbrt-v4"))
        .await;
    assert_eq!(r.status(), 200);
    let note = header(&r, "x-facetfit-note").unwrap_or_default();
    let text = r.text().await.expect("body");
    for (alias, row) in &chosen {
        assert_eq!(
            text.matches(&format!("MakeNamedMaterial \"{alias}\""))
                .count(),
            1
        );
        if row["model"] == "beckmann" {
            assert!(
                note.contains(&format!("{alias}: exported the GGX fit")),
                "{note}"
            );
            assert!(
                note.contains("beckmann has no pbrt-v4 equivalent"),
                "{note}"
            );
        }
    }
    let r = srv
        .get(&format!("/v1/scenes/{id}/export?format=gltf"))
        .await;
    assert_eq!(r.status(), 200);
    let doc: Value = serde_json::from_str(&r.text().await.unwrap()).expect("glTF JSON");
    let names: Vec<&str> = doc["materials"]
        .as_array()
        .expect("materials")
        .iter()
        .map(|m| m["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, vec!["bottle", "cup"]);
    let r = srv
        .get(&format!("/v1/scenes/{id}/export?format=blender"))
        .await;
    assert_eq!(r.status(), 200);
    let py = r.text().await.unwrap();
    assert!(py.contains("\"bottle\"") && py.contains("\"cup\""), "{py}");

    // the same scene again: nothing queued, the same jobs and fits
    let again = post_scene_json(&srv, manifest).await;
    assert_ne!(again["id"], first["id"]);
    assert_eq!(again["counts"]["queued_jobs"], 0);
    assert_eq!(again["status"], "ready");
    assert_eq!(job_count(&srv).await, jobs_before + 2, "no job queued");
    for (a, b) in again["materials"]
        .as_array()
        .unwrap()
        .iter()
        .zip(ready["materials"].as_array().unwrap())
    {
        assert_eq!(a["queued"], false);
        assert_eq!(a["job"], b["job"], "the identical job");
        assert_eq!(a["fits"], b["fits"], "the same fits");
        let ids: Vec<&Value> = b["fits"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| &f["id"])
            .collect();
        let mut reused: Vec<&Value> = a["reused_fits"].as_array().unwrap().iter().collect();
        reused.sort_by_key(|v| v.as_i64());
        let mut ids = ids;
        ids.sort_by_key(|v| v.as_i64());
        assert_eq!(reused, ids);
    }
    let (s, page) = srv.get_json("/v1/scenes?limit=1").await;
    assert_eq!(s, 200);
    assert_eq!(page["items"][0]["id"], again["id"]);
    let cursor = page["next_cursor"]
        .as_str()
        .expect("a next page")
        .to_string();
    let (_, page) = srv
        .get_json(&format!("/v1/scenes?limit=1&cursor={cursor}"))
        .await;
    assert_eq!(page["items"][0]["id"], first["id"]);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stored_fits_are_reused_and_the_domain_is_part_of_the_options_key() {
    let fitter = Arc::new(PacedFitter::new(5));
    let srv = TestServer::start(fitter.clone(), None, |_| {}).await;
    let mut shas = Vec::new();
    for k in 0..4 {
        shas.push(
            srv.upload_lambertian([0.1 + 0.1 * k as f64, 0.2, 0.3])
                .await,
        );
    }
    // two materials fitted before, with the models and options the scene asks for
    for sha in &shas[..2] {
        srv.fit_to_success(json!({"material": sha, "models": ["ggx"], "seed": 2}))
            .await;
    }
    let calls = fitter.calls.load(Ordering::SeqCst);
    let materials: Vec<Value> = shas
        .iter()
        .enumerate()
        .map(|(k, s)| json!({"material": s, "as": format!("m{k}")}))
        .collect();
    let scene = post_scene_json(
        &srv,
        json!({"name": "table", "renderer": "gltf", "seed": 2, "materials": materials}),
    )
    .await;
    let ms = scene["materials"].as_array().unwrap();
    for m in &ms[..2] {
        assert_eq!(m["queued"], false, "fitted before: {m}");
        assert_eq!(m["status"], "succeeded", "{m}");
        assert_eq!(m["reused_fits"].as_array().unwrap().len(), 1, "{m}");
    }
    for m in &ms[2..] {
        assert_eq!(m["queued"], true, "{m}");
    }
    assert_eq!(scene["counts"]["queued_jobs"], 2);
    let full = wait_ready(&srv, scene["id"].as_i64().unwrap()).await;
    {
        let asked = fitter.asked.lock().unwrap();
        assert_eq!(
            asked.len(),
            calls + 2,
            "only the two new materials were fitted"
        );
        for models in &asked[calls..] {
            assert_eq!(
                models,
                &vec![facetfit::brdf::ModelKind::Ggx],
                "glTF takes GGX alone"
            );
        }
    }

    // a domain: another options key, so every material is fitted anew …
    let domain = json!({"name": "table60", "renderer": "gltf", "seed": 2, "materials": materials,
        "domain": {"theta_i_max_deg": 60, "theta_o_max_deg": 60}});
    let d1 = post_scene_json(&srv, domain.clone()).await;
    assert_eq!(d1["counts"]["queued_jobs"], 4);
    assert_eq!(
        d1["domain"],
        json!({"theta_i_max_deg": 60.0, "theta_o_max_deg": 60.0})
    );
    for (d, f) in d1["materials"]
        .as_array()
        .unwrap()
        .iter()
        .zip(full["materials"].as_array().unwrap())
    {
        assert_ne!(
            d["options_key"], f["options_key"],
            "the domain is in the key"
        );
    }
    let d1 = wait_ready(&srv, d1["id"].as_i64().unwrap()).await;
    let key = d1["materials"][0]["options_key"].as_str().unwrap();
    let (_, set) = srv.get_json(&format!("/v1/options/{key}")).await;
    assert_eq!(set["options"]["samples"]["theta_i_max_deg"], 60.0, "{set}");
    assert_eq!(set["options"]["samples"]["theta_o_max_deg"], 60.0, "{set}");
    // … and a second domain scene reuses those fits
    let calls = fitter.calls.load(Ordering::SeqCst);
    let d2 = post_scene_json(&srv, domain).await;
    assert_eq!(d2["counts"]["queued_jobs"], 0);
    assert_eq!(d2["status"], "ready");
    for (a, b) in d2["materials"]
        .as_array()
        .unwrap()
        .iter()
        .zip(d1["materials"].as_array().unwrap())
    {
        assert_eq!(a["fits"], b["fits"]);
    }
    assert_eq!(fitter.calls.load(Ordering::SeqCst), calls);

    // the Smith form of the options reaches the file: Mitsuba's G is separable, and the file
    // says so for height-correlated fits
    let hc = post_scene_json(
        &srv,
        json!({"name": "hc", "renderer": "mitsuba3", "materials": [materials[0].clone()],
               "options": {"smith": "height-correlated"}}),
    )
    .await;
    let id = wait_ready(&srv, hc["id"].as_i64().unwrap()).await["id"].clone();
    let xml = srv.get_text(&format!("/v1/scenes/{id}/export")).await;
    assert!(xml.contains("this fit's is height-correlated"), "{xml}");
    let xml = srv
        .get_text(&format!("/v1/scenes/{}/export?format=mitsuba3", d2["id"]))
        .await;
    assert!(!xml.contains("height-correlated"), "{xml}");
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unfinished_scenes_are_409_and_bad_manifests_422_naming_the_field() {
    let srv = TestServer::start(Arc::new(PacedFitter::new(400)), None, |_| {}).await;
    let sha = srv.upload_lambertian([0.3, 0.2, 0.1]).await;
    let scene = post_scene_json(
        &srv,
        json!({"name": "slow", "renderer": "any", "materials": [{"material": sha, "as": "slab"}]}),
    )
    .await;
    assert_eq!(scene["models"], json!(["std", "ggx", "beckmann", "low"]));
    let id = scene["id"].as_i64().unwrap();
    let (_, progress) = srv.get_json(&format!("/v1/scenes/{id}")).await;
    assert_eq!(progress["status"], "fitting", "{progress}");
    let m = &progress["materials"][0];
    assert!(m["status"] == "queued" || m["status"] == "running", "{m}");
    assert!(
        m["chosen_fit"].is_null() && m["reused_fits"].is_null(),
        "{m}"
    );
    assert_problem(
        srv.get(&format!("/v1/scenes/{id}/export?format=gltf"))
            .await,
        409,
        "slab (",
    )
    .await;
    assert_problem(
        srv.get(&format!("/v1/scenes/{id}/export")).await,
        422,
        "format=",
    )
    .await;
    assert_problem(
        srv.get(&format!("/v1/scenes/{id}/export?format=obj")).await,
        422,
        "format",
    )
    .await;
    assert_problem(
        srv.get(&format!("/v1/scenes/{id}/export?fmt=gltf")).await,
        400,
        "fmt",
    )
    .await;
    assert_problem(srv.get("/v1/scenes/999").await, 404, "no scene 999").await;
    assert_problem(srv.get("/v1/scenes/x").await, 404, "positive integers").await;
    assert_problem(srv.get("/v1/scenes?cursor=x").await, 422, "cursor").await;
    assert_problem(srv.get("/v1/scenes?limit=0").await, 422, "limit").await;
    assert_problem(srv.get("/v1/scenes?page=2").await, 400, "page").await;

    let m = |material: &str, alias: &str| json!({"material": material, "as": alias});
    let base =
        |materials: Value| json!({"name": "s", "renderer": "mitsuba3", "materials": materials});
    let missing = "cd".repeat(32);
    let many: Vec<Value> = (0..501).map(|k| m(&sha, &format!("a{k}"))).collect();
    let mut cases: Vec<(Value, u16, &str)> = vec![
        (
            json!({"name": "s", "renderer": "maya", "materials": [m(&sha, "a")]}),
            422,
            "renderer",
        ),
        (
            base(json!([m(&missing, "a")])),
            404,
            "materials[0].material",
        ),
        (
            base(json!([m(&sha, "a"), m("abc", "b")])),
            422,
            "materials[1].material",
        ),
        (
            base(json!([m(&sha, "a"), m(&sha, "a")])),
            422,
            "materials[1].as",
        ),
        (base(json!([m(&sha, "9lives")])), 422, "materials[0].as"),
        (base(json!([m(&sha, "a-b")])), 422, "materials[0].as"),
        (base(json!([])), 422, "materials"),
        (base(Value::Array(many)), 422, "at most 500"),
        (
            base(json!([{"material": sha, "as": "a", "colour": 1}])),
            422,
            "colour",
        ),
    ];
    let mut with = |k: &str, v: Value, needle: &'static str| {
        let mut b = base(json!([m(&sha, "a")]));
        b[k] = v;
        cases.push((b, 422, needle));
    };
    with("shader", json!(1), "shader");
    with(
        "domain",
        json!({"theta_i_max_deg": 95, "theta_o_max_deg": 60}),
        "domain.theta_i_max_deg",
    );
    with(
        "domain",
        json!({"theta_i_max_deg": 60, "theta_o_max_deg": 0}),
        "domain.theta_o_max_deg",
    );
    with("outputs", json!(["movie"]), "outputs");
    with("models", json!(["std", "low"]), "models");
    with("options", json!({"seed": 3}), "seed");
    with("name", json!(""), "name");
    for (body, status, needle) in cases {
        let jobs = job_count(&srv).await;
        let r = post_scene(&srv, body.clone()).await;
        assert_eq!(r.status().as_u16(), status, "{body}");
        assert_problem(r, status, needle).await;
        assert_eq!(
            job_count(&srv).await,
            jobs,
            "a refused scene queues nothing"
        );
    }
    srv.stop().await;
}

async fn pictures_made(srv: &TestServer) -> u64 {
    let text = srv.get_text("/metrics").await;
    let line = text
        .lines()
        .find(|l| l.starts_with("facetfit_pictures_total{served=\"made\"}"))
        .expect("the pictures counter");
    line.rsplit(' ').next().unwrap().parse().expect("a count")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pictures_are_made_only_for_scenes_that_ask_for_them() {
    let srv = TestServer::start(Arc::new(PacedFitter::new(5)), None, |_| {}).await;
    let a = srv.upload_lambertian([0.3, 0.2, 0.1]).await;
    let b = srv.upload_lambertian([0.1, 0.2, 0.3]).await;
    let plain = post_scene_json(
        &srv,
        json!({"name": "plain", "renderer": "gltf", "materials": [{"material": a, "as": "a"}]}),
    )
    .await;
    let plain = wait_ready(&srv, plain["id"].as_i64().unwrap()).await;
    assert!(plain["materials"][0]["links"]["render"].is_null());
    assert_eq!(
        srv.get(&format!("/v1/scenes/{}/export", plain["id"]))
            .await
            .status(),
        200
    );
    assert_eq!(
        pictures_made(&srv).await,
        0,
        "an export-only scene makes no picture"
    );

    let renders = post_scene_json(
        &srv,
        json!({"name": "lit", "renderer": "gltf", "outputs": ["renders"],
               "materials": [{"material": b, "as": "b"}]}),
    )
    .await;
    let ready = wait_ready(&srv, renders["id"].as_i64().unwrap()).await;
    let links = &ready["materials"][0]["links"];
    let t0 = Instant::now();
    while pictures_made(&srv).await < 2 {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the renders were never made"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let made = pictures_made(&srv).await;
    for link in [&links["measured_render"], &links["render"]] {
        let r = srv.get(link.as_str().expect("a render link")).await;
        assert_eq!(r.status(), 200);
        assert_eq!(header(&r, "content-type").as_deref(), Some("image/png"));
    }
    assert_eq!(pictures_made(&srv).await, made, "the GETs were cache hits");

    // a report scene also makes its fit's curves and difference image
    let c = srv.upload_lambertian([0.2, 0.2, 0.2]).await;
    let report = post_scene_json(
        &srv,
        json!({"name": "page", "renderer": "gltf", "outputs": ["report"],
               "materials": [{"material": c, "as": "c"}]}),
    )
    .await;
    let ready = wait_ready(&srv, report["id"].as_i64().unwrap()).await;
    let m = &ready["materials"][0];
    assert!(
        m["links"]["report"]
            .as_str()
            .unwrap()
            .ends_with("/report.html")
    );
    let fit = m["chosen_fit"].as_i64().expect("a chosen fit");
    let t0 = Instant::now();
    // the measured render, the fit's render, its difference image and its curves
    while pictures_made(&srv).await < made + 4 {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the report's pictures were never made"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let made = pictures_made(&srv).await;
    for path in [
        format!("/v1/fits/{fit}/plot.svg"),
        format!("/v1/fits/{fit}/difference.png"),
        format!("/v1/fits/{fit}/render.png"),
    ] {
        assert_eq!(srv.get(&path).await.status(), 200, "{path}");
    }
    assert_eq!(pictures_made(&srv).await, made, "the GETs were cache hits");
    srv.stop().await;
}

/// The counts: a Mitsuba 3 scene of 20 materials asks for 2 models per material (not
/// 4); the identical scene again queues nothing; a scene over 20 materials of which 10 were
/// fitted before (by a scene of those 10) queues only the other 10.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn twenty_materials_two_models_each_and_ten_fitted_before_queue_nothing() {
    let fitter = Arc::new(PacedFitter::new(1));
    let srv = TestServer::start(fitter.clone(), None, |_| {}).await;
    let mut materials = Vec::new();
    for k in 0..20 {
        let sha = srv
            .upload_lambertian([0.02 + 0.04 * k as f64, 0.3, 0.2])
            .await;
        materials.push(json!({"material": sha, "as": format!("m{k:02}")}));
    }
    let scene =
        |name: &str, ms: &[Value]| json!({"name": name, "renderer": "mitsuba3", "materials": ms});
    let first_ten = post_scene_json(&srv, scene("ten", &materials[..10])).await;
    assert_eq!(first_ten["counts"]["queued_jobs"], 10);
    wait_ready(&srv, first_ten["id"].as_i64().unwrap()).await;
    let jobs = job_count(&srv).await;
    let all = post_scene_json(&srv, scene("twenty", &materials)).await;
    assert_eq!(
        all["counts"]["queued_jobs"], 10,
        "only the 10 new materials are queued"
    );
    for (k, m) in all["materials"].as_array().unwrap().iter().enumerate() {
        assert_eq!(m["queued"], k >= 10, "{m}");
    }
    assert_eq!(job_count(&srv).await, jobs + 10);
    let ready = wait_ready(&srv, all["id"].as_i64().unwrap()).await;
    {
        let asked = fitter.asked.lock().unwrap();
        assert_eq!(asked.len(), 20, "one fit call per material, never a refit");
        use facetfit::brdf::ModelKind::{Beckmann, Ggx};
        assert!(asked.iter().all(|m| m == &vec![Ggx, Beckmann]), "{asked:?}");
    }
    for m in ready["materials"].as_array().unwrap() {
        assert_eq!(m["fits"].as_array().unwrap().len(), 2, "{m}");
    }
    let again = post_scene_json(&srv, scene("twenty", &materials)).await;
    assert_eq!(again["counts"]["queued_jobs"], 0);
    assert_eq!(again["status"], "ready");
    assert_eq!(
        job_count(&srv).await,
        jobs + 10,
        "the identical scene queues no job"
    );
    assert_eq!(fitter.calls.load(Ordering::SeqCst), 20);
    srv.stop().await;
}
