//! `GET /v1/fits/{id}/export`, with real fits: a GGX material written by the project's MERL
//! writer is fitted through the queue (STD, GGX and Löw, cheap options), then
//! - the GGX fit exports as itself, with the format's media type, an attachment file name,
//!   no note, and the fit's own σ as α;
//! - the STD and Löw fits export the GGX fit of the same material and options, and the note
//!   header and the file say so; Beckmann is absent, so a Mitsuba 3 export of STD takes GGX;
//! - a material fitted with Löw alone is 422 naming the format's models; a missing or unknown
//!   format is 422, an unknown parameter 400, an unknown fit 404.

mod service_support;

use facetfit::jobs::Engine;
use serde_json::json;
use service_support::*;
use std::sync::Arc;

fn cheap() -> serde_json::Value {
    json!({"samples": {"n_incidence": 6, "n_outgoing": 200}, "population": 8, "polish_evals": 60})
}

fn header(r: &reqwest::Response, name: &str) -> Option<String> {
    r.headers()
        .get(name)
        .map(|v| v.to_str().expect("ASCII header").to_string())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fits_export_as_renderer_files_and_say_what_they_chose() {
    let srv = TestServer::start(Arc::new(Engine), None, |c| c.jobs.fit_threads = 0).await;
    let bytes = ggx_merl(0.2);
    let sha = sha256_hex(&bytes);
    assert_eq!(srv.upload(bytes).await.status(), 201);
    let job = srv
        .fit_to_success(
            json!({"material": sha, "models": ["std", "ggx", "low"], "seed": 1,
            "options": cheap()}),
        )
        .await;
    let mut by_model = std::collections::BTreeMap::new();
    for id in job["fits"].as_array().expect("fit ids") {
        let id = id.as_i64().expect("an id");
        let (s, row) = srv.get_json(&format!("/v1/fits/{id}")).await;
        assert_eq!(s, 200);
        by_model.insert(row["model"].as_str().expect("model").to_string(), (id, row));
    }
    let (ggx, ggx_row) = by_model["ggx"].clone();
    let sigma = ggx_row["sigma"].as_f64().expect("σ");

    let r = srv
        .get(&format!("/v1/fits/{ggx}/export?format=mitsuba3"))
        .await;
    assert_eq!(r.status(), 200);
    assert_eq!(
        header(&r, "content-type").as_deref(),
        Some("application/xml")
    );
    let cd = header(&r, "content-disposition").expect("content-disposition");
    assert!(
        cd.starts_with("attachment; filename=\"") && cd.ends_with("-ggx.xml\""),
        "{cd}"
    );
    assert!(header(&r, "x-facetfit-note").is_none());
    let xml = r.text().await.expect("body");
    assert!(
        xml.contains(&format!("<float name=\"alpha\" value=\"{sigma}\"/>")),
        "{xml}"
    );
    assert!(
        xml.contains("<string name=\"distribution\" value=\"ggx\"/>"),
        "{xml}"
    );

    for (model, format, ct) in [
        ("std", "mitsuba3", "application/xml"),
        ("std", "pbrt-v4", "text/plain; charset=utf-8"),
        ("low", "gltf", "model/gltf+json"),
        ("low", "blender", "text/x-python; charset=utf-8"),
    ] {
        let id = by_model[model].0;
        let r = srv
            .get(&format!("/v1/fits/{id}/export?format={format}"))
            .await;
        assert_eq!(r.status(), 200, "{model} {format}");
        assert_eq!(header(&r, "content-type").as_deref(), Some(ct));
        let note = header(&r, "x-facetfit-note").expect("a note");
        assert!(
            note.starts_with(&format!(
                "{} has no",
                model.to_uppercase().replace("LOW", "Low")
            )) && note.contains(&format!("exported the GGX fit (fit {ggx}, eps")),
            "{note}"
        );
        let body = r.text().await.expect("body");
        assert!(
            body.contains("exported the GGX fit"),
            "{format}: the file carries the note"
        );
        let root = sigma.sqrt().to_string();
        match format {
            "pbrt-v4" => assert!(body.contains(&format!("\"float roughness\" [ {sigma} ]"))),
            "gltf" => {
                let doc: serde_json::Value = serde_json::from_str(&body).expect("JSON");
                let r = doc["materials"][0]["pbrMetallicRoughness"]["roughnessFactor"]
                    .as_f64()
                    .expect("roughness");
                assert!((r - sigma.sqrt()).abs() <= 1e-15, "{r}");
            }
            "blender" => assert!(body.contains(&format!(", {root}, ")), "{body}"),
            _ => assert!(body.contains(&format!("value=\"{sigma}\""))),
        }
    }

    // a material with no GGX fit under the options: 422 naming the models
    let other = srv.upload_lambertian([0.3, 0.2, 0.1]).await;
    let job = srv
        .fit_to_success(json!({"material": other, "models": ["low"], "seed": 1,
            "options": cheap()}))
        .await;
    let low = job["fits"][0].as_i64().expect("an id");
    assert_problem(
        srv.get(&format!("/v1/fits/{low}/export?format=gltf")).await,
        422,
        "glTF 2.0 takes ggx fits; the material has none under the same options",
    )
    .await;
    assert_problem(
        srv.get(&format!("/v1/fits/{ggx}/export")).await,
        422,
        "format",
    )
    .await;
    assert_problem(
        srv.get(&format!("/v1/fits/{ggx}/export?format=obj")).await,
        422,
        "format",
    )
    .await;
    assert_problem(
        srv.get(&format!("/v1/fits/{ggx}/export?format=gltf&x=1"))
            .await,
        400,
        "takes format",
    )
    .await;
    assert_problem(
        srv.get("/v1/fits/999999/export?format=gltf").await,
        404,
        "no fit",
    )
    .await;
    assert_problem(
        srv.get("/v1/fits/abc/export?format=gltf").await,
        404,
        "positive",
    )
    .await;
}
